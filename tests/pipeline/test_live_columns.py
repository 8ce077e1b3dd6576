"""The reader thread's column hand-over (``LiveFrameSource.get_columns`` -> ``FrameColumns`` ->
``Pipeline.feed_batch``): the same frames, arrays, counts and estimates as the Frame hand-over.

Real python-can virtual buses throughout; waits are on the reader's progress signal (``wait_taken``)
and the consumer's condition, never fixed sleeps."""

from __future__ import annotations

import math
import threading
import time

import can
import numpy as np
import pytest

import edge.sim.run as sim_run
from edge.config import CanBusConfig
from edge.decode.batch import FrameArrays, arrays_from_columns, arrays_from_messages
from edge.paths import SCENARIO_DIR
from edge.pipeline import VECTOR_MIN_FRAMES, Pipeline, _concat_arrays
from edge.records import Frame
from edge.sources.bus import FrameColumns, LiveFrameSource, frame_from_message

HANG_GUARD = 60.0  # seconds: the limit of every wait here, a guard against a hang, not a timing assertion


def _wait(cond, what: str) -> None:
    """Poll ``cond``: only for the service loop's frame count, which has no signal of its own."""
    deadline = time.monotonic() + HANG_GUARD
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.0005)


def _take_all(src: LiveFrameSource, n: int) -> FrameColumns:
    out = FrameColumns()
    deadline = time.monotonic() + 60.0
    while len(out) < n and time.monotonic() < deadline:
        out.extend(src.get_columns(1.0))
    return out


def _odd_messages() -> list[can.Message]:
    """Every kind of frame python-can hands a reader: standard, extended, short, empty, error,
    remote (with a requested length), CAN FD with bit rate switch / error state, a NaN time."""
    return [
        can.Message(timestamp=10.0, arbitration_id=0x123, data=bytes(range(8)), is_extended_id=False),
        can.Message(timestamp=10.001, arbitration_id=0x18FF0102, data=b"\x01\x02\x03", is_extended_id=True),
        can.Message(timestamp=10.002, arbitration_id=0x7FF, data=b"", is_extended_id=False),
        can.Message(
            timestamp=10.003,
            arbitration_id=0x20000004,
            is_error_frame=True,
            data=bytes(8),
            is_extended_id=True,
        ),
        can.Message(
            timestamp=10.004, arbitration_id=0x321, is_remote_frame=True, dlc=4, is_extended_id=False
        ),
        can.Message(
            timestamp=10.005,
            arbitration_id=0x1ABCDE,
            data=bytes(range(64)),
            is_fd=True,
            bitrate_switch=True,
            error_state_indicator=True,
            is_extended_id=True,
        ),
        can.Message(timestamp=math.nan, arbitration_id=0x100, data=bytes(8), is_extended_id=False),
        can.Message(
            timestamp=10.007, arbitration_id=0x101, data=b"\xff" * 12, is_fd=True, is_extended_id=False
        ),
    ]


def _assert_same_arrays(a: FrameArrays, b: FrameArrays) -> None:
    for name in ("ts", "key", "length", "data", "error", "remote"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)


def test_columns_are_the_frames_frame_from_message_makes(request):
    channel = f"live-cols-{request.node.name}"
    src = LiveFrameSource(CanBusConfig(interface="virtual", channel=channel, receive_queue=100))
    plain = can.Bus(interface="virtual", channel=channel)  # python-can's own view of the same frames
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    try:
        sent = _odd_messages()
        for m in sent:
            tx.send(m)
        cols = _take_all(src, len(sent))
        seen = [plain.recv(5.0) for _ in sent]
    finally:
        tx.shutdown()
        plain.shutdown()
        src.close()
    assert len(cols) == len(sent) and src.stats()["dropped"] == 0
    want = [frame_from_message(m) for m in seen]
    got = cols.frames()
    assert [cols.frame(i) == cols[i] == f for i, f in enumerate(cols.frames()) if i != 6] == [True] * 7
    for g, w in zip(got, want, strict=True):  # (NaN != NaN: the time compared apart)
        assert math.isnan(w.timestamp) == math.isnan(g.timestamp)
        if not math.isnan(w.timestamp):
            assert g.timestamp == w.timestamp
        g.timestamp = w.timestamp = 0.0
        assert g == w
    assert got[4].dlc == 4 and got[4].data == b"" and got[5].is_fd and got[5].bitrate_switch
    # the arrays of the columns are those arrays_from_messages makes of the Frame records
    _assert_same_arrays(
        arrays_from_columns(cols.timestamp, cols.arbitration_id, cols.flags, cols.data),
        arrays_from_messages(cols.frames()),
    )


def test_arrays_from_columns_equals_arrays_from_messages_on_plain_and_empty_batches():
    frames = [Frame(1.0 + i * 1e-4, 0x100 + i % 7, i % 3 == 0, data=bytes([i % 256] * 8)) for i in range(500)]
    cols = FrameColumns.of(frames)
    _assert_same_arrays(
        arrays_from_columns(cols.timestamp, cols.arbitration_id, cols.flags, cols.data),
        arrays_from_messages(frames),
    )
    empty = FrameColumns()
    _assert_same_arrays(arrays_from_columns([], [], [], []), arrays_from_messages([]))
    assert len(empty) == 0 and empty.frames() == []
    # successive arrays of different widths join as the arrays of all the frames
    odd = [frame_from_message(m) for m in _odd_messages()]
    parts = [
        arrays_from_messages(frames[:10]),
        arrays_from_messages(odd),
        arrays_from_messages(frames[10:20]),
    ]
    _assert_same_arrays(_concat_arrays(parts), arrays_from_messages(frames[:10] + odd + frames[10:20]))


def test_a_full_queue_drops_and_counts_the_newest_frames(request):
    channel = f"live-cols-{request.node.name}"
    src = LiveFrameSource(CanBusConfig(interface="virtual", channel=channel, receive_queue=5))
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    try:
        for i in range(12):
            tx.send(
                can.Message(timestamp=float(i), arbitration_id=0x100, data=bytes(8), is_extended_id=False)
            )
        assert src.wait_taken(12, HANG_GUARD), "timed out waiting for the reader"
        assert src.stats()["queued"] == 5
        cols = src.get_columns(1.0)
    finally:
        tx.shutdown()
        src.close()
    stats = src.stats()
    assert (stats["received"], stats["dropped"], stats["queued"]) == (5, 7, 0)
    assert cols.timestamp == [0.0, 1.0, 2.0, 3.0, 4.0]  # the oldest kept, in order


def test_get_then_get_columns_hands_out_every_frame_once_in_order(request):
    channel = f"live-cols-{request.node.name}"
    src = LiveFrameSource(CanBusConfig(interface="virtual", channel=channel, receive_queue=100))
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    try:
        for i in range(6):
            tx.send(
                can.Message(timestamp=float(i), arbitration_id=0x100 + i, data=bytes(8), is_extended_id=False)
            )
        assert src.wait_taken(6, HANG_GUARD), "timed out waiting for the reader"
        first = src.get(1.0)
        assert src.stats()["queued"] == 5
        rest = _take_all(src, 5)
        assert src.get_columns(0.01).timestamp == [] and src.stats()["queued"] == 0
    finally:
        tx.shutdown()
        src.close()
    assert first.timestamp == 0.0 and first.arbitration_id == 0x100
    assert rest.timestamp == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert rest.arbitration_id == [0x101, 0x102, 0x103, 0x104, 0x105]


@pytest.fixture(scope="module")
def sim4():
    from edge.sim.scenario import load_scenario

    scenario = load_scenario(SCENARIO_DIR / "irregular-dry.yaml", overrides={"duration": 4.0})
    result = sim_run.simulate(scenario, frames=True)
    frames, cfg = list(result.frames), result.config
    ref_pipe = Pipeline(cfg)
    ref = [e for m in frames for e in ref_pipe.feed(m)]
    ref += ref_pipe.finish()
    return frames, cfg, ref


def _assert_same_estimates(got, want) -> None:
    assert len(got) == len(want) > 0
    for x, y in zip(got, want, strict=True):
        dx, dy = x.as_dict(), y.as_dict()
        for k, v in dx.items():
            if isinstance(v, float):
                np.testing.assert_allclose(
                    v, dy[k], rtol=1e-12, atol=1e-12 * max(1.0, abs(dy[k])), err_msg=k, equal_nan=True
                )
            else:
                assert v == dy[k], k


def _live(frames, cfg, channel: str, columns: bool, vector_min_frames: int):
    """``frames`` sent onto a virtual bus 40 at a time, read through LiveFrameSource with the hold
    window into feed_batch, as the service's run loop. Each 40 are sent once the reader has taken the
    last (with a hold window the consumer waits on it), or on a light bus once the consumer has (so
    no batch is large enough to be vectorised)."""
    src = LiveFrameSource(CanBusConfig(interface="virtual", channel=channel, receive_queue=len(frames) + 1))
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    pipe = Pipeline(cfg)
    pipe.vector_min_frames = vector_min_frames
    held = 0

    def send() -> None:
        for i in range(0, len(frames), 40):
            for m in frames[i : i + 40]:
                tx.send(
                    can.Message(
                        timestamp=m.timestamp,
                        arbitration_id=m.arbitration_id,
                        data=m.data,
                        is_extended_id=m.is_extended_id,
                    )
                )
            n = min(i + 40, len(frames))
            if vector_min_frames:
                with consumed:
                    ok = consumed.wait_for(lambda: taken[0] >= n, HANG_GUARD)  # noqa: B023 (n is current)
                assert ok, "timed out waiting for the consumer"
            else:
                assert src.wait_taken(n, HANG_GUARD), "timed out waiting for the reader"

    sender = threading.Thread(target=send)
    out = []
    got = 0
    taken = [0]
    consumed = threading.Condition()  # the consumer's progress, for the sender
    take = src.get_columns if columns else src.get_batch
    try:
        sender.start()
        deadline = time.monotonic() + 60.0  # guard against a hang only
        while got < len(frames) and time.monotonic() < deadline:
            hold = pipe.hold_window()
            held += hold is not None
            batch = take(0.2, hold=hold)
            assert isinstance(batch, FrameColumns if columns else list)
            got += len(batch)
            out += pipe.feed_batch(batch)
            with consumed:
                taken[0] = got
                consumed.notify_all()
        out += pipe.finish()
    finally:
        sender.join()
        tx.shutdown()
        src.close()
    assert src.stats()["dropped"] == 0 and got == len(frames) == pipe.frames
    return out, held, pipe


@pytest.mark.parametrize("vector_min_frames", [0, VECTOR_MIN_FRAMES], ids=["vectorised", "light-bus"])
def test_column_hand_over_gives_the_frame_hand_over_estimates(sim4, vector_min_frames):
    frames, cfg, ref = sim4
    by_cols, held, pipe = _live(frames, cfg, f"live-cols-e2e-{vector_min_frames}", True, vector_min_frames)
    by_frames, _, _ = _live(frames, cfg, f"live-frames-e2e-{vector_min_frames}", False, vector_min_frames)
    _assert_same_estimates(by_cols, by_frames)
    _assert_same_estimates(by_cols, ref)  # and both are the per-frame reference's
    if vector_min_frames == 0:
        assert held > 0  # the hold window was in use
    else:
        assert held == 0 and pipe._batch is None  # a light bus: every frame went frame by frame


def test_held_runs_of_frames_and_columns_join_in_arrival_order(sim4):
    frames, cfg, ref = sim4
    pipe = Pipeline(cfg)
    pipe.vector_min_frames = 0
    out = []
    step = 37  # never a whole block: runs of both kinds are held together
    for j, i in enumerate(range(0, len(frames), step)):
        chunk = frames[i : i + step]
        out += pipe.feed_batch(FrameColumns.of(chunk) if j % 3 else list(chunk))
    out += pipe.finish()
    _assert_same_estimates(out, ref)
    assert pipe.frames == len(frames)


@pytest.mark.parametrize("recorder", [False, True], ids=["columns", "recorder-frames"])
def test_the_service_loop_gives_the_reference_estimates_with_or_without_recorder(sim4, tmp_path, recorder):
    """EdgeService.run on a virtual bus: columns straight into feed_batch, or (with the black-box
    recorder, which needs Frame records and rounds their times to what it wrote) Frames."""
    import copy
    import dataclasses
    import json

    from edge.service import EdgeService

    frames, cfg, ref = sim4
    want = ref
    if recorder:  # the reference on the frames as recorded (their times rounded to what was written)
        from edge.sources.recorder import format_candump

        ref_pipe = Pipeline(cfg)
        rounded = []
        for m in frames:
            line = format_candump(m, "can0")
            r = copy.copy(m)
            r.timestamp = float(line[1 : line.index(")")])
            rounded.append(r)
        want = [e for m in rounded for e in ref_pipe.feed(m)] + ref_pipe.finish()
    channel = f"live-cols-service-{recorder}"
    cfg = dataclasses.replace(
        cfg,
        can=dataclasses.replace(cfg.can, interface="virtual", channel=channel, receive_queue=len(frames) + 1),
        recorder=dataclasses.replace(cfg.recorder, enabled=recorder, path=str(tmp_path / "frames.log")),
        estimator=dataclasses.replace(cfg.estimator, design_cache_dir=str(tmp_path / "design")),
    )
    service = EdgeService(
        cfg,
        zenoh_overrides={"listen/endpoints": '["tcp/127.0.0.1:0"]'},
        store_path=tmp_path / "events.sqlite",
        estimates_out=tmp_path / "estimates.jsonl",
    )
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    stop = threading.Event()
    loop = threading.Thread(target=service.run, args=(stop,))
    try:
        service.start()
        service.pipeline.vector_min_frames = 0  # the vectorised path (and the hold window) at once
        loop.start()
        for i in range(0, len(frames), 40):
            for m in frames[i : i + 40]:
                tx.send(
                    can.Message(
                        timestamp=m.timestamp, arbitration_id=m.arbitration_id, data=m.data,
                        is_extended_id=m.is_extended_id,
                    )
                )  # fmt: skip
            n = min(i + 40, len(frames))
            assert service.source.wait_taken(n, HANG_GUARD), "timed out waiting for the reader"
        _wait(lambda: service.frames == len(frames), "the service loop")
    finally:
        stop.set()
        loop.join(30.0)
        stats = service.source.stats() if service.source is not None else {}
        service.close()
        tx.shutdown()
    assert stats["dropped"] == 0 and stats["queued"] == 0
    lines = (tmp_path / "estimates.jsonl").read_text().splitlines()
    got = [json.loads(line) for line in lines]
    # the loop never calls finish(): the ticks of the frames still held (less than a block, how
    # many depends on how the frames were handed over) have no estimates yet; the rest are the
    # reference's, in order
    assert 0.9 * len(want) <= len(got) <= len(want)
    from edge.publish.publisher import jsonable

    for x, e in zip(got, want[: len(got)], strict=True):
        y = json.loads(json.dumps(jsonable(e.as_dict())))
        assert x.keys() == y.keys()
        for k, v in x.items():
            if isinstance(v, float) and isinstance(y[k], float):
                assert math.isclose(v, y[k], rel_tol=1e-12, abs_tol=1e-12 * max(1.0, abs(y[k]))), k
            else:
                assert v == y[k], k
    if recorder:
        assert len((tmp_path / "frames.log").read_text().splitlines()) == len(frames)
