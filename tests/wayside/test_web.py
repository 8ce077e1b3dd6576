"""The control-centre page in a real headless Chromium (selenium + Debian's chromium-driver), fed over
real Zenoh sessions on loopback: site markers drawn, the table in risk order, a new event shown live
without a reload, the CSV download equal to the sites; bad input counted and never shown."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import urllib.request
from pathlib import Path

import pytest
import wayside_support as ws
import zenoh

from edge.wayside.sites import M_PER_DEG, SEVERITY

T0 = 1.8e9
LAT, LON = 52.0, -1.2
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")


def est(vehicle: str, t: float, lat: float, lon: float, cls: str, mu: float, wheelset: int = 1) -> dict:
    return {"schema": "adhesion-edge/estimate", "schema_version": 1, "fleet": "f", "vehicle": vehicle,
            "t": t, "wheelset": wheelset, "mu": mu, "adhesion_class": cls, "confidence": 0.9, "quality": 0,
            "speed": 20.0, "position": {"fix": "3d", "lat": lat, "lon": lon, "fix_age": 0.2}}


def event(vehicle: str, t: float, lat: float, lon: float, state: str = "opened", seq: int = 0) -> dict:
    pos = {"fix": "3d", "lat": lat, "lon": lon, "fix_age": 0.1}
    return {"schema": "adhesion-edge/event", "schema_version": 1, "event_id": f"{vehicle}-{int(t * 1000)}",
            "fleet": "f", "vehicle": vehicle, "kind": "low-adhesion", "state": state, "seq": seq,
            "start_time": t, "end_time": None, "start_position": pos, "end_position": None,
            "distance": 0.0, "worst_mu": 0.04, "mean_mu": 0.05, "adhesion_class": "very_low",
            "wheelsets": [1, 2], "confidence": 0.8}


@pytest.fixture
def fleet(tmp_path):
    """A control centre listening on loopback and one Zenoh session the vehicles publish through."""
    from edge.config import WaysideConfig
    from edge.wayside.server import ControlCentre

    port = ws.free_port()
    cc = ControlCentre(WaysideConfig(clock="data"), connect=[], listen=[f"tcp/127.0.0.1:{port}"],
                       store_url=str(tmp_path / "cc.sqlite"), http_port=0).start()
    sess = zenoh.open(_peer(port))
    probe = sess.declare_publisher("rail/f/probe/status")
    # the centre's subscription has reached this session: puts from here are routed to it
    assert ws.wait_for(lambda: probe.matching_status.matching, 10.0)
    probe.undeclare()

    def put(key: str, payload) -> None:
        # BLOCK: on a loaded machine DROP may shed a put, and every message here is counted
        sess.put(key, payload if isinstance(payload, bytes) else json.dumps(payload),
                 congestion_control=zenoh.CongestionControl.BLOCK)

    cc.put = put
    yield cc
    sess.close()
    cc.close()


def _peer(port: int):
    from edge.wayside.watch import watcher_zenoh_config

    return watcher_zenoh_config([f"tcp/127.0.0.1:{port}"])


def put_and_wait(cc, msgs: list[tuple[str, object]]) -> None:
    n0 = cc.ingest.counters["received"]
    for key, doc in msgs:
        cc.put(key, doc)
    assert ws.wait_for(lambda: cc.ingest.counters["received"] >= n0 + len(msgs) and cc.ingest.idle(), 30.0), \
        (n0, len(msgs), cc.ingest.counters)


def populate(cc) -> None:
    """v1 and v2 over a low patch, v3 over a very-low one further north, v4 dry everywhere."""
    msgs = []
    for k, (veh, t0) in enumerate([("v1", T0), ("v2", T0 + 600), ("v3", T0 + 1200), ("v4", T0 + 1800)]):
        for i in range(101):  # 2 km north, a fix every 20 m
            x = 20.0 * i
            cls, mu = "dry", 0.3
            if veh in ("v1", "v2") and 500 <= x < 700:
                cls, mu = "low", 0.09
            if veh == "v3" and 1300 <= x < 1500:
                cls, mu = "very_low", 0.04
            msgs.append((f"rail/f/{veh}/adhesion/1", est(veh, t0 + i, LAT + x / M_PER_DEG, LON + 0.001 * k,
                                                        cls, mu)))
    put_and_wait(cc, msgs)


def expected_order(cc) -> list[tuple[str, float]]:
    """Non-green sites by the closed-form risk: severity x (1 - prod(1 - 0.5 * 2^(-age/3600)))."""
    ing = cc.ingest
    now = ing.sites.data_time
    out = []
    with ing.lock:
        for s in ing.sites.sites.values():
            if not s.reports:
                continue
            conf = 1 - math.prod(1 - 0.5 * 2 ** (-(now - r.t) / 3600) for r in s.reports.values())
            out.append((s.site_id, SEVERITY[s.status] * conf, s.last_seen))
    out.sort(key=lambda x: (-x[1], -x[2]))
    return [(sid, risk) for sid, risk, _ in out]


def test_rhtt_csv_and_api_match_the_sites(fleet):
    populate(fleet)
    order = expected_order(fleet)
    assert len(order) >= 3  # the low patch (1-2 cells) and the very-low one (1-2 cells)
    text = urllib.request.urlopen(fleet.url + "api/sites.csv?hours=all").read().decode()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert [r["site_id"] for r in rows] == [sid for sid, _ in order]
    assert [float(r["risk"]) for r in rows] == pytest.approx([round(r, 4) for _, r in order], abs=1e-4)
    assert {r["status"] for r in rows} <= {"red", "amber"}
    assert [r["rank"] for r in rows] == [str(k + 1) for k in range(len(rows))]
    gj = json.loads(urllib.request.urlopen(fleet.url + "api/sites.geojson?hours=all").read())
    assert [f["id"] for f in gj["features"]] == [r["site_id"] for r in rows]
    page = json.loads(urllib.request.urlopen(fleet.url + "api/sites?hours=all&limit=1000").read())
    assert page["total"] == len(fleet.ingest.sites.sites)
    # 'last N hours': nothing is newer than 1 h before data time minus the whole run -> a strict subset
    recent = json.loads(urllib.request.urlopen(fleet.url + "api/sites?hours=0.2&limit=1000").read())
    assert 0 < recent["total"] < page["total"]
    assert all(it["last_seen"] >= fleet.ingest.sites.data_time - 720 for it in recent["items"])
    metrics = urllib.request.urlopen(fleet.url + "metrics").read().decode()
    assert f"adhesion_wayside_estimates_total {float(4 * 101)}" in metrics
    assert 'adhesion_wayside_sites{status="red"}' in metrics


def test_bad_input_is_counted_and_never_stored_or_shown(fleet):
    populate(fleet)
    ing = fleet.ingest
    n_est, n_sites = fleet.store.count("fleet_estimates"), len(ing.sites.sites)
    far = LAT + 0.5  # 55 km north: any site there would come from a bad message
    good = est("v1", T0 + 5000, far, LON, "low", 0.1)
    bad = [
        ("rail/f/v1/adhesion/1", b"{not json"),
        ("rail/f/v1/adhesion/1", b"[1, 2, 3]"),
        ("rail/f/v1/adhesion/1", json.dumps(good).encode() + b" " * 70000),
        ("rail/f/v1/adhesion/1", dict(good, wheelset=0)),
        ("rail/f/v1/adhesion/1", dict(good, extra=1)),
        ("rail/f/v1/events/low-adhesion", dict(event("v1", T0, far, LON), start_position={"lat": "x"})),
        ("rail/f/v1/adhesion/1", est("v2", T0 + 5000, far, LON, "low", 0.1)),  # payload from another vehicle
        ("rail/f/" + "x" * 80 + "/adhesion/1", est("x" * 80, T0 + 5000, far, LON, "low", 0.1)),  # id too long
        ("rail/f/v1", good),  # not under <fleet>/<vehicle>/...
        ("rail/f/v1/adhesion/1", {"schema": "someone/else", "vehicle": "v1"}),
    ]
    put_and_wait(fleet, bad)
    c = ing.counters
    assert (c["rejected_json"], c["rejected_oversized"], c["rejected_schema"], c["rejected_key"],
            c["rejected_unknown_schema"]) == (2, 1, 3, 3, 1)
    assert fleet.store.count("fleet_estimates") == n_est and len(ing.sites.sites) == n_sites
    assert not any(x[1] > LAT + 0.1 for x in json.loads(urllib.request.urlopen(
        fleet.url + "api/vehicles").read())["vehicles"])
    assert json.loads(urllib.request.urlopen(fleet.url + "api/events").read())["events"] == []
    assert "x" * 80 not in ing.vehicles


@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                    reason="needs Debian's chromium and chromium-driver (bash .ci/browser.sh installs them)")
def test_page_in_headless_chromium(fleet, tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    populate(fleet)
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'chromium-profile'}",
                 "--window-size=1500,900"]:
        opts.add_argument(flag)
    drv = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
    out = Path(tmp_path)
    try:
        drv.set_page_load_timeout(30)
        drv.get(fleet.url)
        wait = WebDriverWait(drv, 20)
        n_sites = len(fleet.ingest.sites.sites)
        wait.until(lambda d: d.execute_script("return window.ccState.loads") >= 1
                   and d.execute_script("return window.ccState.sitesDrawn") == n_sites)
        assert drv.execute_script("return window.ccState.vehiclesDrawn") == 4
        # the table: risk order, and the order the closed-form risk gives
        rows = drv.find_elements(By.CSS_SELECTOR, "#sites tbody tr")
        risks = [float(r.get_attribute("data-risk")) for r in rows]
        assert risks == sorted(risks, reverse=True)
        order = expected_order(fleet)
        assert [r.get_attribute("data-site") for r in rows[:len(order)]] == [sid for sid, _ in order]
        assert rows[0].get_attribute("class") == "red"
        # a new event arrives over Zenoh and appears without a reload
        drv.execute_script("window.__noReload = 42")
        assert ws.wait_for(lambda: drv.execute_script("return window.ccState.liveMessages") > 0, 10.0)
        ev = event("v9", T0 + 2500, LAT + 0.01, LON + 0.01)
        fleet.put("rail/f/v9/events/low-adhesion", ev)
        wait.until(lambda d: d.find_elements(By.ID, "ev-" + ev["event_id"]))
        assert drv.execute_script("return window.__noReload") == 42
        li = drv.find_element(By.ID, "ev-" + ev["event_id"])
        assert "v9" in li.text and "very_low" in li.text
        # the event's site reaches the map and the table on the live refresh
        wait.until(lambda d: d.execute_script("return window.ccState.sitesDrawn") == n_sites + 1)
        wait.until(lambda d: d.find_element(By.ID, "ev-count").text == "1")
        # the CSV behind the page's download link equals the table's amber and red rows. The event
        # moved the data clock on, so dry passes that were still open have finished and cleared sites:
        # the expectation is recomputed
        assert ws.wait_for(fleet.ingest.idle, 5.0)
        order = expected_order(fleet)
        href = drv.find_element(By.ID, "dl-csv").get_attribute("href")
        rows = drv.find_elements(By.CSS_SELECTOR, "#sites tbody tr")
        hot = [(r.get_attribute("data-site"), r.get_attribute("class")) for r in rows
               if r.get_attribute("class") != "green"]
        got = list(csv.DictReader(io.StringIO(urllib.request.urlopen(href).read().decode())))
        assert [(r["site_id"], r["status"]) for r in got] == hot
        assert [r["site_id"] for r in got] == [sid for sid, _ in order]
        assert any(fleet.ingest.sites.sites[r["site_id"]].reports.get("v9") for r in got)
        drv.save_screenshot(str(out / "control-centre.png"))
        assert (out / "control-centre.png").stat().st_size > 10_000
        logs = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
        assert not logs, logs
    finally:
        drv.quit()


def test_serve_command_prints_the_address_and_serves_the_page(tmp_path):
    import subprocess
    import sys

    zport, hport = ws.free_port(), ws.free_port(17500, 17599)
    proc = subprocess.Popen([sys.executable, "-m", "edge.cli", "serve", "--listen", f"tcp/127.0.0.1:{zport}",
                             "--http", f"127.0.0.1:{hport}", "--store", str(tmp_path / "s.sqlite")],
                            cwd=ws.REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        assert line == f"control centre: http://127.0.0.1:{hport}/ (metrics http://127.0.0.1:{hport}/metrics)"
        page = urllib.request.urlopen(f"http://127.0.0.1:{hport}/", timeout=10).read().decode()
        assert "leaflet.js" in page and "cdn" not in page.lower()
        assert urllib.request.urlopen(f"http://127.0.0.1:{hport}/static/vendor/leaflet/leaflet.js",
                                      timeout=10).status == 200
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert out.startswith("serve: 0 estimate(s)")


def test_watch_with_http_serves_the_same_page_fed_by_the_watcher(tmp_path):
    """``watch --http``: the watcher's own session feeds the control centre's page (no second
    session): an estimate put by a vehicle-side session shows on the page's vehicles and sites."""
    import subprocess
    import sys

    from edge.wayside.watch import watcher_zenoh_config

    zport, hport = ws.free_port(), ws.free_port(17500, 17599)
    vehicle = zenoh.open(watcher_zenoh_config([], [f"tcp/127.0.0.1:{zport}"]))
    proc = subprocess.Popen([sys.executable, "-m", "edge.cli", "watch", "--connect", f"tcp/127.0.0.1:{zport}",
                             "--http", f"127.0.0.1:{hport}", "--store", str(tmp_path / "cc.sqlite"),
                             "--db", str(tmp_path / "watch.sqlite"), "--refresh", "0",
                             "--set", "wayside.clock=data"],
                            cwd=ws.REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()  # printed once the page is up
        base = f"http://127.0.0.1:{hport}/"
        assert line == f"control centre: {base} (metrics {base}metrics)", (line, proc.stderr.read())
        page = urllib.request.urlopen(base, timeout=10).read().decode()
        assert "leaflet.js" in page and "cdn" not in page.lower()
        pub = vehicle.declare_publisher("rail/f/v7/adhesion/1",
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        assert ws.wait_for(lambda: pub.matching_status.matching, 10.0)  # the watcher subscribed

        def vehicles() -> list:
            return json.loads(urllib.request.urlopen(base + "api/vehicles", timeout=10).read())["vehicles"]

        pub.put(json.dumps(est("v7", T0, LAT, LON, "low", 0.08)))
        assert ws.wait_for(lambda: [v[0] for v in vehicles()] == ["v7"], 20.0)
        sites = json.loads(urllib.request.urlopen(base + "api/sites?hours=all", timeout=10).read())
        assert [(s["status"], s["confirmations"]) for s in sites["items"]] == [("amber", 1)]
        assert sites["items"][0]["confidence"] == 0.5  # one fresh report (data clock)
    finally:
        vehicle.close()
        proc.terminate()
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "watch: 0 new event(s)" in out
