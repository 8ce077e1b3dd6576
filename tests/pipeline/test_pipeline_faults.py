"""Negative cases: each fault is counted or rejected, processing continues, later ticks are clean.

Every case runs the per-frame reference path and the vectorised batch path on the same frames and
checks that both count the same and give the same ticks.
"""

from __future__ import annotations

import copy

import can
import numpy as np
import pytest
from conftest import T0, StandInEstimator, encode, make_frames, us, write_log

from edge.align import align_arrays, concat_blocks
from edge.config import load_config
from edge.decode.batch import BatchDecoder, arrays_from_messages
from edge.decode.frame import FrameDecoder
from edge.decode.integrity import frame_crc
from edge.errors import ConfigError
from edge.pipeline import Pipeline, replay
from edge.records import Quality

DURATION = 4.0


def run_both(cfg, frames):
    blocks = []
    pipe = Pipeline(cfg, estimator=StandInEstimator(), on_block=blocks.append)
    for m in frames:
        pipe.feed(m)
    pipe.finish()
    per = concat_blocks(blocks)
    dec = BatchDecoder(cfg)
    items = dec.decode(arrays_from_messages(frames))
    bblocks, bcount = align_arrays(cfg, items.ts, items.node_idx, items.values, items.speed)
    bat = concat_blocks(bblocks)
    # the two paths agree exactly, fault or not
    assert dec.stats() == pipe.decoder.stats()
    assert bcount == pipe.aligner.stats()
    assert len(per) == len(bat)
    np.testing.assert_array_equal(per.t, bat.t)
    for n in per.data:
        np.testing.assert_array_equal(per.data[n], bat.data[n])
        np.testing.assert_array_equal(per.quality[n], bat.quality[n])
    np.testing.assert_array_equal(per.reset, bat.reset)
    # the chunked path (live and replay) in any split: the same counts and ticks again
    for size, vector_min in CHUNK_SIZES:
        cblocks = []
        cpipe = Pipeline(cfg, estimator=StandInEstimator(), on_block=cblocks.append)
        if vector_min is not None:
            cpipe.vector_min_frames = vector_min
        for i in range(0, len(frames), size):
            cpipe.feed_batch(frames[i : i + size])
        cpipe.finish()
        assert cpipe.decoder.stats() == pipe.decoder.stats(), size
        assert cpipe.stats()["aligner"] == pipe.aligner.stats(), size
        chk = concat_blocks(cblocks)
        assert len(chk) == len(per), size
        np.testing.assert_array_equal(per.t, chk.t)
        for n in per.data:
            np.testing.assert_array_equal(per.data[n], chk.data[n])
            np.testing.assert_array_equal(per.quality[n], chk.quality[n])
        np.testing.assert_array_equal(per.reset, chk.reset)
        np.testing.assert_array_equal(per.speed, chk.speed)
    return per, pipe.decoder.stats(), pipe.aligner.stats()


# frames per feed_batch call (splits inside ticks, ids and faults), and the pipeline's switch to
# vectorised calls (None: its default, which takes 97-frame batches frame by frame; 0: always)
CHUNK_SIZES = ((97, None), (97, 0), (1500, None))


@pytest.fixture(scope="module")
def clean_frames():
    return make_frames(DURATION)


@pytest.fixture(scope="module")
def clean(cfg, clean_frames):
    return run_both(cfg, clean_frames)


def nth(frames, frame_id, n):
    """Index in ``frames`` of the n-th frame with ``frame_id``."""
    hits = [i for i, m in enumerate(frames) if m.arbitration_id == frame_id]
    return hits[n]


def bad_counts(stats):
    out = {}
    for node, c in stats["nodes"].items():
        for k, v in c.items():
            if k != "accepted" and isinstance(v, int) and not isinstance(v, bool) and v:
                out[(node, k)] = v
    for k in ("unknown_id", "error_frame", "remote_frame"):
        if stats[k]:
            out[k] = stats[k]
    return out


def assert_clean_after(block, clean_block, t_after):
    """Ticks after ``t_after`` are identical to the clean run (no lasting corruption)."""
    sel = block.t > t_after
    csel = clean_block.t > t_after
    assert sel.sum() == csel.sum() > 100
    for n in block.data:
        np.testing.assert_array_equal(block.data[n][sel], clean_block.data[n][csel])
        assert not block.quality[n][sel].any()
    np.testing.assert_array_equal(block.reset[sel], clean_block.reset[csel])


def with_payload(msg, data):
    m = copy.copy(msg)
    m.data = bytearray(data)
    m.dlc = len(data)
    return m


def test_wrong_dlc(cfg, clean_frames, clean):
    frames = list(clean_frames)
    i = nth(frames, 0x101, 100)
    frames[i] = with_payload(frames[i], bytes(frames[i].data[:6]))
    block, stats, _ = run_both(cfg, frames)
    # the short frame is rejected; the next one's counter then skips one value
    assert bad_counts(stats) == {("WS1", "dlc"): 1, ("WS1", "counter_jump"): 1, ("WS1", "lost_frames"): 1}
    assert_clean_after(block, clean[0], frames[i].timestamp + 0.1)


def test_bad_crc(cfg, clean_frames, clean):
    frames = list(clean_frames)
    i = nth(frames, 0x112, 50)
    data = bytearray(frames[i].data)
    data[2] ^= 0x04  # one flipped bit in GyroY
    frames[i] = with_payload(frames[i], data)
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {("WS2", "crc"): 1, ("WS2", "counter_jump"): 1, ("WS2", "lost_frames"): 1}
    assert_clean_after(block, clean[0], frames[i].timestamp + 0.1)


def test_counter_jump_counts_lost_frames(cfg, clean_frames, clean):
    i = nth(clean_frames, 0x103, 300)
    drop = {id(clean_frames[j]) for j in (i, nth(clean_frames, 0x103, 301), nth(clean_frames, 0x103, 302))}
    frames = [m for m in clean_frames if id(m) not in drop]
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {("WS3", "counter_jump"): 1, ("WS3", "lost_frames"): 3}
    # 15 ms without WS3 accel: interpolated across (gap < hold_limit), so no flag at all
    assert not block.quality["WS3"].any()
    assert_clean_after(block, clean[0], clean_frames[i].timestamp + 0.1)


def test_duplicate_frame_is_dropped(cfg, clean_frames, clean):
    frames = list(clean_frames)
    i = nth(frames, 0x105, 77)
    frames.insert(i + 1, copy.copy(frames[i]))
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {("BG1", "counter_repeat"): 1}
    assert_clean_after(block, clean[0], T0)  # a duplicate changes nothing at all


def test_unknown_ids_remote_and_error_frames(cfg, clean_frames, clean):
    frames = list(clean_frames)
    t = frames[500].timestamp
    extra = [
        can.Message(timestamp=t, arbitration_id=0x555, data=bytes(8), is_extended_id=False),
        can.Message(timestamp=t, arbitration_id=0x18FF0001, data=bytes(8), is_extended_id=True),
        can.Message(timestamp=t, arbitration_id=0x101, data=bytes(8), is_extended_id=True),  # 29-bit twin
        can.Message(timestamp=t, arbitration_id=0x101, is_remote_frame=True, dlc=8, is_extended_id=False),
        can.Message(timestamp=t, arbitration_id=0, is_error_frame=True, dlc=0),
    ]
    frames[501:501] = extra
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {"unknown_id": 3, "remote_frame": 1, "error_frame": 1}
    assert stats["unknown_ids"] == {"0x555": 1, "0x18FF0001": 1, "0x101": 1}
    assert_clean_after(block, clean[0], T0)


def test_not_available_value_drops_only_that_channel(cfg, clean_frames, clean):
    frames = list(clean_frames)
    i = nth(frames, 0x104, 200)
    data = bytearray(frames[i].data)
    data[2:4] = (-32768).to_bytes(2, "little", signed=True)  # AccelY raw 0x8000 = not available
    data[7] = frame_crc(0x104, bytes(data))
    frames[i] = with_payload(frames[i], data)
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {("WS4", "out_of_range"): 1}
    assert stats["nodes"]["WS4"]["accepted"] == clean[1]["nodes"]["WS4"]["accepted"]  # ax, az still used
    # the interpolated ay around that instant never sees -81.92 m/s^2
    assert np.abs(block.data["WS4"][:, 1]).max() < 3.0
    assert_clean_after(block, clean[0], frames[i].timestamp + 0.1)


def test_node_silent_for_two_seconds_and_returning(cfg, clean):
    quiet = (200, 600)  # samples 1.0 s .. 3.0 s of WS2 are not sent
    frames = make_frames(5.0, skip=lambda node, k: node == "WS2" and quiet[0] <= k < quiet[1])
    block, stats, al = run_both(cfg, frames)
    # one silence: counted once as stale, and the counter re-synchronises instead of "jumping"
    assert bad_counts(stats) == {("WS2", "stale"): 1}
    t_off, t_on = T0 + 1.0, T0 + 3.0
    q = block.quality["WS2"]
    held = (block.t > t_off + 0.02) & (block.t < t_off + cfg.align.hold_limit - 0.002)
    assert held.any() and np.all(q[held] == Quality.HELD)
    missing = (block.t > t_off + cfg.align.hold_limit + 0.002) & (block.t < t_on - cfg.align.hold_limit)
    assert missing.sum() > 350 and np.all(q[missing] & Quality.MISSING)
    # the other nodes are untouched
    for n in ("WS1", "WS3", "WS4", "BG1", "BG2"):
        assert not block.quality[n].any()
    # one silent box does not reset the whole timeline (only the first tick carries reset): its
    # MISSING flags tell the estimator which wheelsets restart, the others carry on
    assert np.flatnonzero(block.reset).tolist() == [0] and al["resets"] == 1
    back = np.flatnonzero((block.t > t_on - 0.01) & (q == 0))[0]
    assert t_on - cfg.align.hold_limit <= block.t[back] <= t_on + 0.01
    # clean data again after the return
    after = block.t > t_on + 0.05
    assert not q[after].any()
    clean_frames_5 = make_frames(5.0)
    ref, _, _ = run_both(cfg, clean_frames_5)
    np.testing.assert_array_equal(block.data["WS2"][after], ref.data["WS2"][ref.t > t_on + 0.05])


def test_one_frame_with_an_older_timestamp(cfg, clean_frames, clean):
    frames = [copy.copy(m) for m in clean_frames]
    i = nth(frames, 0x101, 300)
    frames[i].timestamp = us(frames[i].timestamp - 0.2)
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {
        ("WS1", "time_jump"): 1,  # more than plausibility.max_lag behind the running frame time
        ("WS1", "counter_jump"): 1,
        ("WS1", "lost_frames"): 1,
    }
    assert_clean_after(block, clean[0], clean_frames[i].timestamp + 0.1)


def test_clock_jumps_back_ten_seconds(cfg):
    frames = [copy.copy(m) for m in make_frames(4.0, gnss=False, status=False)]
    cut = T0 + 2.0
    for m in frames:
        if m.timestamp >= cut:
            m.timestamp = us(m.timestamp - 10.0)
    block, stats, al = run_both(cfg, frames)
    # the first frames on the new time are rejected until plausibility.step_frames of them, from
    # more than one node, agree: a clock step, after which every id's time order and counter restart
    counts = bad_counts(stats)
    assert sum(v for (n, k), v in counts.items() if k == "time_jump") == cfg.plausibility.step_frames - 1
    assert sum(v for (n, k), v in counts.items() if k == "clock_step") == 1
    assert not any(k in ("counter_jump", "crc", "dlc", "time_backwards", "time_rebase") for (_, k) in counts)
    assert al["segments"] == 2 and al["time_backwards"] == 1
    start2 = int(np.flatnonzero(np.diff(block.t) < 0)[0]) + 1
    assert block.reset[start2] and block.reset[0] and block.reset.sum() == 2
    # a few ticks after the new start everything is clean again and equals the unshifted signal
    ref, _, _ = run_both(cfg, make_frames(4.0, gnss=False, status=False))
    seg2 = block.t[start2:]
    late = seg2 > seg2[0] + 0.1
    idx_ref = np.searchsorted(ref.t, seg2[late] + 10.0 - 1e-4)
    for n in block.data:
        assert not block.quality[n][start2:][late].any()
        np.testing.assert_allclose(block.data[n][start2:][late], ref.data[n][idx_ref], atol=1e-6)


@pytest.mark.parametrize("suffix", [".log", ".blf"])
def test_truncated_log(cfg, clean_frames, clean, tmp_path, suffix):
    path = tmp_path / f"full{suffix}"
    write_log(clean_frames, path)
    raw = path.read_bytes()
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(raw[: int(len(raw) * 0.6) + 3])  # mid-line / mid-object
    for batch in (False, True):
        r = replay(cut, cfg, batch=batch, estimator=StandInEstimator(), keep_blocks=True)
        got = r.stats["read"]["frames"]
        assert 0.3 * len(clean_frames) < got < 0.8 * len(clean_frames)
        damage = r.stats["read"]["read_errors"] + sum(c["dlc"] for c in r.stats["decoder"]["nodes"].values())
        if suffix == ".log":
            assert damage == 1  # the cut line: a short frame (DLC) or an unreadable line
        block = concat_blocks(r.blocks)
        t_end = block.t[-1]
        ok = clean[0].t <= t_end - 0.05
        n = int(ok.sum())
        assert n > 300
        for node in block.data:
            np.testing.assert_array_equal(block.data[node][:n], clean[0].data[node][ok])


def test_blf_cut_inside_the_header_is_a_clear_error(cfg, clean_frames, tmp_path):
    from edge.errors import SourceError

    path = tmp_path / "full.blf"
    write_log(clean_frames[:100], path)
    bad = tmp_path / "head.blf"
    bad.write_bytes(path.read_bytes()[:40])
    with pytest.raises(SourceError, match="head.blf"):
        list(replay(bad, cfg, estimator=StandInEstimator()).estimates)


def test_missing_log_is_a_source_error(cfg, tmp_path):
    from edge.errors import SourceError

    with pytest.raises(SourceError, match="not found"):
        replay(tmp_path / "nope.log", cfg, estimator=StandInEstimator())
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(SourceError, match="unsupported"):
        replay(tmp_path / "x.txt", cfg, batch=False, estimator=StandInEstimator())


def _cfg_with(tmp_path, text_edit):
    from edge.paths import DEFAULT_CONFIG

    src = DEFAULT_CONFIG.read_text()
    new = text_edit(src)
    assert new != src
    p = tmp_path / "cfg.yaml"
    p.write_text(
        new.replace(
            "../dbc/adhesion_sensors.dbc", str(DEFAULT_CONFIG.parent.parent / "dbc" / "adhesion_sensors.dbc")
        )
    )
    return p


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (
            lambda s: s.replace("ay: {message: WS1_Accel", "ay: {message: WS9_Accel", 1),
            "nodes.WS1.signals.ay.message",
            "WS9_Accel",
        ),
        (
            lambda s: s.replace("signal: AccelY}", "signal: AccelQ}", 1),
            "nodes.WS1.signals.ay.signal",
            "AccelQ",
        ),
        (
            lambda s: s.replace("files: [../dbc/adhesion_sensors.dbc]", "files: [missing.dbc]"),
            "dbc.files[0]",
            "not found",
        ),
        (
            lambda s: s.replace("    timeout: 0.05\n", "    timeout: 0.05\n    crc_signal: Status\n", 1),
            "nodes.WS1.crc_signal",
            "byte 7",
        ),
        (
            lambda s: s.replace("    timeout: 0.05\n", "    timeout: 0.05\n    counter_signal: Count\n", 1),
            "nodes.WS1.counter_signal",
            "Count",
        ),
        (
            lambda s: s.replace("position_message: GNSS_Position", "position_message: GNSS_Pos"),
            "dbc.gnss.position_message",
            "GNSS_Pos",
        ),
    ],
)
def test_bad_config_names_file_and_key(tmp_path, edit, key, words):
    path = _cfg_with(tmp_path, edit)
    with pytest.raises(ConfigError) as exc:
        FrameDecoder(load_config(path))
    assert exc.value.key == key
    assert words in str(exc.value) and str(path) in str(exc.value)


def test_corrupt_dbc_is_a_config_error(tmp_path):
    dbc = tmp_path / "broken.dbc"
    dbc.write_text('VERSION ""\nBO_ 257 X: 8 A\n SG_ S : 0|16@1- (1,0 [0|1] "" B\n')
    path = _cfg_with(tmp_path, lambda s: s.replace("files: [../dbc/adhesion_sensors.dbc]", f"files: [{dbc}]"))
    with pytest.raises(ConfigError, match="cannot load DBC"):
        FrameDecoder(load_config(path))


def test_a_mixed_fault_log_keeps_running(cfg, clean_frames, clean):
    """All the frame faults at once, in one log: still the same counts in both paths, clean tail."""
    frames = [copy.copy(m) for m in clean_frames]
    i = nth(frames, 0x101, 50)
    frames[i] = with_payload(frames[i], bytes(frames[i].data[:5]))
    j = nth(frames, 0x116, 60)
    d = bytearray(frames[j].data)
    d[0] ^= 1
    frames[j] = with_payload(frames[j], d)
    k = nth(frames, 0x102, 70)
    frames[k].timestamp = us(frames[k].timestamp - 0.05)
    fid, data = encode("WS3_Gyro", {"GyroZ": 0.1, "Counter": 3})
    frames.insert(
        nth(frames, 0x113, 80),
        can.Message(timestamp=frames[nth(frames, 0x113, 80)].timestamp, arbitration_id=0x7FF, data=data),
    )
    block, stats, _ = run_both(cfg, frames)
    counts = bad_counts(stats)
    assert counts[("WS1", "dlc")] == 1 and counts[("BG2", "crc")] == 1
    assert counts[("WS2", "time_backwards")] == 1 and counts["unknown_id"] == 1
    assert_clean_after(block, clean[0], T0 + 1.0)


def test_a_node_lagging_more_than_the_latency_is_late_and_flagged(cfg, clean_frames, clean):
    """A box whose frame times trail the others by more than align.latency: its samples arrive
    after the ticks they belong to were emitted; they are counted late, never used retroactively."""
    frames = [copy.copy(m) for m in clean_frames]
    ids = {0x106, 0x116}  # BG2 accel + gyro
    for m in frames:
        if m.arbitration_id in ids:
            m.timestamp = us(m.timestamp - 0.03)
    block, stats, al = run_both(cfg, frames)
    assert bad_counts(stats) == {}  # each id alone is in order: the decoder has nothing to reject
    assert al["late"] > 1500
    assert np.all(block.quality["BG2"][10:] & Quality.MISSING)  # after the first hold_limit
    for n in ("WS1", "WS2", "WS3", "WS4", "BG1"):
        np.testing.assert_array_equal(block.data[n], clean[0].data[n])


def test_fast_candump_reader_on_unusual_lines_matches_python_can(tmp_path):
    from edge.decode.batch import arrays_from_messages, read_frames
    from edge.sources.bus import read_log

    lines = [
        "(1765000000.000100) can0 101#0102030405060708",
        "(1765000000.000200) vcan10 18FF0001#0102",
        "(1765000000.000300) can0 102#",
        "(1765000000.000400) can0 103#1122334455667788 T",
    ]
    p = tmp_path / "odd.log"
    p.write_text("\n".join(lines) + "\n")
    remote = tmp_path / "remote.log"
    remote.write_text("\n".join([*lines, "(1765000000.000500) can0 104#R"]) + "\n")
    for path, fast in ((p, True), (remote, False)):
        got = read_frames(path)
        assert bool(got.read_stats.get("fast_reader")) is fast
        ref = arrays_from_messages(list(read_log(path)))
        for k in ("ts", "key", "length", "data", "remote"):
            np.testing.assert_array_equal(getattr(got, k), getattr(ref, k), err_msg=k)


def test_non_finite_timestamp_is_rejected(cfg, clean_frames, clean):
    frames = [copy.copy(m) for m in clean_frames]
    i = nth(frames, 0x115, 40)
    frames[i].timestamp = float("nan")
    block, stats, _ = run_both(cfg, frames)
    assert bad_counts(stats) == {
        ("BG1", "bad_timestamp"): 1,
        ("BG1", "counter_jump"): 1,
        ("BG1", "lost_frames"): 1,
    }
    assert_clean_after(block, clean[0], clean_frames[i].timestamp + 0.1)
