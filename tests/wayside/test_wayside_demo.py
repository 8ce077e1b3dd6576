"""`adhesion-edge demo` end to end (short): simulator -> virtual bus -> service -> watcher process."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
from wayside_support import load_schema, validate

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_demo_runs_end_to_end_and_the_watcher_receives(tmp_path):
    out = tmp_path / "demo-out"
    r = subprocess.run([sys.executable, "-m", "edge.cli", "demo", "--duration", "8", "--speedup", "4",
                        "--out", str(out)], cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)},
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "==== demo summary ====" in r.stdout
    assert "VEHICLE unit-001 online" in r.stdout
    with sqlite3.connect(out / "demo-watch.sqlite") as c:
        n_est = c.execute("SELECT COUNT(*) FROM estimates").fetchone()[0]
        n_pos = c.execute("SELECT COUNT(*) FROM estimates WHERE lat IS NOT NULL").fetchone()[0]
        per_ws = dict(c.execute("SELECT wheelset, COUNT(*) FROM estimates GROUP BY wheelset").fetchall())
        n_status = c.execute("SELECT COUNT(*) FROM status").fetchone()[0]
        status = json.loads(c.execute("SELECT doc FROM status").fetchone()[0])
    # the real decoder/aligner/bus counters and the CAN GNSS state fit the shipped schema
    assert validate(status, load_schema("status")) == []
    assert status["gps"]["source"] == "can" and status["gps"]["position"]["fix"] == "3d"
    assert status["decoder"]["frames"] > 0
    # 8 s at 2 estimates/s per wheelset, 4 wheelsets: every wheelset's estimates arrive, each with its
    # position. Not how many: estimates go with DROP congestion control (a late estimate is replaced
    # by the next), so on a loaded machine some are dropped by design (38 of 40 seen at load 7).
    assert sorted(per_ws) == [1, 2, 3, 4] and min(per_ws.values()) >= 3, per_ws
    assert n_pos == n_est and n_status == 1
    assert (out / "demo-map.png").read_bytes()[:4] == b"\x89PNG"
    gj = json.loads((out / "demo-events.geojson").read_text())
    assert gj["features"][0]["properties"]["kind"] == "route"
    assert f"watcher received {n_est} estimates" in r.stdout
