"""Vehicle dynamics against independent references: Klingel, closed-form critical speed, the identity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edge.config import ContactParams, VehicleParams, load_config
from edge.sim.contact import ContactModel
from edge.sim.dynamics import (
    critical_speed,
    linear_matrix,
    max_real_eigenvalue,
    simulate_motion,
    simulate_system,
    single_wheelset_system,
    vehicle_system,
)
from edge.sim.track import TrackProfile, lateral_step, synthesize_alignment

LINEAR = ContactModel(kind="linear")
V200 = 200 / 3.6


@pytest.fixture(scope="module")
def vehicle() -> VehicleParams:
    return load_config().vehicle


def _const(mu: float):
    return lambda x: np.full_like(x, mu)


def _wavelength(x: np.ndarray, y: np.ndarray) -> float:
    """Mean wavelength from the zero crossings of y(x) (linear interpolation between samples)."""
    i = np.where(np.sign(y[:-1]) != np.sign(y[1:]))[0]
    xz = x[i] - y[i] * (x[i + 1] - x[i]) / (y[i + 1] - y[i])
    return float(2 * np.mean(np.diff(xz)))


def test_free_wheelset_oscillates_at_klingel_wavelength(vehicle):
    ws = vehicle.wheelset
    klingel = 2 * np.pi * np.sqrt(ws.rolling_radius * ws.contact_semi_spacing / ws.conicity)  # 9.53 m
    sys1 = single_wheelset_system(vehicle)  # no suspension; gravitational stiffness kept (tiny)
    s0 = np.zeros(sys1.n_states)
    s0[0] = 1e-3
    V = 5.0
    res = simulate_system(
        sys1,
        duration=5 * klingel / V,
        speed=V,
        mu_of_x=_const(0.5),
        track=TrackProfile.flat(),
        contact=LINEAR,
        state0=s0,
    )
    y = res.wheelsets[1].y
    assert np.max(np.abs(y)) < ws.flangeway_clearance  # stays on the tread
    assert _wavelength(res.x, y) == pytest.approx(klingel, rel=0.02)
    # yaw leads lateral by a quarter wave: psi amplitude = 2 pi y0 / wavelength (kinematic solution)
    assert np.max(np.abs(res.wheelsets[1].psi)) == pytest.approx(2 * np.pi * 1e-3 / klingel, rel=0.05)


# facts 6.3 test table: (k_y N/m, k_psi N m/rad, lambda, V_c m/s); m 1813, I 1120, r0 0.46, l0 0.75, f = 10 MN
CRITICAL_TABLE = [
    (1e6, 1e6, 0.15, 40.99),
    (2e6, 4e6, 0.20, 65.05),
    (0.5e6, 2e6, 0.10, 61.19),
    (7.77e6, 5e6, 0.15, 100.4),
]


def _restrained(vehicle: VehicleParams, ky: float, kpsi: float, lam: float):
    a, b, g = vehicle.contact.semi_axis_a, vehicle.contact.semi_axis_b, vehicle.contact.shear_modulus
    c = 10e6 / (g * a * b)  # f11 = f22 = 10 MN as in the facts table
    contact = ContactParams(semi_axis_a=a, semi_axis_b=b, shear_modulus=g, c11=c, c22=c, c23=0.0)
    veh = dataclasses.replace(
        vehicle, contact=contact, wheelset=dataclasses.replace(vehicle.wheelset, conicity=lam)
    )
    return single_wheelset_system(veh, ky=ky, kpsi=kpsi, gravitational=False)


def _vc_closed_form(m, I, ky, kp, lam, r0, l0, f11, f22):
    num = 4 * l0 * r0 * (I * f22 + m * f11 * l0**2) * (f11 * ky * l0**2 + f22 * kp)
    den = 4 * lam * (I * f22 + m * f11 * l0**2) ** 2 - l0 * r0 * (I * ky - m * kp) ** 2
    return float(np.sqrt(num / den))


@pytest.mark.parametrize(("ky", "kpsi", "lam", "vc_table"), CRITICAL_TABLE)
def test_linearised_restrained_wheelset_critical_speed_matches_closed_form(vehicle, ky, kpsi, lam, vc_table):
    sys1 = _restrained(vehicle, ky, kpsi, lam)
    vc = critical_speed(sys1, 0.5, LINEAR, v_min=5.0, v_max=200.0)
    assert vc == pytest.approx(vc_table, rel=0.02)
    assert vc == pytest.approx(_vc_closed_form(1813, 1120, ky, kpsi, lam, 0.46, 0.75, 10e6, 10e6), rel=0.02)


def test_manchester_primary_to_fixed_frame_never_hunts(vehicle):
    # facts 6.3: with k_psi = 62.8 MN m/rad, k_y = 7.77 MN/m the denominator is negative: no hunting
    sys1 = _restrained(vehicle, 7.77e6, 62.8e6, 0.15)
    assert critical_speed(sys1, 0.5, LINEAR, v_min=5.0, v_max=200.0, n_scan=20) == float("inf")


def _envelope(res, t0: float, t1: float) -> float:
    sel = (res.t >= t0) & (res.t < t1)
    return float(np.max(np.abs(res.wheelsets[1].y[sel])))


def test_nonlinear_restrained_wheelset_is_stable_below_and_hunts_above(vehicle):
    vc = 40.99
    sys1 = _restrained(vehicle, 1e6, 1e6, 0.15)
    # Polach 1999 form (kA = kS = 1, constant mu): saturating, with Kalker's slope at small creepage
    polach99 = ContactModel(kind="polach_fixed", ka=1.0, ks=1.0, a_ratio=1.0, b=0.0)
    s0 = np.zeros(sys1.n_states)
    s0[0] = 2e-3
    below = simulate_system(
        sys1,
        duration=8.0,
        speed=0.9 * vc,
        mu_of_x=_const(0.4),
        track=TrackProfile.flat(),
        contact=polach99,
        state0=s0,
    )
    above = simulate_system(
        sys1,
        duration=25.0,
        speed=1.1 * vc,
        mu_of_x=_const(0.4),
        track=TrackProfile.flat(),
        contact=polach99,
        state0=s0,
    )
    assert _envelope(below, 7.0, 8.0) < 0.2 * _envelope(below, 0.0, 1.0)
    assert _envelope(above, 7.0, 8.0) > 2.0 * _envelope(above, 0.0, 1.0)
    # hunting is bounded by saturation and the flange: a limit cycle, not a blow-up
    long = above
    late = [_envelope(long, a, a + 3.0) for a in (16.0, 22.0)]
    clearance = vehicle.wheelset.flangeway_clearance
    assert late[0] > 0.8 * clearance and late[1] < clearance + 0.01
    assert late[1] == pytest.approx(late[0], rel=0.05)


def test_linear_matrix_has_textbook_creep_terms(vehicle):
    # facts 6.4 written out: m y'' = -2 f22 (y'/V - psi) ..., I psi'' = -2 f11 l0 (lambda y / r0 + l0 psi'/V)
    sys1 = single_wheelset_system(vehicle, gravitational=False)
    V = 30.0
    A = linear_matrix(sys1, V, 0.5, LINEAR)
    a, b, g = vehicle.contact.semi_axis_a, vehicle.contact.semi_axis_b, vehicle.contact.shear_modulus
    f11, f22 = g * a * b * vehicle.contact.c11, g * a * b * vehicle.contact.c22
    ws = vehicle.wheelset
    m, I, l0, r0, lam = ws.mass, ws.yaw_inertia, ws.contact_semi_spacing, ws.rolling_radius, ws.conicity
    expected = np.array(
        [
            [0, 0, 1, 0],
            [0, 0, 0, 1],
            [0, 2 * f22 / m, -2 * f22 / (m * V), 0],
            [-2 * f11 * l0 * lam / (r0 * I), 0, 0, -2 * f11 * l0**2 / (V * I)],
        ]
    )
    np.testing.assert_allclose(A, expected, rtol=1e-6, atol=1e-6)


def test_default_vehicle_linear_critical_speed_above_250_kmh(vehicle):
    sysv = vehicle_system(vehicle)
    for mu in (0.56, 0.30, 0.072, 0.038):
        assert max_real_eigenvalue(sysv, V200, mu) < -0.1
        assert critical_speed(sysv, mu, v_min=3.0, v_max=250 / 3.6 + 1.0, n_scan=25) == float("inf")


# --------------------------------------------------------------------------------------------
# Full vehicle on ERRI-low track at 200 km/h


@pytest.fixture(scope="module")
def erri_runs(vehicle):
    track = synthesize_alignment("erri_low", length=2500.0, seed=5)
    runs = {}
    for mu in (0.56, 0.072, 0.038):
        runs[mu] = simulate_motion(vehicle, duration=20.0, speed=V200, mu_of_x=_const(mu), track=track)
    return runs


def test_full_vehicle_bounded_on_erri_low_at_200kmh(erri_runs, vehicle):
    clearance = vehicle.wheelset.flangeway_clearance
    for res in erri_runs.values():
        for i in range(1, 5):
            w, tr = res.wheelsets[i], res.truth[i]
            assert np.all(np.isfinite(w.y)) and np.all(np.isfinite(tr.yaw_moment))
            # the flange spring (40 MN/m) keeps the wheelset within ~3 mm past the clearance
            assert np.max(np.abs(w.y - tr.track_y)) < clearance + 3e-3
            assert np.max(np.abs(w.psi)) < 5e-3
        assert np.max(np.abs(res.car_body.y)) < 0.02


def test_creep_moment_rms_falls_with_adhesion(erri_runs):
    # the paper's Fig 3 trend: RMS M_FF dry > low > very low
    def rms(res, i):
        sel = res.t > 5.0
        return float(np.sqrt(np.mean(res.truth[i].yaw_moment[sel] ** 2)))

    for i in range(1, 5):
        dry, low, vlow = (rms(erri_runs[mu], i) for mu in (0.56, 0.072, 0.038))
        assert dry > 1.15 * low and low > 1.15 * vlow


def test_wheelset_equation_identity_holds(erri_runs, vehicle):
    # m ay = F_FF + primary force, with the primary force written out here from the bodies' motion
    p, b = vehicle.primary, vehicle.bogie
    m, I = vehicle.wheelset.mass, vehicle.wheelset.yaw_inertia
    for res in erri_runs.values():
        for i in range(1, 5):
            w, tr, bg = res.wheelsets[i], res.truth[i], res.bogies[(i + 1) // 2]
            a = b.semi_wheelbase if i % 2 == 1 else -b.semi_wheelbase
            f_prim = 2 * p.ky * (bg.y + a * bg.psi - w.y) + 2 * p.cy * (bg.vy + a * bg.r - w.vy)
            d2 = p.semi_spacing**2
            m_prim = 2 * p.kx * d2 * (bg.psi - w.psi) + 2 * p.cx * d2 * (bg.r - w.r)
            scale_f = np.max(np.abs(m * w.ay)) + np.max(np.abs(f_prim))
            scale_m = np.max(np.abs(I * w.r_dot)) + np.max(np.abs(m_prim))
            assert np.max(np.abs(m * w.ay - (tr.lateral_force + f_prim))) < 1e-9 * scale_f
            assert np.max(np.abs(I * w.r_dot - (tr.yaw_moment + m_prim))) < 1e-9 * scale_m
            # components add up
            np.testing.assert_allclose(
                tr.lateral_force,
                tr.creep_force_y + tr.gravitational_force + tr.flange_force,
                rtol=0,
                atol=1e-9 * scale_f,
            )


def test_outputs_are_consistent_derivatives(erri_runs):
    # vy and ay are the time derivatives of y and vy (checked by finite differences of the stored series)
    res = erri_runs[0.56]
    dt = res.t[1] - res.t[0]
    for body in (res.wheelsets[1], res.bogies[1], res.car_body):
        dy = np.gradient(body.y, dt)
        dv = np.gradient(body.vy, dt)
        assert np.max(np.abs(dy - body.vy)[5:-5]) < 0.01 * np.max(np.abs(body.vy)) + 1e-9
        assert np.max(np.abs(dv - body.ay)[5:-5]) < 0.05 * np.max(np.abs(body.ay)) + 1e-9
    assert np.allclose(np.diff(res.x), V200 * dt)


def test_each_wheelset_sees_the_track_with_its_own_delay(erri_runs, vehicle):
    res = erri_runs[0.56]
    a, b = vehicle.bogie.semi_bogie_centres, vehicle.bogie.semi_wheelbase
    np.testing.assert_allclose(res.wheelset_offsets, [a + b, a - b, -a + b, -a - b])
    track = synthesize_alignment("erri_low", length=2500.0, seed=5)  # the fixture's track, regenerated
    for i in range(1, 5):
        np.testing.assert_array_equal(
            res.truth[i].track_y, track.lateral(res.x + res.wheelset_offsets[i - 1])
        )
    # so wheelset 2 sees at t what wheelset 1 saw 2b/V earlier (to within linear interpolation in time)
    lag = 2 * b / V200
    t = res.t[res.t > 1.0]
    np.testing.assert_allclose(
        np.interp(t, res.t, res.truth[2].track_y), np.interp(t - lag, res.t, res.truth[1].track_y), atol=1e-6
    )
    assert res.t[1] - res.t[0] == pytest.approx(0.002)


def test_lateral_step_response_dry_vs_low(vehicle):
    # the paper's verification input: 5 mm step on smooth track at 200 km/h; dry creep moment peaks higher
    track = lateral_step(100.0, 0.005)
    peaks = {}
    for mu in (0.56, 0.072):
        res = simulate_motion(vehicle, duration=3.0, speed=V200, mu_of_x=_const(mu), track=track)
        w, tr = res.wheelsets[1], res.truth[1]
        assert abs(w.y[-1] - 0.005) < 1e-3  # the vehicle follows the step
        peaks[mu] = np.max(np.abs(tr.yaw_moment))
    assert peaks[0.56] > 2 * peaks[0.072]


def test_time_step_convergence(vehicle):
    track = synthesize_alignment("erri_low", length=800.0, seed=2)
    a = simulate_motion(vehicle, duration=3.0, speed=V200, mu_of_x=_const(0.3), track=track, dt=0.002)
    b = simulate_motion(vehicle, duration=3.0, speed=V200, mu_of_x=_const(0.3), track=track, dt=0.001)
    ya, yb = a.wheelsets[1].y, b.wheelsets[1].y[::2]
    assert np.max(np.abs(ya - yb)) < 1e-3 * np.max(np.abs(yb)) + 1e-9


def test_speed_profile_and_mu_steps(vehicle):
    track = synthesize_alignment("erri_low", length=800.0, seed=3)

    def speed(t):
        return 20.0 + 5.0 * t

    def mu_of_x(x):
        return np.where(x < 60.0, 0.56, 0.05)

    res = simulate_motion(vehicle, duration=4.0, speed=speed, mu_of_x=mu_of_x, track=track)
    assert res.x[-1] == pytest.approx(20.0 * 4 + 2.5 * 16, rel=1e-9)
    offs = res.wheelset_offsets
    for i in range(1, 5):
        pos = res.x + offs[i - 1]
        np.testing.assert_array_equal(res.truth[i].mu, np.where(pos < 60.0, 0.56, 0.05))


def test_bad_inputs_are_rejected(vehicle):
    track = TrackProfile.flat()
    with pytest.raises(ValueError, match="outside"):
        simulate_motion(vehicle, duration=0.1, speed=10.0, mu_of_x=_const(1.5), track=track)
    with pytest.raises(ValueError, match="speed"):
        simulate_motion(vehicle, duration=0.1, speed=-1.0, mu_of_x=_const(0.5), track=track)
    with pytest.raises(ValueError, match="duration"):
        simulate_motion(vehicle, duration=0.0, speed=10.0, mu_of_x=_const(0.5), track=track)


def test_start_from_standstill_is_stable_with_automatic_substeps(vehicle):
    # creep damping ~ f/(m V) makes RK4 need smaller steps at low speed; the integrator picks them
    track = synthesize_alignment("erri_low", length=400.0, seed=4)
    res = simulate_motion(
        vehicle, duration=4.0, speed=lambda t: 5.0 * t, mu_of_x=_const(0.3), track=track, dt=0.002
    )
    assert res.substeps > 1
    assert res.x[-1] == pytest.approx(0.5 * 5.0 * 16.0, rel=1e-9)
    for i in range(1, 5):
        assert np.all(np.isfinite(res.wheelsets[i].ay))
        assert (
            np.max(np.abs(res.wheelsets[i].y - res.truth[i].track_y)) < vehicle.wheelset.flangeway_clearance
        )


def test_stiff_series_yaw_damper_tends_to_ideal_damper(vehicle):
    # Maxwell element with a very stiff series spring = ideal damper: same slow eigenvalues
    def eig(veh):
        w = np.linalg.eigvals(linear_matrix(vehicle_system(veh), V200, 0.56))
        return np.sort_complex(w[np.abs(w) < 500.0])  # drop the fast series-spring modes

    sec = vehicle.secondary
    ideal = dataclasses.replace(vehicle, secondary=dataclasses.replace(sec, yaw_damper_series_stiffness=0.0))
    stiff = dataclasses.replace(vehicle, secondary=dataclasses.replace(sec, yaw_damper_series_stiffness=1e11))
    assert vehicle_system(ideal).n_aux == 0 and vehicle_system(stiff).n_aux == 2
    a, b = eig(ideal), eig(stiff)
    assert a.size == b.size
    np.testing.assert_allclose(b, a, rtol=2e-3, atol=1e-3)
