"""Verification metrics on synthetic series whose answers are worked out by hand in each test."""

from __future__ import annotations

import numpy as np
import pytest

from edge.verify import metrics as m


def test_classify_mu_uses_strict_thresholds():
    cls = m.classify_mu([0.56, 0.15, 0.1499, 0.05, 0.049, np.nan], low=0.15, very_low=0.05)
    assert list(cls) == ["dry", "dry", "low", "low", "very_low", "unknown"]


def test_region_matches_table_1_bounds():
    # The factors of issue 5: dry 0.8 * 0.56 = 0.448 (Table 1 prints 0.44), low 1.2 * 0.072 = 0.0864
    # (Table 1 prints 0.089), very low 1.2 * 0.038 = 0.0456 (Table 1 prints 0.045).
    assert list(m.in_region("dry", 0.56, np.array([0.449, 0.447, np.nan]))) == [True, False, False]
    assert list(m.in_region("low", 0.072, np.array([0.086, 0.087, 0.01]))) == [True, False, True]
    assert list(m.in_region("very_low", 0.038, np.array([0.0455, 0.0457]))) == [True, False]


def test_time_in_region_is_fraction_of_instants():
    # 10 instants at dry 0.5: bound 0.4. Values above 0.4 at 7 of them (NaN counts as outside) -> 70 %.
    est = np.array([0.5, 0.45, 0.41, 0.39, 0.6, np.nan, 0.3, 0.9, 0.401, 0.55])
    assert m.time_in_region("dry", np.full(10, 0.5), est) == pytest.approx(0.7)
    # very low 0.04: bound 0.048; 3 of 4 below.
    assert m.time_in_region("very_low", np.full(4, 0.04), np.array([0.01, 0.047, 0.049, 0.02])) == 0.75
    assert np.isnan(m.time_in_region("low", np.zeros(0), np.zeros(0)))


def test_mean_abs_error_ignores_missing():
    assert m.mean_abs_error([0.5, 0.5, 0.5], [0.4, 0.7, np.nan]) == pytest.approx(0.15)


def test_confusion_matrix_counts():
    true = ["dry", "dry", "low", "very_low", "very_low"]
    est = ["dry", "low", "low", "low", "unknown"]
    cm = m.confusion_matrix(true, est)
    assert cm["dry"] == {"dry": 1, "low": 1, "very_low": 0, "unknown": 0}
    assert cm["low"]["low"] == 1
    assert cm["very_low"] == {"dry": 0, "low": 1, "very_low": 0, "unknown": 1}
    assert sum(sum(r.values()) for r in cm.values()) == 5


def test_settling_time_enters_and_stays():
    t = np.arange(0.0, 10.0, 0.5)  # 20 instants
    cls = np.array(["dry"] * 20, dtype=object)
    cls[8] = "low"  # t = 4.0, a flicker that leaves again: not settled yet
    cls[11:] = "low"  # from t = 5.5 on for good
    assert m.settling_time(t, cls, t_step=3.0, target="low") == pytest.approx(2.5)
    # A later, final excursion means it never settled.
    cls2 = cls.copy()
    cls2[-1] = "dry"
    assert m.settling_time(t, cls2, t_step=3.0, target="low") is None
    # ...unless the segment ends before it.
    assert m.settling_time(t, cls2, t_step=3.0, target="low", t_end=9.5) == pytest.approx(2.5)
    # Already in the class at the step: the first instant at/after the step.
    assert m.settling_time(t, cls, t_step=5.7, target="low") == pytest.approx(0.3)
    assert m.settling_time(t, cls, t_step=20.0, target="low") is None


def test_detect_events_debounce():
    t = np.arange(0.0, 20.0, 0.1)
    cls = np.array(["dry"] * t.size, dtype=object)
    cls[(t >= 2.0) & (t < 2.5)] = "low"  # 0.5 s: too short to open with open_after = 1 s
    cls[(t >= 5.0) & (t < 8.0)] = "low"  # opens (start 5.0)
    cls[(t >= 6.0) & (t < 7.0)] = "very_low"
    cls[(t >= 8.0) & (t < 8.5)] = "dry"  # 0.5 s back at dry: shorter than close_after = 2 s, stays open
    cls[(t >= 8.5) & (t < 9.0)] = "low"
    # from 9.0 dry: closes at the first instant 2 s after 9.0 -> 11.0
    cls[(t >= 15.0)] = "low"  # opens at 15.0, still open at the end (19.9)
    ev = m.detect_events(t, cls, open_after=1.0, close_after=2.0)
    assert len(ev) == 2
    assert ev[0].start == pytest.approx(5.0) and ev[0].end == pytest.approx(11.0)
    assert ev[0].worst == "very_low" and ev[0].closed
    assert ev[1].start == pytest.approx(15.0) and ev[1].end == pytest.approx(19.9) and not ev[1].closed
    assert m.detect_events(t, np.array(["dry"] * t.size, dtype=object), 1.0, 2.0) == []


def test_worst_class_takes_most_severe():
    a = np.array(["dry", "low", "unknown", "dry"], dtype=object)
    b = np.array(["unknown", "very_low", "unknown", "low"], dtype=object)
    assert list(m.worst_class([a, b])) == ["dry", "very_low", "unknown", "low"]


def test_events_per_100km():
    # 2 events in 25 km -> 8 per 100 km.
    assert m.events_per_100km(2, 25_000.0) == pytest.approx(8.0)
    assert m.events_per_100km(0, 10_000.0) == 0.0
    assert np.isnan(m.events_per_100km(1, 0.0))


def test_patches_found_and_false_events():
    ev = [m.Event(10.0, 14.0, "low", True), m.Event(40.0, 45.0, "low", True)]
    patches = [(8.0, 9.0), (20.0, 21.0), (30.0, 31.0)]
    # patch 1: window [8, 9+2] overlaps event 1; patch 2: [20, 23] none; patch 3: [30, 33] none.
    assert m.patches_found(patches, ev, tolerance=2.0) == [True, False, False]
    assert m.false_events(ev, patches, tolerance=2.0) == 1  # the event at 40 s


def test_moving_rms_closed_form():
    # A sine of amplitude A over whole periods has RMS A / sqrt(2).
    n = 200
    x = 3.0 * np.sin(2 * np.pi * np.arange(2000) / 50.0)
    r = m.moving_rms(x, n)
    assert r[n:] == pytest.approx(3.0 / np.sqrt(2.0), rel=1e-9)
    assert r[0] == pytest.approx(abs(x[0]))
    assert m.moving_rms(np.array([3.0, 4.0]), 2)[1] == pytest.approx(np.sqrt(12.5))


def test_summary_stats():
    s = m.summary_stats([1.0, None, 3.0])
    assert s == {"count": 3, "detected": 2, "max": 3.0, "mean": 2.0}


def test_patches_found_allows_back_dated_starts():
    # An event reported as [5, 7.5] for a patch on [8, 9]: found only if starts may be back-dated by >= 0.5 s.
    ev = [m.Event(5.0, 7.5, "low", True)]
    assert m.patches_found([(8.0, 9.0)], ev, tolerance=2.0) == [False]
    assert m.patches_found([(8.0, 9.0)], ev, tolerance=2.0, early=0.5) == [True]
    assert m.false_events(ev, [(8.0, 9.0)], tolerance=2.0, early=0.5) == 0


def test_first_entry_time():
    t = np.arange(0.0, 5.0, 0.5)
    cls = np.array(["dry", "dry", "dry", "low", "dry", "low", "low", "low", "low", "low"], dtype=object)
    assert m.first_entry_time(t, cls, 0.2, "low") == pytest.approx(1.3)  # t = 1.5, though it leaves again
    assert m.first_entry_time(t, cls, 0.2, "very_low") is None
    assert m.first_entry_time(t, cls, 0.2, "low", t_end=1.4) is None
