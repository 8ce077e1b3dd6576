"""Leaf-patch acceptance: simulator -> CAN log -> pipeline -> event detector.

One event per contaminated patch, start and end positions within 50 m (at 200 km/h) of the patch's
true ends as seen by the leading wheelset (the simulator's truth table: distance, lat, lon per
sample), and no event on the dry stretches. Needs the calibrated estimator (helper C): without a
calibration table every estimate is UNCALIBRATED/unknown and the test says so.
"""

from __future__ import annotations

import numpy as np
import pytest

from edge.config import load_config
from edge.events import EventDetector
from edge.paths import SCENARIO_DIR
from edge.records import Quality

TOL_M = 50.0


def _haversine(lat1, lon1, lat2, lon2):
    r = 6_371_008.8
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dp, dl = p2 - p1, np.radians(lon2 - lon1)
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return 2 * r * np.arcsin(np.sqrt(a))


def _runs(mask):
    """(first, last) index of each run of True."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


@pytest.mark.slow
def test_leaf_patches_one_event_each_ends_within_50m(tmp_path):
    sim_run = pytest.importorskip("edge.sim.run")
    from edge.pipeline import replay
    from edge.sim.frames import write_log
    from edge.sim.scenario import load_scenario

    cfg = load_config()
    scenario = load_scenario(SCENARIO_DIR / "leaf-patches.yaml")
    result = sim_run.simulate(scenario, cfg)
    log = tmp_path / "leaf.log"
    write_log(result.frames, log)
    rep = replay(log, cfg, batch=True)
    ests = rep.estimates
    assert ests, "the pipeline produced no estimates"
    if all(int(e.quality) & int(Quality.UNCALIBRATED) for e in ests):
        pytest.skip("the estimator has no calibration table yet (config/calibration.yaml from "
                    "`adhesion-edge calibrate`): no adhesion classes, so no events can be judged")
    # positions: the simulated GNSS fixes (as the CAN GNSS frames carry them), by time
    fixes = sorted((f for f in result.gnss if f.mode >= 2), key=lambda f: f.timestamp)
    ft = np.array([f.timestamp for f in fixes])
    det = EventDetector(cfg)
    msgs = []
    by_t: dict[float, list] = {}
    for e in ests:
        by_t.setdefault(e.t, []).append(e)
    for t in sorted(by_t):
        k = int(np.searchsorted(ft, t, side="right")) - 1
        pos = None
        if k >= 0:
            f = fixes[k]
            pos = {"fix": "3d", "lat": f.lat, "lon": f.lon, "fix_age": t - f.timestamp}
        msgs += det.push(by_t[t], pos)
    msgs += det.finish()
    events = [m for m in msgs if m["state"] == "closed"]

    truth_t = result.truth.t
    lead = min(result.truth.wheelsets)
    mu = result.truth.column(lead, "mu")
    lat, lon = result.truth.column(lead, "lat"), result.truth.column(lead, "lon")
    patches = _runs(mu < cfg.assessment.classes.low)
    assert len(patches) == 3
    matched = []
    for i0, i1 in patches:
        hits = [e for e in events if e["start_time"] <= truth_t[i1] and e["end_time"] >= truth_t[i0]]
        assert len(hits) == 1, (truth_t[i0], truth_t[i1], [(e["start_time"], e["end_time"]) for e in events])
        e = hits[0]
        d_start = _haversine(e["start_position"]["lat"], e["start_position"]["lon"], lat[i0], lon[i0])
        d_end = _haversine(e["end_position"]["lat"], e["end_position"]["lon"], lat[i1], lon[i1])
        assert d_start <= TOL_M, f"start {d_start:.0f} m from the patch start"
        assert d_end <= TOL_M, f"end {d_end:.0f} m from the patch end"
        matched.append(e["event_id"])
    # nothing on the dry stretches
    assert sorted(matched) == sorted(e["event_id"] for e in events)
