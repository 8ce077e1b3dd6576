"""Plausibility of decoded samples and of frame times, before alignment and estimation.

A frame can pass its CRC and counter and still be wrong: a saturated sample, a spike, a random
payload that happens to carry a valid CRC-8 (1 in 256), a timestamp from nowhere. One such frame
must not reach the estimator, whose windowed assessment would carry its effect for seconds (a single
saturated ``AccelY`` sample opened a very-low event on dry rail). Rules (``cfg.plausibility``,
documented with their measured margins in ``docs/input-integrity.md``):

Samples (:class:`PlausibilityGate`), per channel sample, first matching reason counted:

1. ``sensor_fault``: the sample's status nibble has a bit of ``fault_mask`` (self-test failed,
   reserved bits) -- every channel of the frame;
2. ``saturated``: a saturation bit for the channel's sensor (``accel_saturated_mask`` for ax/ay/az,
   ``gyro_saturated_mask`` for gx/gy/gz), or the value within ``full_scale_margin`` of the DBC
   signal's end values (third-party boxes without status bits saturate silently);
3. ``range``: ``|value|`` above the channel's configured limit (``limits``, optional);
4. ``inconsistent``: the box's yaw rate (vehicle axes) differs by more than ``yaw_rate_tolerance``
   from the latest yaw rate of *every* other box of its bogie (the two wheelsets and the bogie frame
   are tied by the stiff primary yaw suspension), with at least ``min_peers`` such boxes heard within
   ``consistency_age``. Peers' values are those that passed 1-3 (not 4-5), so one bad box cannot take
   a good one with it;
5. ``gradient``: the change from the channel's last accepted sample exceeds ``rate x max(dt, step)``
   (``accel_rate``/``gyro_rate``), unless that sample is older than ``gradient_gap``. A real step is
   recognised by the box's next sample (rolling counter + 1; without a counter, at least half a step
   later) agreeing with the rejected one: it is accepted (``gradient_rebase``, not a rejection) -- a
   new level needs two consecutive frames of the box.

A flagged channel sample is dropped: the aligner interpolates across it from its neighbours; a frame
with no channel left is dropped. The batch form (:meth:`PlausibilityGate.check_arrays`) applies the
same rules to a whole log's decoded arrays and gives identical results (tested): it is vectorised
and runs the sequential rule only around flagged samples.

Frame time (:class:`TimelineGuard`): the running timeline is the newest accepted frame time. A frame
more than ``max_lead`` ahead of it or ``max_lag`` behind it is rejected (``time_jump``) and becomes a
*candidate* timeline; ``step_frames`` consecutive frames (at least two) from ``step_nodes`` distinct
nodes (fewer only if the bus has fewer) agreeing with the candidate make it the timeline
(``clock_step``: a clock step, or the end of a silence of the whole bus). Any frame on the current
timeline drops the candidate, so one stray timestamp is one rejected frame and nothing else.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from edge import kernels
from edge.config import EdgeConfig
from edge.decode.integrity import COUNTER_MODULO
from edge.kernels import ptr as fast_ptr
from edge.records import CHANNELS, DecodedFrame

# rejections, per channel sample (in the order they are tested)
REASONS = ("sensor_fault", "saturated", "range", "inconsistent", "gradient")
INFO = ("gradient_rebase",)  # counted, not a rejection
_CH = {ch: i for i, ch in enumerate(CHANNELS)}
ACCEL = (0, 1, 2)
GYRO = (3, 4, 5)

CountFn = Callable[..., None]  # count(node, reason, n)
_NO_YAW = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))
STACKED_MAX_ITEMS = 8192  # check_arrays: every node at once up to this many items, node by node above
# PlausibilityGate._k_owner: where the current carried state is
_OBJECTS, _BOTH, _ARRAYS = "objects", "both", "arrays"


class TimelineGuard:
    """Frame-time sanity over the arrival order of every frame of a known id (see the module doc)."""

    def __init__(self, cfg: EdgeConfig, n_nodes: int) -> None:
        p = cfg.plausibility
        self.lead = p.max_lead
        self.lag = p.max_lag
        self.need = max(1, min(p.step_nodes, n_nodes))
        self.need_frames = max(2, p.step_frames)
        self.now: float | None = None
        self.generation = 0  # +1 at every accepted clock step (per-id time state restarts)
        self._cand_now: float | None = None
        self._cand_nodes: set[str] = set()
        self._cand_frames = 0

    def check(self, node: str, ts: float) -> str | None:
        """None if ``ts`` is on the timeline, ``"clock_step"`` if it completes a step, else
        ``"time_jump"`` (the frame is rejected)."""
        now = self.now
        if now is None or now - self.lag <= ts <= now + self.lead:
            self.now = ts if now is None or ts > now else now
            self._cand_now = None
            return None
        c = self._cand_now
        if c is not None and c - self.lag <= ts <= c + self.lead:
            self._cand_now = max(c, ts)
            self._cand_nodes.add(node)
            self._cand_frames += 1
        else:
            self._cand_now, self._cand_nodes, self._cand_frames = ts, {node}, 1
        if len(self._cand_nodes) >= self.need and self._cand_frames >= self.need_frames:
            self.now = self._cand_now
            self._cand_now = None
            self.generation += 1
            return "clock_step"
        return "time_jump"

    def fast_ok(self, ts: np.ndarray) -> bool:
        """True if every frame of ``ts`` (arrival order) is on the timeline: no per-frame loop needed."""
        if ts.shape[0] == 0:
            return True
        start = ts[0] if self.now is None else self.now
        prev = np.maximum.accumulate(np.concatenate([[start], ts[:-1]]))
        if self.now is not None:
            prev = np.maximum(prev, self.now)
        return bool(np.all((ts >= prev - self.lag) & (ts <= prev + self.lead)))

    def advance(self, ts: np.ndarray) -> None:
        """Apply :meth:`check` to frames :meth:`fast_ok` accepted (all on the timeline)."""
        if ts.shape[0]:
            top = float(np.max(ts))
            self.now = top if self.now is None or top > self.now else self.now
            self._cand_now = None


def yaw_row(orientation_deg: tuple[float, float, float] | list[float]) -> tuple[float, float, float]:
    """Third row of edge.estimate.conditioning.rotation_matrix (Rz Ry Rx, box -> vehicle axes): the vehicle
    yaw rate as a combination of the box's gyro axes (here so that the gate needs no scipy)."""
    roll, pitch, _ = (math.radians(a) for a in orientation_deg)
    return (-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll))


class _Grad:
    """Gradient state of one node channel: the last accepted sample and a pending rejected one."""

    __slots__ = ("ref", "ref_t", "rej", "rej_t", "rej_c")

    def __init__(self) -> None:
        self.ref: float | None = None
        self.ref_t = 0.0
        self.rej: float | None = None
        self.rej_t = 0.0
        self.rej_c = -1


_GRAD_FIELDS = operator.attrgetter("ref", "ref_t", "rej", "rej_t", "rej_c")


def _next_of(g: _Grad, t: float, c: int, step: float) -> bool:
    """Is the sample (time t, counter c; -1 none) the box's next one after the rejected sample?"""
    if c >= 0 and g.rej_c >= 0:
        return (c - g.rej_c) % COUNTER_MODULO == 1
    return t - g.rej_t >= 0.5 * step


def _grad_step(g: _Grad, x: float, t: float, c: int, rate: float, step: float, gap: float) -> int:
    """One sample through the gradient rule: 0 accepted, 1 rebased (accepted), -1 rejected."""
    if g.ref is None or t - g.ref_t > gap or abs(x - g.ref) <= rate * max(t - g.ref_t, step):
        g.ref, g.ref_t, g.rej = x, t, None
        return 0
    if (
        g.rej is not None
        and t - g.rej_t <= gap
        and abs(x - g.rej) <= rate * max(t - g.rej_t, step)
        and _next_of(g, t, c, step)
    ):
        g.ref, g.ref_t, g.rej = x, t, None
        return 1
    g.rej, g.rej_t, g.rej_c = x, t, c
    return -1


class PlausibilityGate:
    """Sample checks of the module doc, per frame (:meth:`check_frame`) or per log (:meth:`check_arrays`).

    ``specs`` are the decoder's message specs (for each channel's DBC range); ``count(node, reason,
    n)`` records a flagged sample (the decoder's per-node counters, so status and health show them).
    ``compiled``: :meth:`check_arrays` by the compiled kernel (``edge.kernels``; None: the
    environment's choice), which applies the rules item by item in arrival order, as
    :meth:`check_frame` does; the numpy forms stay the reference.
    """

    def __init__(
        self, cfg: EdgeConfig, specs: dict[int, Any], count: CountFn, compiled: bool | None = None
    ) -> None:
        self.compiled = kernels.wanted(compiled)
        p = cfg.plausibility
        self.p = p
        self.count = count
        self.step = cfg.align.step
        self.nodes = [n.name for n in cfg.nodes]
        self.rate = np.array([p.accel_rate] * 3 + [p.gyro_rate] * 3)
        # per node, per channel column: (lo, hi) of the saturated band and the |value| limit
        self.sat_lo: dict[str, np.ndarray] = {}
        self.sat_hi: dict[str, np.ndarray] = {}
        self.limit = np.array([float(p.limits.get(ch, math.inf)) for ch in CHANNELS])
        for n in self.nodes:
            self.sat_lo[n] = np.full(6, -math.inf)
            self.sat_hi[n] = np.full(6, math.inf)
        for spec in specs.values():
            if spec.kind != "sample":
                continue
            for ch in spec.channels:
                if ch.minimum is None or ch.maximum is None:
                    continue
                lo, hi = sorted((ch.minimum * ch.scale, ch.maximum * ch.scale))
                band = p.full_scale_margin * (hi - lo) / 2.0
                c = CHANNELS.index(ch.channel)
                self.sat_lo[spec.node][c] = lo + band
                self.sat_hi[spec.node][c] = hi - band
        # the yaw rate of each box in vehicle axes: sum of coef[c] * channel c (gyro columns)
        self.yaw_coef: dict[str, dict[int, float]] = {}
        self.peers: dict[str, list[str]] = {}
        groups: dict[int, list[str]] = {}
        for n in cfg.nodes:
            row = yaw_row(n.orientation_deg)
            coef = {3 + i: float(row[i]) for i in range(3) if abs(row[i]) > 1e-9}
            if all(CHANNELS[c] in n.signals for c in coef):
                self.yaw_coef[n.name] = coef
            bogie = n.index if n.role == "bogie" else cfg.bogie_of(n.index)
            groups.setdefault(bogie, []).append(n.name)
        for members in groups.values():
            for m in members:
                self.peers[m] = [o for o in members if o != m and o in self.yaw_coef]
        self._grad_objs = {n: [_Grad() for _ in range(6)] for n in self.nodes}
        self._lo = {n: self.sat_lo[n].tolist() for n in self.nodes}
        self._hi = {n: self.sat_hi[n].tolist() for n in self.nodes}
        self._lim = self.limit.tolist()
        self._rate = self.rate.tolist()
        self._yaw_objs: dict[str, tuple[float, float]] = {}  # node -> (t, yaw rate) last valid
        # who holds the current gradient and yaw-rate state: the objects above (what check_frame and
        # the numpy forms use), the compiled kernels' arrays (after a compiled call), or both alike
        self._k_owner = _OBJECTS
        self.flagged = 0

    # -------------------------------------------------------------- carried state
    @property
    def _grad(self) -> dict[str, list[_Grad]]:
        """The gradient state per node channel, as objects (brought up to date from the kernels'
        arrays if a compiled call left a newer state there)."""
        if self._k_owner is not _OBJECTS:
            self._k_release()
        return self._grad_objs

    @property
    def _yaw(self) -> dict[str, tuple[float, float]]:
        """The last valid yaw rate per node (time, value), as :attr:`_grad`."""
        if self._k_owner is not _OBJECTS:
            self._k_release()
        return self._yaw_objs

    def _k_release(self) -> None:
        """Hand the state to the objects (the caller may change them): copied from the kernels'
        arrays where those are newer."""
        if self._k_owner is _ARRAYS:
            g = self._k_g
            has_ref, ref, ref_t = g["has_ref"].tolist(), g["ref"].tolist(), g["ref_t"].tolist()
            has_rej, rej, rej_t = g["has_rej"].tolist(), g["rej"].tolist(), g["rej_t"].tolist()
            rej_c = g["rej_c"].tolist()
            for i, x in enumerate(self._k_grads):
                x.ref, x.ref_t = (ref[i] if has_ref[i] else None), ref_t[i]
                x.rej, x.rej_t, x.rej_c = (rej[i] if has_rej[i] else None), rej_t[i], rej_c[i]
            yaw_t, yaw_v = g["yaw_t"].tolist(), g["yaw_v"].tolist()
            for q in np.flatnonzero(g["yaw_has"]).tolist():
                self._yaw_objs[self.nodes[q]] = (yaw_t[q], yaw_v[q])
        self._k_owner = _OBJECTS

    def _k_acquire(self) -> None:
        """Make the kernels' state arrays current before a compiled call: filled from the objects
        when those may have changed since the arrays last matched them."""
        if not hasattr(self, "_k_fn"):
            self._kernel_tables()
        if self._k_owner is not _OBJECTS:
            return
        g = self._k_g
        refs, ref_ts, rejs, rej_ts, rej_cs = zip(*map(_GRAD_FIELDS, self._k_grads), strict=True)
        g["has_ref"][:] = [r is not None for r in refs]
        g["ref"][:] = [math.nan if r is None else r for r in refs]
        g["ref_t"][:] = ref_ts
        g["has_rej"][:] = [r is not None for r in rejs]
        g["rej"][:] = [math.nan if r is None else r for r in rejs]
        g["rej_t"][:] = rej_ts
        g["rej_c"][:] = rej_cs
        yaw_has, yaw_t, yaw_v = g["yaw_has"], g["yaw_t"], g["yaw_v"]
        yaw_has.fill(0)
        for q, name in enumerate(self.nodes):
            last = self._yaw_objs.get(name)
            if last is not None:
                yaw_has[q], yaw_t[q], yaw_v[q] = 1, last[0], last[1]
        self._k_owner = _BOTH

    # -------------------------------------------------------------- shared rule pieces
    def _status_reason(self, status: int, c: int) -> str | None:
        p = self.p
        if status & p.fault_mask:
            return "sensor_fault"
        if status & (p.accel_saturated_mask if c < 3 else p.gyro_saturated_mask):
            return "saturated"
        return None

    def _inconsistent(self, node: str, t: float, yaw: float) -> bool:
        tol, age = self.p.yaw_rate_tolerance, self.p.consistency_age
        fresh = disagree = 0
        for peer in self.peers.get(node, ()):
            last = self._yaw_objs.get(peer)  # (check_frame has released the state to the objects)
            if last is None or t - last[0] > age:
                continue
            fresh += 1
            disagree += abs(yaw - last[1]) > tol
        return fresh >= self.p.min_peers and disagree == fresh

    # -------------------------------------------------------------- per frame
    def check_frame(self, frame: DecodedFrame) -> DecodedFrame | None:
        """The frame with its flagged channels removed (counted), or None if none is left."""
        if self._k_owner is not _OBJECTS:
            self._k_release()
        if not self.p.enabled or frame.node not in self._grad_objs:
            return frame
        node, t = frame.node, frame.timestamp
        status = frame.status or 0
        lo, hi, lim = self._lo[node], self._hi[node], self._lim  # plain floats: this runs per frame
        vals: dict[int, float] = {}
        flagged: dict[int, str] = {}
        for ch, x in frame.values.items():
            c = _CH[ch]
            vals[c] = x
            r = self._status_reason(status, c) if status else None
            if r is None:
                if x <= lo[c] or x >= hi[c]:
                    r = "saturated"
                elif abs(x) > lim[c]:
                    r = "range"
            if r is not None:
                flagged[c] = r
        coef = self.yaw_coef.get(node)
        if coef is not None and all(c in vals and c not in flagged for c in coef):
            yaw = sum(k * vals[c] for c, k in coef.items())
            if self._inconsistent(node, t, yaw):
                for c in coef:
                    flagged[c] = "inconsistent"
            self._yaw_objs[node] = (t, yaw)
        grads = self._grad_objs[node]
        cnt = frame.counter if frame.counter is not None else -1
        rate, step, gap = self._rate, self.step, self.p.gradient_gap
        for c, x in vals.items():
            if c in flagged:
                continue
            g = grads[c]
            dt = t - g.ref_t
            if g.ref is None or dt > gap or abs(x - g.ref) <= rate[c] * (dt if dt > step else step):
                g.ref, g.ref_t, g.rej = x, t, None  # the common case of _grad_step, inline
                continue
            v = _grad_step(g, x, t, cnt, rate[c], step, gap)
            if v < 0:
                flagged[c] = "gradient"
            elif v > 0:
                self.count(node, "gradient_rebase", 1)
        if not flagged:
            return frame
        for r in REASONS:
            n = sum(1 for x in flagged.values() if x == r)
            if n:
                self.count(node, r, n)
        self.flagged += len(flagged)
        kept = {CHANNELS[c]: v for c, v in vals.items() if c not in flagged}
        if not kept:
            return None
        return DecodedFrame(
            timestamp=t, node=node, message=frame.message, values=kept, counter=frame.counter,
            status=frame.status,
        )

    # -------------------------------------------------------------- per log
    def _tables(self) -> None:
        """The per-node rule parameters as arrays indexed by node (row -1: a GNSS item), built once."""
        nn = len(self.nodes)
        self._t_lo = np.full((nn + 1, 6), -math.inf)
        self._t_hi = np.full((nn + 1, 6), math.inf)
        self._t_need = np.zeros((nn + 1, 6), dtype=bool)  # the gyro columns of the node's yaw rate
        self._t_coef = np.zeros((nn + 1, 6))
        self._t_has_yaw = np.zeros(nn + 1, dtype=bool)
        for i, n in enumerate(self.nodes):
            self._t_lo[i], self._t_hi[i] = self.sat_lo[n], self.sat_hi[n]
            coef = self.yaw_coef.get(n)
            if coef is not None:
                self._t_has_yaw[i] = True
                for c, k in coef.items():
                    self._t_need[i, c] = True
                    self._t_coef[i, c] = k
        self._yaw_cols = sorted({c for coef in self.yaw_coef.values() for c in coef})
        kmax = max([len(v) for v in self.peers.values()] + [1])
        self._t_peers = np.full((nn + 1, kmax), -1, dtype=np.int64)
        for i, n in enumerate(self.nodes):
            for j, q in enumerate(self.peers.get(n, ())):
                self._t_peers[i, j] = self.nodes.index(q)
        self._t_rate = np.array(self._rate)
        self._node_pos = {n: i for i, n in enumerate(self.nodes)}

    def check_arrays(
        self,
        ts: np.ndarray,
        node_idx: np.ndarray,
        values: np.ndarray,
        status: np.ndarray,
        counter: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Batch form of :meth:`check_frame` over decoded items in arrival order.

        ``values`` (M, 6) NaN where an item has no value, ``status`` (M,) status nibble (0: none),
        ``counter`` (M,) rolling counter (-1: none).
        Returns (values with flagged samples set to NaN, mask of the items to keep).

        Up to :data:`STACKED_MAX_ITEMS` items every node at once (:meth:`_check_stacked`: a small
        call's cost is its number of array operations), above that node by node
        (:meth:`_check_by_node`: fewer passes over large arrays); the two give the same results.
        """
        m = ts.shape[0]
        if not self.p.enabled or m == 0:
            return values, np.ones(m, dtype=bool)
        if self.compiled:
            return self._check_compiled(ts, node_idx, values, status, counter)
        if m <= STACKED_MAX_ITEMS:
            return self._check_stacked(ts, node_idx, values, status, counter)
        return self._check_by_node(ts, node_idx, values, status, counter)

    def _kernel_tables(self) -> None:
        """The compiled kernel's function, its fixed argument tables and its state arrays (built
        once; their addresses are taken once, the kernel's per-call cost is then its own)."""
        if not hasattr(self, "_t_lo"):
            self._tables()
        nn = len(self.nodes)
        p = self.p
        u8, i64 = np.uint8, np.int64
        # kept alive here: the kernel reads them through the addresses below
        self._k_arrays = tabs = [
            np.ascontiguousarray(self._t_lo[:nn]),
            np.ascontiguousarray(self._t_hi[:nn]),
            np.ascontiguousarray(self.limit, dtype=float),
            np.ascontiguousarray(self._t_need[:nn]).astype(u8),
            np.ascontiguousarray(self._t_coef[:nn]),
            self._t_has_yaw[:nn].astype(u8),
            np.ascontiguousarray(self._t_peers[:nn]),
            np.array(self._yaw_cols, dtype=i64),
            np.ascontiguousarray(self._t_rate, dtype=float),
            np.array([self.step, p.gradient_gap, p.yaw_rate_tolerance, p.consistency_age]),
            np.array([p.min_peers, p.fault_mask, p.accel_saturated_mask, p.gyro_saturated_mask], dtype=i64),
        ]
        # the state (filled from the _Grad objects and _yaw at each call) and the counts
        ng = nn * 6
        self._k_g = g = {
            "has_ref": np.zeros(ng, dtype=u8), "ref": np.zeros(ng), "ref_t": np.zeros(ng),
            "has_rej": np.zeros(ng, dtype=u8), "rej": np.zeros(ng), "rej_t": np.zeros(ng),
            "rej_c": np.zeros(ng, dtype=i64), "touched": np.zeros(ng, dtype=u8),
            "yaw_has": np.zeros(nn, dtype=u8), "yaw_t": np.zeros(nn), "yaw_v": np.zeros(nn),
            "yaw_upd": np.zeros(nn, dtype=u8), "per": np.zeros((nn, 6), dtype=i64),
            "rebased": np.zeros(nn, dtype=i64), "out": np.zeros(1, dtype=i64),
        }
        a = fast_ptr
        t_lo, t_hi, lim, need, coef, has_yaw, peers, ycols, rate, prm, iprm = tabs
        self._k_fixed = (
            nn, a(t_lo), a(t_hi), a(lim), a(need, u8), a(coef), a(has_yaw, u8), a(peers, i64),
            peers.shape[1], a(ycols, i64), ycols.shape[0], a(rate), a(prm), a(iprm, i64),
            *(a(x, x.dtype) for x in g.values()),
        )
        self._k_grads = [g for n in self.nodes for g in self._grad_objs[n]]  # node-major, then channel
        A, N = kernels.F64, kernels.I64  # noqa: N806 - the ctypes argument kinds: address, integer
        argtypes = [N, A, A, A, A, A, A, A, N] + [A] * 7 + [N, A, N] + [A] * 18
        self._k_fn = kernels.function("ae_plaus_check", argtypes)

    def _check_compiled(
        self,
        ts: np.ndarray,
        node_idx: np.ndarray,
        values: np.ndarray,
        status: np.ndarray,
        counter: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`check_arrays` by the compiled kernel ``ae_plaus_check`` (edge/kernels/src/decode.c):
        the rules of :meth:`check_frame` item by item, on the gradient and yaw-rate state held in this
        object's arrays (:meth:`_k_acquire`; the per-frame and numpy paths read it back into the
        :class:`_Grad` objects and ``_yaw`` through :attr:`_grad` / :attr:`_yaw`, so they carry on)."""
        self._k_acquire()
        m = ts.shape[0]
        a, i64 = fast_ptr, np.int64
        ts = np.ascontiguousarray(ts, dtype=float)
        ni = np.ascontiguousarray(node_idx, dtype=i64)
        values = np.ascontiguousarray(values, dtype=float)
        st = np.ascontiguousarray(status, dtype=i64)
        cnt = np.full(m, -1, dtype=i64) if counter is None else np.ascontiguousarray(counter, dtype=i64)
        out_vals = values.copy()
        keep = np.empty(m, dtype=bool)
        g = self._k_g
        for k in ("touched", "yaw_upd", "per", "rebased", "out"):
            g[k].fill(0)
        self._k_fn(
            m, a(ts), a(ni, i64), a(values), a(st, i64), a(cnt, i64), a(out_vals), a(keep, np.bool_),
            *self._k_fixed,
        )
        # the state now lives in the arrays; the objects are brought up to date when next read
        self._k_owner = _ARRAYS
        self._k_count_out()
        flagged = int(g["out"][0])
        if not flagged:
            return values, keep
        return out_vals, keep

    def _k_count_out(self) -> None:
        """The counts of a compiled call, from its arrays: per node the rebases, then each reason
        (the numpy paths' order), and the flagged total."""
        g = self._k_g
        flagged = int(g["out"][0])
        rebased = g["rebased"]
        if flagged or rebased.any():
            per_l, reb_l = g["per"].tolist(), rebased.tolist()
            for q, name in enumerate(self.nodes):
                if reb_l[q]:
                    self.count(name, "gradient_rebase", reb_l[q])
                for i, rname in enumerate(REASONS):
                    if per_l[q][i + 1]:
                        self.count(name, rname, per_l[q][i + 1])
        if flagged:
            self.flagged += flagged

    def _check_stacked(
        self,
        ts: np.ndarray,
        node_idx: np.ndarray,
        values: np.ndarray,
        status: np.ndarray,
        counter: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`check_arrays` for every node at once: the per-node parameters are tables indexed
        by the items' node, the consistency check finds each peer's last valid yaw rate by a running
        maximum over the arrival positions, and the gradient rule is judged for all node channels in
        one pass, with the sequential rule (:func:`_grad_sequence`) run only on a node channel whose
        first sample fails against the carried state or that has a violation."""
        m = ts.shape[0]
        keep = np.ones(m, dtype=bool)
        if not self.p.enabled or m == 0:
            return values, keep
        if not hasattr(self, "_t_lo"):
            self._tables()
        p = self.p
        nn = len(self.nodes)
        ni = np.asarray(node_idx, dtype=np.int64)
        ni_t = np.where(ni >= 0, ni, nn)  # GNSS items: the table row of no node
        is_node = ni >= 0
        present = ~np.isnan(values)
        had = is_node & present.any(axis=1)
        with np.errstate(invalid="ignore"):
            full = (values <= self._t_lo[ni_t]) | (values >= self._t_hi[ni_t])
            rng = np.abs(values) > self.limit
        reason = np.where(full, np.int8(2), np.where(rng, np.int8(3), np.int8(0))).astype(np.int8)
        st = np.asarray(status, dtype=np.int64)
        if st.any():
            sat_a = (st & p.accel_saturated_mask) != 0
            sat_g = (st & p.gyro_saturated_mask) != 0
            reason[:, :3][sat_a] = 2
            reason[:, 3:][sat_g] = 2
            reason[(st & p.fault_mask) != 0] = 1
        reason[~(present & is_node[:, None])] = 0
        # consistency: yaw rates from the samples that passed the status / value checks
        need = self._t_need[ni_t]
        yaw_ok = self._t_has_yaw[ni_t] & np.all(~need | (present & (reason == 0)), axis=1)
        yi = np.flatnonzero(yaw_ok)
        ny = ni[yi]
        yt = ts[yi]
        yaw = np.zeros(yi.shape[0])
        if yi.shape[0]:
            coef = self._t_coef[ny]
            yv = values[yi]
            for c in self._yaw_cols:  # the per-frame sum, term by term (a 0 term adds +0.0: no change)
                yaw = yaw + np.where(need[yi, c], coef[:, c] * yv[:, c], 0.0)
        tol, age = p.yaw_rate_tolerance, p.consistency_age
        ny_ = yi.shape[0]
        if ny_:
            # last[q, i]: the latest valid yaw item of node q at or before item i (-1: none here)
            pos = np.arange(ny_)
            last = np.maximum.accumulate(
                np.where(ny[None, :] == np.arange(nn)[:, None], pos[None, :], -1), axis=1
            )
            peers = self._t_peers[ny]  # (Y, K), -1 padding
            pq = np.maximum(peers, 0)
            j = last[pq, pos[:, None]]
            # the peer's value carried from before these items, where it has none earlier here
            c_t = np.full(nn, np.nan)
            c_y = np.full(nn, np.nan)
            for q, (t0, y0) in self._yaw.items():
                qi = self._node_pos.get(q)
                if qi is not None:
                    c_t[qi], c_y[qi] = t0, y0
            jj = np.maximum(j, 0)
            pt = np.where(j >= 0, yt[jj], c_t[pq])
            pyaw = np.where(j >= 0, yaw[jj], c_y[pq])
            real = (peers >= 0) & ~np.isnan(pt)
            with np.errstate(invalid="ignore"):
                f = real & (yt[:, None] - pt <= age)
                d = f & (np.abs(yaw[:, None] - pyaw) > tol)
            fresh = f.sum(axis=1)
            bad = (fresh >= p.min_peers) & (d.sum(axis=1) == fresh)
            if bad.any():
                rb = yi[bad]
                sub = reason[rb]
                sub[need[rb]] = 4
                reason[rb] = sub
        # gradient, per node channel over what is left
        ri_grad = REASONS.index("gradient") + 1
        order = np.flatnonzero(is_node)
        order = order[np.argsort(ni[order].astype(np.int16), kind="stable")]  # by node, arrival kept
        mo = order.shape[0]
        rebased = np.zeros(nn, dtype=np.int64)
        if mo:
            cnt_all = (
                np.full(m, -1, dtype=np.int64) if counter is None else np.asarray(counter, dtype=np.int64)
            )
            vt = values[order].T  # (6, mo): channel-major, then node, then arrival
            sel = ~np.isnan(vt) & (reason[order].T == 0)
            fi = np.flatnonzero(sel)
            if fi.shape[0]:
                chan = fi // mo
                col = fi - chan * mo
                rows = order[col]
                x = vt.ravel()[fi]
                t = ts[rows]
                node = ni[rows]
                sid = chan * nn + node
                k = fi.shape[0]
                first = np.empty(k, dtype=bool)
                first[0] = True
                np.not_equal(sid[1:], sid[:-1], out=first[1:])
                rate = self._t_rate[chan]
                dt = t[1:] - t[:-1]
                viol = np.empty(k, dtype=bool)
                viol[0] = False
                lim = rate[1:] * np.maximum(dt, self.step)
                viol[1:] = (dt <= p.gradient_gap) & (np.abs(x[1:] - x[:-1]) > lim)
                viol &= ~first
                fpos = np.flatnonzero(first)
                ends = np.append(fpos[1:], k)
                f_sid = sid[fpos].tolist()
                grads = [self._grad[self.nodes[q % nn]][q // nn] for q in f_sid]
                ref = np.array([np.nan if g.ref is None else g.ref for g in grads])
                ref_t = np.array([g.ref_t for g in grads])
                x0, t0 = x[fpos], t[fpos]
                with np.errstate(invalid="ignore"):
                    d0 = t0 - ref_t
                    ok0 = np.isnan(ref) | (d0 > p.gradient_gap) | (
                        np.abs(x0 - ref) <= rate[fpos] * np.maximum(d0, self.step)
                    )
                nviol = np.add.reduceat(viol, fpos) if k else np.zeros(0)
                simple = ok0 & (nviol == 0)
                last_x = x[ends - 1].tolist()
                last_t = t[ends - 1].tolist()
                rej_rows: list[np.ndarray] = []
                rej_chan: list[np.ndarray] = []
                gap, step = p.gradient_gap, self.step
                rl = self._rate
                for s_i, g in enumerate(grads):
                    if simple[s_i]:
                        g.ref, g.ref_t, g.rej = last_x[s_i], last_t[s_i], None
                        continue
                    b, e = int(fpos[s_i]), int(ends[s_i])
                    q = f_sid[s_i]
                    rej, reb = _grad_sequence(g, x[b:e], t[b:e], cnt_all[rows[b:e]], rl[q // nn], step, gap)
                    if rej.any():
                        rr = rows[b:e][rej]
                        rej_rows.append(rr)
                        rej_chan.append(np.full(rr.shape[0], q // nn))
                    rebased[q % nn] += reb
                if rej_rows:
                    reason[np.concatenate(rej_rows), np.concatenate(rej_chan)] = ri_grad
        # count per node: the rebases, then each reason
        per = np.bincount(
            (ni_t[:, None] * 6 + reason.astype(np.int64)).ravel(), minlength=(nn + 1) * 6
        ).reshape(nn + 1, 6)
        for q, name in enumerate(self.nodes):
            if rebased[q]:
                self.count(name, "gradient_rebase", int(rebased[q]))
            for i, rname in enumerate(REASONS):
                n = int(per[q, i + 1])
                if n:
                    self.count(name, rname, n)
        flag = reason > 0
        if flag.any():
            self.flagged += int(flag.sum())
            values = values.copy()
            values[flag] = np.nan
            keep = ~(had & np.all(np.isnan(values), axis=1))
        # the sequential state after the items: the last valid yaw rate per node
        if ny_:
            lastpos = last[:, -1].tolist()
            for q, lp in enumerate(lastpos):
                if lp >= 0:
                    self._yaw[self.nodes[q]] = (float(yt[lp]), float(yaw[lp]))
        return values, keep

    def _check_by_node(
        self,
        ts: np.ndarray,
        node_idx: np.ndarray,
        values: np.ndarray,
        status: np.ndarray,
        counter: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`check_arrays` node by node (many items: the per-node cost is small), on the items
        sorted by node once (arrival order kept within a node), so that every node's items are a
        contiguous slice."""
        m = ts.shape[0]
        keep = np.ones(m, dtype=bool)
        nn = len(self.nodes)
        ni_all = np.asarray(node_idx)
        order = np.argsort(ni_all.astype(np.int16), kind="stable")  # GNSS items (-1) first
        bounds = np.searchsorted(ni_all[order], np.arange(nn + 1)).tolist()
        vs = values[order]
        ts_s = ts[order]
        st_s = np.asarray(status, dtype=np.int64)[order]
        cnt = np.full(m, -1, dtype=np.int64) if counter is None else np.asarray(counter, dtype=np.int64)
        cnt_s = cnt[order]
        had = (ni_all >= 0) & ~np.all(np.isnan(values), axis=1)
        reason_s = np.zeros((m, 6), dtype=np.int8)  # 0 none, else 1 + REASONS index
        p = self.p
        for ni, name in enumerate(self.nodes):
            b, e = bounds[ni], bounds[ni + 1]
            if e <= b:
                continue
            v = vs[b:e]
            st = st_s[b:e]
            present = ~np.isnan(v)
            r = np.zeros(v.shape, dtype=np.int8)
            with np.errstate(invalid="ignore"):
                full = (v <= self.sat_lo[name]) | (v >= self.sat_hi[name])
                rng = np.abs(v) > self.limit
            r[full] = 2
            r[~full & rng] = 3
            if st.any():
                fault = (st & p.fault_mask) != 0
                sat_a = (st & p.accel_saturated_mask) != 0
                sat_g = (st & p.gyro_saturated_mask) != 0
                r[:, :3][sat_a] = 2
                r[:, 3:][sat_g] = 2
                r[fault, :] = 1
            r[~present] = 0
            reason_s[b:e] = r
        # consistency: yaw rates from the samples that passed the status / value checks
        tol, age = p.yaw_rate_tolerance, p.consistency_age
        # per node: (arrival indices, sorted positions, times, yaw rates) of the valid yaw items
        yaw_rows: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        for ni, name in enumerate(self.nodes):
            coef = self.yaw_coef.get(name)
            b, e = bounds[ni], bounds[ni + 1]
            if coef is None or e <= b:
                continue
            cols = list(coef)
            ok = np.all(~np.isnan(vs[b:e, cols]) & (reason_s[b:e, cols] == 0), axis=1)
            lp = np.flatnonzero(ok) + b
            yaw = np.zeros(lp.shape[0])
            for c, k in coef.items():
                yaw = yaw + k * vs[lp, c]
            yaw_rows[name] = (order[lp], lp, ts_s[lp], yaw)
        for name, (yr, lp, yt, yaw) in yaw_rows.items():
            fresh = np.zeros(yr.shape[0], dtype=np.int64)
            disagree = np.zeros(yr.shape[0], dtype=np.int64)
            for peer in self.peers.get(name, ()):
                # a peer without items here still has its carried value (as in the per-frame path)
                pr, _, pt, pyaw = yaw_rows.get(peer, _NO_YAW)
                carried = self._yaw.get(peer)  # the peer's last valid yaw rate before these items
                if carried is not None:  # (so that successive chunks judge as the whole log)
                    pr = np.concatenate([[-1], pr])
                    pt = np.concatenate([[carried[0]], pt])
                    pyaw = np.concatenate([[carried[1]], pyaw])
                if pr.shape[0] == 0:
                    continue
                j = np.searchsorted(pr, yr) - 1  # the peer's last valid item before this one
                has = j >= 0
                jj = np.maximum(j, 0)
                f = has & (yt - pt[jj] <= age)
                fresh += f
                disagree += f & (np.abs(yaw - pyaw[jj]) > tol)
            bad = (fresh >= p.min_peers) & (disagree == fresh)
            if bad.any():
                for c in self.yaw_coef[name]:
                    reason_s[lp[bad], c] = 4
        # gradient, per node channel over what is left
        ri_grad = REASONS.index("gradient") + 1
        for ni, name in enumerate(self.nodes):
            b, e = bounds[ni], bounds[ni + 1]
            if e <= b:
                continue
            grads = self._grad[name]
            rebased = 0
            t_n, c_n = ts_s[b:e], cnt_s[b:e]
            for c in range(6):
                col = vs[b:e, c]
                sel = ~np.isnan(col) & (reason_s[b:e, c] == 0)
                if not sel.any():
                    continue
                rej, reb = _grad_sequence(
                    grads[c], col[sel], t_n[sel], c_n[sel], self.rate[c], self.step, p.gradient_gap
                )
                if rej.any():
                    reason_s[np.flatnonzero(sel)[rej] + b, c] = ri_grad
                rebased += reb
            if rebased:
                self.count(name, "gradient_rebase", rebased)
            # count per reason
            per = np.bincount(reason_s[b:e].ravel(), minlength=len(REASONS) + 1).tolist()
            for i, rname in enumerate(REASONS):
                if per[i + 1]:
                    self.count(name, rname, per[i + 1])
        flag_s = reason_s > 0
        if flag_s.any():
            self.flagged += int(flag_s.sum())
            flag = np.empty_like(flag_s)
            flag[order] = flag_s
            values = values.copy()
            values[flag] = np.nan
            keep = ~(had & np.all(np.isnan(values), axis=1))
        # the sequential state after the log: the last valid yaw rate per node
        for name, (yr, _, yt, yaw) in yaw_rows.items():
            if yr.shape[0]:
                self._yaw[name] = (float(yt[-1]), float(yaw[-1]))
        return values, keep


def _grad_sequence(
    g: _Grad, x: np.ndarray, t: np.ndarray, cn: np.ndarray, rate: float, step: float, gap: float
) -> tuple[np.ndarray, int]:
    """:func:`_grad_step` over one channel's samples; returns (rejected mask, rebases). ``g`` updated.

    Vectorised where the rule cannot differ from "compare with the previous sample": between two
    violations of that comparison every sample is accepted, so the loop visits violations only.
    """
    n = x.shape[0]
    rej = np.zeros(n, dtype=bool)
    rebases = 0
    dt = np.diff(t)
    viol = (dt <= gap) & (np.abs(np.diff(x)) > rate * np.maximum(dt, step))
    vidx = (np.flatnonzero(viol) + 1).tolist()  # samples that violate against their predecessor
    # the first sample against the state carried from before
    i = 0
    vk = 0
    while i < n:
        v = _grad_step(g, float(x[i]), float(t[i]), int(cn[i]), rate, step, gap)
        if v < 0:
            rej[i] = True
        elif v > 0:
            rebases += 1
        if g.rej is None and g.ref_t == float(t[i]):
            # normal state (the reference is this sample): skip to the next violation
            while vk < len(vidx) and vidx[vk] <= i:
                vk += 1
            if vk == len(vidx):
                last = n - 1
                if last > i:
                    g.ref, g.ref_t = float(x[last]), float(t[last])
                break
            nxt = vidx[vk]
            if nxt - 1 > i:
                g.ref, g.ref_t = float(x[nxt - 1]), float(t[nxt - 1])
            i = nxt
        else:
            i += 1
    return rej, rebases
