"""Vectorised decoding of a whole log, per frame id, generated from the DBC.

The per-frame :class:`~edge.decode.frame.FrameDecoder` (cantools) costs ~10 us a frame; replaying a
6-node 200 Hz log 200x faster than real time leaves ~2 us. So for every message whose signals are
little-endian integers within 8 bytes (every message of the sensor DBC -- samples, status, GNSS --
and the Bosch MM5.10 ones), the payloads of one id are viewed as one ``<u8`` per frame and each
signal is extracted with a shift and a mask, scaled exactly as cantools does (``raw * scale +
offset`` in float64). The checks are vectorised too and applied in the per-frame decoder's order
(DLC, timestamp, frame-time guard over the arrival order, time order, CRC via ``frame_crc_batch``,
counter via differences mod 16, NaN/range, then the plausibility gate over the decoded arrays), so
counts and values are identical; anything else (big-endian, float or multiplexed
signals) goes through the per-frame decoder itself, in arrival order. A small chunk (up to
``STACKED_MAX_FRAMES``, e.g. a live block) is checked and decoded for every id at once from tables
built once (:class:`_StackedTables`), a large one id by id: the same rules and arithmetic. The
per-frame path stays the reference: tests check batch == per-frame (counts, ticks, estimates).

:func:`read_frames` reads a log into :class:`FrameArrays`. candump ``.log`` text is parsed by
columns (lines of one length share a layout) or, failing that, by one regular expression; ``.blf``
files of uniform classic frames are unpacked with numpy after the container walk of
:mod:`edge.sources.logformats` (an object per frame costs ~100-400 k frames/s, too slow for the
target). Anything unusual (remote or error frames, FD, a malformed line, a truncated file) sends
the whole file through :func:`edge.sources.bus.read_log` instead, which names and counts the damage.
This module takes :class:`~edge.records.Frame` records or arrays; it does not import python-can.

Memory: the whole log is held as arrays (~150 B per frame, ~1.3 GB per hour of the default
6-node bus); for longer logs on a small machine use the per-frame path, which streams.
"""

from __future__ import annotations

import binascii
import ctypes
import logging
import math
import operator
import re
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from edge import kernels
from edge.config import EdgeConfig
from edge.decode.frame import EXTENDED_FLAG, REBASE_AFTER, FrameDecoder, MessageSpec, _IdState
from edge.decode.integrity import COUNTER_MODULO, CRC8_INIT, CRC8_TABLE, CRC8_XOROUT
from edge.decode.plausibility import _ARRAYS as _GATE_ARRAYS
from edge.errors import SourceError
from edge.kernels import ptr as fast_ptr
from edge.records import CHANNELS, DecodedFrame, Frame, GnssFix
from edge.sources.bus import FLAG_ERROR, FLAG_EXTENDED, FLAG_REMOTE, read_log
from edge.sources.logformats import (
    BLF_V1_CAN,
    LogFormatError,
    blf_uniform_columns,
    iter_blf_payloads,
    read_blf_blob,
)

log = logging.getLogger(__name__)

CAN_ERR_FLAG = 0x20000000


def _payload_field(words: np.ndarray, p: np.ndarray, shift: np.ndarray, mask: np.ndarray,
                   signed_half: np.ndarray, full: np.ndarray) -> np.ndarray:
    """One integer field (status, counter) of every frame's payload word, by each frame's layout row
    ``p``: shifted, masked and, where the row's field is signed (``signed_half`` > 0), sign-extended."""
    v = ((words >> shift[p]) & mask[p]).astype(np.int64)
    sh = signed_half[p]
    if sh.any():
        v = np.where((sh > 0) & (v >= sh), v - full[p], v)
    return v


def _distinct(values: np.ndarray) -> np.ndarray:
    """The sorted distinct values, as ``np.unique`` gives them; ``np.unique`` imports ``numpy.ma``
    (0.1-0.2 s of every process start) under numpy 2."""
    s = np.sort(np.asarray(values).ravel())
    if s.size < 2:
        return s
    keep = np.empty(s.shape[0], dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


@dataclass
class FrameArrays:
    """Frames of a log as columns, in arrival order."""

    ts: np.ndarray  # (N,) float64 s
    key: np.ndarray  # (N,) int64 arbitration id | EXTENDED_FLAG for 29-bit ids
    length: np.ndarray  # (N,) int payload length
    data: np.ndarray  # (N, W) uint8, zero-padded, W >= 8
    error: np.ndarray  # (N,) bool error frame
    remote: np.ndarray  # (N,) bool remote frame
    read_stats: dict[str, Any]

    def __len__(self) -> int:
        return int(self.ts.shape[0])

    def slice(self, start: int, stop: int) -> FrameArrays:
        """Frames ``start:stop`` (views, no copy)."""
        return FrameArrays(
            self.ts[start:stop],
            self.key[start:stop],
            self.length[start:stop],
            self.data[start:stop],
            self.error[start:stop],
            self.remote[start:stop],
            self.read_stats,
        )

    def message(self, i: int) -> Frame:
        key = int(self.key[i])
        ext = bool(key & EXTENDED_FLAG)
        return Frame(
            timestamp=float(self.ts[i]),
            arbitration_id=key & ~EXTENDED_FLAG,
            is_extended_id=ext,
            is_error_frame=bool(self.error[i]),
            is_remote_frame=bool(self.remote[i]),
            dlc=int(self.length[i]),
            data=b"" if self.remote[i] else bytes(self.data[i, : int(self.length[i])]),
        )


def _payload_matrix(payloads: list) -> tuple[np.ndarray, np.ndarray]:
    """The payloads' lengths and their (n, max(8, longest)) uint8 rows, zero-padded."""
    n = len(payloads)
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=n)
    width = max(8, int(lengths.max(initial=0)))
    if n and width == 8 and bool(np.all(lengths == 8)):
        # the usual case (classic 8-byte frames): one buffer, no per-frame copy
        return lengths, np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(n, 8).copy()
    data = np.zeros((n, width), dtype=np.uint8)
    for k, b in enumerate(payloads):
        if b:
            data[k, : len(b)] = np.frombuffer(b, dtype=np.uint8)
    return lengths, data


def arrays_from_messages(msgs: list[Frame], read_stats: dict[str, Any] | None = None) -> FrameArrays:
    """Frames (or anything with their attribute names) as :class:`FrameArrays`, in the given order."""
    n = len(msgs)
    lengths, data = _payload_matrix([bytes(m.data) for m in msgs])
    return FrameArrays(
        ts=np.fromiter((m.timestamp for m in msgs), dtype=float, count=n),
        key=np.fromiter(
            (m.arbitration_id | EXTENDED_FLAG if m.is_extended_id else m.arbitration_id for m in msgs),
            dtype=np.int64,
            count=n,
        ),
        length=lengths,
        data=data,
        error=np.fromiter((m.is_error_frame for m in msgs), dtype=bool, count=n),
        remote=np.fromiter((m.is_remote_frame for m in msgs), dtype=bool, count=n),
        read_stats=read_stats or {"frames": n, "read_errors": 0, "malformed": 0, "error": None},
    )


_CANDUMP = re.compile(rb"^\((\d+\.\d+)\) \S+ ([0-9A-Fa-f]{1,8})#([0-9A-Fa-f]*)(?: [RT])?\r?$", re.M)

_HEX = np.full(256, 255, dtype=np.uint8)
for _i, _c in enumerate(b"0123456789abcdef"):
    _HEX[_c] = _i
for _i, _c in enumerate(b"ABCDEF"):
    _HEX[_c] = 10 + _i


def _horner(digits: np.ndarray, base: int) -> np.ndarray:
    """Integer value of each row of digit values (most significant first), exact in int64."""
    acc = np.zeros(digits.shape[0], dtype=np.int64)
    for c in range(digits.shape[1]):
        acc = acc * base + digits[:, c]
    return acc


def _parse_fixed(
    m: np.ndarray, compiled: bool | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Parse an (n, L) block of equal-length candump lines whose fields sit in the same columns.

    Returns (timestamp in whole microseconds as float64, key, length, data) or None when the rows do
    not share one layout (then the caller falls back to the regular-expression parser). The layout
    is found on the first row; the rows are checked and parsed by numpy or, with the compiled
    kernels (``compiled``: as :func:`edge.kernels.wanted`), by ``ae_logparse_candump_fixed`` in one
    pass (edge/kernels/src/logparse.c): the same integers, the same verdict.
    """
    row = m[0].tobytes()
    try:
        close = row.index(b")")
        dot = row.index(b".")
        sp1 = row.index(b" ", close + 1)
        hash_ = row.index(b"#", sp1 + 1)
    except ValueError:
        return None
    end = row.find(b" ", hash_ + 1)
    end = len(row) if end < 0 else end
    if row[0:1] != b"(" or not (0 < dot < close) or sp1 != close + 1:
        return None
    if end < m.shape[1] and m.shape[1] - end != 2:
        return None  # only a " R" / " T" direction flag may follow the data
    n_frac = close - dot - 1
    if not 1 <= n_frac <= 6:
        return None
    # the channel name (between ") " and the next space) must contain no space in any row
    if sp1 + 1 >= hash_ or b" " not in row[sp1 + 1 : hash_]:
        return None
    chan_end = row.index(b" ", sp1 + 1)
    id_start = chan_end + 1
    if dot - 1 > 12 or (end - hash_ - 1) % 2 or end - hash_ - 1 > 16 or hash_ - id_start not in (3, 8):
        return None
    if kernels.wanted(compiled) and m.strides[1] == 1:
        return _parse_fixed_compiled(m, dot, close, sp1, chan_end, hash_, end, n_frac)
    for col, ch in ((0, "("), (dot, "."), (close, ")"), (sp1, " "), (hash_, "#"), (chan_end, " ")):
        if not np.all(m[:, col] == ord(ch)):
            return None
    if end < m.shape[1]:
        tail = m[:, end:]
        if not (np.all(tail[:, 0] == ord(" ")) and np.all(np.isin(tail[:, 1], (82, 84)))):
            return None
    # contiguous copies first: arithmetic on strided column views is several times slower
    ip = np.ascontiguousarray(m[:, 1:dot]) - np.uint8(48)  # wraps: non-digits become > 9
    fp = np.ascontiguousarray(m[:, dot + 1 : close]) - np.uint8(48)
    if ip.max(initial=0) > 9 or fp.max(initial=0) > 9:
        return None
    ts_us = (_horner(ip, 10) * 1_000_000 + _horner(fp, 10) * 10 ** (6 - n_frac)).astype(np.float64)
    idh = _HEX[np.ascontiguousarray(m[:, id_start:hash_])]
    dh = _HEX[np.ascontiguousarray(m[:, hash_ + 1 : end])]
    if idh.max(initial=0) == 255 or dh.max(initial=0) == 255:
        return None
    arb = _horner(idh, 16)
    if hash_ - id_start == 8:
        if np.any(arb & CAN_ERR_FLAG):
            return None  # error frames: rare, leave them to the line-by-line reader
        key = arb | EXTENDED_FLAG
    else:
        key = arb
    nbytes = (end - hash_ - 1) // 2
    data = np.zeros((m.shape[0], 8), dtype=np.uint8)
    if nbytes:
        data[:, :nbytes] = (dh[:, 0::2] << 4) | dh[:, 1::2]
    return ts_us, key, np.full(m.shape[0], nbytes, dtype=np.int64), data


@cache
def _candump_kernel():
    i64, p = ctypes.c_int64, ctypes.c_void_p
    return kernels.function("ae_logparse_candump_fixed", [i64, i64, p] + [i64] * 10 + [p, p, p])


def _parse_fixed_compiled(
    m: np.ndarray, dot: int, close: int, sp1: int, chan_end: int, hash_: int, end: int, n_frac: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The per-row part of :func:`_parse_fixed` by the kernel, on the rows where they lie (the
    block's rows are contiguous, ``m.strides[1] == 1``; the block may be a read-only view)."""
    n = m.shape[0]
    ts_us = np.empty(n)
    key = np.empty(n, dtype=np.int64)
    data = np.zeros((n, 8), dtype=np.uint8)
    tail = 1 if end < m.shape[1] else 0
    failed = _candump_kernel()(
        n, m.strides[0], m.__array_interface__["data"][0], dot, close, sp1, chan_end, hash_, end, tail,
        10 ** (6 - n_frac), CAN_ERR_FLAG, EXTENDED_FLAG,
        fast_ptr(ts_us), fast_ptr(key, np.int64), fast_ptr(data, np.uint8),
    )
    if failed:
        return None
    return ts_us, key, np.full(n, (end - hash_ - 1) // 2, dtype=np.int64), data


def _read_candump_columns(raw: bytes) -> FrameArrays | None:
    """Vectorised parser for candump -L text: lines grouped by length, fields by column."""
    first = raw.find(b"\n")
    if first > 0 and len(raw) % (first + 1) == 0:
        # the usual case: every line has the same length, so the file is an (n, L + 1) matrix
        mat = np.frombuffer(raw, dtype=np.uint8).reshape(-1, first + 1)
        if np.all(mat[:, first] == 10):
            parsed = _parse_fixed(mat[:, :first])
            if parsed is None:
                return None
            ts_us, keys, lengths, data = parsed
            return _frame_arrays(ts_us, keys, lengths, data)
    lines = raw.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    n = len(lines)
    if n == 0:
        return None
    lens = np.fromiter(map(len, lines), dtype=np.int64, count=n)
    ts_us = np.empty(n, dtype=np.float64)
    keys = np.empty(n, dtype=np.int64)
    lengths = np.empty(n, dtype=np.int64)
    data = np.zeros((n, 8), dtype=np.uint8)
    uniq = _distinct(lens)
    for L in uniq.tolist():
        if L == 0:
            return None
        idx = np.flatnonzero(lens == L)
        block = np.frombuffer(b"".join([lines[i] for i in idx.tolist()]), dtype=np.uint8).reshape(-1, L)
        parsed = _parse_fixed(block)
        if parsed is None:
            return None
        ts_us[idx], keys[idx], lengths[idx], data[idx] = parsed
    return _frame_arrays(ts_us, keys, lengths, data)


def _frame_arrays(ts_us: np.ndarray, keys: np.ndarray, lengths: np.ndarray, data: np.ndarray) -> FrameArrays:
    n = ts_us.shape[0]
    return FrameArrays(
        ts=ts_us / 1e6,  # whole microseconds, as edge.sources.bus.read_log normalises them
        key=keys,
        length=lengths,
        data=data,
        error=np.zeros(n, dtype=bool),
        remote=np.zeros(n, dtype=bool),
        read_stats={"frames": n, "read_errors": 0, "malformed": 0, "error": None, "fast_reader": True},
    )


def _read_candump_fast(path: Path) -> FrameArrays | None:
    """Parse plain candump -L file; None if any line is unusual (edge.sources.bus.read_log reads it then)."""
    return _parse_candump_bytes(path.read_bytes())


def _parse_candump_bytes(raw: bytes) -> FrameArrays | None:
    """Whole candump -L lines (``raw`` ends with a newline) as arrays; None if any line is unusual."""
    if not raw.endswith(b"\n"):
        return None  # a truncated last line: let the careful reader count it
    if b"\r" not in raw:
        fast = _read_candump_columns(raw)
        if fast is not None:
            return fast
    found = _CANDUMP.findall(raw)
    if len(found) != raw.count(b"\n") or not found:
        return None
    ts_s, id_s, data_s = zip(*found, strict=True)
    ts_us = np.round(np.array(ts_s).astype(np.float64) * 1e6)
    cache: dict[bytes, int] = {}
    keys = np.empty(len(id_s), dtype=np.int64)
    for i, s in enumerate(id_s):
        k = cache.get(s)
        if k is None:
            v = int(s, 16)
            k = cache[s] = v | EXTENDED_FLAG if len(s) > 3 else v
        keys[i] = k
    if np.any((keys & EXTENDED_FLAG != 0) & (keys & CAN_ERR_FLAG != 0)):
        return None  # error frames: rare, leave them to the line-by-line reader
    hex_len = np.fromiter((len(d) for d in data_s), dtype=np.int64, count=len(data_s))
    if np.any(hex_len % 2) or np.any(hex_len > 16):
        return None
    n = len(data_s)
    data = np.zeros((n, 8), dtype=np.uint8)
    lengths = hex_len // 2
    for L in _distinct(lengths).tolist():
        idx = np.flatnonzero(lengths == L)
        if L == 0:
            continue
        blob = binascii.unhexlify(b"".join(data_s[i] for i in idx.tolist()))
        data[idx, :L] = np.frombuffer(blob, dtype=np.uint8).reshape(idx.shape[0], L)
    return _frame_arrays(ts_us, keys, lengths, data)


def _read_blf_fast(path: Path) -> FrameArrays | None:
    """Vectorised BLF reader for the common layout (containers of 48-byte v1 CAN_MESSAGE objects,
    as python-can and CANoe write them); None for anything else, damage included (then the
    object-by-object reader :func:`edge.sources.logformats.iter_blf` reads it and names the damage)."""
    try:
        start, blob = read_blf_blob(path)
    except (OSError, LogFormatError):
        return None
    return _blf_arrays(start, blob)


def read_frames(path: str | Path) -> FrameArrays:
    """Read a ``.log``/``.asc``/``.blf`` log into arrays (absolute, microsecond timestamps)."""
    path = Path(path)
    if path.suffix.lower() == ".log" and path.is_file():
        try:
            fast = _read_candump_fast(path)
        except (OSError, ValueError) as exc:
            raise SourceError(f"{path}: cannot read log: {exc}") from exc
        if fast is not None:
            return fast
    if path.suffix.lower() == ".blf" and path.is_file():
        fast = _read_blf_fast(path)
        if fast is not None:
            return fast
    frames = read_log(path)
    msgs = list(frames)
    return arrays_from_messages(msgs, frames.stats)


# a chunk of up to this many frames is decoded with every id at once (_StackedTables: its cost is the
# number of array operations); a larger one id by id (fewer passes over large arrays): same results
STACKED_MAX_FRAMES = 8192
CHUNK_FRAMES = 1 << 16  # frames per chunk of the streaming replay (~27 s of the default 6-node bus)
_CANDUMP_LINE_BYTES = 48  # a typical candump -L line, to turn CHUNK_FRAMES into bytes to read


class LogChunks:
    """A ``.log``/``.asc``/``.blf`` log as successive :class:`FrameArrays` of about ``chunk_frames``
    frames each, read as they are needed (memory bounded by the chunk, not by the log).

    The fast readers of :func:`read_frames` run per chunk (candump text cut at a line end, BLF
    containers joined and cut at an object boundary); at the first piece they cannot read (an unusual
    line, damage, a cut file) the rest of the file goes through :func:`edge.sources.bus.read_log`,
    which names and counts the damage -- it re-reads the frames already handed out and skips them,
    so the frames and ``read_stats`` are those of :func:`read_frames` on the same file.
    ``read_stats`` is complete once the iteration has ended.
    """

    def __init__(self, path: str | Path, chunk_frames: int = CHUNK_FRAMES) -> None:
        self.path = Path(path)
        self.chunk_frames = max(1, int(chunk_frames))
        self.read_stats: dict[str, Any] = {"frames": 0, "read_errors": 0, "malformed": 0, "error": None}

    def __iter__(self) -> Iterator[FrameArrays]:
        suffix = self.path.suffix.lower()
        if suffix == ".log" and self.path.is_file():
            yield from self._candump()
        elif suffix == ".blf" and self.path.is_file():
            yield from self._blf()
        else:
            yield from self._careful(0)

    def _fast_done(self, frames: int) -> None:
        self.read_stats = {
            "frames": frames, "read_errors": 0, "malformed": 0, "error": None, "fast_reader": True
        }

    def _candump(self) -> Iterator[FrameArrays]:
        size = min(self.chunk_frames * _CANDUMP_LINE_BYTES, 1 << 28)
        done = 0
        rest = b""
        try:
            fh = open(self.path, "rb")  # noqa: SIM115 - closed below
        except OSError as exc:
            raise SourceError(f"{self.path}: cannot read log: {exc}") from exc
        complete = True
        with fh:
            while True:
                try:
                    block = fh.read(size)
                except OSError as exc:
                    raise SourceError(f"{self.path}: cannot read log: {exc}") from exc
                if not block:
                    break
                buf = rest + block if rest else block
                cut = buf.rfind(b"\n") + 1
                if cut == 0:
                    rest = buf
                    continue
                piece, rest = buf[:cut], buf[cut:]
                fa = _parse_candump_bytes(piece)
                if fa is None:
                    complete = False
                    break
                done += len(fa)
                yield fa
        if complete and not rest and done:  # (a cut last line, or an empty file: the careful reader)
            self._fast_done(done)
            return
        yield from self._careful(done)

    def _blf(self) -> Iterator[FrameArrays]:
        size = min(self.chunk_frames * BLF_V1_CAN, 1 << 28)
        done = 0
        try:
            start, payloads = iter_blf_payloads(self.path)
        except (OSError, LogFormatError):
            yield from self._careful(0)
            return
        acc = b""
        try:
            for payload in payloads:
                acc = acc + payload if acc else payload
                while len(acc) >= size:  # size is a whole number of objects
                    fa = _blf_arrays(start, acc[:size])
                    if fa is None:
                        raise LogFormatError("not uniform", done)
                    acc = acc[size:]
                    done += len(fa)
                    yield fa
            fa = _blf_arrays(start, acc) if acc else None
            if (acc and fa is None) or (not acc and not done):
                raise LogFormatError("not uniform", done)
            if fa is not None:
                done += len(fa)
                yield fa
        except (OSError, LogFormatError):
            payloads.close()
            yield from self._careful(done)
            return
        self._fast_done(done)

    def _careful(self, skip: int) -> Iterator[FrameArrays]:
        frames = read_log(self.path)
        buf: list[Frame] = []
        seen = 0
        for msg in frames:
            seen += 1
            if seen <= skip:
                continue  # handed out already by the fast reader
            buf.append(msg)
            if len(buf) >= self.chunk_frames:
                yield arrays_from_messages(buf, frames.stats)
                buf = []
        if buf:
            yield arrays_from_messages(buf, frames.stats)
        self.read_stats = frames.stats


def _blf_arrays(start: float, blob: bytes) -> FrameArrays | None:
    """The frames of a BLF blob in the common layout (see :func:`_read_blf_fast`); None otherwise."""
    cols = blf_uniform_columns(start, blob)
    if cols is None:
        return None
    n = cols["ts"].shape[0]
    return FrameArrays(
        ts=np.round(cols["ts"] * 1e6) / 1e6,  # the same normalisation as edge.sources.bus.read_log
        key=np.where(cols["ext"], cols["id"] | EXTENDED_FLAG, cols["id"]),
        length=cols["length"],
        data=cols["data"],
        error=np.zeros(n, dtype=bool),
        remote=np.zeros(n, dtype=bool),
        read_stats={"frames": n, "read_errors": 0, "malformed": 0, "error": None, "fast_reader": True},
    )


# ------------------------------------------------------------------------------------------------


@dataclass
class _Field:
    start: int
    mask: int
    length: int
    signed: bool
    scale: float
    offset: float


def _field(sig: Any) -> _Field | None:
    conv = sig.conversion
    if (
        sig.byte_order != "little_endian"
        or sig.is_float
        or sig.start + sig.length > 64
        or not hasattr(conv, "scale")
        or not hasattr(conv, "offset")
    ):
        return None
    return _Field(sig.start, (1 << sig.length) - 1, sig.length, sig.is_signed, conv.scale, conv.offset)


def _vectorisable(spec: MessageSpec) -> bool:
    m = spec.message
    if m.length != 8 or m.is_multiplexed():
        return False
    if spec.kind == "sample":
        sigs = [c.signal for c in spec.channels]
        if spec.counter is not None:
            sigs.append(m.get_signal_by_name(spec.counter))
    else:
        sigs = list(m.signals)
        names = {s.name for s in sigs}
        if spec.kind == "gnss_position" and not {"Latitude", "Longitude"} <= names:
            return False
    return all(_field(s) is not None for s in sigs)


class _SamplePlan:
    """A sample message's channels as arrays (bit fields, conversions, ranges), for one-pass decoding."""

    def __init__(self, spec: MessageSpec) -> None:
        fields = [_field(ch.signal) for ch in spec.channels]
        self.shift = np.array([f.start for f in fields], dtype=np.uint64)
        self.mask = np.array([f.mask for f in fields], dtype=np.uint64)
        self.signed = np.array([f.signed for f in fields], dtype=bool)
        self.any_signed = bool(self.signed.any())
        self.half = np.array([1 << (f.length - 1) for f in fields], dtype=np.int64)
        self.full = np.array([1 << f.length for f in fields], dtype=np.int64)
        self.scale = np.array([f.scale for f in fields], dtype=float)
        self.offset = np.array([f.offset for f in fields], dtype=float)
        chans = spec.channels
        self.lo = np.array([-np.inf if ch.minimum is None else ch.minimum for ch in chans], dtype=float)
        self.hi = np.array([np.inf if ch.maximum is None else ch.maximum for ch in chans], dtype=float)
        self.si = np.array([ch.scale for ch in spec.channels], dtype=float)
        self.cols = [CHANNELS.index(ch.channel) for ch in spec.channels]


def _crc_after_id(frame_id: int) -> int:
    """The CRC-8 register after the two id bytes (``frame_crc`` covers id + payload bytes 0..6)."""
    crc = CRC8_INIT
    for byte in (frame_id & 0xFF, (frame_id >> 8) & 0xFF):
        crc = int(CRC8_TABLE[crc ^ byte])
    return crc


GNSS_MOTION_FIELDS = ("FixMode", "Speed", "Heading", "HDOP", "Satellites")


def _raw(words: np.ndarray, f: _Field) -> np.ndarray:
    raw = ((words >> np.uint64(f.start)) & np.uint64(f.mask)).astype(np.int64)
    if f.signed:
        raw = np.where(raw >= (1 << (f.length - 1)), raw - (1 << f.length), raw)
    return raw


def _time_mask(
    t: np.ndarray, gen: np.ndarray | None = None, st: _IdState | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The per-frame time-order rule over one id: (accepted, rebased); ``gen`` the timeline
    generation of each frame (a clock step restarts the id's time order). ``st`` is the id's state
    carried from the frames before (the per-frame decoder's :class:`_IdState`); it is updated, so
    successive chunks of a log give the same verdicts as the whole log."""
    n = t.shape[0]
    ok = np.ones(n, dtype=bool)
    reb = np.zeros(n, dtype=bool)
    if st is None:
        st = _IdState()
        st.gen = int(gen[0]) if gen is not None and n else 0
    if n == 0:
        return ok, reb
    same_gen = gen is None or bool(np.all(gen == st.gen))
    if (
        same_gen
        and (st.last_ts is None or t[0] >= st.last_ts)
        and (n < 2 or bool(np.all(t[1:] >= t[:-1])))
    ):
        st.last_ts = float(t[-1])
        st.back_run = 0
        return ok, reb
    last, back, g_prev = st.last_ts, st.back_run, st.gen
    gens = gen.tolist() if gen is not None else [g_prev] * n
    for i, x in enumerate(t.tolist()):
        if gens[i] != g_prev:
            g_prev, last, back = gens[i], None, 0
        if last is not None and x < last:
            back += 1
            if back <= REBASE_AFTER:
                ok[i] = False
                continue
            reb[i] = True
        back = 0
        last = x
    st.last_ts, st.back_run, st.gen = last, back, g_prev
    return ok, reb


@dataclass
class DecodedArrays:
    """Accepted items in arrival order, as the aligner's batch input."""

    ts: np.ndarray  # (M,)
    node_idx: np.ndarray  # (M,) index into cfg.nodes, -1 for a GNSS fix
    values: np.ndarray  # (M, 6) SI, NaN where the item has no value for a channel
    speed: np.ndarray  # (M,) GNSS speed, NaN where none
    status: np.ndarray | None = None  # (M,) sample status nibble (0 where none)


class BatchDecoder:
    """Decode :class:`FrameArrays` in bulk; counts land in ``self.ref`` (a :class:`FrameDecoder`).

    ``compiled``: the id lookup with its CRC, the stacked sample decoding and the plausibility gate
    (``self.ref.gate``, set to the same choice) by the compiled kernels of ``edge.kernels`` (None:
    the environment's choice); the numpy code stays the reference, with the same results."""

    def __init__(
        self, cfg: EdgeConfig, ref: FrameDecoder | None = None, compiled: bool | None = None
    ) -> None:
        self.cfg = cfg
        self.ref = ref or FrameDecoder(cfg)
        self.compiled = kernels.wanted(compiled)
        self.ref.gate.compiled = self.compiled
        self.node_index = {n.name: i for i, n in enumerate(cfg.nodes)}
        self._k_names = list(self.node_index)
        self.vector_keys = {k for k, s in self.ref.specs.items() if _vectorisable(s)}
        # per-spec tables, looked up per frame with one searchsorted (a chunk's cost must not grow
        # with the number of ids): sorted keys, the DBC length, the timeline node code, the CRC
        # register after the id bytes (-1: no CRC)
        specs = self.ref.specs
        self._keys = np.array(sorted(specs), dtype=np.int64)
        names = sorted({sp.node for sp in specs.values()})
        self._tl_names = names
        self._spec_len = np.array([specs[k].message.length for k in self._keys.tolist()], dtype=np.int64)
        self._spec_node = np.array([names.index(specs[k].node) for k in self._keys.tolist()], dtype=np.int64)
        self._spec_crc0 = np.array(
            [_crc_after_id(specs[k].frame_id) if specs[k].crc else -1 for k in self._keys.tolist()],
            dtype=np.int64,
        )
        self._fields: dict[tuple[int, str], _Field] = {}
        self._plans = {
            k: _SamplePlan(sp) for k, sp in specs.items() if k in self.vector_keys and sp.kind == "sample"
        }
        self._stack = _StackedTables(self, [specs[k] for k in self._keys.tolist()])
        self._fused: _FusedChunk | None = None  # the fused kernel's context, built at its first use
        if self.compiled:
            A, N = kernels.F64, kernels.I64  # noqa: N806 - the ctypes argument kinds: address, integer
            lookup = [N, A, A, A, N, N] + [A] * 5 + [N] + [A] * 5
            self._k_lookup = kernels.function("ae_decode_lookup", lookup)
            self._k_samples = kernels.function("ae_decode_samples", [N, A, A, N] + [A] * 30)
            checks = [N, A, A, A, A, N] + [A] * 5 + [N] + [A] * 24
            self._k_checks = kernels.function("ae_decode_checks", checks)
            self._k_group = kernels.function("ae_decode_group", [N, A, A, A, N] + [A] * 6)
            dbl = kernels.DBL
            self._k_timeline = kernels.function("ae_decode_timeline", [N, A, A, A, A, dbl, dbl, dbl, A, A])
            self._k_stale = kernels.function("ae_decode_staleness", [N, A, A, N, A, A, A, A])
            self._k_chunk = kernels.function("ae_decode_chunk", [A, N, A, A, A, A, N, A, A, dbl, N, A])
            n_slots = kernels.function("ae_decode_chunk_slots", [])()
            if n_slots != len(_FusedChunk.SLOTS):
                why = f"ae_decode_chunk has {n_slots} context slots, not {len(_FusedChunk.SLOTS)} (rebuild)"
                raise kernels.KernelsUnavailableError(why)

    def stats(self) -> dict[str, Any]:
        return self.ref.stats()

    def _sig_field(self, spec: MessageSpec, name: str) -> _Field:
        """The bit field of signal ``name`` of ``spec``'s message (looked up once)."""
        f = self._fields.get((spec.key, name))
        if f is None:
            f = self._fields[(spec.key, name)] = _field(spec.message.get_signal_by_name(name))
        return f

    def decode(self, fa: FrameArrays) -> DecodedArrays:
        n = len(fa)
        if self.compiled and n > 0:  # every size: a replay's chunks too
            gate = self.ref.gate
            # (a gate whose check_arrays was replaced, e.g. by a test, is called the step-by-step way)
            if gate.compiled and "check_arrays" not in gate.__dict__:
                done = self._decode_fused(fa)
                if done is not None:
                    return done
                # a chunk the fused kernel does not finish: nothing was counted or changed
        ref = self.ref
        self._count_frames(n, int(fa.error.sum()), int((fa.remote & ~fa.error).sum()))
        usable = ~fa.error & ~fa.remote
        usable_idx = np.flatnonzero(usable)
        self._lookup(fa)
        self._timeline(fa, usable_idx)
        self._status_pieces: list[tuple[np.ndarray, np.ndarray]] = []
        self._counter_pieces: list[tuple[np.ndarray, np.ndarray]] = []
        if self.compiled:  # every size: the kernels' cost is linear in the frames
            done = self._decode_stacked_compiled(fa, usable)
            if done is not None:
                return done
            # a time-order event: the per-id path below (the kernel has counted and changed nothing)
        ukeys = fa.key[usable_idx]
        # group by id keeping arrival order: small integer codes make the stable sort a radix sort
        distinct = _distinct(ukeys[:: max(1, ukeys.shape[0] // 4096)])
        codes = np.searchsorted(distinct, ukeys)
        hit = (codes < distinct.shape[0]) & (distinct[np.minimum(codes, distinct.shape[0] - 1)] == ukeys)
        if distinct.shape[0] < 30000 and hit.all():
            order = np.argsort(codes.astype(np.int16), kind="stable")
        else:
            order = np.argsort(ukeys, kind="stable")
        skeys = ukeys[order]
        # gather once, in id order: every id is then a contiguous slice
        s_idx = usable_idx[order]
        s_ts = fa.ts[s_idx]
        s_len = fa.length[s_idx]
        s_words = np.ascontiguousarray(fa.data[:, :8]).view("<u8")[:, 0][s_idx]
        cuts = np.flatnonzero(skeys[1:] != skeys[:-1]) + 1
        starts = np.concatenate([[0], cuts]).tolist()
        ends = np.concatenate([cuts, [skeys.shape[0]]]).tolist()
        pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        rare: list[np.ndarray] = []
        deferred: list[tuple] = []
        self._positions: tuple[np.ndarray, ...] | None = None
        self._pos_before = ref._position  # the last position of the chunks before (GNSS pairing)
        unknown_order = []
        # the usual chunk of up to STACKED_MAX_FRAMES frames (every id's times in order on the current
        # timeline): every vectorisable id at once, in stacked arrays; otherwise id by id below
        stacked = (
            self._stack.decode(s_idx, s_ts, s_len, s_words)
            if n <= STACKED_MAX_FRAMES and not self.compiled
            else None
        )
        if stacked is not None:
            pieces.extend(stacked)
        for b, e in zip(starts, ends, strict=True):
            if b >= e:
                continue
            key = int(skeys[b])
            idx = s_idx[b:e]
            spec = ref.specs.get(key)
            if spec is None:
                unknown_order.append((int(idx[0]), key, idx.shape[0]))
                continue
            if key in self.vector_keys:
                if stacked is not None:
                    continue  # decoded above
                args = (spec, idx, s_ts[b:e], s_len[b:e], s_words[b:e])
                if spec.kind == "gnss_motion":
                    deferred.append(args)  # pairs with the positions: decode those first
                else:
                    piece = self._decode_id(*args)
                    if piece is not None:
                        pieces.append(piece)
            else:
                rare.append(idx)
        for args in deferred:
            pieces.append(self._decode_id(*args))
        for _, key, cnt in sorted(unknown_order):
            ref.totals["unknown_id"] += cnt
            hid = f"0x{key & ~EXTENDED_FLAG:X}"
            if hid in ref.unknown_ids or len(ref.unknown_ids) < 64:
                ref.unknown_ids[hid] = ref.unknown_ids.get(hid, 0) + cnt
            ref._log("-", "unknown_id", f"unknown frame id {hid}")
        if rare:
            pieces.append(self._decode_rare(fa, np.sort(np.concatenate(rare))))
        return self._assemble(n, pieces)

    def _decode_fused(self, fa: FrameArrays) -> DecodedArrays | None:
        """:meth:`decode` of a chunk of 1..``STACKED_MAX_FRAMES`` frames by one kernel call
        (``ae_decode_chunk``, edge/kernels/src/decode_chunk.c: lookup, timeline test, grouping, checks,
        samples, scatter, staleness and gate, the kernels of the step-by-step compiled path chained
        on persistent scratch arrays), then the counts and the carried state applied here in the
        reference's order. None (nothing counted or changed) when the chunk needs the step-by-step
        path: a frame off the timeline, a time-order event, an id decoded frame by frame."""
        f = self._fused
        if f is None:
            f = self._fused = _FusedChunk(self)
        n = len(fa)
        if n > f.cap:
            f.grow(n)
        ref = self.ref
        tl = ref.timeline
        gate = ref.gate
        f.pack_ids(ref._ids)
        f.st_last[:] = [math.nan if (x := ref.last_seen.get(q)) is None else x for q in self._k_names]
        gate._k_acquire()
        f.ctx[f.gate_on_slot] = 1 if gate.p.enabled else 0
        i64, a = np.int64, fast_ptr
        data = fa.data
        try:
            inputs = (a(fa.ts), a(fa.key, i64), a(fa.length, i64), a(data, np.uint8))
            flags = (a(fa.error, np.bool_), a(fa.remote, np.bool_))
        except TypeError:  # another dtype or layout: as the kernels take them
            data = np.ascontiguousarray(data, dtype=np.uint8)
            keep = (np.ascontiguousarray(fa.ts, dtype=float), np.ascontiguousarray(fa.key, dtype=i64),
                    np.ascontiguousarray(fa.length, dtype=i64), data,
                    np.ascontiguousarray(fa.error, dtype=bool), np.ascontiguousarray(fa.remote, dtype=bool))
            inputs = (a(keep[0]), a(keep[1], i64), a(keep[2], i64), a(data, np.uint8))
            flags = (a(keep[4], np.bool_), a(keep[5], np.bool_))
        buf = np.empty(10 * n)  # the result's arrays (fresh: the caller may keep them)
        f.fn(
            f.ctx_ptr, n, *inputs, data.shape[1], *flags, math.nan if tl.now is None else tl.now,
            tl.generation, a(buf),
        )
        ri = f.rep_i.tolist()
        code = ri[_R_CODE]
        f.codes[code] += 1
        if code == _FUSED_FALLBACK:
            return None
        # -- from here on the chunk is decoded here: counts and state in the reference's order
        rf = f.rep_f.tolist()
        self._count_frames(n, ri[_R_N_ERR], ri[_R_N_REM])
        if ri[_R_TL_K]:  # TimelineGuard.advance
            top = rf[0]
            tl.now = top if tl.now is None or top > tl.now else tl.now
            tl._cand_now = None
        self._status_pieces = []
        self._counter_pieces = []
        self._positions = None
        self._pos_before = ref._position  # the last position of the chunks before (GNSS pairing)
        pieces: list = []
        ms = 0
        if code != _FUSED_NO_VEC:
            ms = self._fused_apply(f, ri, rf, pieces)
        n_u = ri[_R_N_U]
        if n_u:
            self._count_unknown(fa, f.unk[:n_u])
        if code == _FUSED_PARTIAL:  # a layout the kernel leaves to Python: the reference's scatter and gate
            return self._assemble(n, pieces)
        # (the GNSS motion pieces of _others are the kernel's motion items: already in place)
        if not ms and not ri[_R_MOTION]:
            z = np.zeros(0)
            return DecodedArrays(z, np.zeros(0, dtype=np.int64), np.zeros((0, 6)), z)
        # staleness (BatchDecoder._staleness_compiled)
        base = _R_ROWS + 10 * f.nspec
        for q, name in enumerate(self._k_names):
            if ri[base + 2 * q]:
                if ri[base + 2 * q + 1]:
                    ref.count(name, "stale", ri[base + 2 * q + 1])
                ref.last_seen[name] = rf[2 + f.nspec + q]
        # the gate (PlausibilityGate._check_compiled)
        if ri[_R_M_A] and gate.p.enabled:
            gate._k_owner = _GATE_ARRAYS
            if ri[_R_FLAGGED] or ri[_R_REBASED]:
                gate._k_count_out()
        mf = ri[_R_M_F]
        return DecodedArrays(
            buf[:mf], buf[n : n + mf].view(i64), buf[2 * n : 2 * n + 6 * mf].reshape(mf, 6),
            buf[8 * n : 8 * n + mf], buf[9 * n : 9 * n + mf].view(i64),
        )

    def _fused_apply(self, f: _FusedChunk, ri: list, rf: list, pieces: list) -> int:
        """The checks' and samples' counts and the ids' state after a fused call, as
        :meth:`_StackedTables.decode_compiled` and ``_samples_compiled`` make them; the status and
        GNSS frames decoded here (``_others``). Returns the number of sample frames."""
        ref, st = self.ref, self._stack
        specs, order = st.specs, st.order
        rows = _R_ROWS
        any_k = ri[_R_ANY_CNT]
        for k, reason in ((0, "dlc"), (1, "bad_timestamp"), (2, "crc")):
            if any_k >> k & 1:
                for i in order:
                    c = ri[rows + 10 * i + 3 + k]
                    if c:
                        ref.count(specs[i].node, reason, c, detail=f.detail[i])
        ids = ref._ids
        states = f.states
        has_last_any = False
        for i in range(f.nspec):
            r = rows + 10 * i
            if not ri[r]:
                continue
            sx = states[i]
            if sx is _NO_STATE:
                sx = states[i] = ids[specs[i].key] = _IdState()
                f.missing.remove(i)
            if ri[r + 1]:
                has_last_any = True
                tt = rf[2 + i]
                sx.last_ts, sx.back_run = tt, 0
                if f.has_c[i]:
                    sx.last_counter, sx.last_counter_ts = ri[r + 2], tt
        m = ri[_R_M]
        if not m and not has_last_any:
            return 0
        if any_k & 8:
            for i in order:
                c = ri[rows + 10 * i + 6]
                if c:
                    ref.count(specs[i].node, "counter_jump", c, detail=f.detail[i])
            for i in order:
                c = ri[rows + 10 * i + 7]
                if c:
                    ref.counts[specs[i].node]["lost_frames"] += c
        if any_k & 32:
            for i in order:
                c = ri[rows + 10 * i + 8]
                if c:
                    ref.count(specs[i].node, "counter_repeat", c, detail=f.detail[i])
        if m:
            tmax = rf[1]
            if ref.now is None or tmax > ref.now:
                ref.now = tmax
        ms, mo = ri[_R_MS], ri[_R_MO]
        if ms:
            if ri[_R_BAD]:
                st._count_bad(f.per_nan.tolist(), f.per_rng.tolist())
            for i in order:
                c = ri[rows + 10 * i + 9]
                if c:
                    ref.count(specs[i].node, "accepted", c)
            if ri[_R_CODE] == _FUSED_PARTIAL:
                idx, t, p = f.sm_idx[:ms], f.sm_t[:ms], f.sm_p[:ms]
                vals = f.vals[: 6 * ms].reshape(ms, 6)
                status, counter = f.sm_status[:ms], f.sm_counter[:ms]
                any_ok = f.any_ok[:ms].view(bool)
                if not any_ok.all():
                    idx, t, p, vals = idx[any_ok], t[any_ok], p[any_ok], vals[any_ok]
                    status, counter = status[any_ok], counter[any_ok]
                self._status_pieces.append((idx, status))
                self._counter_pieces.append((idx, counter))
                pieces.append((idx, t, st.node[p], vals, np.full(t.shape[0], np.nan)))
        if mo:
            if ri[_R_CODE] == _FUSED_PARTIAL:
                pieces.extend(st._others(f.ot_idx[:mo], f.ot_t[:mo], f.ot_words[:mo], f.ot_p[:mo]))
            else:
                self._others_fused(f, mo)
        return ms

    def _others_fused(self, f: _FusedChunk, mo: int) -> None:
        """``_StackedTables._others`` for a fused call: the status and GNSS frames kept (grouped by
        row, arrival order within) with what ``_decode_other`` does for them -- counts, health, the
        position, the latest fix -- from the fields the kernel decoded (GNSS) or from the payload
        (status), with the same values; the GNSS motion items are the kernel's already."""
        ref, st = self.ref, self._stack
        rows = f.ot_p[:mo].tolist()
        ts = f.ot_t[:mo].tolist()
        first: dict[int, int] = {}
        last: dict[int, int] = {}
        for k, r in enumerate(rows):
            first.setdefault(r, k)
            last[r] = k + 1
        fv = bad = idx = None
        mw = len(GNSS_MOTION_FIELDS)
        for i in st.others:
            lo = first.get(i)
            if lo is None:
                continue
            hi = last[i]
            spec = st.specs[i]
            node = spec.node
            if spec.kind == "status":
                sigs = f.health[i]
                if sigs is None:  # a layout read the reference way
                    sl = slice(lo, hi)
                    self._decode_other(spec, f.ot_idx[sl], f.ot_t[sl], f.ot_words[sl])
                    continue
                ref.count(node, "accepted", hi - lo)
                word = int(f.ot_words[hi - 1])
                health: dict[str, Any] = {}
                for name, start, mask, half, full, conv in sigs:
                    raw = (word >> start) & mask
                    if half and raw >= half:
                        raw -= full
                    v = conv.raw_to_scaled(raw, False)  # the exact cantools value and type
                    health[name] = float(v) if isinstance(v, float) else int(v)
                health["t"] = ts[hi - 1]
                ref.health[node] = health
                continue
            if fv is None:
                fv = f.ot_f[: mo * mw].tolist()
                bad = f.ot_bad[:mo].tolist()
                idx = f.ot_idx[:mo].tolist()
            kept = [k for k in range(lo, hi) if not bad[k]]
            n_bad = hi - lo - len(kept)
            if n_bad:
                ref.count(node, "out_of_range", n_bad, detail=f.detail[i])
            if kept:
                ref.count(node, "accepted", len(kept))
            names = f.fields[i]
            if spec.kind == "gnss_position":
                self._positions = ([idx[k] for k in kept], kept)  # (arrival indices, frames here)
                if kept:
                    k = kept[-1]
                    ref._position = (ts[k], fv[k * mw], fv[k * mw + 1])
                continue
            if not kept:
                continue
            k = kept[-1]
            col = {name: fv[k * mw + j] for j, name in enumerate(names)}
            ref.latest_fix = self._last_fix_fused(ts[k], idx[k], col, ts, fv, mw)

    def _last_fix_fused(
        self, t: float, at: int, col: dict[str, float], ts: list, fv: list, mw: int
    ) -> GnssFix:
        """:meth:`_last_fix` of the last GNSS motion frame of a fused call (time ``t``, arrival index
        ``at``, its fields ``col``), paired with the last position that arrived before it."""
        from edge.decode.frame import POSITION_MAX_AGE

        lat = lon = None
        if self._positions is not None and self._positions[0]:
            p_idx, p_k = self._positions
            j = sum(1 for x in p_idx if x < at) - 1  # (np.searchsorted(p_idx, at) - 1)
            if j >= 0:
                k = p_k[j]
                pos = (ts[k], fv[k * mw], fv[k * mw + 1])
            else:
                pos = self._pos_before
        else:
            pos = self.ref._position
        if pos is not None and 0.0 <= t - pos[0] <= POSITION_MAX_AGE:
            _, lat, lon = pos
        md = int(col["FixMode"]) if "FixMode" in col else 0
        sats = col.get("Satellites")
        return GnssFix(
            timestamp=t,
            lat=lat,
            lon=lon,
            mode=md,
            speed=col.get("Speed") if md >= 2 else None,
            heading=col.get("Heading") if md >= 2 else None,
            hdop=col.get("HDOP"),
            satellites=int(sats) if sats is not None else None,
        )

    def _count_frames(self, n: int, n_err: int, n_rem: int) -> None:
        """A chunk's ``n`` frames counted, its error and remote frames counted and logged."""
        ref = self.ref
        ref.totals["frames"] += n
        if n_err:
            ref.totals["error_frame"] += n_err
            ref._log("-", "error_frame", f"{n_err} error frames")
        if n_rem:
            ref.totals["remote_frame"] += n_rem
            ref._log("-", "remote_frame", f"{n_rem} remote frames")

    def _count_unknown(self, fa: FrameArrays, uidx: np.ndarray) -> None:
        """The frames of unknown ids (arrival indices ``uidx``), counted per id in order of first arrival."""
        ref = self.ref
        ukeys = fa.key[uidx]
        unknown_order = []
        for key in _distinct(ukeys).tolist():
            sel = np.flatnonzero(ukeys == key)
            unknown_order.append((int(uidx[sel[0]]), key, int(sel.shape[0])))
        for _, key, cnt in sorted(unknown_order):
            ref.totals["unknown_id"] += cnt
            hid = f"0x{key & ~EXTENDED_FLAG:X}"
            if hid in ref.unknown_ids or len(ref.unknown_ids) < 64:
                ref.unknown_ids[hid] = ref.unknown_ids.get(hid, 0) + cnt
            ref._log("-", "unknown_id", f"unknown frame id {hid}")

    def _assemble(self, n: int, pieces: list[tuple]) -> DecodedArrays:
        """The decoded pieces (arrival indices, times, nodes, values, speeds) of a chunk of ``n``
        frames in arrival order, with their status and counter, through the staleness count and the
        plausibility gate."""
        ref = self.ref
        if not pieces:
            z = np.zeros(0)
            return DecodedArrays(z, np.zeros(0, dtype=np.int64), np.zeros((0, 6)), z)
        # arrival indices are unique in [0, n): scatter every piece into place instead of sorting
        present = np.zeros(n, dtype=bool)
        o_ts = np.empty(n)
        o_node = np.empty(n, dtype=np.int64)
        o_vals = np.empty((n, 6))
        o_speed = np.empty(n)
        for p_idx, p_ts, p_node, p_vals, p_speed in pieces:
            present[p_idx] = True
            o_ts[p_idx] = p_ts
            o_node[p_idx] = p_node
            o_vals[p_idx] = p_vals
            o_speed[p_idx] = p_speed
        o_status = np.zeros(n, dtype=np.int64)
        for p_idx, p_st in self._status_pieces:
            o_status[p_idx] = p_st
        o_counter = np.full(n, -1, dtype=np.int64)
        for p_idx, p_c in self._counter_pieces:
            o_counter[p_idx] = p_c
        if present.all():
            ts, node_idx, values, speed, status = o_ts, o_node, o_vals, o_speed, o_status
            counter = o_counter
        else:
            ts, node_idx, values, speed = o_ts[present], o_node[present], o_vals[present], o_speed[present]
            status, counter = o_status[present], o_counter[present]
        self._staleness(ts, node_idx)
        # plausibility of the samples, after the staleness that the per-frame path also judges first
        values, keep = ref.gate.check_arrays(ts, node_idx, values, status, counter)
        if not keep.all():
            ts, node_idx, values = ts[keep], node_idx[keep], values[keep]
            speed, status = speed[keep], status[keep]
        return DecodedArrays(ts, node_idx, values, speed, status)

    def _lookup(self, fa: FrameArrays) -> None:
        """Per frame of the chunk: known id with the DBC length (``self._known_len``), its timeline
        node code, and the CRC verdict (``self._crc_ok``; True where the id has no CRC)."""
        keys = self._keys
        n = len(fa)
        if keys.shape[0] == 0 or n == 0:
            self._pos, self._known = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool)
            self._known_len = np.zeros(n, dtype=bool)
            self._node_code = np.zeros(n, dtype=np.int64)
            self._crc_ok = np.ones(n, dtype=bool)
            return
        if self.compiled:
            self._lookup_compiled(fa)
            return
        pos = np.minimum(np.searchsorted(keys, fa.key), keys.shape[0] - 1)
        known = keys[pos] == fa.key
        self._pos, self._known = pos, known
        self._known_len = known & (fa.length == self._spec_len[pos])
        self._node_code = self._spec_node[pos]
        crc0 = np.where(known, self._spec_crc0[pos], -1)
        self._crc_ok = np.ones(n, dtype=bool)
        has = np.flatnonzero(crc0 >= 0)
        if has.shape[0]:
            payload = fa.data[has, :8]
            crc = CRC8_TABLE[crc0[has].astype(np.uint8) ^ payload[:, 0]]
            for col in range(1, 7):
                crc = CRC8_TABLE[crc ^ payload[:, col]]
            self._crc_ok[has] = (crc ^ np.uint8(CRC8_XOROUT)) == payload[:, 7]

    def _decode_stacked_compiled(self, fa: FrameArrays, usable: np.ndarray) -> DecodedArrays | None:
        """:meth:`decode` of a stacked chunk by the kernels: the grouping by id (``ae_decode_group``),
        the checks (``ae_decode_checks``) and samples (``ae_decode_samples``) of every vectorisable
        id at once, then the unknown and rare ids as the reference does them; None (nothing counted
        or changed) when any id's times are not simply in order on the current timeline."""
        ref = self.ref
        n = len(fa)
        a, i64 = fast_ptr, np.int64
        st = self._stack
        if not hasattr(self, "_k_group_fixed"):
            self._k_group_arr = (st.vec.astype(np.uint8), np.empty(st.vec.shape[0] + 1, dtype=i64),
                                 np.zeros(3, dtype=i64))
            vec, count, out = self._k_group_arr
            self._k_group_fixed = (st.vec.shape[0], a(vec, np.uint8), a(count, i64))
            self._k_group_out = a(out, i64)
        s_idx, rare, unk = np.empty(n, dtype=i64), np.empty(n, dtype=i64), np.empty(n, dtype=i64)
        self._k_group(
            n, a(usable, np.bool_), a(self._known, np.bool_), a(self._pos, i64), *self._k_group_fixed,
            a(s_idx, i64), a(rare, i64), a(unk, i64), self._k_group_out,
        )
        n_s, n_r, n_u = self._k_group_arr[2].tolist()
        self._positions = None
        self._pos_before = ref._position  # the last position of the chunks before (GNSS pairing)
        pieces = st.decode_compiled(fa, s_idx[:n_s])
        if pieces is None:
            return None
        if n_u:
            self._count_unknown(fa, unk[:n_u])
        if n_r:
            pieces.append(self._decode_rare(fa, rare[:n_r]))
        return self._assemble(n, pieces)

    def _lookup_compiled(self, fa: FrameArrays) -> None:
        """:meth:`_lookup` by the kernel ``ae_decode_lookup`` (edge/kernels/src/decode.c)."""
        n = len(fa)
        a, i64, u8 = fast_ptr, np.int64, np.uint8
        if not hasattr(self, "_k_lookup_fixed"):
            self._k_lookup_fixed = (
                self._keys.shape[0], a(self._keys, i64), a(self._spec_len, i64), a(self._spec_node, i64),
                a(self._spec_crc0, i64), kernels.ptr(CRC8_TABLE, u8), CRC8_XOROUT,
            )
        key = np.ascontiguousarray(fa.key, dtype=i64)
        length = np.ascontiguousarray(fa.length, dtype=i64)
        data = np.ascontiguousarray(fa.data, dtype=u8)
        pos = np.empty(n, dtype=i64)
        known = np.empty(n, dtype=bool)
        known_len = np.empty(n, dtype=bool)
        node_code = np.empty(n, dtype=i64)
        crc_ok = np.empty(n, dtype=bool)
        self._k_lookup(
            n, a(key, i64), a(length, i64), a(data, u8), data.shape[1], *self._k_lookup_fixed,
            a(pos, i64), a(known, np.bool_), a(known_len, np.bool_), a(node_code, i64), a(crc_ok, np.bool_),
        )
        self._pos, self._known, self._known_len = pos, known, known_len
        self._node_code, self._crc_ok = node_code, crc_ok

    def _timeline(self, fa: FrameArrays, usable_idx: np.ndarray) -> None:
        """The per-frame decoder's frame-time guard over the frames that reach it (known id, right
        length, finite time), in arrival order: ``self._tl_ok`` and ``self._gen`` per frame."""
        ref = self.ref
        n = len(fa)
        self._tl_ok = np.ones(n, dtype=bool)
        self._gen = np.full(n, ref.timeline.generation, dtype=np.int64)
        node_of = self._node_code[usable_idx]
        names = self._tl_names
        # known id and length, finite time, and integrity before time (as the per-frame decoder):
        # a frame failing its CRC takes no part
        elig = self._known_len[usable_idx] & np.isfinite(fa.ts[usable_idx]) & self._crc_ok[usable_idx]
        tl = ref.timeline
        if self.compiled and self._timeline_fast(fa, tl):
            return
        e_idx = usable_idx[elig]
        e_ts = fa.ts[e_idx]
        if tl.fast_ok(e_ts):
            tl.advance(e_ts)
            return
        e_node = node_of[elig].tolist()
        for j, (i, t) in enumerate(zip(e_idx.tolist(), e_ts.tolist(), strict=True)):
            verdict = tl.check(names[e_node[j]], t)
            if verdict is not None:
                ref.count(names[e_node[j]], verdict, detail=f"(t {t:.6f}, timeline {tl.now})")
                if verdict == "time_jump":
                    self._tl_ok[i] = False
            self._gen[i] = tl.generation

    def _timeline_fast(self, fa: FrameArrays, tl: Any) -> bool:
        """:meth:`TimelineGuard.fast_ok` and ``advance`` over the frames that reach the guard, by the
        kernel ``ae_decode_timeline``; False (nothing done) when a frame is off the timeline."""
        a = fast_ptr
        if not hasattr(self, "_k_tl_out"):
            self._k_tl_out = (np.zeros(1), np.zeros(2, dtype=np.int64))
            self._k_tl_ptrs = (a(self._k_tl_out[0]), a(self._k_tl_out[1], np.int64))
        usable = ~fa.error & ~fa.remote
        ts = np.ascontiguousarray(fa.ts, dtype=float)
        now = np.nan if tl.now is None else tl.now
        self._k_timeline(
            len(fa), a(usable, np.bool_), a(self._known_len, np.bool_), a(ts), a(self._crc_ok, np.bool_),
            now, tl.lag, tl.lead, *self._k_tl_ptrs,
        )
        dout, out = self._k_tl_out
        if not out[0]:
            return False
        if out[1]:  # TimelineGuard.advance
            top = float(dout[0])
            tl.now = top if tl.now is None or top > tl.now else tl.now
            tl._cand_now = None
        return True

    def _staleness_compiled(self, ts: np.ndarray, node_idx: np.ndarray) -> None:
        """:meth:`_staleness` by the kernel ``ae_decode_staleness`` (every node in one pass)."""
        ref = self.ref
        a = fast_ptr
        names = self._k_names
        if not hasattr(self, "_k_st"):
            nn = len(names)
            self._k_st = (np.empty(nn), np.array([ref.timeouts.get(n, np.inf) for n in names], dtype=float),
                          np.empty(nn, dtype=np.uint8), np.empty(nn, dtype=np.int64))
            self._k_st_ptrs = (a(self._k_st[0]), a(self._k_st[1]), a(self._k_st[2], np.uint8),
                               a(self._k_st[3], np.int64))
        last, _, seen, per = self._k_st
        last[:] = [np.nan if (x := ref.last_seen.get(n)) is None else x for n in names]
        ts = np.ascontiguousarray(ts, dtype=float)
        ni = np.ascontiguousarray(node_idx, dtype=np.int64)
        self._k_stale(ts.shape[0], a(ts), a(ni, np.int64), len(names), *self._k_st_ptrs)
        per_l, last_l = per.tolist(), last.tolist()
        for q in np.flatnonzero(seen).tolist():
            name = names[q]
            if per_l[q]:
                ref.count(name, "stale", per_l[q])
            ref.last_seen[name] = last_l[q]

    def _staleness(self, ts: np.ndarray, node_idx: np.ndarray) -> None:
        ref = self.ref
        if self.compiled:
            self._staleness_compiled(ts, node_idx)
            return
        if ts.shape[0] <= STACKED_MAX_FRAMES:
            self._staleness_stacked(ts, node_idx)
            return
        for name, ni in self.node_index.items():
            t = ts[node_idx == ni]
            if t.shape[0] == 0:
                continue
            last = ref.last_seen.get(name)
            if last is not None:
                t = np.concatenate([[last], t])
            stale = int(np.count_nonzero(np.diff(t) > ref.timeouts[name]))
            if stale:
                ref.count(name, "stale", stale)
            ref.last_seen[name] = float(t[-1])

    def _staleness_stacked(self, ts: np.ndarray, node_idx: np.ndarray) -> None:
        """:meth:`_staleness` for every node at once (the gaps between a node's successive items,
        the first against the node's last item before)."""
        ref = self.ref
        names = list(self.node_index)
        nn = len(names)
        rows = np.flatnonzero(node_idx >= 0)
        if rows.shape[0] == 0:
            return
        rows = rows[np.argsort(node_idx[rows].astype(np.int16), kind="stable")]
        nd = node_idx[rows]
        t = ts[rows]
        m = t.shape[0]
        first = np.empty(m, dtype=bool)
        first[0] = True
        np.not_equal(nd[1:], nd[:-1], out=first[1:])
        prev = np.empty(m)
        prev[1:] = t[:-1]
        before = np.array([np.nan if (x := ref.last_seen.get(n)) is None else x for n in names])
        prev[first] = before[nd[first]]
        timeout = np.array([ref.timeouts.get(n, np.inf) for n in names])
        with np.errstate(invalid="ignore"):
            stale = t - prev > timeout[nd]
        per = np.bincount(nd[stale], minlength=nn).tolist()
        last = np.empty(m, dtype=bool)
        last[-1] = True
        last[:-1] = first[1:]
        tail = dict(zip(nd[last].tolist(), t[last].tolist(), strict=True))
        for ni, name in enumerate(names):
            if ni not in tail:
                continue
            if per[ni]:
                ref.count(name, "stale", per[ni])
            ref.last_seen[name] = tail[ni]

    def _decode_rare(self, fa: FrameArrays, idx: np.ndarray) -> tuple:
        ref = self.ref
        out_i, out_t, out_n, out_v, out_s = [], [], [], [], []
        ref.totals["frames"] -= idx.shape[0]  # already counted in bulk; _decode counts them again
        for i in idx.tolist():
            if not self._tl_ok[i]:
                ref.totals["frames"] += 1
                continue  # rejected (and counted) by the frame-time guard
            item = ref._decode(fa.message(i), track_stale=False, timeline_gen=int(self._gen[i]))
            if item is None:
                continue
            row = [np.nan] * 6
            if isinstance(item, GnssFix):
                out_n.append(-1)
                out_s.append(item.speed if item.speed is not None else np.nan)
            elif isinstance(item, DecodedFrame):
                out_n.append(self.node_index[item.node])
                out_s.append(np.nan)
                for ch, v in item.values.items():
                    row[CHANNELS.index(ch)] = v
            out_i.append(i)
            out_t.append(item.timestamp)
            out_v.append(row)
            if isinstance(item, DecodedFrame) and item.status:
                self._status_pieces.append((np.array([i]), np.array([item.status])))
            if isinstance(item, DecodedFrame) and item.counter is not None:
                self._counter_pieces.append((np.array([i]), np.array([item.counter])))
        return (
            np.array(out_i, dtype=np.int64),
            np.array(out_t, dtype=float),
            np.array(out_n, dtype=np.int64),
            np.array(out_v, dtype=float).reshape(len(out_v), 6),
            np.array(out_s, dtype=float),
        )

    def _decode_id(
        self, spec: MessageSpec, idx: np.ndarray, t: np.ndarray, length: np.ndarray, words: np.ndarray
    ) -> tuple | None:
        """One id's frames (arrival order): ``words`` are the 8-byte payloads as little-endian u64."""
        ref = self.ref
        node = spec.node
        m = spec.message
        ok = length == m.length
        if not ok.all():
            ref.count(node, "dlc", int((~ok).sum()), detail=f"({m.name})")
            idx, t, words = idx[ok], t[ok], words[ok]
        fin = np.isfinite(t)
        if not fin.all():
            ref.count(node, "bad_timestamp", int((~fin).sum()), detail=f"({m.name})")
            idx, t, words = idx[fin], t[fin], words[fin]
        if spec.crc and t.shape[0]:  # integrity before time, as in the per-frame decoder
            good = self._crc_ok[idx]
            if not good.all():
                ref.count(node, "crc", int((~good).sum()), detail=f"({m.name})")
                idx, t, words = idx[good], t[good], words[good]
        tlk = self._tl_ok[idx]
        if not tlk.all():  # counted by _timeline
            idx, t, words = idx[tlk], t[tlk], words[tlk]
        gen = self._gen[idx]
        st = ref._ids.get(spec.key)
        if st is None:
            st = ref._ids[spec.key] = _IdState()
        # the counter carried from the frames before (None after a clock step: re-synchronise)
        prev_c, prev_c_ts, prev_gen = st.last_counter, st.last_counter_ts, st.gen
        tok, reb = _time_mask(t, gen, st)
        if not tok.all():
            ref.count(node, "time_backwards", int((~tok).sum()), detail=f"({m.name})")
            idx, t, words, reb, gen = idx[tok], t[tok], words[tok], reb[tok], gen[tok]
        if reb.any():
            ref.count(node, "time_rebase", int(reb.sum()), detail=f"({m.name})")
        reb_pass = np.cumsum(reb)
        if spec.counter is not None and t.shape[0]:
            c = _raw(words, self._sig_field(spec, spec.counter))
            resync = np.ones(t.shape[0], dtype=bool)
            resync[1:] = (
                (t[1:] - t[:-1] > spec.timeout) | (reb_pass[1:] > reb_pass[:-1]) | (gen[1:] != gen[:-1])
            )
            step = np.zeros(t.shape[0], dtype=np.int64)
            step[1:] = (c[1:] - c[:-1]) % COUNTER_MODULO
            if prev_c is not None and int(gen[0]) == prev_gen:
                # the first frame against the last one of the chunk before (same timeline)
                resync[0] = bool(reb[0]) or float(t[0]) - prev_c_ts > spec.timeout
                step[0] = (int(c[0]) - prev_c) % COUNTER_MODULO
            st.last_counter, st.last_counter_ts = int(c[-1]), float(t[-1])
            repeat = ~resync & (step == 0)
            jump = ~resync & (step > 1)
            if jump.any():
                ref.count(node, "counter_jump", int(jump.sum()), detail=f"({m.name})")
                ref.counts[node]["lost_frames"] += int((step[jump] - 1).sum())
            if repeat.any():
                ref.count(node, "counter_repeat", int(repeat.sum()), detail=f"({m.name})")
                keep = ~repeat
                idx, t, words = idx[keep], t[keep], words[keep]
        if t.shape[0]:
            tmax = float(t.max())
            if ref.now is None or tmax > ref.now:
                ref.now = tmax
        if spec.kind != "sample":
            return self._decode_other(spec, idx, t, words)
        plan = self._plans[spec.key]
        vals = np.full((t.shape[0], 6), np.nan)
        # every channel of the message at once: the same integer extraction and float arithmetic per
        # element as cantools' raw * scale + offset (so the same bits), then the channel's SI scale
        raw = ((words[:, None] >> plan.shift) & plan.mask).astype(np.int64)
        if plan.any_signed:
            raw = np.where(plan.signed & (raw >= plan.half), raw - plan.full, raw)
        phys = raw * plan.scale + plan.offset
        bad_nan = np.isnan(phys)
        bad_rng = ((phys < plan.lo) | (phys > plan.hi)) & ~bad_nan
        good = ~bad_nan & ~bad_rng
        if not good.all():
            for j, ch in enumerate(spec.channels):
                nn, nr = int(bad_nan[:, j].sum()), int(bad_rng[:, j].sum())
                if nn:
                    ref.count(node, "nan", nn, detail=f"({m.name}.{ch.signal.name})")
                if nr:
                    ref.count(node, "out_of_range", nr, detail=f"({m.name}.{ch.signal.name})")
        si = phys * plan.si
        if good.all():  # the usual case: every channel of every frame in range
            vals[:, plan.cols] = si
            n_ok = t.shape[0]
        else:
            for j, c in enumerate(plan.cols):
                g = good[:, j]
                vals[g, c] = si[g, j]
            any_ok = good.any(axis=1)
            n_ok = int(any_ok.sum())
            if n_ok < t.shape[0]:
                idx, t, words, vals = idx[any_ok], t[any_ok], words[any_ok], vals[any_ok]
        if n_ok:
            ref.count(node, "accepted", n_ok)
        if spec.status is not None and n_ok:
            st = _raw(words, self._sig_field(spec, spec.status))
            self._status_pieces.append((idx, st))
        if spec.counter is not None and n_ok:
            cn = _raw(words, self._sig_field(spec, spec.counter))
            self._counter_pieces.append((idx, cn))
        return (
            idx,
            t,
            np.full(n_ok, self.node_index[node], dtype=np.int64),
            vals,
            np.full(n_ok, np.nan),
        )

    def _decode_other(
        self, spec: MessageSpec, idx: np.ndarray, t: np.ndarray, words: np.ndarray
    ) -> tuple | None:
        """Status and GNSS frames, vectorised with the per-frame decoder's rules."""
        ref = self.ref
        m = spec.message
        node = spec.node
        n = t.shape[0]

        def phys(name: str) -> np.ndarray:
            f = self._sig_field(spec, name)
            return _raw(words, f) * f.scale + f.offset

        if spec.kind == "status":
            if n:
                ref.count(node, "accepted", n)
                health: dict[str, Any] = {}
                for sig in m.signals:
                    if sig.name in (spec.counter, "CRC"):
                        continue
                    raw = int(_raw(words[-1:], _field(sig))[0])
                    v = sig.conversion.raw_to_scaled(raw, False)  # the exact cantools value and type
                    health[sig.name] = float(v) if isinstance(v, float) else int(v)
                health["t"] = float(t[-1])
                ref.health[node] = health
            return None
        names = (
            [f for f in GNSS_MOTION_FIELDS if f in spec.limits]
            if spec.kind == "gnss_motion"
            else [
                "Latitude",
                "Longitude",
            ]
        )
        cols = {}
        bad = np.zeros(n, dtype=bool)
        for name in names:
            v = phys(name)
            lo, hi = spec.limits[name]
            b = np.isnan(v)
            if lo is not None:
                b |= v < lo
            if hi is not None:
                b |= v > hi
            bad |= b
            cols[name] = v
        if bad.any():
            ref.count(node, "out_of_range", int(bad.sum()), detail=f"({m.name})")
        ok = ~bad
        idx, t = idx[ok], t[ok]
        cols = {k: v[ok] for k, v in cols.items()}
        if t.shape[0]:
            ref.count(node, "accepted", int(t.shape[0]))
        if spec.kind == "gnss_position":
            self._positions = (idx, t, cols["Latitude"], cols["Longitude"])
            if t.shape[0]:
                ref._position = (float(t[-1]), float(cols["Latitude"][-1]), float(cols["Longitude"][-1]))
            return None
        mode = cols["FixMode"].astype(np.int64) if "FixMode" in cols else np.zeros(t.shape[0], dtype=np.int64)
        speed = np.where(mode >= 2, cols["Speed"], np.nan) if "Speed" in cols else np.full(t.shape[0], np.nan)
        if t.shape[0]:
            ref.latest_fix = self._last_fix(t, idx, mode, cols)
        return (idx, t, np.full(t.shape[0], -1, dtype=np.int64), np.full((t.shape[0], 6), np.nan), speed)

    def _last_fix(self, t: np.ndarray, idx: np.ndarray, mode: np.ndarray, cols: dict) -> GnssFix:
        from edge.decode.frame import POSITION_MAX_AGE

        ts = float(t[-1])
        lat = lon = None
        if self._positions is not None and self._positions[0].shape[0]:
            pidx, pt, plat, plon = self._positions
            j = int(np.searchsorted(pidx, idx[-1])) - 1  # the last position that arrived before it
            pos = (float(pt[j]), float(plat[j]), float(plon[j])) if j >= 0 else self._pos_before
        else:
            pos = self.ref._position
        if pos is not None and 0.0 <= ts - pos[0] <= POSITION_MAX_AGE:
            _, lat, lon = pos
        md = int(mode[-1])

        def last(name: str) -> float | None:
            return float(cols[name][-1]) if name in cols else None

        sats = last("Satellites")
        return GnssFix(
            timestamp=ts,
            lat=lat,
            lon=lon,
            mode=md,
            speed=last("Speed") if md >= 2 else None,
            heading=last("Heading") if md >= 2 else None,
            hdop=last("HDOP"),
            satellites=int(sats) if sats is not None else None,
        )


class _StackedTables:
    """Per-id layouts of the vectorisable messages as tables indexed by the id's position in the
    decoder's sorted keys, built once, so that a chunk's frames of every such id are checked and
    decoded together in one pass of array operations (the per-id path of
    :meth:`BatchDecoder._decode_id` has a fixed cost per id and call). The rules, their order and the
    arithmetic are those of :meth:`BatchDecoder._decode_id`, which stays the reference and the path
    for a chunk with any time-order event (a clock step, a frame back in time, a rebase)."""

    def __init__(self, dec: BatchDecoder, specs: list[MessageSpec]) -> None:
        self.dec = dec
        ref = dec.ref
        n = len(specs)
        self.specs = specs
        self.vec = np.array([sp.key in dec.vector_keys for sp in specs], dtype=bool)
        self.sample = self.vec & np.array([sp.kind == "sample" for sp in specs], dtype=bool)
        self.length = np.array([sp.message.length for sp in specs], dtype=np.int64)
        self.timeout = np.array([sp.timeout for sp in specs], dtype=float)
        self.has_c = np.zeros(n, dtype=bool)
        self.c_shift = np.zeros(n, dtype=np.uint64)
        self.c_mask = np.zeros(n, dtype=np.uint64)
        self.c_signed_half = np.zeros(n, dtype=np.int64)  # 0: unsigned
        self.c_full = np.zeros(n, dtype=np.int64)
        self.has_s = np.zeros(n, dtype=bool)
        self.s_shift = np.zeros(n, dtype=np.uint64)
        self.s_mask = np.zeros(n, dtype=np.uint64)
        self.s_signed_half = np.zeros(n, dtype=np.int64)
        self.s_full = np.zeros(n, dtype=np.int64)
        self.node = np.full(n, -1, dtype=np.int64)
        width = max([len(sp.channels) for sp in specs if sp.kind == "sample"] + [1])
        self.width = width
        self.shift = np.zeros((n, width), dtype=np.uint64)
        self.mask = np.zeros((n, width), dtype=np.uint64)
        self.signed = np.zeros((n, width), dtype=bool)
        self.half = np.ones((n, width), dtype=np.int64)
        self.full = np.zeros((n, width), dtype=np.int64)
        self.scale = np.zeros((n, width))
        self.offset = np.zeros((n, width))
        self.lo = np.full((n, width), -np.inf)
        self.hi = np.full((n, width), np.inf)
        self.si = np.zeros((n, width))
        self.col = np.full((n, width), 6, dtype=np.int64)  # 6: a padding column, dropped
        self.valid = np.zeros((n, width), dtype=bool)
        for i, sp in enumerate(specs):
            if not self.vec[i]:
                continue
            if sp.counter is not None:
                f = dec._sig_field(sp, sp.counter)
                self.has_c[i] = True
                self.c_shift[i], self.c_mask[i] = f.start, f.mask
                self.c_signed_half[i] = 1 << (f.length - 1) if f.signed else 0
                self.c_full[i] = 1 << f.length
            if sp.kind != "sample":
                continue
            self.node[i] = dec.node_index[sp.node]
            if sp.status is not None:
                f = dec._sig_field(sp, sp.status)
                self.has_s[i] = True
                self.s_shift[i], self.s_mask[i] = f.start, f.mask
                self.s_signed_half[i] = 1 << (f.length - 1) if f.signed else 0
                self.s_full[i] = 1 << f.length
            plan = dec._plans[sp.key]
            w = len(plan.cols)
            self.shift[i, :w], self.mask[i, :w] = plan.shift, plan.mask
            self.signed[i, :w], self.half[i, :w], self.full[i, :w] = plan.signed, plan.half, plan.full
            self.scale[i, :w], self.offset[i, :w] = plan.scale, plan.offset
            self.lo[i, :w], self.hi[i, :w], self.si[i, :w] = plan.lo, plan.hi, plan.si
            self.col[i, :w] = plan.cols
            self.valid[i, :w] = True
        self.any_signed = bool(self.signed.any())
        # the order in which the per-id path visits the ids (key order, GNSS motion after the
        # positions it pairs with): counts are made in it, so the log lines come in the same order
        order = [i for i in range(n) if self.vec[i] and specs[i].kind != "gnss_motion"]
        self.order = order + [i for i in range(n) if self.vec[i] and specs[i].kind == "gnss_motion"]
        self.others = [i for i in self.order if not self.sample[i]]
        self.ref = ref

    def _counts(self, p: np.ndarray, reason: str, what: np.ndarray | None = None) -> None:
        """Count ``reason`` per id over the frames of ids ``p`` (``what``: per-frame amounts)."""
        if p.shape[0] == 0:
            return
        per = np.bincount(p, weights=what, minlength=len(self.specs))
        ref = self.ref
        for i in self.order:
            k = int(per[i])
            if k:
                sp = self.specs[i]
                ref.count(sp.node, reason, k, detail=f"({sp.message.name})")

    def decode(
        self, s_idx: np.ndarray, s_ts: np.ndarray, s_len: np.ndarray, s_words: np.ndarray
    ) -> list | None:
        """Check and decode the chunk's frames of vectorisable ids (grouped by id, arrival order
        within; ``s_*`` as in :meth:`BatchDecoder.decode`); the pieces, or None (nothing done, no
        state touched) when any id's times are not simply in order on the current timeline."""
        dec, ref = self.dec, self.ref
        known = dec._known[s_idx]
        pos = dec._pos[s_idx]
        v = known & self.vec[pos]
        if not v.all():
            s_idx, s_ts, s_len, s_words, pos = s_idx[v], s_ts[v], s_len[v], s_words[v], pos[v]
        if s_idx.shape[0] == 0:
            return []
        ok_len = s_len == self.length[pos]
        fin = np.isfinite(s_ts)
        crc_ok = dec._crc_ok[s_idx]
        tl_ok = dec._tl_ok[s_idx]
        keep = ok_len & fin & crc_ok & tl_ok
        all_kept = bool(keep.all())
        if all_kept:
            idx, t, words, p = s_idx, s_ts, s_words, pos
        else:
            idx, t, words, p = s_idx[keep], s_ts[keep], s_words[keep], pos[keep]
        m = t.shape[0]
        # the ids' carried time and counter state (the per-frame decoder's _IdState objects)
        present = _distinct(pos).tolist()
        ids = ref._ids
        nspec = len(self.specs)
        last_ts = np.full(nspec, -np.inf)
        st_gen = np.zeros(nspec, dtype=np.int64)
        prev_c = np.full(nspec, -1, dtype=np.int64)
        prev_c_ts = np.zeros(nspec)
        states = {}
        for i in present:
            st = ids.get(self.specs[i].key)
            if st is not None:
                states[i] = st
                if st.last_ts is not None:
                    last_ts[i] = st.last_ts
                st_gen[i] = st.gen
                if st.last_counter is not None:
                    prev_c[i] = st.last_counter
                    prev_c_ts[i] = st.last_counter_ts
        if m:
            gen = dec._gen[idx]
            first = np.empty(m, dtype=bool)
            first[0] = True
            np.not_equal(p[1:], p[:-1], out=first[1:])
            back = np.empty(m, dtype=bool)
            back[0] = False
            np.less(t[1:], t[:-1], out=back[1:])
            back &= ~first
            if (
                back.any()
                or not np.array_equal(gen, st_gen[p])
                or bool(np.any(t[first] < last_ts[p[first]]))
            ):
                return None  # a time-order event somewhere: the per-id path
        # -- from here on the chunk is decoded here: count, update the state
        if not all_kept:
            self._counts(pos[~ok_len], "dlc")
            self._counts(pos[ok_len & ~fin], "bad_timestamp")
            self._counts(pos[ok_len & fin & ~crc_ok], "crc")  # crc_ok is True for ids without CRC
        for i in present:
            if i not in states:
                states[i] = ids[self.specs[i].key] = _IdState()
        if m == 0:
            return []
        last = np.empty(m, dtype=bool)
        last[-1] = True
        last[:-1] = first[1:]
        li = np.flatnonzero(last)
        for i, tt in zip(p[li].tolist(), t[li].tolist(), strict=True):
            st = states[i]
            st.last_ts, st.back_run = tt, 0
        hc = self.has_c[p]
        if hc.any():
            c = ((words >> self.c_shift[p]) & self.c_mask[p]).astype(np.int64)
            sh = self.c_signed_half[p]
            if sh.any():
                c = np.where((sh > 0) & (c >= sh), c - self.c_full[p], c)
            step = np.empty(m, dtype=np.int64)
            step[1:] = c[1:] - c[:-1]
            resync = np.empty(m, dtype=bool)
            resync[1:] = t[1:] - t[:-1] > self.timeout[p[1:]]
            fi = np.flatnonzero(first)
            pf = p[fi]
            has_prev = prev_c[pf] >= 0
            step[fi] = c[fi] - prev_c[pf]
            resync[fi] = ~has_prev | (t[fi] - prev_c_ts[pf] > self.timeout[pf])
            step %= COUNTER_MODULO
            for i, cc, tt in zip(p[li].tolist(), c[li].tolist(), t[li].tolist(), strict=True):
                if self.has_c[i]:
                    st = states[i]
                    st.last_counter, st.last_counter_ts = cc, tt
            live = hc & ~resync
            jump = live & (step > 1)
            repeat = live & (step == 0)
            if jump.any():
                self._counts(p[jump], "counter_jump")
                per = np.bincount(p[jump], weights=step[jump] - 1, minlength=nspec)
                for i in self.order:
                    if per[i]:
                        ref.counts[self.specs[i].node]["lost_frames"] += int(per[i])
            if repeat.any():
                self._counts(p[repeat], "counter_repeat")
                k = ~repeat
                idx, t, words, p = idx[k], t[k], words[k], p[k]
        if t.shape[0]:
            tmax = float(t.max())
            if ref.now is None or tmax > ref.now:
                ref.now = tmax
        return self._pieces(idx, t, words, p)

    def decode_compiled(self, fa: FrameArrays, s_idx: np.ndarray) -> list | None:
        """:meth:`decode` with its checks by the kernel ``ae_decode_checks`` (DLC, timestamp, CRC,
        frame-time verdicts, the time-order test, counters; edge/kernels/src/decode.c) and its
        samples by ``ae_decode_samples``, on the frames ``s_idx`` of ``fa`` (grouped by id, arrival
        order within); the ids' carried state goes in and out of the per-frame decoder's
        :class:`_IdState` objects."""
        dec, ref = self.dec, self.ref
        a, i64, u8, u64 = fast_ptr, np.int64, np.uint8, np.uint64
        nspec = len(self.specs)
        if not hasattr(self, "_k_check_fixed"):
            self._k_check_arr = (
                self.vec.astype(u8), np.ascontiguousarray(self.length, dtype=i64),
                np.ascontiguousarray(self.timeout, dtype=float), self.has_c.astype(u8),
            )
            vec, length, timeout, has_c = self._k_check_arr
            self._k_check_fixed = (
                nspec, a(vec, u8), a(length, i64), a(timeout), a(has_c, u8), a(self.c_shift, u64),
                a(self.c_mask, u64), a(self.c_signed_half, i64), a(self.c_full, i64),
            )
            self._k_state = (np.empty(nspec), np.empty(nspec, dtype=i64), np.empty(nspec, dtype=i64),
                             np.empty(nspec))
            self._k_result = (
                np.empty(nspec, dtype=u8), np.empty((nspec, 6), dtype=i64), np.empty(nspec, dtype=u8),
                np.empty(nspec), np.empty(nspec, dtype=i64),
            )
            self._k_check_out = (np.zeros(1), np.zeros(3, dtype=i64))
            self._k_check_ptrs = (
                *(a(x, x.dtype) for x in self._k_state), *(a(x, x.dtype) for x in self._k_result),
            )
            self._k_check_out_ptrs = tuple(a(x, x.dtype) for x in self._k_check_out)
        # the ids' carried time and counter state (the per-frame decoder's _IdState objects)
        last_ts, st_gen, prev_c, prev_c_ts = self._k_state
        ids = ref._ids
        state_of = [ids.get(sp.key) for sp in self.specs]
        last_ts[:] = [-np.inf if st is None or st.last_ts is None else st.last_ts for st in state_of]
        st_gen[:] = [0 if st is None else st.gen for st in state_of]
        counted = [st if st is not None and st.last_counter is not None else None for st in state_of]
        prev_c[:] = [-1 if st is None else st.last_counter for st in counted]
        prev_c_ts[:] = [0.0 if st is None else st.last_counter_ts for st in counted]
        ns = s_idx.shape[0]
        s_idx = np.ascontiguousarray(s_idx, dtype=i64)
        ts = np.ascontiguousarray(fa.ts, dtype=float)
        flen = np.ascontiguousarray(fa.length, dtype=i64)
        data = np.ascontiguousarray(fa.data, dtype=u8)
        keep = np.empty(ns, dtype=u8)
        o_idx, o_t = np.empty(ns, dtype=i64), np.empty(ns)
        o_words, o_p = np.empty(ns, dtype=u64), np.empty(ns, dtype=i64)
        self.dec._k_checks(
            ns, a(s_idx, i64), a(ts), a(flen, i64), a(data, u8), data.shape[1], a(dec._known, np.bool_),
            a(dec._pos, i64), a(dec._crc_ok, np.bool_), a(dec._tl_ok, np.bool_), a(dec._gen, i64),
            *self._k_check_fixed, *self._k_check_ptrs, a(keep, u8), a(o_idx, i64), a(o_t), a(o_words, u64),
            a(o_p, i64), *self._k_check_out_ptrs,
        )
        dout, out = self._k_check_out
        code, m = int(out[0]), int(out[1])
        if code == 2:
            return []
        if code == 1:
            return None  # a time-order event somewhere: the per-id path
        present, cnt, has_last, last_t, last_c = self._k_result
        cnt_l = cnt.tolist()
        any_k = cnt.any(axis=0).tolist()  # (the usual chunk has none of them: skip the loops)
        for k, reason in ((0, "dlc"), (1, "bad_timestamp"), (2, "crc")):
            if not any_k[k]:
                continue
            for i in self.order:
                if cnt_l[i][k]:
                    sp = self.specs[i]
                    ref.count(sp.node, reason, cnt_l[i][k], detail=f"({sp.message.name})")
        has_last_l, last_t_l, last_c_l = has_last.tolist(), last_t.tolist(), last_c.tolist()
        for i in np.flatnonzero(present).tolist():
            st = state_of[i]
            if st is None:
                st = ids[self.specs[i].key] = _IdState()
            if has_last_l[i]:
                st.last_ts, st.back_run = last_t_l[i], 0
                if self.has_c[i]:
                    st.last_counter, st.last_counter_ts = last_c_l[i], last_t_l[i]
        if not m and not has_last.any():
            return []
        if any_k[3]:
            for i in self.order:
                if cnt_l[i][3]:
                    sp = self.specs[i]
                    ref.count(sp.node, "counter_jump", cnt_l[i][3], detail=f"({sp.message.name})")
            for i in self.order:
                if cnt_l[i][4]:
                    ref.counts[self.specs[i].node]["lost_frames"] += cnt_l[i][4]
        if any_k[5]:
            for i in self.order:
                if cnt_l[i][5]:
                    sp = self.specs[i]
                    ref.count(sp.node, "counter_repeat", cnt_l[i][5], detail=f"({sp.message.name})")
        if m:
            tmax = float(dout[0])
            if ref.now is None or tmax > ref.now:
                ref.now = tmax
        idx, t, words, p = o_idx[:m], o_t[:m], o_words[:m], o_p[:m]
        return self._pieces(idx, t, words, p)

    def _pieces(self, idx: np.ndarray, t: np.ndarray, words: np.ndarray, p: np.ndarray) -> list:
        """The checked frames as decoded pieces: the sample frames first, then status and GNSS ones."""
        pieces = []
        smp = self.sample[p]
        if smp.all():
            piece = self._samples(idx, t, words, p)
        else:
            piece = self._samples(idx[smp], t[smp], words[smp], p[smp])
            o = ~smp
            pieces.extend(self._others(idx[o], t[o], words[o], p[o]))
        if piece is not None:
            pieces.insert(0, piece)
        return pieces

    def _others(self, idx: np.ndarray, t: np.ndarray, words: np.ndarray, p: np.ndarray) -> list:
        """Status and GNSS ids, one by one (few frames; the per-id rules of ``_decode_other``)."""
        out = []
        if not self.others:
            return out
        for i in self.others:
            lo, hi = np.searchsorted(p, [i, i + 1])
            if hi <= lo:
                continue
            piece = self.dec._decode_other(self.specs[i], idx[lo:hi], t[lo:hi], words[lo:hi])
            if piece is not None:
                out.append(piece)
        return out

    def _kernel_tables(self) -> None:
        """The stacked tables' addresses as the kernel ``ae_decode_samples`` takes them (taken once),
        and its count arrays (zeroed at each call)."""
        u8, i64, u64 = np.uint8, np.int64, np.uint64
        a = fast_ptr
        self._k_keep = tuple(x.astype(u8) for x in (self.signed, self.valid, self.has_s, self.has_c))
        signed, valid, has_s, has_c = self._k_keep
        self._k_tabs = (
            self.width, a(self.shift, u64), a(self.mask, u64), a(signed, u8), a(self.half, i64),
            a(self.full, i64), a(self.scale), a(self.offset), a(self.lo), a(self.hi), a(self.si),
            a(self.col, i64), a(valid, u8), a(has_s, u8), a(self.s_shift, u64), a(self.s_mask, u64),
            a(self.s_signed_half, i64), a(self.s_full, i64), a(has_c, u8), a(self.c_shift, u64),
            a(self.c_mask, u64), a(self.c_signed_half, i64), a(self.c_full, i64),
        )
        nspec, w = len(self.specs), self.width
        self._k_counts = (
            np.zeros(nspec * w, dtype=i64), np.zeros(nspec * w, dtype=i64), np.zeros(nspec, dtype=i64),
        )
        self._k_out = np.zeros(1, dtype=i64)
        self._k_count_ptrs = tuple(a(x, i64) for x in self._k_counts)
        self._k_out_ptr = a(self._k_out, i64)

    def _count_bad(self, per_nan: list, per_rng: list) -> None:
        """The NaN and out-of-range channel values of the sample kernel's per-cell counts (row-major
        (nspec, width)), counted per id and channel in the per-id path's order."""
        ref, w = self.ref, self.width
        for i in self.order:
            if not self.sample[i]:
                continue
            sp = self.specs[i]
            for j, ch in enumerate(sp.channels):
                nn, nr = per_nan[i * w + j], per_rng[i * w + j]
                if nn:
                    ref.count(sp.node, "nan", nn, detail=f"({sp.message.name}.{ch.signal.name})")
                if nr:
                    ref.count(sp.node, "out_of_range", nr, detail=f"({sp.message.name}.{ch.signal.name})")

    def _samples_compiled(self, idx: np.ndarray, t: np.ndarray, words: np.ndarray, p: np.ndarray) -> tuple:
        """:meth:`_samples` by the kernel ``ae_decode_samples`` (edge/kernels/src/decode.c): the same
        extraction, arithmetic and counts, one pass over the frames."""
        if not hasattr(self, "_k_tabs"):
            self._kernel_tables()
        ref = self.ref
        m = t.shape[0]
        a, i64, u64 = fast_ptr, np.int64, np.uint64
        words = np.ascontiguousarray(words, dtype=u64)
        p = np.ascontiguousarray(p, dtype=i64)
        vals = np.empty((m, 6))
        any_ok = np.empty(m, dtype=bool)
        status = np.empty(m, dtype=i64)
        counter = np.empty(m, dtype=i64)
        per_nan, per_rng, acc = self._k_counts
        for x in self._k_counts:
            x.fill(0)
        self.dec._k_samples(
            m, a(words, u64), a(p, i64), *self._k_tabs, a(vals), a(any_ok, np.bool_), *self._k_count_ptrs,
            a(status, i64), a(counter, i64), self._k_out_ptr,
        )
        if self._k_out[0]:
            self._count_bad(per_nan.tolist(), per_rng.tolist())
        acc_l = acc.tolist()
        for i in self.order:
            if acc_l[i]:
                ref.count(self.specs[i].node, "accepted", acc_l[i])
        if not any_ok.all():
            idx, t, p, vals = idx[any_ok], t[any_ok], p[any_ok], vals[any_ok]
            status, counter = status[any_ok], counter[any_ok]
        # 0 / -1 where a row has no status / counter: what the scatter in BatchDecoder.decode fills in
        self.dec._status_pieces.append((idx, status))
        self.dec._counter_pieces.append((idx, counter))
        return idx, t, self.node[p], vals, np.full(t.shape[0], np.nan)

    def _samples(self, idx: np.ndarray, t: np.ndarray, words: np.ndarray, p: np.ndarray) -> tuple | None:
        m = t.shape[0]
        if m == 0:
            return None
        if self.dec.compiled:
            return self._samples_compiled(idx, t, words, p)
        ref = self.ref
        raw = ((words[:, None] >> self.shift[p]) & self.mask[p]).astype(np.int64)
        if self.any_signed:
            raw = np.where(self.signed[p] & (raw >= self.half[p]), raw - self.full[p], raw)
        phys = raw * self.scale[p] + self.offset[p]
        bad_nan = np.isnan(phys)
        bad_rng = ((phys < self.lo[p]) | (phys > self.hi[p])) & ~bad_nan
        good = ~bad_nan & ~bad_rng
        if not good.all():
            w = self.width
            nspec = len(self.specs)
            cell = (p[:, None] * w + np.arange(w)).ravel()
            per_nan = np.bincount(cell[bad_nan.ravel()], minlength=nspec * w)
            per_rng = np.bincount(cell[bad_rng.ravel()], minlength=nspec * w)
            for i in self.order:
                if not self.sample[i]:
                    continue
                sp = self.specs[i]
                for j, ch in enumerate(sp.channels):
                    nn, nr = int(per_nan[i * w + j]), int(per_rng[i * w + j])
                    if nn:
                        ref.count(sp.node, "nan", nn, detail=f"({sp.message.name}.{ch.signal.name})")
                    if nr:
                        ref.count(sp.node, "out_of_range", nr, detail=f"({sp.message.name}.{ch.signal.name})")
        si = phys * self.si[p]
        good &= self.valid[p]
        vals = np.full((m, 7), np.nan)
        rows = np.broadcast_to(np.arange(m)[:, None], good.shape)
        vals[rows[good], self.col[p][good]] = si[good]
        vals = vals[:, :6]
        any_ok = good.any(axis=1)
        all_ok = bool(any_ok.all())
        pk = p if all_ok else p[any_ok]
        acc = np.bincount(pk, minlength=len(self.specs))
        for i in self.order:
            if acc[i]:
                ref.count(self.specs[i].node, "accepted", int(acc[i]))
        if not all_ok:
            idx, t, words, p, vals = idx[any_ok], t[any_ok], words[any_ok], p[any_ok], vals[any_ok]
        hs = self.has_s[p]
        if hs.any():
            st = _payload_field(words, p, self.s_shift, self.s_mask, self.s_signed_half, self.s_full)
            self.dec._status_pieces.append((idx[hs], st[hs]))
        hc = self.has_c[p]
        if hc.any():
            c = _payload_field(words, p, self.c_shift, self.c_mask, self.c_signed_half, self.c_full)
            self.dec._counter_pieces.append((idx[hc], c[hc]))
        return idx, t, self.node[p], vals, np.full(t.shape[0], np.nan)


_ID_FIELDS = operator.attrgetter("last_ts", "gen", "last_counter", "last_counter_ts")
_NO_STATE = _IdState()  # the state of an id the decoder has not seen (never changed)

# ae_decode_chunk's report (edge/kernels/src/decode_chunk.h): codes and the int64 header's fields
_FUSED_DONE, _FUSED_FALLBACK, _FUSED_NO_VEC, _FUSED_PARTIAL = 0, 1, 2, 3
(_R_CODE, _R_N_ERR, _R_N_REM, _R_TL_K, _R_N_S, _R_N_R, _R_N_U, _R_M, _R_ANY_CNT, _R_MS, _R_MO, _R_BAD,
 _R_M_A, _R_M_F, _R_FLAGGED, _R_REBASED, _R_MOTION) = range(17)
_R_ROWS = 20  # then 10 per row (present, has_last, last counter, 6 counts, accepted), 2 per node


class _FusedChunk:
    """The context of the fused kernel ``ae_decode_chunk`` for one :class:`BatchDecoder`: an int64
    array of slots (the addresses of the decoder's tables, of its persistent scratch and report
    arrays, and a few integers), filled once; the per-frame scratch grows with the largest chunk.
    The slot names are those of the C enum, in its order (edge/kernels/src/decode_chunk.h)."""

    SLOTS = (
        "NK", "KEYS", "SPEC_LEN", "SPEC_NODE", "SPEC_CRC0", "CRC_TABLE", "CRC_XOROUT",
        "NSPEC", "VEC", "LENGTH", "TIMEOUT", "HAS_C", "C_SHIFT", "C_MASK", "C_HALF", "C_FULL",
        "SAMPLE", "MOTION", "ROW_NODE",
        "W", "SHIFT", "MASK", "SIGNED", "HALF", "FULL", "SCALE", "OFFSET", "LO", "HI", "SI", "COL",
        "VALID", "HAS_S", "S_SHIFT", "S_MASK", "S_HALF", "S_FULL",
        "IDSTATE", "LAST_TS", "ST_GEN", "PREV_C", "PREV_C_TS",
        "PRESENT", "CNT", "HAS_LAST", "LAST_T", "LAST_C", "PER_NAN", "PER_RNG", "ACC", "COUNT",
        "NN", "ST_LAST", "ST_TIMEOUT", "ST_SEEN", "ST_PER",
        "TL_PRM",
        "MOT_W", "MOT_NF", "MOT_SHIFT", "MOT_MASK", "MOT_HALF", "MOT_FULL", "MOT_SCALE", "MOT_OFFSET",
        "MOT_LO", "MOT_HI", "MOT_MODE", "MOT_SPEED",
        "GATE_ON", *(f"G{k}" for k in range(29)),
        "CAP", "POS", "KNOWN", "KNOWN_LEN", "NODE_CODE", "CRC_OK", "USABLE", "TL_OK", "GEN", "S_IDX",
        "RARE", "UNK", "KEEP", "O_IDX", "O_T", "O_WORDS", "O_P", "SM_IDX", "SM_T", "SM_WORDS", "SM_P",
        "OT_IDX", "OT_T", "OT_WORDS", "OT_P", "VALS", "ANY_OK", "SM_STATUS", "SM_COUNTER", "PLACE",
        "A_COUNTER", "G_KEEP", "OT_SPEED", "OT_ITEM", "OT_F", "OT_BAD",
        "REP_I", "REP_F",
    )
    # per-frame scratch: (slot, dtype, values per frame)
    SCRATCH = (
        ("POS", np.int64, 1), ("KNOWN", np.uint8, 1), ("KNOWN_LEN", np.uint8, 1), ("NODE_CODE", np.int64, 1),
        ("CRC_OK", np.uint8, 1), ("USABLE", np.uint8, 1), ("TL_OK", np.uint8, 1), ("GEN", np.int64, 1),
        ("S_IDX", np.int64, 1), ("RARE", np.int64, 1), ("UNK", np.int64, 1), ("KEEP", np.uint8, 1),
        ("O_IDX", np.int64, 1), ("O_T", np.float64, 1), ("O_WORDS", np.uint64, 1), ("O_P", np.int64, 1),
        ("SM_IDX", np.int64, 1), ("SM_T", np.float64, 1), ("SM_WORDS", np.uint64, 1), ("SM_P", np.int64, 1),
        ("OT_IDX", np.int64, 1), ("OT_T", np.float64, 1), ("OT_WORDS", np.uint64, 1), ("OT_P", np.int64, 1),
        ("VALS", np.float64, 6), ("ANY_OK", np.uint8, 1), ("SM_STATUS", np.int64, 1),
        ("SM_COUNTER", np.int64, 1), ("PLACE", np.int64, 1), ("A_COUNTER", np.int64, 1),
        ("G_KEEP", np.uint8, 1), ("OT_SPEED", np.float64, 1), ("OT_ITEM", np.uint8, 1),
        ("OT_F", np.float64, len(GNSS_MOTION_FIELDS)), ("OT_BAD", np.uint8, 1),
    )

    def __init__(self, dec: BatchDecoder) -> None:
        self.fn = dec._k_chunk  # (its slot count checked when the decoder was built)
        self.slot = {name: i for i, name in enumerate(self.SLOTS)}
        self.ctx = np.zeros(len(self.SLOTS), dtype=np.int64)
        self.ctx_ptr = fast_ptr(self.ctx, np.int64)
        self._alive: dict[str, np.ndarray] = {}  # every array a slot points to, kept alive here
        ref, st = dec.ref, dec._stack
        u8, i64 = np.uint8, np.int64
        nspec, nn = len(st.specs), len(dec._k_names)
        self.nspec, self.nn = nspec, nn
        put = self.put
        put("NK", dec._keys.shape[0])
        for name, arr in (("KEYS", dec._keys), ("SPEC_LEN", dec._spec_len), ("SPEC_NODE", dec._spec_node),
                          ("SPEC_CRC0", dec._spec_crc0)):
            put(name, arr)
        put("CRC_TABLE", CRC8_TABLE.astype(u8))
        put("CRC_XOROUT", CRC8_XOROUT)
        put("NSPEC", nspec)
        motion = self._motion_tables(dec)
        for name, arr in (
            ("VEC", st.vec.astype(u8)), ("LENGTH", st.length.astype(i64)),
            ("TIMEOUT", st.timeout.astype(float)), ("HAS_C", st.has_c.astype(u8)),
            ("C_SHIFT", st.c_shift), ("C_MASK", st.c_mask),
            ("C_HALF", st.c_signed_half), ("C_FULL", st.c_full), ("SAMPLE", st.sample.astype(u8)),
            ("MOTION", motion), ("ROW_NODE", st.node),
            ("SHIFT", st.shift), ("MASK", st.mask), ("SIGNED", st.signed.astype(u8)), ("HALF", st.half),
            ("FULL", st.full), ("SCALE", st.scale), ("OFFSET", st.offset), ("LO", st.lo), ("HI", st.hi),
            ("SI", st.si), ("COL", st.col), ("VALID", st.valid.astype(u8)), ("HAS_S", st.has_s.astype(u8)),
            ("S_SHIFT", st.s_shift), ("S_MASK", st.s_mask), ("S_HALF", st.s_signed_half),
            ("S_FULL", st.s_full),
        ):
            put(name, arr)
        put("W", st.width)
        self.idstate = put("IDSTATE", np.zeros(nspec * 4))
        for name, dt in (("LAST_TS", float), ("ST_GEN", i64), ("PREV_C", i64), ("PREV_C_TS", float),
                         ("PRESENT", u8), ("HAS_LAST", u8), ("LAST_T", float), ("LAST_C", i64), ("ACC", i64)):
            put(name, np.zeros(nspec, dtype=dt))
        put("CNT", np.zeros(nspec * 6, dtype=i64))
        self.per_nan = put("PER_NAN", np.zeros(nspec * st.width, dtype=i64))
        self.per_rng = put("PER_RNG", np.zeros(nspec * st.width, dtype=i64))
        put("COUNT", np.zeros(nspec + 1, dtype=i64))
        put("NN", nn)
        self.st_last = put("ST_LAST", np.zeros(nn))
        put("ST_TIMEOUT", np.array([ref.timeouts.get(q, np.inf) for q in dec._k_names], dtype=float))
        put("ST_SEEN", np.zeros(nn, dtype=u8))
        put("ST_PER", np.zeros(nn, dtype=i64))
        put("TL_PRM", np.array([ref.timeline.lag, ref.timeline.lead], dtype=float))
        gate = ref.gate
        if not hasattr(gate, "_k_fn"):
            gate._kernel_tables()
        self.gate_on_slot = self.slot["GATE_ON"]
        for k, v in enumerate(gate._k_fixed):  # the gate's tables and state arrays (owned by the gate)
            self.ctx[self.slot[f"G{k}"]] = v
        self.rep_i = put("REP_I", np.zeros(_R_ROWS + 10 * nspec + 2 * nn, dtype=i64))
        self.rep_f = put("REP_F", np.zeros(2 + nspec + nn))
        self.detail = [f"({sp.message.name})" for sp in st.specs]
        self.has_c = st.has_c.tolist()
        self.keys = [sp.key for sp in st.specs]
        self.states: list[_IdState] = [_NO_STATE] * nspec  # (_NO_STATE: none in the decoder yet)
        self.missing = list(range(nspec))
        self.cap = 0
        self.codes = [0, 0, 0, 0]  # calls per report code (done, fallback, no sample id, partial)

    def _motion_tables(self, dec: BatchDecoder) -> np.ndarray:
        """The GNSS rows' checked fields for the kernel (``_decode_other``'s fields, layouts and
        limits); per row 1 for a GNSS motion row tabulated, 2 for one the kernel must leave to Python.
        Also the status rows' health signals as :meth:`BatchDecoder._others_fused` reads them."""
        st = dec._stack
        nspec, w = len(st.specs), len(GNSS_MOTION_FIELDS)
        motion = np.zeros(nspec, dtype=np.uint8)
        nf = np.zeros(nspec, dtype=np.int64)
        shift, mask = np.zeros((nspec, w), dtype=np.uint64), np.zeros((nspec, w), dtype=np.uint64)
        half, full = np.zeros((nspec, w), dtype=np.int64), np.zeros((nspec, w), dtype=np.int64)
        scale, offset = np.zeros((nspec, w)), np.zeros((nspec, w))
        lo, hi = np.full((nspec, w), -np.inf), np.full((nspec, w), np.inf)
        f_mode, f_speed = np.full(nspec, -1, dtype=np.int64), np.full(nspec, -1, dtype=np.int64)
        self.fields: dict[int, list[str]] = {}  # GNSS row -> its checked fields, in the kernel's order
        self.health: dict[int, list | None] = {}  # status row -> (name, start, mask, half, full, conversion)
        for i, sp in enumerate(st.specs):
            if not st.vec[i]:
                continue
            if sp.kind == "status":
                sigs = [g for g in sp.message.signals if g.name not in (sp.counter, "CRC")]
                fds = [_field(g) for g in sigs]
                ok = all(fd is not None and fd.length < 64 for fd in fds)  # (int64 as _raw gives it)
                self.health[i] = [
                    (g.name, fd.start, fd.mask, 1 << (fd.length - 1) if fd.signed else 0, 1 << fd.length,
                     g.conversion) for g, fd in zip(sigs, fds, strict=True)
                ] if ok else None
                continue
            if sp.kind not in ("gnss_motion", "gnss_position"):
                continue
            if sp.kind == "gnss_motion":
                motion[i] = 1
                names = [f for f in GNSS_MOTION_FIELDS if f in sp.limits]
            else:
                names = ["Latitude", "Longitude"]
            self.fields[i] = names
            nf[i] = len(names)
            for k, name in enumerate(names):
                fd = dec._sig_field(sp, name)
                shift[i, k], mask[i, k] = fd.start, fd.mask
                half[i, k] = 1 << (fd.length - 1) if fd.signed else 0
                full[i, k] = 1 << fd.length
                scale[i, k], offset[i, k] = fd.scale, fd.offset
                low, high = sp.limits[name]
                lo[i, k] = -np.inf if low is None else low
                hi[i, k] = np.inf if high is None else high
                if not (isinstance(fd.scale, float | int) and isinstance(fd.offset, float | int)):
                    motion[i] = 2  # (any GNSS row: the chunk goes the reference way)
            f_mode[i] = names.index("FixMode") if "FixMode" in names else -1
            f_speed[i] = names.index("Speed") if "Speed" in names else -1
        put = self.put
        put("MOT_W", w)
        for name, arr in (("MOT_NF", nf), ("MOT_SHIFT", shift), ("MOT_MASK", mask), ("MOT_HALF", half),
                          ("MOT_FULL", full), ("MOT_SCALE", scale), ("MOT_OFFSET", offset), ("MOT_LO", lo),
                          ("MOT_HI", hi), ("MOT_MODE", f_mode), ("MOT_SPEED", f_speed)):
            put(name, arr)
        return motion

    def put(self, name: str, value: Any) -> Any:
        """Set slot ``name``: an array's address (the array kept alive) or an integer."""
        if isinstance(value, np.ndarray):
            arr = np.ascontiguousarray(value)
            self._alive[name] = arr
            self.ctx[self.slot[name]] = fast_ptr(arr, arr.dtype)
            return arr
        self.ctx[self.slot[name]] = int(value)
        return value

    def grow(self, n: int) -> None:
        """Per-frame scratch for chunks of up to ``n`` frames (grown to at least twice the last)."""
        cap = min(max(n, 2 * self.cap, 512), max(n, STACKED_MAX_FRAMES))
        for name, dt, per in self.SCRATCH:
            setattr(self, name.lower(), self.put(name, np.zeros(cap * per, dtype=dt)))
        self.put("CAP", cap)
        self.cap = cap

    def pack_ids(self, ids: dict[int, _IdState]) -> None:
        """The ids' carried time and counter state, per row: the fields of its :class:`_IdState`
        (None as NaN; an id without a state yet as a fresh one), which the kernel reads as
        ``_StackedTables.decode_compiled`` packs them."""
        states = self.states
        if self.missing:
            for i in list(self.missing):
                sx = ids.get(self.keys[i])
                if sx is not None:
                    states[i] = sx
                    self.missing.remove(i)
        self.idstate[:] = list(chain.from_iterable(map(_ID_FIELDS, states)))


@cache
def _columns_fill_env() -> Any:
    """The compiled ``columns_fill`` when the environment wants the kernels (decided at first use,
    as a stage decides when it is built; ``_columns_fill_env.cache_clear()`` decides again), else None."""
    return _columns_fill(None)


def _columns_fill(compiled: bool | None) -> Any:
    """The compiled ``columns_fill`` (edge/kernels/src/columns.c) if ``kernels.wanted(compiled)``, else
    None; a build without it is refused (:func:`edge.kernels.extension`)."""
    return kernels.extension("columns_fill") if kernels.wanted(compiled) else None


def _arrays_from_columns_compiled(
    fill: Any, timestamp: list, arbitration_id: list, flags: list, data: list, read_stats: dict | None
) -> FrameArrays | None:
    """:func:`arrays_from_columns` in one C call on arrays allocated here; None where the C code
    declines (anything but the reader's own types: exact floats, ints, bytes/bytearray, one length)."""
    n = len(timestamp)
    ts = np.empty(n)
    key = np.empty(n, dtype=np.int64)
    length = np.empty(n, dtype=np.int64)
    payload = np.empty((n, 8), dtype=np.uint8)
    error = np.empty(n, dtype=bool)
    remote = np.empty(n, dtype=bool)
    args = (FLAG_EXTENDED, FLAG_ERROR, FLAG_REMOTE, EXTENDED_FLAG, ts, key, length)
    width = fill(timestamp, arbitration_id, flags, data, *args, payload, error, remote)
    if width is not None and width != 8:  # a longer (CAN FD) payload: rows of its width
        payload = np.empty((n, width), dtype=np.uint8)
        width = fill(timestamp, arbitration_id, flags, data, *args, payload, error, remote)
    if width is None:
        return None
    return FrameArrays(
        ts, key, length, payload, error, remote,
        read_stats or {"frames": n, "read_errors": 0, "malformed": 0, "error": None},
    )  # fmt: skip


def arrays_from_columns(
    timestamp: list[float],
    arbitration_id: list[int],
    flags: list[int],
    data: list[bytes | bytearray],
    read_stats: dict[str, Any] | None = None,
    *,
    compiled: bool | None = None,
) -> FrameArrays:
    """Frames given as columns (the live reader's :class:`edge.sources.bus.FrameColumns` lists: times,
    ids, ``FLAG_*`` bits, payloads) as :class:`FrameArrays`: the arrays :func:`arrays_from_messages`
    makes of the same frames, without a record per frame.

    With the compiled kernels (``compiled`` as :func:`edge.kernels.wanted`; None: the environment's
    choice, made at first use) one C call fills the arrays (~10 numpy calls here, whose fixed cost
    dominates a live block's conversion); lists holding anything but what the reader appends go
    through the numpy code below, the reference, which converts or raises as it always has."""
    fill = _columns_fill_env() if compiled is None else _columns_fill(compiled)
    if fill is not None:
        fa = _arrays_from_columns_compiled(fill, timestamp, arbitration_id, flags, data, read_stats)
        if fa is not None:
            return fa
    n = len(timestamp)
    lengths, payload = _payload_matrix(data)
    f = np.array(flags, dtype=np.int64).reshape(n)
    key = np.array(arbitration_id, dtype=np.int64).reshape(n)
    key |= np.where(f & FLAG_EXTENDED, EXTENDED_FLAG, 0)
    return FrameArrays(
        ts=np.array(timestamp, dtype=float).reshape(n),
        key=key,
        length=lengths,
        data=payload,
        error=(f & FLAG_ERROR) != 0,
        remote=(f & FLAG_REMOTE) != 0,
        read_stats=read_stats or {"frames": n, "read_errors": 0, "malformed": 0, "error": None},
    )
