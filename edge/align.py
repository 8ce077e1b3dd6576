"""Fixed-step alignment of node samples onto one timeline of frame time.

Ticks are ``t_k = k * dt`` (``dt = cfg.align.step``, ``k`` an integer), so the grid depends on
nothing but the step. Everything below depends only on the items' timestamps and their arrival
order -- never on the wall clock -- so a live bus and a replayed log with the same frames give the
same ticks, and the vectorised :func:`align_arrays` gives the same ticks as the streaming
:class:`Aligner` (tested).

Rules (both paths):

* ``now`` is the newest item timestamp of the current *segment*. Tick ``k`` is emitted once
  ``k <= floor((now - latency) / dt)``; at the end (``flush``) up to ``floor(now / dt)``.
* A channel's value at ``t_k`` is interpolated linearly between the last sample at or before
  ``t_k`` and the first one after it, if that one is at most ``latency`` after ``t_k`` (so a tick
  never uses data it could not have had) and the two are at most ``hold_limit`` apart. Otherwise
  the nearer-side sample within ``hold_limit`` is held (``Quality.HELD``), else the channel is
  ``Quality.MISSING`` (its value is then the last one seen, or 0: finite, never NaN, so a
  consumer that ignores the flag is not poisoned; the flag says it is not to be trusted).
* An item at or before ``t_K + latency`` of the last emitted tick ``K`` is *late*: it could have
  changed a tick already emitted, so it is dropped and counted (keeps the paths identical).
* A silence of every source longer than ``reset_gap``, or time going backwards by more than
  ``reset_gap``, ends the segment: the remaining ticks are flushed and a new timeline starts at the
  new time with ``reset`` set on its first tick.
* A single node falling silent does *not* set ``reset``: its MISSING flags already tell the
  estimator which wheelsets must restart, and the others carry on untouched.
* Speed per tick: the last GNSS speed at or before ``t_k``, NaN when none or older than
  ``cfg.gps.stale_after``.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import Any

import numpy as np

from edge import kernels
from edge.config import EdgeConfig
from edge.kernels import ptr as fast_ptr
from edge.records import CHANNELS, AlignedBlock, DecodedFrame, GnssFix, Quality

HELD = int(Quality.HELD)
MISSING = int(Quality.MISSING)
PRUNE_AT = 64  # samples per channel before old ones are pruned


def _value_at(s: list[float], v: list[float], t: float, lat: float, hold: float) -> tuple[float, int]:
    j = bisect_right(s, t)
    has_prev = j > 0
    has_next = j < len(s) and s[j] <= t + lat
    if has_prev and has_next and s[j] - s[j - 1] <= hold:
        w = (t - s[j - 1]) / (s[j] - s[j - 1])
        return v[j - 1] + w * (v[j] - v[j - 1]), 0
    if has_prev and t - s[j - 1] <= hold:
        return v[j - 1], HELD
    if has_next and s[j] - t <= hold:
        return v[j], HELD
    return (v[j - 1] if has_prev else 0.0), MISSING


class _Params:
    def __init__(self, cfg: EdgeConfig) -> None:
        a = cfg.align
        self.dt = a.step
        self.latency = a.latency
        self.hold = a.hold_limit
        self.reset_gap = a.reset_gap
        self.stale_after = cfg.gps.stale_after
        self.nodes = [n.name for n in cfg.nodes]
        self.cols = {n.name: sorted(CHANNELS.index(ch) for ch in n.signals) for n in cfg.nodes}



def new_counters() -> dict[str, int]:
    """The aligner's event counters (one definition: the streaming and batch paths must agree)."""
    return dict.fromkeys(("ticks", "segments", "late", "late_channel", "time_backwards", "gaps", "resets"), 0)

class Aligner:
    """Streaming aligner: ``push`` decoded items, ``pop_ready`` the ticks that are due."""

    def __init__(self, cfg: EdgeConfig) -> None:
        self.p = _Params(cfg)
        self.counters = new_counters()
        self.active = False
        self._rows: list[tuple[float, dict[str, tuple[list[float], int]], float, bool]] = []

    def _start(self, ts: float) -> None:
        p = self.p
        self.k_first = self.k_next = math.ceil(ts / p.dt)
        self.now = ts
        self.samples: dict[str, dict[int, tuple[list[float], list[float]]]] = {
            n: {c: ([], []) for c in p.cols[n]} for n in p.nodes
        }
        self.speed_s: list[float] = []
        self.speed_v: list[float] = []
        self.first_tick = True
        self.active = True
        self.counters["segments"] += 1

    def push(self, item: DecodedFrame | GnssFix) -> None:
        p = self.p
        ts = float(item.timestamp)
        if not self.active:
            self._start(ts)
        elif ts > self.now + p.reset_gap or ts < self.now - p.reset_gap:
            self._emit_until(math.floor(self.now / p.dt))
            self.counters["time_backwards" if ts < self.now else "gaps"] += 1
            self._start(ts)
        else:
            k_last = self.k_next - 1
            if k_last >= self.k_first and ts <= k_last * p.dt + p.latency:
                self.counters["late"] += 1
                return
        if isinstance(item, GnssFix):
            sp = item.speed
            if sp is not None and math.isfinite(sp) and (not self.speed_s or ts >= self.speed_s[-1]):
                self.speed_s.append(ts)
                self.speed_v.append(float(sp))
        else:
            chans = self.samples.get(item.node)
            if chans is not None:
                for ch, val in item.values.items():
                    sv = chans.get(CHANNELS.index(ch))
                    if sv is None:
                        continue
                    s, v = sv
                    if s and ts < s[-1]:
                        self.counters["late_channel"] += 1
                        continue
                    s.append(ts)
                    v.append(val)
        if ts > self.now:
            self.now = ts
        self._emit_until(math.floor((self.now - p.latency) / p.dt))

    def _emit_until(self, k_end: int) -> None:
        p = self.p
        if k_end < self.k_next:
            return
        for k in range(self.k_next, k_end + 1):
            t = k * p.dt
            per_node: dict[str, tuple[list[float], int]] = {}
            reset = self.first_tick
            self.first_tick = False
            for n in p.nodes:
                row = [0.0] * 6
                q = 0
                for c, (s, v) in self.samples[n].items():
                    row[c], f = _value_at(s, v, t, p.latency, p.hold)
                    q |= f
                per_node[n] = (row, q)
            j = bisect_right(self.speed_s, t)
            speed = self.speed_v[j - 1] if j > 0 and t - self.speed_s[j - 1] <= p.stale_after else math.nan
            if reset:
                self.counters["resets"] += 1
            self._rows.append((t, per_node, speed, reset))
        self.counters["ticks"] += k_end + 1 - self.k_next
        self.k_next = k_end + 1
        self._prune(self.k_next * p.dt)

    def _prune(self, t_next: float) -> None:
        for chans in self.samples.values():
            for s, v in chans.values():
                if len(s) > PRUNE_AT:
                    cut = max(0, bisect_right(s, t_next) - 1)
                    if cut:
                        del s[:cut]
                        del v[:cut]
        if len(self.speed_s) > PRUNE_AT:
            cut = max(0, bisect_right(self.speed_s, t_next) - 1)
            del self.speed_s[:cut]
            del self.speed_v[:cut]

    @property
    def ready(self) -> int:
        """How many ticks are due and not yet popped (a caller gathering a block of ticks can pop them
        once, as one block, instead of one small block per tick)."""
        return len(self._rows)

    def pop_ready(self) -> AlignedBlock | None:
        """All ticks emitted since the last call, as one block (None if there are none)."""
        if not self._rows:
            return None
        rows, self._rows = self._rows, []
        return _rows_to_block(rows, self.p.nodes)

    def flush(self) -> AlignedBlock | None:
        """End of input: emit the remaining ticks of the segment (up to the newest frame time)."""
        if self.active:
            self._emit_until(math.floor(self.now / self.p.dt))
            self.active = False
        return self.pop_ready()

    def stats(self) -> dict[str, int]:
        return dict(self.counters)


def _rows_to_block(rows: list, nodes: list[str]) -> AlignedBlock:
    t = np.array([r[0] for r in rows], dtype=float)
    data = {n: np.array([r[1][n][0] for r in rows], dtype=float).reshape(len(rows), 6) for n in nodes}
    quality = {n: np.array([r[1][n][1] for r in rows], dtype=np.uint8) for n in nodes}
    speed = np.array([r[2] for r in rows], dtype=float)
    reset = np.array([r[3] for r in rows], dtype=bool)
    return AlignedBlock(t=t, data=data, quality=quality, speed=speed, reset=reset)


def concat_blocks(blocks: list[AlignedBlock]) -> AlignedBlock | None:
    """Join consecutive blocks into one (None for an empty list)."""
    blocks = [b for b in blocks if b is not None and len(b)]
    if not blocks:
        return None
    nodes = list(blocks[0].data)
    return AlignedBlock(
        t=np.concatenate([b.t for b in blocks]),
        data={n: np.concatenate([b.data[n] for b in blocks]) for n in nodes},
        quality={n: np.concatenate([b.quality[n] for b in blocks]) for n in nodes},
        speed=np.concatenate([b.speed for b in blocks]),
        reset=np.concatenate([b.reset for b in blocks]),
    )


# ------------------------------------------------------------------------------------------------
# Vectorised path


def _segments(ts: np.ndarray, gap: float, now0: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Segment start flags and the in-segment running max before each item (``now`` at arrival).

    ``now0``: the running max of the segment still open before these items (None: none is open)."""
    m = ts.shape[0]
    starts = np.zeros(m, dtype=bool)
    prev_max = np.empty(m)
    if m == 0:
        return starts, prev_max
    if now0 is None:
        cm = np.maximum.accumulate(ts)
        prev_max[0] = ts[0]
        starts[0] = True
    else:
        cm = np.maximum(np.maximum.accumulate(ts), now0)
        prev_max[0] = now0
    prev_max[1:] = cm[:-1]
    backwards = ts < prev_max - gap
    if not backwards.any():
        # forward gaps start at a new maximum, so the global running max is the in-segment one
        starts |= ts > prev_max + gap
        return starts, prev_max
    now = ts[0] if now0 is None else now0
    for i in range(0 if now0 is not None else 1, m):  # rare: a clock went backwards; the max restarts
        x = ts[i]
        prev_max[i] = now
        if x > now + gap or x < now - gap:
            starts[i] = True
            now = x
        elif x > now:
            now = x
    return starts, prev_max


def _values_at(
    s: np.ndarray, v: np.ndarray, t: np.ndarray, lat: float, hold: float
) -> tuple[np.ndarray, np.ndarray]:
    n = s.shape[0]
    out = np.zeros(t.shape[0])
    flag = np.full(t.shape[0], MISSING, dtype=np.uint8)
    if n == 0:
        return out, flag
    j = np.searchsorted(s, t, side="right")
    has_prev = j > 0
    jp = np.maximum(j - 1, 0)
    jn = np.minimum(j, n - 1)
    has_next = (j < n) & (s[jn] <= t + lat)
    s0, s1, v0, v1 = s[jp], s[jn], v[jp], v[jn]
    interp = has_prev & has_next & (s1 - s0 <= hold)
    hold_prev = ~interp & has_prev & (t - s0 <= hold)
    hold_next = ~interp & ~hold_prev & has_next & (s1 - t <= hold)
    missing = ~(interp | hold_prev | hold_next)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = (t - s0) / (s1 - s0)
        lin = v0 + w * (v1 - v0)
    out[interp] = lin[interp]
    out[hold_prev] = v0[hold_prev]
    out[hold_next] = v1[hold_next]
    out[missing & has_prev] = v0[missing & has_prev]
    flag[interp] = 0
    flag[hold_prev | hold_next] = HELD
    return out, flag


def _weights(s: np.ndarray, t: np.ndarray, lat: float, hold: float) -> tuple:
    """The part of :func:`_values_at` that depends on the sample times only (shared by the channels
    of one message, which have the same times)."""
    n = s.shape[0]
    j = np.searchsorted(s, t, side="right")
    has_prev = j > 0
    jp = np.maximum(j - 1, 0)
    jn = np.minimum(j, n - 1)
    s0, s1 = s[jp], s[jn]
    has_next = (j < n) & (s1 <= t + lat)
    interp = has_prev & has_next & (s1 - s0 <= hold)
    hold_prev = ~interp & has_prev & (t - s0 <= hold)
    hold_next = ~interp & ~hold_prev & has_next & (s1 - t <= hold)
    from_prev = hold_prev | (~(interp | hold_prev | hold_next) & has_prev)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = (t - s0) / (s1 - s0)
    flag = np.full(t.shape[0], MISSING, dtype=np.uint8)
    flag[interp] = 0
    flag[hold_prev | hold_next] = HELD
    return jp, jn, interp, from_prev, hold_next, w, flag


def _apply(v: np.ndarray, wts: tuple) -> np.ndarray:
    """Values at the ticks from :func:`_weights` (the same arithmetic as :func:`_values_at`)."""
    jp, jn, interp, from_prev, hold_next, w, _ = wts
    v0, v1 = v[jp], v[jn]
    out = np.zeros(jp.shape[0])
    with np.errstate(invalid="ignore"):  # w is inf/NaN where the two samples coincide (not used there)
        out[interp] = (v0 + w * (v1 - v0))[interp]
    out[from_prev] = v0[from_prev]
    out[hold_next] = v1[hold_next]
    return out


def align_arrays(
    cfg: EdgeConfig, ts: np.ndarray, node_idx: np.ndarray, values: np.ndarray, speed: np.ndarray
) -> tuple[list[AlignedBlock], dict[str, int]]:
    """Vectorised equivalent of pushing every item into an :class:`Aligner` and flushing.

    ``ts`` (M,) item timestamps in arrival order; ``node_idx`` (M,) index into ``cfg.nodes``
    (-1 for a GNSS fix); ``values`` (M, 6) channel values, NaN where the item has no value;
    ``speed`` (M,) GNSS speed, NaN where none. Returns one block per segment and the counters.
    """
    p = _Params(cfg)
    dt, lat = p.dt, p.latency
    counters = new_counters()
    ts = np.asarray(ts, dtype=float)
    m = ts.shape[0]
    if m == 0:
        return [], counters
    starts, prev_max = _segments(ts, p.reset_gap)
    vals_t = np.ascontiguousarray(np.asarray(values, dtype=float).T)
    bounds = np.flatnonzero(starts).tolist() + [m]
    blocks = []
    for b, e in zip(bounds[:-1], bounds[1:], strict=True):
        counters["segments"] += 1
        if b > 0:
            counters["time_backwards" if ts[b] < prev_max[b] else "gaps"] += 1
        seg_ts = ts[b:e]
        k_first = math.ceil(float(seg_ts[0]) / dt)
        pm = prev_max[b:e]
        k_prev = np.floor((pm - lat) / dt)
        late = (k_prev >= k_first) & (seg_ts <= k_prev * dt + lat)
        late[0] = False
        counters["late"] += int(late.sum())
        keep = ~late
        now_end = float(np.max(seg_ts))
        k_end = max(math.floor(now_end / dt), k_first - 1)
        k = np.arange(k_first, k_end + 1, dtype=np.int64)
        t = k * dt
        nt = t.shape[0]
        seg_nodes = node_idx[b:e]
        data, quality = {}, {}
        reset = np.zeros(nt, dtype=bool)
        if nt:
            reset[0] = True
        kept = np.flatnonzero(keep)
        kn = seg_nodes[kept]
        # group the kept items by node, arrival order kept (int16 keys: numpy's radix sort)
        order = np.argsort(kn.astype(np.int16), kind="stable")
        kn_sorted = kn[order]
        seg_vals_t = vals_t[:, b:e]
        for ni, name in enumerate(p.nodes):
            arr = np.zeros((nt, 6))
            q = np.zeros(nt, dtype=np.uint8)
            lo, hi = np.searchsorted(kn_sorted, [ni, ni + 1])
            rows = kept[order[lo:hi]]
            node_ts = seg_ts[rows]
            node_vals = seg_vals_t[:, rows]  # (6, n): each channel contiguous
            for c in p.cols[name]:
                col = node_vals[c]
                ok = ~np.isnan(col)
                s = node_ts[ok]
                v = col[ok]
                if s.shape[0] > 1:
                    run_max = np.maximum.accumulate(s)
                    mono = np.ones(s.shape[0], dtype=bool)
                    mono[1:] = s[1:] >= run_max[:-1]
                    if not mono.all():
                        counters["late_channel"] += int((~mono).sum())
                        s, v = s[mono], v[mono]
                arr[:, c], f = _values_at(s, v, t, lat, p.hold)
                q |= f
            data[name] = arr
            quality[name] = q
        sp_ok = keep & (seg_nodes < 0) & np.isfinite(speed[b:e])
        ss, sv = seg_ts[sp_ok], speed[b:e][sp_ok]
        if ss.shape[0] > 1:
            mono = np.ones(ss.shape[0], dtype=bool)
            mono[1:] = ss[1:] >= np.maximum.accumulate(ss)[:-1]
            ss, sv = ss[mono], sv[mono]
        spd = np.full(nt, np.nan)
        if ss.shape[0] and nt:
            j = np.searchsorted(ss, t, side="right")
            okj = j > 0
            jj = np.maximum(j - 1, 0)
            fresh = okj & (t - ss[jj] <= p.stale_after)
            spd[fresh] = sv[jj][fresh]
        counters["ticks"] += nt
        counters["resets"] += int(reset.sum())
        if nt:
            blocks.append(AlignedBlock(t=t, data=data, quality=quality, speed=spd, reset=reset))
    return blocks, counters


class _Series:
    """The channels of every node as numbered series (node order, then channel), for the chunked
    aligner's stacked state: ``sid[node, c]`` the series of channel ``c`` of node ``node`` (-1: the
    node has no such channel; row -1: a GNSS item)."""

    def __init__(self, p: _Params) -> None:
        nn = len(p.nodes)
        self.sid = np.full((nn + 1, 6), -1, dtype=np.int64)
        self.node: list[int] = []
        self.chan: list[int] = []
        for i, n in enumerate(p.nodes):
            for c in p.cols[n]:
                self.sid[i, c] = len(self.node)
                self.node.append(i)
                self.chan.append(c)
        self.n = len(self.node)
        self.node_a = np.array(self.node, dtype=np.int64)
        self.chan_a = np.array(self.chan, dtype=np.int64)
        # the first series of each node (the nodes' quality flags are ORed over their series)
        self.node_start = np.searchsorted(self.node_a, np.arange(nn))
        self.every_node_has_series = all(len(p.cols[n]) for n in p.nodes)
        self.names = list(p.nodes)


class _OpenSegment:
    """What the chunked aligner carries of the open segment between chunks.

    Per node channel, the samples still needed (the last one at or before the next tick, and every
    later one), stacked: ``s``/``v``/``sid`` flat, sorted by series and, within one, in arrival
    (= time) order; the same for the GNSS speed."""

    def __init__(self, ts: float, dt: float, series: _Series) -> None:
        self.k_first = self.k_next = math.ceil(ts / dt)
        self.now = ts
        empty = np.zeros(0)
        self.series = series
        self.s = empty
        self.v = empty
        self.sid = np.zeros(0, dtype=np.int64)
        self.speed = (empty, empty)

    @property
    def tails(self) -> dict[str, dict[int, tuple[np.ndarray, np.ndarray]]]:
        """The samples per node and channel (a copy, for hand-over to the streaming aligner)."""
        sr = self.series
        cut = np.searchsorted(self.sid, np.arange(sr.n + 1)).tolist()
        out: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]] = {n: {} for n in sr.names}
        for q in range(sr.n):
            out[sr.names[sr.node[q]]][sr.chan[q]] = (self.s[cut[q] : cut[q + 1]], self.v[cut[q] : cut[q + 1]])
        return out

    def set_tails(self, tails: dict[str, dict[int, tuple[np.ndarray, np.ndarray]]]) -> None:
        sr = self.series
        s, v, sid = [], [], []
        for q in range(sr.n):
            ts, vs = tails[sr.names[sr.node[q]]][sr.chan[q]]
            s.append(np.asarray(ts, dtype=float))
            v.append(np.asarray(vs, dtype=float))
            sid.append(np.full(len(ts), q, dtype=np.int64))
        if sr.n:
            self.s, self.v, self.sid = np.concatenate(s), np.concatenate(v), np.concatenate(sid)


def _append_monotone(tail: tuple[np.ndarray, np.ndarray], s: np.ndarray, v: np.ndarray) -> tuple:
    """Samples appended in arrival order; a sample older than one before it is dropped (counted)."""
    ts0, vs0 = tail
    if s.shape[0] == 0:
        return ts0, vs0, 0
    if ts0.shape[0]:
        run_max = np.maximum(np.maximum.accumulate(s), ts0[-1])
        mono = np.empty(s.shape[0], dtype=bool)
        mono[0] = s[0] >= ts0[-1]
        mono[1:] = s[1:] >= run_max[:-1]
    else:
        run_max = np.maximum.accumulate(s)
        mono = np.ones(s.shape[0], dtype=bool)
        mono[1:] = s[1:] >= run_max[:-1]
    dropped = 0
    if not mono.all():
        dropped = int((~mono).sum())
        s, v = s[mono], v[mono]
    if ts0.shape[0]:
        return np.concatenate([ts0, s]), np.concatenate([vs0, v]), dropped
    return s, v, dropped


def _keep_from(s: np.ndarray, v: np.ndarray, t_next: float) -> tuple[np.ndarray, np.ndarray]:
    """Drop the samples no later tick can use (keep the last one at or before ``t_next``)."""
    cut = max(0, int(np.searchsorted(s, t_next, side="right")) - 1)
    return (s[cut:], v[cut:]) if cut else (s, v)


def _first_tick_at_or_after(s: np.ndarray, dt: float) -> np.ndarray:
    """The least integer ``k`` with ``k * dt >= s`` (the product as the ticks compute it), per sample:
    a sample counts as "at or before" tick ``k`` exactly when this is ``<= k``."""
    k = np.ceil(s / dt).astype(np.int64)
    k -= (k - 1) * dt >= s  # the quotient may round up or down by one: settle it on the products
    k += k * dt < s
    return k


# above these sizes the numpy path appends a push's samples, and computes its ticks, channel by
# channel (the per-series Python cost is then small against the arrays, and the stacked arrays cost
# more memory traffic); below, every channel at once. Both ways give the same bits. The compiled
# kernels take every size (their cost is linear in the samples and ticks): a replay's large chunks
# go through them too.
SERIES_WAY_ITEMS = 6144
SERIES_WAY_TICKS = 500


class ChunkAligner:
    """The vectorised aligner, resumable: ``push`` the decoded items of successive chunks (arrays in
    arrival order, as :func:`align_arrays` takes them), get the ticks that are due after each; at the
    end ``flush``. Any split of the items gives the ticks, values, flags and counters of the streaming
    :class:`Aligner` (and of :func:`align_arrays`) on the same items; the memory carried is the open
    segment's last samples (a few per channel), whatever the length of the input.

    Every node channel is handled at once: the carried samples are one stacked array sorted by
    channel series, new samples are merged into it with one stable sort, and the ticks' neighbours
    are found for every series with one ``searchsorted`` on integer keys (series, first tick at or
    after the sample), exact by construction; the interpolation is :func:`_apply`'s arithmetic."""

    def __init__(self, cfg: EdgeConfig, compiled: bool | None = None) -> None:
        self.p = _Params(cfg)
        self.series = _Series(self.p)
        self.counters = new_counters()
        self.seg: _OpenSegment | None = None
        # the stacked merge and ticks by the compiled kernels (edge/kernels/src/align.c; None: the
        # environment's choice); the numpy code stays the reference, with the same bits
        self.compiled = kernels.wanted(compiled)
        if self.compiled:
            A, N = kernels.F64, kernels.I64  # noqa: N806 - the ctypes argument kinds: address, integer
            self._k_append = kernels.function("ae_align_append", [N, A, A, A, N, A, A, A, N, A, N] + [A] * 5)
            emit = [N, A, A, A, N, A, A, N, N] + [A] * 4 + [N, A, A, N] + [A] * 3
            self._k_emit = kernels.function("ae_align_emit", emit)
            self._k_scan = kernels.function("ae_align_scan", [N, A, A, A, kernels.DBL, N, A, A, A, A])
            prm = np.array([self.p.reset_gap, self.p.latency, self.p.dt])
            self._k_scan_arr = (prm, np.zeros(1), np.zeros(3, dtype=np.int64))
            prm, dout, res = self._k_scan_arr
            self._k_scan_ptrs = (fast_ptr(prm), fast_ptr(dout), fast_ptr(res, np.int64))

    def stats(self) -> dict[str, int]:
        return dict(self.counters)

    def take_from(self, a: Aligner) -> None:
        """Continue where the streaming aligner ``a`` stands (its ticks popped): the open segment's
        samples, tick counters and event counts move here; ``a`` is left closed."""
        assert not a._rows, "pop the streaming aligner's ticks first"
        self.counters = a.counters
        if not a.active:
            self.seg = None
            return
        seg = _OpenSegment(a.now, self.p.dt, self.series)
        seg.k_first, seg.k_next, seg.now = a.k_first, a.k_next, a.now
        seg.set_tails(a.samples)
        seg.speed = (np.array(a.speed_s, dtype=float), np.array(a.speed_v, dtype=float))
        self.seg = seg
        a.active = False

    def give_to(self, a: Aligner) -> None:
        """The reverse of :meth:`take_from`: the streaming aligner ``a`` continues from here."""
        a.counters = self.counters
        seg = self.seg
        a._rows = []
        if seg is None:
            a.active = False
            return
        a.k_first, a.k_next, a.now = seg.k_first, seg.k_next, seg.now
        a.samples = {
            n: {c: (s.tolist(), v.tolist()) for c, (s, v) in ch.items()} for n, ch in seg.tails.items()
        }
        a.speed_s, a.speed_v = seg.speed[0].tolist(), seg.speed[1].tolist()
        a.first_tick = seg.k_next == seg.k_first
        a.active = True
        self.seg = None

    def push(
        self, ts: np.ndarray, node_idx: np.ndarray, values: np.ndarray, speed: np.ndarray
    ) -> list[AlignedBlock]:
        """Add items; the blocks of the ticks that became due (one per segment touched)."""
        p = self.p
        ts = np.asarray(ts, dtype=float)
        m = ts.shape[0]
        if m == 0:
            return []
        seg = self.seg
        if self.compiled and seg is not None:
            out = self._carry_on_compiled(ts, node_idx, values, speed)
            if out is not None:
                return out
        starts, prev_max = _segments(ts, p.reset_gap, seg.now if seg is not None else None)
        values = np.asarray(values, dtype=float)
        node_idx = np.asarray(node_idx)
        out: list[AlignedBlock] = []
        if seg is not None and not starts.any():  # the usual case: one open segment carries on
            self._advance(out, ts, node_idx, values, speed, prev_max, False)
            return out
        bounds = np.flatnonzero(starts).tolist()
        if not bounds or bounds[0] != 0:
            bounds = [0, *bounds]
        bounds.append(m)
        for b, e in zip(bounds[:-1], bounds[1:], strict=True):
            new = bool(starts[b])
            if new:
                if self.seg is not None:
                    self._close(out)
                    self.counters["time_backwards" if ts[b] < prev_max[b] else "gaps"] += 1
                self.seg = _OpenSegment(float(ts[b]), p.dt, self.series)
                self.counters["segments"] += 1
            self._advance(out, ts[b:e], node_idx[b:e], values[b:e], speed[b:e], prev_max[b:e], new)
        return out

    def _carry_on_compiled(self, ts, node_idx, values, speed) -> list[AlignedBlock] | None:
        """:meth:`push` of items that carry on the open segment (the usual case) with the scan of
        the segment test and the late test by the kernel ``ae_align_scan``; None (nothing done)
        when an item starts a new segment (then the reference path)."""
        seg = self.seg
        a, i64 = fast_ptr, np.int64
        m = ts.shape[0]
        ts = np.ascontiguousarray(ts, dtype=float)
        nodes = np.ascontiguousarray(node_idx, dtype=i64)
        speed = np.ascontiguousarray(speed, dtype=float)
        late = np.empty(m, dtype=bool)
        prm, dout, res = self._k_scan_ptrs
        self._k_scan(
            m, a(ts), a(nodes, i64), a(speed), seg.now, seg.k_first, prm, a(late, np.bool_), dout, res
        )
        _, d_out, r_out = self._k_scan_arr
        fallback, n_late, n_sp = r_out.tolist()
        if fallback:
            return None
        values = np.asarray(values, dtype=float)
        if n_late:
            self.counters["late"] += n_late
            keep = ~late
            ts, nodes, values, speed = ts[keep], nodes[keep], values[keep], speed[keep]
        if ts.shape[0] > SERIES_WAY_ITEMS and not self.compiled:
            self._append_by_series(seg, ts, nodes, values)
        else:
            self._append_stacked(seg, ts, nodes, values)
        if n_sp:
            sp_ok = (nodes < 0) & np.isfinite(speed)
            s, v, _ = _append_monotone(seg.speed, ts[sp_ok], speed[sp_ok])
            seg.speed = (s, v)
        if ts.shape[0]:
            top = float(d_out[0])
            if top > seg.now:
                seg.now = top
        out: list[AlignedBlock] = []
        self._emit(out, seg, math.floor((seg.now - self.p.latency) / self.p.dt))
        return out

    def flush(self) -> list[AlignedBlock]:
        """End of input: the remaining ticks of the open segment (up to the newest item time)."""
        out: list[AlignedBlock] = []
        if self.seg is not None:
            self._close(out)
            self.seg = None
        return out

    def _close(self, out: list[AlignedBlock]) -> None:
        seg = self.seg
        self._emit(out, seg, math.floor(seg.now / self.p.dt))

    def _advance(self, out, seg_ts, seg_nodes, seg_vals, seg_speed, pm, new: bool) -> None:
        p = self.p
        dt, lat = p.dt, p.latency
        seg = self.seg
        k_prev = np.floor((pm - lat) / dt)
        late = (k_prev >= seg.k_first) & (seg_ts <= k_prev * dt + lat)
        if new:
            late[0] = False
        n_late = int(late.sum())
        if n_late:
            self.counters["late"] += n_late
            keep = ~late
            seg_ts, seg_nodes, seg_vals = seg_ts[keep], seg_nodes[keep], seg_vals[keep]
            seg_speed = seg_speed[keep]
        if seg_ts.shape[0] > SERIES_WAY_ITEMS and not self.compiled:
            self._append_by_series(seg, seg_ts, seg_nodes, seg_vals)
        else:
            self._append_stacked(seg, seg_ts, seg_nodes, seg_vals)
        sp_ok = (seg_nodes < 0) & np.isfinite(seg_speed)
        if sp_ok.any():
            s, v, _ = _append_monotone(seg.speed, seg_ts[sp_ok], seg_speed[sp_ok])
            seg.speed = (s, v)
        if seg_ts.shape[0]:
            top = float(np.max(seg_ts))
            if top > seg.now:
                seg.now = top
        self._emit(out, seg, math.floor((seg.now - lat) / dt))

    def _append_by_series(self, seg: _OpenSegment, seg_ts, seg_nodes, seg_vals) -> None:
        """New samples appended channel by channel (a large push: the per-series cost is small)."""
        p = self.p
        tails = seg.tails
        order = np.argsort(seg_nodes.astype(np.int16), kind="stable")
        kn_sorted = seg_nodes[order]
        vals_t = seg_vals.T
        for ni, name in enumerate(p.nodes):
            lo, hi = np.searchsorted(kn_sorted, [ni, ni + 1])
            if hi <= lo:
                continue
            rows = order[lo:hi]
            node_ts = seg_ts[rows]
            node_vals = vals_t[:, rows]
            tl = tails[name]
            for c in p.cols[name]:
                col = node_vals[c]
                ok = ~np.isnan(col)
                s, v, dropped = _append_monotone(tl[c], node_ts[ok], col[ok])
                self.counters["late_channel"] += dropped
                tl[c] = (s, v)
        seg.set_tails(tails)

    def _append_stacked(self, seg: _OpenSegment, seg_ts, seg_nodes, seg_vals) -> None:
        """New samples of every node channel (arrival order) merged into the carried ones at once."""
        if self.compiled:
            self._append_compiled(seg, seg_ts, seg_nodes, seg_vals)
            return
        sr = self.series
        sid_tab = sr.sid[seg_nodes]  # (m, 6); GNSS items: the last row, no series
        have = (sid_tab >= 0) & ~np.isnan(seg_vals)
        r, c = np.nonzero(have)
        if r.shape[0]:
            n_old = seg.s.shape[0]
            all_s = np.concatenate([seg.s, seg_ts[r]])
            all_v = np.concatenate([seg.v, seg_vals[r, c]])
            all_sid = np.concatenate([seg.sid, sid_tab[r, c]])
            order = np.argsort(all_sid.astype(np.int16), kind="stable")  # carried first, then arrival
            s, v, sid = all_s[order], all_v[order], all_sid[order]
            back = (s[1:] < s[:-1]) & (sid[1:] == sid[:-1])
            if back.any():
                s, v, sid = self._monotone(seg, seg_ts[r], seg_vals[r, c], sid_tab[r, c], n_old)
            seg.s, seg.v, seg.sid = s, v, sid

    def _append_compiled(self, seg: _OpenSegment, seg_ts, seg_nodes, seg_vals) -> None:
        """:meth:`_append_stacked` by the kernel ``ae_align_append`` (a counting sort by series); a
        sample back in time on its series goes the reference's way (:meth:`_monotone`)."""
        sr = self.series
        a, i64 = fast_ptr, np.int64
        m = seg_ts.shape[0]
        if m == 0:
            return
        if not hasattr(self, "_k_append_fixed"):
            self._k_scratch = (np.empty(sr.n + 1, dtype=i64), np.zeros(2, dtype=i64))
            count, res = self._k_scratch
            self._k_append_fixed = (len(self.p.nodes), a(sr.sid, i64), sr.n, a(count, i64), a(res, i64))
        ts = np.ascontiguousarray(seg_ts, dtype=float)
        nodes = np.ascontiguousarray(seg_nodes, dtype=i64)
        vals = np.ascontiguousarray(seg_vals, dtype=float)
        n_old = seg.s.shape[0]
        room = n_old + 6 * m
        out_s, out_v, out_sid = np.empty(room), np.empty(room), np.empty(room, dtype=i64)
        s_old = np.ascontiguousarray(seg.s, dtype=float)
        v_old = np.ascontiguousarray(seg.v, dtype=float)
        sid_old = np.ascontiguousarray(seg.sid, dtype=i64)
        nl, p_sid, nq, p_count, p_out = self._k_append_fixed
        self._k_append(
            n_old, a(s_old), a(v_old), a(sid_old, i64), m, a(ts), a(nodes, i64), a(vals),
            nl, p_sid, nq, p_count, a(out_s), a(out_v), a(out_sid, i64), p_out,
        )
        res = self._k_scratch[1]
        total, back = int(res[0]), bool(res[1])
        if total == n_old:
            return  # no new sample
        if back:
            sid_tab = sr.sid[seg_nodes]
            r, c = np.nonzero((sid_tab >= 0) & ~np.isnan(seg_vals))
            seg.s, seg.v, seg.sid = self._monotone(seg, seg_ts[r], seg_vals[r, c], sid_tab[r, c], n_old)
            return
        seg.s, seg.v, seg.sid = out_s[:total], out_v[:total], out_sid[:total]

    def _monotone(self, seg: _OpenSegment, ns: np.ndarray, nv: np.ndarray, nsid: np.ndarray, n_old: int):
        """The rare case of a sample older than one before it on its channel: series by series with
        :func:`_append_monotone` (dropped and counted as ``late_channel``)."""
        tails = seg.tails
        sr = self.series
        order = np.argsort(nsid, kind="stable")
        ns, nv, nsid = ns[order], nv[order], nsid[order]
        cut = np.searchsorted(nsid, np.arange(sr.n + 1)).tolist()
        for q in range(sr.n):
            if cut[q + 1] > cut[q]:
                name, ch = sr.names[sr.node[q]], sr.chan[q]
                b, e = cut[q], cut[q + 1]
                s, v, dropped = _append_monotone(tails[name][ch], ns[b:e], nv[b:e])
                self.counters["late_channel"] += dropped
                tails[name][ch] = (s, v)
        seg.set_tails(tails)
        return seg.s, seg.v, seg.sid

    def _emit(self, out: list[AlignedBlock], seg: _OpenSegment, k_end: int) -> None:
        if k_end < seg.k_next:
            return
        if k_end - seg.k_next + 1 > SERIES_WAY_TICKS and not self.compiled:
            self._emit_by_series(out, seg, k_end)
        else:
            self._emit_stacked(out, seg, k_end)

    def _emit_by_series(self, out: list[AlignedBlock], seg: _OpenSegment, k_end: int) -> None:
        """Ticks ``seg.k_next .. k_end`` channel by channel (many ticks: the per-series cost is small;
        the channels of one message share their weights)."""
        p = self.p
        k = np.arange(seg.k_next, k_end + 1, dtype=np.int64)
        t = k * p.dt
        nt = t.shape[0]
        data, quality = {}, {}
        tails = seg.tails
        for name in p.nodes:
            arr = np.zeros((nt, 6))
            q = np.zeros(nt, dtype=np.uint8)
            prev_s, wts = None, None
            for c, (s, v) in tails[name].items():
                if s.shape[0] == 0:
                    q |= MISSING  # no sample at all in the segment: 0, MISSING
                    continue
                if wts is None or not (s is prev_s or np.array_equal(s, prev_s)):
                    prev_s, wts = s, _weights(s, t, p.latency, p.hold)
                arr[:, c] = _apply(v, wts)
                q |= wts[-1]
            data[name] = arr
            quality[name] = q
        ss, sv = seg.speed
        spd = self._speed_at(ss, sv, t)
        reset = k == seg.k_first
        self.counters["ticks"] += nt
        self.counters["resets"] += int(reset.sum())
        out.append(AlignedBlock(t=t, data=data, quality=quality, speed=spd, reset=reset))
        seg.k_next = k_end + 1
        t_next = seg.k_next * p.dt
        for tl in tails.values():
            for c, (s, v) in tl.items():
                if s.shape[0] > 1:
                    tl[c] = _keep_from(s, v, t_next)
        seg.set_tails(tails)
        if ss.shape[0] > 1:
            seg.speed = _keep_from(ss, sv, t_next)

    def _speed_at(self, ss: np.ndarray, sv: np.ndarray, t: np.ndarray) -> np.ndarray:
        spd = np.full(t.shape[0], np.nan)
        if ss.shape[0]:
            j = np.searchsorted(ss, t, side="right")
            okj = j > 0
            jj = np.maximum(j - 1, 0)
            fresh = okj & (t - ss[jj] <= self.p.stale_after)
            spd[fresh] = sv[jj][fresh]
        return spd

    def _emit_compiled(self, out: list[AlignedBlock], seg: _OpenSegment, k_end: int) -> None:
        """:meth:`_emit_stacked` by the kernel ``ae_align_emit`` (edge/kernels/src/align.c): each
        series walked once along the ticks, with the same comparisons and arithmetic."""
        p = self.p
        sr = self.series
        a, i64, u8 = fast_ptr, np.int64, np.uint8
        k = np.arange(seg.k_next, k_end + 1, dtype=i64)
        t = k * p.dt
        nt = t.shape[0]
        nn = len(p.nodes)
        S = np.ascontiguousarray(seg.s, dtype=float)  # noqa: N806 - the reference's names
        V = np.ascontiguousarray(seg.v, dtype=float)  # noqa: N806
        SID = np.ascontiguousarray(seg.sid, dtype=i64)  # noqa: N806
        ns = S.shape[0]
        arr = np.zeros((nn, nt, 6))
        q = np.zeros((nn, nt), dtype=u8)
        keep = np.empty(ns, dtype=bool)
        ss, sv = seg.speed
        ss = np.ascontiguousarray(ss, dtype=float)
        sv = np.ascontiguousarray(sv, dtype=float)
        spd = np.empty(nt)
        reset = np.empty(nt, dtype=bool)
        if not hasattr(self, "_k_emit_fixed"):
            prm = np.array([p.dt, p.latency, p.hold, p.stale_after])
            self._k_emit_arrays = (prm, np.zeros(3, dtype=i64))
            self._k_emit_fixed = (sr.n, a(sr.node_a, i64), a(sr.chan_a, i64))
            self._k_emit_prm = a(self._k_emit_arrays[0])
            self._k_emit_res = a(self._k_emit_arrays[1], i64)
        res = self._k_emit_arrays[1]
        self._k_emit(
            ns, a(S), a(V), a(SID, i64), *self._k_emit_fixed, seg.k_next, k_end, self._k_emit_prm,
            a(arr), a(q, u8), a(keep, np.bool_), ss.shape[0], a(ss), a(sv), seg.k_first, a(spd),
            a(reset, np.bool_), self._k_emit_res,
        )
        n_keep, speed_cut, resets = res.tolist()
        data = {name: arr[i] for i, name in enumerate(p.nodes)}
        quality = {name: q[i] for i, name in enumerate(p.nodes)}
        self.counters["ticks"] += nt
        self.counters["resets"] += resets
        out.append(AlignedBlock(t=t, data=data, quality=quality, speed=spd, reset=reset))
        seg.k_next = k_end + 1
        if n_keep < ns:
            seg.s, seg.v, seg.sid = S[keep], V[keep], SID[keep]
        if speed_cut:
            seg.speed = (ss[speed_cut:], sv[speed_cut:])

    def _emit_stacked(self, out: list[AlignedBlock], seg: _OpenSegment, k_end: int) -> None:
        """Ticks ``seg.k_next .. k_end`` for every node channel at once."""
        if self.compiled:
            self._emit_compiled(out, seg, k_end)
            return
        p = self.p
        sr = self.series
        k = np.arange(seg.k_next, k_end + 1, dtype=np.int64)
        t = k * p.dt
        nt = t.shape[0]
        t_next = (k_end + 1) * p.dt
        S, V, SID = seg.s, seg.v, seg.sid
        ns = S.shape[0]
        nq = sr.n
        lo_k = seg.k_next - 1
        span = nt + 3  # keys: series * span + (first tick at or after the sample, clipped) - lo_k
        if ns:
            kk = np.minimum(np.maximum(_first_tick_at_or_after(S, p.dt), lo_k), k_end + 2) - lo_k
            keys = SID * span + kk
        else:
            keys = np.zeros(0, dtype=np.int64)
        start = np.searchsorted(SID, np.arange(nq + 1))  # each series' first sample
        n_q = (start[1:] - start[:-1])[:, None]
        base = start[:-1, None]
        # per series and tick (and t_next, for the pruning): samples at or before the tick
        qk = np.arange(nq)[:, None] * span + (np.arange(nt + 1) + 1)[None, :]
        J = np.searchsorted(keys, qk, side="right") - base  # (nq, nt + 1)
        jnext = J[:, -1]
        J = J[:, :-1]
        if ns:
            last = ns - 1
            jp_i = np.minimum(base + np.maximum(J - 1, 0), last)
            jn_i = np.minimum(base + np.minimum(J, np.maximum(n_q - 1, 0)), last)
            s0, s1, v0, v1 = S[jp_i], S[jn_i], V[jp_i], V[jn_i]
            has_prev = J > 0
            has_next = (n_q > J) & (s1 <= t + p.latency)
            interp = has_prev & has_next & (s1 - s0 <= p.hold)
            hold_prev = ~interp & has_prev & (t - s0 <= p.hold)
            hold_next = ~interp & ~hold_prev & has_next & (s1 - t <= p.hold)
            from_prev = hold_prev | (~(interp | hold_prev | hold_next) & has_prev)
            with np.errstate(divide="ignore", invalid="ignore"):
                w = (t - s0) / (s1 - s0)
                lin = v0 + w * (v1 - v0)
            val = np.where(interp, lin, np.where(from_prev, v0, np.where(hold_next, v1, 0.0)))
            held = np.where(hold_prev | hold_next, np.uint8(HELD), np.uint8(MISSING))
            flag = np.where(interp, np.uint8(0), held)
        else:
            val = np.zeros((nq, nt))
            flag = np.full((nq, nt), MISSING, dtype=np.uint8)
        nn = len(p.nodes)
        arr = np.zeros((nn, nt, 6))
        if nq:
            arr[sr.node_a, :, sr.chan_a] = val
        if nq and sr.every_node_has_series:
            q = np.bitwise_or.reduceat(flag.astype(np.uint8), sr.node_start, axis=0)
        else:
            q = np.zeros((nn, nt), dtype=np.uint8)
            for i in range(nq):
                q[sr.node[i]] |= flag[i].astype(np.uint8)
        data = {name: arr[i] for i, name in enumerate(p.nodes)}
        quality = {name: q[i] for i, name in enumerate(p.nodes)}
        ss, sv = seg.speed
        spd = self._speed_at(ss, sv, t)
        reset = k == seg.k_first
        self.counters["ticks"] += nt
        self.counters["resets"] += int(reset.sum())
        out.append(AlignedBlock(t=t, data=data, quality=quality, speed=spd, reset=reset))
        seg.k_next = k_end + 1
        # drop the samples no later tick can use (keep the last one at or before the next tick)
        if ns:
            cut = np.maximum(jnext - 1, 0)
            if cut.any():
                keep = (np.arange(ns) - start[SID]) >= cut[SID]
                seg.s, seg.v, seg.sid = S[keep], V[keep], SID[keep]
        if ss.shape[0] > 1:
            seg.speed = _keep_from(ss, sv, t_next)


def block_equal(a: AlignedBlock | None, b: AlignedBlock | None) -> dict[str, Any]:
    """Max abs differences between two blocks (for tests and the bench)."""
    if a is None or b is None:
        return {"same_len": a is b}
    out: dict[str, Any] = {"same_len": len(a) == len(b)}
    if len(a) != len(b):
        return out
    out["t"] = float(np.max(np.abs(a.t - b.t))) if len(a) else 0.0
    out["data"] = max((float(np.max(np.abs(a.data[n] - b.data[n]))) for n in a.data), default=0.0)
    out["quality"] = all(np.array_equal(a.quality[n], b.quality[n]) for n in a.quality)
    out["reset"] = bool(np.array_equal(a.reset, b.reset))
    out["speed"] = bool(np.array_equal(a.speed, b.speed, equal_nan=True))
    return out
