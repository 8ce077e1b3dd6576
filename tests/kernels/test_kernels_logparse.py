"""The compiled candump parser (edge/kernels/src/logparse.c) against its numpy reference
(``edge.decode.batch._parse_fixed``): the same verdict (parsed or None) and the same arrays, bit for
bit, on real lines of every layout the fast reader takes and on lines with one character changed."""

from __future__ import annotations

import numpy as np
import pytest

from edge.decode import batch
from edge.decode.batch import _parse_fixed


def _block(lines: list[bytes]) -> np.ndarray:
    width = len(lines[0])
    assert all(len(x) == width for x in lines)
    return np.frombuffer(b"\n".join(lines) + b"\n", dtype=np.uint8).reshape(-1, width + 1)[:, :width]


def _lines(
    rng: np.random.Generator,
    n: int,
    *,
    frac: int = 6,
    ext: bool = False,
    nbytes: int = 8,
    tail: bytes = b"",
    chan: bytes = b"can0",
) -> list[bytes]:
    out = []
    t = 1765000000.0 + np.cumsum(rng.uniform(0, 0.01, n))
    for k in range(n):
        ident = int(rng.integers(0, 1 << 29 if ext else 1 << 11))
        ident &= ~batch.CAN_ERR_FLAG if ext else ~0
        ids = f"{ident:08X}" if ext else f"{ident:03X}"
        payload = bytes(rng.integers(0, 256, nbytes, dtype=np.uint8)).hex()
        if k % 2:
            payload = payload.upper()
        stamp = f"{t[k]:.{frac}f}"
        out.append(f"({stamp}) ".encode() + chan + f" {ids}#{payload}".encode() + tail)
    return out


def _same(m: np.ndarray) -> object:
    ref = _parse_fixed(m, compiled=False)
    got = _parse_fixed(m, compiled=True)
    assert (ref is None) == (got is None)
    if ref is not None:
        for a, b in zip(ref, got, strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b)
    return ref


LAYOUTS = [
    {},
    {"frac": 3},
    {"frac": 1},
    {"ext": True},
    {"nbytes": 0},
    {"nbytes": 3},
    {"tail": b" R"},
    {"tail": b" T"},
    {"chan": b"vcan12"},
]


@pytest.mark.parametrize(
    "layout", LAYOUTS, ids=lambda d: ",".join(f"{k}={v}" for k, v in d.items()) or "plain"
)
def test_every_layout_parses_to_the_same_bits(compiled, layout):
    rng = np.random.default_rng(len(str(layout)))
    lines = _lines(rng, 500, **layout)
    m = _block(lines)
    assert _same(m) is not None
    assert _same(np.ascontiguousarray(m)) is not None  # a block of its own, not a view of a file


def test_one_changed_character_gives_the_same_verdict_and_bits(compiled):
    """A character changed anywhere in a line, to anything (digits, hex letters, separators, the
    flag letters, bytes above 127): both parsers refuse the block, or both read it alike."""
    rng = np.random.default_rng(5)
    parsed = refused = 0
    for k in range(600):
        layout = LAYOUTS[k % len(LAYOUTS)]
        lines = _lines(rng, 20, **layout)
        row = int(rng.integers(0, len(lines)))
        col = int(rng.integers(0, len(lines[row])))
        new = bytes([int(rng.choice(list(b"0123456789abcdefABCDEFGxz#(). RT\x00\xff")))])
        line = lines[row]
        lines[row] = line[:col] + new + line[col + 1 :]
        if _same(_block(lines)) is None:
            refused += 1
        else:
            parsed += 1
    assert parsed > 50 and refused > 50  # both verdicts were exercised


def test_error_frame_and_digit_limits(compiled):
    rng = np.random.default_rng(8)
    lines = _lines(rng, 10, ext=True)
    err = lines[3][: lines[3].index(b" ", 20) + 1] + b"20000001#" + lines[3].split(b"#")[1]
    lines[3] = err
    assert _same(_block(lines)) is None  # an error frame is left to the careful reader
    # the largest time the integer path holds exactly: 12 integer digits
    big = [x.replace(b"(1765", b"(991765", 1) for x in _lines(rng, 5)]
    ref = _same(_block(big))
    dot, close = big[0].index(b"."), big[0].index(b")")
    assert ref is not None and ref[0][0] == float(int(big[0][1:dot]) * 10**6 + int(big[0][dot + 1 : close]))
    assert _same(_block([b"(9" + x[1:] for x in big])) is None  # 13 integer digits: the careful reader


def test_the_real_log_reader_gives_the_same_frames_both_ways(compiled, tmp_path, monkeypatch):
    rng = np.random.default_rng(2)
    path = tmp_path / "mixed.log"
    # two line lengths (3-byte and 8-byte payloads): the reader parses each length as a block
    lines = _lines(rng, 300) + _lines(rng, 200, nbytes=3)
    rng.shuffle(lines)
    path.write_bytes(b"\n".join(lines) + b"\n")
    got = {}
    for mode in ("python", "compiled"):
        monkeypatch.setenv("ADHESION_EDGE_KERNELS", mode)
        fa = batch.read_frames(path)
        got[mode] = (fa.ts, fa.key, fa.length, fa.data)
        assert fa.read_stats.get("fast_reader")
    for a, b in zip(got["python"], got["compiled"], strict=True):
        assert np.array_equal(a, b)
