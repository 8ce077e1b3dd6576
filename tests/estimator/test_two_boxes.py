"""Two boxes per wheelset: node map, DBC frames, bus load, fusion in the conditioning, the estimator."""

from __future__ import annotations

import dataclasses
import math

import cantools
import numpy as np
import pytest

from edge.config import load_config
from edge.decode.integrity import frame_crc
from edge.errors import ConfigError
from edge.estimate.conditioning import Conditioner, yaw_noise_crossover
from edge.estimate.vehicle import VehicleEstimator, block_from_streams
from edge.paths import CONFIG_DIR, DBC_DIR
from edge.records import Quality
from edge.sim.busload import bus_load, config_bus_load, config_messages, frame_bits

TWO_BOXES = CONFIG_DIR / "two-boxes.yaml"


@pytest.fixture(scope="module")
def cfg2():
    return load_config(TWO_BOXES)


# ---------------------------------------------------------------------------------------- config


def test_two_box_node_map_pairs_left_and_right(cfg2):
    pairs = cfg2.axlebox_pairs()
    assert sorted(pairs) == [1, 2, 3, 4]
    for ws, (left, right) in pairs.items():
        assert (left.name, right.name) == (f"WS{ws}", f"WS{ws}R")
        assert left.position[1] > 0 > right.position[1]
    # the default stays one box per wheelset
    assert all(right is None for _, right in load_config().axlebox_pairs().values())


def test_a_third_box_on_a_wheelset_is_a_config_error_naming_key_and_file(tmp_path):
    text = TWO_BOXES.read_text().replace(
        "\nconditioning:",
        "\n  WS1X:\n    role: wheelset\n    index: 1\n    position: [0.0, 0.5, 0.0]\n"
        "    signals: {ay: {message: WS1R_Sample, signal: AccelY}}\n\nconditioning:",
    )
    path = tmp_path / "three.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.key == "nodes.WS1X.index"
    assert str(path) in str(err.value) and "at most two" in str(err.value)


def test_two_boxes_on_one_side_are_a_config_error(tmp_path):
    text = TWO_BOXES.read_text()
    head, tail = text.split("  WS2R:", 1)
    tail_of = "\n    orientation_deg: [0.0, 0.0, 0.0]\n    status_message: WS1R"
    head = head.replace("    position: [0.0, -1.0, 0.0]" + tail_of, "    position: [0.0, 0.8, 0.0]" + tail_of)
    path = tmp_path / "oneside.yaml"
    path.write_text(head + "  WS2R:" + tail)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.key == "nodes.WS1R.position"
    assert str(path) in str(err.value) and "opposite axleboxes" in str(err.value)


# ------------------------------------------------------------------------------------- bus load


def test_frame_bits_are_the_published_worst_case():
    # Davis et al. 2007: standard frames 55 + 10 n bits nominally, exactly 8n + 47 + floor((34 + 8n - 1)/4)
    assert frame_bits(8) == 135
    assert frame_bits(0) == 55
    assert frame_bits(8, extended=True) == 160
    with pytest.raises(ValueError):
        frame_bits(9)


def test_bus_load_of_one_and_two_boxes_per_wheelset(cfg2):
    one = config_bus_load(load_config())
    # 6 boxes x 2 sample frames x 200 Hz, 6 heartbeats at 1 Hz, 2 GNSS frames at 10 Hz
    assert one.frames_per_s == pytest.approx(6 * 2 * 200 + 6 + 2 * 10)
    assert one.load(1_000_000) == pytest.approx(2426 * 135 / 1e6)
    two = config_bus_load(cfg2)
    # + 4 right-hand boxes x 1 sample frame x 200 Hz + 4 heartbeats
    assert two.frames_per_s == pytest.approx(2426 + 4 * 200 + 4)
    assert two.load(1_000_000) == pytest.approx(3230 * 135 / 1e6)
    assert two.load(500_000) == pytest.approx(2 * 3230 * 135 / 1e6)
    assert "WS3R_Sample" in config_messages(cfg2) and "WS3R_Sample" not in config_messages(load_config())
    db = cantools.database.load_file(str(DBC_DIR / "adhesion_sensors.dbc"))
    with pytest.raises(ConfigError):
        bus_load(db, ["NO_SUCH_MESSAGE"])


# ------------------------------------------------------------------------------ DBC and frames


def test_right_hand_box_frames_decode_with_cantools_and_carry_crc_and_counter(cfg2):
    from edge.sim.frames import FrameEncoder
    from edge.sim.sensors import SensorStream

    node = cfg2.node("WS2R")
    m = 20
    values = np.zeros((m, 6))
    values[:, 0] = np.linspace(-1.0, 1.0, m)  # ax
    values[:, 1] = 0.25  # ay
    values[:, 5] = np.linspace(0.0, 0.1, m)  # gz
    stream = SensorStream(node="WS2R", t_sample=np.arange(m) * 0.005, t_frame=np.arange(m) * 0.005 + 5e-4,
                          values=values, dropped=np.zeros(m, dtype=bool))
    batch = FrameEncoder(cfg2).sensor_frames(stream, node)
    db = cantools.database.load_file(str(DBC_DIR / "adhesion_sensors.dbc"))
    msg = db.get_message_by_name("WS2R_Sample")
    assert len(batch) == m and set(batch.frame_id.tolist()) == {msg.frame_id}  # one frame per sample
    for k in range(m):
        payload = bytes(batch.payload[k])
        d = db.decode_message(msg.frame_id, payload)
        assert d["AccelX"] == pytest.approx(values[k, 0], abs=0.00125)
        assert d["AccelY"] == pytest.approx(0.25, abs=0.00125)
        assert d["GyroZ"] == pytest.approx(values[k, 5], abs=2.5e-5)
        assert d["Counter"] == k % 16
        assert d["CRC"] == frame_crc(msg.frame_id, payload[:7])


def test_two_box_run_goes_through_the_pipeline(cfg2, tmp_path):
    from edge.pipeline import replay
    from edge.sim.run import simulate, write_log
    from edge.sim.scenario import load_scenario

    res = simulate(load_scenario("irregular-low", overrides={"duration": 6.0}), cfg2)
    assert {"WS1R", "WS4R"} <= set(res.sensors)
    log_path = tmp_path / "two.log"
    write_log(res.frames, log_path)
    rr = replay(log_path, cfg2, batch=True)
    assert rr.estimates, "no estimates from a two-box run"
    assert {e.wheelset for e in rr.estimates} == {1, 2, 3, 4}
    late = [e for e in rr.estimates if e.t > res.scenario.start_time + 3.0]
    assert late and all(not (e.quality & int(Quality.MISSING)) for e in late)
    assert all(np.isfinite(e.lateral_force) for e in late)


# ---------------------------------------------------------------------------------- conditioning


def _pair_data(t, yaw=(), sway=(), *, noise=None, rng=None, a_x0=0.0):
    """Box readings (box axes = vehicle axes) of a wheelset in pure yaw and sway, from the exact
    derivatives of psi = sum A sin(2 pi f t + p) (``yaw``) and y = sum A sin(2 pi f t) (``sway``)."""
    r = np.zeros_like(t)
    r_dot = np.zeros_like(t)
    ay = np.zeros_like(t)
    for a, f, p in yaw:
        w = 2 * np.pi * f
        r += a * w * np.cos(w * t + p)
        r_dot -= a * w * w * np.sin(w * t + p)
    for a, f in sway:
        w = 2 * np.pi * f
        ay -= a * w * w * np.sin(w * t)
    out = {}
    for name, y in (("WS1", 1.0), ("WS1R", -1.0)):
        x = np.zeros((t.shape[0], 6))
        x[:, 0] = a_x0 - r_dot * y
        x[:, 1] = ay - y * r**2
        x[:, 2] = 9.81
        x[:, 5] = r
        if noise is not None:
            x[:, 5] += noise * rng.standard_normal(t.shape[0])
        out[name] = x
    return out, r, ay


def _conditioner(cfg, crossover):
    c = dataclasses.replace(cfg.conditioning, pair_yaw_crossover_hz=crossover, yaw_from_accel_hz=None)
    cfg = dataclasses.replace(cfg, conditioning=c)
    ws1 = dataclasses.replace(cfg.node("WS1"), orientation_deg=(0.0, 0.0, 0.0))
    ws1r = dataclasses.replace(cfg.node("WS1R"), orientation_deg=(0.0, 0.0, 0.0))
    return Conditioner(cfg, 200.0, [ws1], partners={"WS1": ws1r})


def test_fused_yaw_rate_is_exact_for_exact_boxes_and_ignores_common_mode_a_x(cfg2):
    fs = 200.0
    t = np.arange(0, 20.0, 1 / fs)
    data, r, ay = _pair_data(t, yaw=((1e-3, 4.0, 0.0), (5e-4, 11.0, 0.3)), sway=((2e-3, 3.0),), a_x0=0.8)
    raw = _conditioner(cfg2, 0.1).vehicle_axes(data)  # a_x0 0.8 m/s^2: braking, the same on both boxes
    sl = slice(int(5 * fs), None)
    # the complementary pair L + H = 1: the blended rate is the rate, but for the bilinear integrator's
    # warping of the accelerometer branch, tan(pi f/fs)/(pi f/fs) - 1 = 1.0 % at 11 Hz
    err = np.std(raw[sl, 1] - r[sl]) / np.std(r[sl])
    assert err < 0.012
    still, _, _ = _pair_data(t, yaw=((1e-3, 4.0, 0.0), (5e-4, 11.0, 0.3)), sway=((2e-3, 3.0),))
    assert np.max(np.abs(raw[:, 1] - _conditioner(cfg2, 0.1).vehicle_axes(still)[:, 1])) < 1e-12
    # the mirrored offsets cancel -y r^2: the fused lateral acceleration is the centre's
    assert np.max(np.abs(raw[sl, 0] - ay[sl])) < 1e-12


def test_averaging_two_gyros_halves_the_noise_power(cfg2):
    fs = 200.0
    n = 40_000
    t = np.arange(n) / fs
    rng = np.random.default_rng(7)
    data, _, _ = _pair_data(t, noise=2.4e-4 * math.sqrt(100.0), rng=rng)
    single = data["WS1"][:, 5]
    fused = _conditioner(cfg2, None).vehicle_axes(data)[:, 1]
    ratio = np.var(fused) / np.var(single)
    assert 0.47 < ratio < 0.53


def test_noise_crossover_of_white_spectra_is_the_closed_form():
    rng = np.random.default_rng(3)
    from scipy.signal import welch

    fs, n = 200.0, 200_000
    n_g, n_y = 2.4e-4 / math.sqrt(2), 1.7e-3 * math.sqrt(2) / 2.0  # pair densities (rate, yaw acceleration)
    gyro = rng.standard_normal(n) * n_g * math.sqrt(fs / 2)
    yaw_acc = rng.standard_normal(n) * n_y * math.sqrt(fs / 2)
    f, pg = welch(gyro, fs, nperseg=4096)
    _, pa = welch(yaw_acc, fs, nperseg=4096)
    expected = n_y / (2 * math.pi * n_g)  # (2 pi f n_g)^2 = n_y^2
    assert expected == pytest.approx(1.13, abs=0.01)
    got = yaw_noise_crossover(f, pg, pa)
    assert got == pytest.approx(expected, rel=0.1)
    flat = np.full_like(f, 1.0)
    assert yaw_noise_crossover(f, flat * 0, flat) is None  # a noise-free gyro: never


# ------------------------------------------------------------------------------------- estimator


def test_one_box_estimator_ignores_the_right_hand_boxes(cfg2, sim_two_box):
    cfg1 = load_config()
    res = sim_two_box
    one = {k: v for k, v in res.sensors.items() if not k.endswith("R")}
    a = VehicleEstimator(cfg1, keep_series=True)
    a.process(block_from_streams(cfg1, one, speed=res.scenario.speed))
    b = VehicleEstimator(cfg1, keep_series=True)
    b.process(block_from_streams(cfg1, res.sensors, speed=res.scenario.speed))
    for ws in a.wheelsets:
        assert np.array_equal(a.series[ws]["yaw_moment"], b.series[ws]["yaw_moment"])
    assert not a.partners and all(m.H.shape[0] == 4 for m in a.models.values())
    two = VehicleEstimator(cfg2)
    assert two.partners == {ws: f"WS{ws}R" for ws in (1, 2, 3, 4)}
    assert all(m.H.shape[0] == 5 for m in two.models.values())  # the yaw acceleration measured


def test_a_missing_right_hand_sample_is_a_missing_wheelset_sample(cfg2, sim_two_box):
    res = sim_two_box
    blk = block_from_streams(cfg2, res.sensors, speed=res.scenario.speed)
    k = 1200
    blk.data["WS3R"][k] = np.nan
    est = VehicleEstimator(cfg2, keep_series=True)
    est.process(blk)
    q = est.series[3]["quality"]
    assert q[k] & int(Quality.MISSING)
    assert not est.series[1]["quality"][k] & int(Quality.MISSING)
    assert q[k + 1] & int(Quality.RESET)


def test_noise_free_two_boxes_track_the_simulator_moment(cfg2, sim_two_box_clean):
    """With exact boxes the moment in the band 2-15 Hz against the simulator's truth: two boxes (yaw from the
    accelerometers on wheelset and bogie, yaw acceleration measured) at least as close as one box."""
    from edge.bench.estimator import _tracking

    res = sim_two_box_clean
    figs = {}
    for label, cfg in (("one", load_config()), ("two", cfg2)):
        streams = {k: v for k, v in res.sensors.items() if k in {n.name for n in cfg.nodes}}
        est = VehicleEstimator(cfg, keep_series=True)
        est.process(block_from_streams(cfg, streams, speed=res.scenario.speed))
        figs[label] = [_tracking(cfg, est.series, res, ws, "yaw_moment", skip=4.0) for ws in est.wheelsets]
    for c, e, _ in figs["two"]:
        assert c >= 0.99 and e <= 0.13
    assert max(e for _, e, _ in figs["two"]) < max(e for _, e, _ in figs["one"])


@pytest.mark.parametrize(
    ("key", "value"),
    [("conditioning.pair_yaw_crossover_hz", "-1.0"), ("estimator.tuning.yaw_acceleration_noise", "0.0")],
)
def test_new_keys_are_validated_with_key_and_file(tmp_path, key, value):
    section, *rest = key.split(".")
    body = value
    for part in reversed(rest):
        body = f"{{{part}: {body}}}"
    path = tmp_path / "bad.yaml"
    path.write_text(f"{section}: {body}\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.key == key and str(path) in str(err.value)
    assert load_config(None, [f"{key}=null"])  # null: off
