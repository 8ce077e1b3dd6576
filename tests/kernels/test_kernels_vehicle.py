"""The vehicle estimator's pooling kernel (edge/kernels/src/vehicle.c) against its numpy reference, and
the stacked path's glue (assessment at the output ticks only) against the per-wheelset reference.

``VehicleEstimator(compiled=True)`` writes and reads the pooling history with the C kernels,
``compiled=False`` with numpy; both keep the history in the same array, so they can alternate between
calls. Compared over many successive calls (state carried) on simulated runs through the guards (a NaN
gap, a MISSING run, block resets, divergences), on random moments (NaN, bad ticks, resets) and across
the history's growth and moves (one long block, many short ones)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from edge.config import load_config
from edge.estimate.vehicle import SERIES_KEYS, VehicleEstimator, block_from_streams
from edge.records import AlignedBlock, Quality

FLOATS = ("t", "lateral_force", "yaw_moment", "lateral_force_rms", "yaw_moment_rms", "measure", "mu",
          "confidence", "speed")  # fmt: skip
EXACT = ("wheelset", "quality")
BITS = [0, int(Quality.RESET), int(Quality.MISSING)]


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def sim_run():
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    return simulate(load_scenario("irregular-low", overrides={"duration": 8.0}), frames=False)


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


def _faulty(cfg, res) -> AlignedBlock:
    """The run with a NaN gap on WS4, a MISSING run on BG1, two block resets and a slow stretch (the
    pooled reads reach far back)."""
    blk = block_from_streams(cfg, res.sensors, speed=res.scenario.speed)
    blk.data = {k: v.copy() for k, v in blk.data.items()}
    blk.quality = {k: v.copy() for k, v in blk.quality.items()}
    n = len(blk)
    blk.data["WS4"][int(0.3 * n) : int(0.3 * n) + 25] = np.nan
    blk.quality["BG1"][int(0.5 * n) : int(0.5 * n) + 60] |= int(Quality.MISSING)
    blk.reset = np.zeros(n, dtype=bool)
    blk.reset[[int(0.45 * n), int(0.8 * n)]] = True
    blk.speed = blk.speed.copy()
    blk.speed[int(0.6 * n) : int(0.7 * n)] = 9.0
    return blk


def _cuts(n: int, seed: int, sizes=(1, 3, 10, 10, 10, 17, 40, 400)) -> list[int]:
    rng = np.random.default_rng(seed)
    cuts, k = [0], 0
    while k < n:
        k = min(n, k + int(rng.choice(sizes)))
        cuts.append(k)
    return cuts


def _table(out) -> dict[str, np.ndarray]:
    t = {f: np.array([float(getattr(e, f)) for e in out]) for f in FLOATS + EXACT}
    t["class"] = np.array([e.adhesion_class.value for e in out])
    return t


def _close(a: np.ndarray, b: np.ndarray, rtol: float = 1e-12) -> bool:
    """As edge/bench/_identity.py compares: relative to the larger magnitude, floored at 1e-3 of the
    column's scale; NaN only against NaN."""
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return False
    ok = ~np.isnan(a)
    if not ok.any():
        return True
    scale = np.maximum(np.maximum(np.abs(a[ok]), np.abs(b[ok])), 1e-3 * np.max(np.abs(a[ok])))
    return bool(np.all(np.abs(a[ok] - b[ok]) <= rtol * scale))


def _same(ref, new, rtol: float = 1e-12) -> None:
    a, b = _table(ref), _table(new)
    assert len(ref) == len(new) > 0
    for f in FLOATS:
        assert _close(a[f], b[f], rtol), f
    for f in (*EXACT, "class"):
        assert np.array_equal(a[f], b[f]), f


def _run(cfg, blocks, **kw):
    est = VehicleEstimator(cfg, **kw)
    return est, [e for b in blocks for e in est.process(b)]


@pytest.mark.parametrize("keep_series", [False, True])
def test_pooling_kernel_matches_numpy_over_successive_calls(cfg, sim_run, compiled, keep_series):
    limit = dataclasses.replace(cfg.estimator, divergence_limit=2500.0)  # divergences now and then
    c = dataclasses.replace(cfg, estimator=limit)
    blk = _split(_faulty(c, sim_run), [0, 1000])[0]
    blocks = _split(blk, _cuts(len(blk), 7))
    ref_est, ref = _run(c, blocks, keep_series=keep_series, compiled=False)
    est, new = _run(c, blocks, keep_series=keep_series, compiled=True)
    _same(ref, new)
    assert est.divergences == ref_est.divergences and sum(est.divergences.values()) > 0
    q = np.array([e.quality for e in new])
    for bit in (Quality.MISSING, Quality.RESET, Quality.WARMUP, Quality.DIVERGED):
        assert np.any(q & int(bit)), bit
    assert np.array_equal(est._pbuf[:, : est._pend], ref_est._pbuf[:, : ref_est._pend])
    if keep_series:
        for ws in est.wheelsets:
            for k in SERIES_KEYS:
                assert _close(est.series[ws][k], ref_est.series[ws][k]), (ws, k)


def test_kernel_and_numpy_alternate_between_calls(cfg, sim_run, compiled):
    blk = _faulty(cfg, sim_run)
    blocks = _split(blk, _cuts(len(blk), 8))
    _, ref = _run(cfg, blocks, compiled=False)
    est = VehicleEstimator(cfg, compiled=True)
    new = []
    for j, b in enumerate(blocks):
        est._compiled = j % 3 != 0  # the state is the estimator's arrays: either path carries on
        new += est.process(b)
    _same(ref, new)


def test_history_growth_and_moves(cfg, sim_run, compiled):
    # one long block (the history grows past POOL_ROWS), then 1-tick blocks (it moves to the front);
    # the step-by-step compiled calls (the fused call takes a long block in FUSED_MAX-tick pieces)
    blk = _faulty(cfg, sim_run)
    n = len(blk)
    cuts = [0, 1200, *range(1201, n), n]
    blocks = _split(blk, cuts)
    ref_est, ref = _run(cfg, blocks, compiled=False)
    est, new = _run(cfg, blocks, compiled=True, fused=False)
    assert est._pbuf.shape[1] > est._pool_keep + VehicleEstimator.POOL_ROWS  # grown by the long block
    _same(ref, new)


@pytest.mark.parametrize("keep_series", [False, True])
@pytest.mark.parametrize("combine", ["vehicle_trailing", "bogie", "trailing", "own"])
def test_stacked_glue_equals_the_per_wheelset_reference(cfg, sim_run, combine, keep_series):
    # without keep_series the stacked path assesses the output ticks only: the same estimates
    c = dataclasses.replace(cfg, assessment=dataclasses.replace(cfg.assessment, combine=combine))
    blk = _split(_faulty(c, sim_run), [0, 1000])[0]
    blocks = _split(blk, _cuts(len(blk), 9, sizes=(1, 10, 10, 10, 23, 40)))
    _, ref = _run(c, blocks, keep_series=keep_series, stacked=False)
    _, new = _run(c, blocks, keep_series=keep_series, compiled=False)
    _same(ref, new, rtol=0.0)


def test_zero_length_and_missing_box(cfg, sim_run, compiled):
    blk = _faulty(cfg, sim_run)
    del blk.data["BG2"]
    del blk.quality["BG2"]
    cuts = _cuts(len(blk), 10)
    blocks = []
    for b in _split(blk, cuts):
        blocks += [b, _split(b, [0, 0])[0]]  # an empty block after each
    ref_est, ref = _run(cfg, blocks, compiled=False)
    est, new = _run(cfg, blocks, compiled=True)
    _same(ref, new)


def test_pool_kernels_on_random_moments(cfg, compiled):
    """_pool_write / _pool_read alone, both paths from the same history, on random moments with NaN,
    bad ticks, RESET bits and block resets, at every tick and at a few."""
    rng = np.random.default_rng(3)
    ests = [VehicleEstimator(cfg, compiled=flag) for flag in (False, True)]
    w, c = len(ests[0].wheelsets), 14
    for call in range(60):
        n = int(rng.choice([1, 5, 10, 37]))
        mm = rng.normal(size=(w, n, c))
        mm[rng.random((w, n, c)) < 0.02] = np.nan
        parts = {
            "mm": mm,
            "bad": rng.random((w, n)) < 0.1,
            "count": rng.integers(0, 1000, size=(w, n)).astype(float),
            "quality": rng.choice([0, int(Quality.RESET), int(Quality.MISSING)], size=(w, n)).astype(
                np.int64
            ),
            "speed": rng.uniform(0.0, 60.0, size=n),
        }
        reset = np.zeros(n, dtype=bool)
        if call % 11 == 5:
            reset[rng.integers(0, n)] = True
        blk = AlignedBlock(t=np.arange(n) * 0.005, data={}, quality={}, speed=parts["speed"], reset=reset)
        ticks = np.arange(n) if call % 2 else np.unique(rng.integers(0, n, size=2))
        got = []
        for est in ests:
            p0 = est._pool_write(parts, blk, n)
            q = parts["quality"][:, ticks].copy()
            badw = parts["bad"][:, ticks].copy()
            mm_p, cnt, used = est._pool_read(
                parts["speed"][ticks], p0 + ticks, q, badw, mm[:, ticks], parts["count"][:, ticks]
            )
            got.append((mm_p, cnt, used, q, badw))
        np.testing.assert_array_equal(ests[0]._pbuf[:, : ests[0]._pend], ests[1]._pbuf[:, : ests[1]._pend])
        for a, b in zip(*got, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("qdtype", [np.uint8, np.int64])
def test_node_masks_kernel_on_random_blocks(cfg, compiled, qdtype):
    """_node_masks_stacked alone over successive blocks: NaN and inf samples, MISSING and HELD bits,
    block resets, a node absent from some blocks, 1-tick blocks (the restart at a block's first tick
    reads the previous block's last)."""
    rng = np.random.default_rng(4)
    ests = [VehicleEstimator(cfg, compiled=flag) for flag in (False, True)]
    names = ests[0].node_names
    bits = np.array([0, 0, 0, int(Quality.HELD), int(Quality.MISSING), 3], dtype=qdtype)
    for call in range(80):
        n = int(rng.choice([1, 2, 10, 40]))
        data = {k: rng.normal(size=(n, 6)) for k in names}
        for v in data.values():
            v[rng.random((n, 6)) < 0.03] = rng.choice([np.nan, np.inf, -np.inf])
        quality = {k: rng.choice(bits, size=n) for k in names}
        if call % 7 == 3:
            gone = names[int(rng.integers(0, len(names)))]
            del data[gone], quality[gone]
        reset = rng.random(n) < 0.05
        blk = AlignedBlock(
            t=np.arange(n) * 0.005, data=data, quality=quality, speed=np.full(n, 20.0), reset=reset
        )
        (x0, r0, w0), (x1, r1, w1) = (est._node_masks_stacked(blk, n) for est in ests)
        np.testing.assert_array_equal(x0, x1)
        np.testing.assert_array_equal(r0, r1)
        np.testing.assert_array_equal(w0, w1)
        np.testing.assert_array_equal(ests[0]._node_bad_rows, ests[1]._node_bad_rows)
    assert ests[1]._compiled and not ests[0]._compiled


@pytest.mark.parametrize("combine", ["bogie", "trailing", "own"])
def test_pooling_kernel_for_each_combine(cfg, sim_run, compiled, combine):
    # own and pooled wheelsets side by side ("trailing"), sources on both bogies ("bogie")
    c = dataclasses.replace(cfg, assessment=dataclasses.replace(cfg.assessment, combine=combine))
    blk = _faulty(c, sim_run)
    for keep_series in (False, True):
        blocks = _split(blk, _cuts(len(blk), 11, sizes=(1, 10, 10, 40, 400)))
        _, ref = _run(c, blocks, keep_series=keep_series, compiled=False)
        _, new = _run(c, blocks, keep_series=keep_series, compiled=True)
        _same(ref, new)


def test_the_environment_decides_once_at_construction(cfg, compiled, monkeypatch):
    monkeypatch.setenv("ADHESION_EDGE_KERNELS", "python")
    est = VehicleEstimator(cfg)
    assert not est._compiled
    monkeypatch.setenv("ADHESION_EDGE_KERNELS", "compiled")
    assert not est._compiled and VehicleEstimator(cfg)._compiled
    assert not VehicleEstimator(cfg, compiled=False)._compiled  # the argument overrides the environment
