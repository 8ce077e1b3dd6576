"""Shared simulator runs for the estimator tests (simulated once per session, kept short)."""

from __future__ import annotations

import pytest

from edge.config import load_config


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
