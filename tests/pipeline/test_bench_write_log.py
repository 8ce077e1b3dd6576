"""The benchmark's log writer: Frame records, as the readers hand them over, written with python-can's
writers and read back by the project's readers unchanged."""

from __future__ import annotations

import pytest

from edge.bench.replay import write_log
from edge.records import Frame
from edge.sources.bus import read_log

FRAMES = [
    Frame(timestamp=1_700_000_000.0 + 0.005 * i, arbitration_id=0x101 + (i % 3), dlc=8,
          data=bytes((i + k) % 256 for k in range(8)))
    for i in range(20)
] + [Frame(timestamp=1_700_000_000.2, arbitration_id=0x18FF0001, is_extended_id=True, dlc=3,
            data=b"\x01\x02\x03")]


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_written_frames_read_back_the_same(tmp_path, suffix):
    path = tmp_path / f"bench{suffix}"
    assert write_log(FRAMES, path) == len(FRAMES)
    back = list(read_log(path))
    assert [(f.arbitration_id, f.is_extended_id, f.dlc, bytes(f.data)) for f in back] == [
        (f.arbitration_id, f.is_extended_id, f.dlc, f.data) for f in FRAMES
    ]
    assert [f.timestamp for f in back] == pytest.approx([f.timestamp for f in FRAMES], abs=1e-5)
