"""Shared simulator runs for the estimator tests (simulated once per session, kept short)."""

from __future__ import annotations

import pytest

from edge.config import load_config
from edge.paths import DEFAULT_CONFIG


def _simulate(name: str, duration: float):
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    return simulate(load_scenario(name, overrides={"duration": duration}), frames=False)


@pytest.fixture(scope="session")
def est_cfg():
    return load_config()


@pytest.fixture(scope="session")
def sim_dry():
    return _simulate("irregular-dry", 20.0)


@pytest.fixture(scope="session")
def sim_verylow():
    return _simulate("irregular-verylow", 20.0)


@pytest.fixture(scope="session")
def sim_step_dry():
    return _simulate("step5mm-dry", 10.0)


@pytest.fixture(scope="session")
def sim_two_box():
    """Two boxes per wheelset (config/two-boxes.yaml), mu 0.072, 10 s."""
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    return simulate(load_scenario("irregular-low", overrides={"duration": 10.0}),
                    load_config(DEFAULT_CONFIG.parent / "two-boxes.yaml"), frames=False)


@pytest.fixture(scope="session")
def sim_two_box_clean():
    """As ``sim_two_box`` with exact boxes (no noise, offsets or bias walks), 12 s."""
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    zero = {k: 0.0 for k in ("accel_noise_density", "gyro_noise_density", "accel_bias", "gyro_bias",
                             "accel_bias_walk", "gyro_bias_walk")}
    sc = load_scenario("irregular-low", overrides={"duration": 12.0, "sensor": zero})
    return simulate(sc, load_config(DEFAULT_CONFIG.parent / "two-boxes.yaml"), frames=False)
