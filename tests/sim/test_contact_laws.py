"""The literature creep laws against independent references: Kalker's linear limit (slope = factor x
G a b C), the Coulomb limit mu Q, the Johnson-Vermeulen closed form for FASTSIM, the published
Polach parameter sets and the Pearce & Rose finding, and the scenario key that selects them."""

from __future__ import annotations

import numpy as np
import pytest

from edge.config import ContactParams
from edge.errors import ConfigError
from edge.sim.contact import ContactModel, contact_model, creep_force
from edge.sim.contact_laws import (
    ALL_LAWS,
    CONDITIONS,
    LAWS,
    fastsim_force,
    fastsim_saturation,
    law_parameters,
    she_saturation,
    slope_factor,
)
from edge.sim.scenario import scenario_from_mapping

# physics-facts 1.3 example contact (a = 5.67 mm, b = 4.27 mm, Q = 49.05 kN, C11 = 4.45, G = 82 GPa)
CONTACT = ContactParams(
    semi_axis_a=5.67e-3, semi_axis_b=4.27e-3, shear_modulus=82e9, c11=4.45, c22=4.10, c23=1.85
)
Q = 49.05e3
V = 200 / 3.6
GAB = CONTACT.shear_modulus * CONTACT.semi_axis_a * CONTACT.semi_axis_b


def _force(law, condition, sx, sy, mu0, speed=V):
    fx, fy = creep_force(
        sx, sy, speed=speed, mu0=mu0, contact=CONTACT, normal_load=Q, model=contact_model(law, condition)
    )
    return np.asarray(fx), np.asarray(fy)


def test_johnson_vermeulen_cubic_is_the_fastsim_pure_creepage_curve():
    # The Johnson-Vermeulen closed form for pure creepage, F/(mu Q) = 1 - (1 - u/3)^3 for u < 3 (which SHE
    # adopted), and Kalker's simplified theory agree to about 1 % of mu Q (Kalker 1982 quotes FASTSIM within
    # a few per cent of the exact theory); both are exactly linear at u -> 0 and exactly mu Q from u = 3.
    for u in (0.05, 0.3, 1.0, 2.0, 2.9, 4.0):
        closed = 1.0 - (1.0 - min(u, 3.0) / 3.0) ** 3
        assert fastsim_force(u, 120, 120) == pytest.approx(closed, abs=1.2e-2), u
        assert float(she_saturation(u)) == pytest.approx(closed, abs=1e-12)
        assert float(fastsim_saturation(u)) == pytest.approx(closed, abs=1.2e-2)
    assert fastsim_force(1e-3, 120, 120) == pytest.approx(1e-3, rel=2e-2)
    assert fastsim_force(3.5, 120, 120) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("condition", CONDITIONS)
@pytest.mark.parametrize("mu0", [0.56, 0.30, 0.10, 0.072, 0.038])
def test_linear_region_slope_is_the_law_factor_times_kalker(law, condition, mu0):
    # eps -> 0: F = factor x G a b C11 s, the factor being the published parameter set's:
    # Polach (kA + kS)/2, Kalker/SHE and FASTSIM the reduction factor k_r
    p = law_parameters(law, condition, mu0)
    factor = 0.5 * (float(p.p1) + float(p.p2)) if law == "polach" else float(p.p1)
    s = 1e-8
    fx, _ = _force(law, condition, s, 0.0, mu0)
    assert -float(fx) / s == pytest.approx(factor * GAB * CONTACT.c11, rel=2e-3)
    _, fy = _force(law, condition, 0.0, s, mu0)
    assert -float(fy) / s == pytest.approx(factor * GAB * CONTACT.c22, rel=2e-3)
    assert float(slope_factor(law, condition, mu0)) == pytest.approx(factor)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("mu0", [0.56, 0.072, 0.038])
def test_force_saturates_at_the_coulomb_limit(law, mu0):
    # at large creepage |F| -> mu(w) Q with the law's falling friction at that slip velocity; never above
    p = law_parameters(law, "wet", mu0)
    s = np.geomspace(1e-5, 0.3, 400)
    fx, _ = _force(law, "wet", s, np.zeros_like(s), mu0)
    mu_w = mu0 * ((1 - p.a_ratio) * np.exp(-p.b * s * V) + p.a_ratio)
    assert np.all(-fx <= mu_w * Q * (1 + 1e-9))
    assert np.all(-fx <= mu0 * Q * (1 + 1e-9))
    # at 0.3 creepage Polach's kA eps/(1+(kA eps)^2) term has not quite vanished: 1 %
    assert -fx[-1] == pytest.approx(float(mu_w[-1]) * Q, rel=1e-2)


def test_polach_wet_is_the_projects_original_model_and_polach_sets_are_published():
    assert contact_model("polach", "wet") == ContactModel()
    # Polach 2005 dry (kA 1.0, kS 0.4, B 0.6 at mu0 0.55) and wet (0.3, 0.1, 0.2 at 0.30) sets
    for cond in CONDITIONS:
        dry = law_parameters("polach", cond, 0.55)
        assert (float(dry.p1), float(dry.p2), float(dry.b)) == pytest.approx((1.0, 0.4, 0.6))
        wet = law_parameters("polach", cond, 0.30)
        assert (float(wet.p1), float(wet.p2), float(wet.b)) == pytest.approx((0.3, 0.1, 0.2))
        assert float(dry.a_ratio) == 0.4
    # physics-facts 1.3 (dry set, 200 km/h, longitudinal): F/Q 0.120 at 0.1 % creepage, peak 0.349 near 1.37 %
    m = ContactModel(kind="polach_fixed", ka=1.0, ks=0.4, b=0.6)
    s = np.array([1e-3])
    fx, _ = creep_force(s, 0 * s, speed=V, mu0=0.55, contact=CONTACT, normal_load=Q, model=m)
    assert -float(fx[0]) / Q == pytest.approx(0.120, abs=0.002)
    law_fx, _ = _force("polach", "leaves", s, 0 * s, 0.55)
    assert float(law_fx[0]) == pytest.approx(float(fx[0]), rel=1e-12)


def test_pearce_rose_full_coefficients_above_mu_015_and_reductions_below():
    # Pearce & Rose 1986: creep coefficients vary little from theory except where mu < 0.15
    for cond in CONDITIONS:
        assert slope_factor("kalker_she", cond, np.array([0.56, 0.3, 0.15])) == pytest.approx([1, 1, 1])
        assert float(slope_factor("kalker_she", cond, 0.072)) < 0.85
    # leaves lower the slope more than water in every law's contamination model
    for law in LAWS:
        assert float(slope_factor(law, "leaves", 0.05)) < float(slope_factor(law, "wet", 0.05))


def test_laws_differ_where_the_estimator_looks():
    # at mu 0.072 and a running creepage of 5e-4 the three laws give clearly different secant slopes:
    # the point of having more than one (a scale fitted on one law is not assured on another)
    s = np.array([5e-4])
    secant = {law: -float(_force(law, "wet", s, 0 * s, 0.072)[0][0]) / s[0] for law in LAWS}
    vals = sorted(secant.values())
    assert vals[-1] / vals[0] > 1.3


def test_scenario_contact_key_selects_the_law_and_rejects_unknown_ones():
    base = {"name": "x", "duration": 1.0, "speed": 10.0}
    scn = scenario_from_mapping({**base, "contact": {"law": "fastsim", "condition": "leaves"}})
    assert scn.contact.model() == ContactModel(kind="law", law="fastsim", condition="leaves")
    assert scenario_from_mapping(base).contact.model() == ContactModel()
    with pytest.raises(ConfigError, match="contact.law"):
        scenario_from_mapping({**base, "contact": {"law": "hertz"}})
    with pytest.raises(ConfigError, match="contact.condition"):
        scenario_from_mapping({**base, "contact": {"condition": "snow"}})
    with pytest.raises(ValueError, match="unknown contact law"):
        ContactModel(kind="law", law="nope")


# --- Polach 1999: scored only, never calibrated on ----------------------------------------------------


@pytest.mark.parametrize("condition", CONDITIONS)
@pytest.mark.parametrize("mu0", [0.56, 0.10, 0.038])
def test_polach1999_is_the_published_closed_form_with_full_kalker_slope(condition, mu0):
    # Polach 1999 (VSD 33 suppl.): F = (2 Q mu / pi) [eps / (1 + eps^2) + arctan eps],
    # eps = G pi a b c_jj s / (4 Q mu), constant mu, no contamination model (the condition changes nothing)
    s = np.array([1e-6, 1e-4, 5e-4, 2e-3, 1e-2, 0.3])
    fx, _ = _force("polach1999", condition, s, 0 * s, mu0)
    eps = GAB * np.pi * CONTACT.c11 * s / (4 * Q * mu0)
    closed = (2 * Q * mu0 / np.pi) * (eps / (1 + eps**2) + np.arctan(eps))
    assert -fx == pytest.approx(closed, rel=1e-6)
    # eps = 1: F / (mu Q) = 1/pi + 1/2 exactly
    s1 = np.array([4 * Q * mu0 / (GAB * np.pi * CONTACT.c11)])
    assert -float(_force("polach1999", condition, s1, 0 * s1, mu0)[0][0]) / (mu0 * Q) == pytest.approx(
        1 / np.pi + 0.5, rel=1e-6
    )
    # small creepage: exactly Kalker's linear force at every mu (physics-facts 1.3), both directions
    tiny = 1e-9
    assert -float(_force("polach1999", condition, tiny, 0.0, mu0)[0]) / tiny == pytest.approx(
        GAB * CONTACT.c11, rel=1e-5
    )
    assert -float(_force("polach1999", condition, 0.0, tiny, mu0)[1]) / tiny == pytest.approx(
        GAB * CONTACT.c22, rel=1e-5
    )
    assert float(slope_factor("polach1999", condition, mu0)) == 1.0
    # monotone, bounded by the constant Coulomb limit mu0 Q and reaching it (no falling friction)
    sweep = np.geomspace(1e-6, 0.3, 300)
    f = -_force("polach1999", condition, sweep, 0 * sweep, mu0)[0]
    assert np.all(np.diff(f) > 0) and np.all(f < mu0 * Q)
    assert f[-1] == pytest.approx(mu0 * Q, rel=2e-3)


def test_polach1999_is_selectable_but_never_a_calibration_law():
    assert "polach1999" in ALL_LAWS and "polach1999" not in LAWS
    base = {"name": "x", "duration": 1.0, "speed": 10.0}
    scn = scenario_from_mapping({**base, "contact": {"law": "polach1999", "condition": "oil"}})
    assert scn.contact.model() == ContactModel(kind="law", law="polach1999", condition="oil")
