"""Bus construction, the self-healing reader thread, pacing, and the replay command."""

from __future__ import annotations

import csv
import json
import threading
from pathlib import Path

import can
import pytest
from conftest import StandInEstimator, make_frames, write_log

import edge.pipeline as edge_pipeline
import edge.sources.bus as edge_bus
from edge.cli import main as cli_main
from edge.commands.replay import COLUMNS
from edge.config import CanBusConfig
from edge.errors import SourceError
from edge.sources.bus import LiveFrameSource, open_bus, paced

# the reader's progress signal is waited on with this limit: a guard against a hang, not a timing
# assertion (what takes 0.1 s idle can take seconds on a loaded machine)
HANG_GUARD = 60.0


def test_socketcan_without_kernel_support_is_a_clear_error():
    cfg = CanBusConfig(interface="socketcan", channel="vcan-does-not-exist")
    with pytest.raises(SourceError) as exc:
        open_bus(cfg, [0x101])
    text = str(exc.value)
    assert "socketcan" in text and "vcan-does-not-exist" in text
    # this machine has no SocketCAN; a gateway without the device says so instead
    assert "no SocketCAN" in text or "no such network device" in text


def test_unknown_interface_is_a_clear_error():
    with pytest.raises(SourceError, match="no-such-iface"):
        open_bus(CanBusConfig(interface="no-such-iface", channel="x"))


def test_kernel_filters_pass_only_configured_ids():
    cfg = CanBusConfig(interface="virtual", channel="bus-filter-test", kernel_filters=True)
    rx = open_bus(cfg, [0x101, (0x18FF0001, True)])
    tx = can.Bus(interface="virtual", channel="bus-filter-test")
    try:
        assert rx.filters == [
            {"can_id": 0x101, "can_mask": 0x7FF, "extended": False},
            {"can_id": 0x18FF0001, "can_mask": 0x1FFFFFFF, "extended": True},
        ]
        tx.send(can.Message(arbitration_id=0x102, data=b"\x00", is_extended_id=False))
        tx.send(can.Message(arbitration_id=0x101, data=b"\x01", is_extended_id=False))
        tx.send(can.Message(arbitration_id=0x18FF0001, data=b"\x02", is_extended_id=True))
        got = [rx.recv(0.5), rx.recv(0.5), rx.recv(0.05)]
        assert [m.arbitration_id for m in got[:2]] == [0x101, 0x18FF0001] and got[2] is None
    finally:
        tx.shutdown()
        rx.shutdown()


def test_bounded_queue_counts_drops():
    cfg = CanBusConfig(interface="virtual", channel="bus-queue-test", receive_queue=10)
    src = LiveFrameSource(cfg)
    tx = can.Bus(interface="virtual", channel="bus-queue-test")
    try:
        for i in range(50):
            tx.send(can.Message(arbitration_id=0x100 + i, data=b"", is_extended_id=False))
        assert src.wait_taken(50, HANG_GUARD)
        st = src.stats()
        assert st["received"] == 10 and st["dropped"] == 40 and st["alive"]
        assert [src.get(0.1).arbitration_id for _ in range(10)] == [0x100 + i for i in range(10)]
        assert src.get(0.01) is None
    finally:
        tx.shutdown()
        src.close()
    assert not src.alive


class FlakyBus:
    """recv raises ``fail`` times, then returns frames; records shutdown order."""

    def __init__(self, fail: int, log: list):
        self.fail = fail
        self.log = log
        self.n = 0
        self._closed = threading.Event()

    def recv(self, timeout=None):
        if self.fail > 0:
            self.fail -= 1
            raise can.CanOperationError("bus-off")
        self.n += 1
        if self.n > 3:  # an idle bus: recv waits out its timeout (or the shutdown), then None
            self._closed.wait(timeout)
            return None
        return can.Message(arbitration_id=self.n, data=b"", is_extended_id=False)

    def shutdown(self):
        self._closed.set()
        self.log.append(("shutdown", threading.current_thread().name))


def test_reader_survives_errors_and_reopens_its_bus(monkeypatch):
    log: list = []
    buses = [FlakyBus(1, log), FlakyBus(0, log)]
    monkeypatch.setattr(edge_bus, "open_bus", lambda *a, **k: buses.pop(0))
    src = LiveFrameSource(CanBusConfig(), backoff=(0.01, 0.05), recv_timeout=0.01)
    try:
        assert src.wait_taken(3, HANG_GUARD)
        st = src.stats()
        # the recv error is counted, the broken bus shut down and a new one opened
        assert st["bus_errors"] == 1 and st["reopens"] == 1 and st["alive"]
        assert "bus-off" in st["last_error"]
        assert [src.get(0.1).arbitration_id for _ in range(3)] == [1, 2, 3]
    finally:
        src.close()
    assert not src.alive
    # the broken bus by the reader, then the new one at close, after the reader thread stopped
    assert [name for _, name in log] == ["adhesion-can-rx", "MainThread"]


def test_reopen_failures_back_off_and_are_counted(monkeypatch):
    log: list = []
    calls = {"n": 0}

    def flaky_open(*a, **k):
        calls["n"] += 1
        if calls["n"] == 1:
            return FlakyBus(1, log)
        if calls["n"] < 4:
            raise SourceError("CAN interface 'socketcan', channel 'can0': no such network device")
        return FlakyBus(0, log)

    monkeypatch.setattr(edge_bus, "open_bus", flaky_open)
    src = LiveFrameSource(CanBusConfig(), backoff=(0.01, 0.02), recv_timeout=0.01)
    try:
        assert src.wait_taken(3, HANG_GUARD)
        st = src.stats()
        assert st["bus_errors"] == 1 and st["reopen_failures"] == 2 and st["reopens"] == 1
    finally:
        src.close()


def test_reader_with_a_borrowed_bus_retries_without_dying():
    log: list = []
    bus = FlakyBus(3, log)
    src = LiveFrameSource(CanBusConfig(), bus=bus, backoff=(0.01, 0.02), recv_timeout=0.01)
    try:
        assert src.wait_taken(3, HANG_GUARD)
        assert src.stats()["bus_errors"] == 3 and src.stats()["reopens"] == 0
    finally:
        src.close()
    assert log == []  # a bus the caller owns is not shut down by the source


def test_paced_recorded_and_fast_yield_every_frame_in_order():
    frames = [can.Message(timestamp=100.0 + 0.002 * i, arbitration_id=i, data=b"") for i in range(20)]
    assert [m.arbitration_id for m in paced(frames, "recorded")] == list(range(20))
    assert [m.arbitration_id for m in paced(frames, "fast")] == list(range(20))
    stop = threading.Event()
    stop.set()
    assert list(paced(frames, "recorded", stop=stop)) == []
    with pytest.raises(ValueError, match="pace"):
        list(paced(frames, "slow"))


def test_replay_command_writes_documented_columns(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(edge_pipeline, "make_estimator", lambda cfg, keep_series=False: StandInEstimator())
    log = tmp_path / "run.blf"
    write_log(make_frames(2.0), log)
    out, jl = tmp_path / "est.csv", tmp_path / "est.jsonl"
    assert cli_main(["replay", str(log), "--out", str(out), "--jsonl", str(jl)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert tuple(rows[0].keys()) == COLUMNS
    assert len(rows) == 39 and rows[0]["wheelset"] == "1" and rows[0]["mu"] == ""
    lines = [json.loads(x) for x in jl.read_text().splitlines()]
    assert len(lines) == 39 and lines[0]["mu"] is None and float(rows[0]["t"]) == lines[0]["t"]
    text = capsys.readouterr().out
    assert "path batch" in text and "WS1: accepted" in text and "wrote 39 estimates" in text
    # the per-frame path gives the same file
    out2 = tmp_path / "est2.csv"
    assert cli_main(["replay", str(log), "--out", str(out2), "--per-frame"]) == 0
    assert out2.read_text() == out.read_text()


def test_replay_command_reports_bad_input(tmp_path, capsys):
    assert cli_main(["replay", str(tmp_path / "missing.log"), "--out", str(tmp_path / "x.csv")]) == 1
    assert "not found" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("can: {bitrate: fast}\n")
    assert cli_main(["replay", str(tmp_path / "missing.log"), "--config", str(bad)]) == 1
    assert "bad.yaml" in capsys.readouterr().err


def test_replay_command_stops_cleanly_on_sigterm(tmp_path):
    import os
    import subprocess
    import sys

    log = tmp_path / "long.log"
    write_log(make_frames(20.0, status=False), log)
    out = tmp_path / "est.csv"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    here = str(Path(__file__).parent)
    code = (
        "import edge.pipeline as p, sys\n"
        f"sys.path.insert(0, {here!r})\n"
        "from conftest import StandInEstimator\n"
        # a ready line once some estimates exist (the signal handlers are installed before replay)
        "class Announcing(StandInEstimator):\n"
        "    def process(self, block):\n"
        "        out = super().process(block)\n"
        "        if self.tick >= 50 and not getattr(self, 'said', False):\n"
        "            self.said = True\n"
        "            print('REPLAYING', file=sys.stderr, flush=True)\n"
        "        return out\n"
        "p.make_estimator = lambda cfg, keep_series=False: Announcing()\n"
        "from edge.cli import main\n"
        f"raise SystemExit(main(['replay', {str(log)!r}, '--out', {str(out)!r}, '--pace', 'recorded']))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # wait for the ready line, however slow the machine (EOF means it exited first: a failure)
    while (line := proc.stderr.readline()) and "REPLAYING" not in line:
        pass
    assert "REPLAYING" in line, "replay ended before it announced itself"
    proc.send_signal(15)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert "interrupted" in stdout
    rows = out.read_text().splitlines()
    assert rows[0].startswith("t,wheelset") and 1 < len(rows) < 20 * 20


def test_wait_taken_returns_when_the_reader_has_taken_the_frames():
    cfg = CanBusConfig(interface="virtual", channel="bus-wait-taken-test", receive_queue=2)
    src = LiveFrameSource(cfg)
    tx = can.Bus(interface="virtual", channel="bus-wait-taken-test")
    try:
        assert src.wait_taken(0, 0.0)  # nothing asked: at once
        assert not src.wait_taken(1, 0.05)  # nothing sent: the limit passes, False
        waiter = threading.Thread(target=lambda: result.append(src.wait_taken(5, HANG_GUARD)))
        result: list[bool] = []
        waiter.start()  # waiting before the frames exist: woken by the reader, not by polling
        for i in range(5):
            tx.send(can.Message(arbitration_id=0x100 + i, data=b"", is_extended_id=False))
        waiter.join(HANG_GUARD + 5)
        assert result == [True]
        st = src.stats()
        assert (st["received"], st["dropped"]) == (2, 3)  # dropped frames were taken off the bus too
    finally:
        tx.shutdown()
        src.close()
