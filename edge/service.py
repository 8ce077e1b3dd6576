"""The live edge service: CAN frames -> pipeline -> estimates/events -> store -> Zenoh.

One loop thread does everything in frame order (no locks in the data path)::

    frames = source.get_columns()   # LiveFrameSource: bounded queue, counted drops; all queued
    recorder.record(frame)          # black-box recorder, when enabled (each frame)
    estimates = pipeline.feed_batch(frames)   # decode -> align (chunked) -> estimator
    position  = tracker.tag()       # GNSS from CAN / gpsd / NMEA, with fix quality and age
    publisher.publish_estimates(...)   # rate-limited, DROP
    for event in detector.push(estimates, position):   # AdhesionEvent records
        store.put(event)            # committed before it is published (held in memory on a fault)
        publisher.publish_event(event)   # live put + acknowledged delivery

Housekeeping (status message, Zenoh reconnect and re-offer, store retention, systemd watchdog)
runs from the same loop, so a hung estimator stops feeding the watchdog and systemd restarts it.
Zenoh being unavailable never stops estimation or storage (see :mod:`edge.publish.publisher`); a storage
fault (locked file, full disk, I/O error) never stops estimation or publishing (see
:mod:`edge.publish.store`): the status message's ``store`` object and the systemd STATUS line show it.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any

from edge.events.detector import EventDetector
from edge.publish.publisher import ZenohPublisher, jsonable
from edge.publish.store import EventStore
from edge.records import AdhesionEstimate, AdhesionEvent
from edge.sources.gps import CanPositionSource, PositionTracker, make_position_source

log = logging.getLogger(__name__)


def sd_notify(message: str) -> bool:
    """Send one sd_notify datagram to $NOTIFY_SOCKET (no-op without systemd). Never raises."""
    addr = os.environ.get("NOTIFY_SOCKET")
    if not addr:
        return False
    if addr.startswith("@"):
        addr = "\0" + addr[1:]  # abstract namespace
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC) as sock:
            sock.connect(addr)
            sock.sendall(message.encode("utf-8"))
        return True
    except OSError as exc:
        log.debug("sd_notify(%s) failed: %s", message, exc)
        return False


def watchdog_interval() -> float | None:
    """Half of systemd's WatchdogSec for this process, or None when no watchdog is armed."""
    usec = os.environ.get("WATCHDOG_USEC")
    pid = os.environ.get("WATCHDOG_PID")
    if not usec or (pid and pid.isdigit() and int(pid) != os.getpid()):
        return None
    try:
        return max(0.05, int(usec) / 1e6 / 2.0)
    except ValueError:
        return None


def _open_frame_source(cfg, pipeline, bus=None):
    """The bounded reader thread on the configured bus, with the DBC's frame ids as (kernel) filters."""
    from edge.sources.bus import LiveFrameSource

    return LiveFrameSource(cfg.can, pipeline.decoder.frame_ids(), bus=bus)


class _EstimatorPending:
    """The pipeline's estimator while :meth:`EdgeService.start` opens the bus reader before designing
    the real one; nothing is estimated before ``start`` returns, so a call here is a bug."""

    def process(self, block):
        raise RuntimeError("the estimator is not built yet (EdgeService.start has not finished)")


class EdgeService:
    """Build with a config, :meth:`start`, then :meth:`run` until ``stop_event`` is set; :meth:`close`.

    ``pipeline`` defaults to ``edge.pipeline.Pipeline(cfg)``; ``frame_source`` to
    ``LiveFrameSource`` on ``cfg.can`` (or on ``bus`` if given). ``zenoh_overrides`` are
    ``insert_json5`` pairs on top of the JSON5 session file. ``store_path`` overrides ``cfg.store.path``.
    """

    def __init__(
        self,
        cfg,
        *,
        pipeline: Any = None,
        frame_source: Any = None,
        bus: Any = None,
        zenoh_overrides: dict[str, str] | None = None,
        store_path: str | Path | None = None,
        estimates_out: str | Path | None = None,
    ) -> None:
        self.cfg = cfg
        self._pipeline = pipeline
        self._frame_source = frame_source
        self._bus = bus
        self._zenoh_overrides = zenoh_overrides
        self._store_path = Path(store_path if store_path is not None else cfg.store.path)
        self._estimates_path = Path(estimates_out) if estimates_out else None
        self._estimates_fh = None
        self.pipeline: Any = None
        self.source: Any = None
        self.store: EventStore | None = None
        self.publisher: ZenohPublisher | None = None
        self.recorder: Any = None
        self.detector = EventDetector(cfg)
        self.position = None
        self.tracker: PositionTracker | None = None
        self.frames = 0
        self.estimates = 0
        self.frame_time: float | None = None
        self.last_estimates: dict[int, AdhesionEstimate] = {}
        self.events_emitted: list[AdhesionEvent] = []  # kept short; for the demo summary and tests
        self._t_status = 0.0
        self._t_prune = 0.0
        self._t_log = time.monotonic()
        self._t_watchdog = 0.0
        self._wd = watchdog_interval() if cfg.service.watchdog else None
        self._started = time.monotonic()
        self._closed = False
        self._store_ok = True

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        cfg = self.cfg
        if self._pipeline is None:
            from edge.decode import dbc_cache
            from edge.estimate import design_cache
            from edge.pipeline import Pipeline, make_estimator  # loads and checks the DBC

            design_cache.configure_from(cfg)  # the estimator's design from the cache: no scipy.linalg import
            dbc_cache.configure_from(cfg)  # the decoder's DBC layout from the cache: no cantools import
            # the bus reader starts as soon as the DBC gives the frame ids: frames wait in its bounded
            # queue (counted drops if it overflows) while the estimator is designed and the store and
            # Zenoh open, so start-up costs no frames; the estimator is in place before the loop runs
            self.pipeline = self._pipeline = Pipeline(cfg, estimator=_EstimatorPending())
            self.source = self._frame_source or _open_frame_source(cfg, self.pipeline, self._bus)
            self.pipeline.estimator = make_estimator(cfg)
        self.pipeline = self._pipeline
        st = cfg.store
        self.store = EventStore(self._store_path, retention_days=st.retention_days, max_events=st.max_events,
                                busy_timeout=st.busy_timeout, retry_interval=st.retry_interval,
                                pending_max=st.pending_max)
        self.position = make_position_source(cfg, lambda: getattr(self.pipeline, "latest_fix", None))
        self.tracker = PositionTracker(self.position, stale_after=cfg.gps.stale_after)
        self.publisher = ZenohPublisher(cfg, self.store, overrides=self._zenoh_overrides)
        self.publisher.start()  # failure is not fatal: it retries from the loop
        self._recover_open_events()
        if cfg.recorder.enabled:
            from edge.sources.recorder import FrameRecorder

            self.recorder = FrameRecorder(cfg.recorder, channel=str(cfg.can.channel))
        if self._estimates_path is not None:
            self._estimates_path.parent.mkdir(parents=True, exist_ok=True)
            self._estimates_fh = open(self._estimates_path, "w", encoding="utf-8")  # noqa: SIM115
        if self.source is None:
            self.source = self._frame_source or _open_frame_source(cfg, self.pipeline, self._bus)
        sd_notify("READY=1\nSTATUS=estimating")
        log.info("service ready: vehicle %s, store %s", cfg.zenoh.vehicle, self._store_path)

    def _recover_open_events(self) -> None:
        """Open events left by a previous run (crash, kill -9): adopt the newest, re-offer all."""
        assert self.store is not None and self.publisher is not None
        open_docs = self.store.open_events()
        for doc in open_docs[:-1]:
            # only one vehicle-level event can be open; older leftovers are closed as interrupted
            left = AdhesionEvent.from_dict(doc)
            self._emit_event(left.replace(state="closed", seq=left.seq + 1, end_time=left.last_time,
                                          end_position=left.last_position, close_reason="interrupted",
                                          recovered=True))
        if open_docs:
            restored = self.detector.restore(open_docs[-1])
            log.warning("recovered open event %s from the store", restored["event_id"])
            self._emit_event(restored)

    def run(self, stop_event: threading.Event, *, duration: float | None = None,
            idle_exit: float | None = None) -> None:
        """Process frames until ``stop_event`` (or ``duration`` s of wall time, or ``idle_exit`` s
        without frames after at least one frame)."""
        t_end = None if duration is None else time.monotonic() + duration
        last_frame = time.monotonic()
        # frames in batches (everything queued) through the chunked pipeline, where both offer it
        batched = hasattr(self.source, "get_batch") and hasattr(self.pipeline, "feed_batch")
        # while no block can be due the reader keeps the frames and the loop sleeps (one wake-up per
        # block, not per reader batch; docs/performance-live.md)
        hold_window = getattr(self.pipeline, "hold_window", None) if batched else None
        # the reader's columns as they are (no Frame record per frame), unless the recorder needs Frames
        take = getattr(self.source, "get_batch", None)
        if batched and self.recorder is None and hasattr(self.source, "get_columns"):
            take = self.source.get_columns
        while not stop_event.is_set():
            if batched:
                hold = hold_window() if hold_window is not None else None
                frames = take(0.05, hold=hold)
                msg = frames if len(frames) else None
            else:
                msg = self.source.get(0.05)
            now = time.monotonic()
            if msg is not None:
                last_frame = now
                if batched:
                    self.handle_frames(frames)
                else:
                    self.handle_frame(msg)
            elif idle_exit is not None and self.frames and now - last_frame > idle_exit:
                break
            self.housekeeping(now)
            if t_end is not None and now >= t_end:
                break

    def handle_frame(self, msg) -> list[AdhesionEstimate]:
        self.frames += 1
        self.frame_time = msg.timestamp
        if self.recorder is not None:
            self.recorder.record(msg)
        try:
            estimates = self.pipeline.feed(msg)
        except Exception:
            # a pipeline bug must be visible but must not stop the service; the frame is counted
            log.exception("pipeline failed on frame 0x%X", msg.arbitration_id)
            return []
        if isinstance(self.position, CanPositionSource):
            self.position.observe(msg.timestamp)
        if estimates:
            self.handle_estimates(estimates)
        return estimates

    def handle_frames(self, frames) -> list[AdhesionEstimate]:
        """A batch of frames (arrival order: a list of Frames, or the reader's
        :class:`~edge.sources.bus.FrameColumns`) through the chunked pipeline (``feed_batch``)."""
        if self.recorder is not None and not isinstance(frames, list):
            frames = list(frames)  # Frame records: the recorder rounds their times for the pipeline
        self.frames += len(frames)
        last_time = frames[-1].timestamp
        self.frame_time = last_time
        if self.recorder is not None:
            for msg in frames:
                self.recorder.record(msg)
            last_time = frames[-1].timestamp
        early: list[AdhesionEstimate] = []

        def emit(estimates: list[AdhesionEstimate], frame_time: float) -> None:
            # published as soon as the frame that made them is processed, not after the whole batch
            if isinstance(self.position, CanPositionSource):
                self.position.observe(frame_time)
            self.handle_estimates(estimates)
            early.extend(estimates)

        try:
            estimates = self.pipeline.feed_batch(frames, emit=emit)
        except Exception:
            # a pipeline bug must be visible but must not stop the service; the frames are counted
            log.exception("pipeline failed on a batch of %d frames", len(frames))
            return early
        if isinstance(self.position, CanPositionSource):
            self.position.observe(last_time)
        if estimates:
            self.handle_estimates(estimates)
        return early + estimates

    def handle_estimates(self, estimates: list[AdhesionEstimate]) -> None:
        assert self.tracker is not None and self.publisher is not None
        last = estimates[-1]
        self.tracker.advance(last.t, last.speed)
        pos = self.tracker.tag()
        self.estimates += len(estimates)
        for e in estimates:
            self.last_estimates[e.wheelset] = e
        if self._estimates_fh is not None:
            for e in estimates:
                self._estimates_fh.write(json.dumps(jsonable(e.as_dict())) + "\n")
        self.publisher.publish_estimates(estimates, pos)
        for doc in self.detector.push(estimates, pos):
            self._emit_event(doc)

    def _emit_event(self, event: AdhesionEvent) -> None:
        assert self.store is not None and self.publisher is not None
        try:
            self.store.put(event)  # committed first: a crash after this line loses nothing
        except Exception:  # a store fault is held in memory by the store; anything else is a bug
            log.exception("storing event %s failed; publishing it anyway", event.event_id)
        try:
            self.publisher.publish_event(event)
        except Exception:
            log.exception("publishing event %s failed; it stays in the store's 'to send' set",
                          event.event_id)
        self.events_emitted.append(event)
        del self.events_emitted[:-200]
        pos = event.start_position or {}
        log.info("event %s %s (class %s, worst mu %s) at %s, %s [%s]", event.event_id, event.state,
                 event.adhesion_class, _fmt(event.worst_mu), _fmt(pos.get("lat"), 6),
                 _fmt(pos.get("lon"), 6), pos.get("fix"))

    def housekeeping(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        if self._wd is not None and now - self._t_watchdog >= self._wd:
            self._t_watchdog = now
            sd_notify("WATCHDOG=1")
        if now - self._t_status >= self.cfg.zenoh.status_interval:
            self._t_status = now
            assert self.publisher is not None and self.store is not None
            ok = self.store.retry()
            if ok != self._store_ok:
                self._store_ok = ok
                sd_notify("STATUS=estimating" if ok else
                          f"STATUS=estimating; event store not writable ({self.store.last_error})")
            self.publisher.tick()
            self.publisher.publish_status(self.status())
        if now - self._t_log >= 30.0:
            self._t_log = now
            classes = " ".join(f"ws{ws}={e.adhesion_class.value}/{_fmt(e.mu, 2)}"
                               for ws, e in sorted(self.last_estimates.items()))
            log.info("frames %d, estimates %d [%s], events open %s, zenoh %s", self.frames, self.estimates,
                     classes or "-", (self.detector.open_event or {}).get("event_id", "none"),
                     "up" if self.publisher is not None and self.publisher.link_up() else "down")
        if now - self._t_prune >= 3600.0:
            self._t_prune = now
            assert self.store is not None
            n = self.store.prune()
            if n:
                log.info("store retention: removed %d old event(s)", n)

    def status(self) -> dict:
        def safe(fn):
            try:
                return fn()
            except Exception as exc:  # status must never take the service down
                return {"error": str(exc)}

        tag = self.tracker.tag() if self.tracker is not None else None
        return {
            "time": time.time(),
            "frame_time": self.frame_time,
            "uptime": time.monotonic() - self._started,
            "frames": self.frames,
            "estimates": self.estimates,
            "bus": safe(self.source.stats) if hasattr(self.source, "stats") else {},
            "decoder": safe(self.pipeline.stats) if hasattr(self.pipeline, "stats") else {},
            "gps": {**(self.position.state() if self.position is not None else {}), "position": tag},
            "estimator": {
                str(ws): {"t": e.t, "class": e.adhesion_class.value, "mu": e.mu, "quality": int(e.quality),
                          "confidence": e.confidence, "speed": e.speed}
                for ws, e in sorted(self.last_estimates.items())
            },
            "events": {**self.detector.counters,
                       "open": (self.detector.open_event or {}).get("event_id"),
                       "stored": safe(self.store.count) if self.store is not None else 0},
            "store": safe(self.store.health) if self.store is not None else {"writable": False},
            "recorder": safe(self.recorder.stats) if self.recorder is not None else {"enabled": False},
        }

    def finish(self) -> list[AdhesionEvent]:
        """End of a finite input (demo, tests): flush the pipeline and close the open event."""
        if self.pipeline is not None and hasattr(self.pipeline, "finish"):
            rest = self.pipeline.finish()
            if rest:
                self.handle_estimates(rest)
        docs = self.detector.finish()
        for doc in docs:
            self._emit_event(doc)
        return docs

    def close(self) -> None:
        """Orderly shutdown: frames stop, pending states are stored, Zenoh closes, STOPPING=1."""
        if self._closed:
            return
        self._closed = True
        sd_notify("STOPPING=1")
        for name, obj in (("frame source", self.source), ("recorder", self.recorder)):
            if obj is not None:
                try:
                    obj.close()
                except Exception as exc:
                    log.warning("closing the %s: %s", name, exc)
        if self.publisher is not None:
            with contextlib.suppress(Exception):  # a last status is nice to have, not required
                self.publisher.publish_status({**self.status(), "state": "stopping"})
            self.publisher.close()
        if self.position is not None:
            self.position.close()
        if self._estimates_fh is not None:
            self._estimates_fh.close()
        if self.store is not None:
            self.store.close()


def _fmt(x, nd: int = 3) -> str:
    return "-" if x is None else f"{x:.{nd}f}"
