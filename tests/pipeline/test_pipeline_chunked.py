"""The chunked path (live batches and streaming replay) against the per-frame reference.

The per-frame path (``Pipeline.feed``: cantools decoder per frame, streaming ``Aligner``, the
estimator every ``block_ticks`` ticks) is the reference. The chunked path (``Pipeline.feed_batch``:
resumable vectorised decoder and aligner) must give the same estimates in any split of the frames --
here the real estimator on a simulated run, to 1e-12 relative -- and the chunked log reader must
hand out the frames and read statistics of the whole-file reader, damage included.
"""

from __future__ import annotations

import math

import can
import numpy as np
import pytest
from conftest import make_frames, write_log

from edge.bench import fuzz
from edge.config import CanBusConfig
from edge.decode.batch import LogChunks, read_frames
from edge.pipeline import Pipeline, replay
from edge.sources.bus import LiveFrameSource

RTOL = 1e-12


@pytest.fixture(scope="module")
def sim_run():
    cfg, frames = fuzz.clean_log(9.0)
    return cfg, frames


def assert_same_estimates(ref: list, new: list) -> None:
    assert len(ref) == len(new) and len(ref) > 0
    for a, b in zip(ref, new, strict=True):
        da, db = a.as_dict(), b.as_dict()
        for k, x in da.items():
            y = db[k]
            if isinstance(x, float):
                if math.isnan(x) or math.isnan(y):
                    assert math.isnan(x) and math.isnan(y), (k, a.t)
                else:
                    assert abs(x - y) <= RTOL * max(abs(x), abs(y), 1e-300), (k, a.t, x, y)
            else:
                assert x == y, (k, a.t)


@pytest.fixture(scope="module")
def per_frame_reference(sim_run):
    cfg, frames = sim_run
    per = Pipeline(cfg)
    ref = []
    for m in frames:
        ref.extend(per.feed(m))
    ref.extend(per.finish())
    return per, ref


@pytest.mark.parametrize(
    ("vector_min", "max_batch"),
    [(0, 120), (None, 700)],
    ids=["always-vectorised", "switching-with-the-batch-size"],
)
def test_live_batches_give_the_per_frame_estimates(sim_run, per_frame_reference, vector_min, max_batch):
    cfg, frames = sim_run
    per, ref = per_frame_reference
    rng = np.random.default_rng(3)
    chunked = Pipeline(cfg)
    if vector_min is not None:
        chunked.vector_min_frames = vector_min
    new = []
    modes = set()
    i = 0
    while i < len(frames):
        # a reader thread's batches: a frame or a few ticks' worth, and (second case) now and then
        # a backlog of several blocks, which switches the pipeline to vectorised calls and back
        j = i + int(rng.integers(1, 120 if rng.random() < 0.8 else max_batch))
        new.extend(chunked.feed_batch(frames[i:j]))
        modes.add(chunked._mode)
        i = j
    new.extend(chunked.finish())
    assert "chunk" in modes and (vector_min == 0 or "frame" in modes)
    assert_same_estimates(ref, new)
    assert chunked.decoder.stats() == per.decoder.stats()
    assert chunked.stats()["aligner"] == per.aligner.stats()
    assert chunked.ticks == per.ticks
    # and the estimates came while the frames were fed, not all at the end
    assert sum(1 for e in new if e.t < frames[len(frames) // 2].timestamp) > len(new) // 3


@pytest.mark.parametrize("suffix", [".log", ".blf"])
def test_streaming_replay_equals_one_chunk(sim_run, tmp_path, suffix):
    cfg, frames = sim_run
    path = tmp_path / f"run{suffix}"
    write_log(frames, path)
    whole = replay(path, cfg, chunk_frames=len(frames) + 1)
    pieces = replay(path, cfg, chunk_frames=1777)
    per = replay(path, cfg, batch=False)
    assert_same_estimates(whole.estimates, pieces.estimates)
    assert_same_estimates(per.estimates, pieces.estimates)
    assert pieces.stats["decoder"] == whole.stats["decoder"] == per.stats["decoder"]
    assert pieces.stats["aligner"] == whole.stats["aligner"]
    assert pieces.stats["read"]["frames"] == len(frames)
    streamed: list = []
    r = replay(path, cfg, chunk_frames=5000, on_estimates=streamed.extend)
    assert r.estimates == [] and r.stats["estimates"] == len(streamed)
    assert_same_estimates(whole.estimates, streamed)


def _same_arrays(a, b) -> None:
    np.testing.assert_array_equal(a.ts, b.ts)
    np.testing.assert_array_equal(a.key, b.key)
    np.testing.assert_array_equal(a.length, b.length)
    np.testing.assert_array_equal(a.data[:, :8], b.data[:, :8])
    np.testing.assert_array_equal(a.error, b.error)
    np.testing.assert_array_equal(a.remote, b.remote)


def _joined(chunks):
    from edge.decode.batch import FrameArrays

    parts = list(chunks)
    return FrameArrays(
        ts=np.concatenate([p.ts for p in parts]),
        key=np.concatenate([p.key for p in parts]),
        length=np.concatenate([p.length for p in parts]),
        data=np.concatenate([p.data[:, :8] for p in parts]),
        error=np.concatenate([p.error for p in parts]),
        remote=np.concatenate([p.remote for p in parts]),
        read_stats=chunks.read_stats,
    ), len(parts)


@pytest.mark.parametrize("damage", ["none", "odd-line", "cut-last-line", "blf-cut"])
def test_chunked_reader_equals_the_whole_file_reader(tmp_path, damage):
    frames = make_frames(2.0)
    suffix = ".blf" if damage.startswith("blf") else ".log"
    path = tmp_path / f"x{suffix}"
    write_log(frames, path)
    raw = path.read_bytes()
    if damage == "odd-line":  # an unusual line in the middle of the file: careful reader from there
        lines = raw.split(b"\n")
        lines.insert(len(lines) // 2, b"this is not a frame")
        path.write_bytes(b"\n".join(lines))
    elif damage == "cut-last-line":
        path.write_bytes(raw[: raw.rstrip(b"\n").rfind(b"\n") + 10])  # inside the last timestamp
    elif damage == "blf-cut":
        path.write_bytes(raw[: len(raw) * 2 // 3])
    whole = read_frames(path)
    chunks = LogChunks(path, chunk_frames=300)
    joined, n = _joined(chunks)
    assert n > 2
    _same_arrays(whole, joined)
    ws = {k: v for k, v in whole.read_stats.items() if k != "fast_reader"}
    cs = {k: v for k, v in chunks.read_stats.items() if k != "fast_reader"}
    assert ws == cs
    if damage != "none":
        assert cs["error"] and (cs["malformed"] or cs["read_errors"])


def test_reader_thread_hands_over_batches_in_order_with_drops_counted():
    cfg = CanBusConfig(interface="virtual", channel="bus-batch-test", receive_queue=120)
    tx = can.Bus(interface="virtual", channel="bus-batch-test")
    src = LiveFrameSource(cfg, read_batch=16)
    try:
        for i in range(300):
            tx.send(can.Message(arbitration_id=i, data=bytes([i % 256]), is_extended_id=False))
        deadline = 200
        while src.stats()["received"] + src.stats()["dropped"] < 300 and deadline:
            src._stop.wait(0.05)
            deadline -= 1
        st = src.stats()
        assert st["received"] == 120 and st["dropped"] == 180 and st["queued"] == 120
        first = src.get(0.1)
        rest = src.get_batch(0.1)
        got = [first.arbitration_id] + [m.arbitration_id for m in rest]
        assert got == list(range(120))  # the first 120 in order; the newer ones were dropped
        assert src.get_batch(0.01) == [] and src.stats()["queued"] == 0
    finally:
        tx.shutdown()
        src.close()
