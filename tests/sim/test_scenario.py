"""Scenario files: strict validation (errors name key and file), the adhesion profile, shipped files."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from edge.errors import ConfigError
from edge.paths import SCENARIO_DIR
from edge.sim.scenario import DEFAULT_START_TIME, AdhesionProfile, MuPatch, MuStep, load_scenario

GOOD = {
    "name": "t",
    "duration": 5.0,
    "speed": 55.556,
    "adhesion": {"base": 0.56},
    "track": {"irregularity": "erri_low"},
}


def _write(tmp_path, data, name="scn.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _merge(**changes):
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in GOOD.items()}
    for k, v in changes.items():
        if v is None:
            out.pop(k, None)
        else:
            out[k] = v
    return out


def _fails(tmp_path, data, key):
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    assert exc.value.file == str(path)
    assert exc.value.key == key
    assert str(path) in str(exc.value) and key in str(exc.value)
    return exc.value


def test_good_scenario_defaults(tmp_path):
    scn = load_scenario(_write(tmp_path, GOOD))
    assert scn.start_time == DEFAULT_START_TIME == 1792051200.0
    assert scn.seed == 0 and scn.output.sample_rate == 200.0 and scn.output.format == "log"
    assert scn.distance_covered() == pytest.approx(5.0 * 55.556)
    assert scn.sensor.accel_noise_density == pytest.approx(175e-6 * 9.81, rel=0.02)


def test_unknown_key(tmp_path):
    err = _fails(tmp_path, _merge(spead=50.0), "spead")
    assert "unknown key" in str(err)
    _fails(tmp_path, _merge(adhesion={"base": 0.5, "patch": []}), "adhesion.patch")
    _fails(tmp_path, _merge(sensor={"accel_noise": 1.0}), "sensor.accel_noise")


def test_negative_speed(tmp_path):
    _fails(tmp_path, _merge(speed=-1.0), "speed")
    _fails(tmp_path, _merge(speed=None, speed_profile=[[0, 10], [5, -2]]), "speed_profile[1]")


def test_speed_or_profile_exactly_one(tmp_path):
    _fails(tmp_path, _merge(speed=None), "speed")
    _fails(tmp_path, _merge(speed_profile=[[0, 10]]), "speed")
    scn = load_scenario(_write(tmp_path, _merge(speed=None, speed_profile=[[0, 10.0], [10, 30.0]])))
    assert scn.speed_at(5.0) == pytest.approx(20.0)
    assert scn.distance_covered() == pytest.approx(5.0 * 10 + 0.5 * 5.0 * 10.0, rel=1e-6)


@pytest.mark.parametrize("mu", [0.0, -0.1, 1.2])
def test_mu_outside_open_closed_unit_interval(tmp_path, mu):
    _fails(tmp_path, _merge(adhesion={"base": mu}), "adhesion.base")
    _fails(tmp_path, _merge(adhesion={"base": 0.5, "steps": [{"at": 10, "mu": mu}]}), "adhesion.steps[0].mu")
    _fails(
        tmp_path,
        _merge(adhesion={"base": 0.5, "patches": [{"start": 10, "length": 5, "mu": mu}]}),
        "adhesion.patches[0].mu",
    )


def test_mu_of_one_is_allowed(tmp_path):
    assert load_scenario(_write(tmp_path, _merge(adhesion={"base": 1.0}))).adhesion.base == 1.0


def test_missing_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found") as exc:
        load_scenario(tmp_path / "nope.yaml")
    assert exc.value.file == str(tmp_path / "nope.yaml")
    err = _fails(tmp_path, _merge(config="no-such-config.yaml"), "config")
    assert "no-such-config.yaml" in str(err)


def test_bad_values_elsewhere(tmp_path):
    _fails(tmp_path, _merge(track={"irregularity": "erri_medium"}), "track.irregularity")
    _fails(tmp_path, _merge(output={"sample_rate": 50}), "output.sample_rate")
    _fails(tmp_path, _merge(gnss={"outages": [{"start": 5, "end": 2}]}), "gnss.outages[0].end")
    _fails(tmp_path, _merge(duration=0), "duration")
    _fails(
        tmp_path,
        _merge(vehicle_overrides={"wheelset": {"conicty": 0.2}}),
        "vehicle_overrides.wheelset.conicty",
    )
    _fails(
        tmp_path,
        _merge(vehicle_overrides={"wheelset": {"conicity": -0.2}}),
        "vehicle_overrides.wheelset.conicity",
    )


def test_vehicle_overrides_deep_merge(tmp_path):
    from edge.config import load_config

    scn = load_scenario(_write(tmp_path, _merge(vehicle_overrides={"wheelset": {"conicity": 0.2}})))
    cfg = load_config()
    v = scn.vehicle(cfg)
    assert v.wheelset.conicity == 0.2
    assert v.wheelset.rolling_radius == cfg.vehicle.wheelset.rolling_radius
    assert v.primary == cfg.vehicle.primary


def test_adhesion_profile_closed_form():
    prof = AdhesionProfile(
        base=0.56,
        steps=[MuStep(at=1000.0, mu=0.072), MuStep(at=500.0, mu=0.3)],
        patches=[MuPatch(start=200.0, length=50.0, mu=0.04), MuPatch(start=1100.0, length=10.0, mu=0.038)],
    )
    x = np.array([0.0, 199.9, 200.0, 249.9, 250.0, 499.9, 500.0, 999.9, 1000.0, 1105.0, 1110.0])
    expect = [0.56, 0.56, 0.04, 0.04, 0.56, 0.56, 0.3, 0.3, 0.072, 0.038, 0.072]
    np.testing.assert_array_equal(prof.mu_at(x), expect)


def test_overrides_and_bare_names():
    scn = load_scenario("demo", {"adhesion": {"base": 0.3}, "seed": 9})
    assert scn.name == "demo" and scn.adhesion.base == 0.3 and scn.seed == 9
    assert len(scn.adhesion.patches) == 2  # the deep merge kept the file's patches


def test_shipped_scenarios_load():
    names = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
    for required in (
        "step5mm-dry",
        "step5mm-low",
        "irregular-dry",
        "irregular-low",
        "irregular-verylow",
        "step-dry-to-low",
        "step-dry-to-verylow",
        "leaf-patches",
        "demo",
    ):
        assert required in names
    mus = {}
    for name in names:
        scn = load_scenario(SCENARIO_DIR / f"{name}.yaml")
        mus[name] = scn.adhesion.base
        assert scn.duration > 0
    # the paper's adhesion levels
    assert (mus["irregular-dry"], mus["irregular-low"], mus["irregular-verylow"]) == (0.56, 0.072, 0.038)
    step = load_scenario(SCENARIO_DIR / "step5mm-low.yaml")
    assert step.track.irregularity == "none" and step.track.lateral_step.size == 0.005
    assert step.speed * 3.6 == pytest.approx(200.0, abs=0.01)
    leaf = load_scenario(SCENARIO_DIR / "leaf-patches.yaml")
    assert len(leaf.adhesion.patches) == 3
    # sites of 400-800 m, all longer than the shortest patch found on every simulated seed at 200 km/h (300 m)
    assert all(400 <= p.length <= 800 and 0.04 <= p.mu <= 0.07 for p in leaf.adhesion.patches)
