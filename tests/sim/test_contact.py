"""Creep-force laws against independent references: Kalker linear limit, mu*Q saturation, facts tables."""

from __future__ import annotations

import numpy as np
import pytest

from edge.config import ContactParams, load_config
from edge.sim.contact import ContactModel, creep_force, kalker_coefficients

# physics-facts 1.3 example contact: a = 5.67 mm, b = 4.27 mm, Q = 49.05 kN, C11 = 4.45, G = 82 GPa
FACTS_CONTACT = ContactParams(
    semi_axis_a=5.67e-3, semi_axis_b=4.27e-3, shear_modulus=82e9, c11=4.45, c22=4.10, c23=1.85
)
Q = 49.05e3
V = 200 / 3.6


def _fx_over_q(s, mu0, model=None, speed=V):
    fx, _ = creep_force(
        s, np.zeros_like(s), speed=speed, mu0=mu0, contact=FACTS_CONTACT, normal_load=Q, model=model
    )
    return -fx / Q


def test_kalker_coefficients_match_facts_table_2_3():
    # facts 2.3, Manchester row: f11 9.5 MN, f22 8.7 MN, f23 20.0 kN m, computed there from unrounded
    # semi-axes and C's; the config holds a, b to 3 figures and C23 = 1.85 (+-0.3 %), and (ab)^1.5
    # amplifies the a, b rounding, so f23 gets 0.15 kN m.
    f11, f22, f23 = kalker_coefficients(load_config().vehicle.contact)
    assert f11 == pytest.approx(9.5e6, abs=0.05e6)
    assert f22 == pytest.approx(8.7e6, abs=0.05e6)
    assert f23 == pytest.approx(20.0e3, abs=0.15e3)


def test_openrails_lines_reproduce_polach_dry_and_wet_sets():
    # facts 1.2: the lines pass through Polach's dry (0.55) and wet (0.30) rows; floors below
    m = ContactModel()
    ka, ks, a, b = m.parameters(np.array([0.55, 0.30, 0.072]))
    np.testing.assert_allclose(ka, [1.0, 0.3, 0.3], atol=1e-12)
    np.testing.assert_allclose(ks, [0.4, 0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(b, [0.6, 0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(a, 0.4)
    # mu0 = 0.56: kA line gives 1.028, capped at 1 (Polach: kS <= kA <= 1)
    ka56, ks56, _, _ = m.parameters(0.56)
    assert float(ka56) == 1.0 and float(ks56) == pytest.approx(1.2 * 0.56 - 0.26)


@pytest.mark.parametrize("mu0", [0.56, 0.40, 0.30, 0.072, 0.038])
@pytest.mark.parametrize("direction", ["x", "y", "xy"])
def test_small_creep_slope_is_mean_of_ka_ks_times_kalker(mu0, direction):
    # For eps -> 0 the 2005 form tends to (kA + kS)/2 x Kalker (facts 1.3); the expected factor is from the
    # lines written out here, not from the model's own slope_factor.
    ka = min(max(2.8 * mu0 - 0.54, 0.3), 1.0)
    ks = min(max(1.2 * mu0 - 0.26, 0.1), ka)
    expected = 0.5 * (ka + ks)
    s = 1e-7
    sx, sy = {"x": (s, 0.0), "y": (0.0, s), "xy": (s / np.sqrt(2), s / np.sqrt(2))}[direction]
    fx, fy = creep_force(sx, sy, speed=V, mu0=mu0, contact=FACTS_CONTACT, normal_load=Q)
    g, a, b = FACTS_CONTACT.shear_modulus, FACTS_CONTACT.semi_axis_a, FACTS_CONTACT.semi_axis_b
    # Kalker linear, no spin: F = -G a b C s component-wise (facts 2.1)
    kx, ky = -g * a * b * FACTS_CONTACT.c11 * sx, -g * a * b * FACTS_CONTACT.c22 * sy
    if direction != "xy":
        if sx:
            assert float(fx) / kx == pytest.approx(expected, rel=1e-4)
        if sy:
            assert float(fy) / ky == pytest.approx(expected, rel=1e-4)
    else:
        # combined creepage: Polach's force is along the creepage with the weighted c_jj (facts 1.1)
        cjj = np.hypot(FACTS_CONTACT.c11 * sx / s, FACTS_CONTACT.c22 * sy / s)
        assert float(np.hypot(fx, fy)) == pytest.approx(expected * g * a * b * cjj * s, rel=1e-4)
        assert float(fx) == pytest.approx(float(fy), rel=1e-12)


def test_initial_slope_falls_with_adhesion():
    m = ContactModel()
    slopes = m.slope_factor(np.array([0.56, 0.45, 0.35, 0.30, 0.072]))
    assert np.all(np.diff(slopes) <= 0) and slopes[0] / slopes[-1] > 3.0


def test_saturation_tends_to_mu_q():
    # 1999 form, no falling friction: F -> mu Q at large creepage
    model = ContactModel(kind="polach_fixed", ka=1.0, ks=1.0, a_ratio=1.0, b=0.0)
    f = _fx_over_q(np.array([0.05, 0.5, 5.0]), 0.3, model)
    assert f[-1] == pytest.approx(0.3, rel=2e-3)
    assert np.all(np.diff(f) > 0) and np.all(f < 0.3)
    # with the 2005 falling friction the limit is mu0 * A at large slip velocity
    f_or = _fx_over_q(np.array([5.0]), 0.3)
    assert f_or[0] == pytest.approx(0.3 * 0.4, rel=2e-2)


def test_direction_follows_creepage_and_opposes_it():
    fx, fy = creep_force(
        np.array([3e-3, -3e-3]),
        np.array([4e-3, 1e-3]),
        speed=V,
        mu0=0.4,
        contact=FACTS_CONTACT,
        normal_load=Q,
    )
    assert np.all(np.sign(fx) == [-1, 1]) and np.all(fy < 0)
    # combined magnitude limited by mu Q
    assert np.all(np.hypot(fx, fy) < 0.4 * Q)


# physics-facts 1.3 table: (mu0, peak F/Q, creepage at peak %, F/Q at 0.1 %, F/Q at 1 %)
FACTS_TABLE = [
    (0.55, 0.349, 1.37, 0.120, 0.344),
    (0.30, 0.197, 3.9, 0.035, 0.166),
    (0.072, 0.058, 1.9, 0.029, 0.055),
    (0.038, 0.032, 1.4, 0.021, 0.032),
]


@pytest.mark.parametrize(("mu0", "peak", "s_peak", "f01", "f1"), FACTS_TABLE)
def test_dry_wet_and_low_curves_match_facts_table(mu0, peak, s_peak, f01, f1):
    # The table prints 3 decimals (2-3 significant figures): allow half a unit in the last printed place
    # plus 0.1 of one for our own rounding of the peak search, i.e. 6e-4 in F/Q; the creepage at peak is
    # printed to 0.01 % (dry) or 0.1 %: allow 0.006 % / 0.06 %.
    s = np.logspace(-4, -1, 60001)
    f = _fx_over_q(s, mu0)
    k = int(np.argmax(f))
    assert f[k] == pytest.approx(peak, abs=6e-4)
    tol_s = 0.006 if s_peak == 1.37 else 0.06
    assert 100 * s[k] == pytest.approx(s_peak, abs=tol_s)
    at = _fx_over_q(np.array([1e-3, 1e-2]), mu0)
    assert at[0] == pytest.approx(f01, abs=6e-4)
    assert at[1] == pytest.approx(f1, abs=6e-4)


def test_linear_model_is_kalker():
    fx, fy = creep_force(
        np.array([1e-3, 2e-3]),
        np.array([0.0, -1e-3]),
        speed=V,
        mu0=0.1,
        contact=FACTS_CONTACT,
        normal_load=Q,
        model=ContactModel(kind="linear"),
    )
    f11, f22, _ = kalker_coefficients(FACTS_CONTACT)
    np.testing.assert_allclose(fx, [-f11 * 1e-3, -f11 * 2e-3])
    np.testing.assert_allclose(fy, [0.0, f22 * 1e-3])


def test_vectorised_over_wheels_broadcasts():
    sx = np.linspace(-5e-3, 5e-3, 12).reshape(3, 4)
    mu = np.array([0.56, 0.072, 0.038, 0.3])
    fx, fy = creep_force(sx, 0.5 * sx, speed=V, mu0=mu, contact=FACTS_CONTACT, normal_load=Q)
    assert fx.shape == (3, 4) and fy.shape == (3, 4)
    one, _ = creep_force(sx[1, 2], 0.5 * sx[1, 2], speed=V, mu0=mu[2], contact=FACTS_CONTACT, normal_load=Q)
    assert float(one) == pytest.approx(fx[1, 2], rel=1e-12)


def test_bad_model_kind_is_rejected():
    with pytest.raises(ValueError, match="unknown contact model"):
        ContactModel(kind="fastsim")  # type: ignore[arg-type]
