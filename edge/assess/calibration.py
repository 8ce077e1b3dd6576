"""Calibrated look-up from the normalised force measure to the adhesion coefficient mu.

A :class:`Lookup` is a monotone table of points (measure, mu), interpolated linearly in log-log space
(both quantities are positive and span decades) and clamped at its ends (no extrapolation beyond the
calibrated range). It carries the assessment method it was fitted for, optional class thresholds and a
free-form provenance record, and is stored as YAML::

    method: creep_slope
    points: [[measure, mu], ...]          # sorted by measure, mu strictly monotone
    classes: {low: 0.15, very_low: 0.05}  # optional; when present they override assessment.classes
    provenance: {...}                     # runs, seeds, dates, code version: whatever the fitter records
    upper_points: [[measure, mu], ...]    # optional: the highest mu the calibration laws allow (below)

Where the calibration pools several contact laws (:func:`fit_envelope`), ``points`` are the *lowest* μ
any of those laws allows at a measure (the reported μ: the safe side), and ``upper_points`` the highest
(the most optimistic law's median); the estimator widens its confidence by the gap between the two.

``adhesion-edge calibrate`` calls :func:`fit_lookup` with the per-tick measures of runs at known
adhesion levels and saves the result; the estimator loads it with :func:`load_lookup`.
"""

from __future__ import annotations

import ctypes
import logging
from dataclasses import dataclass, field
from functools import cache
from operator import is_ as _is
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import edge.kernels as kernels
from edge.config import EdgeConfig
from edge.errors import ConfigError

log = logging.getLogger(__name__)

METHODS = ("paper", "creep_slope")

# ---- compiled kernels of the assessment (edge/kernels/src/assess.c), shared with edge.assess.adhesion
_F, _I, _D = kernels.F64, kernels.I64, kernels.DBL
_SIGNATURES = {
    "ae_assess_libm": [_I, _F, _D, _F, _F, _F, _F],
    "ae_assess_lookup": [_I, _F, _I, _D, _F, _F, _F, _F],
    "ae_assess_log_slope": [_I, _F, _I, _F, _F, _D, _F],
    "ae_assess_window": [_I, _I, _I, _I, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F],
    "ae_assess_moments": [_I, _I] + [_F] * 10,
    "ae_assess_measure": [_I, _I, _F, _F, _F, _F, _F],
    "ae_assess_classify": [_I] + [_F] * 9,
}
_addr, _byte_at = ctypes.addressof, ctypes.c_byte.from_buffer


@cache
def assess_kernel(name: str):
    """The compiled kernel ``name`` of edge/kernels/src/assess.c with its ctypes signature."""
    return kernels.function(name, _SIGNATURES[name])


def kptr(a: np.ndarray) -> int:
    """The data pointer of ``a``, which must be C-contiguous (of the dtype the caller checked): the writable
    buffer request refuses a non-contiguous array and costs a third of ``ndarray.ctypes``; a read-only or
    empty array goes through :func:`edge.kernels.ptr` (which refuses a non-contiguous one)."""
    try:
        return _addr(_byte_at(a))
    except (TypeError, ValueError, BufferError):
        return kernels.ptr(a, a.dtype.type)


def contiguous(a: np.ndarray) -> np.ndarray:
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


def kptr_in(a: np.ndarray, keep: list) -> int:
    """:func:`kptr` of an input array, copied to a C-contiguous one first if it is not (the copy goes
    into ``keep``, which the caller holds until the kernel has returned)."""
    try:
        return _addr(_byte_at(a))
    except (TypeError, ValueError, BufferError):
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
            keep.append(a)
        return kernels.ptr(a, a.dtype.type)


class PointerTable:
    """The data pointers of an object's state arrays in an int64 array, handed to a kernel as one
    argument. Valid while the owner (not a copy of it: ``id``) holds the same array objects, which
    both paths only update in place; :meth:`ptr` rebuilds it otherwise."""

    __slots__ = ("owner", "arrays", "table", "table_ptr")

    def __init__(self) -> None:
        self.owner = -1
        self.arrays: tuple = ()
        self.table = np.zeros(0, dtype=np.int64)
        self.table_ptr = 0

    def ptr(self, owner: object, arrays: tuple) -> int:
        if self.owner == id(owner) and len(arrays) == len(self.arrays) and all(map(_is, arrays, self.arrays)):
            return self.table_ptr
        self.owner, self.arrays = id(owner), arrays
        self.table = np.array([0 if a is None else kptr(a) for a in arrays], dtype=np.int64)
        self.table_ptr = kptr(self.table)
        return self.table_ptr


@cache
def libm_agrees() -> bool:
    """Whether this C library's log, exp and pow (with numpy's power special cases) give numpy's bits and
    the kernels' Cephes erf gives scipy.special.erf's, on a fixed sample: the look-up and class kernels
    compare against thresholds, so they are used only where they compute exactly what numpy does
    (numpy's own SIMD log/exp on AVX-512 machines round differently from libm in the last bit)."""
    from edge.estimate.scipy_kernels import erf

    fn = assess_kernel("ae_assess_libm")
    x = np.concatenate(
        [np.exp(np.linspace(-45.0, 45.0, 601)), np.linspace(-40.0, 40.0, 601), [0.0, 1.0, np.inf, np.nan]]
    )
    for e in (0.75, 0.25, 0.5, 0.3, 2.0, -1.0):
        out = [np.empty_like(x) for _ in range(4)]
        fn(x.size, kptr(x), e, *(kptr(o) for o in out))
        with np.errstate(all="ignore"):
            ref = (np.log(x), np.exp(x), x**e, erf(x))
        for name, a, b in zip(("log", "exp", "pow", "erf"), out, ref, strict=True):
            if not np.array_equal(a, b, equal_nan=True):
                log.warning("compiled assessment kernels not used: libm %s differs from numpy's", name)
                return False
    return True


@dataclass(frozen=True)
class Lookup:
    method: str
    points: tuple[tuple[float, float], ...]  # (measure, mu), sorted by measure
    classes: dict[str, float] | None = None  # {"low": .., "very_low": ..}
    provenance: dict[str, Any] = field(default_factory=dict)
    # the highest mu the calibration laws allow at a measure (same form as points); None: one law
    upper: tuple[tuple[float, float], ...] | None = None
    # the compiled kernels for __call__ / log_slope (None: ADHESION_EDGE_KERNELS); not part of the table
    compiled: bool | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r} (have {METHODS})")
        pts = sorted((float(m), float(u)) for m, u in self.points)
        if len(pts) < 2:
            raise ValueError("a look-up needs at least two points")
        meas = np.array([p[0] for p in pts])
        mus = np.array([p[1] for p in pts])
        if not (np.all(np.isfinite(meas)) and np.all(meas > 0)):
            raise ValueError(f"measures must be finite and positive, got {meas.tolist()}")
        if not (np.all(mus > 0) and np.all(mus <= 1)):
            raise ValueError(f"mu must be in (0, 1], got {mus.tolist()}")
        if np.any(np.diff(meas) <= 0):
            raise ValueError(f"measures must be distinct, got {meas.tolist()}")
        d = np.diff(mus)
        if not (np.all(d > 0) or np.all(d < 0)):
            raise ValueError(f"mu must be strictly monotone in the measure, got {pts}")
        if self.classes is not None:
            lo, vlo = self.classes.get("low"), self.classes.get("very_low")
            if lo is None or vlo is None or not 0 < vlo < lo <= 1:
                raise ValueError(f"classes need 0 < very_low < low <= 1, got {self.classes}")
        object.__setattr__(self, "points", tuple(pts))
        # the table in log units, built once: the estimator looks it up several times per call
        lm, lu = np.log(meas), np.log(mus)
        object.__setattr__(self, "_log_table", (meas[0], lm, lu, np.diff(lu) / np.diff(lm)))
        # the kernel reproduces np.interp for a strictly increasing table (equal logs of two distinct
        # measures would make np.interp's answer depend on its search path)
        use = kernels.wanted(self.compiled) and kernel_table_ok(lm) and libm_agrees()
        object.__setattr__(self, "_kernel", use)
        if self.upper is not None:
            up = Lookup(self.method, self.upper, compiled=self.compiled)  # validated like points (upper_mu)
            object.__setattr__(self, "upper", up.points)
            object.__setattr__(self, "_upper_table", up)

    def upper_mu(self, measure: np.ndarray | float) -> np.ndarray:
        """The highest mu the calibration laws allow at ``measure`` (= the reported mu without
        ``upper_points``); never below the reported mu."""
        lo = self(measure)
        if self.upper is None:
            return lo
        return np.fmax(self._upper_table(measure), lo)

    @property
    def log_fallback(self) -> float:
        """log of the stand-in log_slope takes for a measure that is not finite and positive."""
        return float(np.log(np.exp(self._log_table[1][0]) * 0.5))

    @property
    def measures(self) -> np.ndarray:
        return np.array([p[0] for p in self.points])

    @property
    def mus(self) -> np.ndarray:
        return np.array([p[1] for p in self.points])

    def __call__(self, measure: np.ndarray | float) -> np.ndarray:
        """mu for ``measure`` (NaN where it is not finite).

        A measure at or below zero lies below the calibrated range and maps to the first point's mu, like
        any other measure below it (for ``creep_slope``, a force that does not follow the creepage at all).
        """
        x = np.asarray(measure, dtype=float)
        if self._kernel:
            xc, out = contiguous(x), np.empty(x.shape)
            m0, lm, lu, slopes = self._log_table
            assess_kernel("ae_assess_lookup")(
                xc.size, kptr(xc), lm.size, m0, kptr(lm), kptr(lu), kptr(slopes), kptr(out)
            )
            return out
        ok = np.isfinite(x)
        out = np.full(x.shape, np.nan)
        m0, lm, lu, _ = self._log_table
        lx = np.log(np.clip(np.where(ok, x, 1.0), m0, None))
        out[ok] = np.exp(np.interp(lx[ok], lm, lu))
        return out

    def measure_at(self, mu: float) -> float:
        """The measure the table maps to ``mu`` (its inverse; clamped to the calibrated range)."""
        _, lm, lu, _ = self._log_table
        return float(np.exp(np.interp(np.log(mu), lu, lm)))

    def log_slope(self, measure: np.ndarray | float) -> np.ndarray:
        """d log(mu) / d log(measure) of the table at ``measure`` (0 outside the calibrated range)."""
        x = np.asarray(measure, dtype=float)
        _, lm, _, slopes = self._log_table
        if self._kernel:
            xc, out = contiguous(x), np.empty(x.shape)
            assess_kernel("ae_assess_log_slope")(
                xc.size, kptr(xc), lm.size, kptr(lm), kptr(slopes), self.log_fallback, kptr(out)
            )
            return out
        lx = np.log(np.where(np.isfinite(x) & (x > 0), x, np.exp(lm[0]) * 0.5))
        idx = np.clip(np.searchsorted(lm, lx) - 1, 0, len(slopes) - 1)
        inside = (lx >= lm[0]) & (lx <= lm[-1])
        return np.where(inside, slopes[idx], 0.0)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "method": self.method,
            "points": [[float(f"{m:.7g}"), float(f"{u:.6g}")] for m, u in self.points],
        }
        if self.classes is not None:
            out["classes"] = dict(self.classes)
        if self.upper is not None:
            out["upper_points"] = [[float(f"{m:.7g}"), float(f"{u:.6g}")] for m, u in self.upper]
        out["provenance"] = dict(self.provenance)
        return out

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        text = "# adhesion-edge calibration: normalised force measure -> mu (edge/assess/calibration.py)\n"
        text += yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None)
        path.write_text(text, encoding="utf-8")

    @classmethod
    def from_dict(cls, data: Any, *, file: str | None = None) -> Lookup:
        if not isinstance(data, dict):
            raise ConfigError("a calibration file must contain a mapping", file=file)
        unknown = sorted(set(data) - {"method", "points", "classes", "provenance", "upper_points"})
        if unknown:
            raise ConfigError(f"unknown key '{unknown[0]}'", file=file, key=unknown[0])
        for key in ("method", "points"):
            if key not in data:
                raise ConfigError("missing required value", file=file, key=key)
        pts = data["points"]
        for key in ("points", "upper_points"):
            v = data.get(key)
            if key in data and (
                not isinstance(v, list) or not all(isinstance(p, (list, tuple)) and len(p) == 2 for p in v)
            ):
                raise ConfigError("expected a list of [measure, mu] pairs", file=file, key=key)
        upper = data.get("upper_points")
        try:
            return cls(
                method=str(data["method"]),
                points=tuple((float(p[0]), float(p[1])) for p in pts),
                classes=None
                if data.get("classes") is None
                else {k: float(v) for k, v in data["classes"].items()},
                provenance=dict(data.get("provenance") or {}),
                upper=None if upper is None else tuple((float(p[0]), float(p[1])) for p in upper),
            )
        except (TypeError, ValueError) as exc:
            raise ConfigError(str(exc), file=file, key="points") from exc

    @classmethod
    def load(cls, path: str | Path) -> Lookup:
        from edge.config import read_yaml

        return cls.from_dict(read_yaml(path), file=str(path))


def kernel_table_ok(lm: np.ndarray) -> bool:
    """A log table the compiled look-up reproduces exactly: strictly increasing."""
    return bool(np.all(np.diff(lm) > 0))


def _isotonic(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted pool-adjacent-violators: the non-decreasing sequence closest to ``y``."""
    blocks = [[float(y[i]), float(w[i]), 1] for i in range(len(y))]
    out: list[list[float]] = []
    for b in blocks:
        out.append(b)
        while len(out) > 1 and out[-2][0] > out[-1][0]:
            v2, w2, n2 = out.pop()
            v1, w1, n1 = out.pop()
            out.append([(v1 * w1 + v2 * w2) / (w1 + w2), w1 + w2, n1 + n2])
    return np.concatenate([np.full(int(n), v) for v, _, n in out])


def fit_lookup(
    measures_by_mu: dict[float, np.ndarray],
    *,
    method: str = "creep_slope",
    classes: dict[str, float] | None = None,
    provenance: dict[str, Any] | None = None,
    statistic: str = "median",
    quantile: float = 0.9,
    low_threshold: float = 0.15,
    quantile_very_low: float | None = None,
    very_low_threshold: float = 0.05,
    dry_floor: float | None = None,
) -> Lookup:
    """Fit a look-up from the measures observed at known adhesion levels.

    ``measures_by_mu`` maps each true mu to the measures (any shape; NaN is ignored, non-positive values
    count as the smallest readings) collected at that level, typically the per-tick measure of the
    calibration runs after the warm-up. Each level contributes one point, its ``statistic``:

    * ``median`` or ``mean`` (the paper uses the mean of its ratio);
    * ``safe``: the measure is placed on the safe side of the level's distribution: for mu below
      ``low_threshold`` the ``quantile`` (e.g. 0.9: 90 % of that level's windows read at or below
      mu), for the others the ``1 - quantile`` quantile (90 % read at or above mu). This is the
      operationally safe calibration the paper's Table 1 scores ("within 20 % on the safe side").
      ``quantile_very_low`` (if given) replaces ``quantile`` for the levels below ``very_low_threshold``
      (the very-low target is 99 % of the time, the others 90 %).

    The measure is assumed to increase with mu (both methods do); if the points are not monotone the
    violating levels are pooled (isotonic regression in log measure; for ``safe``, the running maximum
    from the lowest mu up) and then separated by a tiny step so the table stays strictly monotone.
    ``dry_floor`` (a measure normalised by the vehicle's dry baseline, ``assessment.dry_baseline``):
    the dry-class levels' points are raised to at least this fraction of the dry slope, so a reading
    reaches the dry class only near the vehicle's own dry slope, whatever the wet levels of the
    calibration laws did (Pearce & Rose 1986: creep coefficients fall substantially only below μ 0.15).
    Raises ValueError if fewer than two levels have data.
    """
    for qq in (quantile, quantile_very_low if quantile_very_low is not None else quantile):
        if not 0.5 <= qq < 1.0:
            raise ValueError(f"quantiles must be in [0.5, 1), got {qq}")
    mus_list, meas_list, weights = [], [], []
    spread = {}
    for mu, values in sorted(measures_by_mu.items()):
        v = np.asarray(values, dtype=float).ravel()
        v = v[np.isfinite(v)]
        if v.size == 0 or not np.any(v > 0):
            continue
        # a non-positive creep slope is a real reading (the force does not follow the creepage): keep it,
        # at a small positive floor, so it weighs in the level's quantiles instead of being dropped
        v = np.maximum(v, 1e-6 * float(np.max(v)))
        if statistic == "median":
            m = float(np.median(v))
        elif statistic == "mean":
            m = float(np.mean(v))
        elif statistic == "safe":
            q = quantile_very_low if (quantile_very_low is not None and mu < very_low_threshold) else quantile
            m = float(np.quantile(v, q if mu < low_threshold else 1.0 - q))
        else:
            raise ValueError(f"statistic must be 'median', 'mean' or 'safe', got {statistic!r}")
        mus_list.append(float(mu))
        meas_list.append(m)
        weights.append(float(v.size))
        spread[float(mu)] = [
            float(np.percentile(v, 5)),
            float(np.median(v)),
            float(np.percentile(v, 95)),
            int(v.size),
        ]
    if len(mus_list) < 2:
        raise ValueError("need measures at two or more adhesion levels")
    if dry_floor is not None:
        meas_list = [
            max(v, dry_floor) if mu >= low_threshold else v for v, mu in zip(meas_list, mus_list, strict=True)
        ]
    raw = np.log(np.array(meas_list))
    # safe: the running maximum, i.e. a level whose point falls below a lower level's is raised to it, so
    # no level's point moves towards its unsafe side (pooling would pull the low levels' points down)
    lm = np.maximum.accumulate(raw) if statistic == "safe" else _isotonic(raw, np.array(weights))
    pooled = bool(np.any(np.diff(lm) <= 0))
    for i in range(1, len(lm)):
        lm[i] = max(lm[i], lm[i - 1] + 1e-6)
    pts = tuple((float(np.exp(m)), u) for m, u in zip(lm, mus_list, strict=True))
    prov = {
        "statistic": statistic,
        **(
            {
                "quantile": quantile,
                "low_threshold": low_threshold,
                "quantile_very_low": quantile_very_low,
                "very_low_threshold": very_low_threshold,
            }
            if statistic == "safe"
            else {}
        ),
        **({"dry_floor": dry_floor} if dry_floor is not None else {}),
        "pooled_non_monotone_levels": pooled,
        "measure_p5_median_p95_n": spread,
        **(provenance or {}),
    }
    return Lookup(method=method, points=pts, classes=classes, provenance=prov)


def load_lookup(cfg: EdgeConfig) -> Lookup | None:
    """The look-up the estimator should use, or None (uncalibrated).

    ``assessment.calibration_file`` (resolved against the config folder) wins over the inline
    ``assessment.calibration`` points. A file that does not exist gives None with a warning (the service
    runs, flagged UNCALIBRATED); a file that exists but is invalid is a ConfigError. A table fitted for
    another method than ``assessment.method`` is not used (warning, None).
    """
    a = cfg.assessment
    lk: Lookup | None = None
    if a.calibration_file:
        path = cfg.resolve(a.calibration_file)
        if path.exists():
            lk = Lookup.load(path)
        else:
            log.warning("calibration file %s not found: adhesion estimates are uncalibrated", path)
    if lk is None and a.calibration:
        try:
            lk = Lookup(method=a.method, points=tuple((p.measure, p.mu) for p in a.calibration))
        except ValueError as exc:
            raise ConfigError(str(exc), file=cfg.source_file, key="assessment.calibration") from exc
    if lk is not None and lk.method != a.method:
        log.warning(
            "calibration is for method %r but assessment.method is %r: uncalibrated", lk.method, a.method
        )
        return None
    return lk


def _level_values(values: Any) -> np.ndarray | None:
    """A level's finite measures, non-positive ones at a small positive floor (as fit_lookup keeps them);
    None when there are none (or none positive)."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0 or not np.any(v > 0):
        return None
    return np.maximum(v, 1e-6 * float(np.max(v)))


def fit_envelope(
    measures_by_law: dict[str, dict[float, np.ndarray]],
    *,
    method: str = "creep_slope",
    classes: dict[str, float] | None = None,
    provenance: dict[str, Any] | None = None,
    quantile: float = 0.95,
    quantile_very_low: float = 0.99,
    low_threshold: float = 0.15,
    very_low_threshold: float = 0.05,
    dry_floor: float | None = None,
    law_margin: float = 0.5,
    dry_ramp: float = 0.05,
    wet_ceiling: float = 0.98,
) -> Lookup:
    """The safe-side look-up of several contact laws: at each measure, the lowest μ any law allows.

    ``measures_by_law`` maps each calibration law (or a fleet's labelled runs, as one 'law') to its
    measures per true μ (as :func:`fit_lookup` takes them). Per wet level (μ < ``low_threshold``) every
    law places the level at its safe-side quantile Q_L (``quantile``; ``quantile_very_low`` below
    ``very_low_threshold``): 95 % / 99 % of that law's windows read at or below it. The level's point is
    the largest of them, widened by the laws' disagreement,

        point = max_L Q_L x (max_L Q_L / min_L Q_L) ** law_margin

    so a reading reaches a wet level's μ only where *every* calibration law would read it at or above
    that μ, and a law that was not calibrated on may lie beyond the known laws by ``law_margin`` of their
    spread (in log). With one law it is that law's quantile (:func:`fit_lookup` ``safe``).

    Dry levels: with ``dry_floor`` (a measure normalised by the vehicle's dry baseline) a reading is dry
    only at or above the floor: the points are (floor, ``low_threshold``) and (floor x (1 + ``dry_ramp``),
    the top calibrated μ); the intermediate dry levels, where the laws disagree most (Polach's slope
    falls between μ 0.55 and 0.3, Kalker/SHE's only below 0.15), carry no point. Wet points stay at or
    below ``wet_ceiling`` x floor, so the dry class keeps its margin whatever the wet levels did.
    Without a floor each dry level's point is the smallest of the laws' (1 - ``quantile``) quantiles.

    ``upper_points`` (two or more laws) are the highest μ the laws allow: per level the smallest of the
    laws' medians, dry levels included (no floor: where one law's μ 0.3 reads like another's μ 0.05, the
    interval says so). The estimator widens its confidence by the gap between the two tables.
    Points are made strictly increasing in μ (running maximum, then a tiny step), as :func:`fit_lookup`.
    """
    for qq in (quantile, quantile_very_low):
        if not 0.5 <= qq < 1.0:
            raise ValueError(f"quantiles must be in [0.5, 1), got {qq}")
    if law_margin < 0:
        raise ValueError(f"law_margin must be >= 0, got {law_margin}")
    per: dict[float, dict[str, np.ndarray]] = {}
    for law, levels in measures_by_law.items():
        for mu, values in levels.items():
            v = _level_values(values)
            if v is not None:
                per.setdefault(float(mu), {})[law] = v
    if len(per) < 2:
        raise ValueError("need measures at two or more adhesion levels")
    mus = sorted(per)
    top = mus[-1]
    lower: list[tuple[float, float]] = []
    upper: list[tuple[float, float]] = []
    spread: dict[float, dict[str, list]] = {}
    for mu in mus:
        laws = per[mu]
        spread[mu] = {
            law: [float(np.percentile(v, 5)), float(np.median(v)), float(np.percentile(v, 95)), int(v.size)]
            for law, v in laws.items()
        }
        if mu < low_threshold:
            q = quantile_very_low if mu < very_low_threshold else quantile
            qs = [float(np.quantile(v, q)) for v in laws.values()]
            point = max(qs) * (max(qs) / min(qs)) ** law_margin
            if dry_floor is not None:
                point = min(point, wet_ceiling * dry_floor)
            lower.append((point, mu))
        elif dry_floor is None:
            lower.append((min(float(np.quantile(v, 1.0 - quantile)) for v in laws.values()), mu))
        upper.append((min(float(np.median(v)) for v in laws.values()), mu))
    if dry_floor is not None and top >= low_threshold:
        lower += [(dry_floor, low_threshold), (dry_floor * (1.0 + dry_ramp), top)]

    def monotone(pts: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
        lm = np.maximum.accumulate(np.log([p[0] for p in pts]))
        for i in range(1, len(lm)):
            lm[i] = max(lm[i], lm[i - 1] + 1e-6)
        return tuple((float(np.exp(m)), u) for m, (_, u) in zip(lm, pts, strict=True))

    prov = {
        "statistic": "law_envelope",
        "quantile": quantile,
        "quantile_very_low": quantile_very_low,
        "low_threshold": low_threshold,
        "very_low_threshold": very_low_threshold,
        "law_margin": law_margin,
        **({"dry_floor": dry_floor, "dry_ramp": dry_ramp, "wet_ceiling": wet_ceiling} if dry_floor else {}),
        "measure_p5_median_p95_n": {mu: spread[mu] for mu in mus},
        **(provenance or {}),
    }
    lo_pts, up_pts = monotone(lower), monotone(upper)
    return Lookup(
        method=method,
        points=lo_pts,
        classes=classes,
        provenance=prov,
        upper=up_pts if len(measures_by_law) > 1 and up_pts != lo_pts else None,
    )
