"""Real SocketCAN, tested inside a QEMU guest (Debian's stock kernel with vcan; see run-guest.sh).

The harness boots the guest once for this module (about 25 s for the smoke part under TCG, more
with the service part); the guest writes its results into tests/vcan/work/out/ and the tests here
assert on them. SKIPS (with the reason printed) only when something cannot be installed: QEMU,
busybox-static, can-utils or Debian's kernel package. If the guest boots but vcan or python-can's
socketcan interface fails, the tests FAIL. Set ADHESION_SKIP_VCAN=1 to skip on purpose.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import can
import pytest

HERE = Path(__file__).resolve().parent
WORK = HERE / "work"
OUT = WORK / "out"

pytestmark = [pytest.mark.vcan, pytest.mark.slow]


def _frames(path: Path) -> list[can.Message]:
    with can.LogReader(str(path)) as reader:
        return list(reader)


def _seq(frames: list[can.Message]) -> list[tuple[int, bytes]]:
    return [(m.arbitration_id, bytes(m.data)) for m in frames]


@pytest.fixture(scope="module")
def guest() -> Path:
    if os.environ.get("ADHESION_SKIP_VCAN"):
        pytest.skip("ADHESION_SKIP_VCAN is set")
    if sys.platform != "linux":
        pytest.skip(f"the QEMU vcan guest needs a Linux host (this is {sys.platform})")
    env = dict(os.environ, VCAN_VENV=sys.prefix)
    proc = subprocess.run(
        ["bash", str(HERE / "run-guest.sh"), str(WORK)], env=env, capture_output=True, text=True, timeout=420
    )
    print(proc.stdout)
    print(proc.stderr, file=sys.stderr)
    if proc.returncode == 77:
        reason = (OUT / "skip-reason").read_text().strip() if (OUT / "skip-reason").exists() else "?"
        print(f"vcan guest test SKIPPED: {reason}")
        pytest.skip(f"vcan guest not runnable here: {reason}")
    if proc.returncode != 0:
        console = OUT / "console.log"
        tail = console.read_text(errors="replace").splitlines()[-60:] if console.exists() else []
        pytest.fail(
            f"vcan guest harness failed (exit {proc.returncode}):\n{proc.stdout[-3000:]}\n"
            f"{proc.stderr[-3000:]}\n--- console tail ---\n" + "\n".join(tail),
            pytrace=False,
        )
    return OUT


def test_guest_run_time_recorded(guest: Path) -> None:
    seconds = float((guest / "harness-seconds").read_text())
    print(f"vcan guest harness: {seconds:.1f} s wall (initrd + boot + all guest steps)")
    assert seconds > 0


def test_vcan_setup_creates_and_is_idempotent(guest: Path) -> None:
    assert (guest / "vcan-setup.rc").read_text().split() == ["0", "0"]
    link = (guest / "vcan0.link").read_text()
    assert "vcan0" in link and "vcan" in link.split("link/can")[-1] and "UP" in link


def test_python_can_socketcan_in_guest(guest: Path) -> None:
    res = json.loads((guest / "socketcan.json").read_text())
    assert res["kernel_filter"] is True
    assert res["roundtrip_frames"] == 40
    assert res["fd"] is True


def test_canplayer_candump_reproduce_the_log(guest: Path) -> None:
    played = _frames(guest / "smoke.log")
    dumped = _frames(guest / "smoke-candump.log")
    # the one extra frame is the cansend 7FF#DEADBEEF after the replay
    assert _seq(dumped) == [*_seq(played), (0x7FF, bytes.fromhex("DEADBEEF"))]
    assert all(m.channel == "vcan0" for m in dumped)
    # canplayer paces by the log's own timestamps, so the bus span cannot be shorter than the log's
    span_log = played[-1].timestamp - played[0].timestamp
    span_bus = dumped[len(played) - 1].timestamp - dumped[0].timestamp
    assert span_bus >= span_log - 0.005
