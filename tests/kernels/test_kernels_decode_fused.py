"""The fused chunk decode (``ae_decode_chunk``, edge/kernels/src/decode_chunk.c; docs/kernels-decode.md)
against the numpy reference (``BatchDecoder(compiled=False)``).

A simulated run (samples, 1 Hz status heartbeats, 10 Hz GNSS position and motion frames) with one kind
of damage at a time goes through both decoders in the same successive chunks; after every call the
decoded items (and whether there is a status array at all), and at the end every counter, the log
lines in their order, the ids' and nodes' carried state, the health and fix records and the gate's
state must be the same. Each case also asserts which way the compiled decoder took: the fused call
finished (``done``) or the step-by-step path ran (``fallback``)."""

from __future__ import annotations

import numpy as np
import pytest

import edge.decode.batch as batch
from edge.bench import fuzz
from edge.decode.batch import STACKED_MAX_FRAMES, BatchDecoder, FrameArrays, arrays_from_messages
from edge.decode.integrity import frame_crc

DONE, FALLBACK = 0, 1


@pytest.fixture(scope="module")
def sim():
    cfg, frames = fuzz.clean_log(5.0)
    return cfg, frames, arrays_from_messages(frames)


def _copy(fa: FrameArrays) -> FrameArrays:
    return FrameArrays(
        fa.ts.copy(),
        fa.key.copy(),
        fa.length.copy(),
        fa.data.copy(),
        fa.error.copy(),
        fa.remote.copy(),
        dict(fa.read_stats),
    )


def _take(fa: FrameArrays, keep: np.ndarray) -> FrameArrays:
    return FrameArrays(
        fa.ts[keep],
        fa.key[keep],
        fa.length[keep],
        np.ascontiguousarray(fa.data[keep]),
        fa.error[keep],
        fa.remote[keep],
        dict(fa.read_stats),
    )


def _rows(fa: FrameArrays, fid: int, t_from: float) -> np.ndarray:
    """Indices of the frames of id ``fid`` from ``t_from`` s into the log on."""
    return np.flatnonzero((fa.key == fid) & (fa.ts - fa.ts[0] >= t_from))


def _state(dec: BatchDecoder) -> tuple:
    ref, gate = dec.ref, dec.ref.gate
    ids = {k: (s.gen, s.last_ts, s.back_run, s.last_counter, s.last_counter_ts) for k, s in ref._ids.items()}
    grads = tuple((g.ref, g.ref_t, g.rej, g.rej_t, g.rej_c) for n in gate.nodes for g in gate._grad[n])
    tl = ref.timeline
    return (
        dec.stats(),
        ids,
        dict(ref.last_seen),
        ref.now,
        repr(ref.health),  # (repr: the types too, 1 against 1.0)
        repr(ref.latest_fix),
        repr(ref._position),
        (tl.now, tl.generation, tl._cand_now),
        grads,
        dict(gate._yaw),
        gate.flagged,
    )


def _record(dec: BatchDecoder) -> list:
    """Every log line the decoder would write (rate-limited or not), with the count at that time."""
    lines: list = []
    ref = dec.ref
    ref._log = lambda node, reason, text: lines.append(
        (node, reason, text, ref.counts.get(node, {}).get(reason))
    )
    return lines


def _run(cfg, fa: FrameArrays, splits: list[int], compiled: bool):
    dec = BatchDecoder(cfg, compiled=compiled)
    lines = _record(dec)
    out = []
    for a, b in zip(splits[:-1], splits[1:], strict=True):
        d = dec.decode(fa.slice(a, b))
        ref = dec.ref
        after = (dec.stats(), repr(ref.latest_fix), repr(ref._position), ref.timeline.now)  # (not the gate)
        out.append((d.ts, d.node_idx, d.values, d.speed, d.status, after))
    return dec, out, lines


def _compare(cfg, fa: FrameArrays, splits: list[int]) -> list[int]:
    """Both decoders over the same chunks; the compiled one's report codes per kind of call."""
    ref, ref_out, ref_lines = _run(cfg, fa, splits, False)
    dec, out, lines = _run(cfg, fa, splits, True)
    for x, y in zip(out, ref_out, strict=True):
        for u, v in zip(x[:4], y[:4], strict=True):
            assert u.dtype == v.dtype and u.shape == v.shape
            assert np.array_equal(u, v, equal_nan=True)
        assert (x[4] is None) == (y[4] is None)
        if y[4] is not None:
            assert x[4].dtype == y[4].dtype and np.array_equal(x[4], y[4])
        assert x[5] == y[5]  # the counters, the fix and the timeline after every call
    assert _state(dec) == _state(ref)
    assert lines == ref_lines
    return [0, 0, 0, 0] if dec._fused is None else dec._fused.codes


def _chunks(n: int, size: int = 325) -> list[int]:
    return [*range(0, n, size), n]


def test_clean_live_chunks_take_one_fused_call(compiled, sim):
    cfg, _, fa = sim
    codes = _compare(cfg, fa, _chunks(len(fa)))
    assert codes[DONE] == len(_chunks(len(fa))) - 1 and codes[FALLBACK] == 0


def _damage(kind: str, fa: FrameArrays, frames, cfg) -> FrameArrays:
    """One kind of damage, at a few places of the log."""
    g = _copy(fa)
    at = (1.0, 2.2, 3.4)
    if kind == "unknown_id":
        for t in at:
            g.key[_rows(g, 0x103, t)[0]] = 0x7EE
    elif kind == "crc":
        for t in at:
            g.data[_rows(g, 0x104, t)[0], 3] ^= 0x10
    elif kind == "dlc":
        for t in at:
            g.length[_rows(g, 0x112, t)[0]] = 6
    elif kind == "nan_time":
        for t in at:
            g.ts[_rows(g, 0x101, t)[0]] = np.nan
    elif kind == "error_remote":
        for t in at:
            g.error[_rows(g, 0x105, t)[0]] = True
            g.remote[_rows(g, 0x106, t)[1]] = True
    elif kind == "counter_jump":
        drop = np.concatenate([_rows(g, 0x111, t)[:3] for t in at])
        g = _take(g, np.setdiff1d(np.arange(len(g)), drop))
    elif kind == "counter_repeat":
        rows = [int(_rows(g, 0x102, t)[0]) for t in at]
        order = np.sort(np.concatenate([np.arange(len(g)), rows]))  # each one twice, one after the other
        g = _take(g, order)
    elif kind == "stale_node":
        node_ids = (0x104, 0x114, 0x704)
        gone = np.isin(g.key, node_ids) & (g.ts - g.ts[0] > 2.0) & (g.ts - g.ts[0] < 2.3)
        g = _take(g, ~gone)
    elif kind == "implausible":
        f = fuzz.Faults(cfg, frames)
        f.add_to_signal("WS2_Gyro", "GyroZ", 1.5, 1.0)
        f.add_to_signal("WS1_Accel", "AccelY", 2.5, 30.0)
        f.saturate("BG1_Accel", "AccelY", 3.5)
        f.saturate("WS3_Accel", "AccelZ", 4.0, status_bit=None)
        g = arrays_from_messages(f.frames)
    elif kind == "gnss_out_of_range":
        for t in at:  # a GNSS motion frame with every byte set (valid CRC): fields out of their range
            i = _rows(g, 0x301, t)[0]
            g.data[i, :7] = 0xFF
            g.data[i, 7] = frame_crc(0x301, bytes(g.data[i, :8]))
    elif kind == "time_backwards":
        for t in at:
            i = _rows(g, 0x113, t)[2]
            g.ts[i] = g.ts[_rows(g, 0x113, t)[0]] - 0.002
    elif kind == "off_timeline":
        for t in at:
            g.ts[_rows(g, 0x115, t)[0]] += 0.4
    else:
        raise AssertionError(kind)
    return g


# the damage the fused call finishes itself, and the damage that sends a chunk the step-by-step way
FUSED = [
    "unknown_id",
    "crc",
    "dlc",
    "nan_time",
    "error_remote",
    "counter_jump",
    "counter_repeat",
    "stale_node",
    "implausible",
    "gnss_out_of_range",
]
FALLS_BACK = ["time_backwards", "off_timeline"]


@pytest.mark.parametrize("kind", FUSED + FALLS_BACK)
def test_damaged_chunks_give_the_reference_bits(compiled, sim, kind):
    cfg, frames, fa = sim
    g = _damage(kind, fa, frames, cfg)
    codes = _compare(cfg, g, _chunks(len(g)))
    st = BatchDecoder(cfg, compiled=False)
    st.decode(g)
    stats = st.stats()
    counted = {
        "unknown_id": stats["unknown_id"],
        "error_remote": stats["error_frame"] + stats["remote_frame"],
        "crc": stats["nodes"]["WS4"]["crc"],
        "dlc": stats["nodes"]["WS2"]["dlc"],
        "nan_time": stats["nodes"]["WS1"]["bad_timestamp"],
        "counter_jump": stats["nodes"]["WS1"]["counter_jump"],
        "counter_repeat": stats["nodes"]["WS2"]["counter_repeat"],
        "stale_node": stats["nodes"]["WS4"]["stale"],
        "implausible": sum(
            stats["nodes"][n][r] for n in stats["nodes"] for r in ("saturated", "gradient", "inconsistent")
        ),
        "gnss_out_of_range": stats["nodes"]["GNSS"]["out_of_range"],
        "time_backwards": stats["nodes"]["WS3"]["time_backwards"],
        "off_timeline": stats["nodes"]["BG1"]["time_jump"],
    }[kind]
    assert counted > 0  # the damage was there to be counted
    if kind in FUSED:
        assert codes[FALLBACK] == 0 and codes[DONE] > 0
    else:
        assert codes[FALLBACK] >= 1 and codes[DONE] > 0


def test_chunk_sizes_empty_one_frame_and_above_the_stacked_limit(compiled, sim):
    """0-frame calls, runs of 1-frame calls, and a call of more than STACKED_MAX_FRAMES frames (fused
    as well: the kernel takes every size, as a replay's chunks), with damage around them."""
    cfg, frames, fa = sim
    g = _damage("crc", _damage("counter_jump", fa, frames, cfg), frames, cfg)
    n = len(g)
    big = STACKED_MAX_FRAMES + 500
    assert n > big + 1200
    splits = [0, 0, 1, 2, 3, 3, 300, *range(301, 340), 700, 700, 700 + big, *range(700 + big + 1, n, 97), n]
    codes = _compare(cfg, g, sorted(set(splits)) + [n])
    assert codes[DONE] > 40 and codes[FALLBACK] == 0


def test_switching_paths_between_calls_carries_the_state(compiled, sim):
    """The fused, the step-by-step compiled and the numpy path in turn on one decoder."""
    cfg, frames, fa = sim
    g = _damage("implausible", fa, frames, cfg)
    splits = _chunks(len(g), 211)
    ref, ref_out, ref_lines = _run(cfg, g, splits, False)
    dec = BatchDecoder(cfg, compiled=True)
    lines = _record(dec)
    gate = dec.ref.gate
    for k, (a, b) in enumerate(zip(splits[:-1], splits[1:], strict=True)):
        dec.compiled = gate.compiled = k % 3 != 2
        if k % 3 == 1:  # the step-by-step compiled path: the gate called through its method
            gate.check_arrays = gate.check_arrays
        else:
            gate.__dict__.pop("check_arrays", None)
        d = dec.decode(g.slice(a, b))
        y = ref_out[k]
        for u, v in zip((d.ts, d.node_idx, d.values, d.speed), y[:4], strict=True):
            assert np.array_equal(u, v, equal_nan=True)
    assert _state(dec) == _state(ref)
    assert lines == ref_lines
    assert dec._fused.codes[DONE] > 5


def test_an_id_decoded_frame_by_frame_falls_back(compiled, sim, monkeypatch):
    """A known id whose layout the vectorised decoder does not take (here the status heartbeat, made
    so by hand) goes through the per-frame decoder: the step-by-step path."""
    cfg, _, fa = sim
    real = batch._vectorisable
    monkeypatch.setattr(batch, "_vectorisable", lambda spec: spec.kind != "status" and real(spec))
    codes = _compare(cfg, fa, _chunks(len(fa)))
    assert codes[FALLBACK] > 0 and codes[DONE] > 0


def test_context_slots_agree_with_the_kernel(compiled, sim):
    cfg, _, fa = sim
    dec = BatchDecoder(cfg, compiled=True)
    dec.decode(fa.slice(0, 100))
    f = dec._fused
    assert f is not None and f.codes[DONE] == 1
    import edge.kernels as kernels

    assert kernels.function("ae_decode_chunk_slots", [])() == len(f.SLOTS)


def test_layouts_left_to_python_give_the_reference_bits(compiled, sim):
    """A GNSS layout the kernel's tables do not cover (``partial``: Python's scatter and gate finish)
    and a status layout read the reference way (``_decode_other``), forced here on the shipped DBC."""
    cfg, frames, fa = sim
    g = _damage("implausible", fa, frames, cfg)
    splits = _chunks(len(g))
    ref, ref_out, ref_lines = _run(cfg, g, splits, False)
    dec = BatchDecoder(cfg, compiled=True)
    lines = _record(dec)
    for k, (a, b) in enumerate(zip(splits[:-1], splits[1:], strict=True)):
        d = dec.decode(g.slice(a, b))
        f = dec._fused
        if k == 0:  # the first half: the status layouts the reference way
            for i in list(f.health):
                f.health[i] = None
        if k == len(splits) // 2:  # the second half: the GNSS motion layout too
            rows = {sp.kind: i for i, sp in enumerate(dec._stack.specs)}
            f._alive["MOTION"][rows["gnss_motion"]] = 2
        y = ref_out[k]
        for u, v in zip((d.ts, d.node_idx, d.values, d.speed, d.status), y[:5], strict=True):
            assert np.array_equal(u, v, equal_nan=True)
    assert _state(dec) == _state(ref)
    assert lines == ref_lines
    assert dec._fused.codes[DONE] > 5 and dec._fused.codes[3] > 5  # done and partial
