"""The assessment kernels (edge/kernels/src/assess.c) against their numpy reference (edge/assess).

Each test runs a kernel object (``compiled=True``) and a reference object (``compiled=False``) on the same
successive blocks, state carried, and compares every output and every state array after every block:
floats to 1e-12 relative (of the larger magnitude, floored at 1e-3 of the array's largest, as
edge/bench/_identity.py compares), counts, classes and quality bits exactly, NaN where the reference has
NaN. Blocks of 0, 1, 10 and 5 700 ticks, calls on some rows only, resets of some rows, NaN and infinite
inputs, missing speed, both window kinds, both methods, the shipped look-up (several laws, with upper
points) and one-law look-ups."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from edge.assess.adhesion import Classifier, StackedAssessor, StackedMovingMean
from edge.assess.calibration import Lookup, load_lookup
from edge.config import load_config

# the reference's numpy arithmetic on the NaN / infinite inputs warns; the values are what is compared
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

ROOT = Path(__file__).resolve().parents[2]
CFG = load_config()
FS = 1.0 / CFG.align.step
BLOCKS = (10, 0, 1, 10, 5700, 1, 10, 0, 10, 37, 1, 10)
W = 4


def close(a, b, what: str, rtol: float = 1e-12) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, what
    assert a.dtype == b.dtype, what
    if a.dtype.kind in "iub":
        np.testing.assert_array_equal(a, b, err_msg=what)
        return
    nan_a, nan_b = np.isnan(a), np.isnan(b)
    np.testing.assert_array_equal(nan_a, nan_b, err_msg=f"{what}: NaN positions")
    fa, fb = a[~nan_a], b[~nan_b]
    if fa.size == 0:
        return
    inf = ~np.isfinite(fa) | ~np.isfinite(fb)
    np.testing.assert_array_equal(fa[inf], fb[inf], err_msg=f"{what}: infinities")
    fa, fb = fa[~inf], fb[~inf]
    if fa.size == 0:
        return
    scale = 1e-3 * max(np.max(np.abs(fb)), np.max(np.abs(fa)))
    mag = np.maximum(np.maximum(np.abs(fa), np.abs(fb)), scale)
    bad = np.abs(fa - fb) > rtol * mag
    assert not bad.any(), f"{what}: {int(bad.sum())} values differ, e.g. {fa[bad][:3]} vs {fb[bad][:3]}"


# per row: creep slope as a fraction of the configured dry slope (one row per class of the shipped
# table), creepage amplitude (row 2 below min_creepage_rms: LOW_EXCITATION), moment amplitude (paper)
SLOPE = (0.35, 0.6, 0.745, 0.95)
XI_AMP = (1e-3, 1e-3, 5e-5, 1e-3)
M_AMP = (4e3, 9e3, 1.3e4, 2e4)


def inputs(rng, w: int, n: int, *, nan: bool = False, rows=None):
    """Forces and motions of w wheelsets over n ticks (scales of the real signals), speed (n,): the force
    follows the creepage with a per-row slope, so the measures span the look-up's classes."""
    rows = np.arange(w) if rows is None else rows
    t = np.arange(n) / FS
    base = np.sin(2 * np.pi * 3.0 * t)[None, :] + 0.5 * np.sin(2 * np.pi * 4.3 * t + 1.0)[None, :]
    amp = np.array([XI_AMP[r % 4] for r in rows])[:, None]
    xi = amp * (base + 0.3 * rng.standard_normal((w, n)))
    speed = np.full(n, 40.0) + rng.standard_normal(n)
    if n:
        speed[rng.random(n) < 0.1] = np.nan  # no GNSS speed: the fallback, NO_SPEED
        speed[rng.random(n) < 0.05] = 3.0  # LOW_SPEED
    vel = np.maximum(np.where(np.isfinite(speed), speed, CFG.assessment.speed_fallback), 1.0)
    psi = 1e-4 * rng.standard_normal((w, n))
    vy = (xi + psi) * vel
    k = np.array([SLOPE[r % 4] for r in rows])[:, None] * (CFG.assessment.dry_baseline or 1e7)
    F = -k * xi + 50.0 * rng.standard_normal((w, n))
    M = np.array([M_AMP[r % 4] for r in rows])[:, None] * base + 500.0 * rng.standard_normal((w, n))
    ya = 0.5 * rng.standard_normal((w, n))
    if nan and n:  # into the last rows (the ones reset later), so the others stay finite
        j = rng.integers(0, n)
        F[w - 1, j] = np.nan
        ya[w - 1, (j + 1) % n] = np.inf
        psi[w - 1, j] = -np.inf
    return F, M, vy, psi, ya, speed


def assess_cfg(**changes):
    return dataclasses.replace(CFG.assessment, **changes)


CONFIGS = {
    "default": {},
    "boxcar": {"window_kind": "boxcar", "window": 0.5, "fast_window": 0.1, "settle": 0.05},
    "no-fast": {"fast_window": None, "saturation_weight": 0.5},
    "paper": {"method": "paper"},
    "beta0-absolute": {"saturation_weight": 0.0, "dry_baseline": None},
    "beta1": {"saturation_weight": 1.0, "window_kind": "boxcar", "window": 0.3, "fast_window": None},
}


def state_of(sa: StackedAssessor) -> dict[str, np.ndarray]:
    out = {"zi": sa.zi, "seen": sa.seen}
    for name, mean in (("mean", sa.mean), ("fast", sa.fast)):
        if mean is not None:
            out |= {f"{name}.{k}": getattr(mean, k) for k in ("tail", "count", "zi", "zw")}
    return out


def run_blocks(acfg, rng, *, alternate: bool = False):
    """Kernel and reference assessors over BLOCKS, with partial-row calls and resets; yields the Moments
    of both after each block."""
    ref = StackedAssessor(acfg, FS, W, compiled=False)
    ker = StackedAssessor(acfg, FS, W, compiled=True)
    assert ker.compiled and not ref.compiled
    for i, n in enumerate(BLOCKS):
        if i == 5:
            for sa in (ref, ker):
                sa.reset(np.array([1, 3]))  # 3: the row that took NaN in block 2
        rows = None
        if i in (3, 8):
            rows = np.array([2, 0])
        elif i == 9:
            rows = np.array([1])
        elif i == 10:
            rows = np.array([-1, 1])  # counted from the end, as numpy indexes
        w = W if rows is None else len(rows)
        args = inputs(rng, w, n, nan=i in (2, 9), rows=rows)
        if alternate:
            ker.compiled = i % 2 == 0  # the kernel and the numpy code take turns on the same state
            ker.mean.compiled = ker.compiled
            if ker.fast is not None:
                ker.fast.compiled = ker.compiled
        m_ref = ref.moments(*args, rows=rows)
        m_ker = ker.moments(*args, rows=rows)
        yield i, m_ref, m_ker
        for k, v in state_of(ref).items():
            close(state_of(ker)[k], v, f"block {i} state {k}")


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_moments_match_reference(compiled, name):
    rng = np.random.default_rng(16)
    acfg = assess_cfg(**CONFIGS[name])
    for i, m_ref, m_ker in run_blocks(acfg, rng):
        for f in ("lateral_force", "yaw_moment", "mm", "count", "quality", "speed"):
            close(getattr(m_ker, f), getattr(m_ref, f), f"{name} block {i} {f}")


def test_moments_alternating_paths(compiled):
    """The kernel keeps no state: switching paths between calls gives the reference's results."""
    rng = np.random.default_rng(7)
    for i, m_ref, m_ker in run_blocks(assess_cfg(), rng, alternate=True):
        for f in ("lateral_force", "mm", "count", "quality"):
            close(getattr(m_ker, f), getattr(m_ref, f), f"block {i} {f}")


def test_moments_exercise_flags(compiled):
    """The inputs reach every quality bit the moments set and leave warm-up (else the test shows little)."""
    rng = np.random.default_rng(3)
    seen, finite, nan = 0, 0, 0
    for _, m_ref, _ in run_blocks(assess_cfg(), rng):
        if m_ref.quality.size:
            seen |= int(np.bitwise_or.reduce(m_ref.quality.ravel()))
            finite += int(np.isfinite(m_ref.mm).all(axis=2).sum())
            nan += int(np.isnan(m_ref.mm).any(axis=2).sum())
    assert seen & 8 and seen & 16 and seen & 128  # WARMUP, LOW_SPEED, NO_SPEED
    assert finite > 10000 and nan > 1000  # past the settling, and NaN after the NaN inputs


@pytest.mark.parametrize("kind", ["ewm", "boxcar"])
@pytest.mark.parametrize("length", [1, 2, 7])
def test_moving_mean_matches_reference(compiled, kind, length):
    rng = np.random.default_rng(length)
    ref = StackedMovingMean(length, 3, kind, 3, compiled=False)
    ker = StackedMovingMean(length, 3, kind, 3, compiled=True)
    for i, n in enumerate((0, 1, 5, 2, 30, 0, 3)):
        rows = np.array([2]) if i == 3 else None
        w = 3 if rows is None else 1
        x = rng.standard_normal((n, w, 3))
        wt = (rng.random((n, w)) < 0.8).astype(float)
        if i == 4:
            x[3, 0, 1] = np.nan
        if i == 5:
            for mm in (ref, ker):
                mm.reset(np.array([0]))
        a, ca = ref(x, wt, rows)
        b, cb = ker(x, wt, rows)
        close(b, a, f"means {i}")
        close(cb, ca, f"counts {i}")
        for k in ("tail", "count", "zi", "zw"):
            close(getattr(ker, k), getattr(ref, k), f"state {k} {i}")


def test_bad_rows_fall_back_to_the_reference(compiled):
    """Rows the kernel refuses (repeated, out of range) leave the state alone and take the numpy path,
    which raises or behaves as before."""
    ker = StackedAssessor(assess_cfg(), FS, W, compiled=True)
    args = inputs(np.random.default_rng(1), 1, 5)
    with pytest.raises(IndexError):
        ker.moments(*args, rows=np.array([W]))
    assert not ker.seen.any()


def lookups() -> dict[str, Lookup]:
    shipped = load_lookup(CFG)
    assert shipped is not None and shipped.upper is not None  # the shipped table pools several laws
    paper = Lookup.load(ROOT / "config" / "calibration-paper.yaml")
    one_law = Lookup("creep_slope", shipped.points)
    return {"shipped": shipped, "one-law": one_law, "paper": paper, "none": None}


def classify_cases():
    for lk_name in ("shipped", "one-law", "none"):
        yield lk_name, "default"
        yield lk_name, "no-fast"
    yield "paper", "paper"
    yield "shipped", "beta0-absolute"


@pytest.mark.parametrize(("lk_name", "name"), list(classify_cases()))
def test_measure_and_classify_match_reference(compiled, lk_name, name):
    acfg = assess_cfg(**CONFIGS[name])
    lk = lookups()[lk_name]
    ref = Classifier(acfg, FS, lk, compiled=False)
    ker = Classifier(acfg, FS, lk, compiled=True)
    assert ker.compiled and not ref.compiled
    rng = np.random.default_rng(5)
    classes, bits = set(), 0
    for i, m_ref, _ in run_blocks(acfg, rng):
        mm = m_ref.mm
        mr, sr = ref.measure(mm)
        mk, sk = ker.measure(mm)
        close(mk, mr, f"block {i} measure")
        close(sk, sr, f"block {i} spread")
        if mm.size:  # also one wheelset as the per-wheelset path passes it, (N, cols)
            close(ker.measure(mm[0])[0], ref.measure(mm[0])[0], f"block {i} one wheelset")
        crms = np.sqrt(mm[:, :, 3])
        for c in (crms, None):
            a = ref.classify(mr, sr, m_ref.count, m_ref.quality, creepage_rms=c)
            b = ker.classify(mr, sr, m_ref.count, m_ref.quality, creepage_rms=c)
            for f in ("mu", "cls", "confidence", "quality"):
                close(getattr(b, f), getattr(a, f), f"block {i} {f}")
            classes |= set(a.cls.ravel().tolist())
            bits |= int(np.bitwise_or.reduce(a.quality.ravel())) if a.quality.size else 0
    # the inputs reach every class (with a table for the measure: an absolute slope reads dry) and the
    # flags classify sets
    if lk is None:
        assert classes == {3}
    elif acfg.method == "paper" or acfg.dry_baseline is not None:
        assert classes == {0, 1, 2, 3}
    else:
        assert classes == {0, 3}
    assert bits & (32 if lk is None else 16)  # UNCALIBRATED / LOW_SPEED
    if lk is not None and acfg.method == "creep_slope" and acfg.dry_baseline is not None:
        assert bits & 256  # LOW_EXCITATION (wet and below min_creepage_rms)


@pytest.mark.parametrize("lk_name", ["shipped", "one-law", "paper"])
def test_lookup_matches_reference_at_knots_and_edges(compiled, lk_name):
    """mu, log_slope and the classes at and around every table point (ties: np.interp and searchsorted
    'left'), below and above the table, at 0, negative, NaN and infinite measures."""
    lk = lookups()[lk_name]
    ref = dataclasses.replace(lk, compiled=False)
    ker = dataclasses.replace(lk, compiled=True)
    assert ker._kernel and not ref._kernel
    m = ref.measures
    pts = np.concatenate([m, *(np.nextafter(m, v) for v in (0.0, np.inf))])
    if ref.upper is not None:
        up = np.array([p[0] for p in ref.upper])
        pts = np.concatenate([pts, up, np.nextafter(up, 0.0), np.nextafter(up, np.inf)])
    rng = np.random.default_rng(2)
    odd = [0.0, -0.0, -1.0, np.nan, np.inf, -np.inf, 1e300, 5e-324]
    x = np.concatenate([pts, m[0] * np.exp(rng.uniform(-3, 3, 2000)), odd])
    for f in ("__call__", "log_slope", "upper_mu"):
        close(getattr(ker, f)(x), getattr(ref, f)(x), f)
    close(ker(0.5 * m[0]), ref(0.5 * m[0]), "scalar")
    # classify at the knots: the measure, not the moments, decides
    acfg = assess_cfg(method=lk.method)
    a, b = Classifier(acfg, FS, ref, compiled=False), Classifier(acfg, FS, ker, compiled=True)
    n = x.size
    spread = rng.uniform(0.01, 0.5, n)
    count = rng.integers(0, 2 * a.window_len, n).astype(float)
    q = rng.choice([0, 8, 16, 256, 4 | 8], n).astype(np.int64)
    crms = rng.uniform(0.0, 4e-4, n)
    ra, rb = a.classify(x, spread, count, q, crms), b.classify(x, spread, count, q, crms)
    for f in ("mu", "cls", "confidence", "quality"):
        close(getattr(rb, f), getattr(ra, f), f"classify {f}")


def test_classify_takes_integer_counts_and_quality_of_another_dtype(compiled):
    lk = lookups()["shipped"]
    a, b = Classifier(assess_cfg(), FS, lk, compiled=False), Classifier(assess_cfg(), FS, lk, compiled=True)
    x = np.linspace(0.2, 1.0, 50)
    count = np.arange(50) * 20
    q = np.zeros(50, dtype=np.int32)
    ra, rb = a.classify(x, np.full(50, 0.1), count, q), b.classify(x, np.full(50, 0.1), count, q)
    for f in ("mu", "cls", "confidence", "quality"):
        close(getattr(rb, f), getattr(ra, f), f)
