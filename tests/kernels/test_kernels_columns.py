"""The compiled column conversion (edge/kernels/src/columns.c, ``columns_fill``) against its numpy
reference (``edge.decode.batch.arrays_from_columns(..., compiled=False)``): the same FrameArrays --
dtypes, shapes, contiguity, values bit for bit -- on real python-can Messages from a virtual bus and
from recorded logs, and on every kind of frame; on input the C code does not take (anything but
what the reader appends) it declines and the numpy code's result or error is what comes out."""

from __future__ import annotations

import math
from pathlib import Path

import can
import numpy as np
import pytest

from edge.decode import batch
from edge.decode.batch import EXTENDED_FLAG, FrameArrays, LogChunks, arrays_from_columns, arrays_from_messages
from edge.sources.bus import FLAG_ERROR, FLAG_EXTENDED, FLAG_REMOTE, FrameColumns

DATA = Path(__file__).resolve().parents[1] / "data" / "python-can"
FIELDS = ("ts", "key", "length", "data", "error", "remote")


def _both(cols: FrameColumns) -> tuple[FrameArrays, FrameArrays]:
    """(compiled, numpy) arrays of the columns; the C code is checked to take them (not to decline
    into the numpy code, which would make the comparison empty)."""
    args = (cols.timestamp, cols.arbitration_id, cols.flags, cols.data)
    width = max([8, *map(len, cols.data)])
    assert _fill(args, width=width)[0] == width
    return arrays_from_columns(*args, compiled=True), arrays_from_columns(*args, compiled=False)


def _assert_identical(got: FrameArrays, want: FrameArrays) -> None:
    for name in FIELDS:
        x, y = getattr(got, name), getattr(want, name)
        assert x.dtype == y.dtype and x.shape == y.shape, (name, x.dtype, x.shape, y.dtype, y.shape)
        assert x.flags.c_contiguous and y.flags.c_contiguous, name
        if name == "ts":  # bit for bit: NaN payloads and the sign of zero too
            np.testing.assert_array_equal(x.view(np.int64), y.view(np.int64), err_msg=name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert got.read_stats == want.read_stats


def _fill(cols_or_lists, n: int | None = None, width: int = 8):
    """The C function called directly: (its return value, the arrays it was given)."""
    ts, ids, flags, data = cols_or_lists
    n = len(ts) if n is None else n
    out = (
        np.full(n, -1.0),
        np.full(n, -1, dtype=np.int64),
        np.full(n, -1, dtype=np.int64),
        np.full((n, width), 0xAA, dtype=np.uint8),
        np.ones(n, dtype=bool),
        np.ones(n, dtype=bool),
    )
    fill = batch._columns_fill(True)
    got = fill(ts, ids, flags, data, FLAG_EXTENDED, FLAG_ERROR, FLAG_REMOTE, EXTENDED_FLAG, *out)
    return got, out


def _every_kind() -> list[can.Message]:
    """Standard, extended, short, empty, error, remote (with a requested length), CAN FD up to 64 bytes
    with bit rate switch / error state, NaN, +-inf and -0.0 times, the largest ids."""
    return [
        can.Message(timestamp=10.0, arbitration_id=0x123, data=bytes(range(8)), is_extended_id=False),
        can.Message(timestamp=10.001, arbitration_id=0x18FF0102, data=b"\x01\x02\x03", is_extended_id=True),
        can.Message(timestamp=10.002, arbitration_id=0x7FF, data=b"", is_extended_id=False),
        can.Message(timestamp=10.003, arbitration_id=0x20000004, is_error_frame=True, data=bytes(8)),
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
            timestamp=math.inf, arbitration_id=0x101, data=b"\xff" * 12, is_fd=True, is_extended_id=False
        ),
        can.Message(timestamp=-math.inf, arbitration_id=0x1FFFFFFF, data=b"\x80" * 7, is_extended_id=True),
        can.Message(timestamp=-0.0, arbitration_id=0, data=b"\x00", is_extended_id=False),
        can.Message(
            timestamp=10.01, arbitration_id=0x7FF, data=b"\x55" * 48, is_fd=True, is_extended_id=False
        ),
    ]


def test_every_kind_of_frame_from_a_virtual_bus(compiled, request):
    """Real received Messages (bytearray payloads, python-can's own types) of every kind, as the
    live reader turns them into columns; also against arrays_from_messages of the same frames."""
    channel = f"cols-{request.node.name}"
    rx = can.Bus(interface="virtual", channel=channel)
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    try:
        sent = _every_kind()
        for m in sent:
            tx.send(m)
        seen = [rx.recv(5.0) for _ in sent]
    finally:
        tx.shutdown()
        rx.shutdown()
    assert all(m is not None for m in seen) and all(type(m.data) is bytearray for m in seen)
    cols = FrameColumns.of(seen)
    got, want = _both(cols)
    _assert_identical(got, want)
    _assert_identical(got, arrays_from_messages(cols.frames()))
    assert got.data.shape == (len(seen), 64)
    assert got.key[1] == 0x18FF0102 | EXTENDED_FLAG and got.key[0] == 0x123
    assert got.error.tolist() == [m.is_error_frame for m in seen]
    assert got.remote.tolist() == [m.is_remote_frame for m in seen]
    assert got.length.tolist() == [len(m.data) for m in seen]
    assert got.data[4].tolist() == [0] * 64 and got.data[5].tolist() == list(range(64))
    assert got.data[8, :8].tolist() == [0x80] * 7 + [0]
    # each prefix (down to one frame, and none) too: another width, the classic-only case
    for k in (0, 1, 2, 5, 7, 9):
        part = cols.tail(0)
        part.truncate(k)
        _assert_identical(*_both(part))


@pytest.mark.parametrize(
    "name",
    [
        "logfile.asc",
        "test_CanErrorFrames.asc",
        "test_CanFdMessage64.asc",
        "test_CanRemoteMessage.asc",
        "test_CanFdMessage.blf",
        "test_CanErrorFrameExt.blf",
        "test_CanMessage.blf",
    ],
)
def test_recorded_logs(compiled, name):
    """Frames of python-can's own recorded logs: through LogChunks (bytes payloads of Frame records)
    and through python-can's LogReader (its Messages, bytearray payloads), also mixed."""
    path = DATA / name
    frames = [fa.message(k) for fa in LogChunks(path) for k in range(len(fa))]
    assert frames, name
    via_chunks = FrameColumns.of(frames)
    _assert_identical(*_both(via_chunks))
    with can.LogReader(path) as reader:
        msgs = list(reader)
    via_reader = FrameColumns.of(msgs)
    _assert_identical(*_both(via_reader))
    mixed = FrameColumns.of(msgs)
    mixed.data = [bytes(d) if k % 2 else bytearray(d) for k, d in enumerate(mixed.data)]
    got, want = _both(mixed)
    _assert_identical(got, want)
    # the values are the frames' own, not just the same as the reference's
    assert got.length.tolist() == [len(m.data) for m in msgs]
    assert [bytes(got.data[k, : len(m.data)]) for k, m in enumerate(msgs)] == [bytes(m.data) for m in msgs]


def test_classic_frames_of_a_simulated_log_in_live_sized_calls(compiled):
    """The synthetic 6-node log's classic 8-byte frames in 347-frame calls (the live block size)."""
    from edge.bench.replay import synth_frames
    from edge.config import load_config

    msgs = synth_frames(load_config(), 2.0)
    for start in range(0, len(msgs), 347):
        cols = FrameColumns.of(msgs[start : start + 347])
        got, want = _both(cols)
        _assert_identical(got, want)
        assert got.data.shape == (len(cols), 8)


def test_random_columns_bit_for_bit(compiled):
    """Random times (NaN, inf, subnormal), ids, all 64 flag combinations, payloads of 0-64 bytes of
    both kinds, in blocks of 0 to 300 frames."""
    rng = np.random.default_rng(16)
    specials = [math.nan, math.inf, -math.inf, -0.0, 5e-324, 1.7976931348623157e308]
    for _ in range(40):
        n = int(rng.integers(0, 300))
        longest = int(rng.choice([0, 3, 8, 8, 12, 64]))
        cols = FrameColumns()
        for _ in range(n):
            t = float(rng.choice(specials)) if rng.random() < 0.05 else float(rng.uniform(-1e9, 2e9))
            cols.timestamp.append(t)
            cols.arbitration_id.append(int(rng.integers(0, 1 << 29)))
            cols.flags.append(int(rng.integers(0, 64)))
            payload = bytes(rng.integers(0, 256, int(rng.integers(0, longest + 1)), dtype=np.uint8))
            cols.data.append(payload if rng.random() < 0.5 else bytearray(payload))
        got, want = _both(cols)
        _assert_identical(got, want)


def test_a_longer_payload_asks_for_its_row_width_and_writes_nothing(compiled):
    """The contract arrays_from_columns relies on: with rows of another width the C code returns
    the width it needs and leaves the arrays as they were."""
    lists = ([1.0, 2.0], [0x10, 0x11], [0, 1], [b"\x01" * 8, bytearray(b"\x02" * 20)])
    got, out = _fill(lists, width=8)
    assert got == 20
    assert out[0].tolist() == [-1.0, -1.0] and (out[3] == 0xAA).all() and out[4].all()
    got, out = _fill(lists, width=20)
    assert got == 20
    assert out[0].tolist() == [1.0, 2.0] and out[1].tolist() == [0x10, 0x11 | EXTENDED_FLAG]
    assert out[2].tolist() == [8, 20] and out[3][0].tolist() == [1] * 8 + [0] * 12
    assert out[3][1].tolist() == [2] * 20 and not out[4].any() and not out[5].any()


# input the reader never produces: the C code declines (returns None) and the reference decides
DECLINED = {
    "str payload": ([1.0], [0x100], [0], ["abcdefgh"]),
    "None payload": ([1.0], [0x100], [0], [None]),
    "memoryview payload": ([1.0], [0x100], [0], [memoryview(b"12345678")]),
    "bytes subclass payload": ([1.0], [0x100], [0], [type("B", (bytes,), {})(b"12345678")]),
    "None time": ([1.0, None], [0x100, 0x101], [0, 0], [bytes(8), bytes(8)]),
    "int time": ([1, 2.5], [0x100, 0x101], [0, 0], [bytes(8), bytes(8)]),
    "numpy float time": ([np.float64(1.5)], [0x100], [0], [bytes(8)]),
    "str time": (["1.5"], [0x100], [0], [bytes(8)]),
    "float id": ([1.0], [256.0], [0], [bytes(8)]),
    "bool flags": ([1.0], [0x100], [True], [bytes(8)]),
    "numpy int id": ([1.0], [np.int64(0x100)], [0], [bytes(8)]),
    "id beyond int64": ([1.0], [1 << 64], [0], [bytes(8)]),
    "None id": ([1.0], [None], [0], [bytes(8)]),
    "fewer ids": ([1.0, 2.0], [0x100], [0, 0], [bytes(8), bytes(8)]),
    "fewer flags": ([1.0, 2.0], [0x100, 0x101], [0], [bytes(8), bytes(8)]),
    "fewer payloads": ([1.0, 2.0], [0x100, 0x101], [0, 0], [bytes(8)]),
    "tuple of times": ((1.0,), [0x100], [0], [bytes(8)]),
}


def _reference(lists):
    try:
        return arrays_from_columns(*lists, compiled=False), None
    except Exception as exc:  # the reference's own error is what the compiled path must give
        return None, exc


@pytest.mark.parametrize("case", list(DECLINED))
def test_input_the_reader_never_makes_goes_to_the_reference(compiled, case):
    lists = DECLINED[case]
    got, _ = _fill(lists, n=len(lists[0]))
    assert got is None, case  # declined: the numpy code runs
    want, error = _reference(lists)
    if error is not None:
        with pytest.raises(type(error)):
            arrays_from_columns(*lists, compiled=True)
    else:
        _assert_identical(arrays_from_columns(*lists, compiled=True), want)


def test_reference_outcomes_of_the_declined_cases():
    """What the reference does with them (so the test above compares against something definite)."""
    assert isinstance(_reference(DECLINED["str payload"])[1], TypeError)
    assert isinstance(_reference(DECLINED["id beyond int64"])[1], OverflowError)
    assert isinstance(_reference(DECLINED["fewer ids"])[1], ValueError)
    assert math.isnan(_reference(DECLINED["None time"])[0].ts[1])
    assert _reference(DECLINED["int time"])[0].ts.tolist() == [1.0, 2.5]


def test_wrong_output_arrays_are_refused(compiled):
    fill = batch._columns_fill(True)
    lists = ([1.0], [0x100], [0], [bytes(8)])
    bits = (FLAG_EXTENDED, FLAG_ERROR, FLAG_REMOTE, EXTENDED_FLAG)
    good = [np.empty(1), np.empty(1, np.int64), np.empty(1, np.int64), np.empty((1, 8), np.uint8),
            np.empty(1, bool), np.empty(1, bool)]  # fmt: skip
    assert fill(*lists, *bits, *good) == 8
    bad_cases = {
        0: np.empty(1, np.float32),  # another dtype
        1: np.empty(1, np.uint64),  # unsigned
        2: np.empty(2, np.int64),  # another length
        4: np.empty(1, np.uint8),  # uint8 where bool is asked
        5: b"\x00",  # read-only
    }
    for where, bad in bad_cases.items():
        args = list(good)
        args[where] = bad
        with pytest.raises((TypeError, BufferError, ValueError)):
            fill(*lists, *bits, *args)
    two = ([1.0, 2.0], [0x100, 0x101], [0, 0], [bytes(8), bytes(8)])
    strided = [np.empty(4)[::2], np.empty(2, np.int64), np.empty(2, np.int64), np.empty((2, 8), np.uint8),
               np.empty(2, bool), np.empty(2, bool)]  # fmt: skip
    with pytest.raises((TypeError, BufferError, ValueError)):  # not C-contiguous
        fill(*two, *bits, *strided)
    strided[0] = np.empty(2)
    assert fill(*two, *bits, *strided) == 8
    with pytest.raises(TypeError):
        fill(*lists, *bits)  # too few arguments


def test_the_environment_decides_once_and_explicit_arguments_override(compiled, monkeypatch):
    try:
        monkeypatch.setenv("ADHESION_EDGE_KERNELS", "python")
        batch._columns_fill_env.cache_clear()
        assert batch._columns_fill_env() is None
        monkeypatch.setenv("ADHESION_EDGE_KERNELS", "auto")
        assert batch._columns_fill_env() is None  # decided at first use, kept
        batch._columns_fill_env.cache_clear()
        assert batch._columns_fill_env() is not None
        assert batch._columns_fill(False) is None and batch._columns_fill(True) is not None
    finally:
        batch._columns_fill_env.cache_clear()


def test_pipeline_estimates_from_columns_are_the_same_either_way(compiled, monkeypatch):
    """The live path end to end: the reader's columns of real Messages in live-sized batches through
    ``Pipeline.feed_batch`` (vectorised), the columns made into arrays by the C code or by numpy:
    the same estimates, bit for bit (the arrays are, and everything after them is the same code)."""
    from edge.bench.replay import synth_frames
    from edge.config import load_config
    from edge.pipeline import Pipeline

    cfg = load_config()
    msgs = synth_frames(cfg, 4.0)
    for m in msgs[::2]:  # python-can's receive type, as the live reader sees it, and bytes
        m.data = bytearray(m.data)
    fill, calls = batch._columns_fill(True), []

    def counted(*args):
        calls.append(len(args[0]))
        return fill(*args)

    rows = {}
    for way in ("compiled", "numpy"):
        monkeypatch.setattr(batch, "_columns_fill_env", lambda w=way: counted if w == "compiled" else None)
        pipe = Pipeline(cfg)
        pipe.vector_min_frames = 0
        out = []
        for start in range(0, len(msgs), 347):
            out.extend(pipe.feed_batch(FrameColumns.of(msgs[start : start + 347])))
        out.extend(pipe.finish())
        rows[way] = [e.as_dict() for e in out]
    assert len(rows["compiled"]) > 100 and sum(calls) == len(msgs)  # every frame went through C once
    assert repr(rows["compiled"]) == repr(rows["numpy"])  # (repr: NaN fields compare equal too)
