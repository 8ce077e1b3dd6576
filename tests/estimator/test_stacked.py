"""The stacked estimator path (all wheelsets at once) against the per-wheelset reference path.

``VehicleEstimator(stacked=False)`` runs conditioning assembly, Kalman filter, assessment and pooling
wheelset by wheelset with one filter and assessor object each (the implementation the stacked path
replaced). Both must give the same bits for every field, in any split of the ticks, through the guards
(a NaN gap, a MISSING run, a block reset, divergences, a missing box) and for every method, window,
pooling and gain the configuration offers.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edge.estimate.vehicle import SERIES_KEYS, VehicleEstimator, block_from_streams
from edge.records import AlignedBlock, Quality

FIELDS = (
    "t", "wheelset", "lateral_force", "yaw_moment", "lateral_force_rms", "yaw_moment_rms", "measure", "mu",
    "confidence", "quality", "speed",
)


def _split(block: AlignedBlock, cuts: list[int]) -> list[AlignedBlock]:
    return [
        AlignedBlock(
            t=block.t[a:b],
            data={k: v[a:b] for k, v in block.data.items()},
            quality={k: v[a:b] for k, v in block.quality.items()},
            speed=block.speed[a:b],
            reset=block.reset[a:b],
        )
        for a, b in zip(cuts[:-1], cuts[1:], strict=True)
    ]


def _faulty(cfg, res, seconds: float = 9.0) -> AlignedBlock:
    """The first ``seconds`` of a run with a NaN gap on WS2, a MISSING run on BG2 and a block reset."""
    full = block_from_streams(cfg, res.sensors, speed=res.scenario.speed)
    blk = _split(full, [0, int(seconds / cfg.align.step)])[0]
    blk.data = {k: v.copy() for k, v in blk.data.items()}
    blk.quality = {k: v.copy() for k, v in blk.quality.items()}
    n = len(blk)
    if "WS2" in blk.data:
        blk.data["WS2"][int(0.4 * n) : int(0.4 * n) + 30] = np.nan
    if "BG2" in blk.quality:
        blk.quality["BG2"][int(0.6 * n) : int(0.6 * n) + 80] |= int(Quality.MISSING)
    blk.reset = np.zeros(n, dtype=bool)
    blk.reset[int(0.8 * n)] = True
    return blk


def _cuts(n: int, seed: int) -> list[int]:
    """Short uneven blocks (1-40 ticks, as the live path hands over) with a few long ones."""
    rng = np.random.default_rng(seed)
    cuts, k = [0], 0
    while k < n:
        k = min(n, k + int(rng.choice([1, 3, 10, 10, 10, 17, 40, 400])))
        cuts.append(k)
    return cuts


def _run(cfg, blk, cuts, stacked: bool):
    est = VehicleEstimator(cfg, keep_series=True, stacked=stacked)
    out = [e for part in _split(blk, cuts) for e in est.process(part)]
    return est, out


def _assert_same(cfg, blk, cuts):
    ref_est, ref = _run(cfg, blk, cuts, stacked=False)
    est, new = _run(cfg, blk, cuts, stacked=True)
    assert len(new) == len(ref) > 0
    for f in FIELDS:
        a = np.array([float(getattr(e, f)) for e in ref])
        b = np.array([float(getattr(e, f)) for e in new])
        assert np.array_equal(a, b, equal_nan=True), f
    assert [e.adhesion_class for e in new] == [e.adhesion_class for e in ref]
    assert est.divergences == ref_est.divergences
    for ws in est.wheelsets:
        for k in SERIES_KEYS:
            assert np.array_equal(est.series[ws][k], ref_est.series[ws][k], equal_nan=True), (ws, k)
    return new


def _with(cfg, **assessment):
    return dataclasses.replace(cfg, assessment=dataclasses.replace(cfg.assessment, **assessment))


def test_stacked_equals_per_wheelset_through_the_guards(est_cfg, sim_dry):
    # a divergence limit the filters cross now and then: the per-wheelset divergence path is exercised
    limit = dataclasses.replace(est_cfg.estimator, divergence_limit=2500.0)
    cfg = dataclasses.replace(est_cfg, estimator=limit)
    blk = _faulty(cfg, sim_dry, seconds=5.0)
    out = _assert_same(cfg, blk, _cuts(len(blk), 1))
    q = np.array([e.quality for e in out])
    for bit in (Quality.MISSING, Quality.RESET, Quality.DIVERGED, Quality.WARMUP):
        assert np.any(q & int(bit)), bit


@pytest.mark.parametrize(
    "change",
    [
        {"method": "paper"},
        {"window_kind": "boxcar"},
        {"window_kind": "boxcar", "fast_window": None},
        {"combine": "own"},
        {"combine": "bogie"},
        {"combine": "trailing"},
        {"min_creepage_rms": None},
    ],
    ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()),
)
def test_stacked_equals_per_wheelset_for_each_assessment_setting(est_cfg, sim_dry, change):
    cfg = _with(est_cfg, **change)
    blk = _faulty(cfg, sim_dry, seconds=7.0)
    _assert_same(cfg, blk, _cuts(len(blk), 2))


def test_stacked_equals_per_wheelset_with_a_missing_box(est_cfg, sim_dry):
    blk = _faulty(est_cfg, sim_dry, seconds=5.0)
    del blk.data["BG2"]
    del blk.quality["BG2"]
    _assert_same(est_cfg, blk, _cuts(len(blk), 3))


def test_stacked_equals_per_wheelset_with_the_time_varying_gain(est_cfg, sim_dry):
    cfg = dataclasses.replace(est_cfg, estimator=dataclasses.replace(est_cfg.estimator, gain="time_varying"))
    blk = _faulty(cfg, sim_dry, seconds=3.0)
    _assert_same(cfg, blk, _cuts(len(blk), 4))


def test_stacked_equals_per_wheelset_with_two_boxes(sim_two_box):
    from edge.config import load_config
    from edge.paths import DEFAULT_CONFIG

    cfg = load_config(DEFAULT_CONFIG.parent / "two-boxes.yaml")
    blk = _faulty(cfg, sim_two_box, seconds=6.0)
    _assert_same(cfg, blk, _cuts(len(blk), 5))
