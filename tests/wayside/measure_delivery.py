"""Figures quoted in docs/delivery.md (not a test): ``python tests/wayside/measure_delivery.py``.

1. Validation cost per message (PayloadValidator.check on an estimate, an event, a status).
2. ``adhesion-edge watch`` peak memory (VmHWM) after 20 x 5 MB messages, and the time from SIGTERM
   to exit while a flood of rejected messages goes on.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
import timeit
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import test_wayside_watch_validation as tv  # noqa: E402
import wayside_support as ws  # noqa: E402
import zenoh  # noqa: E402

from edge.config import load_config  # noqa: E402
from edge.wayside.watch import PayloadValidator  # noqa: E402


def validation_cost() -> None:
    v = PayloadValidator(load_config().zenoh, 65536)
    est = json.dumps(tv.estimate_doc(position={"fix": "3d", "lat": 52.0, "lon": -1.0, "fix_age": 0.1,
                                                "distance_since_fix": 3.0})).encode()
    ev = json.dumps(tv.event_doc()).encode()
    for name, key, payload in (("estimate", f"{tv.A}/adhesion/1", est), ("event", tv.EV_KEY, ev)):
        n = 2000
        t = timeit.timeit(lambda key=key, payload=payload: v.check(key, payload), number=n)
        print(f"validate {name:<8} {len(payload):5d} B: {t / n * 1e6:7.1f} us/message")


FLOOD_MESSAGES = 3000  # rejected messages sent before the SIGTERM


def _stored_events(db: Path) -> int:
    """Events the watcher has stored in its database so far (0 while it has none or no table yet)."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as c:
            return int(c.execute("SELECT COUNT(*) FROM events").fetchone()[0])
    except sqlite3.Error:
        return 0


def rss_kb(pid: int, field: str = "VmHWM:") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field):
            return int(line.split()[1])
    return 0


def flood_and_sigterm() -> None:
    port = ws.free_port()
    env = {**os.environ, "PYTHONPATH": str(HERE) + os.pathsep + str(ws.REPO)}
    tmp = Path(tempfile.mkdtemp())
    peer = zenoh.open(zenoh.Config.from_json5(ws.peer_config_json(listen_port=port)))
    p = subprocess.Popen([sys.executable, "-m", "edge.cli", "watch", "--connect", f"tcp/127.0.0.1:{port}",
                          "--db", str(tmp / "w.sqlite"), "--refresh", "0"], cwd=tmp, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = ""
    while not line.startswith("WATCH connected"):
        line = p.stdout.readline()
    tv._wait_matched(peer, tv.EV_KEY)
    base = rss_kb(p.pid, "VmRSS:")
    big = b"x" * 5_000_000
    for _ in range(20):
        peer.put(tv.EV_KEY, big, congestion_control=zenoh.CongestionControl.BLOCK)
    # a valid event after them: the watcher handles messages in order, so once it has stored this one
    # it has handled the 20 large ones
    peer.put(tv.EV_KEY, json.dumps(tv.event_doc()).encode(), congestion_control=zenoh.CongestionControl.BLOCK)
    if not ws.wait_for(lambda: _stored_events(tmp / "w.sqlite") > 0, 60.0):
        raise SystemExit("the watcher did not store the marker event within 60 s")
    print(f"watch RSS at start {base / 1024:.0f} MB; peak after 20 x 5 MB messages "
          f"{rss_kb(p.pid) / 1024:.0f} MB")
    stop = threading.Event()
    flooded = threading.Event()  # FLOOD_MESSAGES sent: SIGTERM goes in while the flood goes on
    sent = [0]

    def flood():
        pub = peer.declare_publisher(tv.EV_KEY, congestion_control=zenoh.CongestionControl.DROP)
        payloads = [json.dumps(tv.event_doc(seq=10**30)).encode(), tv.nested_lists(30000), b"x" * 60_000]
        while not stop.is_set():
            pub.put(payloads[sent[0] % 3])
            sent[0] += 1
            if sent[0] == FLOOD_MESSAGES:
                flooded.set()
        pub.undeclare()

    th = threading.Thread(target=flood, daemon=True)
    th.start()
    if not flooded.wait(120.0):
        raise SystemExit(f"fewer than {FLOOD_MESSAGES} flood messages sent in 120 s")
    peak = rss_kb(p.pid)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    rc = p.wait(60)
    dt = time.monotonic() - t0
    stop.set()
    th.join(10)
    tail = p.stdout.read().strip().splitlines()[-1]
    print(f"flood: {sent[0]} messages sent before SIGTERM ({FLOOD_MESSAGES} first); exit code {rc} "
          f"{dt:.2f} s after SIGTERM; peak RSS {peak / 1024:.0f} MB")
    print(f"watch's last line: {tail[:300]}")
    peer.close()


if __name__ == "__main__":
    validation_cost()
    flood_and_sigterm()
