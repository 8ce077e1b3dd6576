"""One plausible-looking frame must not raise a false alarm (issue 12): saturated and spiked samples
with a valid CRC, random payloads that pass CRC-8, and broken frame times, each injected into a
simulated dry run. Each case asserts no false event, the counted rejection, and estimates equal to the
clean run's outside the fault's window; the unprotected pipeline is run on the sample faults too, to
show that the fault left alone does read low on dry rail."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from edge.align import concat_blocks
from edge.bench import fuzz
from edge.config import load_config
from edge.decode.plausibility import REASONS, PlausibilityGate, TimelineGuard, yaw_row
from edge.pipeline import Pipeline
from edge.records import DecodedFrame, Quality

DURATION = 14.0  # s: settle 2 s + assessment window 4 s, then the fault at AT and 6 s after it
AT = 8.0
PLAUS = set(REASONS) | {"time_jump", "clock_step", "bad_timestamp"}


@pytest.fixture(scope="module")
def dry():
    cfg, frames = fuzz.clean_log(DURATION)
    assert cfg.plausibility.enabled
    clean = fuzz.run(cfg, frames)
    assert clean.opened == 0 and low_rows(clean) == 0  # dry rail reads dry
    return cfg, frames, clean


def low_rows(r: fuzz.RunResult) -> int:
    return sum(1 for e in r.estimates if e.adhesion_class.value in ("low", "very_low"))


def flagged(r: fuzz.RunResult) -> dict[tuple[str, str], int]:
    return {
        (n, k): v
        for n, c in r.stats["decoder"]["nodes"].items()
        for k, v in c.items()
        if k in PLAUS and v
    }


def same(a: list, b: list) -> bool:
    """Estimates identical field by field (NaN equal to NaN)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        for k, v in x.as_dict().items():
            w = y.as_dict()[k]
            both_nan = isinstance(v, float) and isinstance(w, float) and math.isnan(v) and math.isnan(w)
            if not (v == w or both_nan):
                return False
    return True


def assert_clean_outside(clean: fuzz.RunResult, r: fuzz.RunResult, t_fault: float) -> None:
    # before the fault (less the aligner's look-ahead: a tick is interpolated from a later sample)
    t0 = t_fault - fuzz.LEAD
    before = [e for e in clean.estimates if e.t < t0]
    assert len(before) > 100 and same(before, [e for e in r.estimates if e.t < t0])
    cmp = fuzz.compare(clean.estimates, r.estimates, [t_fault])
    assert cmp["missing"] == 0 and cmp["extra"] == 0 and cmp["compared"] > 100
    assert cmp["max_dmu"] <= fuzz.MU_TOL and cmp["class_diff"] == 0


def unprotected(cfg):
    return replace(cfg, plausibility=replace(cfg.plausibility, enabled=False))


@pytest.mark.parametrize("status_bit", [0, None], ids=["status-bit", "full-scale-only"])
def test_saturated_accel_y_sample(dry, status_bit):
    cfg, frames, clean = dry
    f = fuzz.Faults(cfg, frames)
    t = f.saturate("WS2_Accel", "AccelY", AT, status_bit=status_bit)
    r = fuzz.run(cfg, f.frames)
    assert r.opened == 0 and low_rows(r) == 0
    # the box's bit does not say which axis saturated: all three accelerometer channels go
    assert flagged(r) == {("WS2", "saturated"): 3 if status_bit == 0 else 1}
    assert_clean_outside(clean, r, t)
    if status_bit == 0:
        bare = fuzz.run(unprotected(cfg), f.frames)
        assert low_rows(bare) > 20  # the one sample, let through, reads low / very low on dry rail


def test_gyro_z_spike_of_one_rad_per_second(dry):
    cfg, frames, clean = dry
    f = fuzz.Faults(cfg, frames)
    t = f.add_to_signal("WS2_Gyro", "GyroZ", AT, 1.0)
    r = fuzz.run(cfg, f.frames)
    assert r.opened == 0 and low_rows(r) == 0
    # WS1 and BG1 (the rest of bogie 1) disagree with it: dropped before the gradient check sees it
    assert flagged(r) == {("WS2", "inconsistent"): 1}
    assert_clean_outside(clean, r, t)
    assert low_rows(fuzz.run(unprotected(cfg), f.frames)) > 20


def test_random_payloads_with_a_valid_crc(dry):
    cfg, frames, clean = dry
    f = fuzz.Faults(cfg, frames)
    rng = np.random.default_rng(5)
    nodes = [n.name for n in cfg.nodes]
    times = []
    for k in range(12):
        node = nodes[k % len(nodes)]
        kind = "Accel" if k % 2 else "Gyro"
        times.append(f.random_payload(f"{node}_{kind}", AT + 0.37 * k, rng))
    r = fuzz.run(cfg, f.frames)
    assert r.opened == 0 and low_rows(r) == 0
    st = r.stats["decoder"]["nodes"]
    # every payload leaves a counted trace: a flagged sample, or a counter that does not follow
    traces = sum(c[k] for c in st.values() for k in (*REASONS, "counter_repeat", "counter_jump"))
    assert traces >= len(times)
    assert sum(c[k] for c in st.values() for k in REASONS) >= len(times) // 2
    cmp = fuzz.compare(clean.estimates, r.estimates, times)
    assert cmp["missing"] == 0 and cmp["max_dmu"] <= fuzz.MU_TOL and cmp["class_diff"] == 0


@pytest.mark.parametrize("how", ["1e12", "+0.4 s", "-2 s"])
def test_one_frame_far_from_the_timeline(dry, how):
    cfg, frames, clean = dry
    f = fuzz.Faults(cfg, frames)
    if how == "1e12":
        t = f.stamp("WS3_Accel", AT, timestamp=1e12)
    else:
        t = f.stamp("WS3_Accel", AT, offset=float(how.split()[0]))
    r = fuzz.run(cfg, f.frames)
    assert r.opened == 0
    assert flagged(r) == {("WS3", "time_jump"): 1}
    dec, al = r.stats["decoder"], r.stats["aligner"]
    # one bad frame: no reset of the wheelsets, no new timeline, nobody silent
    assert al["segments"] == 1 and al["resets"] == 1 and al["gaps"] == 0 and al["time_backwards"] == 0
    assert dec["now"] == max(m.timestamp for m in frames)
    assert not any(c.get("silent") for c in dec["nodes"].values())
    assert_clean_outside(clean, r, t)


@pytest.mark.parametrize("delta", [2.0, -2.0])
def test_clock_step_seen_by_every_node(dry, delta):
    cfg, frames, clean = dry
    f = fuzz.Faults(cfg, frames)
    t = f.clock_step(AT, delta)
    r = fuzz.run(cfg, f.frames)
    assert r.opened == 0 and low_rows(r) == 0
    fl = flagged(r)
    assert sum(v for (_, k), v in fl.items() if k == "clock_step") == 1
    assert sum(v for (_, k), v in fl.items() if k == "time_jump") == cfg.plausibility.step_frames - 1
    assert set(k for _, k in fl) == {"clock_step", "time_jump"}
    dec, al = r.stats["decoder"], r.stats["aligner"]
    assert al["segments"] == 2 and dec["now"] == max(m.timestamp for m in f.frames)
    assert not any(c.get("silent") for c in dec["nodes"].values())
    before = [e for e in clean.estimates if e.t < t - fuzz.LEAD]
    assert len(before) > 100 and same(before, r.estimates[: len(before)])
    # the new timeline carries the same signals: 0.1 s after the step every tick equals the clean
    # run's tick 'delta' earlier, and estimates keep coming (the filters restart: flagged RESET)
    ref, seg = clean.blocks[0], r.blocks[-1]
    late = seg.t > t + delta + 0.1
    j = np.searchsorted(ref.t, seg.t[late] - delta - 1e-6)
    for n in seg.data:
        np.testing.assert_array_equal(seg.quality[n][late], ref.quality[n][j])
        np.testing.assert_allclose(seg.data[n][late], ref.data[n][j], atol=1e-9)
    est = r.estimates
    k = next(i for i in range(1, len(est)) if abs(est[i].t - est[i - 1].t) > 0.5)  # the new timeline
    after = est[k:]
    assert len(after) >= 4 * 10 * (DURATION - AT - 1.0)
    assert all(e.quality & Quality.RESET for e in after if e.t < after[0].t + cfg.assessment.settle)


def test_non_finite_timestamps(dry):
    cfg, frames, clean = dry
    f = fuzz.Faults(cfg, frames)
    times = [
        f.stamp("WS1_Accel", AT, timestamp=math.nan),
        f.stamp("WS4_Gyro", AT + 0.5, timestamp=math.inf),
        f.stamp("BG2_Accel", AT + 1.0, timestamp=-math.inf),
    ]
    r = fuzz.run(cfg, f.frames)
    assert r.opened == 0
    assert flagged(r) == {(n, "bad_timestamp"): 1 for n in ("WS1", "WS4", "BG2")}
    assert r.stats["decoder"]["rejected"] == 3 and r.stats["aligner"]["resets"] == 1
    cmp = fuzz.compare(clean.estimates, r.estimates, times)
    assert cmp["missing"] == 0 and cmp["max_dmu"] <= fuzz.MU_TOL and cmp["class_diff"] == 0


def test_batch_and_per_frame_agree_on_every_fault(dry):
    cfg, frames, _ = dry
    f = fuzz.Faults(cfg, frames)
    rng = np.random.default_rng(9)
    nodes = [n.name for n in cfg.nodes]
    for k, kind in enumerate(fuzz.CYCLE * 2):
        fuzz.inject(f, kind, nodes[k % len(nodes)], 1.0 + 0.55 * k, rng)
    f.clock_step(DURATION - 2.0, -2.0)
    batch = fuzz.run(cfg, f.frames, estimate=False)
    per = fuzz.run(cfg, f.frames, batch=False, estimate=False)
    assert batch.stats == per.stats
    assert sum(v for k, v in flagged(batch).items() if k[1] in REASONS) >= 8
    pb = concat_blocks(per.blocks)
    bb = concat_blocks(batch.blocks)
    np.testing.assert_array_equal(pb.t, bb.t)
    for n in pb.data:
        np.testing.assert_array_equal(pb.data[n], bb.data[n])
        np.testing.assert_array_equal(pb.quality[n], bb.quality[n])
    np.testing.assert_array_equal(pb.reset, bb.reset)
    # the chunked path in an uneven split (chunk ends inside the faults): the same again
    blocks: list = []
    pipe = Pipeline(cfg, estimator=_NoEstimates(), on_block=blocks.append)
    cuts = np.cumsum(rng.integers(1, 400, size=len(f.frames))).tolist()
    start = 0
    for end in cuts:
        pipe.feed_batch(f.frames[start:end])
        start = end
        if start >= len(f.frames):
            break
    pipe.finish()
    assert {"decoder": pipe.decoder.stats(), "aligner": pipe.stats()["aligner"]} == per.stats
    cb = concat_blocks(blocks)
    np.testing.assert_array_equal(pb.t, cb.t)
    for n in pb.data:
        np.testing.assert_array_equal(pb.data[n], cb.data[n])
        np.testing.assert_array_equal(pb.quality[n], cb.quality[n])
    np.testing.assert_array_equal(pb.reset, cb.reset)


class _NoEstimates:
    def process(self, block):
        return []


# ------------------------------------------------------------------------------------------------
# the rules on their own


def _gate(cfg):
    counts: dict[tuple[str, str], int] = {}

    def count(node, reason, n=1, detail=""):
        counts[(node, reason)] = counts.get((node, reason), 0) + n

    from edge.decode.frame import build_specs, load_databases

    return PlausibilityGate(cfg, build_specs(cfg, load_databases(cfg)), count), counts


@pytest.mark.parametrize("counters", [None, [0, 1, 2, 3, 4]], ids=["no-counter", "counter"])
def test_a_real_step_is_accepted_on_its_second_frame(counters):
    cfg = load_config()
    gate, counts = _gate(cfg)
    out = []
    # a 40 m/s^2 step: above 15 m/s^2 a sample, and above the 30 allowed 10 ms after the last accepted one
    for k, ay in enumerate([0.0, 0.1, 40.0, 40.1, 40.0]):
        c = None if counters is None else counters[k]
        fr = DecodedFrame(timestamp=k * 0.005, node="WS1", message="WS1_Accel", values={"ay": ay},
                          counter=c)
        out.append(gate.check_frame(fr))
    assert out[2] is None and all(o is not None for i, o in enumerate(out) if i != 2)
    assert counts == {("WS1", "gradient"): 1, ("WS1", "gradient_rebase"): 1}


def test_two_stray_frames_that_agree_do_not_make_a_new_level():
    """Two random payloads in a row whose values happen to agree: not the box's consecutive samples
    (their counters do not follow), so neither is taken, and the box's own next sample is."""
    cfg = load_config()
    gate, counts = _gate(cfg)
    seq = [(0.0, 0, 0.0), (0.005, 1, 0.1), (0.0055, 9, -61.3), (0.0056, 3, -58.5), (0.010, 2, 0.2)]
    frames = [DecodedFrame(timestamp=t, node="WS1", message="WS1_Accel", values={"ax": x}, counter=c)
              for t, c, x in seq]
    out = [gate.check_frame(f) for f in frames]
    assert [o is not None for o in out] == [True, True, False, False, True]
    assert counts == {("WS1", "gradient"): 2}


def test_the_vehicle_yaw_row_is_the_conditioning_rotation():
    from edge.estimate.conditioning import rotation_matrix

    for o in ([0, 0, 0], [0, 0, 180], [10, -5, 90], [180, 0, 30]):
        np.testing.assert_allclose(yaw_row(o), rotation_matrix(o)[2], atol=1e-15)


def test_timeline_guard_one_stray_frame_and_a_step():
    cfg = load_config()
    g = TimelineGuard(cfg, n_nodes=6)
    assert g.check("WS1", 100.0) is None and g.check("WS2", 100.001) is None
    assert g.check("WS3", 1e12) == "time_jump"
    assert g.check("WS1", 100.002) is None and g.now == 100.002  # the stray candidate is dropped
    assert g.check("WS2", 1e12 + 0.001) == "time_jump"  # so a second stray frame starts afresh
    # a real step: consecutive frames from several nodes on the new time
    verdicts = [g.check(n, 98.0 + 0.001 * i) for i, n in enumerate(["WS1", "WS2", "WS3", "WS4"])]
    assert verdicts == ["time_jump"] * 3 + ["clock_step"] and g.now == 98.003 and g.generation == 1
    # the same node alone does not make a step, however many frames it sends
    one = TimelineGuard(cfg, n_nodes=6)
    one.check("WS1", 0.0)
    assert all(one.check("WS1", 5.0 + 0.005 * i) == "time_jump" for i in range(20))
    # a bus with one node needs its frames only
    solo = TimelineGuard(cfg, n_nodes=1)
    solo.check("BG1", 0.0)
    assert [solo.check("BG1", 5.0 + 0.01 * i) for i in range(4)] == ["time_jump"] * 3 + ["clock_step"]


def test_rejections_are_in_the_status_counters(dry):
    cfg, frames, _ = dry
    f = fuzz.Faults(cfg, frames)
    f.saturate("WS2_Accel", "AccelY", AT, status_bit=0)
    f.stamp("WS3_Accel", AT, timestamp=1e12)
    r = fuzz.run(cfg, f.frames, estimate=False)
    st = r.stats["decoder"]
    assert st["rejected"] == 3 + 1  # what the service's status message and health report
    assert st["nodes"]["WS2"]["saturated"] == 3 and st["nodes"]["WS3"]["time_jump"] == 1


def test_configured_limit_and_its_validation():
    from edge.errors import ConfigError

    cfg = load_config(overrides=["plausibility.limits={ay: 10.0}"])
    gate, counts = _gate(cfg)
    frames = [DecodedFrame(timestamp=k * 0.005, node="WS1", message="WS1_Accel", values={"ay": ay, "ax": 0.0})
              for k, ay in enumerate([9.0, 9.5, 10.5])]
    out = [gate.check_frame(f) for f in frames]
    assert out[2] is not None and out[2].values == {"ax": 0.0}  # only the channel beyond its limit goes
    assert counts == {("WS1", "range"): 1}
    for bad in ("{ayy: 1.0}", "{ay: -1.0}", "{ay: .nan}"):
        with pytest.raises(ConfigError):
            load_config(overrides=[f"plausibility.limits={bad}"])
