"""Sensor boxes against closed forms: gravity, mounting rotation, lever arms, bandwidth, noise, drops.

The motion here is synthetic (sinusoids with known derivatives), so no dynamics run is needed.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from edge.config import NodeConfig
from edge.sim.sensors import G, SensorParams, rotation_matrix, sense_box

DT = 0.001
T_END = 4.0

# An ideal box: no noise, no bias, no quantisation, filter far above the content (passes through).
IDEAL = SensorParams(
    accel_noise_density=0.0,
    gyro_noise_density=0.0,
    accel_bias=0.0,
    gyro_bias=0.0,
    accel_bias_walk=0.0,
    gyro_bias_walk=0.0,
    accel_bandwidth=5000.0,
    gyro_bandwidth=5000.0,
    quantise=False,
    jitter=0.0,
)


def _body(n: int, **arrays: np.ndarray) -> SimpleNamespace:
    z = np.zeros(n)
    fields = {k: arrays.get(k, z) for k in ("y", "vy", "ay", "psi", "r", "r_dot")}
    return SimpleNamespace(**fields, phi=arrays.get("phi"))


def _motion(
    ws_body: SimpleNamespace | None = None, bg_body: SimpleNamespace | None = None, speed: float = 0.0
) -> SimpleNamespace:
    t = np.arange(0.0, T_END + DT / 2, DT)
    n = t.size
    still = _body(n)
    return SimpleNamespace(
        t=t,
        x=speed * t,
        speed=np.full(n, speed),
        wheelsets={i: (ws_body if ws_body is not None and i == 1 else still) for i in range(1, 5)},
        bogies={j: (bg_body if bg_body is not None and j == 1 else still) for j in (1, 2)},
    )


def _node(role: str = "wheelset", index: int = 1, position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 0.0)):
    return NodeConfig(
        name=f"N{role[0]}{index}",
        role=role,
        index=index,
        position=tuple(position),
        orientation_deg=tuple(orientation),
    )


def _sense(node, motion, params=IDEAL, seed=0, **kw):
    return sense_box(
        node, motion, params, sample_rate=200.0, start_time=1000.0, rng=np.random.default_rng(seed), **kw
    )


def test_level_box_at_rest_reads_plus_g_on_z():
    s = _sense(_node(), _motion())
    np.testing.assert_allclose(s.values[:, 2], G, atol=1e-12)
    np.testing.assert_allclose(s.values[:, [0, 1, 3, 4, 5]], 0.0, atol=1e-12)
    assert s.t_sample[0] == 1000.0 and np.allclose(np.diff(s.t_sample), 0.005)


def test_rotation_matrix_conventions():
    # R takes box axes to vehicle axes: yaw 90 deg turns box x onto vehicle +y (left)
    np.testing.assert_allclose(rotation_matrix((0, 0, 90)) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # roll 90 deg (about x) turns box y onto vehicle +z (up)
    np.testing.assert_allclose(rotation_matrix((90, 0, 0)) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    # pitch 90 deg (about y) turns box z onto vehicle +x
    np.testing.assert_allclose(rotation_matrix((0, 90, 0)) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    # order Rz * Ry * Rx: roll applied first
    r = rotation_matrix((30, 20, 10))
    c, s = math.cos, math.sin
    a, b, g = map(math.radians, (30, 20, 10))
    rx = np.array([[1, 0, 0], [0, c(a), -s(a)], [0, s(a), c(a)]])
    ry = np.array([[c(b), 0, s(b)], [0, 1, 0], [-s(b), 0, c(b)]])
    rz = np.array([[c(g), -s(g), 0], [s(g), c(g), 0], [0, 0, 1]])
    np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-15)


def test_lateral_accel_in_box_axes_by_orientation():
    n = _motion().t.size
    body = _body(n, ay=np.full(n, 1.5))  # constant lateral acceleration of the body (to the left)
    m = _motion(ws_body=body, bg_body=body)
    # BG box yaw 90: box x = vehicle +y, so a vehicle lateral acceleration appears on box +x;
    # box y = vehicle -x (longitudinal, here 0)
    bg = _sense(_node("bogie", 1, orientation=(0, 0, 90)), m)
    np.testing.assert_allclose(bg.values[:, 0], 1.5, atol=1e-12)
    np.testing.assert_allclose(bg.values[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(bg.values[:, 2], G, atol=1e-12)
    # WS2-style box yaw 180: box y = vehicle -y
    ws = _sense(_node(orientation=(0, 0, 180)), m)
    np.testing.assert_allclose(ws.values[:, 1], -1.5, atol=1e-12)
    np.testing.assert_allclose(ws.values[:, 2], G, atol=1e-12)
    # a box on its side (roll 90): box y points up and reads +g; box z = vehicle -y reads -1.5
    side = _sense(_node(orientation=(90, 0, 0)), m)
    np.testing.assert_allclose(side.values[:, 1], G, atol=1e-12)
    np.testing.assert_allclose(side.values[:, 2], -1.5, atol=1e-12)


def test_yaw_rate_in_box_axes():
    n = _motion().t.size
    body = _body(n, r=np.full(n, 0.02))
    m = _motion(ws_body=body)
    s = _sense(_node(), m)
    np.testing.assert_allclose(s.values[:, 5], 0.02, atol=1e-12)
    # pitched 90 deg: box z = vehicle x, box x = vehicle -z, so a vehicle yaw rate shows on box -x
    p = _sense(_node(orientation=(0, 90, 0)), m)
    np.testing.assert_allclose(p.values[:, 3], -0.02, atol=1e-12)
    np.testing.assert_allclose(p.values[:, 5], 0.0, atol=1e-12)


def test_lever_arm_against_closed_form():
    """psi = A sin(wt): at offset (px, py) a_x = -py*r_dot - px*r^2, a_y = px*r_dot - py*r^2."""
    t = _motion().t
    amp, w = 0.004, 2 * math.pi * 3.0
    psi = amp * np.sin(w * t)
    r = amp * w * np.cos(w * t)
    r_dot = -amp * w * w * np.sin(w * t)
    body = _body(t.size, psi=psi, r=r, r_dot=r_dot)
    m = _motion(ws_body=body)
    px, py = 1.3, -0.8
    s = _sense(_node(position=(px, py, 0.0)), m)
    tr = s.t_sample - 1000.0
    rr = amp * w * np.cos(w * tr)
    rd = -amp * w * w * np.sin(w * tr)
    # interpolation from the 1 ms grid to the samples is linear: allow its small error
    tol = 1e-3 * amp * w * w * max(abs(px), abs(py))
    np.testing.assert_allclose(s.values[:, 1], px * rd - py * rr**2, atol=tol)
    np.testing.assert_allclose(s.values[:, 0], -py * rd - px * rr**2, atol=tol)
    np.testing.assert_allclose(s.values[:, 5], rr, atol=1e-3 * amp * w)


def test_pure_yaw_acceleration_lateral_term_is_x_rdot():
    n = _motion().t.size
    body = _body(n, r_dot=np.full(n, 0.5))  # r = 0: no centripetal part
    s = _sense(_node(position=(2.0, 0.0, 0.0)), _motion(ws_body=body))
    np.testing.assert_allclose(s.values[:, 1], 2.0 * 0.5, atol=1e-12)
    np.testing.assert_allclose(s.values[:, 0], 0.0, atol=1e-12)


def test_bandwidth_is_minus_3db_at_corner():
    """A sinusoid at the -3 dB corner of the Butterworth filter comes out at 1/sqrt(2) amplitude."""
    t = _motion().t
    fc = 20.0
    amp = 1.0
    body = _body(t.size, ay=amp * np.sin(2 * math.pi * fc * t))
    params = SensorParams(**{**IDEAL.__dict__, "accel_bandwidth": fc})
    s = _sense(_node(), _motion(ws_body=body), params=params)
    steady = s.values[s.t_sample - 1000.0 > 1.0, 1]
    peak = math.sqrt(2.0) * np.std(steady)
    # the bilinear transform warps frequency slightly at fc/fs = 0.02: well inside 2 %
    assert peak == pytest.approx(amp / math.sqrt(2.0), rel=0.02)


def test_noise_matches_datasheet_density():
    p = SensorParams(accel_bias=0.0, gyro_bias=0.0, accel_bias_walk=0.0, gyro_bias_walk=0.0, quantise=False)
    s = _sense(_node(), _motion(), params=p, seed=3)
    # BMI088-class: 175 ug/sqrt(Hz) over the 2nd-order noise bandwidth pi/(2 sqrt 2) * 80 Hz
    nd = 175e-6 * 9.81
    expect = nd * math.sqrt(math.pi / (2 * math.sqrt(2)) * 80.0)
    m = s.values.shape[0]
    sd = np.std(s.values[:, 0])
    # 4 sigma of a sample standard deviation, plus 1.5 % for the rounded density in the defaults
    assert sd == pytest.approx(expect, rel=4.0 / math.sqrt(2 * m) + 0.015)
    g_expect = math.radians(0.014) * math.sqrt(math.pi / (2 * math.sqrt(2)) * 64.0)
    assert np.std(s.values[:, 5]) == pytest.approx(g_expect, rel=4.0 / math.sqrt(2 * m) + 0.015)


def test_quantisation_and_saturation():
    n = _motion().t.size
    body = _body(n, ay=np.linspace(-100.0, 100.0, n))
    p = SensorParams(**{**IDEAL.__dict__, "quantise": True})
    s = _sense(_node(), _motion(ws_body=body), params=p)
    lim = 6 * G  # +-6 g range is inside the DBC's +-81.9 m/s^2
    assert np.max(np.abs(s.values[:, 1])) == pytest.approx(round(lim / 0.0025) * 0.0025, abs=1e-9)
    sat = np.abs(np.interp(s.t_sample - 1000.0, _motion().t, body.ay)) > lim
    assert np.array_equal(s.status & 1, sat.astype(np.uint8))
    codes = s.values[:, :3] / 0.0025
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)


def test_frame_times_latency_jitter_monotonic():
    p = SensorParams(latency=0.0005, jitter=0.0002)
    s = _sense(_node(), _motion(), params=p, seed=7)
    delay = s.t_frame - s.t_sample
    assert np.all(delay >= 0.0005 - 1e-6) and np.all(delay <= 0.0007 + 1e-6)
    assert np.all(np.diff(s.t_frame) > 0)
    assert np.all(s.t_frame_gyro > s.t_frame)
    # whole microseconds, so a candump log round-trips them exactly
    np.testing.assert_allclose(s.t_frame * 1e6, np.round(s.t_frame * 1e6), atol=1e-3)


def test_drop_fraction_is_binomial():
    frac = 0.05
    s = _sense(_node(), _motion(), seed=11, drop_fraction=frac)
    n = s.dropped_frames.size
    k = int(s.dropped_frames.sum())
    sd = math.sqrt(n * frac * (1 - frac))
    assert abs(k - n * frac) < 4 * sd
    assert np.array_equal(s.dropped, s.dropped_frames.any(axis=1))


def test_same_seed_same_stream_other_seed_differs():
    p = SensorParams()
    a = _sense(_node(), _motion(), params=p, seed=5)
    b = _sense(_node(), _motion(), params=p, seed=5)
    c = _sense(_node(), _motion(), params=p, seed=6)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.t_frame, b.t_frame)
    assert not np.array_equal(a.values, c.values)


def test_longitudinal_acceleration_from_speed_profile():
    """Speeding up at 0.8 m/s^2: a level box reads +0.8 on x; yawed 180 deg it reads -0.8."""
    m = _motion()
    m.speed = 20.0 + 0.8 * m.t
    m.x = 20.0 * m.t + 0.4 * m.t**2
    s = _sense(_node(), m)
    np.testing.assert_allclose(s.values[:, 0], 0.8, atol=1e-9)
    back = _sense(_node(orientation=(0, 0, 180)), m)
    np.testing.assert_allclose(back.values[:, 0], -0.8, atol=1e-9)
    np.testing.assert_allclose(back.values[:, 2], G, atol=1e-12)


def test_roll_tilts_gravity_onto_lateral_axis():
    """A body rolled by phi (left side up) puts +g sin(phi) on its y axis and g cos(phi) on z."""
    n = _motion().t.size
    phi = 0.02
    body = _body(n, phi=np.full(n, phi))
    s = _sense(_node("bogie", 1), _motion(bg_body=body))
    np.testing.assert_allclose(s.values[:, 1], G * math.sin(phi), atol=1e-12)
    np.testing.assert_allclose(s.values[:, 2], G * math.cos(phi), atol=1e-12)
