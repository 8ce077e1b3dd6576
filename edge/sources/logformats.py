"""Log file formats parsed here, from their published layouts: Vector BLF and candump ``-L`` text.

No python-can internals: python-can's *public* readers (``can.BLFReader``,
``can.CanutilsLogReader``) are the reference these parsers are tested against, on python-can's own
test logs and on ours (``tests/pipeline/test_log_readers.py``); see ``docs/frame-io.md``.

**BLF** (Vector binary logging format, as python-can's ``BLFWriter`` and CANoe write it): a
144-byte-or-longer file header (``LOGG``, header size, ..., the measurement start as a Windows
``SYSTEMTIME`` in UTC) followed by objects. Every object starts with a 16-byte base header
(``LOBJ``, header size, header version, object size, object type) and is padded to a multiple of 4
bytes (``object size % 4`` padding bytes). Top-level objects are ``LOG_CONTAINER`` (type 10) holding
zlib-deflated (method 2) or stored (method 0) object streams; objects inside may continue from
one container into the next. Frame objects read: ``CAN_MESSAGE`` (1), ``CAN_MESSAGE2`` (86),
``CAN_ERROR_EXT`` (73), ``CAN_FD_MESSAGE`` (100), ``CAN_FD_MESSAGE_64`` (101); other object
types (markers, statistics ...) are skipped and counted. The object timestamp is in units of 10 µs
(flags 1) or 1 ns (flags 2) since the measurement start.

Damage is never a traceback and never silent: an object size smaller than its header (0
included), a bad signature, an unknown compression, a container or object that claims more bytes
than the file holds (a cut file, or a huge size) all raise :class:`LogFormatError` naming the
object number, the byte offset and the number of frames read before it; the streaming reader
yields those frames first.

**candump -L** lines ``(<sec>.<frac>) <iface> <id>#<data>`` with the forms ``<id>#R[<len>]``
(remote), ``<id>##<flags><data>`` (CAN FD) and an optional `` R``/`` T`` direction; 8-digit ids
are extended, ``CAN_ERR_FLAG`` with ``CAN_ERR_BUSERROR`` marks an error frame (as python-can reads
them). A line that is not such a frame is a :class:`MalformedLineError` (its 1-based line number and
the start of its text); the reader counts and skips it, since text lines cannot lose framing. An
unreadable last line without its newline is a cut file: :class:`LogFormatError`.
"""

from __future__ import annotations

import math
import re
import struct
import zlib
from collections.abc import Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import BinaryIO

import numpy as np

from edge.errors import SourceError
from edge.records import Frame

# --- BLF layout (Vector binlog; field layouts as documented by python-can's public writer output) ---
FILE_HEADER = struct.Struct("<4sLBBBBBBBBQQLL8H8H")
OBJ_BASE = struct.Struct("<4sHHLL")  # signature, header size, header version, object size, type
OBJ_V1 = struct.Struct("<LHHQ")  # flags, client index, object version, timestamp
OBJ_V2 = struct.Struct("<LBxHQ8x")  # flags, timestamp status, object version, timestamp, original ts
CONTAINER = struct.Struct("<H6xL4x")  # compression method, uncompressed size
CAN_MSG = struct.Struct("<HBBL8s")  # channel, flags, dlc, id, data
CAN_FD_MSG = struct.Struct("<HBBLLBBB5x64s")
CAN_FD_MSG_64 = struct.Struct("<BBBBLLLLLLLHBBL")
CAN_ERROR_EXT = struct.Struct("<HHLBBBxLLH2x8s")

BLF_CAN_MESSAGE = 1
BLF_LOG_CONTAINER = 10
BLF_CAN_ERROR_EXT = 73
BLF_CAN_MESSAGE2 = 86
BLF_CAN_FD_MESSAGE = 100
BLF_CAN_FD_MESSAGE_64 = 101
BLF_FRAME_TYPES = (
    BLF_CAN_MESSAGE,
    BLF_CAN_MESSAGE2,
    BLF_CAN_ERROR_EXT,
    BLF_CAN_FD_MESSAGE,
    BLF_CAN_FD_MESSAGE_64,
)
BLF_NO_COMPRESSION = 0
BLF_ZLIB = 2
BLF_EXT = 0x80000000
BLF_REMOTE = 0x80
BLF_TIME_TEN_MICS = 1
MAX_CONTAINER = 64 << 20  # bytes; BLF writers use ~128 KiB containers, so more is damage

CAN_ERR_FLAG = 0x20000000
CAN_ERR_BUSERROR = 0x00000080
_FD_LEN = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def _fd_len(dlc: int) -> int:
    """Payload length of a CAN FD DLC code (codes above 15 read as 64, as python-can reads them)."""
    return _FD_LEN[dlc] if dlc <= 15 else 64


class LogFormatError(SourceError):
    """A log is damaged at a known place; ``frames`` is how many frames were read before it."""

    def __init__(self, message: str, frames: int) -> None:
        super().__init__(message)
        self.frames = frames


def _systemtime_utc(st: tuple[int, ...]) -> float:
    """A BLF SYSTEMTIME (year, month, weekday, day, h, m, s, ms) as epoch seconds (UTC); 0 if unset."""
    try:
        return datetime(
            st[0], st[1], st[3], st[4], st[5], st[6], st[7] * 1000, tzinfo=timezone.utc
        ).timestamp()
    except ValueError:
        return 0.0


def blf_start(f: BinaryIO, path: Path) -> float:
    """Read the file header; the measurement start (epoch s). ``f`` is left at the first object."""
    raw = f.read(FILE_HEADER.size)
    if len(raw) < FILE_HEADER.size:
        raise LogFormatError(f"{path}: not a BLF file (only {len(raw)} bytes of a 144-byte header)", 0)
    head = FILE_HEADER.unpack(raw)
    if head[0] != b"LOGG":
        raise LogFormatError(f"{path}: not a BLF file (signature {head[0]!r}, expected b'LOGG')", 0)
    if head[1] < FILE_HEADER.size:
        raise LogFormatError(f"{path}: BLF header size {head[1]} is below 144 bytes", 0)
    rest = head[1] - FILE_HEADER.size
    if len(f.read(rest)) < rest:
        raise LogFormatError(f"{path}: BLF header cut short", 0)
    return _systemtime_utc(head[14:22])


class _BlfWalker:
    """Shared state of one walk: object numbering, counts and the error text's context."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.objects = 0  # objects seen, containers excluded (1-based numbers in messages)
        self.frames = 0
        self.skipped = 0  # non-frame objects (markers, statistics, ...)

    def fail(self, what: str, offset: int, where: str = "") -> LogFormatError:
        at = f"{where}byte {offset}" if offset >= 0 else where.rstrip(", ")
        text = f"{self.path}: BLF damaged at {at}: {what} (after {self.frames} frames)"
        return LogFormatError(text, self.frames)

    def containers(self, f: BinaryIO) -> Iterator[bytes]:
        """The decompressed payload of every top-level container, in file order."""
        n = 0
        while True:
            offset = f.tell()
            raw = f.read(OBJ_BASE.size)
            if not raw:
                return
            n += 1
            where = f"container {n}, "
            if len(raw) < OBJ_BASE.size:
                raise self.fail(
                    f"the file ends inside an object header ({len(raw)} of 16 bytes)", offset, where
                )
            sig, hsize, _, size, otype = OBJ_BASE.unpack(raw)
            if sig != b"LOBJ":
                raise self.fail(f"object signature {sig!r}, expected b'LOBJ'", offset, where)
            if size < OBJ_BASE.size + (CONTAINER.size if otype == BLF_LOG_CONTAINER else 0):
                raise self.fail(f"object size {size} is smaller than its header", offset, where)
            if size > MAX_CONTAINER:
                raise self.fail(f"object size {size} exceeds the {MAX_CONTAINER}-byte bound", offset, where)
            body = f.read(size - OBJ_BASE.size)
            if len(body) < size - OBJ_BASE.size:
                raise self.fail(
                    f"object claims {size} bytes but the file ends after {len(body) + OBJ_BASE.size}",
                    offset,
                    where,
                )
            f.read(size % 4)  # padding
            if otype != BLF_LOG_CONTAINER:
                self.skipped += 1
                continue
            method, _ = CONTAINER.unpack_from(body)
            payload = body[CONTAINER.size :]
            if method == BLF_ZLIB:
                try:
                    payload = zlib.decompress(payload)
                except zlib.error as exc:
                    raise self.fail(f"container does not inflate ({exc})", offset, where) from None
            elif method != BLF_NO_COMPRESSION:
                raise self.fail(f"unknown compression method {method}", offset, where)
            yield payload

    def objects_in(self, data: bytes, start: float, out: list[Frame]) -> int:
        """Parse whole objects of ``data`` into ``out``; returns the bytes consumed (the rest is the
        start of an object that continues in the next container)."""
        pos = 0
        n = len(data)
        while True:
            # objects are padded to 4 bytes: the next signature starts within 4 bytes (as python-can looks)
            if pos + OBJ_BASE.size > n:
                return pos
            if data[pos : pos + 4] != b"LOBJ":
                k = data.find(b"LOBJ", pos, pos + 8)
                if k < 0:
                    if n - pos < 8 and not data[pos:].strip(b"\0"):
                        return pos
                    raise self.fail(
                        "no object signature where the next object should start",
                        pos,
                        f"object {self.objects + 1}, decompressed ",
                    )
                pos = k
                if pos + OBJ_BASE.size > n:
                    return pos
            sig, hsize, hver, size, otype = OBJ_BASE.unpack_from(data, pos)
            number = self.objects + 1
            where = f"object {number}, decompressed "
            head = OBJ_BASE.size + (OBJ_V1.size if hver == 1 else OBJ_V2.size)
            if size < head or hsize < head:
                raise self.fail(
                    f"object size {size} (header {hsize}) is smaller than its {head}-byte header", pos, where
                )
            if pos + size > n:
                return pos  # continues in the next container (or the file is cut: see finish)
            self.objects += 1
            if hver == 1:
                flags, _, _, ts = OBJ_V1.unpack_from(data, pos + OBJ_BASE.size)
            elif hver == 2:
                flags, _, _, ts = OBJ_V2.unpack_from(data, pos + OBJ_BASE.size)
            else:
                raise self.fail(f"unknown object header version {hver}", pos, where)
            body = pos + hsize
            t = start + ts * (1e-5 if flags == BLF_TIME_TEN_MICS else 1e-9)
            frame = self._frame(otype, data, body, pos + size, size, hsize, t, where, pos)
            if frame is None:
                self.skipped += 1
            else:
                if frame.is_remote_frame:
                    frame.data = b""  # a remote frame carries no payload (python-can keeps none either)
                out.append(frame)
                self.frames += 1
            pos += size

    def _frame(
        self,
        otype: int,
        data: bytes,
        body: int,
        end: int,
        size: int,
        hsize: int,
        t: float,
        where: str,
        pos: int,
    ) -> Frame | None:
        if otype in (BLF_CAN_MESSAGE, BLF_CAN_MESSAGE2):
            if body + CAN_MSG.size > end:
                raise self._too_small(size, otype, pos, where)
            ch, fl, dlc, cid, payload = CAN_MSG.unpack_from(data, body)
            return Frame(
                t,
                cid & 0x1FFFFFFF,
                bool(cid & BLF_EXT),
                False,
                bool(fl & BLF_REMOTE),
                dlc,
                payload[:dlc],
                ch - 1,
            )
        if otype == BLF_CAN_ERROR_EXT:
            if body + CAN_ERROR_EXT.size > end:
                raise self._too_small(size, otype, pos, where)
            m = CAN_ERROR_EXT.unpack_from(data, body)
            return Frame(
                t, m[7] & 0x1FFFFFFF, bool(m[7] & BLF_EXT), True, False, m[5], m[9][: m[5]], m[0] - 1
            )
        if otype == BLF_CAN_FD_MESSAGE:
            if body + CAN_FD_MSG.size > end:
                raise self._too_small(size, otype, pos, where)
            ch, fl, dlc, cid, _, _, fdf, valid, payload = CAN_FD_MSG.unpack_from(data, body)
            return Frame(
                t,
                cid & 0x1FFFFFFF,
                bool(cid & BLF_EXT),
                False,
                bool(fl & BLF_REMOTE),
                _fd_len(dlc),
                payload[:valid],
                ch - 1,
                bool(fdf & 1),
                bool(fdf & 2),
                bool(fdf & 4),
            )
        if otype == BLF_CAN_FD_MESSAGE_64:
            if body + CAN_FD_MSG_64.size > end:
                raise self._too_small(size, otype, pos, where)
            m = CAN_FD_MSG_64.unpack_from(data, body)
            ch, dlc, valid, cid, fdf, ext_off = m[0], m[1], m[2], m[4], m[6], m[13]
            # a valid-bytes count beyond the object is zero-padded, as CANoe does (python-can issue 1905)
            room = (ext_off or size) - hsize - CAN_FD_MSG_64.size
            start = body + CAN_FD_MSG_64.size
            payload = data[start : start + max(0, min(valid, room))].ljust(valid, b"\0")
            return Frame(
                t,
                cid & 0x1FFFFFFF,
                bool(cid & BLF_EXT),
                False,
                bool(fdf & 0x10),
                _fd_len(dlc),
                payload,
                ch - 1,
                bool(fdf & 0x1000),
                bool(fdf & 0x2000),
                bool(fdf & 0x4000),
            )
        return None

    def _too_small(self, size: int, otype: int, pos: int, where: str) -> LogFormatError:
        return self.fail(f"object size {size} is too small for its type {otype}", pos, where)

    def finish(self, tail: bytes) -> None:
        """At the end of the file: left-over bytes mean an object was cut (or claimed too much)."""
        if len(tail) >= OBJ_BASE.size and tail[:4] == b"LOBJ":
            size = OBJ_BASE.unpack_from(tail)[3]
            raise self.fail(
                f"object {self.objects + 1} claims {size} bytes but only {len(tail)} remain (cut short?)",
                -1,
                "the end",
            )
        if tail.strip(b"\0"):
            raise self.fail(f"{len(tail)} stray bytes after the last object", -1, "the end")


def iter_blf(path: str | Path) -> Iterator[Frame]:
    """Stream a BLF file's frames; :class:`LogFormatError` at the first damage (after the frames before)."""
    path = Path(path)
    walker = _BlfWalker(path)
    with open(path, "rb") as f:
        start = blf_start(f, path)
        tail = b""
        for payload in walker.containers(f):
            data = tail + payload if tail else payload
            out: list[Frame] = []
            try:
                used = walker.objects_in(data, start, out)
            finally:
                yield from out
            tail = data[used:]
        walker.finish(tail)


def read_blf_blob(path: Path) -> tuple[float, bytes]:
    """The measurement start and the concatenated decompressed object stream (for the array reader)."""
    walker = _BlfWalker(path)
    with open(path, "rb") as f:
        start = blf_start(f, path)
        return start, b"".join(walker.containers(f))


def iter_blf_payloads(path: Path) -> tuple[float, Iterator[bytes]]:
    """The measurement start and the decompressed payload of each container in turn (the chunked
    array reader joins them as it goes; objects may span containers). Damage raises
    :class:`LogFormatError` from the iterator, where it is found."""
    f = open(path, "rb")  # noqa: SIM115 - closed by the generator below
    try:
        start = blf_start(f, path)
    except BaseException:
        f.close()
        raise

    def payloads() -> Iterator[bytes]:
        with f:
            yield from _BlfWalker(path).containers(f)

    return start, payloads()


BLF_V1_CAN = 48  # base header 16 + v1 header 16 + CAN_MESSAGE 16: python-can's and CANoe's usual object


def blf_uniform_columns(start: float, blob: bytes) -> dict[str, np.ndarray] | None:
    """Vectorised decode of a stream of only 48-byte v1 CAN_MESSAGE/CAN_MESSAGE2 data frames;
    None if the stream is anything else (then :func:`iter_blf` reads it object by object)."""
    if not blob or len(blob) % BLF_V1_CAN:
        return None
    rec = np.frombuffer(blob, dtype=np.uint8).reshape(-1, BLF_V1_CAN)
    head = (
        rec[:, :16]
        .copy()
        .view(
            np.dtype([("sig", "S4"), ("hsize", "<u2"), ("hver", "<u2"), ("osize", "<u4"), ("otype", "<u4")])
        )[:, 0]
    )
    if not (
        np.all(head["sig"] == b"LOBJ")
        and np.all(head["hver"] == 1)
        and np.all(head["hsize"] == 32)
        and np.all(head["osize"] == BLF_V1_CAN)
        and np.all(np.isin(head["otype"], (BLF_CAN_MESSAGE, BLF_CAN_MESSAGE2)))
    ):
        return None
    v1 = (
        rec[:, 16:32]
        .copy()
        .view(np.dtype([("flags", "<u4"), ("c", "<u2"), ("v", "<u2"), ("ts", "<u8")]))[:, 0]
    )
    msg = (
        rec[:, 32:40].copy().view(np.dtype([("ch", "<u2"), ("fl", "u1"), ("dlc", "u1"), ("id", "<u4")]))[:, 0]
    )
    if np.any(msg["fl"] & BLF_REMOTE) or np.any(msg["dlc"] > 8):
        return None  # remote frames and odd DLCs: the object-by-object reader
    factor = np.where(v1["flags"] == BLF_TIME_TEN_MICS, 1e-5, 1e-9)
    lengths = msg["dlc"].astype(np.int64)
    data = rec[:, 40:48].copy()
    data[np.arange(8)[None, :] >= lengths[:, None]] = 0  # bytes beyond the DLC are not frame data
    arb = msg["id"].astype(np.int64)
    return {
        "ts": start + v1["ts"].astype(np.float64) * factor,
        "id": arb & 0x1FFFFFFF,
        "ext": (arb & BLF_EXT) != 0,
        "length": lengths,
        "data": data,
    }


# --- candump -L -----------------------------------------------------------------------------------

_CANDUMP_LINE = re.compile(
    r"^\((?P<ts>\d+(?:\.\d+)?)\)\s+(?P<ch>\S+)\s+(?P<id>[0-9A-Fa-f]{1,8})#(?P<body>\S*)(?:\s+(?P<dir>[RrTt]))?$"
)
_HEX = re.compile(r"^(?:[0-9A-Fa-f]{2})*$")


class MalformedLineError(ValueError):
    """A text log line that is not a frame; ``line`` is its 1-based number."""

    def __init__(self, line: int, text: str, why: str) -> None:
        shown = text[:60] + ("..." if len(text) > 60 else "")
        super().__init__(f"line {line}: {why}: {shown!r}")
        self.line = line


def parse_candump_line(text: str, line: int) -> Frame:
    """One candump ``-L`` line as a :class:`Frame`; :class:`MalformedLineError` if it is not one."""
    m = _CANDUMP_LINE.match(text)
    if m is None:
        raise MalformedLineError(line, text, "not a candump -L frame")
    ts = float(m["ts"])
    if not math.isfinite(ts):
        raise MalformedLineError(line, text, "timestamp out of range")
    ident, body, ch_text = m["id"], m["body"], m["ch"]
    channel: str | int = int(ch_text) if ch_text.isdigit() else ch_text
    cid = int(ident, 16)
    ext = len(ident) > 3
    if ext and len(ident) != 8 or not ext and len(ident) != 3:
        raise MalformedLineError(line, text, "an id has 3 (standard) or 8 (extended) hex digits")
    fd = brs = esi = False
    if body.startswith("#"):
        if len(body) < 2 or body[1] not in "0123456789ABCDEFabcdef":
            raise MalformedLineError(line, text, "CAN FD frame without its flags digit")
        fd = True
        flags = int(body[1], 16)
        brs, esi = bool(flags & 1), bool(flags & 2)
        body = body[2:]
    if body[:1] in ("R", "r"):
        rest = body[1:]
        if rest and not rest.isdigit():
            raise MalformedLineError(line, text, "remote frame length is not a number")
        dlc = int(rest) if rest else 0
        return Frame(ts, cid & 0x1FFFFFFF, ext, False, True, dlc, b"", channel, fd, brs, esi)
    if not _HEX.match(body) or len(body) > (128 if fd else 16):
        raise MalformedLineError(line, text, "payload is not whole hex bytes (at most 8, 64 for FD)")
    data = bytes.fromhex(body)
    if cid & CAN_ERR_FLAG and cid & CAN_ERR_BUSERROR:
        # python-can's reading: the id and payload of an error frame are error class bits, not a frame
        return Frame(ts, 0, True, True, False, 0, b"", None)
    return Frame(ts, cid & 0x1FFFFFFF, ext, False, False, len(data), data, channel, fd, brs, esi)


def iter_candump(path: str | Path, malformed: list[MalformedLineError]) -> Iterator[Frame]:
    """Frames of a candump ``-L`` file; malformed lines are skipped and appended to ``malformed``.

    Blank lines are allowed. A file that is not text at all (NUL or undecodable bytes) is a
    :class:`LogFormatError`.
    """
    path = Path(path)
    frames = 0
    with open(path, "rb") as fh:
        for number, raw in enumerate(fh, start=1):
            try:
                text = raw.decode("ascii").strip()
            except UnicodeDecodeError:
                raise LogFormatError(
                    f"{path}: line {number} is not text: not a candump -L log (after {frames} frames)", frames
                ) from None
            if not text:
                continue
            try:
                frame = parse_candump_line(text, number)
            except MalformedLineError as exc:
                if not raw.endswith(b"\n"):
                    # the last line, unterminated and unreadable: the file was cut inside it
                    raise LogFormatError(
                        f"{path}: line {number}: the file ends inside this line (cut short?) "
                        f"(after {frames} frames)",
                        frames,
                    ) from None
                malformed.append(exc)
                continue
            frames += 1
            yield frame
