"""The demo's story (time order, km beside lat/lon, each event once, true patches beside detections,
the hysteresis reason) and the exports (CSV units and precision, GeoJSON without repeated points, map)."""

from __future__ import annotations

import csv
import json
from datetime import datetime
from types import SimpleNamespace

import numpy as np
import pytest

from edge.commands.demo import _readings, story
from edge.config import load_config
from edge.pipeline import make_estimator
from edge.records import AdhesionClass, AdhesionEstimate
from edge.wayside.export import TruePatch, export_csv, export_geojson, export_map
from edge.wayside.watch import WatchDB

T0 = 1792051200.0


def _scenario_result(speed=50.0, duration=40.0):
    t = np.linspace(0.0, duration, 401)
    scenario = SimpleNamespace(
        name="t",
        start_time=T0,
        x0=0.0,
        distance_covered=lambda: speed * duration,
        route=SimpleNamespace(polyline=None, start=(52.0, -1.5), heading=90.0),
        adhesion=SimpleNamespace(
            patches=[
                SimpleNamespace(start=500.0, length=300.0, mu=0.04),
                SimpleNamespace(start=1900.0, length=500.0, mu=0.05),
            ]
        ),
    )
    result = SimpleNamespace(motion=SimpleNamespace(t=t, x=speed * t, speed=np.full_like(t, speed)))
    return scenario, result


def _estimate(ws, mu, cls, quality=0):
    return AdhesionEstimate(
        t=T0,
        wheelset=ws,
        lateral_force=0.0,
        yaw_moment=0.0,
        lateral_force_rms=0.0,
        yaw_moment_rms=0.0,
        measure=0.0,
        mu=mu,
        adhesion_class=cls,
        confidence=1.0,
        quality=quality,
        speed=50.0,
    )


@pytest.fixture(scope="module")
def classifier():
    return make_estimator(load_config(None)).classifier


def _service(events, estimates, classifier):
    return SimpleNamespace(
        events_emitted=events,
        last_estimates=estimates,
        frames=10,
        estimates=4,
        publisher=SimpleNamespace(counters={"estimates": 4, "events": len(events)}),
        pipeline=SimpleNamespace(estimator=SimpleNamespace(classifier=classifier)),
        cfg=load_config(None),
    )


def test_story_is_time_ordered_with_km_and_each_event_once(classifier):
    scenario, result = _scenario_result()
    opened = {
        "event_id": "e-1",
        "state": "opened",
        "adhesion_class": "very_low",
        "start_time": T0 + 10.2,
        "end_time": None,
        "wheelsets": [1],
        "start_position": {"lat": 52.0, "lon": -1.49},
    }
    closed = dict(
        opened,
        state="closed",
        end_time=T0 + 16.1,
        worst_mu=0.041,
        distance=295.0,
        end_position={"lat": 52.0, "lon": -1.487},
    )
    text = story(_service([opened, closed], {}, classifier), scenario, result)
    lines = text.splitlines()
    ordered = [ln for ln in lines if ln.startswith("  ") and ":" in ln[:12]]
    clocks = [ln.split()[0] for ln in ordered]
    assert clocks == sorted(clocks) and len(ordered) == 7  # start, 2 + 2 patch ends, open, close... , end
    assert sum("opens" in ln for ln in lines) == 1 and sum("closes" in ln for ln in lines) == 1
    local = datetime.fromtimestamp(T0 + 10.2).astimezone().strftime("%H:%M:%S")
    row = next(ln for ln in lines if "opens" in ln)
    assert row.startswith(f"  {local}.2") and "  0.510 km" in row and "(52.00000, -1.49000)" in row
    patch = next(ln for ln in lines if "true patch 1 begins" in ln)
    assert (
        "  0.500 km" in patch and datetime.fromtimestamp(T0 + 10.0).astimezone().strftime("%H:%M:%S") in patch
    )
    cmp1 = next(ln for ln in lines if ln.startswith("  true patch 1:"))
    assert "event e-1: km 0.510-0.805" in cmp1 and "opened +10 m" in cmp1 and "closed +5 m" in cmp1
    cmp2 = next(ln for ln in lines if ln.startswith("  true patch 2:"))
    assert "no event yet: the run ends 100 m into it" in cmp2


def test_a_class_that_mu_alone_does_not_give_says_so(classifier):
    # a class that disagrees with its mu (e.g. a record from another tool) is shown with what mu alone reads
    est = {
        1: _estimate(1, 0.316, AdhesionClass.LOW),
        2: _estimate(2, 0.038, AdhesionClass.VERY_LOW),
        3: _estimate(3, 0.56, AdhesionClass.DRY),
    }
    rows = _readings(_service([], est, classifier))
    assert rows[0] == "  ws1: low, mu 0.316 -- (mu alone reads dry)" and classifier.low < 0.316
    assert rows[1] == "  ws2: very_low, mu 0.038" and rows[2] == "  ws3: dry, mu 0.560"


def _db(tmp_path):
    db = WatchDB(tmp_path / "w.sqlite")
    pos = {"fix": "3d", "lat": 52.0001234567, "lon": -1.5, "fix_age": 0.1000000001}
    ev = {
        "schema": "adhesion-edge/event",
        "event_id": "u-1",
        "seq": 2,
        "state": "closed",
        "fleet": "f",
        "vehicle": "u",
        "start_time": 100.12345678,
        "end_time": 104.3,
        "duration": 4.17765432,
        "start_position": pos,
        "end_position": dict(pos, lat=52.002),
        "adhesion_class": "low",
        "worst_mu": 0.0600000001,
        "mean_mu": 0.07123456,
        "confidence": 0.912345,
        "wheelsets": [1, 2],
        "distance": 220.04999,
    }
    db.put_event(ev, "live")
    for k in range(5):
        for ws in (1, 2, 3, 4):  # four wheelsets share each instant's GNSS position
            db.put_estimate(
                f"rail/f/u/adhesion/{ws}",
                {
                    "vehicle": "u",
                    "wheelset": ws,
                    "t": 90.0 + k,
                    "mu": 0.3,
                    "position": {"lat": 52.0 + k * 2e-4, "lon": -1.5},
                },
            )
    return db


def test_csv_has_units_in_the_header_and_no_float_noise(tmp_path):
    db = _db(tmp_path)
    assert export_csv(db, tmp_path / "e.csv") == 1
    with open(tmp_path / "e.csv") as fh:
        rows = list(csv.DictReader(fh))
    r = rows[0]
    assert {"start_time_s", "duration_s", "distance_m", "start_lat_deg", "end_fix_age_s"} <= set(r)
    assert (r["start_time_s"], r["duration_s"], r["distance_m"]) == ("100.123", "4.2", "220")
    assert (r["worst_mu"], r["mean_mu"], r["confidence"]) == ("0.06", "0.071", "0.91")
    assert (r["start_lat_deg"], r["start_fix_age_s"], r["wheelsets"]) == ("52.000123", "0.1", "1 2")
    db.close()


def test_geojson_route_has_each_point_once_and_the_map_draws_what_is_there(tmp_path):
    db = _db(tmp_path)
    export_geojson(db, tmp_path / "e.geojson")
    gj = json.loads((tmp_path / "e.geojson").read_text())
    route = gj["features"][0]["geometry"]["coordinates"]
    assert len(route) == 5 and len({tuple(p) for p in route}) == 5
    drawn = export_map(
        db, tmp_path / "m.png", patches=[TruePatch((52.0, -1.5), (52.001, -1.5), "true mu 0.04")]
    )
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"
    assert drawn["labels"] == ["route u", "true low-adhesion patch", "detected: low adhesion"]  # no very low
    scale = drawn["scale_km"]
    mantissa = round(scale / 10 ** np.floor(np.log10(scale)), 6)
    assert drawn["aspect"] == 1.0 and 0.005 < scale < 0.1 and mantissa in (1.0, 2.0, 5.0)
    db.close()
