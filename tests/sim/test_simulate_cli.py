"""``adhesion-edge simulate`` end to end: files written, truth CSV columns and content, errors."""

from __future__ import annotations

import csv

import can
import numpy as np
import pytest
import yaml

from edge.cli import main
from edge.sim.run import TRUTH_COLUMNS
from edge.sim.scenario import load_scenario

SCN = {
    "name": "cli",
    "duration": 2.0,
    "speed": 50.0,
    "seed": 2,
    "adhesion": {
        "base": 0.56,
        "patches": [{"start": 40.0, "length": 30.0, "mu": 0.04}],
        "steps": [{"at": 90.0, "mu": 0.1}],
    },
    "track": {"irregularity": "erri_high", "lateral_step": {"at": 60.0, "size": 0.005}},
    "gnss": {"outages": [{"start": 1.0, "end": 1.5}]},
}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    scn = tmp / "cli.yaml"
    scn.write_text(yaml.safe_dump(SCN))
    out, truth, nmea = tmp / "run.log", tmp / "truth.csv", tmp / "gps.nmea"
    rc = main(
        ["simulate", "--scenario", str(scn), "--out", str(out), "--truth", str(truth), "--nmea", str(nmea)]
    )
    return rc, scn, out, truth, nmea


def test_files_written(outputs):
    rc, _, out, truth, nmea = outputs
    assert rc == 0
    frames = list(can.LogReader(str(out)))
    # 2 s: 401 samples x 12 sample frames + 2 heartbeats x 6 + 21 motion + 16 position frames (outage)
    assert len(frames) == 401 * 12 + 2 * 6 + 21 + 16
    assert nmea.read_text().count("$GPGGA") == 21


def test_truth_csv(outputs):
    _, scn_path, _, truth, _ = outputs
    with open(truth, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == TRUTH_COLUMNS
    assert len(rows) == 4 * 401
    assert [int(r["wheelset"]) for r in rows[:8]] == [1, 2, 3, 4, 1, 2, 3, 4]
    scn = load_scenario(scn_path)
    t = np.array([float(r["t"]) for r in rows])
    assert t[0] == scn.start_time and t[-1] == pytest.approx(scn.start_time + 2.0, abs=1e-6)
    dist = np.array([float(r["distance"]) for r in rows])
    mu = np.array([float(r["mu"]) for r in rows])
    # the dynamics' mu (A1) at the wheelset equals the scenario's profile at the wheelset's distance
    # (compare away from the edges, where the distance grid of the two differs by interpolation)
    prof = scn.adhesion.mu_at(dist)
    edges = [40.0, 70.0, 90.0]
    away = np.min(np.abs(dist[:, None] - np.array(edges)[None, :]), axis=1) > 0.5
    np.testing.assert_array_equal(mu[away], prof[away])
    # wheelset 1 at body centre + 9.5 + 1.28 m, moving at 50 m/s
    ws1 = [r for r in rows if r["wheelset"] == "1"]
    assert float(ws1[0]["distance"]) == pytest.approx(10.78, abs=1e-6)
    assert float(ws1[-1]["distance"]) == pytest.approx(10.78 + 100.0, abs=1e-3)
    cls = {r["adhesion_class"] for r in rows}
    assert cls == {"dry", "low", "very_low"}
    for r in rows:
        m = float(r["mu"])
        assert r["adhesion_class"] == ("very_low" if m < 0.05 else "low" if m < 0.15 else "dry")
    # the track step of 5 mm shows in track_y of wheelset 1 beyond 60.5 m
    after = [float(r["track_y"]) for r in ws1 if float(r["distance"]) > 61.0]
    before = [float(r["track_y"]) for r in ws1 if float(r["distance"]) < 59.0]
    assert np.mean(after) - np.mean(before) == pytest.approx(0.005, abs=0.003)


def test_seed_option_changes_log(outputs, tmp_path):
    _, scn, out, _, _ = outputs
    other = tmp_path / "other.log"
    assert main(["simulate", "--scenario", str(scn), "--out", str(other), "--seed", "99"]) == 0
    assert other.read_bytes() != out.read_bytes()


def test_bad_scenario_exit_code_and_message(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**SCN, "adhesion": {"base": 1.5}}))
    assert main(["simulate", "--scenario", str(bad), "--out", str(tmp_path / "x.log")]) == 1
    err = capsys.readouterr().err
    assert "adhesion.base" in err and str(bad) in err


def test_bad_set_override(tmp_path, capsys):
    scn = tmp_path / "s.yaml"
    scn.write_text(yaml.safe_dump(SCN))
    assert (
        main(["simulate", "--scenario", str(scn), "--set", "speed=-3", "--out", str(tmp_path / "x.log")]) == 1
    )
    assert "speed" in capsys.readouterr().err
