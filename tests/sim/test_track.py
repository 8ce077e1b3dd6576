"""Track synthesis: PSD (Welch) against the ERRI/ORE B176 formula, RMS against facts 4.1, seeds, step."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from edge.sim.track import (
    TrackProfile,
    alignment_psd,
    alignment_rms,
    combine,
    lateral_step,
    profile_from_function,
    synthesize_alignment,
)


def _target_sf(f: np.ndarray, a: float) -> np.ndarray:
    # the spectrum written out independently (facts 4.1), per (1/m): S_f = 2 pi S_Omega(2 pi f)
    om = 2 * np.pi * f
    return 2 * np.pi * a * 0.8246**2 / ((om**2 + 0.0206**2) * (om**2 + 0.8246**2))


def test_psd_formula_reproduces_gensys_ore_b176_high_table():
    # GENSYS TRC_IPSD "ORE B176 high level" lateral values, m^2/(1/m) at f (1/m) (facts 4.1)
    f = np.array([0.00318, 0.02, 0.1, 0.2])
    gensys = np.array([4.6657e-3, 2.3194e-4, 6.1608e-6, 7.3333e-7])
    np.testing.assert_allclose(2 * np.pi * alignment_psd(2 * np.pi * f, "erri_high"), gensys, rtol=2e-3)


@pytest.mark.parametrize(("spectrum", "a"), [("erri_low", 2.119e-7), ("erri_high", 6.125e-7)])
def test_welch_psd_within_20_percent_across_band(spectrum, a):
    dx = 0.05
    prof = synthesize_alignment(spectrum, length=20000.0, seed=7, band=(3.0, 70.0), dx=dx)
    f, p = welch(prof.y, fs=1.0 / dx, nperseg=2**14)
    # compare band averages (12 log-spaced bands from 65 m to 3.3 m): single Welch bins of a random-phase
    # process scatter by ~1/sqrt(segments); the band edges are kept out of the leakage of the sharp cut.
    edges = np.geomspace(1 / 65.0, 1 / 3.3, 13)
    target = _target_sf(f, a)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (f >= lo) & (f < hi)
        assert sel.sum() >= 3
        ratio = p[sel].mean() / target[sel].mean()
        assert 0.8 < ratio < 1.2, (spectrum, lo, hi, ratio)
    # nothing outside the band (below 100 m wavelength, above 2.5 m)
    out = (f < 1 / 100.0) | (f > 1 / 2.5)
    assert p[out].max() < 1e-3 * target[(f > 1 / 70.0)].max()


@pytest.mark.parametrize(("spectrum", "rms_mm"), [("erri_high", 2.4), ("erri_low", 1.4)])
def test_rms_over_3_to_70_m_matches_facts(spectrum, rms_mm):
    # facts 4.1 prints 2.4 / 1.4 mm (two figures): allow 0.05 mm
    assert 1e3 * alignment_rms(spectrum) == pytest.approx(rms_mm, abs=0.05)
    prof = synthesize_alignment(spectrum, length=10000.0, seed=3)
    assert 1e3 * np.std(prof.y) == pytest.approx(rms_mm, abs=0.05)
    # numerical integral of the formula agrees with the closed form
    om = np.linspace(2 * np.pi / 70, 2 * np.pi / 3, 200001)
    num = np.sqrt(np.trapezoid(alignment_psd(om, spectrum), om))
    assert num == pytest.approx(alignment_rms(spectrum), rel=1e-6)


def test_same_seed_identical_different_seed_different():
    a = synthesize_alignment("erri_low", length=2000.0, seed=11)
    b = synthesize_alignment("erri_low", length=2000.0, seed=11)
    c = synthesize_alignment("erri_low", length=2000.0, seed=12)
    assert np.array_equal(a.y, b.y) and a.x_start == b.x_start and a.dx == b.dx
    assert a.y.tobytes() == b.y.tobytes()
    assert np.max(np.abs(a.y - c.y)) > 1e-3
    assert abs(np.corrcoef(a.y, c.y)[0, 1]) < 0.1


def test_profile_evaluates_at_arbitrary_x_with_interpolation_accuracy():
    lam = 5.0
    prof = profile_from_function(lambda x: 1e-3 * np.sin(2 * np.pi * x / lam), -10.0, 200.0, dx=0.05)
    x = np.random.default_rng(0).uniform(0.0, 190.0, 1000)
    # linear interpolation error bound: dx^2/8 * max|y''| = 0.05^2/8 * 1e-3 (2 pi/5)^2
    bound = 0.05**2 / 8 * 1e-3 * (2 * np.pi / lam) ** 2
    assert np.max(np.abs(prof.lateral(x) - 1e-3 * np.sin(2 * np.pi * x / lam))) <= bound * 1.01
    np.testing.assert_allclose(prof.slope(x), 1e-3 * 2 * np.pi / lam * np.cos(2 * np.pi * x / lam), atol=2e-6)


def test_lateral_step_is_a_smooth_5mm_step():
    st = lateral_step(100.0, 0.005, ramp=1.0)
    x = np.array([-1e4, 0.0, 99.4, 99.5, 100.0, 100.5, 100.6, 1e5])
    np.testing.assert_allclose(st.lateral(x), [0, 0, 0, 0, 0.0025, 0.005, 0.005, 0.005], atol=1e-9)
    xs = np.linspace(99.0, 101.0, 4001)
    y = st.lateral(xs)
    assert np.all(np.diff(y) >= 0)
    # raised cosine: max slope size * pi / (2 ramp)
    assert np.max(np.gradient(y, xs)) == pytest.approx(0.005 * np.pi / 2, rel=0.01)


def test_combine_sums_profiles_over_their_union():
    irr = synthesize_alignment("erri_high", length=500.0, seed=1)
    st = lateral_step(50.0, 0.005)
    both = combine(irr, st)
    x = np.linspace(-50.0, 350.0, 777)
    np.testing.assert_allclose(both.lateral(x), irr.lateral(x) + st.lateral(x), atol=2e-7)
    assert combine().lateral(np.array([3.0]))[0] == 0.0
    assert TrackProfile.flat().lateral(np.array([-5.0, 5.0])).tolist() == [0.0, 0.0]


def test_smooth_keeps_long_waves_and_removes_short_ones():
    prof = profile_from_function(
        lambda x: 1e-3 * (np.sin(2 * np.pi * x / 50) + np.sin(2 * np.pi * x)), 0.0, 500.0, dx=0.01
    )
    sm = prof.smooth(1.0)  # a 1 m moving average nulls the 1 m wave
    x = np.linspace(100.0, 400.0, 3001)
    np.testing.assert_allclose(sm.lateral(x), 1e-3 * np.sin(2 * np.pi * x / 50) * np.sinc(1 / 50), atol=2e-5)


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="unknown track spectrum"):
        synthesize_alignment("fra_7", length=1000.0)
    with pytest.raises(ValueError, match="bad band"):
        synthesize_alignment("erri_low", length=1000.0, band=(0.05, 70.0))
    with pytest.raises(ValueError, match="non-finite"):
        TrackProfile(0.0, 0.1, np.array([0.0, np.nan]))
