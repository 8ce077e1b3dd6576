"""Position sources: NMEA parsing against gpsd's regression logs, a gpsd stand-in (reconnect, closing
socket, silence, garbage), real gpsd fed by a log when installed, the position tag's fix flags."""

from __future__ import annotations

import contextlib
import json
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest
from wayside_support import free_port, wait_for

from edge.records import GnssFix
from edge.sources.gps import (
    CanPositionSource,
    GpsdSource,
    NmeaError,
    NmeaParser,
    NmeaSource,
    PositionTracker,
    nmea_checksum_ok,
    parse_nmea_lines,
    tpv_to_fix,
)

DATA = Path(__file__).resolve().parents[1] / "data" / "nmea"


def log_lines(name: str) -> list[str]:
    text = (DATA / name).read_text(errors="replace")
    return [ln for ln in text.splitlines() if ln and not ln.startswith("#")]


def test_nmea_fixes_match_the_log_by_hand():
    fixes = parse_nmea_lines(log_lines("bu353s4.log"))
    good = [f for f in fixes if f.mode >= 2]
    assert len(good) >= 40  # 25 GGA + 25 RMC with fix
    # $GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,... worked by hand:
    # lat = -(37 + 47.0873/60), lon = 175 + 18.8938/60
    first = good[0]
    assert first.lat == pytest.approx(-(37 + 47.0873 / 60), abs=1e-9)
    assert first.lon == pytest.approx(175 + 18.8938 / 60, abs=1e-9)
    assert first.satellites == 8 and first.hdop == pytest.approx(1.1)
    # RMC of 31 Dec 2014 03:07:20 UTC: 1.15 knots, course 181.39
    rmc = [f for f in good if f.heading is not None and abs(f.timestamp - 1419995240.0) < 1e-3][0]
    assert rmc.timestamp == pytest.approx(1419995240.0)
    assert rmc.speed == pytest.approx(1.15 * 0.514444, rel=1e-6) and rmc.heading == pytest.approx(181.39)


def test_nmea_no_fix_then_fix_and_fuzzy_precision():
    fixes = parse_nmea_lines(log_lines("bt451.log"))
    assert fixes[0].mode == 1 and fixes[0].lat is None  # indoors: no fix is reported as such
    good = [f for f in fixes if f.mode >= 2]
    assert good[0].lat == pytest.approx(55 + 47.82113 / 60, abs=1e-9)
    assert good[0].lon == pytest.approx(23 + 34.14130 / 60, abs=1e-9)
    fz = [f for f in parse_nmea_lines(log_lines("nmea-fuzzy-cases.log")) if f.mode >= 2]
    assert fz[0].lat == pytest.approx(41 + 34.49821229 / 60, abs=1e-11)
    assert fz[0].lon == pytest.approx(-(93 + 45.03351845 / 60), abs=1e-11)


def test_garbage_nmea_is_counted_not_fatal(tmp_path):
    bad = ["$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*00",  # checksum
           "GPGGA no dollar", "\x00\xff\x13binary", "$GPRMC,1,2*",
           "$GPGGA,99,xx,N,yy,E,1,08,1.1,1,M,1,M,,*5A",
           "$" + "A" * 300]
    for line in bad:
        with pytest.raises(NmeaError):
            NmeaParser().feed(line)
    assert nmea_checksum_ok(log_lines("bu353s4.log")[0])
    path = tmp_path / "mixed.nmea"
    good = log_lines("bu353s4.log")[:40]
    path.write_text("\n".join(bad[:3] + good + bad[3:]) + "\n", errors="replace")
    src = NmeaSource(str(path))
    assert src.wait_eof(5.0)
    assert src.counters["garbage"] >= 5
    assert src.last_good() is not None and src.last_good().lat == pytest.approx(-37.78, abs=0.01)
    src.close()


class FakeGpsd:
    """gpsd stand-in: each connection gets VERSION, then a script of lines, then what 'mode' says."""

    def __init__(self, scripts: list[tuple[list[str], str]]) -> None:
        self.scripts = list(scripts)
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.port = self.sock.getsockname()[1]
        self.watch_requests: list[bytes] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        self.sock.settimeout(0.2)
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                lines, then = self.scripts.pop(0) if self.scripts else ([], "close")
                conn.sendall(b'{"class":"VERSION","release":"3.22","proto_major":3,"proto_minor":14}\n')
                conn.settimeout(1.0)
                with contextlib.suppress(OSError):
                    self.watch_requests.append(conn.recv(200))
                for ln in lines:
                    conn.sendall(ln.encode() + b"\n")
                if then == "silent":
                    self.stop.wait(3.0)
                # 'close': fall through and close the socket

    def close(self):
        self.stop.set()
        self.sock.close()
        self.thread.join(2.0)


def tpv(lat, lon, mode=3, **kw):
    d = {"class": "TPV", "mode": mode, "time": "2026-12-14T12:00:00.000Z", **kw}
    if lat is not None:
        d.update(lat=lat, lon=lon)
    return json.dumps(d)


def test_gpsd_stand_in_reconnects_after_close_and_counts_garbage():
    fake = FakeGpsd([
        ([tpv(51.5, -0.1, speed=20.0, track=45.0), "{not json", "[1,2]"], "close"),
        ([tpv(51.6, -0.2), tpv(None, None, mode=1)], "close"),
        ([tpv(51.7, -0.3, mode=2)], "silent"),
    ])
    src = GpsdSource("127.0.0.1", fake.port, reconnect_min=0.05, reconnect_max=0.2, no_data_timeout=0.5)
    try:
        assert wait_for(lambda: src.counters["connects"] >= 3 and src.counters["watchdog"] >= 1, 10.0)
        assert fake.watch_requests[0].startswith(b'?WATCH={"enable":true,"json":true}')
        assert src.counters["bad_json"] == 2
        assert src.counters["disconnects"] >= 2
        good = src.last_good()
        assert good.lat == 51.7 and good.mode == 2 and good.source == "gpsd"
        assert src.counters["no_fix"] == 1
    finally:
        src.close()
        fake.close()


def test_gpsd_unreachable_backs_off_without_crashing():
    port = free_port()
    src = GpsdSource("127.0.0.1", port, reconnect_min=0.05, reconnect_max=0.1)
    try:
        assert wait_for(lambda: src.last_error is not None, 3.0)
        assert src.latest() is None and src.fix_age() is None and not src.connected
        assert src.state()["source"] == "gpsd"
    finally:
        src.close()


def test_tpv_mapping_modes():
    assert tpv_to_fix({"class": "TPV", "mode": 0}).mode == 0
    f = tpv_to_fix({"class": "TPV", "mode": 3, "lat": 1.5, "lon": 2.5, "speed": 3.0, "track": 90.0,
                    "time": "2026-12-14T12:00:00.500Z"})
    assert (f.lat, f.lon, f.speed, f.heading) == (1.5, 2.5, 3.0, 90.0)
    assert f.timestamp == pytest.approx(1797249600.5)
    # mode 2/3 without lat/lon (seen from real receivers) is no fix, not an invented position
    g = tpv_to_fix({"class": "TPV", "mode": 3})
    assert g.lat is None and g.mode == 1


def test_position_tag_flags_fix_loss_and_stale():
    fixes = {"fix": GnssFix(timestamp=100.0, lat=50.0, lon=1.0, mode=3, speed=40.0)}
    src = CanPositionSource(lambda: fixes["fix"])
    tr = PositionTracker(src, stale_after=2.0)
    assert tr.tag()["fix"] == "none"
    src.observe(100.0)
    tr.advance(100.0, 40.0)
    assert tr.tag()["fix"] == "3d" and tr.tag()["distance_since_fix"] == 0
    for k in range(1, 31):  # 3 s with no new fix
        src.observe(100.0 + 0.1 * k)
        tr.advance(100.0 + 0.1 * k, 40.0)
    tag = tr.tag()
    assert tag["fix"] == "stale" and tag["fix_age"] == pytest.approx(3.0)
    assert tag["distance_since_fix"] == pytest.approx(120.0) and tag["lat"] == 50.0
    fixes["fix"] = GnssFix(timestamp=103.1, lat=None, lon=None, mode=1)
    src.observe(103.1)
    tr.advance(103.1, 40.0)
    tag = tr.tag()
    assert tag["fix"] == "no_fix" and tag["lat"] == 50.0 and tag["mode"] == 1


class NmeaFeeder:
    """TCP server streaming NMEA lines to gpsd (gpsd connects to tcp://127.0.0.1:PORT)."""

    def __init__(self, lines, rate=200.0):
        self.lines, self.rate = lines, rate
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", free_port()))
        self.port = self.sock.getsockname()[1]
        self.sock.listen(1)
        self.sock.settimeout(10.0)
        self.closed = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        with conn, contextlib.suppress(OSError):  # gpsd is stopped as soon as the test has its fixes
            for _ in range(3):  # three passes: gpsd needs a few cycles to lock on the device type
                for ln in self.lines:
                    conn.sendall(ln.encode() + b"\r\n")
                    time.sleep(1.0 / self.rate)  # a receiver's line rate, not a wait
            self.closed.wait(60.0)  # the device stays connected until the test is done with it

    def close(self):
        self.closed.set()
        self.sock.close()


def _listening(port: int) -> bool:
    """True once something accepts TCP connections on 127.0.0.1:port."""
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.skipif(shutil.which("gpsd") is None,
                    reason="gpsd is not installed (Debian: apt-get install gpsd; .ci/run installs it)")
def test_real_gpsd_replaying_a_regression_log(tmp_path):
    lines = log_lines("bu353s4.log")
    expected = [(f.lat, f.lon) for f in parse_nmea_lines(lines) if f.mode >= 2]
    feeder = NmeaFeeder(lines)
    gport = free_port()
    proc = subprocess.Popen(
        [shutil.which("gpsd"), "-N", "-n", "-S", str(gport), "-P", str(tmp_path / "gpsd.pid"),
         f"tcp://127.0.0.1:{feeder.port}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen: list[GnssFix] = []

    class Collecting(GpsdSource):
        def _accept(self, fix):
            seen.append(fix)
            super()._accept(fix)

    src = None
    try:
        assert wait_for(lambda: _listening(gport), 20.0), "gpsd did not open its port"
        src = Collecting("127.0.0.1", gport, reconnect_min=0.1, reconnect_max=0.5)
        assert wait_for(lambda: sum(f.mode >= 2 for f in seen) >= 10, 20.0), src.state()
    finally:
        if src is not None:
            src.close()
        proc.terminate()
        proc.wait(5)
        feeder.close()
    good = [f for f in seen if f.mode >= 2]
    for f in good:
        # every position gpsd reports is one of the log's fixes (gpsd rounds to ~1e-9 deg)
        assert min(abs(f.lat - a) + abs(f.lon - b) for a, b in expected) < 1e-6
    # and they are several different fixes of the log, not one repeated report
    assert len({(round(f.lat, 7), round(f.lon, 7)) for f in good}) >= 3


def test_nmea_from_a_serial_port_pty():
    import os

    master, slave = os.openpty()
    path = os.ttyname(slave)
    src = NmeaSource(path, baudrate=9600)
    try:
        assert src.opened.wait(5.0)
        lines = log_lines("bt451.log")
        for ln in lines[:200] + ["$GPGGA,garbage*00"]:
            os.write(master, ln.encode() + b"\r\n")
        assert wait_for(lambda: src.last_good() is not None and src.counters["garbage"] >= 1, 5.0)
        assert src.last_good().lat == pytest.approx(55.79, abs=0.02)  # Lithuania, 55.8N
        assert src.state()["source"] == "nmea"
    finally:
        src.close()
        os.close(master)
        os.close(slave)
