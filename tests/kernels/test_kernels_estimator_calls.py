"""The fused compiled estimator block (one ``ae_estimator_block`` call per block,
edge/kernels/src/estimator.c) against the step-by-step compiled path it replaces (``fused=False``:
the same stage kernels called one by one from Python) bit for bit, and against the numpy reference
(every stage under ``ADHESION_EDGE_KERNELS=python``) within the bounds the kernels are held to.

Compared over many successive calls with the state carried: blocks of 0, 1, 10 and 37 ticks and
uneven mixes, blocks that end at the output ticks (the pipeline's run-at-output-ticks mode), a NaN
gap and a MISSING run (the kernel hands a block with a restart back to the step-by-step code), block
resets and a speed drop, divergences (handed back after the conditioning), a tick time that is not
finite, an absent box, blocks longer than ``FUSED_MAX``, the two paths alternating call by call,
``keep_series`` on and off, and each assessment setting that changes the kernel's tables."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from edge.config import load_config
from edge.estimate.vehicle import SERIES_KEYS, VehicleEstimator, block_from_streams
from edge.paths import CONFIG_DIR
from edge.records import AdhesionEstimate, AlignedBlock, Quality

FIELDS = tuple(f.name for f in dataclasses.fields(AdhesionEstimate))
RTOL = 1e-12
RTOL_STATES = 1e-10  # the Kalman kernel's raw states and the measure (tests/kernels/test_kernels_pipeline.py)
STATES = ("lateral_force", "yaw_moment", "measure")


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def sim_run():
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    return simulate(load_scenario("irregular-low", overrides={"duration": 6.0}), frames=False)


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


def _block(cfg, res, *, faults: bool = True) -> AlignedBlock:
    """The run; with ``faults`` a NaN gap on WS4, a MISSING run on BG1, a HELD run on WS1, two block
    resets and a speed drop to 9 m/s (the pooled reads reach far back)."""
    blk = block_from_streams(cfg, res.sensors, speed=res.scenario.speed)
    blk.data = {k: v.copy() for k, v in blk.data.items()}
    blk.quality = {k: v.copy() for k, v in blk.quality.items()}
    n = len(blk)
    blk.reset = np.zeros(n, dtype=bool)
    blk.speed = blk.speed.copy()
    if faults:
        blk.data["WS4"][int(0.3 * n) : int(0.3 * n) + 25] = np.nan
        blk.quality["BG1"][int(0.5 * n) : int(0.5 * n) + 60] |= int(Quality.MISSING)
        blk.quality["WS1"][int(0.2 * n) : int(0.2 * n) + 30] |= int(Quality.HELD)
        blk.reset[[int(0.45 * n), int(0.8 * n)]] = True
        blk.speed[int(0.6 * n) : int(0.7 * n)] = 9.0
    return blk


def _cuts(n: int, seed: int, sizes=(0, 1, 10, 10, 10, 37)) -> list[int]:
    rng = np.random.default_rng(seed)
    cuts, k = [0], 0
    while k < n:
        k = min(n, k + int(rng.choice(sizes)))
        cuts.append(k)
    return cuts


def _output_tick_cuts(cfg, block: AlignedBlock, est: VehicleEstimator) -> list[int]:
    """Blocks that end at the output instants (absolute tick index a multiple of the stride)."""
    k_abs = np.rint(block.t / cfg.align.step).astype(np.int64)
    ends = (np.flatnonzero(k_abs % est.stride == 0) + 1).tolist()
    return sorted({0, *ends, len(block)})


def _counting(est: VehicleEstimator) -> list[int]:
    """Record every return code of the fused kernel of ``est``."""
    codes: list[int] = []
    fn = est._fz.fn

    def counted(*args):
        rc = fn(*args)
        codes.append(rc)
        return rc

    est._fz.fn = counted
    return codes


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def _identical(ref: list[AdhesionEstimate], new: list[AdhesionEstimate]) -> None:
    """Every field of every estimate the same: floats bit for bit (NaN payloads and zero signs
    included), ints and classes equal and of the same type."""
    assert len(ref) == len(new)
    for f in FIELDS:
        a = [getattr(e, f) for e in ref]
        b = [getattr(e, f) for e in new]
        if isinstance(a[0] if a else None, float):
            assert np.array_equal(_bits(a), _bits(b)), f
        else:
            assert a == b, f
            assert [type(x) for x in a] == [type(x) for x in b], f


def _state(est: VehicleEstimator) -> list[np.ndarray]:
    """The carried state of every stage the fused kernel updates."""
    kg = est._kg_all[0] if est._kg_all is not None else None
    cond, sa = est.conditioner, est._sa
    out = [est._node_bad_rows, est._reset_age, est._start_age, cond._zbuf, cond.unprimed, cond._bstate,
           cond._bunprimed, sa.zi, sa.seen, *sa.mean.state()]  # fmt: skip
    if sa.fast is not None:
        out += list(sa.fast.state())
    if kg is not None:
        out += [kg.xi, kg.x, kg.u_prev, kg.has_prev]
    if est._pbuf is not None:  # the history rows a later block reads (where they sit may differ)
        out.append(est._pbuf[:, max(0, est._pend - est._pool_keep) : est._pend])
    return out


def _same_state(a: VehicleEstimator, b: VehicleEstimator) -> None:
    sa, sb = _state(a), _state(b)
    assert len(sa) == len(sb)
    for x, y in zip(sa, sb, strict=True):
        assert x.shape == y.shape and x.dtype == y.dtype
        assert np.array_equal(np.ascontiguousarray(x).view(np.uint8), np.ascontiguousarray(y).view(np.uint8))
    assert a.divergences == b.divergences


def _pair(cfg, blocks, **kw):
    """The step-by-step compiled path and the fused one over the same blocks, call by call."""
    ref = VehicleEstimator(cfg, compiled=True, fused=False, **kw)
    new = VehicleEstimator(cfg, compiled=True, **kw)
    assert ref._fz is None
    codes = _counting(new) if new._fz is not None else []
    out_ref, out_new = [], []
    for b in blocks:
        out_ref += ref.process(b)
        out_new += new.process(b)
    return ref, new, out_ref, out_new, codes


@pytest.mark.parametrize("sizes", [(0, 1, 10, 10, 10, 37), (1,), (10,), (37,), (0, 1, 2, 3)])
def test_fused_block_is_bit_identical_to_the_step_by_step_calls(cfg, sim_run, compiled, sizes):
    blk = _block(cfg, sim_run)
    blocks = _split(blk, _cuts(len(blk), len(sizes), sizes))
    ref, new, out_ref, out_new, codes = _pair(cfg, blocks)
    assert len(out_ref) > 100
    _identical(out_ref, out_new)
    _same_state(ref, new)
    q = np.array([e.quality for e in out_new])
    for bit in (Quality.MISSING, Quality.HELD, Quality.RESET, Quality.WARMUP):
        assert np.any(q & int(bit)), bit
    # the kernel ran the blocks through, and handed the restarts back
    assert sum(c >= 0 for c in codes) > 0.8 * len(codes) and -1 in codes
    assert max(codes) > 0 and (0 in codes or sizes == (37,))


def test_blocks_ending_at_the_output_ticks(cfg, sim_run, compiled):
    blk = _block(cfg, sim_run)
    probe = VehicleEstimator(cfg, compiled=True)
    blocks = _split(blk, _output_tick_cuts(cfg, blk, probe))
    ref, new, out_ref, out_new, codes = _pair(cfg, blocks)
    _identical(out_ref, out_new)
    _same_state(ref, new)
    assert codes.count(1) > 0.8 * len(codes)  # one output instant per block, at its last tick


def test_divergences_are_handed_back_after_the_conditioning(cfg, sim_run, compiled):
    c = dataclasses.replace(cfg, estimator=dataclasses.replace(cfg.estimator, divergence_limit=2500.0))
    blk = _block(c, sim_run)
    blocks = _split(blk, _cuts(len(blk), 5))
    ref, new, out_ref, out_new, codes = _pair(c, blocks)
    _identical(out_ref, out_new)
    _same_state(ref, new)
    assert -2 in codes and sum(new.divergences.values()) > 0
    q = np.array([e.quality for e in out_new])
    assert np.any(q & int(Quality.DIVERGED))


def test_a_time_that_is_not_finite_takes_the_step_by_step_path(cfg, sim_run, compiled):
    blk = _block(cfg, sim_run, faults=False)
    blocks = _split(blk, _cuts(len(blk), 6, sizes=(10, 37)))
    for b in blocks[3:5]:
        b.t = b.t.copy()
        b.t[2] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's cast of NaN to int64
        ref, new, out_ref, out_new, codes = _pair(cfg, blocks)
    _identical(out_ref, out_new)
    _same_state(ref, new)
    assert codes.count(-3) == 2


def test_an_absent_box_and_long_blocks(cfg, sim_run, compiled):
    blk = _block(cfg, sim_run)
    n = len(blk)
    longest = VehicleEstimator.FUSED_MAX
    cuts = [0, 5, *(a + longest for a in (6, 46, 47, 57)), *(a + 2 * longest for a in (58, 90)), n]
    blocks = _split(blk, cuts)
    for b in blocks[3:5]:
        del b.data["BG2"], b.quality["BG2"]
    ref, new, out_ref, out_new, codes = _pair(cfg, blocks)
    _identical(out_ref, out_new)
    _same_state(ref, new)
    # the blocks without BG2 went step by step; those longer than FUSED_MAX as FUSED_MAX-tick pieces
    calls = [-(-len(b) // longest) for j, b in enumerate(blocks) if len(b) and j not in (3, 4)]
    assert max(calls) > 1 and len(codes) == sum(calls)
    assert new._fz.cap == longest


def test_paths_alternate_call_by_call(cfg, sim_run, compiled):
    blk = _block(cfg, sim_run)
    blocks = _split(blk, _cuts(len(blk), 12))
    ref = VehicleEstimator(cfg, compiled=True, fused=False)
    est = VehicleEstimator(cfg, compiled=True)
    fz = est._fz
    out_ref, out_new = [], []
    for j, b in enumerate(blocks):
        out_ref += ref.process(b)
        est._fz = fz if j % 3 else None  # the state is the stages' arrays: either path carries on
        est._compiled = j % 5 != 1  # and the numpy glue now and then
        out_new += est.process(b)
    _identical(out_ref, out_new)
    _same_state(ref, est)


def test_reset_between_calls(cfg, sim_run, compiled):
    blk = _block(cfg, sim_run)
    blocks = _split(blk, _cuts(len(blk), 13))
    ref = VehicleEstimator(cfg, compiled=True, fused=False)
    est = VehicleEstimator(cfg, compiled=True)
    out_ref, out_new = [], []
    for j, b in enumerate(blocks):
        if j == len(blocks) // 2:
            ref.reset()
            est.reset()  # new state arrays: the kernel's table follows them
        out_ref += ref.process(b)
        out_new += est.process(b)
    _identical(out_ref, out_new)
    _same_state(ref, est)


@pytest.mark.parametrize("keep_series", [False, True])
def test_keep_series(cfg, sim_run, compiled, keep_series):
    blk = _block(cfg, sim_run)
    blocks = _split(blk, _cuts(len(blk), 14))
    ref, new, out_ref, out_new, codes = _pair(cfg, blocks, keep_series=keep_series)
    _identical(out_ref, out_new)
    _same_state(ref, new)
    assert (len(codes) == 0) == keep_series  # the series take the step-by-step path
    if keep_series:
        for ws in new.wheelsets:
            for k in SERIES_KEYS:
                assert np.array_equal(_bits(new.series[ws][k]), _bits(ref.series[ws][k])), (ws, k)


def _assessment(cfg, **kw):
    return dataclasses.replace(cfg, assessment=dataclasses.replace(cfg.assessment, **kw))


@pytest.mark.parametrize(
    "change",
    [
        {"combine": "own"},  # no pooling history
        {"combine": "trailing"},  # pooled and own wheelsets side by side
        {"combine": "bogie"},
        {"fast_window": None},  # 7 moment columns
        {"min_creepage_rms": None},  # the classifier without the creepage floor
        {"window_kind": "ewm"},
    ],
)
def test_assessment_settings(cfg, sim_run, compiled, change):
    c = _assessment(cfg, **change)
    blk = _block(c, sim_run)
    blocks = _split(blk, _cuts(len(blk), 15))
    ref, new, out_ref, out_new, codes = _pair(c, blocks)
    assert new._fz is not None
    _identical(out_ref, out_new)
    _same_state(ref, new)
    assert max(codes) > 0


def test_two_box_wheelsets(compiled):
    """The yaw acceleration as a 5th measurement (config/two-boxes.yaml): z with 5 columns."""
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    c = load_config(CONFIG_DIR / "two-boxes.yaml")
    res = simulate(load_scenario("irregular-low", overrides={"duration": 3.0}), c, frames=False)
    blk = block_from_streams(c, res.sensors, speed=res.scenario.speed)
    blocks = _split(blk, _cuts(len(blk), 16))
    ref, new, out_ref, out_new, codes = _pair(c, blocks)
    assert new._fz is not None and new._fz.ip[6] == 5  # NP: five measurements
    _identical(out_ref, out_new)
    _same_state(ref, new)
    assert max(codes) > 0


def test_outside_the_fused_block(cfg, compiled):
    """Where a stage has no kernel, or the filters are not one constant-gain group, there is none."""
    tv = dataclasses.replace(cfg, estimator=dataclasses.replace(cfg.estimator, gain="time_varying"))
    assert VehicleEstimator(tv, compiled=True)._fz is None
    assert VehicleEstimator(cfg, compiled=False)._fz is None
    assert VehicleEstimator(cfg, compiled=True, fused=False)._fz is None
    assert VehicleEstimator(cfg, compiled=True)._fz is not None


def _close(a: np.ndarray, b: np.ndarray, rtol: float) -> bool:
    """As edge/bench/_identity.py compares: relative to the larger magnitude, floored at 1e-3 of the
    column's scale; NaN only against NaN."""
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return False
    ok = ~np.isnan(a)
    if not ok.any():
        return True
    scale = np.maximum(np.maximum(np.abs(a[ok]), np.abs(b[ok])), 1e-3 * np.max(np.abs(a[ok])))
    return bool(np.all(np.abs(a[ok] - b[ok]) <= rtol * scale))


def test_fused_block_against_the_numpy_reference(cfg, sim_run, compiled, monkeypatch):
    blk = _block(cfg, sim_run)
    blocks = _split(blk, _cuts(len(blk), 17))
    monkeypatch.setenv("ADHESION_EDGE_KERNELS", "python")
    ref = VehicleEstimator(cfg)  # every stage on numpy
    assert not ref._compiled and not ref.conditioner.compiled and not ref._sa.compiled
    monkeypatch.setenv("ADHESION_EDGE_KERNELS", "compiled")
    new = VehicleEstimator(cfg)
    codes = _counting(new)
    out_ref = [e for b in blocks for e in ref.process(b)]
    out_new = [e for b in blocks for e in new.process(b)]
    assert len(out_ref) == len(out_new) > 100 and max(codes) > 0
    for f in FIELDS:
        a = np.array([float(getattr(e, f)) if f != "adhesion_class" else 0.0 for e in out_ref])
        b = np.array([float(getattr(e, f)) if f != "adhesion_class" else 0.0 for e in out_new])
        if f in ("wheelset", "quality"):
            assert np.array_equal(a, b), f
        else:
            assert _close(a, b, RTOL_STATES if f in STATES else RTOL), f
    assert [e.adhesion_class for e in out_ref] == [e.adhesion_class for e in out_new]


def test_estimates_made_either_way_are_the_same(cfg, sim_run, compiled, monkeypatch):
    """The estimates from the kernel's rows: filled in directly (AdhesionEstimate is the plain frozen
    dataclass) or through its constructor, the same objects."""
    import edge.estimate.vehicle as vehicle

    assert vehicle._direct_estimates_ok() and vehicle._DIRECT_ESTIMATES
    blk = _block(cfg, sim_run, faults=False)
    blocks = _split(blk, _cuts(len(blk), 18, sizes=(10, 37)))
    _, _, _, direct, _ = _pair(cfg, blocks)
    monkeypatch.setattr(vehicle, "_DIRECT_ESTIMATES", False)
    _, _, ref, made, _ = _pair(cfg, blocks)
    _identical(ref, made)
    _identical(made, direct)
    assert [list(vars(e)) for e in made] == [list(vars(e)) for e in direct]  # the fields, in order
    # equal and of equal hash where no field is NaN (NaN != NaN, and its hash is its identity's)
    pairs = [(a, b) for a, b in zip(made, direct, strict=True) if all(v == v for v in vars(a).values())]
    assert len(pairs) > len(made) // 2 and all(a == b and hash(a) == hash(b) for a, b in pairs)
