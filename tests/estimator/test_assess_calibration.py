"""Windows, creep-slope measure, creepage track cancellation, calibrated look-up, classification."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edge.assess.adhesion import Assessor, Classifier, MovingMean
from edge.assess.calibration import Lookup, fit_lookup, load_lookup
from edge.config import load_config
from edge.errors import ConfigError
from edge.estimate.conditioning import Conditioner
from edge.records import Quality

FS = 200.0


@pytest.fixture(scope="module")
def cfg():
    # these tests check the slope itself (N per unit creepage): no dry baseline to divide it by
    return load_config(None, ["assessment.dry_baseline=null"])


def test_boxcar_moving_mean_matches_direct_sum_and_is_chunk_invariant():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(500, 2))
    L = 37
    ref = np.array([x[max(0, i - L + 1) : i + 1].mean(axis=0) for i in range(500)])
    mm = MovingMean(L, 2, "boxcar")
    got = np.vstack([mm(x[a:b])[0] for a, b in [(0, 5), (5, 300), (300, 301), (301, 500)]])
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-13)


def test_ewm_moving_mean_definition():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(300, 1))
    L = 19
    a = 2 / (L + 1)
    num = den = 0.0
    ref = []
    for v in x[:, 0]:
        num = (1 - a) * num + a * v
        den = (1 - a) * den + a
        ref.append(num / den)
    mm = MovingMean(L, 1, "ewm")
    got = np.concatenate([mm(x[:100])[0][:, 0], mm(x[100:])[0][:, 0]])
    assert np.allclose(got, ref, rtol=1e-12)


def test_creep_slope_recovers_known_coefficient(cfg):
    """F = -k xi + independent noise: the windowed least-squares slope is k."""
    rng = np.random.default_rng(4)
    n = int(30 * FS)
    V = 50.0
    psi = np.convolve(rng.normal(size=n), np.ones(20) / 20, mode="same") * 1e-3
    vy = np.zeros(n)
    xi = -psi  # vy = 0
    k = 3.0e6
    F = -k * xi + rng.normal(size=n) * 50.0
    a = Assessor(cfg.assessment, FS)
    m = a.moments(F, np.zeros(n), vy, psi, np.zeros(n), np.full(n, V))
    c = Classifier(cfg.assessment, FS, None)
    measure, spread = c.measure(m.mm)
    # the measure is the slope relative to the configured dry baseline (absolute when it is null)
    measure = measure * (cfg.assessment.dry_baseline or 1.0)
    assert np.median(measure[int(10 * FS) :]) == pytest.approx(k, rel=0.03)
    assert np.all(spread[int(10 * FS) :] < 0.1)


def test_lateral_creepage_of_a_wheelset_following_the_track_is_zero(cfg):
    """xi = y'/V - psi: a wheelset that rides the track's alignment kinematically has no lateral creepage.

    Track alignment y_t(x) at speed V: the wheelset lateral motion y_t(Vt) and yaw dy_t/dx. Box signals are
    generated from that motion and pass the real conditioning chain; the creepage must vanish to the
    accuracy of the numerical differentiation used to make the test signals.
    """
    V = 55.0
    t = np.arange(0, 20, 1 / FS)
    x = V * t
    wl = np.array([12.0, 25.0, 40.0])
    amp = np.array([1.0e-3, 2.0e-3, 3.0e-3])
    y = sum(a * np.sin(2 * np.pi * x / w) for a, w in zip(amp, wl, strict=True))
    psi = sum(a * 2 * np.pi / w * np.cos(2 * np.pi * x / w) for a, w in zip(amp, wl, strict=True))
    dt = 1 / FS
    box = np.zeros((t.size, 6))
    box[:, 1] = np.gradient(np.gradient(y, dt), dt)
    box[:, 5] = np.gradient(psi, dt)
    n = cfg.node("WS1")
    c = Conditioner(cfg, FS, [n])
    f = c.filter(c.vehicle_axes({"WS1": box}))
    sig = c.wheelset(f, "WS1", "WS1")
    xi = sig.vy_w / V - sig.z[:, 3]
    sl = slice(1000, None)
    assert np.std(xi[sl]) < 0.01 * np.std(sig.z[sl, 3])


def test_lookup_interpolates_in_log_space_and_clamps():
    lk = Lookup(method="creep_slope", points=((1e6, 0.04), (4e6, 0.16), (1.6e7, 0.64)))
    assert lk(1e6) == pytest.approx(0.04)
    assert lk(2e6) == pytest.approx(0.08)  # geometric midpoint -> geometric midpoint
    assert lk(1e3) == pytest.approx(0.04)  # clamped
    assert lk(1e9) == pytest.approx(0.64)
    assert lk(-1.0) == pytest.approx(0.04)  # below the range (no creep-force response at all)
    assert np.isnan(lk(np.nan))
    assert lk.log_slope(2e6) == pytest.approx(1.0)


def test_lookup_validation():
    with pytest.raises(ValueError):
        Lookup(method="creep_slope", points=((1.0, 0.1),))
    with pytest.raises(ValueError):
        Lookup(method="creep_slope", points=((1.0, 0.1), (2.0, 0.3), (3.0, 0.2)))
    with pytest.raises(ValueError):
        Lookup(method="nope", points=((1.0, 0.1), (2.0, 0.3)))
    with pytest.raises(ValueError):
        Lookup(method="paper", points=((1.0, 0.1), (2.0, 1.5)))


def test_fit_lookup_statistics_and_roundtrip(tmp_path):
    rng = np.random.default_rng(5)
    data = {0.04: rng.lognormal(np.log(1e6), 0.2, 4000), 0.56: rng.lognormal(np.log(1.2e7), 0.1, 4000)}
    lk = fit_lookup(data, statistic="median")
    assert lk.points[0][0] == pytest.approx(1e6, rel=0.02)
    safe = fit_lookup(data, statistic="safe", quantile=0.9)
    # the low level's point sits at its 90th percentile, the dry level's at its 10th
    assert safe.points[0][0] == pytest.approx(np.quantile(data[0.04], 0.9))
    assert safe.points[1][0] == pytest.approx(np.quantile(data[0.56], 0.1))
    vl = fit_lookup(data, statistic="safe", quantile=0.9, quantile_very_low=0.99)
    assert vl.points[0][0] == pytest.approx(np.quantile(data[0.04], 0.99))
    p = tmp_path / "cal.yaml"
    safe.save(p)
    back = Lookup.load(p)
    assert back.method == "creep_slope"
    assert np.allclose(back.measures, safe.measures, rtol=1e-6)
    assert back.provenance["statistic"] == "safe"


def test_fit_lookup_pools_non_monotone_levels():
    data = {0.1: np.full(10, 3.0), 0.15: np.full(10, 2.0), 0.56: np.full(10, 12.0)}
    lk = fit_lookup(data)
    m = lk.measures
    assert np.all(np.diff(m) > 0)
    # pooled in log space: the geometric mean of the two violating levels
    assert m[0] == pytest.approx(np.sqrt(6.0), rel=1e-5) and m[1] == pytest.approx(np.sqrt(6.0), rel=1e-5)
    with pytest.raises(ValueError):
        fit_lookup({0.1: np.array([np.nan])})
    # non-positive readings count as the smallest ones (they move the median down, not out)
    lk = fit_lookup({0.04: np.array([-1.0, -1.0, 2.0]), 0.56: np.array([10.0, 10.0, 10.0])})
    assert lk.measures[0] < 1e-3


def test_load_lookup_missing_invalid_and_mismatched(cfg, tmp_path):
    a = dataclasses.replace(cfg.assessment, calibration_file=str(tmp_path / "none.yaml"))
    assert load_lookup(dataclasses.replace(cfg, assessment=a)) is None
    bad = tmp_path / "bad.yaml"
    bad.write_text("method: creep_slope\npoints: [[1, 2, 3]]\n")
    a = dataclasses.replace(cfg.assessment, calibration_file=str(bad))
    with pytest.raises(ConfigError):
        load_lookup(dataclasses.replace(cfg, assessment=a))
    other = tmp_path / "paper.yaml"
    Lookup(method="paper", points=((1.0, 0.04), (2.0, 0.56))).save(other)
    a = dataclasses.replace(cfg.assessment, calibration_file=str(other))
    assert load_lookup(dataclasses.replace(cfg, assessment=a)) is None  # creep_slope config, paper table


def test_classifier_classes_and_uncalibrated(cfg):
    lk = Lookup(method="creep_slope", points=((1.0, 0.03), (10.0, 0.6)))
    c = Classifier(cfg.assessment, FS, lk)
    measure = np.array([1.0, 10.0 ** (np.log10(0.1 / 0.03) / np.log10(0.6 / 0.03)), 10.0])
    # one tick each
    res = [c.classify(measure[i : i + 1], np.full(1, 0.05), np.full(1, 10**6), np.zeros(1, dtype=np.int64))
           for i in range(3)]
    assert [r.mu[0] for r in res] == pytest.approx([0.03, 0.1, 0.6])
    assert [int(r.cls[0]) for r in res] == [2, 1, 0]  # very_low, low, dry with thresholds 0.05 / 0.15
    assert all(0.5 < r.confidence[0] <= 1.0 for r in res)
    res = Classifier(cfg.assessment, FS, None).classify(
        measure, np.full(3, 0.05), np.full(3, 10), np.zeros(3, int)
    )
    assert np.all(np.isnan(res.mu)) and np.all(res.cls == 3)
    assert np.all(res.quality & int(Quality.UNCALIBRATED))


def _classify_in_parts(clf, measure, parts):
    """Classify ``measure`` block by block (``parts``: (start, end) pairs); returns the classes."""
    cls = []
    for a, b in parts:
        res = clf.classify(measure[a:b], np.full(b - a, 0.05), np.full(b - a, 10**6),
                           np.zeros(b - a, dtype=np.int64))
        cls += res.cls.tolist()
    return cls


def test_class_follows_the_ticks_mu_alone_in_any_split(cfg):
    # mu = 0.04 x measure / 1e6 on this table (log-log slope 1); thresholds 0.15 / 0.05: the class of a
    # tick is its mu's, whatever came before it and however the ticks are split into blocks
    lk = Lookup(method="creep_slope", points=((1e6, 0.04), (4e6, 0.16), (1.6e7, 0.64)))
    acfg = dataclasses.replace(cfg.assessment,
                               classes=dataclasses.replace(cfg.assessment.classes, low=0.15, very_low=0.05))
    c = Classifier(acfg, FS, lk)
    mu = np.array([0.3, 0.1, 0.16, 0.179, 0.18, 0.16, 0.03, 0.17, np.nan, 0.16, 0.1, 0.16])
    want = [0, 1, 0, 0, 0, 0, 2, 0, 3, 0, 1, 0]
    measure = mu / 0.04 * 1e6
    n = mu.size
    for parts in ([(0, n)], [(0, 3), (3, 4), (4, 9), (9, n)], [(i, i + 1) for i in range(n)]):
        assert _classify_in_parts(c, measure, parts) == want


def test_fast_window_takes_the_smaller_slope(cfg):
    """With assessment.fast_window the measure is min(slow, fast): a drop in the creep slope shows fast."""
    rng = np.random.default_rng(6)
    n = int(20 * FS)
    psi = np.convolve(rng.normal(size=n), np.ones(20) / 20, mode="same") * 1e-3
    k = np.where(np.arange(n) < n // 2, 1.2e7, 1.5e6)  # slope drops at t = 10 s
    F = k * psi  # xi = -psi with vy = 0
    out = {}
    for fw in (None, 1.0):
        a = dataclasses.replace(cfg.assessment, fast_window=fw, window=4.0, window_kind="ewm")
        m = Assessor(a, FS).moments(F, np.zeros(n), np.zeros(n), psi, np.zeros(n), np.full(n, 50.0))
        out[fw] = Classifier(a, FS, None).measure(m.mm)[0]
    i = int(11.5 * FS)  # 1.5 s after the drop
    assert out[1.0][i] < 0.5 * out[None][i]
    s0 = int(cfg.assessment.settle * FS) + 200  # after the settling time and 1 s of data
    assert np.all(out[1.0][s0:] <= out[None][s0:] * (1 + 1e-12))
    assert out[None][-1] == pytest.approx(1.5e6, rel=0.05)


def test_saturation_weight_lowers_the_measure_only_for_a_saturating_force(cfg):
    rng = np.random.default_rng(9)
    n = int(20 * FS)
    psi = np.convolve(rng.normal(size=n), np.ones(20) / 20, mode="same") * 1e-3
    xi = -psi
    k = 3.0e6
    s0 = 0.5 * np.std(xi)  # strongly saturated
    out = {}
    for label, F in (("linear", -k * xi), ("saturating", -k * s0 * np.tanh(xi / s0))):
        for beta in (0.0, 0.5):
            a = dataclasses.replace(cfg.assessment, saturation_weight=beta, band_hz=(0.5, 40.0))
            m = Assessor(a, FS).moments(F, np.zeros(n), np.zeros(n), psi, np.zeros(n), np.full(n, 50.0))
            out[label, beta] = np.median(Classifier(a, FS, None).measure(m.mm)[0][int(8 * FS) :])
    assert out["linear", 0.5] == pytest.approx(out["linear", 0.0], rel=0.02)
    # measured 0.93 (band-limiting the clipped force keeps part of its linear look)
    assert out["saturating", 0.5] < 0.97 * out["saturating", 0.0]


@pytest.mark.parametrize("kind", ["ewm", "boxcar"])
def test_settling_time_keeps_a_start_up_transient_out_of_the_window(cfg, kind):
    """Regression: the conditioning filters are primed with the first sample and ring for about a second
    after every (re)start; a large creepage transient there once dragged the creep slope (and so mu) down
    for ~10 s after warm-up. Samples inside assessment.settle must not enter the windowed moments."""
    rng = np.random.default_rng(11)
    n = int(12 * FS)
    psi = np.convolve(rng.normal(size=n), np.ones(20) / 20, mode="same") * 1e-4
    t = np.arange(n) / FS
    psi_meas = psi + 3e-3 * np.exp(-t / 0.3) * np.sin(2 * np.pi * 3.0 * t)  # ringing, 30x the motion
    F = 1.2e7 * psi  # the force follows the true creepage (xi = -psi with vy = 0)
    out = {}
    for settle in (0.0, cfg.assessment.settle):
        a = dataclasses.replace(cfg.assessment, settle=settle, window=4.0, window_kind=kind,
                                saturation_weight=0.0)
        m = Assessor(a, FS).moments(F, np.zeros(n), np.zeros(n), psi_meas, np.zeros(n), np.full(n, 50.0))
        out[settle] = (Classifier(a, FS, None).measure(m.mm)[0], m.quality)
    measure, quality = out[cfg.assessment.settle]
    s_len = int(cfg.assessment.settle * FS)
    assert np.all(np.isnan(measure[:s_len]))  # nothing is claimed while the filters settle
    assert np.all(quality[: s_len + int(4.0 * FS) - 1] & int(Quality.WARMUP))  # then a full window
    i = int(7.0 * FS)  # 1 s after warm-up ends
    assert measure[i] == pytest.approx(1.2e7, rel=0.1)
    if kind == "ewm":  # the exponential window's tail carries the transient long after warm-up
        assert out[0.0][0][i] < 0.5 * 1.2e7  # without the settling time the slope is dragged down


def test_low_creepage_reads_wet_as_the_lowest_level(cfg):
    """assessment.min_creepage_rms: below it, a wet reading (mu < the low threshold) cannot tell low from
    very low and is reported as the look-up's lowest mu, flagged, with confidence at most 0.5."""
    lk = Lookup(method="creep_slope", points=((1e6, 0.04), (4e6, 0.16), (1.6e7, 0.64)))
    acfg = dataclasses.replace(
        cfg.assessment, method="creep_slope", min_creepage_rms=1.6e-4,
        classes=dataclasses.replace(cfg.assessment.classes, low=0.15, very_low=0.05),
    )
    mu = np.array([0.1, 0.1, 0.3, 0.3, 0.06, 0.04])
    xi = np.array([1.0e-4, 2.0e-4, 1.0e-4, 2.0e-4, 1.59e-4, 1.0e-4])
    measure = mu / 0.04 * 1e6
    n = mu.size

    def run(a, creepage=xi):
        return Classifier(a, FS, lk).classify(
            measure, np.full(n, 0.01), np.full(n, 10**6), np.zeros(n, dtype=np.int64), creepage_rms=creepage
        )

    res = run(acfg)
    flagged = (res.quality & int(Quality.LOW_EXCITATION)) != 0
    assert flagged.tolist() == [True, False, False, False, True, True]
    assert res.mu == pytest.approx([0.04, 0.1, 0.3, 0.3, 0.04, 0.04])
    assert res.cls.tolist() == [2, 1, 0, 0, 2, 2]
    assert np.all(res.confidence[flagged] <= 0.5) and np.all(res.confidence[~flagged] > 0.5)
    # off, no creepage given, or the paper's method: the look-up's mu as it is
    for a, creepage in ((dataclasses.replace(acfg, min_creepage_rms=None), xi), (acfg, None),
                        (dataclasses.replace(acfg, method="paper"), xi)):
        r = run(a, creepage)
        assert r.mu == pytest.approx(mu) and not np.any(r.quality & int(Quality.LOW_EXCITATION))
