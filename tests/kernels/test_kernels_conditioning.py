"""The compiled conditioning kernel (edge/kernels/src/conditioning.c) against its numpy reference.

Two :class:`Conditioner` objects, one built with ``compiled=False`` (the numpy reference, scipy's
``_sosfilt`` for the SOS bank) and one with ``compiled=True``, take the same successive blocks (state
carried): block lengths 0, 1, 10 and 5 700, node resets between blocks, NaN, infinite and zeroed
samples, for the default node map (one box per wheelset), for config/two-boxes.yaml (pair fusion with
the pair yaw blend, bogie boxes with the lever-arm yaw blend) and for misaligned mounts (where the 3x3
rotations are not products with exact zeros). Outputs and carried states must agree to 1e-12 relative
of the larger magnitude, floored at 1e-3 of the array's scale (as edge/bench/_identity.py compares).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import edge.kernels as kernels
from edge.config import load_config
from edge.estimate.conditioning import KINDS, Conditioner, rotation_summation
from edge.estimate.vehicle import VehicleEstimator, block_from_streams
from edge.paths import CONFIG_DIR
from edge.records import AlignedBlock

# the reference's matrix products warn on the NaN and infinite samples fed on purpose
pytestmark = pytest.mark.filterwarnings("ignore:invalid value encountered in matmul:RuntimeWarning")

RTOL = 1e-12
LENGTHS = [0, 1, 10, 5700, 10, 1, 0, 10, 10, 1, 5700, 10, 0, 1, 10, 10, 10, 1, 10, 10]


def _close(ref: np.ndarray, new: np.ndarray, what: str) -> None:
    """``new`` equals ``ref`` to RTOL of the larger magnitude, floored at 1e-3 of the column's scale
    (columns: the last axis; a value passing through zero has no meaningful relative error)."""
    assert ref.shape == new.shape, what
    assert np.array_equal(np.isfinite(ref), np.isfinite(new)), what
    if ref.size == 0:
        return
    a, b = ref.reshape(-1, ref.shape[-1]), new.reshape(-1, new.shape[-1])
    scale = np.maximum(np.max(np.abs(a), axis=0), np.max(np.abs(b), axis=0))
    mag = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-3 * scale)
    err = np.abs(a - b) / np.where(mag > 0, mag, 1.0)
    assert float(np.max(err)) <= RTOL, f"{what}: {float(np.max(err)):.3e} relative"


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and bool(np.array_equal(a.view(np.uint64), b.view(np.uint64)))


def _close_state(ref: np.ndarray, new: np.ndarray, what: str) -> None:
    """A carried state (its entries span magnitudes: sections of integrators) to RTOL of its largest."""
    assert ref.shape == new.shape, what
    if ref.size:
        scale = max(float(np.max(np.abs(ref))), float(np.max(np.abs(new))), 1e-300)
        err = float(np.max(np.abs(ref - new))) / scale
        assert err <= RTOL, f"{what}: {err:.3e} of its largest entry"


class Record:
    """Block outputs of both paths, compared over the whole record (the column scale of a whole run,
    as edge/bench/_identity.py takes it: a 1-sample block right after priming holds nothing but the
    ~1e-15 residue of a steady state, whose rounding is no measure of the kernel)."""

    def __init__(self) -> None:
        self.parts: dict[str, tuple[list, list]] = {}

    def add(self, what: str, ref: np.ndarray, new: np.ndarray, axis: int = 0) -> None:
        assert ref.shape == new.shape, what
        r, n = self.parts.setdefault(what, ([], []))
        r.append(np.moveaxis(ref, axis, 0))
        n.append(np.moveaxis(new, axis, 0))

    def check(self) -> None:
        assert self.parts
        for what, (r, n) in self.parts.items():
            _close(np.concatenate(r), np.concatenate(n), what)


def _add_signals(rec: Record, tag: str, s0, s1) -> None:
    for field in ("z", "u", "vy_w", "yaw_acc_w"):
        rec.add(f"{tag}{field}", getattr(s0, field), getattr(s1, field), axis=1)


def _config(which: str):
    if which == "two-boxes":
        return load_config(CONFIG_DIR / "two-boxes.yaml")
    cfg = load_config()
    if which == "misaligned":  # every box a little off its nominal mounting, as on a real vehicle
        rng = np.random.default_rng(7)
        nodes = [
            dataclasses.replace(
                n,
                orientation_deg=tuple(
                    float(a + d) for a, d in zip(n.orientation_deg, rng.normal(0, 1.5, 3), strict=True)
                ),
            )
            for n in cfg.nodes
        ]
        cfg = dataclasses.replace(cfg, nodes=nodes)
    return cfg


def _pair(cfg) -> tuple[Conditioner, Conditioner, list[str], list[tuple[str, str]]]:
    """(reference, kernel) conditioners of the estimator's node map, its node order and wheelset pairs."""
    est = VehicleEstimator(cfg)
    c = est.conditioner
    partners = {k: cfg.node(v) for k, v in c.partners.items()}
    ref = Conditioner(cfg, est.fs, c.nodes, partners=partners, compiled=False)
    new = Conditioner(cfg, est.fs, c.nodes, partners=partners, compiled=True)
    assert not ref.compiled and new.compiled
    return ref, new, est.node_names, est._pair_list


def _blocks(names: list[str], seed: int):
    """Random box samples (gravity on z, offsets, noise) with NaN, inf and zeroed samples."""
    rng = np.random.default_rng(seed)
    for i, n in enumerate(LENGTHS):
        x = rng.normal(size=(len(names), n, 6)) * [0.8, 1.5, 0.5, 0.02, 0.02, 0.05]
        x[:, :, 2] += 9.81
        x += rng.normal(size=(len(names), 1, 6)) * 0.05
        if n >= 10:
            x[i % len(names), 3, rng.integers(0, 6)] = np.nan
            x[(i + 1) % len(names), 5:7, :] = 0.0  # bad samples as the estimator zeroes them
            x[(i + 2) % len(names), 8, 0] = np.inf
        resets = [names[i % len(names)], names[(3 * i) % len(names)]] if i in (4, 9, 15) else []
        yield x, resets


def _states(c: Conditioner) -> list[tuple[str, np.ndarray]]:
    out = [(f"zi[{k}]", c.zi[k]) for k in KINDS]
    return [
        *out,
        ("blend state", c._bstate),
        ("unprimed", c.unprimed.astype(float)),
        ("blend unprimed", c._bunprimed.astype(float)),
    ]


@pytest.mark.parametrize("which", ["default", "two-boxes", "misaligned"])
def test_each_stage_matches_the_reference_over_successive_blocks(compiled: bool, which: str) -> None:
    ref, new, names, pairs = _pair(_config(which))
    if which == "two-boxes":
        assert ref.partners and ref.yaw_arm and ref.pair_blend is not None  # every branch of the kernel
    rec = Record()
    for b, (x, resets) in enumerate(_blocks(names, seed=len(which))):
        if resets:
            ref.reset(resets)
            new.reset(resets)
        r0, r1 = ref.vehicle_axes_stacked(x, names), new.vehicle_axes_stacked(x, names)
        rec.add("raw", r0, r1)
        assert np.all(np.isfinite(r1))
        f0, f1 = ref.filter(r0), new.filter(r1)
        for k in KINDS:
            rec.add(f"filter {k}", f0[k], f1[k])
        _add_signals(rec, "", ref.wheelsets(f0, pairs), new.wheelsets(f1, pairs))
        for (what, a), (_, c) in zip(_states(ref), _states(new), strict=True):
            _close_state(a, c, f"block {b} {what}")
    rec.check()


@pytest.mark.parametrize("which", ["misaligned", "two-boxes"])
def test_the_same_bits_where_the_probe_found_numpys_summation(compiled: bool, which: str) -> None:
    """With the summation order of this machine's BLAS found (rotation_summation), every output and
    state is the reference's, bit for bit, signed zeros included (the SOS bank is scipy's _sosfilt
    operation for operation)."""
    if not rotation_summation()[2]:
        pytest.skip("this numpy's BLAS sums the 3x3 products in neither order the kernel knows")
    ref, new, names, pairs = _pair(_config(which))
    for b, (x, resets) in enumerate(_blocks(names, seed=9)):
        if resets:
            ref.reset(resets)
            new.reset(resets)
        r0, r1 = ref.vehicle_axes_stacked(x, names), new.vehicle_axes_stacked(x, names)
        assert _same_bits(r0, r1), b
        f0, f1 = ref.filter(r0), new.filter(r1)
        s0, s1 = ref.wheelsets(f0, pairs), new.wheelsets(f1, pairs)
        for k in KINDS:
            assert _same_bits(f0[k], f1[k]), (b, k)
        for field in ("z", "u", "vy_w", "yaw_acc_w"):
            assert _same_bits(getattr(s0, field), getattr(s1, field)), (b, field)
        for (what, a), (_, c) in zip(_states(ref), _states(new), strict=True):
            assert _same_bits(a, c), (b, what)


def test_the_sos_bank_gives_scipys_bits(compiled: bool) -> None:
    """The same raw input into both banks: the C recursion is scipy's _sosfilt, operation for operation."""
    ref, new, names, _ = _pair(_config("two-boxes"))
    for x, resets in _blocks(names, seed=3):
        if resets:
            ref.reset(resets)
            new.reset(resets)
        raw = ref.vehicle_axes_stacked(x, names)
        f0, f1 = ref.filter(raw), new.filter(raw)
        for k in KINDS:
            assert np.array_equal(f0[k], f1[k]), k
            assert np.array_equal(ref.zi[k], new.zi[k]), k


@pytest.mark.parametrize("which", ["default", "two-boxes"])
def test_fused_call_and_alternating_paths_match_the_reference(compiled: bool, which: str) -> None:
    """``signals_stacked`` (one kernel call) and a conditioner switching path every block (both paths
    read and write the same state arrays) against the reference; the node data as a strided slice."""
    ref, new, names, pairs = _pair(_config(which))
    alt = _pair(_config(which))[1]
    rec = Record()
    for b, (x, resets) in enumerate(_blocks(names, seed=11)):
        wide = np.zeros((x.shape[0], x.shape[1] + 4, 7))
        wide[:, 2 : 2 + x.shape[1], :6] = x
        xs = wide[:, 2 : 2 + x.shape[1], :6]  # not contiguous: the kernel reads it through its strides
        if resets:
            for c in (ref, new, alt):
                c.reset(resets)
        s0 = ref.wheelsets(ref.filter(ref.vehicle_axes_stacked(x, names)), pairs)
        _add_signals(rec, "fused ", s0, new.signals_stacked(xs, names, pairs))
        alt.compiled = b % 2 == 0
        _add_signals(
            rec, "alternating ", s0, alt.wheelsets(alt.filter(alt.vehicle_axes_stacked(xs, names)), pairs)
        )
    rec.check()


def test_whole_reset_and_arrays_not_made_by_the_kernel(compiled: bool) -> None:
    """reset() of every node between blocks; filter() of a Fortran-ordered raw and wheelsets() of a
    filtered dict assembled by the caller (both copied into the kernel's layout)."""
    ref, new, names, pairs = _pair(_config("two-boxes"))
    rec = Record()
    for b, (x, _) in enumerate(_blocks(names, seed=5)):
        if b in (3, 8):
            ref.reset()
            new.reset()
        raw = ref.vehicle_axes_stacked(x, names)
        f0, f1 = ref.filter(raw), new.filter(np.asfortranarray(raw))
        for k in KINDS:
            rec.add(f"filter {k}", f0[k], f1[k])
        by_hand = {k: np.array(v) for k, v in f1.items()}
        _add_signals(rec, "", ref.wheelsets(f0, pairs), new.wheelsets(by_hand, pairs))
    rec.check()


def test_a_copy_carries_its_own_state(compiled: bool) -> None:
    """copy.deepcopy and pickle of a kernel conditioner (the copy's kernel works on the copy's arrays)
    and of a reference one (its state views share the copy's buffers), with a node reset between."""
    import copy
    import pickle

    ref, new, names, pairs = _pair(_config("two-boxes"))
    blocks = list(_blocks(names, seed=13))[:6]
    for x, _ in blocks[:3]:
        for c in (ref, new):
            c.wheelsets(c.filter(c.vehicle_axes_stacked(x, names)), pairs)
    twins = [copy.deepcopy(new), pickle.loads(pickle.dumps(new)), copy.deepcopy(ref)]
    rec = Record()
    for b, (x, _) in enumerate(blocks[3:]):
        if b == 1:  # a node reset reaches the state the kernel reads
            for c in (ref, new, *twins):
                c.reset([names[0], "WS2"])
        s0 = ref.signals_stacked(x, names, pairs)
        for i, c in enumerate([new, *twins]):
            _add_signals(rec, f"copy {i} ", s0, c.signals_stacked(x, names, pairs))
    rec.check()


def test_bad_shapes_are_refused_not_read_out_of_bounds(compiled: bool) -> None:
    _, new, names, pairs = _pair(_config("default"))
    with pytest.raises(ValueError, match="nodes, N, 6"):
        new.vehicle_axes_stacked(np.zeros((len(names), 10, 5)), names)
    with pytest.raises(IndexError, match="rows"):
        new.vehicle_axes_stacked(np.zeros((len(names) - 1, 10, 6)), names)
    with pytest.raises(ValueError, match="raw must be"):
        new.filter(np.zeros((10, new.ncol + 1)))
    with pytest.raises(ValueError, match="filtered signals"):
        new.wheelsets({k: np.zeros((10, 3)) for k in KINDS}, pairs)


@pytest.mark.parametrize("which", ["default", "two-boxes"])
def test_estimator_on_simulated_data_matches_the_reference(
    compiled: bool, which: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The whole estimator in 10-tick blocks (the live path) on a simulated run, kernels off and on."""
    import edge.estimate.kalman as kalman
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    # the Kalman kernel agrees with numpy to rounding only (docs/kernels-kalman.md): held to numpy in
    # both runs, so the other stages' kernels are checked at 1e-12 here
    monkeypatch.setattr(kalman._KernelMatrices, "fits", staticmethod(lambda *a: False))
    cfg = _config(which)
    res = simulate(load_scenario("irregular-low", overrides={"duration": 5.0}), cfg, frames=False)
    full = block_from_streams(cfg, res.sensors, speed=res.scenario.speed)
    n = len(full)
    full.data["WS2"][300:320] = np.nan  # a gap: MISSING ticks, restart of the node's filters
    out = {}
    for mode in ("python", "compiled"):
        monkeypatch.setenv(kernels.ENV, mode)
        est = VehicleEstimator(cfg)
        assert est.conditioner.compiled is (mode == "compiled")
        got = []
        for a in range(0, n, 10):
            blk = AlignedBlock(
                t=full.t[a : a + 10],
                data={k: v[a : a + 10] for k, v in full.data.items()},
                quality={k: v[a : a + 10] for k, v in full.quality.items()},
                speed=full.speed[a : a + 10],
                reset=full.reset[a : a + 10],
            )
            got += est.process(blk)
        out[mode] = got
    assert len(out["python"]) == len(out["compiled"]) > 0
    for f in (
        "lateral_force",
        "yaw_moment",
        "lateral_force_rms",
        "yaw_moment_rms",
        "measure",
        "mu",
        "confidence",
    ):
        a = np.array([float(getattr(e, f)) for e in out["python"]])
        b = np.array([float(getattr(e, f)) for e in out["compiled"]])
        _close(np.nan_to_num(a), np.nan_to_num(b), f)
        assert np.array_equal(np.isnan(a), np.isnan(b)), f
    assert [int(e.quality) for e in out["python"]] == [int(e.quality) for e in out["compiled"]]
    assert [e.adhesion_class for e in out["python"]] == [e.adhesion_class for e in out["compiled"]]
