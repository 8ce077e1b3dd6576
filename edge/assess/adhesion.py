"""Adhesion assessment: from the estimated contact forces to a normalised measure, mu, class, confidence.

Two methods (``assessment.method``):

* ``paper`` — the baseline of Hubbard et al. section 3, kept exactly: the 5 s (``assessment.window``)
  moving RMS of the estimated yaw moment M_FF divided by the moving RMS (same window) of the wheelset yaw
  acceleration; no band-limiting. A calibrated look-up turns the ratio into mu.

* ``creep_slope`` (default) — the effective lateral creep coefficient of the wheelset. The lateral
  creepage of a wheelset is xi_y = (y_w' - y_t')/V - (psi_w - psi_t); the track's own yaw angle is
  psi_t = dy_t/dx = y_t'/V, so the track terms cancel and xi_y = y_w'/V - psi_w with ABSOLUTE lateral
  velocity and yaw, both measured after conditioning. The contact force follows F ~ -f_eff xi_y, with
  f_eff = 2 f22 x (Polach initial-slope factor, ~0.7 dry .. 0.2 wet, physics-facts 1.3) x (saturation
  at large creepage, which separates low from very low adhesion). The measure is the windowed
  least-squares slope f_eff = -<F xi>/<xi xi> of the band-limited (``assessment.band_hz``, the paper's
  own further work) force estimate on the band-limited creepage, over the window. Both signals go
  through the same band-pass, so the slope of the linear part is unbiased by the filter.

Windows: ``boxcar`` (the paper's moving window) or ``ewm`` (exponentially weighted, same mean age);
``assessment.window`` / ``assessment.window_kind`` set them for ``creep_slope``; ``paper`` always uses
the paper's 5 s boxcar. ``assessment.combine`` (creep_slope only) picks whose moments a wheelset's
measure uses: its own, its bogie's trailing wheelset (the default: the leading wheelset of a bogie is in
flange contact far more often at low adhesion, and flange force is not creep force), or the bogie's
two wheelsets pooled. Speed comes from GNSS (``block.speed``) or the fallback
``assessment.speed_fallback`` (flag NO_SPEED); below ``assessment.min_speed`` the tick is LOW_SPEED
and has no mu.

Everything is stateful and chunk-invariant (filter states and window tails carried between calls).

Compiled kernels (``edge/kernels/src/assess.c``, docs/kernels-assess.md): :class:`StackedAssessor`,
:class:`StackedMovingMean` and :class:`Classifier` take ``compiled`` (None: ``ADHESION_EDGE_KERNELS``) and
then run each call as one C call on their own state arrays, with the numpy code here as the reference
(it runs where an argument is outside what the kernel takes, e.g. another dtype).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import edge.kernels as kernels
from edge.assess.calibration import (
    Lookup,
    PointerTable,
    assess_kernel,
    contiguous,
    kernel_table_ok,
    kptr,
    kptr_in,
    libm_agrees,
)
from edge.config import AssessmentConfig
from edge.estimate.filterdesign import butter_bandpass_sos
from edge.estimate.iir import lfilter, sosfilt
from edge.estimate.scipy_kernels import erf
from edge.records import AdhesionClass, Quality

CLASS_CODES = (AdhesionClass.DRY, AdhesionClass.LOW, AdhesionClass.VERY_LOW, AdhesionClass.UNKNOWN)
PAPER_WINDOW = 5.0  # s: the paper's moving RMS window (boxcar); the 'paper' method always uses it
NCOL = 7  # windowed moments: F^2, M^2, F xi, xi^2, yaw_acc^2, F xi^3, xi^4


def window_of(cfg: AssessmentConfig) -> tuple[float, str]:
    """(window length s, kind) of the method: the paper's 5 s boxcar, or the configured window."""
    if cfg.method == "paper":
        return PAPER_WINDOW, "boxcar"
    return cfg.window, cfg.window_kind


def _row_index(rows, count: int, every: np.ndarray) -> np.ndarray | None:
    """``rows`` (None, a slice, an index or boolean array) as int64 indices for a kernel; None if it is
    something else (then the numpy reference handles it)."""
    if rows is None:
        return every
    if isinstance(rows, slice):
        return every[rows]
    r = np.asarray(rows)
    if r.dtype == np.bool_:
        return np.flatnonzero(r) if r.shape == (count,) else None
    if r.ndim != 1 or r.dtype.kind not in "iu":
        return None
    return r if r.dtype == np.int64 and r.flags.c_contiguous else np.ascontiguousarray(r, dtype=np.int64)


class MovingMean:
    """Moving mean over ``length`` samples of (N, C) arrays, boxcar or exponentially weighted.

    Before the window is full the mean is over the samples seen since the last reset (and ``count``
    tells how many), so warm-up values are unbiased but noisier.
    """

    def __init__(self, length: int, ncols: int, kind: str = "boxcar") -> None:
        if length < 1:
            raise ValueError("window length must be >= 1 sample")
        if kind not in ("boxcar", "ewm"):
            raise ValueError(f"window kind must be 'boxcar' or 'ewm', got {kind!r}")
        self.length = int(length)
        self.ncols = ncols
        self.kind = kind
        # ewm with the same mean age as the boxcar ((L-1)/2 samples): alpha = 2/(L+1)
        self.alpha = 2.0 / (self.length + 1.0)
        self.reset()

    def reset(self) -> None:
        self.tail = np.zeros((0, self.ncols + 1))  # last L-1 rows of [x * weight, weight]
        self.count = 0.0
        self.zi = np.zeros((1, self.ncols))
        self.zw = np.zeros(1)

    def __call__(self, x: np.ndarray, weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Windowed means of ``x`` (N, C); ``weight`` (N,) of 0/1 excludes samples (e.g. settling).

        Returns the means (NaN while no sample has weight) and the weighted sample count so far.
        """
        n = x.shape[0]
        w_in = np.ones(n) if weight is None else np.asarray(weight, dtype=float)
        counts = self.count + np.cumsum(w_in)
        self.count = float(counts[-1]) if n else self.count
        xw = x * w_in[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.kind == "ewm":
                if n == 0:  # lfilter's kernel returns an uninitialised final state for an empty input
                    return np.empty((0, self.ncols)), counts
                a = self.alpha
                y, self.zi = lfilter([a], [1.0, a - 1.0], xw, axis=0, zi=self.zi)
                w, self.zw = lfilter([a], [1.0, a - 1.0], w_in, zi=self.zw)  # bias correction
                return np.where(w[:, None] > 0, y / w[:, None], np.nan), counts
            L = self.length
            buf = np.vstack([self.tail, np.column_stack([xw, w_in])])
            c = np.vstack([np.zeros((1, self.ncols + 1)), np.cumsum(buf, axis=0)])
            m = self.tail.shape[0]
            end = m + np.arange(1, n + 1)
            start = np.maximum(end - L, 0)
            s = c[end] - c[start]
            self.tail = buf[-(L - 1) :] if L > 1 else buf[:0]
            return np.where(s[:, -1:] > 0, s[:, :-1] / s[:, -1:], np.nan), counts


@dataclass
class Moments:
    """Per-tick windowed moments of one wheelset (what the measure is computed from)."""

    lateral_force: np.ndarray  # band-limited F_FF (N,)
    yaw_moment: np.ndarray  # band-limited M_FF (N,)
    mm: np.ndarray  # (N, NCOL) windowed means (see NCOL); (N, 2 NCOL) with a fast window
    count: np.ndarray  # (N,) samples in the window so far
    quality: np.ndarray  # (N,) Quality bits: NO_SPEED, LOW_SPEED, WARMUP
    speed: np.ndarray  # (N,) m/s used


@dataclass
class AssessmentOutput:
    """Per-tick results of one wheelset (all (N,) arrays)."""

    measure: np.ndarray
    spread: np.ndarray  # relative standard error of the measure (log units)
    mu: np.ndarray
    cls: np.ndarray  # index into CLASS_CODES
    confidence: np.ndarray
    quality: np.ndarray  # Quality bits


class Assessor:
    """Band-limiting and windowed moments of one wheelset (stateful)."""

    def __init__(self, cfg: AssessmentConfig, fs: float) -> None:
        self.cfg = cfg
        self.fs = fs
        lo, hi = cfg.band_hz
        if not 0 < lo < hi < fs / 2:
            raise ValueError(f"assessment.band_hz must satisfy 0 < lo < hi < fs/2, got {cfg.band_hz}")
        self.sos = butter_bandpass_sos(2, (lo, hi), fs)
        window, self.window_kind = window_of(cfg)
        self.window_len = max(1, int(round(window * fs)))
        fast = cfg.fast_window if cfg.method == "creep_slope" else None
        self.fast_len = None if fast is None else max(1, int(round(fast * fs)))
        self.settle_len = int(round(cfg.settle * fs))
        self.reset()

    def reset(self) -> None:
        self.seen = 0  # ticks since the last reset (the settling clock)
        self.zi = np.zeros((self.sos.shape[0], 2, 4))
        # columns: F^2, M^2, F xi, xi^2, yaw_acc^2 (then the same over the fast window, if any)
        self.mean = MovingMean(self.window_len, NCOL, self.window_kind)
        self.fast = None if self.fast_len is None else MovingMean(self.fast_len, NCOL, self.window_kind)

    def moments(
        self,
        F: np.ndarray,
        M: np.ndarray,
        vy_w: np.ndarray,
        psi_w: np.ndarray,
        yaw_acc: np.ndarray,
        speed: np.ndarray,
    ) -> Moments:
        acfg = self.cfg
        n = F.shape[0]
        q = np.zeros(n, dtype=np.int64)
        vel = np.asarray(speed, dtype=float)
        no_speed = ~np.isfinite(vel)
        vel = np.where(no_speed, acfg.speed_fallback, vel)
        q[no_speed] |= int(Quality.NO_SPEED)
        q[vel < acfg.min_speed] |= int(Quality.LOW_SPEED)
        xi = vy_w / np.maximum(vel, 1.0) - psi_w
        raw = np.column_stack([F, M, xi, yaw_acc])
        band, self.zi = sosfilt(self.sos, raw, axis=0, zi=self.zi)
        Fb, Mb, xib, _ = band.T
        x2 = xib * xib
        prods = np.column_stack([Fb * Fb, Mb * Mb, Fb * xib, x2, yaw_acc * yaw_acc, Fb * xib * x2, x2 * x2])
        if acfg.method == "paper":
            # the paper's RMS is of the moment estimate as it comes out of the filter (no band-limit)
            prods[:, 1] = M * M
        # samples taken while the conditioning filters settle after a (re)start do not count
        weight = (self.seen + np.arange(n) >= self.settle_len).astype(float)
        self.seen += n
        mm, counts = self.mean(prods, weight)
        if self.fast is not None:
            mm = np.hstack([mm, self.fast(prods, weight)[0]])
        q[counts < self.window_len] |= int(Quality.WARMUP)
        return Moments(lateral_force=Fb, yaw_moment=Mb, mm=mm, count=counts, quality=q, speed=vel)


class Classifier:
    """Measure -> mu, class and confidence, with the calibrated look-up (shared by all wheelsets)."""

    def __init__(
        self, cfg: AssessmentConfig, fs: float, lookup: Lookup | None, compiled: bool | None = None
    ) -> None:
        self.cfg = cfg
        self.lookup = lookup
        lo, hi = cfg.band_hz
        window, _ = window_of(cfg)
        self.window_len = max(1, int(round(window * fs)))
        # effective number of independent samples in one window (for the spread): 2 x bandwidth x window
        self.n_eff = max(2.0, 2.0 * (hi - lo) * window)
        self.n_eff_fast = max(2.0, 2.0 * (hi - lo) * (cfg.fast_window or window))
        classes = dict(lookup.classes) if lookup is not None and lookup.classes else None
        self.low = classes["low"] if classes else cfg.classes.low
        self.very_low = classes["very_low"] if classes else cfg.classes.very_low
        # assessment.min_creepage_rms: the mu an unsaturated wet reading is reported as (the lowest level)
        self.unsaturated_mu = min(p[1] for p in lookup.points) if lookup is not None else None
        # the kernels compare against thresholds: used only where this libm gives numpy's bits
        self.compiled = kernels.wanted(compiled) and libm_agrees()
        self._measure_par = (
            np.array([cfg.method == "paper", cfg.dry_baseline is not None], dtype=np.int64),
            np.array(
                [
                    self.n_eff,
                    self.n_eff_fast,
                    float(cfg.saturation_weight),
                    1.0 if cfg.dry_baseline is None else float(cfg.dry_baseline),
                ]
            ),
        )
        self._kc: tuple | None = None  # (lookup, pointers of the classify parameters and tables)

    def _slope(self, mm: np.ndarray, n_eff: float) -> tuple[np.ndarray, np.ndarray]:
        k2 = -mm[..., 2] / mm[..., 3]  # least-squares slope (weights xi^2)
        r2 = mm[..., 2] ** 2 / (mm[..., 0] * mm[..., 3])
        # clip(x, lo, hi) as minimum(maximum(x, lo), hi): the same values (NaN stays NaN), fewer calls
        lo, hi = np.minimum(np.maximum(1.0 - r2, 1e-6), 1.0), np.minimum(np.maximum(r2, 1e-6), 1.0)
        spread = np.sqrt(lo / (hi * n_eff))
        beta = self.cfg.saturation_weight
        if beta <= 0.0:
            return k2, spread
        # slope weighted towards the large creepages (weights xi^4): below k2 when the creep curve
        # saturates, equal to it on the linear part; the measure is their weighted geometric mean
        k4 = -mm[..., 5] / mm[..., 6]
        k4 = np.maximum(k4, 1e-3 * np.abs(k2))
        return np.sign(k2) * np.abs(k2) ** (1.0 - beta) * k4**beta, spread

    def _measure_compiled(self, mm) -> tuple[np.ndarray, np.ndarray] | None:
        if not isinstance(mm, np.ndarray) or mm.dtype != np.float64 or mm.ndim < 1:
            return None
        ncol = mm.shape[-1]
        if ncol not in (NCOL, 2 * NCOL):
            return None
        mm = contiguous(mm)
        measure, spread = np.empty(mm.shape[:-1]), np.empty(mm.shape[:-1])
        ip, dp = self._measure_par
        assess_kernel("ae_assess_measure")(
            measure.size, ncol, kptr(mm), kptr(ip), kptr(dp), kptr(measure), kptr(spread)
        )
        return measure, spread

    def measure(self, mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The method's measure and its relative spread from windowed moments (N, NCOL or 2 NCOL), or
        stacked (W, N, NCOL or 2 NCOL) for W wheelsets (the same per-element arithmetic)."""
        if self.compiled:
            res = self._measure_compiled(mm)
            if res is not None:
                return res
        n = mm.shape[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.cfg.method == "paper":
                measure = np.sqrt(mm[..., 1]) / np.sqrt(mm[..., 4])
                spread = np.full(n, 1.0 / np.sqrt(self.n_eff))
            else:
                # least-squares slope of F on xi; its relative standard error from the correlation
                measure, spread = self._slope(mm[..., :NCOL], self.n_eff)
                if mm.shape[-1] == 2 * NCOL:
                    # fast window: the smaller slope wins (falls fast, recovers slowly: the safe side)
                    fm, fs_ = self._slope(mm[..., NCOL:], self.n_eff_fast)
                    take = np.isfinite(fm) & ~(fm >= measure)
                    measure = np.where(take, fm, measure)
                    spread = np.where(take, fs_, spread)
        measure = np.where(np.isfinite(measure), measure, np.nan)
        if self.cfg.method == "creep_slope" and self.cfg.dry_baseline is not None:
            # relative to the vehicle's own dry slope: the contact law's stiffness, conicity and wear cancel
            measure = measure / self.cfg.dry_baseline
        spread = np.where(np.isfinite(spread), spread, 1.0)
        return measure, spread

    def classify(
        self,
        measure: np.ndarray,
        spread: np.ndarray,
        count: np.ndarray,
        quality: np.ndarray,
        creepage_rms: np.ndarray | None = None,
    ) -> AssessmentOutput:
        """mu, class, confidence per tick. ``creepage_rms`` (the windowed band-limited lateral creepage
        RMS behind the measure) is used by ``assessment.min_creepage_rms``. The class is a function of
        the tick's mu alone, so it carries no state between blocks.

        Stacked wheelsets: (W, N) arrays in, (W, N) arrays out."""
        if self.compiled:
            res = self._classify_compiled(measure, spread, count, quality, creepage_rms)
            if res is not None:
                return res
        n = measure.shape
        q = np.asarray(quality, dtype=np.int64).copy()
        if self.lookup is None:
            mu = np.full(n, np.nan)
            q |= int(Quality.UNCALIBRATED)
        else:
            mu = self.lookup(measure)
            mu_table = mu  # the table's mu (the look-up is a pure function: reused below, not recomputed)
            floor = self.cfg.min_creepage_rms
            if floor is not None and self.cfg.method == "creep_slope" and creepage_rms is not None:
                # wet but unsaturated: low and very low read alike, so report the safe side
                unsaturated = (np.asarray(creepage_rms) < floor) & (mu < self.low)
                mu = np.where(unsaturated, self.unsaturated_mu, mu)
                q[unsaturated] |= int(Quality.LOW_EXCITATION)
        weak = (q & int(Quality.LOW_EXCITATION)) != 0
        mu = np.where((q & int(Quality.LOW_SPEED)) != 0, np.nan, mu)
        cls = np.full(n, 3, dtype=np.int8)
        ok = np.isfinite(mu)
        cls[ok] = 0
        cls[ok & (mu < self.low)] = 1
        cls[ok & (mu < self.very_low)] = 2
        conf = np.zeros(n)
        if self.lookup is not None:
            # spread of log(mu) = |dlog mu / dlog measure| x relative spread of the measure; confidence is
            # the probability that the class does not change under that spread (normal approximation)
            s_mu = np.abs(self.lookup.log_slope(measure)) * spread + 1e-3
            if self.lookup.upper is not None:
                # the calibration laws disagree: mu is the lowest they allow, the upper table the highest;
                # half that gap (log) counts as one more standard deviation of log(mu)
                with np.errstate(invalid="ignore", divide="ignore"):
                    gap = np.log(self.lookup.upper_mu(measure) / mu_table)
                s_mu = np.sqrt(s_mu**2 + np.where(np.isfinite(gap), 0.5 * gap, 0.0) ** 2)
            lm = np.log(np.where(ok, mu, 1.0))
            d = np.minimum(np.abs(lm - np.log(self.low)), np.abs(lm - np.log(self.very_low)))
            conf = np.where(ok, 0.5 * (1.0 + erf(d / (s_mu * np.sqrt(2.0)))), 0.0)
            conf = np.where(count < self.window_len, conf * count / self.window_len, conf)
            # a low-excitation reading is a safe-side guess between low and very low, not a finding
            conf = np.where(weak, np.minimum(conf, 0.5), conf)
        return AssessmentOutput(measure=measure, spread=spread, mu=mu, cls=cls, confidence=conf, quality=q)

    def _classify_tables(self) -> tuple | None:
        """(arrays kept alive, pointers: parameters with the floor on, with it off, then the doubles and
        tables) of the classify kernel; None where this look-up is not one the kernel reproduces.
        Rebuilt when ``lookup`` is another object."""
        lk = self.lookup
        if self._kc is not None and self._kc[0] is lk and self._kc[1] == id(self):
            return self._kc[2]
        tables = [] if lk is None else [lk._log_table] + ([lk._upper_table._log_table] if lk.upper else [])
        kept = None
        if all(kernel_table_ok(t[1]) for t in tables):
            a = self.cfg
            floor = a.min_creepage_rms if a.method == "creep_slope" else None
            ip = np.array(
                [
                    lk is not None,
                    len(tables) > 1,
                    lk is not None and floor is not None,
                    tables[0][1].size if tables else 0,
                    tables[1][1].size if len(tables) > 1 else 0,
                    int(Quality.UNCALIBRATED),
                    int(Quality.LOW_EXCITATION),
                    int(Quality.LOW_SPEED),
                ],
                dtype=np.int64,
            )
            ip_off = ip.copy()
            ip_off[2] = 0  # no creepage RMS given: the floor does not apply
            dp = np.array(
                [
                    self.low,
                    self.very_low,
                    np.log(self.low),
                    np.log(self.very_low),
                    np.nan if floor is None else float(floor),
                    np.nan if self.unsaturated_mu is None else self.unsaturated_mu,
                    float(self.window_len),
                    tables[0][0] if tables else 1.0,
                    tables[1][0] if len(tables) > 1 else 1.0,
                    lk.log_fallback if lk is not None else 0.0,
                ]
            )
            arrays = [dp]
            for i in range(2):
                arrays += [tables[i][1], tables[i][2], tables[i][3]] if i < len(tables) else [None] * 3
            ptrs = [0 if x is None else kptr(x) for x in arrays]
            on, off = (np.array([kptr(i), *ptrs], dtype=np.int64) for i in (ip, ip_off))
            kept = ((ip, ip_off, arrays, on, off), kptr(on), kptr(off), bool(ip[2]))
        self._kc = (lk, id(self), kept)
        return kept

    def _classify_compiled(self, measure, spread, count, quality, creepage_rms) -> AssessmentOutput | None:
        """classify() as one kernel call; None where the arguments are outside what the kernel takes."""
        kept = self._classify_tables()
        if kept is None or not isinstance(measure, np.ndarray) or measure.dtype != np.float64:
            return None
        _, table_on, table_off, floor_on = kept
        shape = measure.shape
        spread_a, count_a, q_in = np.asarray(spread), np.asarray(count), np.asarray(quality)
        if spread_a.shape != shape or count_a.shape != shape or q_in.shape != shape:
            return None
        if spread_a.dtype != np.float64 or count_a.dtype.kind not in "iuf" or q_in.dtype.kind not in "iu":
            return None
        crms = None
        if floor_on and creepage_rms is not None:
            crms = np.asarray(creepage_rms)
            if crms.shape != shape or crms.dtype != np.float64:
                return None
            crms = contiguous(crms)
        ins = (
            measure,
            spread_a,
            count_a if count_a.dtype == np.float64 else count_a.astype(np.float64),
            q_in if q_in.dtype == np.int64 else q_in.astype(np.int64),
        )
        k = measure.size
        out, q, cls = np.empty(2 * k), np.empty(shape, dtype=np.int64), np.empty(shape, dtype=np.int8)
        keep: list = []
        assess_kernel("ae_assess_classify")(
            k, *(kptr_in(a, keep) for a in ins), None if crms is None else kptr(crms),
            table_off if crms is None else table_on, kptr(out), kptr(q), kptr(cls.view(np.uint8)),
        )  # fmt: skip
        mu, conf = out[:k].reshape(shape), out[k:].reshape(shape)
        return AssessmentOutput(measure=measure, spread=spread, mu=mu, cls=cls, confidence=conf, quality=q)


class StackedMovingMean:
    """:class:`MovingMean` of W wheelsets at once: ``x`` (N, W, C), ``weight`` (N, W); the state of
    wheelset i in row i. Per wheelset the arithmetic is MovingMean's: the exponential window is the same
    first-order filter per column; the boxcar keeps the last L-1 rows of every wheelset, zero rows (of
    zero weight) in front of a wheelset restarted less than L-1 ticks ago, so the cumulative sum starts
    at the same row as MovingMean's and adds only exact zeros before it."""

    def __init__(self, length: int, ncols: int, kind: str, count: int, compiled: bool | None = None) -> None:
        MovingMean(length, ncols, kind)  # the same argument checks
        self.length = int(length)
        self.ncols = ncols
        self.kind = kind
        self.alpha = 2.0 / (self.length + 1.0)
        a = self.alpha
        self._b, self._a = np.array([a]), np.array([1.0, a - 1.0])  # as MovingMean's lfilter gets them
        self.w = count
        self.tail = np.zeros((self.length - 1, count, ncols + 1))
        self.count = np.zeros(count)
        self.zi = np.zeros((1, count, ncols))
        self.zw = np.zeros((1, count))
        self._every = np.arange(count, dtype=np.int64)
        self._ipar = np.array([1 if kind == "ewm" else 0, self.length], dtype=np.int64)
        self._dpar = np.array([a, a - 1.0])  # alpha, a[1] of the filter, as the reference's lfilter gets them
        self.compiled = kernels.wanted(compiled)

    def reset(self, rows=None) -> None:
        sel = slice(None) if rows is None else rows
        self.tail[:, sel] = 0.0
        self.count[sel] = 0.0
        self.zi[:, sel] = 0.0
        self.zw[:, sel] = 0.0

    def state(self) -> tuple[np.ndarray, ...]:
        """The arrays the kernels update: tail, count, zi, zw."""
        return (self.tail, self.count, self.zi, self.zw)

    def _call_compiled(self, x, w_in, rows) -> tuple[np.ndarray, np.ndarray] | None:
        r = _row_index(rows, self.w, self._every)
        if r is None or not isinstance(x, np.ndarray) or x.ndim != 3 or x.dtype != np.float64:
            return None
        n, w, c = x.shape
        w_in = np.asarray(w_in)
        if c != self.ncols or r.shape[0] != w or w_in.shape != (n, w) or w_in.dtype != np.float64:
            return None
        x, w_in = contiguous(x), contiguous(w_in)
        out, cnt, rowbuf = np.empty((n, w, c)), np.empty((n, w)), np.empty(w, dtype=np.int64)
        rc = assess_kernel("ae_assess_window")(
            w, n, self.w, c, kptr(r), kptr(rowbuf), kptr(self._ipar), kptr(self._dpar),
            *(kptr(a) for a in self.state()), kptr(x), kptr(w_in), kptr(out), kptr(cnt),
        )  # fmt: skip
        return None if rc else (out, cnt)  # rc: rows out of range or repeated (state untouched)

    def __call__(self, x: np.ndarray, w_in: np.ndarray, rows=None) -> tuple[np.ndarray, np.ndarray]:
        """Means (N, W', C) (NaN while no sample has weight) and counts (N, W') of the rows ``rows``
        (default: all W)."""
        if self.compiled:
            res = self._call_compiled(x, w_in, rows)
            if res is not None:
                return res
        sel = slice(None) if rows is None else rows
        n, w = x.shape[0], x.shape[1]
        counts = self.count[sel] + np.cumsum(w_in, axis=0)
        if n:
            self.count[sel] = counts[-1]
        xw = x * w_in[:, :, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.kind == "ewm":
                if n == 0:  # lfilter's kernel returns an uninitialised final state for an empty input
                    return np.empty((0, w, self.ncols)), counts
                wc = w * self.ncols
                # the weights filtered as w more columns of the same call (each column on its own)
                cols = np.concatenate([xw.reshape(n, wc), w_in], axis=1)
                zi = np.concatenate([self.zi[:, sel].reshape(1, wc), self.zw[:, sel]], axis=1)
                y, zf = lfilter(self._b, self._a, cols, axis=0, zi=zi)
                self.zi[:, sel] = zf[:, :wc].reshape(1, w, self.ncols)
                self.zw[:, sel] = zf[:, wc:]
                ww = y[:, wc:, None]
                y = y[:, :wc].reshape(n, w, self.ncols)
                return np.where(ww > 0, y / ww, np.nan), counts
            L = self.length
            buf = np.concatenate([self.tail[:, sel], np.concatenate([xw, w_in[:, :, None]], axis=2)])
            c = np.concatenate([np.zeros((1, w, self.ncols + 1)), np.cumsum(buf, axis=0)])
            end = L - 1 + np.arange(1, n + 1)
            s = c[end] - c[end - L]
            self.tail[:, sel] = buf[buf.shape[0] - (L - 1) :]
            return np.where(s[:, :, -1:] > 0, s[:, :, :-1] / s[:, :, -1:], np.nan), counts


class StackedAssessor:
    """:class:`Assessor` of W wheelsets at once (wheelset i in row i of every state array): the same
    band-pass and windows with the same arithmetic per wheelset, one filter call over all wheelsets'
    columns. ``rows`` (an index array) runs a subset, e.g. one wheelset after a divergence reset."""

    def __init__(self, cfg: AssessmentConfig, fs: float, count: int, compiled: bool | None = None) -> None:
        proto = Assessor(cfg, fs)
        self.cfg = cfg
        self.sos = proto.sos
        self.window_kind = proto.window_kind
        self.window_len = proto.window_len
        self.fast_len = proto.fast_len
        self.settle_len = proto.settle_len
        self.w = count
        self.compiled = kernels.wanted(compiled)
        self.mean = StackedMovingMean(self.window_len, NCOL, self.window_kind, count, compiled=self.compiled)
        self.fast = (
            None
            if self.fast_len is None
            else StackedMovingMean(self.fast_len, NCOL, self.window_kind, count, compiled=self.compiled)
        )
        self.zi = np.zeros((self.sos.shape[0], 2, count, 4))
        self.seen = np.zeros(count, dtype=np.int64)
        self._every = np.arange(count, dtype=np.int64)
        f = self.fast
        self._ipar = np.array(
            [
                self.sos.shape[0],
                self.settle_len,
                1 if cfg.method == "paper" else 0,
                int(Quality.NO_SPEED),
                int(Quality.LOW_SPEED),
                int(Quality.WARMUP),
                *self.mean._ipar,
                *(f._ipar if f is not None else (-1, 1)),
                count,
                NCOL if f is None else 2 * NCOL,
            ],
            dtype=np.int64,
        )
        self._dpar = np.array(
            [
                float(cfg.speed_fallback),
                float(cfg.min_speed),
                float(self.window_len),
                *self.mean._dpar,
                *(f._dpar if f is not None else (0.0, 0.0)),
            ]
        )
        self._sos = np.ascontiguousarray(self.sos, dtype=np.float64)
        self._pointers = PointerTable()

    def reset(self, rows=None) -> None:
        sel = slice(None) if rows is None else rows
        self.seen[sel] = 0
        self.zi[:, :, sel] = 0.0
        self.mean.reset(rows)
        if self.fast is not None:
            self.fast.reset(rows)

    def _state_table(self) -> int:
        """The pointer of the kernel's table of state pointers (see ae_assess_moments)."""
        f = self.fast
        arrays = (self._ipar, self._dpar, self._sos, self.zi, self.seen, *self.mean.state())
        arrays += f.state() if f is not None else (None,) * 4
        return self._pointers.ptr(self, arrays)

    def _moments_compiled(self, F, M, vy_w, psi_w, yaw_acc, speed, rows) -> Moments | None:
        """moments() as one kernel call; None where the arguments are outside what the kernel takes."""
        r = self._every if rows is None else _row_index(rows, self.w, self._every)
        f64 = np.float64
        try:  # float64 (W', N) arrays, all of one shape
            shape = F.shape
            same = F.dtype == M.dtype == vy_w.dtype == psi_w.dtype == yaw_acc.dtype == f64
            same = same and shape == M.shape == vy_w.shape == psi_w.shape == yaw_acc.shape
        except AttributeError:
            return None
        if r is None or not same or len(shape) != 2:
            return None
        w, n = shape
        vel_in = np.asarray(speed)
        if r.shape[0] != w or vel_in.shape != (n,) or vel_in.dtype != f64:
            return None
        ncol = NCOL if self.fast is None else 2 * NCOL
        wn = w * n
        out = np.empty(wn * (3 + ncol) + n * (NCOL + 2))  # Fb, Mb, counts, mm, vel, then scratch
        iout = np.empty(wn + w, dtype=np.int64)  # quality, then scratch
        keep: list = []
        rc = assess_kernel("ae_assess_moments")(
            w, n, kptr(r), self._state_table(), kptr_in(F, keep), kptr_in(M, keep), kptr_in(vy_w, keep),
            kptr_in(psi_w, keep), kptr_in(yaw_acc, keep), kptr_in(vel_in, keep), kptr(out), kptr(iout),
        )  # fmt: skip
        if rc:  # rows out of range or repeated: nothing was touched, the reference says what is wrong
            return None
        o = 3 * wn + wn * ncol
        return Moments(
            lateral_force=out[:wn].reshape(w, n),
            yaw_moment=out[wn : 2 * wn].reshape(w, n),
            mm=out[3 * wn : o].reshape(w, n, ncol),
            count=out[2 * wn : 3 * wn].reshape(w, n),
            quality=iout[:wn].reshape(w, n),
            speed=out[o : o + n],
        )

    def moments(
        self,
        F: np.ndarray,
        M: np.ndarray,
        vy_w: np.ndarray,
        psi_w: np.ndarray,
        yaw_acc: np.ndarray,
        speed: np.ndarray,
        rows=None,
    ) -> Moments:
        """:meth:`Assessor.moments` of the wheelsets ``rows`` (default all): F, M, vy_w, psi_w, yaw_acc
        (W', N), speed (N,); the Moments' arrays are (W', N) (``mm`` (W', N, cols), ``speed`` (N,))."""
        if self.compiled:
            res = self._moments_compiled(F, M, vy_w, psi_w, yaw_acc, speed, rows)
            if res is not None:
                return res
        acfg = self.cfg
        sel = slice(None) if rows is None else rows
        w, n = F.shape
        vel = np.asarray(speed, dtype=float)
        no_speed = ~np.isfinite(vel)
        vel = np.where(no_speed, acfg.speed_fallback, vel)
        q1 = np.zeros(n, dtype=np.int64)
        q1[no_speed] |= int(Quality.NO_SPEED)
        q1[vel < acfg.min_speed] |= int(Quality.LOW_SPEED)
        raw3 = np.empty((n, w, 4))  # tick-major, wheelset-major columns [F, M, xi, yaw_acc] per wheelset
        raw3[:, :, 0] = F.T
        raw3[:, :, 1] = M.T
        np.subtract((vy_w / np.maximum(vel, 1.0)).T, psi_w.T, out=raw3[:, :, 2])  # xi
        raw3[:, :, 3] = yaw_acc.T
        raw = raw3.reshape(n, 4 * w)
        zi = self.zi[:, :, sel].reshape(self.sos.shape[0], 2, 4 * w)
        band, zf = sosfilt(self.sos, raw, axis=0, zi=zi)
        self.zi[:, :, sel] = zf.reshape(self.sos.shape[0], 2, w, 4)
        band = band.reshape(n, w, 4)
        Fb, Mb, xib = band[:, :, 0], band[:, :, 1], band[:, :, 2]
        ya = yaw_acc.T
        prods = np.empty((n, w, NCOL))  # F^2, M^2, F xi, xi^2, yaw_acc^2, F xi^3, xi^4 (see NCOL)
        np.multiply(Fb, Fb, out=prods[:, :, 0])
        np.multiply(Mb, Mb, out=prods[:, :, 1])
        fx = np.multiply(Fb, xib, out=prods[:, :, 2])
        x2 = np.multiply(xib, xib, out=prods[:, :, 3])
        np.multiply(ya, ya, out=prods[:, :, 4])
        np.multiply(fx, x2, out=prods[:, :, 5])
        np.multiply(x2, x2, out=prods[:, :, 6])
        if acfg.method == "paper":
            Mt = M.T
            prods[:, :, 1] = Mt * Mt
        weight = ((self.seen[sel][None, :] + np.arange(n)[:, None]) >= self.settle_len).astype(float)
        self.seen[sel] += n
        mm, counts = self.mean(prods, weight, rows)
        if self.fast is not None:
            mm = np.concatenate([mm, self.fast(prods, weight, rows)[0]], axis=2)
        counts = counts.T
        q = np.broadcast_to(q1, (w, n)).copy()
        q[counts < self.window_len] |= int(Quality.WARMUP)
        return Moments(
            lateral_force=Fb.T, yaw_moment=Mb.T, mm=mm.transpose(1, 0, 2), count=counts, quality=q, speed=vel
        )
