"""The several-law look-up (edge.assess.calibration.fit_envelope): the lowest μ the calibration laws allow.

References are closed forms (quantiles of uniform distributions) and the single-law fitter
(:func:`fit_lookup`, ``safe``), not the envelope's own earlier output.
"""

from __future__ import annotations

import numpy as np
import pytest

from edge.assess.adhesion import Classifier
from edge.assess.calibration import Lookup, fit_envelope, fit_lookup
from edge.config import load_config
from edge.errors import ConfigError
from edge.paths import CONFIG_DIR

N = 200_000


def _uniform_laws(rng) -> dict[str, dict[float, np.ndarray]]:
    """Two 'laws' whose measures at each μ are uniform on known intervals (normalised slope units)."""
    return {
        "stiff": {
            0.038: rng.uniform(0.0, 0.30, N),
            0.072: rng.uniform(0.30, 0.50, N),
            0.3: rng.uniform(0.90, 1.00, N),
            0.56: rng.uniform(0.95, 1.05, N),
        },
        "soft": {
            0.038: rng.uniform(0.0, 0.15, N),
            0.072: rng.uniform(0.10, 0.25, N),
            0.3: rng.uniform(0.25, 0.32, N),
            0.56: rng.uniform(0.95, 1.05, N),
        },
    }


def test_wet_points_are_the_largest_law_quantile_widened_by_the_laws_spread():
    laws = _uniform_laws(np.random.default_rng(3))
    lk = fit_envelope(laws, quantile=0.95, quantile_very_low=0.99, law_margin=0.5)
    p = {mu: x for x, mu in lk.points}
    # uniform on [a, b]: the q-quantile is a + q (b - a)
    q_stiff, q_soft = 0.99 * 0.30, 0.99 * 0.15
    assert p[0.038] == pytest.approx(q_stiff * (q_stiff / q_soft) ** 0.5, rel=5e-3)
    q_stiff, q_soft = 0.30 + 0.95 * 0.20, 0.10 + 0.95 * 0.15
    assert p[0.072] == pytest.approx(q_stiff * (q_stiff / q_soft) ** 0.5, rel=5e-3)
    # no floor: a dry level sits at the smallest of the laws' 5 % quantiles (the soft law's μ 0.3,
    # 0.2535), raised to the wet point below it (running maximum: no point moves to its unsafe side)
    assert p[0.3] == pytest.approx(p[0.072], rel=1e-5)
    assert p[0.56] == pytest.approx(0.95 + 0.05 * 0.1, rel=5e-3)
    # law_margin 0: the plain envelope, i.e. the stiffest law's quantile
    p0 = {mu: x for x, mu in fit_envelope(laws, law_margin=0.0).points}
    assert p0[0.038] == pytest.approx(0.99 * 0.30, rel=5e-3)


def test_reported_mu_is_never_above_what_any_single_law_would_read():
    laws = _uniform_laws(np.random.default_rng(4))
    env = fit_envelope(laws, law_margin=0.5)
    singles = [fit_lookup(v, statistic="safe", quantile=0.95, quantile_very_low=0.99) for v in laws.values()]
    x = np.linspace(0.01, 0.6, 300)  # the wet part of the tables
    lowest = np.min([lk(x) for lk in singles], axis=0)
    assert np.all(env(x) <= lowest * (1 + 1e-9))
    assert np.any(env(x) < lowest * 0.9)  # and strictly lower where the laws disagree


def test_one_law_without_floor_is_the_single_law_safe_fit():
    laws = _uniform_laws(np.random.default_rng(5))
    one = {"stiff": laws["stiff"]}
    env = fit_envelope(one, quantile=0.95, quantile_very_low=0.99, very_low_threshold=0.05)
    ref = fit_lookup(one["stiff"], statistic="safe", quantile=0.95, quantile_very_low=0.99)
    np.testing.assert_allclose(env.measures, ref.measures, rtol=1e-12)
    np.testing.assert_array_equal(env.mus, ref.mus)
    assert env.upper is None  # one law: no disagreement to report


def test_dry_floor_makes_the_floor_the_only_way_into_the_dry_class():
    laws = _uniform_laws(np.random.default_rng(6))
    lk = fit_envelope(laws, dry_floor=0.75, dry_ramp=0.05, law_margin=2.0)
    pts = dict((mu, x) for x, mu in lk.points)
    assert 0.3 not in pts  # intermediate dry levels carry no point
    assert pts[0.15] == pytest.approx(0.75) and pts[0.56] == pytest.approx(0.7875)
    # a wide margin pushes the wet points up, but never past 0.98 of the floor
    assert max(x for mu, x in ((mu, x) for mu, x in pts.items() if mu < 0.15)) <= 0.98 * 0.75 + 1e-6
    assert float(lk(0.749)) < 0.15 <= float(lk(0.75))
    assert float(lk(0.8)) == pytest.approx(0.56)


def test_upper_table_roundtrip_and_validation(tmp_path):
    laws = _uniform_laws(np.random.default_rng(7))
    lk = fit_envelope(laws, dry_floor=0.75)
    assert lk.upper is not None
    x = np.linspace(0.0, 1.2, 200)
    assert np.all(lk.upper_mu(x) >= lk(x))
    # the soft law's μ 0.3 reads at 0.25-0.32: the upper table says that reading may be μ 0.3
    assert float(lk.upper_mu(0.3)) > 0.2 > float(lk(0.3))
    lk.save(tmp_path / "c.yaml")
    back = Lookup.load(tmp_path / "c.yaml")
    np.testing.assert_allclose(back.upper_mu(x), lk.upper_mu(x), rtol=1e-5)
    bad = "method: creep_slope\npoints: [[0.1, 0.05], [1, 0.5]]\nupper_points: 3\n"
    (tmp_path / "bad.yaml").write_text(bad)
    with pytest.raises(ConfigError, match="upper_points"):
        Lookup.load(tmp_path / "bad.yaml")


def test_confidence_falls_where_the_laws_disagree():
    a = load_config(None, ["assessment.calibration_file=null"]).assessment
    pts = ((0.3, 0.038), (0.5, 0.072), (0.75, 0.15), (0.8, 0.56))
    agree = Lookup("creep_slope", pts)
    disagree = Lookup("creep_slope", pts, upper=((0.05, 0.038), (0.1, 0.072), (0.2, 0.15), (0.8, 0.56)))
    measure = np.array([0.2, 0.4, 0.6, 0.9])
    spread = np.full(4, 0.05)
    count = np.full(4, 1e9)
    q = np.zeros(4, dtype=np.int64)
    c1 = Classifier(a, 200.0, agree).classify(measure, spread, count, q)
    c2 = Classifier(a, 200.0, disagree).classify(measure, spread, count, q)
    np.testing.assert_array_equal(c1.mu, c2.mu)  # the reported mu is the same (the lower table)
    assert np.all(c2.confidence[:3] < c1.confidence[:3])  # where the tables part, less confidence
    assert c2.confidence[3] == pytest.approx(c1.confidence[3])  # dry: both tables agree


def test_shipped_lookup_is_the_three_law_envelope_with_the_dry_floor():
    lk = Lookup.load(CONFIG_DIR / "calibration.yaml")
    prov = lk.provenance
    assert prov["statistic"] == "law_envelope" and prov["laws"] == ["polach", "kalker_she", "fastsim"]
    floor = prov["dry_floor"]
    assert float(lk(floor * 0.999)) < 0.15 <= float(lk(floor))
    assert lk.upper is not None
    # each wet level sits at or above every law's own safe quantile (recorded per law in the provenance)
    for mu, per_law in prov["measure_p5_median_p95_n"].items():
        if float(mu) < 0.15:
            point = dict((m, x) for x, m in lk.points)[float(mu)]
            assert all(point >= p95 for _, _, p95, _ in per_law.values()), mu
