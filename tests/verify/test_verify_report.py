"""Aggregation of run outcomes into metrics.json, on hand-built outcomes with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from edge.config import load_config
from edge.records import Quality
from edge.verify import metrics as m
from edge.verify.report import build_metrics, write_metrics, write_report
from edge.verify.suite import Change, RunOutcome, Variant, WheelsetTrace, patch_intervals, true_changes


def _trace(t, mu_est, mu_true, cls, warm=0):
    q = np.zeros(t.size, dtype=np.int64)
    q[:warm] = int(Quality.WARMUP)
    return WheelsetTrace(
        t=t,
        mu_est=np.asarray(mu_est, float),
        measure=np.zeros(t.size),
        cls_est=np.asarray(cls, dtype=object),
        quality=q,
        mu_true=np.asarray(mu_true, float),
    )


def _outcome(kind, base, traces, **kw):
    return RunOutcome(
        scenario=kw.pop("name", f"{kind}-{base}"),
        file=kw.pop("file", f"{kind}-{base}.yaml"),
        kind=kind,
        variant=kw.pop("variant", "paper"),
        seed=1,
        speed=50.0,
        irregularity="erri_low",
        distance=kw.pop("distance", 5000.0),
        duration=100.0,
        base_mu=base,
        traces=traces,
        changes=kw.pop("changes", []),
        patches=kw.pop("patches", {}),
        vehicle_overrides=False,
        events=kw.pop("events", {}),
    )


def test_table1_confusion_and_false_alarms():
    cfg = load_config()
    t = np.arange(10) * 0.1
    # Dry 0.56: 2 warm-up instants excluded; of 8 scored, 6 are above 0.448 (and one NaN) -> 75 %.
    dry = _trace(
        t,
        [0.1, 0.1, 0.5, 0.6, 0.45, 0.44, 0.5, np.nan, 0.7, 0.6],
        np.full(10, 0.56),
        ["unknown"] * 2 + ["dry"] * 3 + ["low"] + ["dry", "unknown", "dry", "dry"],
        warm=2,
    )
    # Very low 0.038: all below 0.0456 except one -> 9 / 10.
    vl = _trace(t, [0.03] * 9 + [0.05], np.full(10, 0.038), ["very_low"] * 9 + ["low"])
    ev = {
        "service": [m.Event(1.0, 2.0, "low", True)],
        "any": [m.Event(1.0, 2.0, "low", True), m.Event(5.0, 6.0, "low", True)],
    }
    outs = [
        _outcome("constant", 0.56, {1: dry}, events=ev, distance=20_000.0),
        _outcome("constant", 0.038, {1: vl}),
    ]
    doc = build_metrics(outs, cfg, suite="x", variants=["paper"])
    v = doc["variants"]["paper"]
    assert v["table1"]["by_class"]["dry"]["time_in_region"] == pytest.approx(0.75)
    assert v["table1"]["by_class"]["very_low"]["time_in_region"] == pytest.approx(0.9)
    assert v["table1"]["by_class"]["low"]["instants"] == 0
    assert v["confusion"]["dry"]["dry"] == 6 and v["confusion"]["dry"]["low"] == 1
    assert v["confusion"]["very_low"]["very_low"] == 9 and v["confusion"]["very_low"]["low"] == 1
    # Only the dry run counts for false alarms: 1 event in 20 km -> 5 per 100 km; 'any' view 2 -> 10.
    assert v["false_alarms"]["events"] == 1 and v["false_alarms"]["per_100km"] == pytest.approx(5.0)
    assert v["false_alarms"]["per_100km_any"] == pytest.approx(10.0)
    assert v["targets"]["no_false_event_dry"]["met"] is False
    assert v["targets"]["time_in_region_very_low"]["met"] is False
    assert v["targets"]["time_in_region_low"]["met"] is None
    # The paper's level rows are the runs at exactly 0.56 / 0.072 / 0.038.
    assert v["table1"]["paper_levels"]["dry"]["time_in_region"] == pytest.approx(0.75)
    assert v["table1"]["paper_levels"]["low"]["instants"] == 0


def test_steps_and_patches(tmp_path):
    cfg = load_config()  # classes: low 0.15, very low 0.05
    t = np.arange(0.0, 20.0, 0.5)
    mu_true = np.where(t < 5.0, 0.56, 0.038)
    cls = np.array(["dry"] * t.size, dtype=object)
    cls[t >= 6.0] = "low"  # detect 1.0 s after the step
    cls[t >= 7.5] = "very_low"  # class settled 2.5 s after it
    tr = _trace(t, np.where(cls == "dry", 0.5, 0.03), mu_true, cls)
    step = _outcome("steps", 0.56, {1: tr}, changes=[Change(1, 5.0, 0.56, 0.038, 19.5)], file="s.yaml")
    # Patch run: two patches; one event overlaps the first only (tolerance = window 5 + open_after 1).
    patches = {1: [(2.0, 3.0), (30.0, 31.0)], 2: [(2.5, 3.5), (30.5, 31.5)]}
    ev = {"service": [m.Event(6.0, 9.0, "low", True), m.Event(50.0, 52.0, "low", True)], "any": []}
    pr = _outcome("patches", 0.56, {1: tr}, patches=patches, events=ev, file="p.yaml")
    doc = build_metrics([step, pr], cfg, suite="x", variants=["paper"])
    v = doc["variants"]["paper"]
    (s,) = v["steps"]
    assert s["settle_s"] == pytest.approx(2.5) and s["detect_s"] == pytest.approx(1.0)
    assert s["from"] == "dry" and s["to"] == "very_low"
    assert v["targets"]["steps_within_3s"]["met"] is True
    assert v["patches"]["total"] == 2 and v["patches"]["found"] == 1 and v["patches"]["false_events"] == 1
    assert v["targets"]["every_patch_found"]["met"] is False
    write_metrics(doc, tmp_path / "metrics.json")
    assert json.loads((tmp_path / "metrics.json").read_text())["variants"]["paper"]["patches"]["found"] == 1
    write_report(doc, tmp_path / "report.md")
    text = (tmp_path / "report.md").read_text()
    assert "| dry (μ = 0.56) | 69 % |" in text and "not met" in text


def test_truth_changes_and_patch_intervals():
    t = np.arange(10.0)
    mu = np.array([0.5, 0.5, 0.1, 0.1, 0.5, 0.5, 0.5, 0.05, 0.05, 0.05])
    ch = true_changes(t, mu, 3)
    assert [(c.t, c.mu_before, c.mu_after, c.t_end) for c in ch] == [
        (2.0, 0.5, 0.1, 4.0),
        (4.0, 0.1, 0.5, 7.0),
        (7.0, 0.5, 0.05, 9.0),
    ]
    assert patch_intervals(t, mu, 0.5) == [(2.0, 4.0), (7.0, 9.0)]


def test_variant_parse():
    assert Variant.parse("paper").overrides == ("assessment.method=paper",)
    v = Variant.parse("w3:assessment.method=creep_slope, assessment.window=3")
    assert v.label == "w3" and v.overrides == ("assessment.method=creep_slope", "assessment.window=3")
    v = Variant.parse("b:assessment.band_hz=[1.0, 30.0];assessment.window=3")
    assert v.overrides == ("assessment.band_hz=[1.0, 30.0]", "assessment.window=3")
