"""The compiled kernels of the chunked decode, plausibility gate and aligner against their numpy
reference (edge/kernels/src/decode.c, align.c; docs/kernels-decode.md).

The same frames -- a simulated run with every kind of realistic fault, and a flood of mutated frames
(random payloads, ids, lengths and times) -- go through a :class:`BatchDecoder` and a
:class:`ChunkAligner` built with ``compiled=True`` and with ``compiled=False``, in successive calls of
random sizes (0 and 1 frames included): the decoded items, the status nibbles, every counter, the
gate's carried state and the aligned blocks must be the same bits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edge.align import ChunkAligner, concat_blocks
from edge.bench import fuzz
from edge.decode.batch import BatchDecoder, arrays_from_messages
from edge.decode.plausibility import PlausibilityGate


@pytest.fixture(scope="module")
def logs():
    cfg, frames = fuzz.clean_log(5.0)
    rng = np.random.default_rng(11)
    f = fuzz.Faults(cfg, frames)
    nodes = [n.name for n in cfg.nodes]
    at, k = 0.4, 0
    while at < 4.6:  # every fault kind of the fuzz campaign, on random nodes
        fuzz.inject(f, fuzz.CYCLE[k % len(fuzz.CYCLE)], nodes[int(rng.integers(0, len(nodes)))], at, rng)
        at += 0.3
        k += 1
    return cfg, {
        "clean": arrays_from_messages(frames),
        "faults": arrays_from_messages(f.frames),
        "flood": fuzz.flood(cfg, frames, 5000, seed=9),
    }


def _splits(n: int, seed: int, top: int) -> list[int]:
    rng = np.random.default_rng(seed)
    sizes = rng.integers(0, top, n)  # 0-frame calls included
    cuts = np.cumsum(sizes)
    return [0, *(int(c) for c in cuts if c < n), n]


def _gate_state(gate: PlausibilityGate) -> tuple:
    grads = tuple((g.ref, g.ref_t, g.rej, g.rej_t, g.rej_c) for n in gate.nodes for g in gate._grad[n])
    return grads, dict(gate._yaw), gate.flagged


def _run(cfg, fa, splits, compiled):
    """``compiled``: True / False, or a function of the call number (switching between calls)."""
    choose = compiled if callable(compiled) else (lambda _i: compiled)
    built = True if callable(compiled) else compiled  # (a switching run needs the kernels loaded)
    dec = BatchDecoder(cfg, compiled=built)
    al = ChunkAligner(cfg, compiled=built)
    items, blocks = [], []
    for i, (a, b) in enumerate(zip(splits[:-1], splits[1:], strict=True)):
        dec.compiled = dec.ref.gate.compiled = al.compiled = bool(choose(i))
        d = dec.decode(fa.slice(a, b))
        status = np.zeros(d.ts.shape[0]) if d.status is None else d.status  # None: no item at all
        items.append(np.column_stack([d.ts, d.node_idx, d.values, d.speed, status]))
        blocks.extend(al.push(d.ts, d.node_idx, d.values, d.speed))
    blocks.extend(al.flush())
    return np.concatenate(items), concat_blocks(blocks), dec.stats(), al.stats(), _gate_state(dec.ref.gate)


def _same(a, b) -> None:
    assert np.array_equal(a[0], b[0], equal_nan=True)  # items (and status nibbles), bit for bit
    x, y = a[1], b[1]
    assert np.array_equal(x.t, y.t) and np.array_equal(x.reset, y.reset)
    assert np.array_equal(x.speed, y.speed, equal_nan=True)
    for node in y.data:
        assert np.array_equal(x.data[node], y.data[node])
        assert np.array_equal(x.quality[node], y.quality[node])
    assert a[2] == b[2]  # every decoder counter, per node and in total
    assert a[3] == b[3]  # the aligner's counters
    assert a[4] == b[4]  # the gate's carried gradient and yaw-rate state, and its flag count


@pytest.mark.parametrize("log", ["clean", "faults", "flood"])
@pytest.mark.parametrize("top", [3, 400, 2500, 20000])
def test_compiled_decode_gate_and_aligner_give_the_reference_bits(compiled, logs, log, top):
    """Calls of up to ``top`` frames; up to 20000 the reference appends and emits channel by channel
    (``SERIES_WAY_ITEMS`` / ``SERIES_WAY_TICKS``) while the kernels take every size."""
    cfg, fa_all = logs
    fa = fa_all[log]
    if top < 10:
        fa = fa.slice(0, 1200)  # calls of 0-2 frames: a part of the log is enough
    splits = _splits(len(fa), 100 + top, top)
    ref = _run(cfg, fa, splits, False)
    _same(_run(cfg, fa, splits, True), ref)
    if log != "clean" and top > 10:  # the faults were there to be counted
        st = ref[2]
        rejected = sum(
            v
            for node in st["nodes"].values()
            for k, v in node.items()
            if isinstance(v, int) and k not in ("accepted", "lost_frames")
        )
        assert rejected > 0
        assert log != "faults" or ref[4][2] > 0  # flagged by the gate


@pytest.mark.parametrize("log", ["faults", "flood"])
def test_the_compiled_and_numpy_paths_alternate_between_calls(compiled, logs, log):
    """A kernel keeps no state: switching path at every other call carries on exactly."""
    cfg, fa_all = logs
    fa = fa_all[log]
    splits = _splits(len(fa), 3, 300)
    ref = _run(cfg, fa, splits, False)
    _same(_run(cfg, fa, splits, lambda i: i % 2), ref)
    _same(_run(cfg, fa, splits, lambda i: (i // 3) % 2 == 0), ref)


def _gate_inputs(cfg, rng, m: int, t0: float):
    """Random decoded items hitting every rule: NaN channels, status fault / saturation bits,
    full-scale values, spikes, yaw rates that disagree, GNSS rows, counters with gaps."""
    nn = len(cfg.nodes)
    node = rng.integers(-1, nn, m)
    ts = t0 + np.sort(rng.uniform(0.0, 0.002 * m, m))
    vals = rng.normal(0.0, 0.5, (m, 6))
    vals[:, 2] += 9.81
    vals[:, 3:] *= 0.02
    vals[rng.random((m, 6)) < 0.1] = np.nan
    spike = rng.random((m, 6)) < 0.05
    vals[spike] += rng.choice([-1.0, 1.0], spike.sum()) * rng.uniform(5.0, 400.0, spike.sum())
    vals[rng.random(m) < 0.02] = np.nan  # a frame with no channel
    vals[node < 0] = np.nan
    status = np.where(rng.random(m) < 0.05, rng.integers(0, 16, m), 0)
    counter = np.where(rng.random(m) < 0.8, rng.integers(0, 16, m), -1)
    return ts, node, vals, status, counter


def test_compiled_gate_on_random_items_and_edge_cases(compiled, logs):
    cfg, _ = logs
    rng = np.random.default_rng(2)
    count_ref, count_k = [], []

    def gate(out):
        return lambda node, reason, n=1, detail="": out.append((node, reason, n))

    from edge.decode.frame import FrameDecoder

    specs = FrameDecoder(cfg).specs
    g_ref = PlausibilityGate(cfg, specs, gate(count_ref), compiled=False)
    g_k = PlausibilityGate(cfg, specs, gate(count_k), compiled=True)
    t0 = 100.0
    for m in (0, 1, 2, 57, 400, 9000, 3):  # 9000: above the numpy gate's stacked limit
        ts, node, vals, status, counter = _gate_inputs(cfg, rng, m, t0)
        t0 = float(ts[-1]) + 0.001 if m else t0
        cnt = None if m == 57 else counter
        v_ref, k_ref = g_ref.check_arrays(ts, node, vals.copy(), status, cnt)
        v_k, k_k = g_k.check_arrays(ts, node, vals.copy(), status, cnt)
        assert np.array_equal(v_ref, v_k, equal_nan=True)
        assert np.array_equal(k_ref, k_k)
        assert count_ref == count_k  # the same count calls, in the same order
        assert _gate_state(g_ref) == _gate_state(g_k)
    reasons = {r for _, r, _ in count_ref}
    assert {"sensor_fault", "saturated", "gradient", "gradient_rebase"} <= reasons


def test_compiled_aligner_on_items_back_in_time_and_gaps(compiled, logs):
    """Samples older than one before them on their channel (dropped, counted), a silence longer than
    the reset gap, time going backwards, pushes of 0 and 1 items, NaN values."""
    cfg, _ = logs
    rng = np.random.default_rng(4)
    nn = len(cfg.nodes)
    m = 3000
    ts = 50.0 + np.cumsum(rng.uniform(0.0, 0.0012, m))
    ts[1500:] += 5.0  # a silence: a new segment
    ts[2200:] -= 30.0  # a clock going backwards
    back = rng.random(m) < 0.03
    ts[back] -= rng.uniform(0.0, 0.05, back.sum())  # late items and late channel samples
    node = rng.integers(-1, nn, m)
    vals = rng.normal(0.0, 1.0, (m, 6))
    vals[rng.random((m, 6)) < 0.1] = np.nan
    speed = np.where(node < 0, rng.uniform(0.0, 50.0, m), np.nan)
    speed[rng.random(m) < 0.1] = np.nan
    sizes = [0, 1, 1, 2, 0, 37, 400, 900, 1, 600]
    cuts = np.cumsum(sizes)
    splits = [0, *(int(c) for c in cuts if c < m), m]
    out = {}
    for c in (False, True):
        al = ChunkAligner(cfg, compiled=c)
        blocks = []
        for a, b in zip(splits[:-1], splits[1:], strict=True):
            blocks.extend(al.push(ts[a:b], node[a:b], vals[a:b], speed[a:b]))
        blocks.extend(al.flush())
        out[c] = (concat_blocks(blocks), al.stats())
    x, y = out[True][0], out[False][0]
    assert np.array_equal(x.t, y.t) and np.array_equal(x.reset, y.reset)
    assert np.array_equal(x.speed, y.speed, equal_nan=True)
    for n in y.data:
        assert np.array_equal(x.data[n], y.data[n]) and np.array_equal(x.quality[n], y.quality[n])
    assert out[True][1] == out[False][1]
    st = out[False][1]
    assert st["late_channel"] > 0 and st["late"] > 0 and st["gaps"] >= 1 and st["time_backwards"] >= 1
    assert math.isfinite(float(np.sum(x.data[cfg.nodes[0].name])))


def test_compiled_aligner_on_samples_at_the_tick_instants(compiled, logs):
    """Samples exactly on a tick's product ``k * dt``, and one ulp before and after it, at times
    from near zero to absolute epoch seconds: the kernel's test of "at or before tick k" (a
    comparison with the product) must pick the same samples as the reference's least-tick rule."""
    cfg, _ = logs
    dt = cfg.align.step
    rng = np.random.default_rng(21)
    nn = len(cfg.nodes)
    for start in (0.0, 3.0, 1.7e9):
        k0 = math.ceil(start / dt) + 5
        m = 2400
        k = k0 + np.arange(m) // (2 * nn)  # about two items per node and tick
        on = k * dt  # the products the ticks compute
        side = rng.integers(-1, 2, m)  # one ulp before, on, one ulp after the product
        ts = np.where(side < 0, np.nextafter(on, -np.inf), np.where(side > 0, np.nextafter(on, np.inf), on))
        ts = np.maximum.accumulate(ts)  # arrival order, as a clean bus gives it
        node = np.tile(np.arange(nn), m // nn + 1)[:m]
        vals = rng.normal(0.0, 1.0, (m, 6))
        speed = np.full(m, np.nan)
        out = {}
        for c in (False, True):
            al = ChunkAligner(cfg, compiled=c)
            blocks = []
            for a in range(0, m, 300):
                part = slice(a, a + 300)
                blocks.extend(al.push(ts[part], node[part], vals[part], speed[part]))
            blocks.extend(al.flush())
            out[c] = concat_blocks(blocks)
        x, y = out[True], out[False]
        assert len(y.t) > 100 and np.array_equal(x.t, y.t)
        for n in y.data:
            assert np.array_equal(x.data[n], y.data[n], equal_nan=True)
            assert np.array_equal(x.quality[n], y.quality[n])
