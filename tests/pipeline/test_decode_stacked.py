"""The stacked ways of the chunked path (every id / node / channel series at once, for small calls)
against the per-id / per-node / per-series ways (for large ones) and the per-frame reference.

The chunked decoder, plausibility gate and aligner each pick their way by the size of the call
(``STACKED_MAX_FRAMES``, ``STACKED_MAX_ITEMS``, ``SERIES_WAY_ITEMS`` / ``SERIES_WAY_TICKS``); both
ways must give the same bits. Here the thresholds are forced to either extreme and the same frames --
a simulated run with realistic faults and a flood of mutated frames -- are fed in random splits.
"""

from __future__ import annotations

import numpy as np
import pytest

from edge import align
from edge.align import ChunkAligner, concat_blocks
from edge.bench import fuzz
from edge.decode import batch, plausibility
from edge.decode.batch import BatchDecoder, arrays_from_messages
from edge.decode.frame import FrameDecoder


@pytest.fixture(scope="module")
def faulted():
    cfg, frames = fuzz.clean_log(6.0)
    rng = np.random.default_rng(7)
    f = fuzz.Faults(cfg, frames)
    nodes = [n.name for n in cfg.nodes]
    at, k = 0.5, 0
    while at < 5.5:  # every kind of realistic fault (saturations, spikes, random payloads, odd times)
        fuzz.inject(f, fuzz.CYCLE[k % len(fuzz.CYCLE)], nodes[int(rng.integers(0, len(nodes)))], at, rng)
        at += 0.4
        k += 1
    faults = arrays_from_messages(f.frames)
    flood = fuzz.flood(cfg, frames, 6000, seed=4)
    return cfg, {"faults": faults, "flood": flood}


def _run(cfg, fa, splits):
    dec, al = BatchDecoder(cfg), ChunkAligner(cfg)
    items, blocks = [], []
    for a, b in zip(splits[:-1], splits[1:], strict=True):
        d = dec.decode(fa.slice(a, b))
        items.append(np.column_stack([d.ts, d.node_idx, d.values, d.speed]))
        blocks.extend(al.push(d.ts, d.node_idx, d.values, d.speed))
    blocks.extend(al.flush())
    return np.concatenate(items), concat_blocks(blocks), dec.stats(), al.stats(), dec.ref.gate.flagged


def _force(monkeypatch, stacked: bool) -> None:
    big, none = 10**9, -1
    monkeypatch.setattr(batch, "STACKED_MAX_FRAMES", big if stacked else none)
    monkeypatch.setattr(plausibility, "STACKED_MAX_ITEMS", big if stacked else none)
    monkeypatch.setattr(align, "SERIES_WAY_ITEMS", big if stacked else none)
    monkeypatch.setattr(align, "SERIES_WAY_TICKS", big if stacked else none)


@pytest.mark.parametrize("log", ["faults", "flood"])
def test_stacked_and_per_series_ways_give_the_same_bits(faulted, monkeypatch, log):
    cfg, logs = faulted
    fa = logs[log]
    n = len(fa)
    rng = np.random.default_rng(5)
    cuts = np.cumsum(rng.integers(1, 400, n))
    splits = [0, *(int(c) for c in cuts if c < n), n]
    out = {}
    for stacked in (True, False):
        _force(monkeypatch, stacked)
        out[stacked] = _run(cfg, fa, splits)
    _force(monkeypatch, False)
    whole = _run(cfg, fa, [0, n])
    for res in (out[True], out[False]):
        assert np.array_equal(res[0], whole[0], equal_nan=True)  # items, bit for bit
        a, b = res[1], whole[1]
        assert np.array_equal(a.t, b.t) and np.array_equal(a.reset, b.reset)
        assert np.array_equal(a.speed, b.speed, equal_nan=True)
        for node in b.data:
            assert np.array_equal(a.data[node], b.data[node])
            assert np.array_equal(a.quality[node], b.quality[node])
        assert res[2] == whole[2] and res[3] == whole[3] and res[4] == whole[4]  # every counter
    st = whole[2]
    rejected = sum(v for node in st["nodes"].values() for k, v in node.items()
                   if isinstance(v, int) and k not in ("accepted", "lost_frames"))
    assert rejected > 0 and whole[4] > 0  # the faults were there to be counted


def test_a_peer_silent_in_a_chunk_is_still_judged_by_its_last_yaw_rate(faulted):
    """The consistency check reads a peer's last valid yaw rate from the chunks before also when the
    peer has no item in this chunk (the per-frame gate does): chunks of one frame around a gyro spike."""
    cfg, _ = faulted
    _, frames = fuzz.clean_log(3.0)
    f = fuzz.Faults(cfg, frames)
    t_fault = f.add_to_signal("WS2_Gyro", "GyroZ", 1.5, 1.0)
    fa = arrays_from_messages(f.frames)
    per = FrameDecoder(cfg)
    for i in range(len(fa)):
        per.decode(fa.message(i))
    i0, i1 = np.searchsorted(fa.ts, [t_fault - 0.05, t_fault + 0.05])
    splits = [0, *range(int(i0), int(i1)), len(fa)]
    for stacked in (True, False):  # both ways of the gate (one-frame chunks: the stacked one)
        dec = BatchDecoder(cfg)
        if not stacked:
            dec.ref.gate.check_arrays = dec.ref.gate._check_by_node
        for a, b in zip(splits[:-1], splits[1:], strict=True):
            dec.decode(fa.slice(a, b))
        assert dec.stats() == per.stats()
        assert dec.stats()["nodes"]["WS2"]["inconsistent"] == 1
