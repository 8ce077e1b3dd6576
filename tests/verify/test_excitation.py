"""The excitation bound of a slope measure under the full-slope Polach 1999 law (edge.verify.excitation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edge.sim.contact_laws import law_parameters, normalised_force
from edge.verify.excitation import coulomb_slopes, polach1999_force, sigma_min, slope_ratio

Q = 54546.1  # N, wheel load of the default vehicle (axle load 109.1 kN / 2)
K = 1.7806e7  # N per unit creepage, dry slope of the Polach 1999 runs


def test_force_is_the_simulators_polach1999_on_two_wheels() -> None:
    mu = 0.1
    xi = np.array([1e-5, 1e-4, 5e-4, 2e-3, 1e-2])
    eps = (math.pi / 4.0) * (K / 2.0) * xi / (mu * Q)  # one wheel: half the slope, saturation μQ
    p = law_parameters("polach1999", "wet", mu)
    per_wheel = mu * Q * normalised_force("polach1999", eps, p.p1, p.p2)
    np.testing.assert_allclose(polach1999_force(xi, mu, Q, K), 2.0 * per_wheel, rtol=1e-12)
    # linear for small creepage, bounded by 2 μ Q for large
    assert polach1999_force(1e-8, mu, Q, K) == pytest.approx(K * 1e-8, rel=1e-6)
    assert polach1999_force(1.0, mu, Q, K) == pytest.approx(2.0 * mu * Q, rel=1e-6)
    assert np.all(np.abs(polach1999_force(np.linspace(-1, 1, 2001), mu, Q, K)) <= 2.0 * mu * Q * (1 + 1e-12))


def test_small_creepage_keeps_the_linear_slope() -> None:
    # σ → 0: the curve is its tangent, every slope equals K
    r = slope_ratio(1e-7, 0.1, Q, K)
    for key in ("k2", "k4", "measure"):
        assert r[key] == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("mu", [0.038, 0.1, 0.56])
def test_large_creepage_is_coulomb(mu: float) -> None:
    # σ ≫ 2 μ Q / K: F → 2 μ Q sign ξ; k2 → 2 μ Q E|ξ| / σ², k4 → 2 μ Q E|ξ|³ / E ξ⁴
    sigma = 2000.0 * 2.0 * mu * Q / K
    r = slope_ratio(sigma, mu, Q, K)
    k2c, k4c = coulomb_slopes(sigma, mu, Q)
    assert r["k2"] * K == pytest.approx(k2c, rel=2e-3)
    assert r["k4"] * K == pytest.approx(k4c, rel=2e-3)
    assert k2c == pytest.approx(2.0 * mu * Q * math.sqrt(2.0 / math.pi) / sigma, rel=1e-12)
    assert r["measure"] == pytest.approx(r["k2"] ** 0.75 * r["k4"] ** 0.25, rel=1e-12)


def test_quadrature_against_gauss_hermite() -> None:
    # an independent quadrature of the same expectations at a creepage near the knee
    mu, sigma = 0.1, 3e-4
    t, w = np.polynomial.hermite.hermgauss(160)
    x = math.sqrt(2.0) * sigma * t
    F = polach1999_force(x, mu, Q, K)
    k2 = np.sum(w * F * x) / math.sqrt(math.pi) / sigma**2
    k4 = np.sum(w * F * x**3) / math.sqrt(math.pi) / (3.0 * sigma**4)
    r = slope_ratio(sigma, mu, Q, K)
    assert r["k2"] == pytest.approx(k2 / K, rel=1e-6)
    assert r["k4"] == pytest.approx(k4 / K, rel=1e-6)


def test_sigma_min_meets_the_floor_and_scales_with_mu_over_slope() -> None:
    s = sigma_min(0.1, Q, K, floor=0.75)
    assert slope_ratio(s, 0.1, Q, K)["measure"] == pytest.approx(0.75, abs=1e-6)
    assert slope_ratio(0.9 * s, 0.1, Q, K)["measure"] > 0.75 > slope_ratio(1.1 * s, 0.1, Q, K)["measure"]
    # the ratio depends on K ξ / (2 μ Q) only
    assert sigma_min(0.05, Q, K) == pytest.approx(0.5 * s, rel=1e-6)
    assert sigma_min(0.1, Q, 2.0 * K) == pytest.approx(0.5 * s, rel=1e-6)
    # the documented smooth-track failures (creepage RMS 1.4e-4) are below the bound at μ 0.1 and 0.072
    assert sigma_min(0.072, Q, K) > 1.4e-4


@pytest.mark.parametrize("a", [0.3, 1.0, 2.5])
def test_clipped_law_against_its_closed_form(a: float) -> None:
    # F = clip(K ξ, ±2 μ Q), a = (2 μ Q / K) / σ: k2 / K = erf(a/√2), k4 / K = erf(a/√2) − (2/3) a φ(a)
    mu = 0.1
    sigma = 2.0 * mu * Q / K / a
    r = slope_ratio(sigma, mu, Q, K, law="clipped")
    phi = math.exp(-0.5 * a * a) / math.sqrt(2.0 * math.pi)
    assert r["k2"] == pytest.approx(math.erf(a / math.sqrt(2.0)), rel=1e-7)
    assert r["k4"] == pytest.approx(math.erf(a / math.sqrt(2.0)) - 2.0 / 3.0 * a * phi, rel=1e-7)


def test_clipped_law_bounds_polach1999() -> None:
    # the clipped law's |F| is the largest any law with slope <= K and saturation 2 μ Q gives:
    # it keeps more slope at every σ, so it needs more excitation to reach the floor
    for sigma in (1e-4, 3e-4, 1e-3):
        assert (
            slope_ratio(sigma, 0.1, Q, K, law="clipped")["measure"] > slope_ratio(sigma, 0.1, Q, K)["measure"]
        )
    assert sigma_min(0.1, Q, K, law="clipped") > sigma_min(0.1, Q, K)
