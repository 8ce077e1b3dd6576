"""A restarted control centre carries on from its fleet store: the same sites, classes,
confirmations, passes and confidence (decaying from the reports' own times), the same vehicles and
open events; and the evidence rules continue across the restart exactly as without one."""

from __future__ import annotations

import json
import math
import urllib.request

import pytest
import wayside_support as ws
from test_sites import PG_DSN, _pg_store  # noqa: F401 - the PostgreSQL store the store test uses

from edge.config import WaysideConfig
from edge.wayside.ingest import FleetIngest
from edge.wayside.sites import M_PER_DEG
from edge.wayside.store import open_store

T0 = 1.8e9
LAT, LON = 52.0, -1.2


def estimate(veh: str, t: float, x: float, cls: str, lon: float = LON, ws: int = 1) -> tuple[str, bytes]:
    doc = {"schema": "adhesion-edge/estimate", "schema_version": 1, "fleet": "f", "vehicle": veh, "t": t,
           "wheelset": ws, "mu": 0.05 if cls == "very_low" else 0.08 if cls == "low" else 0.3,
           "adhesion_class": cls, "confidence": 0.9, "quality": 0, "speed": 20.0,
           "position": {"fix": "3d", "lat": LAT + x / M_PER_DEG, "lon": lon, "fix_age": 0.1}}
    return f"rail/f/{veh}/adhesion/{ws}", json.dumps(doc).encode()


def run(veh: str, t0: float, low_cls: str | None, lon: float = LON, length: float = 1000.0) -> list:
    """A vehicle running north at 20 m/s, two wheelsets, low adhesion 400-540 m when ``low_cls``
    (inside one grid row: from LAT the 200 m rows start at 160, 360, 560 m)."""
    out = []
    for k in range(int(length / 20.0) + 1):
        x = 20.0 * k
        cls = low_cls if low_cls and 400.0 <= x < 540.0 else "dry"
        out += [estimate(veh, t0 + k, x, cls, lon, ws) for ws in (1, 2)]
    return out


def event(veh: str, t: float, state: str, seq: int) -> tuple[str, bytes]:
    doc = {"schema": "adhesion-edge/event", "schema_version": 1, "event_id": f"{veh}-1", "fleet": "f",
           "vehicle": veh, "state": state, "seq": seq, "start_time": t, "end_time": None,
           "start_position": {"fix": "3d", "lat": LAT + 450.0 / M_PER_DEG, "lon": LON, "fix_age": 0.1},
           "end_position": None, "distance": 0.0, "worst_mu": 0.08, "mean_mu": 0.09, "adhesion_class": "low",
           "wheelsets": [1], "confidence": 0.7}
    return f"rail/f/{veh}/events/low-adhesion", json.dumps(doc).encode()


def feed(ing: FleetIngest, msgs) -> None:
    for k, p in msgs:
        assert ing.submit(k, p)
    while ing.process(50):
        pass


def snapshot(ing: FleetIngest, now: float) -> dict:
    idx = ing.sites
    return {"sites": {sid: (s.summary(now, idx.rules), s.state()) for sid, s in idx.sites.items()},
            "hot": set(idx.hot), "data_time": idx.data_time,
            "vehicles": {v: {k: d[k] for k in ("fleet", "t", "lat", "lon", "class")}
                         for v, d in ing.vehicles.items()},
            "open_events": set(ing.open_events)}


@pytest.fixture(params=["sqlite", "postgresql"])
def store_url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'fleet.sqlite'}"
    _pg_store().close()  # skips without a server; starts from empty tables
    return PG_DSN


def test_restart_restores_the_site_index_and_the_rules_carry_on(store_url):
    cfg = WaysideConfig(clock="data")
    first = FleetIngest(cfg, open_store(store_url))
    # v1 low at T0, v2 very low 20 min later, each pass finished; a dry line east; then v3 low and
    # still in the patch's pass when the centre stops (an open pass must survive the restart)
    feed(first, run("v1", T0, "low") + [event("v1", T0 + 20, "opened", 0)])
    feed(first, run("v2", T0 + 1200, "very_low") + run("v4", T0 + 1300, None, lon=LON + 0.02))
    first.sites.tick(T0 + 2300)
    feed(first, run("v3", T0 + 2400, "low", length=500.0))
    first.flush()
    before = snapshot(first, first.now())
    first.store.close()
    assert len(before["hot"]) == 1 and before["open_events"] == {"v1-1"}
    (sid,) = before["hot"]
    summary = before["sites"][sid][0]
    assert (summary["status"], summary["confirmations"], summary["passes"]) == ("red", 3, 3)

    # the restart: a new ingest over the same store
    second = FleetIngest(cfg, open_store(store_url))
    try:
        assert second.restored == {"sites": len(before["sites"]), "vehicles": 4, "open_events": 1}
        after = snapshot(second, second.now())
        assert second.now() == first.now() == T0 + 2400 + 25
        assert after == before
        # the confidence keeps decaying from the reports' own times: the closed form an hour later
        s2 = second.sites.sites[sid]
        ages = [second.now() + 3600 - s2.reports[v].t for v in ("v1", "v2", "v3")]
        assert s2.confidence(second.now() + 3600, second.sites.rules) == pytest.approx(
            1 - math.prod(1 - 0.5 * 2 ** (-a / 3600) for a in ages), rel=1e-12)
        # the rules carry on across the restart exactly as in the centre that never stopped: v3's open
        # pass continues (not a new pass), then two dry passes clear the site in both
        rest = run("v3", T0 + 2400, "low")[52:] + run("v4", T0 + 3000, None) + run("v1", T0 + 3300, None)
        feed(first, rest)
        feed(second, rest)
        for ing in (first, second):
            ing.sites.tick(ing.sites.data_time + 121)
        assert snapshot(second, T0 + 4000) == snapshot(first, T0 + 4000)
        s2 = second.sites.sites[sid]
        assert s2.status == "green" and s2.passes == 5 and s2.dry_since_report == 2
        assert second.counters["estimates"] == len(rest)  # nothing replayed twice
    finally:
        second.store.close()


def test_restarted_serve_shows_the_same_sites(tmp_path):
    """Two control-centre processes' lifetimes over one SQLite file: the page API's site list is the
    same after the restart (stop = the worker's last batch and flush, then the store closed)."""
    from edge.wayside.server import ControlCentre

    url = str(tmp_path / "cc.sqlite")
    cfg = WaysideConfig(clock="data")
    cc = ControlCentre(cfg, connect=[], store_url=url, http_port=0).start(zenoh_on=False)
    try:
        msgs = run("v1", T0, "low") + run("v2", T0 + 600, "very_low") + run("v3", T0 + 900, None, LON + 0.01)
        for k, p in msgs:
            cc.ingest.submit(k, p)
        assert ws.wait_for(lambda: cc.ingest.counters["estimates"] == len(msgs) and cc.ingest.idle())
        page = json.loads(urllib.request.urlopen(cc.url + "api/sites?hours=all&limit=500&green=1").read())
    finally:
        cc.close()
    assert page["total"] > 10 and page["items"][0]["status"] == "red"
    cc2 = ControlCentre(cfg, connect=[], store_url=url, http_port=0).start(zenoh_on=False)
    try:
        page2 = json.loads(urllib.request.urlopen(cc2.url + "api/sites?hours=all&limit=500&green=1").read())
    finally:
        cc2.close()
    assert page2 == page
