"""CAN frame sources: a live python-can bus (bounded, self-healing reader) and recorded logs.

* :func:`open_bus` builds any python-can interface from :class:`~edge.config.CanBusConfig`
  (socketcan/vcan on a gateway, ``virtual`` in tests, socketcand, slcan ...), with exact-id
  kernel filters when enabled, and turns every failure into a :class:`~edge.errors.SourceError`
  that says what to do.
* :class:`LiveFrameSource` reads the bus on a plain thread (not a ``can.Notifier``: its thread dies
  on the first recv error unless a listener handles it, and then spins -- see the ecosystem notes)
  into a bounded queue. Overflow is counted, bus errors are counted and logged and the bus is
  re-opened with exponential back-off; the thread never dies silently.
* :func:`read_log` iterates a ``.log`` (candump -L), ``.asc`` or ``.blf`` file with absolute
  timestamps as :class:`~edge.records.Frame` records: candump and BLF through this project's own
  parsers (:mod:`edge.sources.logformats`), ASC through python-can's public ``can.ASCReader``. Damage is a
  one-line error with the line or object number; a truncated or corrupt file yields the frames
  before the damage and a counted error; a malformed text line is counted and skipped.
  Timestamps are normalised to whole microseconds, the resolution of the text formats, so the same
  frames read from any of the three formats carry bit-identical timestamps. Caveat: python-can's
  ASC writer stores the measurement start ("Begin Triggerblock") to the millisecond only, so an
  ``.asc`` it wrote is absolute-exact only when its first frame sits on a whole millisecond;
  otherwise every timestamp is early by the first frame's sub-millisecond part (< 1 ms). (It also
  writes those milliseconds unpadded, which its reader misreads by up to 0.9 s: corrected here
  from the header text, see :func:`asc_start_correction`.)
* Live frames leave :class:`LiveFrameSource` as :class:`FrameColumns` (the reader thread's column
  lists, no record per frame: :meth:`LiveFrameSource.get_columns`) or as
  :class:`~edge.records.Frame` records built from them (:meth:`LiveFrameSource.get_batch`,
  :meth:`LiveFrameSource.get`): python-can is imported only by the frame-I/O modules (this one,
  :mod:`edge.sources.recorder`, the log writers).
* :func:`paced` replays frames either as fast as possible (``fast``: frame time only) or at the
  recorded pace (``recorded``: sleeps on the monotonic clock, like ``can.MessageSync``).
"""

from __future__ import annotations

import errno
import logging
import math
import re
import threading
import time
from collections import deque
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from edge.config import CanBusConfig
from edge.errors import SourceError
from edge.records import Frame
from edge.sources.logformats import LogFormatError, MalformedLineError, blf_start, iter_blf, iter_candump

# python-can is imported where a bus or an ASC reader is opened: a candump or BLF replay needs none of
# it (~0.1-0.2 s of start-up)
if TYPE_CHECKING:
    import can

log = logging.getLogger(__name__)

LOG_SUFFIXES = (".log", ".asc", ".blf")
MAX_IDLE_SKIP = 60.0  # s; recorded pacing collapses longer silences (as can.MessageSync's skip)


def _filters(frame_ids: Iterable[Any]) -> list[dict[str, Any]]:
    out = []
    for fid in frame_ids:
        if isinstance(fid, tuple):
            arb, ext = int(fid[0]), bool(fid[1])
        else:
            arb, ext = int(fid), int(fid) > 0x7FF
        out.append({"can_id": arb, "can_mask": 0x1FFFFFFF if ext else 0x7FF, "extended": ext})
    return out


def open_bus(can_cfg: CanBusConfig, frame_ids: list[int] | None = None) -> can.BusABC:
    """Open the configured python-can bus; ``frame_ids`` become exact-id filters if enabled.

    ``frame_ids`` items are ints (ids above 0x7FF are extended) or ``(id, is_extended)`` pairs.
    """
    import can
    kwargs: dict[str, Any] = dict(can_cfg.extra)
    kwargs.update(
        interface=can_cfg.interface,
        channel=can_cfg.channel,
        bitrate=can_cfg.bitrate,
        fd=can_cfg.fd,
        ignore_config=can_cfg.ignore_config,
    )
    if can_cfg.kernel_filters and frame_ids:
        kwargs["can_filters"] = _filters(frame_ids)
    where = f"interface {can_cfg.interface!r}, channel {can_cfg.channel!r}"
    try:
        return can.Bus(**kwargs)
    except (can.CanInterfaceNotImplementedError, NotImplementedError) as exc:
        raise SourceError(f"CAN {where}: interface not available here: {exc}") from exc
    except OSError as exc:
        if exc.errno == errno.EAFNOSUPPORT:
            raise SourceError(
                f"CAN {where}: this kernel has no SocketCAN (address family not supported); load the can "
                "and can_raw modules (and vcan for a virtual bus, see deploy/vcan-setup.sh) or use interface "
                "'virtual' for tests"
            ) from exc
        if exc.errno == errno.ENODEV:
            raise SourceError(
                f"CAN {where}: no such network device; create and bring it up first "
                "(e.g. deploy/vcan-setup.sh for vcan, or 'ip link set can0 up type can bitrate ...')"
            ) from exc
        raise SourceError(f"CAN {where}: cannot open: {exc}") from exc
    except (can.CanError, ValueError, TypeError, ImportError) as exc:
        raise SourceError(f"CAN {where}: cannot open: {exc}") from exc


def open_virtual_sender(channel: str) -> can.BusABC:
    """A sending end of python-can's in-process virtual bus ``channel`` that keeps the frames' own
    timestamps (the demo and the benches play simulated frames onto it)."""
    import can

    return can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)


# FrameColumns.flags bits (edge.decode.batch.arrays_from_columns reads the first three)
FLAG_EXTENDED = 1  # 29-bit identifier
FLAG_ERROR = 2  # error frame
FLAG_REMOTE = 4  # remote frame
FLAG_FD = 8  # CAN FD frame
FLAG_BRS = 16  # CAN FD bit rate switch
FLAG_ESI = 32  # CAN FD error state indicator


class FrameColumns:
    """Frames as columns, in arrival order: what the reader thread hands over, with no record per frame.

    One list per field: ``timestamp`` (s), ``arbitration_id``, ``flags`` (``FLAG_*`` bits), ``dlc``,
    ``data`` (the payloads, bytes-like, as python-can received them) and ``channel``. The vectorised
    path turns the lists into arrays in one go (:func:`edge.decode.batch.arrays_from_columns`);
    where a :class:`~edge.records.Frame` record is needed (frame by frame on a light bus, the
    recorder) :meth:`frame` / :meth:`frames` build it, equal to :func:`frame_from_message` of the
    same message. Iterating or indexing yields such Frames (new records each time: a change to one
    does not reach the columns).
    """

    __slots__ = ("timestamp", "arbitration_id", "flags", "dlc", "data", "channel")

    def __init__(self) -> None:
        self.timestamp: list[float] = []
        self.arbitration_id: list[int] = []
        self.flags: list[int] = []
        self.dlc: list[int] = []
        self.data: list[bytes | bytearray] = []
        self.channel: list[Any] = []

    def __len__(self) -> int:
        return len(self.timestamp)

    def append(self, msg: Any) -> None:
        """One python-can message (or anything with its attribute names) as a row."""
        self.timestamp.append(msg.timestamp)
        self.arbitration_id.append(msg.arbitration_id)
        self.flags.append(_flags_of(msg))
        self.dlc.append(msg.dlc)
        self.data.append(msg.data if msg.data is not None else b"")
        self.channel.append(msg.channel)

    def extend(self, other: FrameColumns) -> None:
        """Append ``other``'s rows (in place)."""
        self.timestamp.extend(other.timestamp)
        self.arbitration_id.extend(other.arbitration_id)
        self.flags.extend(other.flags)
        self.dlc.extend(other.dlc)
        self.data.extend(other.data)
        self.channel.extend(other.channel)

    def truncate(self, n: int) -> None:
        """Keep the first ``n`` rows (in place)."""
        for name in self.__slots__:
            del getattr(self, name)[n:]

    def tail(self, start: int) -> FrameColumns:
        """Rows ``start:`` as new columns."""
        out = FrameColumns()
        for name in self.__slots__:
            setattr(out, name, getattr(self, name)[start:])
        return out

    def frame(self, i: int) -> Frame:
        """Row ``i`` as a :class:`~edge.records.Frame` (as :func:`frame_from_message` builds it)."""
        f = self.flags[i]
        return Frame(
            self.timestamp[i],
            self.arbitration_id[i],
            bool(f & FLAG_EXTENDED),
            bool(f & FLAG_ERROR),
            bool(f & FLAG_REMOTE),
            self.dlc[i],
            bytes(self.data[i]),
            self.channel[i],
            bool(f & FLAG_FD),
            bool(f & FLAG_BRS),
            bool(f & FLAG_ESI),
        )

    def frames(self) -> list[Frame]:
        """Every row as a :class:`~edge.records.Frame`, in order."""
        bits = _FLAG_BITS
        rows = zip(
            self.timestamp, self.arbitration_id, self.flags, self.dlc, self.data, self.channel, strict=True
        )
        out = []
        add = out.append
        for ts, arb, f, dlc, d, ch in rows:
            ext, err, rem, fd, brs, esi = bits[f]
            add(Frame(ts, arb, ext, err, rem, dlc, bytes(d), ch, fd, brs, esi))
        return out

    def __getitem__(self, i: int) -> Frame:
        return self.frame(i)

    def __iter__(self) -> Iterator[Frame]:
        return iter(self.frames())

    @classmethod
    def of(cls, msgs: Iterable[Any]) -> FrameColumns:
        """Columns of python-can messages or :class:`~edge.records.Frame` records, in order."""
        out = cls()
        for m in msgs:
            out.append(m)
        return out


# flags -> (is_extended_id, is_error_frame, is_remote_frame, is_fd, bitrate_switch, error_state_indicator)
_FLAG_BITS = tuple(tuple(bool(f >> k & 1) for k in range(6)) for f in range(64))


def _flags_of(msg: Any) -> int:
    return (
        msg.is_extended_id
        | msg.is_error_frame << 1
        | msg.is_remote_frame << 2
        | msg.is_fd << 3
        | msg.bitrate_switch << 4
        | msg.error_state_indicator << 5
    )


READ_BATCH = 256  # frames the reader thread takes off the bus at most before handing them over
GET_BATCH = 4096  # frames get_batch hands the consumer at most in one call


class LiveFrameSource:
    """Reader thread: bus -> bounded queue, with counters; survives bus errors.

    The reader hands frames over in batches: after each frame it takes whatever else the bus already
    holds (``recv(0)``, up to ``read_batch``) and queues them as one :class:`FrameColumns` (each
    message's fields appended to column lists, no record per frame), so a loaded bus costs one queue
    operation per batch, not per frame, while a frame on a quiet bus is handed over at once. The
    queue is bounded in frames (``can.receive_queue``); frames that do not fit are dropped and
    counted. The consumer takes every queued batch at once, as columns (:meth:`get_columns`) or as
    Frame records (:meth:`get_batch`), or frame by frame (:meth:`get`). With a hold window
    (``get_columns(hold=...)``, from :meth:`edge.pipeline.Pipeline.hold_window`) the reader wakes
    the consumer only when a queued frame could make a block due (or the window's other limits are
    passed), so on a full bus the consumer wakes once per tick block instead of once per reader
    batch (docs/performance-live.md).
    """

    def __init__(
        self,
        can_cfg: CanBusConfig,
        frame_ids: list[int] | None = None,
        bus: can.BusABC | None = None,
        *,
        recv_timeout: float = 0.1,
        backoff: tuple[float, float] = (0.1, 5.0),
        read_batch: int = READ_BATCH,
    ) -> None:
        self.can_cfg = can_cfg
        self.frame_ids = frame_ids
        self.recv_timeout = recv_timeout
        self.backoff = backoff
        self.read_batch = max(1, int(read_batch))
        self._own_bus = bus is None
        self._bus: can.BusABC | None = bus if bus is not None else open_bus(can_cfg, frame_ids)
        self.capacity = max(1, int(can_cfg.receive_queue))  # frames
        self._queue: deque[FrameColumns] = deque()  # batches, oldest first (under _qlock)
        self._queued = 0  # frames in the queue (under _qlock)
        self._qlock = threading.Lock()
        self._ready = threading.Condition(self._qlock)  # the consumer waits here for a wake-up
        self._taken = threading.Condition(self._qlock)  # wait_taken waits here (reader progress)
        self._taken_waiters = 0  # under _qlock; the reader notifies only when someone waits
        self._queued_top = -math.inf  # latest finite frame time queued (under _qlock)
        self._hold: tuple[float, float, int] | None = None  # the consumer's hold window, see get_batch
        # consumer side of get(): the batch being handed out, and the next row of it
        self._local: FrameColumns | None = None
        self._local_at = 0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.counters = {
            "received": 0,
            "dropped": 0,
            "bus_errors": 0,
            "reopens": 0,
            "reopen_failures": 0,
            "idle_reopens": 0,
        }
        self.last_error: str | None = None
        self._last_drop_log = 0.0
        self._thread = threading.Thread(target=self._run, name="adhesion-can-rx", daemon=True)
        self._thread.start()

    # -- reader thread --------------------------------------------------------------------------

    def _run(self) -> None:
        delay = self.backoff[0]
        last_rx = time.monotonic()
        idle = self.can_cfg.idle_reopen
        while not self._stop.is_set():
            bus = self._bus
            if idle > 0 and bus is not None and self._own_bus and time.monotonic() - last_rx > idle:
                self.counters["idle_reopens"] += 1
                log.warning("no CAN frame for %.1f s: re-opening the bus", idle)
                self._shutdown_bus()
                last_rx = time.monotonic()
                continue
            if bus is None:
                try:
                    self._bus = open_bus(self.can_cfg, self.frame_ids)
                    self.counters["reopens"] += 1
                    if self._stop.is_set():  # close() gave up waiting while we were connecting
                        self._shutdown_bus()
                        break
                    log.warning("CAN bus re-opened after an error")
                except SourceError as exc:
                    self.counters["reopen_failures"] += 1
                    self.last_error = str(exc)
                    log.error("CAN bus re-open failed (retry in %.1f s): %s", delay, exc)
                    self._stop.wait(delay)
                    delay = min(2 * delay, self.backoff[1])
                continue
            try:
                msg = bus.recv(self.recv_timeout)
            except Exception as exc:  # any recv failure: count, log, recover; never end the thread
                if self._stop.is_set():
                    break
                self.counters["bus_errors"] += 1
                self.last_error = f"{type(exc).__name__}: {exc}"
                log.error("CAN receive error (%s); recovering in %.1f s", self.last_error, delay)
                if self._own_bus:
                    self._shutdown_bus()
                self._stop.wait(delay)
                delay = min(2 * delay, self.backoff[1])
                continue
            if msg is None:
                continue
            last_rx = time.monotonic()
            delay = self.backoff[0]
            # the frames go straight into column lists (no record per frame: FrameColumns)
            batch = FrameColumns()
            ts_add, id_add = batch.timestamp.append, batch.arbitration_id.append
            flags_add = batch.flags.append
            dlc_add, data_add, channel_add = batch.dlc.append, batch.data.append, batch.channel.append
            n, limit = 0, self.read_batch
            try:
                while True:
                    ts_add(msg.timestamp)
                    id_add(msg.arbitration_id)
                    flags_add(  # as _flags_of, inline: a call per frame costs
                        msg.is_extended_id
                        | msg.is_error_frame << 1
                        | msg.is_remote_frame << 2
                        | msg.is_fd << 3
                        | msg.bitrate_switch << 4
                        | msg.error_state_indicator << 5
                    )
                    dlc_add(msg.dlc)
                    data_add(msg.data if msg.data is not None else b"")
                    channel_add(msg.channel)
                    n += 1
                    if n >= limit:
                        break
                    msg = bus.recv(0.0)  # what the bus holds already; no waiting
                    if msg is None:
                        break
            except Exception as exc:  # the next blocking recv meets the error again and recovers
                log.debug("CAN receive while batching: %s", exc)
                batch.truncate(n)  # whole rows only
            self._offer(batch)

    def _offer(self, batch: FrameColumns) -> None:
        """Queue what fits of ``batch``; the rest is dropped (the newest frames) and counted. The
        consumer is woken unless its hold window says the queued frames cannot be due yet."""
        n = len(batch)
        with self._qlock:
            room = self.capacity - self._queued
            if room < n:
                batch.truncate(max(room, 0))
            kept = len(batch)
            if kept:
                top = self._queued_top
                for ts in batch.timestamp:
                    if ts > top:  # (a NaN time is never greater, as in Pipeline.feed_batch)
                        top = ts
                self._queued_top = top
                self._queue.append(batch)
                self._queued += kept
                if self._wake_due():
                    self._ready.notify()
        if kept:
            self.counters["received"] += kept
        lost = n - kept
        if lost:
            self.counters["dropped"] += lost
            now = time.monotonic()
            if now - self._last_drop_log > 10.0:
                self._last_drop_log = now
                log.warning("receive queue full: %d frames dropped so far", self.counters["dropped"])
        if self._taken_waiters:  # (read without the lock: a waiter checks the counters after joining)
            with self._qlock:
                self._taken.notify_all()

    def _shutdown_bus(self) -> None:
        with self._lock:
            bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as exc:  # a broken bus may fail to close; it is being replaced anyway
                log.debug("bus shutdown failed: %s", exc)

    # -- consumer side --------------------------------------------------------------------------

    def _wake_due(self) -> bool:
        """Is there a reason to hand the queued frames over now? (under _qlock, queue not empty)"""
        hold = self._hold
        if hold is None:
            return True
        lo, hi, max_frames = hold
        top = self._queued_top
        # half the queue at most: holding must never be the reason for a drop
        return not (lo <= top < hi) or self._queued >= min(max_frames, self.capacity // 2)

    def _take(self, timeout: float, max_frames: int = 1) -> FrameColumns | None:
        """Queued batches (at least one, then more up to about ``max_frames`` frames), waiting up to
        ``timeout`` s for a wake-up (any frame, or, with a hold window, a reason to hand over)."""
        with self._qlock:
            if not (self._queue and self._wake_due()) and timeout > 0:
                deadline = time.monotonic() + timeout
                while True:
                    left = deadline - time.monotonic()
                    if left <= 0 or not self._ready.wait(left):
                        break
                    if self._queue and self._wake_due():
                        break
            if not self._queue:
                return None
            out = self._queue.popleft()
            while self._queue and len(out) < max_frames:
                out.extend(self._queue.popleft())
            self._queued -= len(out)
            if not self._queue:
                self._queued_top = -math.inf
            return out

    def get(self, timeout: float) -> Frame | None:
        """Next frame, or None after ``timeout`` seconds without one."""
        if self._local is None:
            self._hold = None
            batch = self._take(timeout)
            if batch is None:
                return None
            self._local, self._local_at = batch, 0
        frame = self._local.frame(self._local_at)
        self._local_at += 1
        if self._local_at >= len(self._local):
            self._local = None
        return frame

    def get_columns(
        self, timeout: float, max_frames: int = GET_BATCH, hold: tuple[float, float, int] | None = None
    ) -> FrameColumns:
        """Every frame queued (up to about ``max_frames``), in arrival order, as the reader's columns
        (no record per frame; :meth:`edge.pipeline.Pipeline.feed_batch` takes them as they are);
        waits up to ``timeout`` seconds for the first; empty columns if none came.

        ``hold=(lo, hi, n)`` (the consumer's promise that it would only hold these frames anyway,
        :meth:`edge.pipeline.Pipeline.hold_window`): the wait goes on, up to ``timeout``, while
        every queued frame time is below ``hi``, the latest not below ``lo`` and fewer than ``n``
        frames are queued; the consumer then wakes once per block instead of once per reader
        batch. What has come is handed over at the timeout either way."""
        with self._qlock:
            self._hold = hold
        if self._local is not None:  # the rest of a batch get() was handing out comes first
            out = self._local.tail(self._local_at)
            self._local = None
            more = self._take(0.0, max_frames - len(out))
            if more is not None:
                out.extend(more)
            return out
        got = self._take(timeout, max_frames)
        return got if got is not None else FrameColumns()

    def get_batch(
        self, timeout: float, max_frames: int = GET_BATCH, hold: tuple[float, float, int] | None = None
    ) -> list[Frame]:
        """As :meth:`get_columns`, as :class:`~edge.records.Frame` records; [] if none came."""
        return self.get_columns(timeout, max_frames, hold).frames()

    def reader_cpu_time(self) -> float | None:
        """CPU seconds the reader thread has used so far (its pthread CPU clock, while it runs);
        None where the platform has no such clock (for the benchmarks)."""
        try:
            return time.clock_gettime(time.pthread_getcpuclockid(self._thread.ident))
        except (AttributeError, OSError, TypeError):
            return None

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def wait_taken(self, frames: int, timeout: float) -> bool:
        """Block until the reader has taken at least ``frames`` frames off the bus since it started
        (queued or dropped: ``received + dropped``), or ``timeout`` seconds have passed; True when
        it has. For harnesses and tools that must know the bus was read, without polling."""
        deadline = time.monotonic() + timeout
        with self._qlock:
            self._taken_waiters += 1
            try:
                while self.counters["received"] + self.counters["dropped"] < frames:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        return False
                    self._taken.wait(left)
                return True
            finally:
                self._taken_waiters -= 1

    def stats(self) -> dict[str, Any]:
        local = self._local
        return {
            **self.counters,
            "queued": self._queued + (len(local) - self._local_at if local is not None else 0),
            "alive": self.alive,
            "last_error": self.last_error,
        }

    def close(self) -> None:
        """Stop the reader first (join), then shut the bus down (the safe order)."""
        self._stop.set()
        self._thread.join(timeout=max(2.0, 5 * self.recv_timeout))
        if self._own_bus:
            self._shutdown_bus()

    def __enter__(self) -> LiveFrameSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_ASC_START = re.compile(r"^\s*(?:begin\s+triggerblock|date)\s+\w+\s+.*?\d{1,2}:\d{2}:\d{2}\.(\d+)", re.I)


def asc_start_correction(path: Path) -> float:
    """Seconds to add to python-can's absolute ASC timestamps of ``path`` (0.0 for CANoe files).

    python-can's ASCWriter prints the milliseconds of the measurement start without zero padding
    (1 ms -> ``"40.1"``), which its reader (a fraction of a second, ``%f``) takes for 100 ms, so
    absolute times come out up to 0.9 s late. CANoe always writes three digits; a 1- or 2-digit
    fraction can only be such a file. The reader takes the start from the first "Begin
    Triggerblock" line (else the "date" line); its fraction gives the error directly:
    ``int(f) / 1000 - int(f) / 10**len(f)``. Header text only, no reader internals.
    """
    found: str | None = None
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh):
            m = _ASC_START.match(line)
            if m:
                found = m.group(1)
                if line.lstrip().lower().startswith("begin"):
                    break
            if number > 200 and found is not None:
                break
    if found is None or len(found) >= 3:
        return 0.0
    return int(found) / 1000 - int(found) / 10 ** len(found)


_ASC_FRAME_LIKE = re.compile(r"^\s*(\S+)\s+(?:\d+\s+[0-9A-Fa-f]+x?\s+(?:Rx|Tx)\b|CANFD\s)", re.I)
_ASC_TIME = re.compile(r"^\d+\.\d+$")


def asc_unreadable_frame_lines(path: Path) -> list[MalformedLineError]:
    """Frame lines whose timestamp python-can's ASCReader cannot read (``nan``, ``inf``, ``1e3``...).

    The reader skips every line it does not recognise (comments, events, statistics), so such a
    frame would vanish silently; this scan finds lines shaped like a frame (``<time> <channel>
    <id> Rx|Tx`` or ``<time> CANFD``) whose time is not ``<digits>.<digits>``, to count them.
    """
    bad = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            m = _ASC_FRAME_LIKE.match(line)
            if m and not _ASC_TIME.match(m.group(1)):
                bad.append(MalformedLineError(number, line.strip(), "frame timestamp is not a number"))
    return bad


def frame_from_message(msg: can.Message, timestamp: float | None = None) -> Frame:
    """The neutral :class:`~edge.records.Frame` of a python-can message (the frame-I/O boundary)."""
    return Frame(
        msg.timestamp if timestamp is None else timestamp,
        msg.arbitration_id,
        msg.is_extended_id,
        msg.is_error_frame,
        msg.is_remote_frame,
        msg.dlc,
        bytes(msg.data) if msg.data is not None else b"",
        msg.channel,
        msg.is_fd,
        msg.bitrate_switch,
        msg.error_state_indicator,
    )


def _micro(ts: float) -> float:
    """Whole microseconds (the resolution of candump/ASC text, so all formats agree exactly);
    a non-finite timestamp passes unchanged for the decoder to count as ``bad_timestamp``."""
    return round(ts * 1e6) / 1e6 if math.isfinite(ts) else ts


MAX_LOGGED_MALFORMED = 5  # malformed lines logged one by one; the rest only counted


class LogFrames:
    """Iterator over a recorded log's :class:`~edge.records.Frame` s; ``stats`` counts what was read.

    ``stats``: ``frames`` read, ``read_errors`` (1 when the file is damaged: reading stopped there),
    ``malformed`` text lines skipped, ``error`` the first problem as one line (with its line or
    object number), ``skipped_objects`` (BLF objects that are not frames).
    """

    def __init__(self, path: str | Path, *, absolute_timestamps: bool = True) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in LOG_SUFFIXES:
            raise SourceError(
                f"{self.path}: unsupported log format {suffix!r} (use {', '.join(LOG_SUFFIXES)})"
            )
        if not self.path.is_file():
            raise SourceError(f"{self.path}: log file not found")
        self.absolute = absolute_timestamps
        self.stats: dict[str, Any] = {"frames": 0, "read_errors": 0, "malformed": 0, "error": None}
        self._malformed: list[MalformedLineError] = []
        self._reader: Any = None
        self._shift = 0.0
        try:
            if suffix == ".asc":
                import can

                # python-can's public ASCReader; relative_timestamp=False adds the measurement start
                try:
                    self._reader = can.ASCReader(str(self.path), relative_timestamp=not absolute_timestamps)
                except can.CanError as exc:
                    raise SourceError(f"{self.path}: cannot read log: {exc}") from exc
                self._shift = asc_start_correction(self.path) if absolute_timestamps else 0.0
                self._malformed.extend(asc_unreadable_frame_lines(self.path))
                self._it: Iterator[Any] | None = (frame_from_message(m) for m in self._reader)
            elif suffix == ".blf":
                with open(self.path, "rb") as fh:
                    blf_start(fh, self.path)  # a foreign or cut header is an error at open, not damage
                self._it = iter_blf(self.path)
            else:
                self._it = iter_candump(self.path, self._malformed)
        except (OSError, UnicodeError, ValueError) as exc:  # unreadable header etc.
            raise SourceError(f"{self.path}: cannot read log: {exc}") from exc
        self._t0: float | None = None

    def __iter__(self) -> LogFrames:
        return self

    def __next__(self) -> Frame:
        if self._it is None:
            raise StopIteration
        try:
            frame = next(self._it)
        except StopIteration:
            self._finish()
            raise
        except Exception as exc:  # damaged file: keep what we have, count and name the damage
            self.stats["read_errors"] += 1
            if isinstance(exc, LogFormatError):
                self.stats["error"] = str(exc)
            else:
                n = self.stats["frames"]
                self.stats["error"] = f"{self.path}: damaged after {n} frames ({type(exc).__name__}: {exc})"
            log.error("%s; stopping there", self.stats["error"])
            self._finish()
            raise StopIteration from None
        finally:
            if self._malformed:
                self._note_malformed()
        if not self.absolute and self._t0 is None and self.path.suffix.lower() != ".asc":
            self._t0 = frame.timestamp
        if self._t0 is not None:
            frame.timestamp -= self._t0
        ts = frame.timestamp + self._shift
        frame.timestamp = round(ts * 1e6) / 1e6 if math.isfinite(ts) else ts  # see _micro
        self.stats["frames"] += 1
        return frame

    def _note_malformed(self) -> None:
        while self._malformed:
            exc = self._malformed.pop(0)
            self.stats["malformed"] += 1
            if self.stats["error"] is None:
                self.stats["error"] = f"{self.path}: {exc}"
            if self.stats["malformed"] <= MAX_LOGGED_MALFORMED:
                log.error("%s: %s (skipped)", self.path, exc)

    def _finish(self) -> None:
        self._it = None
        self._note_malformed()
        if self._reader is not None:
            try:
                self._reader.stop()
            except Exception as exc:  # closing a damaged file must not mask the frames read
                log.debug("closing %s: %s", self.path, exc)


def read_log(path: str | Path, *, absolute_timestamps: bool = True) -> LogFrames:
    """Frames of a ``.log``/``.asc``/``.blf`` file (see :class:`LogFrames`); SourceError if unreadable."""
    return LogFrames(path, absolute_timestamps=absolute_timestamps)


def paced(
    frames: Iterable[Frame], pace: str = "fast", *, stop: threading.Event | None = None
) -> Iterator[Frame]:
    """Yield frames as fast as possible, or at the recorded pace (monotonic clock)."""
    if pace not in ("fast", "recorded"):
        raise ValueError(f"pace must be 'fast' or 'recorded', got {pace!r}")
    if pace == "fast":
        if stop is None:
            yield from frames
            return
        for msg in frames:
            if stop.is_set():
                return
            yield msg
        return
    t_start = time.monotonic()
    ts0: float | None = None
    shift = 0.0
    last_ts = None
    for msg in frames:
        if stop is not None and stop.is_set():
            return
        if ts0 is None:
            ts0 = last_ts = msg.timestamp
        if msg.timestamp - last_ts > MAX_IDLE_SKIP:
            shift += msg.timestamp - last_ts
        last_ts = max(last_ts, msg.timestamp)
        wait = (msg.timestamp - ts0 - shift) - (time.monotonic() - t_start)
        if wait > 0:
            if stop is not None:
                if stop.wait(wait):
                    return
            else:
                time.sleep(wait)
        yield msg
