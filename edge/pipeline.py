"""decode -> align -> estimate: the live path and log replay, in chunks or frame by frame.

Two ways through one :class:`Pipeline` (use one of them per instance):

* ``Pipeline.feed_batch(frames)`` -- the chunked path, used live (the reader thread hands over
  the frames that have arrived as column lists, :meth:`edge.sources.bus.LiveFrameSource.get_columns`,
  or as Frame records, ``get_batch``) and by
  ``replay`` (successive chunks of the log, :class:`edge.decode.batch.LogChunks`): the vectorised,
  resumable :class:`~edge.decode.batch.BatchDecoder` and :class:`~edge.align.ChunkAligner` carry
  their state from one chunk to the next, so any split of the frames gives the same items and ticks;
  the estimator runs as soon as at least ``align.block_ticks`` ticks are due. One vectorised call
  has a fixed cost, so on a light bus (fewer than :data:`VECTOR_MIN_FRAMES` frames per block) a
  live batch is taken frame by frame instead (the decoder state is shared and the open segment moves
  between the two aligners, so the results do not depend on the choice).
* ``Pipeline.feed(msg)`` -- the per-frame reference: the cantools
  :class:`~edge.decode.frame.FrameDecoder` per frame and the streaming :class:`~edge.align.Aligner`.

The ``edge.estimate.vehicle.VehicleEstimator`` is pure numerics and chunk-invariant, so both ways
give the same estimates (tested: bit-identical on the test logs, 1e-12 relative at worst).

``replay(path, cfg)`` runs a recorded log: chunked (``batch=True``, default; memory bounded by the
chunk, not by the log) or per frame (``batch=False`` or ``pace="recorded"``).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from edge.align import Aligner, ChunkAligner, concat_blocks
from edge.config import EdgeConfig
from edge.decode.batch import BatchDecoder, FrameArrays, LogChunks, arrays_from_columns, arrays_from_messages
from edge.decode.frame import FrameDecoder
from edge.errors import EdgeError
from edge.records import AdhesionEstimate, AlignedBlock, Frame, GnssFix
from edge.sources.bus import FrameColumns, paced, read_log

HOLD_MAX_FRAMES = 65536  # feed_batch decodes at the latest when it holds this many frames
# Frames per tick block from which one vectorised call per block is cheaper than frame-by-frame
# work: a vectorised decode + align call costs a fixed ~5-10 ms (hundreds of numpy calls) plus ~3 us
# a frame. Measured on the shared 2-core VM (docs/performance.md), CPU per frame, frame by frame /
# vectorised: 105 / 147 us at 120 frames per block, 71 / 80 at 204, 57 / 48 at 408. Below this (the
# default 6-node bus: ~120 frames per 10-tick block) frames are handled as they come, which also
# publishes sooner; a backlog of this many frames is always vectorised.
VECTOR_MIN_FRAMES = 300


class Estimator(Protocol):
    def process(self, block: AlignedBlock) -> list[AdhesionEstimate]: ...


def make_estimator(cfg: EdgeConfig, keep_series: bool = False) -> Estimator:
    """The VehicleEstimator (imported here, late, so decode/align import no numerics)."""
    try:
        from edge.estimate.vehicle import VehicleEstimator
    except ImportError as exc:
        raise EdgeError(f"the estimator (edge.estimate.vehicle) is not available: {exc}") from exc
    return VehicleEstimator(cfg, keep_series=keep_series)


class Pipeline:
    """``feed_batch`` chunks of frames (or ``feed`` single frames) as they arrive, ``finish`` at the end."""

    def __init__(
        self,
        cfg: EdgeConfig,
        *,
        keep_series: bool = False,
        estimator: Estimator | None = None,
        on_block: Callable[[AlignedBlock], None] | None = None,
    ) -> None:
        self.cfg = cfg
        self.decoder = FrameDecoder(cfg)
        self.aligner = Aligner(cfg)
        self.estimator = estimator if estimator is not None else make_estimator(cfg, keep_series)
        self.on_block = on_block
        self.latest_fix: GnssFix | None = None
        self.frames = 0
        self.ticks = 0
        self.estimates = 0
        self.block_ticks = cfg.align.block_ticks
        # Off by default: run the estimator as soon as the pending ticks reach one of its output instants
        # (absolute tick index a multiple of its stride), so an estimate is published when its tick is
        # due instead of up to block_ticks - 1 ticks later. The estimator is chunk-invariant only to
        # rounding (BLAS rounds a matrix product's rows differently for different row counts), and
        # moving the block boundaries changes the estimates' last bits (up to ~3e-12 relative on the
        # test logs) against the per-frame reference, so it is not the default.
        self.run_at_output_ticks = False
        self._out_stride = getattr(self.estimator, "stride", None)
        self._dt = cfg.align.step
        self._pending: list[AlignedBlock] = []
        self._pending_ticks = 0
        self._batch: BatchDecoder | None = None  # the chunked path, made on first use
        self._chunks: ChunkAligner | None = None
        # frames of feed_batch not yet decoded (less than a block), in arrival order: runs of Frame
        # records or of the reader's columns, each kind kept as it came (see _take_held)
        self._held: list[list[Frame] | FrameColumns] = []
        self._held_foreign: FrameColumns | None = None  # the last run while it is the caller's own
        self._held_n = 0
        self._held_max = -math.inf
        self.vector_min_frames = VECTOR_MIN_FRAMES
        self._mode = "frame"  # whose state is current: "frame" (decoder + Aligner) or "chunk"
        self._since_run = 0  # frames fed since the estimator last ran
        self._block_frames = 0  # frames fed between the last two estimator runs (the bus's rate)

    def feed_batch(
        self,
        frames: list[Frame] | FrameColumns | FrameArrays,
        emit: Callable[[list[AdhesionEstimate], float], None] | None = None,
    ) -> list[AdhesionEstimate]:
        """The chunked path: frames in arrival order (a list of Frames or the reader thread's
        :class:`~edge.sources.bus.FrameColumns` as it hands them over, or a log chunk); the
        estimates of the ticks that became due. On a full bus (the last block had
        ``vector_min_frames`` frames or more) or for a backlog that large, live frames are held
        until they make at least ``block_ticks`` ticks due (the estimator waits for those anyway,
        and one vectorised call has a fixed cost that tiny batches would pay again and again); then
        the held frames are decoded and aligned in one go, the state carried to the next call:
        columns become arrays directly (:func:`~edge.decode.batch.arrays_from_columns`), with no
        Frame record per frame. On a light bus the frames go through frame by frame (cheaper there,
        and a block is published as soon as its last frame arrives; columns give Frame records for
        that). A log chunk (:class:`FrameArrays`) is always vectorised. Columns handed over are
        kept as they are until processed (the reader never touches them again); they are not changed.

        ``emit(estimates, frame_time)``: estimates made frame by frame are handed to it as soon as the
        frame that made them is processed (not after the rest of the batch), with that frame's time;
        they are then not in the returned list."""
        if isinstance(frames, FrameArrays):
            self._use("chunk")
            if self._held:
                out = self._process(self._take_held())
                return out + self._process(frames)
            return self._process(frames)
        if not len(frames):
            return []
        columns = isinstance(frames, FrameColumns)
        if (
            not self._held
            and len(frames) < self.vector_min_frames
            and self._block_frames < self.vector_min_frames
        ):
            # a light bus: frame by frame is cheaper than a vectorised call per block, and sooner
            if self._mode != "frame":
                self._use("frame")
            out: list[AdhesionEstimate] = []
            for msg in frames.frames() if columns else frames:
                est = self._feed_one(msg)
                if not est:
                    continue
                if emit is not None:
                    emit(est, msg.timestamp)
                else:
                    out.extend(est)
            return out
        self._use("chunk")
        top = self._held_max
        if columns:
            for ts in frames.timestamp:
                if ts > top:  # (a NaN time is never greater: the decoder counts it)
                    top = ts
        else:
            for m in frames:
                if m.timestamp > top:
                    top = m.timestamp
        self._held_max = top
        self._hold(frames, columns)
        seg = self._chunks.seg if self._chunks is not None else None
        if (
            seg is not None
            and self._held_n < HOLD_MAX_FRAMES
            and math.isfinite(top)
            and abs(top - seg.now) <= self._chunks.p.reset_gap  # else a segment ends: at once
        ):
            p = self._chunks.p
            due = math.floor((top - p.latency) / p.dt) - seg.k_next + 1 + self._pending_ticks
            if due < self.block_ticks:
                return []
        return self._process(self._take_held())

    def _hold(self, frames: list[Frame] | FrameColumns, columns: bool) -> None:
        """Add ``frames`` to the held runs (one run per kind in a row). Columns are kept as handed
        over until a later run is added to them (then copied: the caller's object is not changed);
        a list is copied at once, as before."""
        held = self._held
        if held and isinstance(held[-1], FrameColumns) == columns:
            if held[-1] is self._held_foreign:
                held[-1] = held[-1].tail(0)
                self._held_foreign = None
            held[-1].extend(frames)
        elif columns:
            held.append(frames)
            self._held_foreign = frames
        else:
            held.append(list(frames))
        self._held_n += len(frames)

    def hold_window(self) -> tuple[float, float, int] | None:
        """Frame times between which the next frames would only be held by :meth:`feed_batch`
        (no block due yet), for :meth:`edge.sources.bus.LiveFrameSource.get_columns`'s ``hold``:
        ``(lo, hi, max_frames)``. While every frame that has come is below ``hi``, the latest not
        below ``lo`` and fewer than ``max_frames`` have come, feed_batch would hold them and return
        nothing, so the reader need not wake the consumer for them; the first frame at or past
        ``hi`` (the instant the next block falls due, taken a little early so as never to be late)
        wakes it. None (hand every batch over at once) on the frame-by-frame path, while the bus is
        light (the next small batch would go frame by frame), and when the estimator runs at its
        output ticks."""
        chunks = self._chunks
        if self._mode != "chunk" or chunks is None or chunks.seg is None or self.run_at_output_ticks:
            return None
        if not self._held and self._block_frames < self.vector_min_frames:
            return None
        seg, p = chunks.seg, chunks.p
        m = self.block_ticks - 1 + seg.k_next - self._pending_ticks  # due >= block_ticks from tick m
        hi = min(p.latency + m * p.dt - 1e-3 * p.dt, seg.now + p.reset_gap)
        return seg.now - p.reset_gap, hi, HOLD_MAX_FRAMES - self._held_n

    def _use(self, mode: str) -> None:
        """Hand the decode/align state to the per-frame or the chunked objects (the decoder state is
        shared: the batch decoder works on the per-frame decoder's counters, ids and guards)."""
        if mode == self._mode:
            return
        if self._batch is None:
            self._batch = BatchDecoder(self.cfg, ref=self.decoder)
            self._chunks = ChunkAligner(self.cfg)
        if mode == "chunk":
            block = self.aligner.pop_ready()  # ticks due and not yet gathered (see _feed_one)
            if block is not None:
                self._pending.append(block)
                self._pending_ticks += len(block)
            self._chunks.take_from(self.aligner)
        else:
            assert not self._held, "process the held frames first"
            self._chunks.give_to(self.aligner)
        self._mode = mode

    def _take_held(self) -> FrameArrays:
        """The held frames as one :class:`FrameArrays` (arrival order), and nothing held any more."""
        held, self._held, self._held_n = self._held, [], 0
        self._held_max = -math.inf
        self._held_foreign = None
        parts = [
            arrays_from_columns(h.timestamp, h.arbitration_id, h.flags, h.data)
            if isinstance(h, FrameColumns)
            else arrays_from_messages(h)
            for h in held
        ]
        return parts[0] if len(parts) == 1 else _concat_arrays(parts)

    def _process(self, fa: FrameArrays) -> list[AdhesionEstimate]:
        if not len(fa):
            return []
        if self._batch is None:
            self._batch = BatchDecoder(self.cfg, ref=self.decoder)
            self._chunks = ChunkAligner(self.cfg)
        self.frames += len(fa)
        self._since_run += len(fa)
        items = self._batch.decode(fa)
        if self.decoder.latest_fix is not None:
            self.latest_fix = self.decoder.latest_fix
        blocks = self._chunks.push(items.ts, items.node_idx, items.values, items.speed)
        if not blocks:
            return []
        self._pending.extend(blocks)
        self._pending_ticks += sum(len(b) for b in blocks)
        if self._pending_ticks < self.block_ticks and not self._has_output_tick(blocks[-1]):
            return []
        return self._run(self._take_pending())

    def _has_output_tick(self, block: AlignedBlock) -> bool:
        """Does ``block`` hold one of the estimator's output instants (then an estimate exists now)?"""
        stride = self._out_stride
        if not self.run_at_output_ticks or not stride or not len(block):
            return False
        if len(block) == 1:
            return round(float(block.t[0]) / self._dt) % stride == 0
        k = np.rint(np.asarray(block.t, dtype=float) / self._dt).astype(np.int64)
        return bool(np.any(k % stride == 0))

    def feed(self, msg: Frame) -> list[AdhesionEstimate]:
        """The per-frame path: one frame through the decoder and the streaming aligner."""
        if self._mode != "frame":
            out = self._process(self._take_held()) if self._held else []
            self._use("frame")
            return out + self._feed_one(msg)
        return self._feed_one(msg)

    def _feed_one(self, msg: Frame) -> list[AdhesionEstimate]:
        self.frames += 1
        self._since_run += 1
        item = self.decoder.decode(msg)
        if item is None:
            return []
        if isinstance(item, GnssFix):
            self.latest_fix = item
        self.aligner.push(item)
        # gather a few ticks per estimator call: its per-call cost dominates single ticks, and it is
        # chunk-invariant, so this changes only when estimates appear (at most block_ticks * step later).
        # The due ticks stay in the aligner until the block is full and are popped as one block (the
        # same values as one block per tick joined, without numpy arrays per tick and the join)
        ready = self.aligner.ready
        if not ready or (self._pending_ticks + ready < self.block_ticks and not self.run_at_output_ticks):
            return []
        block = self.aligner.pop_ready()
        self._pending.append(block)
        self._pending_ticks += len(block)
        if self._pending_ticks < self.block_ticks and not self._has_output_tick(block):
            return []
        return self._run(self._take_pending())

    def _take_pending(self) -> AlignedBlock | None:
        blocks, self._pending, self._pending_ticks = self._pending, [], 0
        return blocks[0] if len(blocks) == 1 else concat_blocks(blocks)

    def finish(self) -> list[AdhesionEstimate]:
        out = self._process(self._take_held()) if self._held else []
        if self._chunks is not None and self._mode == "chunk":
            self._pending.extend(self._chunks.flush())
        last = self.aligner.flush()
        if last is not None:
            self._pending.append(last)
        return out + self._run(self._take_pending())

    def _run(self, block: AlignedBlock | None) -> list[AdhesionEstimate]:
        if block is None or not len(block):
            return []
        self.ticks += len(block)
        self._block_frames, self._since_run = self._since_run, 0
        if self.on_block is not None:
            self.on_block(block)
        out = self.estimator.process(block)
        self.estimates += len(out)
        return out

    def stats(self) -> dict[str, Any]:
        return {
            "frames": self.frames,
            "ticks": self.ticks,
            "estimates": self.estimates,
            "decoder": self.decoder.stats(),
            "aligner": (self._chunks if self._mode == "chunk" else self.aligner).stats(),
        }


def _concat_arrays(parts: list[FrameArrays]) -> FrameArrays:
    """Successive :class:`FrameArrays` as one (payloads zero-padded to the widest)."""
    n = sum(len(p) for p in parts)
    width = max(p.data.shape[1] for p in parts)
    data = np.zeros((n, width), dtype=np.uint8)
    at = 0
    for p in parts:
        data[at : at + len(p), : p.data.shape[1]] = p.data
        at += len(p)
    return FrameArrays(
        ts=np.concatenate([p.ts for p in parts]),
        key=np.concatenate([p.key for p in parts]),
        length=np.concatenate([p.length for p in parts]),
        data=data,
        error=np.concatenate([p.error for p in parts]),
        remote=np.concatenate([p.remote for p in parts]),
        read_stats={"frames": n, "read_errors": 0, "malformed": 0, "error": None},
    )


@dataclass
class ReplayResult:
    estimates: list[AdhesionEstimate]
    stats: dict[str, Any]
    series: dict | None = None
    blocks: list[AlignedBlock] = field(default_factory=list)  # only with keep_blocks=True


def replay(
    path: str | Path,
    cfg: EdgeConfig,
    *,
    batch: bool = True,
    pace: str = "fast",
    keep_series: bool = False,
    estimator: Estimator | None = None,
    keep_blocks: bool = False,
    stop: threading.Event | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    on_estimates: Callable[[list[AdhesionEstimate]], None] | None = None,
    chunk_frames: int | None = None,
) -> ReplayResult:
    """Run a recorded ``.log``/``.asc``/``.blf`` through the pipeline (see the module doc).

    ``progress(done, None)`` is called as the work goes (frames so far). ``on_estimates(batch)``
    receives the estimates as they are made, and then ``ReplayResult.estimates`` stays empty (so a
    long log needs no memory for them). ``chunk_frames``: frames per chunk of the chunked path
    (default :data:`edge.decode.batch.CHUNK_FRAMES`).
    """
    if pace not in ("fast", "recorded"):
        raise EdgeError(f"pace must be 'fast' or 'recorded', got {pace!r}")
    est = estimator if estimator is not None else make_estimator(cfg, keep_series)
    blocks: list[AlignedBlock] = []
    estimates: list[AdhesionEstimate] = []
    sink = on_estimates if on_estimates is not None else estimates.extend
    pipe = Pipeline(cfg, estimator=est, on_block=blocks.append if keep_blocks else None)
    if batch and pace == "fast":
        chunks = LogChunks(path) if chunk_frames is None else LogChunks(path, chunk_frames)
        for fa in chunks:
            if stop is not None and stop.is_set():
                break
            out = pipe.feed_batch(fa)
            if out:
                sink(out)
            if progress is not None:
                progress(pipe.frames, None)
        read = chunks.read_stats
        path_name = "batch"
    else:
        frames = read_log(path)
        for msg in paced(frames, pace, stop=stop):
            out = pipe.feed(msg)
            if out:
                sink(out)
            if progress is not None and pipe.frames % 4096 == 0:
                progress(pipe.frames, None)
        read = frames.stats
        path_name = "per-frame"
    out = pipe.finish()
    if out:
        sink(out)
    stats = {"path": path_name, "read": read, **pipe.stats()}
    series = getattr(est, "series", None) if keep_series else None
    return ReplayResult(estimates=estimates, stats=stats, series=series, blocks=blocks)
