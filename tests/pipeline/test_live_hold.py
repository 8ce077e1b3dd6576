"""The reader keeps frames the pipeline could only hold (``get_batch(hold=...)``), and the live
source path with that hold gives the per-frame reference's estimates."""

from __future__ import annotations

import math
import threading
import time

import can
import numpy as np
import pytest

import edge.sim.run as sim_run
from edge.config import CanBusConfig
from edge.paths import SCENARIO_DIR
from edge.pipeline import Pipeline
from edge.sources.bus import LiveFrameSource

HANG_GUARD = 60.0  # seconds: the limit of a wait on the reader, a guard against a hang only


def _received(src: LiveFrameSource, n: int) -> None:
    src.wait_taken(n, HANG_GUARD)
    assert src.stats()["received"] == n


@pytest.fixture
def bus_pair(request):
    channel = f"live-hold-{request.node.name}"
    src = LiveFrameSource(CanBusConfig(interface="virtual", channel=channel, receive_queue=1000))
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    yield src, tx
    tx.shutdown()
    src.close()


def _send(tx, *stamps: float) -> None:
    for ts in stamps:
        tx.send(can.Message(timestamp=ts, arbitration_id=0x100, data=bytes(8), is_extended_id=False))


def test_frames_below_the_window_wait_for_the_timeout(bus_pair):
    src, tx = bus_pair
    _send(tx, 1.0, 2.0, 3.0)
    _received(src, 3)
    t0 = time.monotonic()
    got = src.get_batch(0.3, hold=(0.0, 10.0, 1000))
    assert time.monotonic() - t0 >= 0.29  # kept: nothing could be due
    assert [m.timestamp for m in got] == [1.0, 2.0, 3.0]  # handed over at the timeout all the same
    assert src.stats()["queued"] == 0


@pytest.mark.parametrize(
    "stamps, hold",
    [
        ((1.0, 2.0, 10.0), (0.0, 10.0, 1000)),  # a frame at the due instant
        ((-5.0, -4.0), (1.5, 10.0, 1000)),  # the latest frame below lo (time went back)
        ((math.nan,), (0.0, 10.0, 1000)),  # no finite time at all: the pipeline takes it at once
        ((1.0, 2.0, 3.0), (0.0, 10.0, 3)),  # as many frames as may be held
    ],
)
def test_a_reason_to_hand_over_wakes_the_consumer(bus_pair, stamps, hold):
    src, tx = bus_pair
    _send(tx, *stamps)
    _received(src, len(stamps))
    t0 = time.monotonic()
    got = src.get_batch(30.0, hold=hold)
    assert time.monotonic() - t0 < 10.0  # at once, not at the 30 s timeout
    assert len(got) == len(stamps)


def test_without_a_window_every_batch_is_handed_over(bus_pair):
    src, tx = bus_pair
    _send(tx, 1.0)
    _received(src, 1)
    assert [m.timestamp for m in src.get_batch(30.0)] == [1.0]
    assert src.get(0.01) is None


def test_live_source_with_hold_gives_the_per_frame_estimates():
    from edge.sim.scenario import load_scenario

    scenario = load_scenario(SCENARIO_DIR / "irregular-dry.yaml", overrides={"duration": 4.0})
    result = sim_run.simulate(scenario, frames=True)
    frames, cfg = list(result.frames), result.config
    ref_pipe = Pipeline(cfg)
    ref = [e for m in frames for e in ref_pipe.feed(m)] + ref_pipe.finish()

    channel = "live-hold-e2e"
    src = LiveFrameSource(CanBusConfig(interface="virtual", channel=channel, receive_queue=len(frames) + 1))
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    pipe = Pipeline(cfg)
    pipe.vector_min_frames = 0  # the vectorised path, whose hold window is used, from the first block
    held = 0

    def send() -> None:
        for i in range(0, len(frames), 40):
            for m in frames[i : i + 40]:
                tx.send(m)
            # 40 frames at a time, each once the reader has taken the last ones, so the consumer catches
            # up and waits on the window
            n = min(i + 40, len(frames))
            src.wait_taken(n, HANG_GUARD)

    sender = threading.Thread(target=send)
    live = []
    try:
        sender.start()
        got = 0
        deadline = time.monotonic() + 60.0  # guard against a hang only
        while got < len(frames) and time.monotonic() < deadline:
            hold = pipe.hold_window()
            held += hold is not None
            batch = src.get_batch(0.2, hold=hold)
            got += len(batch)
            live += pipe.feed_batch(batch)
        live += pipe.finish()
    finally:
        sender.join()
        tx.shutdown()
        src.close()
    assert held > 0  # the window was in use
    assert src.stats()["dropped"] == 0 and got == len(frames)
    assert len(live) == len(ref) > 0
    for x, y in zip(live, ref, strict=True):
        dx, dy = x.as_dict(), y.as_dict()
        for k, v in dx.items():
            if isinstance(v, float):
                np.testing.assert_allclose(v, dy[k], rtol=1e-12, atol=1e-12 * max(1.0, abs(dy[k])),
                                           err_msg=k, equal_nan=True)
            else:
                assert v == dy[k], k
