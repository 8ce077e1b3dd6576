"""Vehicle estimator: aligned sensor blocks -> per-wheelset contact-force estimates and adhesion.

One estimator per instrumented wheelset (a wheelset with its own box and a box on its bogie frame, from
the node map; a wheelset with a box on each axlebox has the pair fused by the conditioning and its yaw
acceleration as a 5th measurement, ``estimator.tuning.yaw_acceleration_noise``). Per block:
conditioning (:mod:`edge.estimate.conditioning`) -> constant-gain Kalman filter of the wheelset model
(:mod:`edge.estimate.model`, :mod:`edge.estimate.kalman`) -> assessment (:mod:`edge.assess.adhesion`).
Estimates are emitted at the ticks whose absolute index k = round(t/dt) is a multiple of
dt^-1/output_rate, so the output instants are on the tick grid and independent of how the ticks were split
into blocks.

Guards (all per wheelset, flagged with :class:`~edge.records.Quality` bits):

* a tick where a node's value is non-finite or flagged MISSING is "bad": its samples are not used
  (zeros into the filters), the tick is flagged MISSING with no mu, and the wheelset's filters restart at
  the next good tick (RESET until a full window has passed);
* ``block.reset`` (long gap, time going backwards) restarts every filter at that tick;
* |F_FF| or |M_FF| beyond ``estimator.divergence_limit`` (or non-finite): the Kalman filter and the
  assessment restart at the next tick (DIVERGED on that tick, RESET after).

Measures: ``assessment.combine`` decides whose windowed moments a wheelset's measure pools (default
``vehicle_trailing``: the trailing wheelsets 2 and 4, whose contact force is least polluted by flange
contact); a source with no data at a tick (MISSING) drops out of the pool, and RESET/WARMUP of the
pooled sources carry over. Pooling is position-aligned: a source ahead of the wheelset (wheelset 2 for
wheelsets 3 and 4) is read as it was when it ran over the rail the wheelset is on now (delayed by
gap / speed), so the rear bogie does not report the end of a patch it is still on; a source behind is
read as it is (it can only describe rail already passed, which errs late, not early). The ``paper``
method always uses the wheelset's own moments.

``series`` (``keep_series=True``) per wheelset per tick: ``lateral_force`` / ``yaw_moment`` are the
Kalman estimates in the conditioning band W (compare with truth passed through
:func:`edge.estimate.conditioning.reference_filter`), ``*_band`` the assessment band, ``*_rms``, ``measure``,
``mu``, ``confidence``, ``quality``, ``creepage`` (xi_y), ``creepage_rms`` (the windowed band-limited
creepage RMS behind the measure, pooled like it), ``yaw_accel``, ``speed``.

Compiled path: with every stage compiled, a block of up to ``FUSED_MAX`` ticks is one C call
(``ae_estimator_block``, edge/kernels/src/estimator.c, :class:`_FusedBlock`) that calls the stage kernels
of the step-by-step compiled path in the same order, the same bits (docs/kernels-vehicle.md); a longer
block (a replay's chunk) is such calls on ``FUSED_MAX``-tick pieces.

Chunk invariance: every filter carries its state across calls and the decisions above depend only on
per-tick values, so any split of the same ticks gives the same estimates (to floating-point rounding).
"""

from __future__ import annotations

import dataclasses
import logging
import operator

import numpy as np

import edge.kernels as kernels
from edge.assess.adhesion import CLASS_CODES, NCOL, Assessor, Classifier, StackedAssessor
from edge.assess.calibration import Lookup, load_lookup
from edge.config import EdgeConfig
from edge.estimate.conditioning import Conditioner
from edge.estimate.iir import first_order_lfilter
from edge.estimate.kalman import ConstantGainFilter, StackedConstantGain, TimeVaryingFilter
from edge.estimate.model import I_F, I_M, wheelset_model
from edge.records import AdhesionEstimate, AlignedBlock, Quality

log = logging.getLogger(__name__)

HOLD = "foh"  # inputs are sampled continuous motions: linear between samples is the better hold
_EMIT_KEYS = (
    "lateral_force_band",
    "yaw_moment_band",
    "lateral_force_rms",
    "yaw_moment_rms",
    "measure",
    "mu",
    "cls",
    "confidence",
    "quality",
    "speed",
)
SERIES_KEYS = (
    "t",
    "lateral_force",
    "yaw_moment",
    "lateral_force_band",
    "yaw_moment_band",
    "lateral_force_rms",
    "yaw_moment_rms",
    "measure",
    "mu",
    "confidence",
    "quality",
    "creepage",
    "creepage_rms",
    "yaw_accel",
    "speed",
)


class VehicleEstimator:
    """Pure numerics: knows nothing of CAN or Zenoh."""

    POOL_ROWS = 1024  # ticks of pooling history appended before the kept rows are moved to the front
    FUSED_MAX = 256  # ticks per fused call: a longer block goes in pieces of this size (small buffers)

    def __init__(
        self,
        cfg: EdgeConfig,
        *,
        keep_series: bool = False,
        lookup: Lookup | None = None,
        stacked: bool = True,
        compiled: bool | None = None,
        fused: bool | None = None,
    ) -> None:
        """``stacked=False``: the per-wheelset reference path (one filter and assessor object per
        wheelset, as before the stacked path); the same estimates, several times the CPU per call.
        ``compiled``: the stacked path's input masks and pooling by the compiled kernels
        (edge/kernels/src/vehicle.c) instead of their numpy reference (None: ``ADHESION_EDGE_KERNELS``,
        see :func:`kernels.wanted`). ``fused`` (compiled only): a block of up to ``FUSED_MAX`` ticks as
        one kernel call (edge/kernels/src/estimator.c) where every stage it calls is compiled, the same
        bits as the step-by-step compiled calls (None or True: wherever it applies; False: never)."""
        self.cfg = cfg
        self.stacked = stacked
        self.dt = cfg.align.step
        self.fs = 1.0 / self.dt
        self.keep_series = keep_series
        self.lookup = lookup if lookup is not None else load_lookup(cfg)
        axleboxes = cfg.axlebox_pairs()  # wheelset -> (its box, the box on its other axlebox or None)
        ws_nodes = {ws: boxes[0] for ws, boxes in axleboxes.items()}
        bg_nodes = {n.index: n for n in cfg.nodes if n.role == "bogie"}
        self.pairs: dict[int, tuple[str, str]] = {}
        # wheelsets with a second box: its name (fused into the first box's columns by the conditioner)
        self.partners: dict[int, str] = {}
        for ws in sorted(ws_nodes):
            bg = bg_nodes.get(cfg.bogie_of(ws))
            if bg is None:
                log.warning(
                    "wheelset %d has a box but its bogie %d has none: not estimated", ws, cfg.bogie_of(ws)
                )
                continue
            self.pairs[ws] = (ws_nodes[ws].name, bg.name)
            if axleboxes[ws][1] is not None:
                self.partners[ws] = axleboxes[ws][1].name
        used = sorted({n for pair in self.pairs.values() for n in pair})
        self.node_names = sorted({*used, *self.partners.values()})
        self.conditioner = Conditioner(
            cfg,
            self.fs,
            [cfg.node(n) for n in used],
            partners={self.pairs[ws][0]: cfg.node(q) for ws, q in self.partners.items()},
        )
        # a two-box wheelset measures its yaw acceleration (5th measurement, docs/sensors.md)
        sd_yaw_acc = cfg.estimator.tuning.yaw_acceleration_noise
        self.yaw_acc_measured = {ws: ws in self.partners and sd_yaw_acc is not None for ws in self.pairs}
        self.models = {
            ws: wheelset_model(
                cfg.vehicle,
                ws,
                cfg.estimator.tuning,
                self.dt,
                include_damping=cfg.estimator.include_damping,
                hold=HOLD,
                yaw_acceleration_noise=sd_yaw_acc if self.yaw_acc_measured[ws] else None,
            )
            for ws in self.pairs
        }
        filt = ConstantGainFilter if cfg.estimator.gain == "steady_state" else TimeVaryingFilter
        self.filters = {ws: filt(dm) for ws, dm in self.models.items()}
        self.assessors = {ws: Assessor(cfg.assessment, self.fs) for ws in self.pairs}
        self.classifier = Classifier(cfg.assessment, self.fs, self.lookup)
        self.sources = self._measure_sources()
        self.stride = max(1, int(round(1.0 / (cfg.assessment.output_rate * self.dt))))
        self.window_len = self.classifier.window_len
        # pooled sources and the history kept to read a source ahead at its delayed position
        self._pool_sources = sorted({w for ws, src in self.sources.items() if src != (ws,) for w in src})
        self._gaps = {
            (ws, w): cfg.wheelset_position(w) - cfg.wheelset_position(ws)
            for ws, src in self.sources.items()
            for w in src
        }
        self._v_min = max(cfg.assessment.min_speed, 1.0)  # m/s: the slowest speed a delay is computed for
        self._pool_keep = int(np.ceil(max([0.0, *self._gaps.values()]) / self._v_min / self.dt))
        self._compiled = kernels.wanted(compiled)  # decided once (see edge.kernels)
        self._init_stacked()
        self.reset()
        self._fz: _FusedBlock | None = None
        if fused is not False and self._compiled:
            self._fz = _FusedBlock.build(self)

    def _init_stacked(self) -> None:
        """Index arrays and stacked state of the stacked path (wheelset i = row i, in sorted order)."""
        ws_list = self.wheelsets
        self._ws_rows = {ws: i for i, ws in enumerate(ws_list)}
        col = {name: j for j, name in enumerate(self.node_names)}
        self._row_w = np.array([col[self.pairs[ws][0]] for ws in ws_list], dtype=np.int64)
        self._row_b = np.array([col[self.pairs[ws][1]] for ws in ws_list], dtype=np.int64)
        # the partner box of a two-box wheelset (its own box again when it has none: x | x = x)
        self._row_p = np.array(
            [col[self.partners.get(ws, self.pairs[ws][0])] for ws in ws_list], dtype=np.int64
        )
        self._pair_list = [self.pairs[ws] for ws in ws_list]
        # Kalman groups: constant-gain filters with the same measurement count run stacked
        self._kgroups: list[tuple[np.ndarray, StackedConstantGain | None, bool]] = []
        by_kind: dict[tuple[bool, bool], list[int]] = {}
        for i, ws in enumerate(ws_list):
            by_kind.setdefault(
                (isinstance(self.filters[ws], ConstantGainFilter), self.yaw_acc_measured[ws]), []
            ).append(i)
        for (const, acc), rows in sorted(by_kind.items()):
            kg = StackedConstantGain([self.filters[ws_list[i]] for i in rows]) if const else None
            self._kgroups.append((np.array(rows, dtype=np.int64), kg, acc))
        self._sa = StackedAssessor(self.cfg.assessment, self.fs, len(ws_list))
        # pooled sources as rows; per wheelset with pooled sources: its sources' positions and gaps
        self._pool_src_rows = np.array([self._ws_rows[w] for w in self._pool_sources], dtype=np.int64)
        pos = {w: j for j, w in enumerate(self._pool_sources)}
        groups: dict[int, list[int]] = {}
        self._own_rows = []
        for i, ws in enumerate(ws_list):
            src = self.sources[ws]
            if src == (ws,):
                self._own_rows.append(i)
            else:
                groups.setdefault(len(src), []).append(i)
        self._pool_groups = []
        for _, rows in sorted(groups.items()):
            srcs = [self.sources[ws_list[i]] for i in rows]
            sp = np.array([[pos[w] for w in src] for src in srcs], dtype=np.int64)
            gap = np.array(
                [[self._gaps[(ws_list[i], w)] for w in src] for i, src in zip(rows, srcs, strict=True)]
            )
            self._pool_groups.append((np.array(rows, dtype=np.int64), sp, gap, gap > 0.0))
        # the boxes of wheelset i (its box, its bogie's, its partner or its own box again) as node rows
        self._ws_nodes = np.stack([self._row_w, self._row_b, self._row_p], axis=1)
        self._force_cols = slice(I_F, I_M + 1) if I_M == I_F + 1 else [I_F, I_M]
        only = self._kgroups[0] if len(self._kgroups) == 1 else None
        self._kg_all = (only[1], only[2]) if only is not None and only[1] is not None else None
        # |x| <= limit is the reference's "finite and not beyond the limit" only for a finite limit
        self._kg_all = self._kg_all if np.isfinite(self.cfg.estimator.divergence_limit) else None
        # what one segment's _run_stacked returns per wheelset (RMS and creepage only for the series)
        self._part_keys = (
            "lateral_force",
            "yaw_moment",
            "lateral_force_band",
            "yaw_moment_band",
            "mm",
            "count",
            "quality",
            "yaw_accel",
            "speed",
        ) + (("lateral_force_rms", "yaw_moment_rms", "creepage") if self.keep_series else ())
        if self._compiled:
            self._init_kernels()
        self._ar_f = np.arange(64, dtype=float)
        self._ar_i = np.arange(64, dtype=np.int64)

    def _init_kernels(self) -> None:
        """The pooling kernels and their fixed tables: every wheelset with pooled sources as one row
        (its row, its sources' positions in the history (-1: none), their gaps)."""
        F64, I64, DBL = kernels.F64, kernels.I64, kernels.DBL
        self._k_write = kernels.function("ae_vehicle_pool_write", [I64] * 7 + [F64] * 5 + [I64, F64])
        self._k_read = kernels.function(
            "ae_vehicle_pool_read", [I64] * 6 + [F64] * 5 + [DBL] * 3 + [I64] + [F64] * 6
        )
        self._k_masks = kernels.function(
            "ae_vehicle_node_masks", [I64] * 3 + [F64] * 5 + [I64] * 2 + [F64] * 4
        )
        self._k_ws_nodes = np.ascontiguousarray(self._ws_nodes, dtype=np.int64)
        smax = max((sp.shape[1] for _, sp, _, _ in self._pool_groups), default=0)
        p = sum(len(rows) for rows, _, _, _ in self._pool_groups)
        self._k_prow = np.empty(p, dtype=np.int64)
        self._k_psrc = np.full((p, smax), -1, dtype=np.int64)
        self._k_pgap = np.zeros((p, smax))
        j = 0
        for rows, sp, gap, _ in self._pool_groups:
            g = len(rows)
            self._k_prow[j : j + g] = rows
            self._k_psrc[j : j + g, : sp.shape[1]] = sp
            self._k_pgap[j : j + g, : sp.shape[1]] = gap
            j += g
        self._k_src = np.ascontiguousarray(self._pool_src_rows, dtype=np.int64)
        ptr = kernels.ptr
        self._k_static = (ptr(self._k_prow, np.int64), ptr(self._k_psrc, np.int64), ptr(self._k_pgap))
        self._k_src_p = ptr(self._k_src, np.int64)
        self._k_ws_nodes_p = ptr(self._k_ws_nodes, np.int64)
        self._k_bufs: dict[tuple, tuple[np.ndarray, int]] = {}

    def _measure_sources(self) -> dict[int, tuple[int, ...]]:
        """Which wheelsets' moments make up each wheelset's measure (``assessment.combine``)."""
        a = self.cfg.assessment
        out = {}
        for ws in self.pairs:
            mates = tuple(w for w in self.pairs if self.cfg.bogie_of(w) == self.cfg.bogie_of(ws))
            if a.method == "paper" or a.combine == "own":
                out[ws] = (ws,)
            elif a.combine == "bogie":
                out[ws] = mates
            elif a.combine == "vehicle_trailing":
                trailing = tuple(w for w in self.pairs if w % 2 == 0)
                out[ws] = trailing if trailing else (ws,)
            else:  # trailing: the even wheelset of the bogie, if instrumented
                trailing = [w for w in mates if w % 2 == 0]
                out[ws] = (trailing[0],) if trailing else (ws,)
        return out

    @property
    def wheelsets(self) -> list[int]:
        return sorted(self.pairs)

    def reset(self) -> None:
        """Forget all state (as at start-up)."""
        self.conditioner.reset()
        for f in self.filters.values():
            f.reset()
        for a in self.assessors.values():
            a.reset()
        self._node_bad = {n: False for n in self.node_names}
        self.divergences = {ws: 0 for ws in self.pairs}
        self._since_reset = {ws: None for ws in self.pairs}  # ticks since the last reset (None: never)
        self._since_start = {ws: 0 for ws in self.pairs}  # ticks since the input (re)started
        self._chunks: dict[int, list[dict[str, np.ndarray]]] = {ws: [] for ws in self.pairs}
        self._pool_tail: dict[int, np.ndarray] = {}
        # the stacked path's state (row i: wheelset self.wheelsets[i])
        w = len(self.pairs)
        self._node_bad_rows = np.zeros(len(self.node_names), dtype=bool)
        self._k_prev_p = self._node_bad_rows.ctypes.data
        for rows, kg, _ in self._kgroups:
            if kg is not None:
                for j in range(len(rows)):
                    kg.reset(j)
        self._sa.reset()
        self._reset_age = np.full(w, np.inf)  # ticks since the last reset (inf: never)
        self._start_age = np.zeros(w, dtype=np.int64)
        self._pbuf: np.ndarray | None = None  # pooling history (see _pool_write)
        self._pend = 0

    # ------------------------------------------------------------------------------------------
    @property
    def series(self) -> dict[int, dict[str, np.ndarray]] | None:
        """Per wheelset per tick: t, lateral_force / yaw_moment (Kalman estimates, conditioning band),
        *_band (assessment band), *_rms, measure, mu, confidence, quality, creepage, creepage_rms,
        yaw_accel, speed."""
        if not self.keep_series:
            return None
        out = {}
        for ws, chunks in self._chunks.items():
            if not chunks:
                out[ws] = {k: np.zeros(0) for k in SERIES_KEYS}
                continue
            out[ws] = {k: np.concatenate([c[k] for c in chunks]) for k in SERIES_KEYS}
            self._chunks[ws] = [out[ws]]
        return out

    # ------------------------------------------------------------------------------------------
    def _node_masks(self, block: AlignedBlock, n: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Per node: data (bad samples zeroed), bad mask; and per node the restart ticks."""
        data, bad, restart = {}, {}, {}
        blk_reset = block.reset if block.reset.shape[0] == n else np.zeros(n, dtype=bool)
        for name in self.node_names:
            x = block.data.get(name)
            if x is None:
                x = np.full((n, 6), np.nan)
            qual = block.quality.get(name)
            b = ~np.all(np.isfinite(x), axis=1)
            if qual is not None:
                b |= (np.asarray(qual).astype(np.int64) & int(Quality.MISSING)) != 0
            prev = np.concatenate([[self._node_bad[name]], b[:-1]])
            r = (prev & ~b) | blk_reset
            self._node_bad[name] = bool(b[-1])
            data[name] = np.where(b[:, None], 0.0, x)
            bad[name] = b
            restart[name] = r
        return data, bad, restart

    def process(self, block: AlignedBlock) -> list[AdhesionEstimate]:
        """Estimates at this block's output instants (all wheelsets); state carries to the next block."""
        n = len(block)
        if n == 0 or not self.pairs:
            return []
        # the per-wheelset path when asked for, or when a study hooks its per-wheelset assessment
        if not self.stacked or "_assess" in self.__dict__:
            return self._process_per_wheelset(block, n)
        fz = self._fz
        if fz is not None and self._compiled and not self.keep_series:
            if n <= self.FUSED_MAX:
                return fz.process(self, block, n)
            # a longer block (a replay's chunk): FUSED_MAX ticks at a time, the state carried from
            # piece to piece as from block to block (how the ticks are split does not change them)
            out: list[AdhesionEstimate] = []
            for a in range(0, n, self.FUSED_MAX):
                out.extend(self.process(_ticks(block, a, min(a + self.FUSED_MAX, n))))
            return out
        return self._process_stacked(block, n)

    def _process_per_wheelset(self, block: AlignedBlock, n: int) -> list[AdhesionEstimate]:
        """The reference: conditioning, Kalman filter and assessment wheelset by wheelset."""
        t = np.asarray(block.t, dtype=float)
        data, bad, restart = self._node_masks(block, n)
        parts = self._filter_segments(data, restart, self._speed(block, n), n)
        self._flag_inputs(parts, block, bad, n)
        pooled = self._pool_rows(parts, block, n)
        results = {ws: self._assess(ws, parts, pooled, t, n) for ws in self.pairs}
        return self._emit(results, t)

    @staticmethod
    def _speed(block: AlignedBlock, n: int) -> np.ndarray:
        return np.asarray(block.speed, dtype=float) if block.speed.shape[0] == n else np.full(n, np.nan)

    def _filter_segments(
        self, data: dict[str, np.ndarray], restart: dict[str, np.ndarray], speed: np.ndarray, n: int
    ) -> dict[int, dict[str, np.ndarray]]:
        """Conditioning, Kalman filter and windowed moments per wheelset, in segments split at the ticks
        where a node restarts (its filters restart there); the segments' outputs joined per wheelset."""
        ws_restart = {ws: restart[a] | restart[b] for ws, (a, b) in self.pairs.items()}
        for ws, q in self.partners.items():
            ws_restart[ws] = ws_restart[ws] | restart[q]
        cuts = sorted({0, n, *np.flatnonzero(np.any([restart[k] for k in self.node_names], axis=0)).tolist()})
        per_ws: dict[int, dict[str, list[np.ndarray]]] = {ws: {} for ws in self.pairs}
        for s, e in zip(cuts[:-1], cuts[1:], strict=True):
            names = [k for k in self.node_names if restart[k][s]]
            if names:
                self.conditioner.reset(names)
            raw = self.conditioner.vehicle_axes({k: data[k][s:e] for k in self.node_names})
            filt = self.conditioner.filter(raw)
            for ws, (wn, bn) in self.pairs.items():
                sig = self.conditioner.wheelset(filt, wn, bn)
                seg = self._run_wheelset(ws, bool(ws_restart[ws][s]), sig, speed[s:e])
                for k, v in seg.items():
                    per_ws[ws].setdefault(k, []).append(v)
        if len(cuts) == 2:  # one segment (the usual case): nothing to join
            return {ws: {k: v[0] for k, v in per_ws[ws].items()} for ws in self.pairs}
        return {ws: {k: np.concatenate(v) for k, v in per_ws[ws].items()} for ws in self.pairs}

    def _flag_inputs(
        self, parts: dict[int, dict[str, np.ndarray]], block: AlignedBlock, bad: dict[str, np.ndarray], n: int
    ) -> None:
        """MISSING where either box of a wheelset had no usable sample, HELD where either was held."""
        held = {
            name: (np.asarray(block.quality[name]).astype(np.int64) & int(Quality.HELD)) != 0
            if name in block.quality
            else np.zeros(n, dtype=bool)
            for name in self.node_names
        }
        for ws, (wn, bn) in self.pairs.items():
            badw = bad[wn] | bad[bn]
            heldw = held[wn] | held[bn]
            if ws in self.partners:  # either box of a two-box wheelset
                badw = badw | bad[self.partners[ws]]
                heldw = heldw | held[self.partners[ws]]
            parts[ws]["quality"][badw] |= int(Quality.MISSING)
            parts[ws]["quality"][heldw] |= int(Quality.HELD)
            parts[ws]["bad"] = badw

    def _pooled_moments(self, ws: int, parts: dict, pooled: dict, q: np.ndarray, badw: np.ndarray, n: int):
        """The windowed moments ``ws``'s measure uses (its own, or its sources' pooled) -> (moments,
        sample count, sources in use); adds the pooled sources' RESET/WARMUP bits to ``q`` and marks
        ``badw`` where no source has data."""
        src = self.sources[ws]
        if src == (ws,):
            return parts[ws]["mm"], parts[ws]["count"], np.ones(n)
        # pool the sources that have data at this tick (a silent or missing box drops out of the
        # pool instead of corrupting it); with none left the tick has no measure
        # (a source still settling after its own restart has no moments yet and drops out too)
        # a source ahead of this wheelset is read as it was when it ran over the rail this
        # wheelset is on now (position-aligned, see _pool_rows)
        rows = [self._pooled_at(pooled[w], ws, w, parts[ws]["speed"], n) for w in src]
        use = np.column_stack([r[:, -3] for r in rows])
        mm = sum(r[:, :-3] * r[:, -3:-2] for r in rows)
        counts = np.column_stack([r[:, -2] for r in rows])
        count = np.max(np.where(use > 0, counts, 0), axis=1)
        n_used = use.sum(axis=1)
        badw |= n_used == 0
        reset_any = np.zeros_like(q)
        for i, r in enumerate(rows):
            reset_any |= np.where(use[:, i] > 0, r[:, -1].astype(np.int64), 0)
        q |= reset_any
        q[count < self.window_len] |= int(Quality.WARMUP)
        return mm, count, n_used

    def _assess(self, ws: int, parts: dict, pooled: dict, t: np.ndarray, n: int) -> dict[str, np.ndarray]:
        """Measure, mu, class and confidence of one wheelset per tick (the classifier's dry state
        carried); the per-tick series of the wheelset."""
        q = parts[ws]["quality"].copy()
        badw = parts[ws]["bad"].copy()
        mm, count, n_used = self._pooled_moments(ws, parts, pooled, q, badw, n)
        measure, spread = self.classifier.measure(mm)
        # the pooled moments are sums over the sources in use: their mean creepage RMS (slow window)
        xi_rms = np.sqrt(mm[:, 3] / np.maximum(n_used, 1.0))
        res = self.classifier.classify(measure, spread, count, q, creepage_rms=xi_rms)
        r = dict(parts[ws])
        r["measure"] = res.measure
        r["mu"] = np.where(badw, np.nan, res.mu)
        r["cls"] = np.where(badw, 3, res.cls)
        r["confidence"] = np.where(badw, 0.0, res.confidence)
        r["quality"] = res.quality
        r["creepage_rms"] = xi_rms
        r["t"] = t
        if self.keep_series:
            self._chunks[ws].append({k: r[k] for k in SERIES_KEYS})
        return r

    def _emit(self, results: dict[int, dict[str, np.ndarray]], t: np.ndarray) -> list[AdhesionEstimate]:
        """One estimate per wheelset at each tick whose absolute index is a multiple of the stride."""
        k_abs = np.rint(t / self.dt).astype(np.int64)
        idx = np.flatnonzero(k_abs % self.stride == 0)
        if idx.size == 0:
            return []
        # columns as Python numbers once (tolist() gives the same floats and ints as float()/int())
        cols = {ws: {k: results[ws][k][idx].tolist() for k in _EMIT_KEYS} for ws in self.wheelsets}
        out: list[AdhesionEstimate] = []
        for j, ti in enumerate(t[idx].tolist()):
            for ws in self.wheelsets:
                c = cols[ws]
                out.append(
                    AdhesionEstimate(
                        t=ti,
                        wheelset=ws,
                        lateral_force=c["lateral_force_band"][j],
                        yaw_moment=c["yaw_moment_band"][j],
                        lateral_force_rms=c["lateral_force_rms"][j],
                        yaw_moment_rms=c["yaw_moment_rms"][j],
                        measure=c["measure"][j],
                        mu=c["mu"][j],
                        adhesion_class=CLASS_CODES[c["cls"][j]],
                        confidence=c["confidence"][j],
                        quality=c["quality"][j],
                        speed=c["speed"][j],
                    )
                )
        return out

    def _pool_rows(self, parts: dict, block: AlignedBlock, n: int) -> dict[int, np.ndarray]:
        """Per pooled source: [moments, use, count, RESET bit] rows, the last ``_pool_keep`` ticks of
        earlier blocks first (so a delayed read can reach back across blocks: chunk-invariant)."""
        out = {}
        blk_reset = block.reset if block.reset.shape[0] == n else np.zeros(n, dtype=bool)
        r_last = int(np.flatnonzero(blk_reset)[-1]) if blk_reset.any() else None
        for w in self._pool_sources:
            p = parts[w]
            ok = ~p["bad"] & np.all(np.isfinite(p["mm"]), axis=1)
            rows = np.column_stack(
                [np.nan_to_num(p["mm"]), ok, p["count"], p["quality"] & int(Quality.RESET)]
            ).astype(float)
            tail = self._pool_tail.get(w)
            buf = rows if tail is None or tail.shape[1] != rows.shape[1] else np.vstack([tail, rows])
            m = buf.shape[0] - n
            if r_last is not None:
                buf[: m + r_last, -3] = 0.0  # nothing from before a reset (long gap, time backwards)
            self._pool_tail[w] = buf[-self._pool_keep :] if self._pool_keep else buf[:0]
            out[w] = buf
        return out

    def _pooled_at(self, buf: np.ndarray, ws: int, src: int, speed: np.ndarray, n: int) -> np.ndarray:
        """``src``'s pooled rows for this block's ticks as wheelset ``ws`` uses them: delayed by the
        running time from ``src`` back to ``ws`` when ``src`` is ahead (a source behind is used as it
        is: it describes rail this wheelset has already passed, never rail it has not reached)."""
        m = buf.shape[0] - n
        gap = self._gaps[(ws, src)]
        if gap <= 0.0:
            return buf[m:]
        v = np.maximum(np.asarray(speed, dtype=float), self._v_min)
        idx = m + np.arange(n) - np.minimum(np.rint(gap / v / self.dt).astype(np.int64), self._pool_keep)
        rows = buf[np.maximum(idx, 0)]
        rows[idx < 0, -3] = 0.0  # before the start of the kept history: no data
        return rows

    def _run_wheelset(self, ws: int, restart: bool, sig, speed: np.ndarray) -> dict[str, np.ndarray]:
        """Kalman filter + assessment of one wheelset over one segment, with the divergence guard."""
        kf, asr = self.filters[ws], self.assessors[ws]
        if restart:
            kf.reset()
            asr.reset()
            self._since_reset[ws] = 0
            self._since_start[ws] = 0
        n = sig.z.shape[0]
        z = np.column_stack([sig.z, sig.yaw_acc_w]) if self.yaw_acc_measured[ws] else sig.z
        x = np.empty((n, 6))
        diverged = np.zeros(n, dtype=bool)
        k = 0
        limit = self.cfg.estimator.divergence_limit
        span = n  # after a divergence, look ahead in short spans first (keeps repeated resets linear)
        while k < n:
            e = min(n, k + span)
            xs = kf.run(sig.u[k:e], z[k:e])
            forces = xs[:, [I_F, I_M]]
            bad = ~np.all(np.isfinite(forces), axis=1) | np.any(np.abs(forces) > limit, axis=1)
            if not bad.any():
                x[k:e] = xs
                k = e
                span = min(2 * span, n)
                continue
            j = int(np.argmax(bad))
            x[k : k + j] = xs[:j]
            x[k + j] = 0.0  # the diverged state is not reported; the filter restarts from zero
            diverged[k + j] = True
            # the filter ran past the bad tick: restart it there (state after the bad tick discarded)
            kf.reset(u0=sig.u[k + j])
            k = k + j + 1
            span = 64
        if diverged.any():
            self.divergences[ws] += int(diverged.sum())
            # within the settling time after a start or restart of the wheelset's input the conditioning
            # filters still ring from their priming (a first sample at an acceleration peak): expected
            # there, so not a warning. The clock is the input's, not restarted by a divergence reset, so
            # a filter that keeps diverging is still reported as a warning once it has settled.
            settling = np.flatnonzero(diverged) + self._since_start[ws] < asr.settle_len
            msg = "wheelset %d: filter diverged %d time(s) (|F| or |M| > %g)%s; reset"
            if settling.any():
                log.info(msg, ws, settling.sum(), limit, " while its input filters settle after a (re)start")
            if not settling.all():
                log.warning(msg, ws, (~settling).sum(), limit, "")
        self._since_start[ws] += n
        # assessment in pieces split at the divergence resets
        cut = [0, *(np.flatnonzero(diverged) + 1).tolist(), n]
        pieces = []
        for a, b in zip(cut[:-1], cut[1:], strict=True):
            if b <= a:
                continue
            if a > 0:
                asr.reset()
            pieces.append(
                asr.moments(
                    x[a:b, I_F], x[a:b, I_M], sig.vy_w[a:b], sig.z[a:b, 3], sig.yaw_acc_w[a:b], speed[a:b]
                )
            )
        res = {
            f: np.concatenate([getattr(p, f) for p in pieces])
            for f in ("lateral_force", "yaw_moment", "mm", "count", "quality", "speed")
        }
        if diverged[-1]:
            asr.reset()  # the divergence was on the last tick: the next segment starts afresh
        q = res["quality"].astype(np.int64)
        q[diverged] |= int(Quality.DIVERGED)
        # RESET while a restart lies within the last window: age = ticks since the last restart
        idx = np.arange(n)
        a0 = self._since_reset[ws]
        age = np.full(n, np.inf) if a0 is None else a0 + idx.astype(float)
        for r in (np.flatnonzero(diverged) + 1).tolist():
            if r < n:
                age[r:] = idx[r:] - r
        q[age < self.window_len] |= int(Quality.RESET)
        if diverged[-1]:
            self._since_reset[ws] = 0
        elif np.isfinite(age[-1]):
            self._since_reset[ws] = int(age[-1]) + 1
        return {
            "lateral_force": x[:, I_F],
            "yaw_moment": x[:, I_M],
            "lateral_force_band": res["lateral_force"],
            "yaw_moment_band": res["yaw_moment"],
            "lateral_force_rms": np.sqrt(res["mm"][:, 0]),
            "yaw_moment_rms": np.sqrt(res["mm"][:, 1]),
            "mm": res["mm"],
            "count": res["count"],
            "quality": q,
            "creepage": sig.vy_w / np.maximum(res["speed"], 1.0) - sig.z[:, 3],
            "yaw_accel": sig.yaw_acc_w,
            "speed": res["speed"],
        }

    # --- the stacked path: all wheelsets at once ------------------------------------------------
    def _process_stacked(
        self, block: AlignedBlock, n: int, masks: tuple | None = None
    ) -> list[AdhesionEstimate]:
        """All wheelsets at once: one conditioning call per segment, one stacked constant-gain run, one
        band-pass and window update over all wheelsets' columns, one pooling, one classifier call.

        Without ``keep_series`` the measure, mu, class and confidence (pure per-tick functions of the
        pooled moments) are computed at the output ticks only; every stateful stage runs every tick.
        ``masks``: this block's :meth:`_node_masks_stacked`, already taken (by the fused kernel)."""
        t = np.asarray(block.t, dtype=float)
        data, restart, wsm = self._node_masks_stacked(block, n) if masks is None else masks
        speed = self._speed(block, n)
        names = self.node_names
        ws_restart = wsm[2]
        any_restart = restart.any(axis=0)
        cuts = [0, *(np.flatnonzero(any_restart[1:]) + 1).tolist(), n] if any_restart[1:].any() else [0, n]
        segs = []
        for s_, e in zip(cuts[:-1], cuts[1:], strict=True):
            if any_restart[s_]:
                self.conditioner.reset([k for j, k in enumerate(names) if restart[j, s_]])
            # axes, filter bank and wheelset signals in one go (one kernel call when compiled)
            part = data if e - s_ == n else data[:, s_:e]
            sig = self.conditioner.signals_stacked(part, names, self._pair_list)
            segs.append(self._run_stacked(ws_restart[:, s_], sig, speed[s_:e]))
        if len(segs) == 1:
            parts = segs[0]
        else:
            parts = {k: np.concatenate([g[k] for g in segs], axis=0 if k == "speed" else 1) for k in segs[0]}
        return self._finish_stacked(block, n, t, parts, wsm)

    def _finish_stacked(
        self, block: AlignedBlock, n: int, t: np.ndarray, parts: dict, wsm: np.ndarray
    ) -> list[AdhesionEstimate]:
        """_process_stacked after the Kalman filters and moments: input flags, assessment, estimates."""
        # MISSING where either box of a wheelset had no usable sample, HELD where either was held
        badw, heldw = wsm[0], wsm[1]
        q = parts["quality"]
        if badw.any():
            q[badw] |= int(Quality.MISSING)
        if heldw.any():
            q[heldw] |= int(Quality.HELD)
        parts["bad"] = badw
        idx = self._emit_ticks(t)
        if self.keep_series:
            return self._emit_stacked(self._assess_stacked(parts, block, t, n, None), t, idx, False)
        if idx.size == 0:  # no output instant in this block: only the pooling history moves on
            if self._pool_sources:
                self._pool_write(parts, block, n)
            return []
        sub = idx.size < n
        res = self._assess_stacked(parts, block, t, n, idx if sub else None)
        return self._emit_stacked(res, t, idx, sub)

    def _emit_ticks(self, t: np.ndarray) -> np.ndarray:
        """Indices of the ticks whose absolute index is a multiple of the stride (the output instants)."""
        return np.flatnonzero(np.rint(t / self.dt).astype(np.int64) % self.stride == 0)

    def _node_masks_stacked(self, block: AlignedBlock, n: int):
        """(nodes, N, 6) data (bad samples zeroed), (nodes, N) restart mask, and (3, W, N) per wheelset:
        bad (either box), held (either box), restart (either box)."""
        names = self.node_names
        k = len(names)
        xs = [block.data.get(name) for name in names]
        if any(x is None for x in xs):
            xs = [np.full((n, 6), np.nan) if x is None else x for x in xs]
        x = np.concatenate(xs).reshape(k, n, 6)
        quals = [block.quality.get(name) for name in names]
        if any(qq is None for qq in quals):
            quals = [np.zeros(n, dtype=np.int64) if qq is None else qq for qq in quals]
        if self._compiled and x.dtype == np.float64:
            return self._node_masks_kernel(block, x, quals, n)
        qa = np.concatenate(quals).reshape(k, n)
        if qa.dtype.kind not in "iu":
            qa = qa.astype(np.int64)
        m3 = np.empty((3, k, n), dtype=bool)  # bad, held, restart per node
        b, held, r = m3[0], m3[1], m3[2]
        np.logical_not(np.isfinite(x).all(axis=2), out=b)
        b |= (qa & int(Quality.MISSING)) != 0
        np.not_equal(qa & int(Quality.HELD), 0, out=held)
        # a node restarts at its first good tick after a bad one, and every node at a block reset
        np.logical_not(b, out=r)
        r[:, 1:] &= b[:, :-1]
        r[:, 0] &= self._node_bad_rows
        if block.reset.shape[0] == n:
            r |= np.asarray(block.reset, dtype=bool)
        self._node_bad_rows[:] = b[:, -1]  # in place: the kernel holds its address
        if b.any():
            x[b] = 0.0
        return x, r, m3[:, self._ws_nodes].any(axis=2)

    def _node_masks_kernel(self, block: AlignedBlock, x: np.ndarray, quals: list, n: int):
        """_node_masks_stacked by the compiled kernel (the same masks, x zeroed in place)."""
        k, w = x.shape[0], len(self.pairs)
        qa, qa_p = self._kbuf("quality", (k * n,), np.int64)
        np.concatenate(quals, out=qa, casting="unsafe")  # the reference's astype(int64)
        reset_p = None
        if block.reset.shape[0] == n:
            rb, reset_p = self._kbuf("reset", (n,), np.bool_)
            np.copyto(rb, block.reset, casting="unsafe")
        # the node masks (bad, held, restart) and the wheelset masks in one new array
        kn = k * n
        masks = np.empty(3 * kn + 3 * w * n, dtype=bool)
        base = masks.ctypes.data  # bool: one byte per element
        rc = self._k_masks(
            k, n, w, x.ctypes.data, qa_p, self._k_prev_p, reset_p, self._k_ws_nodes_p,
            int(Quality.MISSING), int(Quality.HELD), base, base + kn, base + 2 * kn, base + 3 * kn,
        )  # fmt: skip
        if rc:
            raise RuntimeError(f"ae_vehicle_node_masks returned {rc}")
        return x, masks[2 * kn : 3 * kn].reshape(k, n), masks[3 * kn :].reshape(3, w, n)

    def _kbuf(self, name: str, shape: tuple, dtype) -> tuple[np.ndarray, int]:
        """A work array of the compiled path kept between calls, (array, address): inputs copied in for
        a kernel to read (never returned), so their addresses are taken once per shape."""
        key = (name, shape)
        got = self._k_bufs.get(key)
        if got is None:
            if len(self._k_bufs) > 64:  # many block sizes (batch replay): start afresh
                self._k_bufs.clear()
            a = np.empty(shape, dtype)
            got = self._k_bufs[key] = (a, a.ctypes.data)
        return got

    def _run_stacked(self, restart: np.ndarray, sig, speed: np.ndarray) -> dict[str, np.ndarray]:
        """Kalman filter + windowed moments of all wheelsets over one segment (see _run_wheelset);
        a wheelset whose filter diverges here, or with a time-varying filter, takes _run_one."""
        w, n = sig.vy_w.shape
        if restart.any():
            for i in np.flatnonzero(restart).tolist():
                self._reset_row(i)
        if self._kg_all is not None:
            # the usual case: one constant-gain group of all wheelsets; on a divergence the state goes
            # back to before this segment and the general path below takes it (the same run again)
            kg, acc = self._kg_all
            z = np.concatenate([sig.z, sig.yaw_acc_w[:, :, None]], axis=2) if acc else sig.z
            saved = (kg.xi.copy(), kg.x.copy(), kg.u_prev.copy(), kg.has_prev.copy())
            x = kg.run(sig.u, z)
            if (np.abs(x[:, :, self._force_cols]) <= self.cfg.estimator.divergence_limit).all():
                return self._moments_rows(slice(None), x, sig.vy_w, sig.z, sig.yaw_acc_w, speed, n)
            for dst, src in zip((kg.xi, kg.x, kg.u_prev, kg.has_prev), saved, strict=True):
                np.copyto(dst, src)
        return self._run_stacked_general(sig, speed, w, n)

    def _run_stacked_general(self, sig, speed: np.ndarray, w: int, n: int) -> dict[str, np.ndarray]:
        """_run_stacked with several Kalman groups, time-varying filters or a divergence."""
        x = np.empty((w, n, 6))
        single: list[int] = []
        saved = []
        for rows, kg, acc in self._kgroups:
            if kg is None:
                single.extend(rows.tolist())
                continue
            every = len(rows) == w
            sel = slice(None) if every else rows
            z = sig.z[sel]
            if acc:
                z = np.concatenate([z, sig.yaw_acc_w[sel][:, :, None]], axis=2)
            saved.append((rows, kg, kg.xi.copy(), kg.x.copy(), kg.u_prev.copy(), kg.has_prev.copy()))
            x[sel] = kg.run(sig.u[sel], z)
        limit = self.cfg.estimator.divergence_limit
        forces = x[:, :, [I_F, I_M]]
        badf = ~np.all(np.isfinite(forces), axis=2) | np.any(np.abs(forces) > limit, axis=2)
        diverged_rows = np.flatnonzero(badf.any(axis=1)).tolist()
        if diverged_rows:
            # back to the state before this segment for those: they go through _run_one
            for rows, kg, xi, xx, up, hp in saved:
                for j, i in enumerate(rows.tolist()):
                    if i in diverged_rows:
                        kg.xi[j], kg.x[j], kg.u_prev[j], kg.has_prev[j] = xi[j], xx[j], up[j], hp[j]
            single = sorted({*single, *diverged_rows})
        ok = [i for i in range(w) if i not in single] if single else None
        sel = slice(None) if ok is None else np.array(ok, dtype=np.int64)
        out: dict[str, np.ndarray] = {}
        if ok is None or ok:
            out = self._moments_rows(sel, x[sel], sig.vy_w[sel], sig.z[sel], sig.yaw_acc_w[sel], speed, n)
        if single:
            keys = self._part_keys
            full: dict[str, np.ndarray] = {}
            for i in single:
                one = self._run_one(i, sig, speed)
                for k in keys:
                    v = one[k]
                    if k not in full:
                        full[k] = v if k == "speed" else np.empty((w, *v.shape), dtype=v.dtype)
                    if k != "speed":
                        full[k][i] = v
            if ok:
                for k, v in out.items():
                    if k != "speed":
                        full[k][sel] = v.astype(full[k].dtype, copy=False)
            out = full
        return out

    def _reset_row(self, i: int) -> None:
        """Restart wheelset row ``i``: its Kalman filter, its assessment, its clocks."""
        ws = self.wheelsets[i]
        for rows, kg, _ in self._kgroups:
            if i in rows:
                if kg is None:
                    self.filters[ws].reset()
                else:
                    kg.reset(int(np.flatnonzero(rows == i)[0]))
        self._sa.reset(np.array([i]))
        self._reset_age[i] = 0.0
        self._start_age[i] = 0

    def _moments_rows(self, sel, x, vy_w, z, yaw_acc_w, speed, n) -> dict[str, np.ndarray]:
        """Windowed moments and flags of the rows ``sel`` whose filters did not diverge (stacked); the
        RMS and creepage series only with ``keep_series`` (the estimates take their RMS from ``mm``)."""
        mom = self._sa.moments(
            x[:, :, I_F],
            x[:, :, I_M],
            vy_w,
            z[:, :, 3],
            yaw_acc_w,
            speed,
            rows=None if isinstance(sel, slice) else sel,
        )
        q = mom.quality
        ra = self._reset_age[sel]
        if (ra < self.window_len).any():  # a restart within the last window: RESET while age < window
            age = ra[:, None] + self._ticks_f(n)
            q[age < self.window_len] |= int(Quality.RESET)
        # ages are whole ticks (or inf): floor(age[-1]) + 1 = age + n exactly
        self._reset_age[sel] = ra + n
        self._start_age[sel] += n
        mm = mom.mm
        out = {
            "lateral_force": x[:, :, I_F],
            "yaw_moment": x[:, :, I_M],
            "lateral_force_band": mom.lateral_force,
            "yaw_moment_band": mom.yaw_moment,
            "mm": mm,
            "count": mom.count,
            "quality": q,
            "yaw_accel": yaw_acc_w,
            "speed": mom.speed,
        }
        if self.keep_series:
            out["lateral_force_rms"] = np.sqrt(mm[:, :, 0])
            out["yaw_moment_rms"] = np.sqrt(mm[:, :, 1])
            out["creepage"] = vy_w / np.maximum(mom.speed, 1.0) - z[:, :, 3]
        return out

    def _ticks_f(self, n: int) -> np.ndarray:
        """0.0 .. n-1 (float), cached."""
        if self._ar_f.shape[0] < n:
            self._ar_f = np.arange(max(n, 2 * self._ar_f.shape[0]), dtype=float)
        return self._ar_f[:n]

    def _run_one(self, i: int, sig, speed: np.ndarray) -> dict[str, np.ndarray]:
        """One wheelset row over one segment with the divergence guard (the reference's
        _run_wheelset on this row's state)."""
        ws = self.wheelsets[i]
        group = next((rows, kg) for rows, kg, _ in self._kgroups if i in rows)
        j = int(np.flatnonzero(group[0] == i)[0])
        kf = self.filters[ws] if group[1] is None else group[1].to_filter(j)
        one = np.array([i])
        z_i, u_i = sig.z[i], sig.u[i]
        n = z_i.shape[0]
        z = np.column_stack([z_i, sig.yaw_acc_w[i]]) if self.yaw_acc_measured[ws] else z_i
        x = np.empty((n, 6))
        diverged = np.zeros(n, dtype=bool)
        k = 0
        limit = self.cfg.estimator.divergence_limit
        span = n
        while k < n:
            e = min(n, k + span)
            xs = kf.run(u_i[k:e], z[k:e])
            forces = xs[:, [I_F, I_M]]
            bad = ~np.all(np.isfinite(forces), axis=1) | np.any(np.abs(forces) > limit, axis=1)
            if not bad.any():
                x[k:e] = xs
                k = e
                span = min(2 * span, n)
                continue
            jb = int(np.argmax(bad))
            x[k : k + jb] = xs[:jb]
            x[k + jb] = 0.0
            diverged[k + jb] = True
            kf.reset(u0=u_i[k + jb])
            k = k + jb + 1
            span = 64
        if group[1] is not None:
            group[1].from_filter(j)
        settle_len = self._sa.settle_len
        if diverged.any():
            self.divergences[ws] += int(diverged.sum())
            settling = np.flatnonzero(diverged) + int(self._start_age[i]) < settle_len
            msg = "wheelset %d: filter diverged %d time(s) (|F| or |M| > %g)%s; reset"
            if settling.any():
                log.info(msg, ws, settling.sum(), limit, " while its input filters settle after a (re)start")
            if not settling.all():
                log.warning(msg, ws, (~settling).sum(), limit, "")
        self._start_age[i] += n
        cut = [0, *(np.flatnonzero(diverged) + 1).tolist(), n]
        pieces = []
        for a, b in zip(cut[:-1], cut[1:], strict=True):
            if b <= a:
                continue
            if a > 0:
                self._sa.reset(one)
            pieces.append(
                self._sa.moments(
                    x[None, a:b, I_F],
                    x[None, a:b, I_M],
                    sig.vy_w[i : i + 1, a:b],
                    z_i[None, a:b, 3],
                    sig.yaw_acc_w[i : i + 1, a:b],
                    speed[a:b],
                    rows=one,
                )
            )
        res = {
            f: np.concatenate([getattr(p, f)[0] for p in pieces])
            for f in ("lateral_force", "yaw_moment", "mm", "count", "quality")
        }
        res["speed"] = np.concatenate([p.speed for p in pieces])
        if diverged[-1]:
            self._sa.reset(one)
        q = res["quality"].astype(np.int64)
        q[diverged] |= int(Quality.DIVERGED)
        idx = np.arange(n)
        a0 = self._reset_age[i]
        age = a0 + idx.astype(float)
        for r in (np.flatnonzero(diverged) + 1).tolist():
            if r < n:
                age[r:] = idx[r:] - r
        q[age < self.window_len] |= int(Quality.RESET)
        if diverged[-1]:
            self._reset_age[i] = 0.0
        elif np.isfinite(age[-1]):
            self._reset_age[i] = float(int(age[-1]) + 1)
        else:
            self._reset_age[i] = np.inf
        return {
            "lateral_force": x[:, I_F],
            "yaw_moment": x[:, I_M],
            "lateral_force_band": res["lateral_force"],
            "yaw_moment_band": res["yaw_moment"],
            "lateral_force_rms": np.sqrt(res["mm"][:, 0]),
            "yaw_moment_rms": np.sqrt(res["mm"][:, 1]),
            "mm": res["mm"],
            "count": res["count"],
            "quality": q,
            "creepage": sig.vy_w[i] / np.maximum(res["speed"], 1.0) - z_i[:, 3],
            "yaw_accel": sig.yaw_acc_w[i],
            "speed": res["speed"],
        }

    def _pool_write(self, parts: dict, block: AlignedBlock, n: int) -> int:
        """Append this block's rows of the pooled sources to the history ``_pbuf`` (sources, capacity,
        cols + 3): [moments, use, count, RESET bit] with every column zero where the source is not in
        use (so a pooled read is a plain sum / max / or over the sources; the same values as the
        reference's products with the use flag). Rows [pend - keep, pend) are the last ``_pool_keep``
        ticks before this block (zero rows before the first tick and before a reset). Returns the row
        of this block's first tick."""
        keep = self._pool_keep
        mm = parts["mm"]
        c = mm.shape[2]
        p0 = self._pool_reserve(n, c)
        buf = self._pbuf
        r_last = (
            int(np.flatnonzero(block.reset)[-1]) if block.reset.shape[0] == n and block.reset.any() else -1
        )
        if self._compiled:
            # the inputs copied into the kernel's work arrays (C-contiguous, their addresses known)
            addr = []
            for name, dtype in (
                ("mm", np.float64),
                ("bad", np.bool_),
                ("count", np.float64),
                ("quality", np.int64),
            ):
                a, a_p = self._kbuf(name, parts[name].shape, dtype)
                np.copyto(a, parts[name], casting="unsafe")
                addr.append(a_p)
            rc = self._k_write(
                len(self._pool_sources), n, c, buf.shape[1], p0, keep, r_last, *addr, self._k_src_p,
                int(Quality.RESET), self._pbuf_p,
            )  # fmt: skip
            if rc:
                raise RuntimeError(f"ae_vehicle_pool_write returned {rc}")
            return p0
        new = buf[:, p0 : p0 + n]
        p = self._pool_src_rows
        mmp = mm[p]
        use = np.isfinite(mmp).all(axis=2)
        use &= ~parts["bad"][p]
        new[:, :, :c] = 0.0
        np.copyto(new[:, :, :c], mmp, where=use[:, :, None])
        new[:, :, c] = use
        np.multiply(parts["count"][p], use, out=new[:, :, c + 1])
        np.multiply(parts["quality"][p] & int(Quality.RESET), use, out=new[:, :, c + 2])
        if r_last >= 0:
            buf[:, p0 - keep : p0 + r_last] = 0.0  # nothing from before a reset (long gap, time backwards)
        return p0

    def _pool_reserve(self, n: int, c: int) -> int:
        """Rows for ``n`` more ticks of ``c`` moment columns in the pooling history (grown, or the kept
        rows moved to the front, as needed): the first one's index. Setting ``_pend`` back to it undoes
        the reservation (the same rows are then reserved again)."""
        keep = self._pool_keep
        buf = self._pbuf
        if buf is None or buf.shape[2] != c + 3 or keep + n > buf.shape[1]:
            grown = np.zeros((len(self._pool_sources), keep + max(n, self.POOL_ROWS), c + 3))
            if buf is not None and buf.shape[2] == c + 3:
                grown[:, :keep] = buf[:, self._pend - keep : self._pend]
            self._pbuf = buf = grown
            self._pbuf_p = grown.ctypes.data
            self._pend = keep
        elif self._pend + n > buf.shape[1]:  # full: the kept rows to the front
            buf[:, :keep] = buf[:, self._pend - keep : self._pend]
            self._pend = keep
        p0 = self._pend
        self._pend = p0 + n
        return p0

    def _assess_stacked(
        self, parts: dict, block: AlignedBlock, t: np.ndarray, n: int, idx: np.ndarray | None
    ) -> dict[str, np.ndarray]:
        """Pooled moments, measure, mu, class and confidence of all wheelsets (see _assess), at the ticks
        ``idx`` (None: every tick); the pooling history is written for every tick."""
        p0 = self._pool_write(parts, block, n) if self._pool_sources else 0
        sub = idx is not None
        q = parts["quality"][:, idx] if sub else parts["quality"]
        badw = parts["bad"][:, idx] if sub else parts["bad"]
        mm = parts["mm"][:, idx] if sub else parts["mm"]
        count = parts["count"][:, idx] if sub else parts["count"]
        if self._pool_groups:
            ticks = idx if sub else self._ticks_i(n)
            mm, count, n_used = self._pool_read(parts["speed"][ticks], p0 + ticks, q, badw, mm, count)
            xi_rms = np.sqrt(mm[:, :, 3] / np.maximum(n_used, 1.0))
        else:  # every wheelset on its own moments: one source in use (x / 1.0 is x)
            xi_rms = np.sqrt(mm[:, :, 3])
        measure, spread = self.classifier.measure(mm)
        res = self.classifier.classify(measure, spread, count, q, creepage_rms=xi_rms)
        r = dict(parts)
        r["measure"] = res.measure
        if badw.any():
            r["mu"] = np.where(badw, np.nan, res.mu)
            r["cls"] = np.where(badw, 3, res.cls)
            r["confidence"] = np.where(badw, 0.0, res.confidence)
        else:
            r["mu"], r["cls"], r["confidence"] = res.mu, res.cls, res.confidence
        r["quality"] = res.quality
        r["creepage_rms"] = xi_rms
        if sub:
            for k in ("lateral_force_band", "yaw_moment_band", "mm"):
                r[k] = parts[k][:, idx]
            r["speed"] = parts["speed"][idx]
        if self.keep_series:
            for i, ws in enumerate(self.wheelsets):
                one = {k: r[k][i] for k in SERIES_KEYS if k not in ("t", "speed")}
                one["t"] = t
                one["speed"] = r["speed"]
                self._chunks[ws].append(one)
        return r

    def _ticks_i(self, n: int) -> np.ndarray:
        """0 .. n-1 (int64), cached."""
        if self._ar_i.shape[0] < n:
            self._ar_i = np.arange(max(n, 2 * self._ar_i.shape[0]), dtype=np.int64)
        return self._ar_i[:n]

    def _pool_read(self, speed, rows_at, q, badw, mm_own, count_own):
        """The pooled moments, counts and sources in use of every wheelset at the ticks whose history rows
        are ``rows_at`` (speed at those ticks); ORs the pooled sources' RESET and WARMUP into ``q`` and
        marks ``badw`` where no source has data (both in place). Wheelsets measured on their own moments
        keep ``mm_own`` / ``count_own``."""
        buf = self._pbuf
        cap, c3 = buf.shape[1], buf.shape[2]
        c = c3 - 3
        keep = self._pool_keep
        if (
            self._compiled
            and q.flags.c_contiguous
            and badw.flags.c_contiguous
            and q.dtype == np.int64
            and badw.dtype == np.bool_
        ):
            w, m = q.shape
            wm = w * m
            if len(self._k_prow) == w:  # every wheelset pooled: the three outputs in one new array
                block = np.empty(wm * (c + 2))
                base = block.ctypes.data
                out = (block[: wm * c].reshape(w, m, c), block[wm * c : wm * (c + 1)].reshape(w, m))
                out = (*out, block[wm * (c + 1) :].reshape(w, m))
                out_p = (base, base + 8 * wm * c, base + 8 * wm * (c + 1))
            else:
                out = (
                    np.array(mm_own, float, order="C"),
                    np.array(count_own, float, order="C"),
                    np.ones((w, m)),
                )
                out_p = tuple(a.ctypes.data for a in out)
            at_b, at_p = self._kbuf("at", (m,), np.int64)
            np.copyto(at_b, rows_at, casting="unsafe")
            v_b, v_p = self._kbuf("speed", (m,), np.float64)
            np.copyto(v_b, speed, casting="unsafe")
            rc = self._k_read(
                len(self._k_prow), self._k_psrc.shape[1], m, c, cap, keep, *self._k_static, at_p, v_p,
                self._v_min, self.dt, float(self.window_len), int(Quality.WARMUP), self._pbuf_p, *out_p,
                q.ctypes.data, badw.ctypes.data,
            )  # fmt: skip
            if rc:
                raise RuntimeError(f"ae_vehicle_pool_read returned {rc}")
            return out
        flat = buf.reshape(-1, c3)
        v = np.maximum(speed, self._v_min)
        out = None
        for rows, sp, gap, ahead in self._pool_groups:
            # a source ahead is read as it was when it ran over this rail: gap / speed ticks before
            d = np.minimum(np.rint(gap[:, :, None] / v / self.dt).astype(np.int64), keep)
            at = (sp * cap)[:, :, None] + rows_at - np.where(ahead[:, :, None], d, 0)
            r = flat[at]  # (W', S, N', cols + 3)
            acc = 0.0 + r[:, 0, :, :c]
            used = r[:, 0, :, c].copy()
            cnt = r[:, 0, :, c + 1].copy()
            rbits = r[:, 0, :, c + 2].astype(np.int64)
            for s_ in range(1, sp.shape[1]):
                acc += r[:, s_, :, :c]
                used += r[:, s_, :, c]
                np.maximum(cnt, r[:, s_, :, c + 1], out=cnt)
                rbits |= r[:, s_, :, c + 2].astype(np.int64)
            rbits[cnt < self.window_len] |= int(Quality.WARMUP)
            if out is None and len(rows) == q.shape[0]:  # one group of all wheelsets (the usual case)
                q |= rbits
                badw |= used == 0
                return acc, cnt, used
            if out is None:
                out = (mm_own.copy(), count_own.copy(), np.ones(q.shape))
            q[rows] |= rbits
            badw[rows] |= used == 0
            out[0][rows], out[1][rows], out[2][rows] = acc, cnt, used
        return out

    def _emit_stacked(
        self, r: dict[str, np.ndarray], t: np.ndarray, idx: np.ndarray, sub: bool
    ) -> list[AdhesionEstimate]:
        """One estimate per wheelset at each tick ``idx`` (``sub``: ``r`` holds those ticks only)."""
        if idx.size == 0:
            return []
        at = slice(None) if sub else idx
        lf = r["lateral_force_band"][:, at].tolist()
        ym = r["yaw_moment_band"][:, at].tolist()
        if "lateral_force_rms" in r:
            lfr, ymr = r["lateral_force_rms"][:, at].tolist(), r["yaw_moment_rms"][:, at].tolist()
        else:
            mm = r["mm"][:, at]
            lfr, ymr = np.sqrt(mm[:, :, 0]).tolist(), np.sqrt(mm[:, :, 1]).tolist()
        me, mu, cl, co, qu = (r[k][:, at].tolist() for k in ("measure", "mu", "cls", "confidence", "quality"))
        speed = r["speed"][at].tolist()
        out: list[AdhesionEstimate] = []
        wss = self.wheelsets
        for j, ti in enumerate(t[idx].tolist()):
            for i, ws in enumerate(wss):
                out.append(
                    AdhesionEstimate(
                        t=ti,
                        wheelset=ws,
                        lateral_force=lf[i][j],
                        yaw_moment=ym[i][j],
                        lateral_force_rms=lfr[i][j],
                        yaw_moment_rms=ymr[i][j],
                        measure=me[i][j],
                        mu=mu[i][j],
                        adhesion_class=CLASS_CODES[cl[i][j]],
                        confidence=co[i][j],
                        quality=qu[i][j],
                        speed=speed[j],
                    )
                )
        return out


# --- the fused compiled path: a whole block in one kernel call (edge/kernels/src/estimator.c) ----------
# the layouts of the kernel's constant arrays and pointer table (EP_*, ED_*, ET_* there, in this order)
_EP = ("K", "W", "NNODES", "NCOL", "NS", "NM", "NP", "IF", "IM", "STRIDE", "S", "P", "SMAX", "KEEP",
       "MISSING", "HELD", "RESET", "WARMUP", "FLOOR", "KFLAGS", "BSTRIDE", "NK")  # fmt: skip
_ED = ("DT", "LIMIT", "WINDOW", "VMIN")
_ET = ("IP", "DP", "X", "QA", "RESET", "SPEED", "T", "PREV_BAD", "WS_NODES", "PLAN", "PAR", "BSEC", "BSOS",
       "BUNIT", "BSTATE", "BUNPRIMED", "SOFF", "SOS", "ZUNIT", "ZI", "UNPRIMED", "PIDX", "PLEV",
       *(f"KMAT{i}" for i in range(8)), "KXI", "KX", "KUP", "KHP", "ROWS", "SA_STATE", "RESET_AGE",
       "START_AGE", "POOL_SRC", "PBUF", "PROW", "PSRC", "PGAP", "MEAS_IP", "MEAS_DP", "CLS_ON", "CLS_OFF",
       "WSNUM", "F64", "I64", "U8", "EMIT_F", "EMIT_I")  # fmt: skip
_T = {name: i for i, name in enumerate(_ET)}
_T_KXI, _T_SA, _T_PBUF, _T_CLS = _T["KXI"], _T["SA_STATE"], _T["PBUF"], _T["CLS_ON"]
_T_PREV, _T_AGE = _T["PREV_BAD"], _T["RESET_AGE"]


_ESTIMATE_FIELDS = ("t", "wheelset", "lateral_force", "yaw_moment", "lateral_force_rms", "yaw_moment_rms",
                    "measure", "mu", "adhesion_class", "confidence", "quality", "speed")  # fmt: skip


def _ticks(block: AlignedBlock, a: int, b: int) -> AlignedBlock:
    """Ticks ``a`` to ``b`` of ``block`` (its per-tick arrays sliced; a speed or reset array of
    another length, e.g. the empty default, is kept as it is)."""
    n = len(block)

    def cut(x: np.ndarray) -> np.ndarray:
        return x[a:b] if x.shape[0] == n else x

    return AlignedBlock(
        t=block.t[a:b],
        data={k: v[a:b] for k, v in block.data.items()},
        quality={k: q[a:b] for k, q in block.quality.items()},
        speed=cut(block.speed),
        reset=cut(block.reset),
    )


def _direct_estimates_ok() -> bool:
    """Whether an AdhesionEstimate whose ``__dict__`` is filled in is the one its ``__init__`` makes: a
    frozen dataclass with these fields in this order, no ``__post_init__``, no slots (checked on a
    probe: equal, same hash, same ``__dict__``)."""
    cls = AdhesionEstimate
    names = tuple(f.name for f in dataclasses.fields(cls))
    if names != _ESTIMATE_FIELDS or hasattr(cls, "__post_init__") or hasattr(cls, "__slots__"):
        return False
    values = (1.5, 2, -3.0, 4.0, 5.0, 6.0, 7.0, float("nan"), CLASS_CODES[1], 0.5, 9, 10.0)
    made = cls(*values)
    direct = object.__new__(cls)
    direct.__dict__.update(zip(names, values, strict=True))
    return made == direct and hash(made) == hash(direct) and vars(made) == vars(direct)


_DIRECT_ESTIMATES = _direct_estimates_ok()


class _FusedBlock:
    """The compiled estimator's block as one call of ``ae_estimator_block``: the stage kernels of the
    step-by-step compiled path (masks, conditioning, Kalman, moments, pooling, measure, classify) in
    the same order on the same numbers, so the same bits, without the Python between them.

    Built once per estimator where every stage is compiled and all wheelsets are one constant-gain
    group with a finite divergence limit (:meth:`build`, else None). It owns its input, scratch and
    output buffers (grown to the longest block seen, up to ``VehicleEstimator.FUSED_MAX`` ticks) and one
    table of every address the kernel needs; a call copies the block's arrays into the input buffers
    (one ``concatenate`` for the nodes' samples, one for their quality), refreshes the few table entries
    whose arrays a stage may have replaced (checked by identity), calls the kernel and turns its rows
    into estimates. A block the kernel hands back (a restart inside it, a divergence, a tick time that
    is not finite) carries on in the step-by-step code from the point the kernel reached."""

    def __init__(self, est: VehicleEstimator, kept: tuple) -> None:
        kg, acc = est._kg_all
        cond, sa, cl = est.conditioner, est._sa, est.classifier
        I64, F64 = kernels.I64, kernels.F64
        self.fn = kernels.function("ae_estimator_block", [I64] * 6 + [F64])
        self._sizes_fn = kernels.function("ae_estimator_sizes", [I64, F64, F64, F64])
        try:  # the rows as objects in one call (estimates.c), where they are made as _estimates makes them
            self._rows_fn = kernels.extension("estimates_from_rows") if _DIRECT_ESTIMATES else None
        except kernels.KernelsUnavailableError:  # a build older than this code: the Python loop
            self._rows_fn = None
        counts, sizes = np.zeros(3, dtype=np.int64), np.zeros(5, dtype=np.int64)
        self._sizes_fn(0, None, counts.ctypes.data, sizes.ctypes.data)
        if tuple(counts.tolist()) != (len(_EP), len(_ED), len(_ET)):
            raise kernels.KernelsUnavailableError(
                f"ae_estimator_block's tables have {counts.tolist()} entries, this code "
                f"{[len(_EP), len(_ED), len(_ET)]} (rebuild: pip install -e .)"
            )
        self.k = len(est.node_names)
        self.w = len(est.wheelsets)
        self.names = list(est.node_names)
        # the nodes' entries of a block's dict, in node order, as a tuple (one call)
        of_nodes = operator.itemgetter(*self.names)
        self._of_nodes = of_nodes if len(self.names) > 1 else (lambda d: (of_nodes(d),))
        ncol = NCOL if sa.fast is None else 2 * NCOL
        ip = {
            "K": self.k, "W": self.w, "NNODES": len(cond.names), "NCOL": ncol, "NS": kg.n,
            "NM": kg.Gt.shape[1], "NP": kg.Dt.shape[2], "IF": I_F, "IM": I_M, "STRIDE": est.stride,
            "S": len(est._pool_sources), "P": len(est._k_prow), "SMAX": est._k_psrc.shape[1],
            "KEEP": est._pool_keep, "MISSING": int(Quality.MISSING), "HELD": int(Quality.HELD),
            "RESET": int(Quality.RESET), "WARMUP": int(Quality.WARMUP), "FLOOR": int(kept[3]),
            "KFLAGS": 2 if kg._kernel.complex_v else 0, "BSTRIDE": cond._p_blend[4], "NK": cond._p_bank[0],
        }  # fmt: skip
        self.ncol = ncol
        self.pooled = ip["S"] > 0  # a pooling history to append to
        self.ip = np.array([ip[k] for k in _EP], dtype=np.int64)
        dp = {"DT": est.dt, "LIMIT": est.cfg.estimator.divergence_limit, "WINDOW": float(est.window_len),
              "VMIN": est._v_min}  # fmt: skip
        self.dp = np.array([dp[k] for k in _ED], dtype=np.float64)
        self.wsnum = np.array(est.wheelsets, dtype=np.int64)
        tab = np.zeros(len(_ET), dtype=np.int64)
        ptr = kernels.ptr
        _, _, _, pplan = cond._axes_args(np.zeros((self.k, 1, 6)), self.names)
        pidx, _ = cond._pairs_args(est._pair_list)
        bl, bank = cond._p_blend, cond._p_bank
        fixed = {
            "IP": ptr(self.ip, np.int64), "DP": ptr(self.dp), "WS_NODES": est._k_ws_nodes_p,
            "PLAN": pplan[0], "PAR": pplan[1], "BSEC": bl[0], "BSOS": bl[1], "BUNIT": bl[2], "BSTATE": bl[3],
            "BUNPRIMED": bl[5], "SOFF": bank[1], "SOS": bank[2], "ZUNIT": bank[3], "ZI": bank[4],
            "UNPRIMED": bank[5], "PIDX": pidx[0], "PLEV": pidx[1], "ROWS": ptr(sa._every, np.int64),
            "POOL_SRC": est._k_src_p, "PROW": est._k_static[0], "PSRC": est._k_static[1],
            "PGAP": est._k_static[2], "MEAS_IP": ptr(cl._measure_par[0], np.int64),
            "MEAS_DP": ptr(cl._measure_par[1]), "WSNUM": ptr(self.wsnum, np.int64),
        }  # fmt: skip
        for i, a in enumerate(kg._kernel.ptrs):
            fixed[f"KMAT{i}"] = a
        for key, a in fixed.items():
            tab[_T[key]] = a
        self.tab = tab
        self.tab_p = ptr(tab, np.int64)
        self.cap = 0
        self.max_ticks = est.FUSED_MAX
        self._views: dict[int, tuple] = {}
        self._tracked: tuple = ()
        self._kept = None
        self._grow(32)

    @classmethod
    def build(cls, est: VehicleEstimator) -> _FusedBlock | None:
        """The fused block of ``est``, or None where its configuration or stages are outside it."""
        if est._kg_all is None:
            return None
        kg, acc = est._kg_all
        cond, sa, cl = est.conditioner, est._sa, est.classifier
        if kg._kernel is None or not (cond.compiled and sa.compiled and cl.compiled):
            return None
        kept = cl._classify_tables()
        if kept is None or kg.Gt.shape[1] != 4 or kg.Dt.shape[2] != (5 if acc else 4):
            return None
        return cls(est, kept)

    def _grow(self, n: int) -> None:
        """Buffers for blocks of up to ``n`` ticks (their addresses into the table)."""
        cap = max(n, min(2 * self.cap, self.max_ticks))
        counts, sizes = np.zeros(3, dtype=np.int64), np.zeros(5, dtype=np.int64)
        self._sizes_fn(cap, self.ip.ctypes.data, counts.ctypes.data, sizes.ctypes.data)
        nf, ni, nu, nef, nei = sizes.tolist()
        k = self.k
        self.x = np.empty(k * cap * 6)
        self.qa = np.empty(k * cap, dtype=np.int64)
        self.reset = np.zeros(cap, dtype=bool)
        self.speed = np.empty(cap)
        self.t = np.empty(cap)
        self.f64, self.i64, self.u8 = np.empty(nf), np.empty(ni, dtype=np.int64), np.zeros(nu, dtype=bool)
        self.ef, self.ei = np.empty(nef), np.empty(nei, dtype=np.int64)
        for key, a in (("X", self.x), ("QA", self.qa), ("RESET", self.reset), ("SPEED", self.speed),
                       ("T", self.t), ("F64", self.f64), ("I64", self.i64), ("U8", self.u8),
                       ("EMIT_F", self.ef), ("EMIT_I", self.ei)):  # fmt: skip
            self.tab[_T[key]] = a.ctypes.data
        self.cap = cap
        self._views.clear()

    def _views_of(self, n: int, est: VehicleEstimator) -> tuple:
        """For an n-tick block: the input buffers' views (samples (K n, 6), quality, reset, speed, t),
        the Kalman recursion's form and the rotations' summation order for n ticks."""
        v = self._views.get(n)
        if v is None:
            k = self.k
            lf = int(first_order_lfilter(n, StackedConstantGain.LOOP_MAX))
            v = (self.x[: k * n * 6].reshape(k * n, 6), self.qa[: k * n], self.reset[:n], self.speed[:n],
                 self.t[:n], lf, int(est.conditioner._fma_sum[n > 1]))  # fmt: skip
            if len(self._views) > 64:
                self._views.clear()
            self._views[n] = v
        return v

    def _refresh(self, est: VehicleEstimator) -> bool:
        """The table entries of arrays a stage may have replaced since the last call; False where the
        classifier's tables are no longer ones the kernel takes."""
        tab = self.tab
        kg = est._kg_all[0]
        tracked = self._tracked
        if not (tracked and tracked[0] is est._node_bad_rows and tracked[1] is est._reset_age
                and tracked[2] is est._start_age and tracked[3] is kg.xi and tracked[4] is kg.x
                and tracked[5] is kg.u_prev and tracked[6] is kg.has_prev):  # fmt: skip
            tab[_T_KXI : _T_KXI + 4] = kg.kernel_state()  # (made C-contiguous arrays of their dtype)
            tab[_T_PREV] = kernels.ptr(est._node_bad_rows, np.bool_)
            tab[_T_AGE] = kernels.ptr(est._reset_age)
            tab[_T_AGE + 1] = kernels.ptr(est._start_age, np.int64)
            self._tracked = (est._node_bad_rows, est._reset_age, est._start_age, kg.xi, kg.x, kg.u_prev,
                             kg.has_prev)  # fmt: skip
        tab[_T_SA] = est._sa._state_table()
        kept = est.classifier._classify_tables()
        if kept is not self._kept:
            if kept is None or bool(kept[3]) != bool(self.ip[_EP.index("FLOOR")]):
                return False
            tab[_T_CLS], tab[_T_CLS + 1] = kept[1], kept[2]
            self._kept = kept
        return True

    def _estimates(self, rows: int) -> list[AdhesionEstimate]:
        """The kernel's first ``rows`` estimate rows as AdhesionEstimates (Python floats and ints as
        ``tolist`` gives them, as the step-by-step path builds them). Where AdhesionEstimate is the
        plain frozen dataclass (:data:`_DIRECT_ESTIMATES`), each is made as its ``__init__`` makes it,
        its fields set in its ``__dict__``, without ``__init__``'s one ``object.__setattr__`` per field:
        by one C call (``estimates_from_rows``, edge/kernels/src/estimates.c) where it is built, else
        by the loop below, which it follows step for step."""
        if self._rows_fn is not None:
            return self._rows_fn(AdhesionEstimate, CLASS_CODES, self.ef, self.ei, rows)
        fl = self.ef[: 9 * rows].tolist()
        il = self.ei[: 3 * rows].tolist()
        codes = CLASS_CODES
        out = []
        if _DIRECT_ESTIMATES:
            new, cls = object.__new__, AdhesionEstimate
            for r in range(rows):
                a, b = 9 * r, 3 * r
                e = new(cls)
                e.__dict__.update(
                    t=fl[a], wheelset=il[b], lateral_force=fl[a + 1], yaw_moment=fl[a + 2],
                    lateral_force_rms=fl[a + 3], yaw_moment_rms=fl[a + 4], measure=fl[a + 5], mu=fl[a + 6],
                    adhesion_class=codes[il[b + 1]], confidence=fl[a + 7], quality=il[b + 2], speed=fl[a + 8],
                )  # fmt: skip
                out.append(e)
            return out
        for r in range(rows):
            a, b = 9 * r, 3 * r
            out.append(
                AdhesionEstimate(
                    fl[a], il[b], *fl[a + 1 : a + 7], codes[il[b + 1]], fl[a + 7], il[b + 2], fl[a + 8]
                )
            )
        return out

    def process(self, est: VehicleEstimator, block: AlignedBlock, n: int) -> list[AdhesionEstimate]:
        """:meth:`VehicleEstimator._process_stacked` of ``block`` (n >= 1 ticks, no series)."""
        try:
            xs, qs = self._of_nodes(block.data), self._of_nodes(block.quality)
        except KeyError:  # an absent box: the step-by-step path fills it in
            return est._process_stacked(block, n)
        if not self._refresh(est):
            return est._process_stacked(block, n)
        if n > self.cap:
            self._grow(n)
        x2, qa, reset, speed, t, lf, fma = self._views_of(n, est)
        np.concatenate(xs, out=x2)
        np.concatenate(qs, out=qa, casting="unsafe")  # the reference's astype(int64)
        has_reset = block.reset.shape[0] == n
        if has_reset:
            np.copyto(reset, block.reset, casting="unsafe")
        if block.speed.shape[0] == n:
            np.copyto(speed, block.speed, casting="unsafe")
        else:
            speed.fill(np.nan)
        np.copyto(t, block.t, casting="unsafe")
        pooled = self.pooled
        p0 = est._pool_reserve(n, self.ncol) if pooled else 0
        cap = est._pbuf.shape[1] if pooled else 0
        self.tab[_T_PBUF] = est._pbuf_p if pooled else 0
        est.conditioner._last_f = None  # as signals_stacked leaves it
        m = self.fn(n, p0, cap, lf, fma, int(has_reset), self.tab_p)
        if m > 0:
            return self._estimates(m * self.w)
        if m == 0:
            return []
        if pooled:
            est._pend = p0  # the step-by-step code reserves the same rows again
        if m == -3:  # a tick time that is not finite: nothing was done
            return est._process_stacked(block, n)
        k, w, wn = self.k, self.w, self.w * n
        masks = self.u8[: 3 * k * n + 3 * wn]
        restart = masks[2 * k * n : 3 * k * n].reshape(k, n)
        wsm = masks[3 * k * n :].reshape(3, w, n)
        x3 = self.x[: k * n * 6].reshape(k, n, 6)
        if m == -1:  # a restart inside the block: on from the masks
            return est._process_stacked(block, n, masks=(x3, restart, wsm.copy()))
        if m == -2:  # a divergence: on from the conditioned signals, the Kalman state as before
            sig = Conditioner._signals_from(self.f64[: 10 * wn].copy(), w, n)
            parts = est._run_stacked_general(sig, est._speed(block, n), w, n)
            return est._finish_stacked(block, n, np.asarray(block.t, dtype=float), parts, wsm.copy())
        raise RuntimeError(f"ae_estimator_block returned {m}")


def block_from_streams(
    cfg: EdgeConfig,
    streams: dict,
    *,
    speed: np.ndarray | float | None = None,
    t: np.ndarray | None = None,
) -> AlignedBlock:
    """An :class:`AlignedBlock` straight from simulator sensor streams (no CAN): for tests and studies.

    ``streams`` maps node name to an object with ``t_sample`` (M,), ``values`` (M, 6) and optionally
    ``dropped`` (M,) (a :class:`edge.sim.sensors.SensorStream`). Values are linearly interpolated to the
    tick grid ``t`` (default: the ticks k*dt inside the first stream's span); a dropped sample is replaced
    by the previous one and flagged HELD. ``speed`` is a constant, a per-tick array or None (NaN).
    """
    dt = cfg.align.step
    first = next(iter(streams.values()))
    if t is None:
        k0 = int(np.ceil(first.t_sample[0] / dt - 1e-9))
        k1 = int(np.floor(first.t_sample[-1] / dt + 1e-9))
        t = np.arange(k0, k1 + 1) * dt
    data, quality = {}, {}
    for name, s in streams.items():
        v = np.asarray(s.values, dtype=float).copy()
        dropped = np.asarray(getattr(s, "dropped", np.zeros(v.shape[0], bool)), dtype=bool)
        if dropped.any():
            idx = np.maximum.accumulate(np.where(~dropped, np.arange(v.shape[0]), 0))
            v = v[idx]
        data[name] = np.column_stack([np.interp(t, s.t_sample, v[:, j]) for j in range(6)])
        held = np.interp(t, s.t_sample, dropped.astype(float)) > 0
        quality[name] = np.where(held, int(Quality.HELD), 0).astype(np.uint8)
    if speed is None:
        sp = np.full(t.shape, np.nan)
    else:
        sp = np.broadcast_to(np.asarray(speed, dtype=float), t.shape).copy()
    return AlignedBlock(t=t, data=data, quality=quality, speed=sp, reset=np.zeros(t.shape, dtype=bool))
