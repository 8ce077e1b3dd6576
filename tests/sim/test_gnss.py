"""Simulated GNSS: route geometry, fixes, and NMEA that a receiver-side parser accepts.

The NMEA parser here is written independently of edge.sim.gnss (field splitting, checksum, ddmm.mmmm
to degrees) and is first checked on a real receiver log from the gpsd regression set (BT-451).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from edge.records import GnssFix
from edge.sim.gnss import Route, destination, haversine, make_fixes, nmea_sentences, write_nmea

FIXTURE = Path(__file__).resolve().parent.parent / "data" / "nmea" / "bt451.log"


def _checksum_ok(line: str) -> bool:
    body, _, given = line.strip()[1:].partition("*")
    x = 0
    for b in body.encode("ascii"):
        x ^= b
    return given.upper() == f"{x:02X}"


def _deg(field: str, hemi: str, width: int) -> float:
    value = int(field[:width]) + float(field[width:]) / 60.0
    return -value if hemi in ("S", "W") else value


def _parse(line: str) -> dict:
    f = line.strip()[1:].split("*")[0].split(",")
    kind = f[0][2:]
    if kind == "GGA":
        out = {"kind": kind, "time": f[1], "quality": int(f[6]), "sats": int(f[7])}
        if f[2]:
            out.update(lat=_deg(f[2], f[3], 2), lon=_deg(f[4], f[5], 3), alt=float(f[9]))
        return out
    if kind == "RMC":
        out = {"kind": kind, "time": f[1], "status": f[2], "date": f[9]}
        if f[3]:
            out.update(lat=_deg(f[3], f[4], 2), lon=_deg(f[5], f[6], 3), knots=float(f[7] or 0))
            out["course"] = float(f[8]) if f[8] else None
        return out
    return {"kind": kind}


def test_parser_on_real_receiver_log():
    lines = [ln for ln in FIXTURE.read_text().splitlines() if ln.startswith("$")]
    assert lines and all(_checksum_ok(ln) for ln in lines)
    fixes = [_parse(ln) for ln in lines if ln.startswith("$GPGGA") and _parse(ln)["quality"] > 0]
    # the file's header says Lithuania, 55.8 N 23.6 E
    assert fixes[0]["lat"] == pytest.approx(55.8, abs=0.1)
    assert fixes[0]["lon"] == pytest.approx(23.6, abs=0.1)


def test_destination_and_haversine_agree():
    lat, lon = destination(52.0, -1.5, 60.0, 5000.0)
    assert haversine(52.0, -1.5, lat, lon) == pytest.approx(5000.0, rel=1e-9)
    # one minute of latitude is ~1852 m on the mean sphere (1 nautical mile, by definition ~)
    assert haversine(52.0, -1.5, 52.0 + 1 / 60, -1.5) == pytest.approx(1853.2, rel=1e-3)


def test_route_positions_advance_with_distance():
    route = Route.straightish((52.0, -1.5), 60.0, 10_000.0)
    d = np.linspace(0.0, 9000.0, 91)
    lat, lon, heading = route.position(d)
    steps = [haversine(lat[i], lon[i], lat[i + 1], lon[i + 1]) for i in range(len(d) - 1)]
    # a chord along a straight-ish polyline: 100 m steps (just under at a bend)
    assert np.allclose(steps, 100.0, rtol=2e-3)
    assert np.all((heading > 57.0) & (heading < 63.0))
    # past the end the route goes straight on
    la, lo, _ = route.position(route.length + 500.0)
    assert haversine(route.lat[-1], route.lon[-1], la[0], lo[0]) == pytest.approx(500.0, rel=1e-6)


def test_polyline_route():
    route = Route([(52.0, -1.5), (52.01, -1.5), (52.01, -1.48)])
    lat, lon, heading = route.position(np.array([0.0, route.seg_length[0] / 2, route.seg_length[0] + 10.0]))
    assert lat[1] == pytest.approx(52.005, abs=1e-9)
    assert heading[0] == pytest.approx(0.0, abs=1e-9)
    assert heading[2] == pytest.approx(90.0, abs=0.01)


def test_nmea_sentences_parse_back(tmp_path):
    route = Route.straightish((52.0, -1.5), 60.0)
    t = np.arange(0, 50) / 10.0
    fixes = make_fixes(
        route, t, 55.556 * t, np.full(t.size, 55.556), start_time=1792051200.0, outages=[(2.0, 3.0)]
    )
    path = tmp_path / "gps.nmea"
    n = write_nmea(fixes, path)
    raw = path.read_bytes()
    assert raw.count(b"\r\n") == n == 2 * len(fixes)
    lines = raw.decode("ascii").split("\r\n")[:-1]
    assert all(_checksum_ok(ln) for ln in lines)
    parsed = [_parse(ln) for ln in lines]
    for fix, gga, rmc in zip(fixes, parsed[0::2], parsed[1::2], strict=True):
        assert gga["kind"] == "GGA" and rmc["kind"] == "RMC"
        if fix.mode >= 2:
            # 5 decimals of a minute = 1.7e-7 deg
            assert gga["lat"] == pytest.approx(fix.lat, abs=2e-7)
            assert gga["lon"] == pytest.approx(fix.lon, abs=2e-7)
            assert gga["quality"] == 1 and rmc["status"] == "A"
            assert rmc["knots"] == pytest.approx(55.556 * 3600 / 1852, abs=0.006)
            assert rmc["course"] == pytest.approx(fix.heading, abs=0.006)
        else:
            assert gga["quality"] == 0 and "lat" not in gga and rmc["status"] == "V"
    # 1792051200 = 2026-10-15 08:00:00 UTC
    assert parsed[0]["time"] == "080000.00" and parsed[1]["date"] == "151026"
    assert parsed[2]["time"] == "080000.10"
    assert sum(1 for f in fixes if f.mode == 1) == 10


def test_hemisphere_and_rounding_edges():
    fix = GnssFix(
        timestamp=0.0, lat=-33.9999999999, lon=151.2, mode=3, speed=0.0, heading=0.0, hdop=1.0, satellites=7
    )
    gga = _parse(nmea_sentences(fix)[0])
    assert gga["lat"] == pytest.approx(-34.0, abs=2e-7)
    assert gga["lon"] == pytest.approx(151.2, abs=2e-7)
    assert nmea_sentences(fix)[0].split(",")[2] == "3400.00000"


def test_position_noise_is_seeded_and_sized():
    route = Route.straightish((52.0, -1.5), 60.0)
    t = np.arange(0, 2000) / 10.0
    d = np.zeros(t.size)
    a = make_fixes(route, t, d, d, start_time=0.0, position_noise=3.0, rng=np.random.default_rng(1))
    b = make_fixes(route, t, d, d, start_time=0.0, position_noise=3.0, rng=np.random.default_rng(1))
    assert [f.lat for f in a] == [f.lat for f in b]
    err = np.array([haversine(52.0, -1.5, f.lat, f.lon) for f in a])
    # horizontal error of a 2-D Gaussian with sigma 3 m per axis: RMS = 3 * sqrt(2)
    assert math.sqrt(np.mean(err**2)) == pytest.approx(3.0 * math.sqrt(2.0), rel=0.1)
