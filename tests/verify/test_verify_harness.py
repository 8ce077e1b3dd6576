"""The harness's plumbing end to end with the real simulator and an oracle in place of the pipeline.

The oracle reports the simulator's own truth (μ, class, moment) at 10 Hz, so every metric has a known
answer: 100 % in region, MAE 0, a step settled at the first output instant after it (< 0.1 s), the
patch found, no false event, and the moment correlation exactly 1.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from edge.config import load_config
from edge.records import AdhesionClass, AdhesionEstimate, Quality
from edge.sim.run import simulate
from edge.sim.scenario import load_scenario
from edge.verify.report import build_metrics
from edge.verify.suite import Variant, run_scenario


def _oracle(truth, cfg):
    def replay(path, cfg_v, *, batch=True, keep_series=True):
        assert path.stat().st_size > 0  # the harness really wrote the log it hands over
        t = truth.t[::20]
        th = cfg.assessment.classes
        est, series = [], {}
        for ws, cols in sorted(truth.wheelsets.items()):
            mu = cols["mu"][::20]
            series[ws] = {"t": truth.t, "yaw_moment": cols["yaw_moment"]}
            for k in range(t.size):
                c = "very_low" if mu[k] < th.very_low else "low" if mu[k] < th.low else "dry"
                q = Quality.WARMUP if t[k] - t[0] < cfg.assessment.window else Quality.OK
                est.append(
                    AdhesionEstimate(
                        t=float(t[k]),
                        wheelset=ws,
                        lateral_force=0.0,
                        yaw_moment=0.0,
                        lateral_force_rms=0.0,
                        yaw_moment_rms=0.0,
                        measure=1.0 / mu[k],
                        mu=float(mu[k]),
                        adhesion_class=AdhesionClass(c),
                        confidence=1.0,
                        quality=int(q),
                        speed=55.0,
                    )
                )
        est.sort(key=lambda e: (e.t, e.wheelset))
        return SimpleNamespace(estimates=est, stats={"frames": 1}, series=series)

    return replay


def _write(tmp_path, name, adhesion):
    doc = {
        "name": name,
        "duration": 12.0,
        "speed": 55.556,
        "seed": 7,
        "adhesion": adhesion,
        "track": {"irregularity": "erri_low"},
    }
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.mark.parametrize("kind", ["steps", "patches"])
def test_oracle_gives_perfect_scores(tmp_path, kind):
    cfg = load_config()
    if kind == "steps":
        path = _write(tmp_path, "step", {"base": 0.56, "steps": [{"at": 420.0, "mu": 0.038}]})
    else:
        path = _write(
            tmp_path, "patch", {"base": 0.56, "patches": [{"start": 330.0, "length": 100.0, "mu": 0.03}]}
        )
    truth = simulate(load_scenario(path), cfg, frames=False).truth
    outs = run_scenario(path, [Variant("oracle")], cfg, replay_fn=_oracle(truth, cfg))
    (out,) = outs
    assert out.kind == kind and out.distance == pytest.approx(12.0 * 55.556, rel=1e-3)
    doc = build_metrics(outs, cfg, suite="tmp", variants=["oracle"])
    v = doc["variants"]["oracle"]
    if kind == "steps":
        assert len(v["steps"]) == 4  # one step seen by each wheelset, in turn
        for s in v["steps"]:
            assert s["to"] == "very_low" and 0.0 <= s["settle_s"] < 0.1 and s["detect_s"] == s["settle_s"]
        # wheelset 1 leads: it meets the step first (2 x 9.5 m + 2 x 1.28 m ahead of wheelset 4)
        t_ws = {s["wheelset"]: s["t_step"] for s in v["steps"]}
        assert t_ws[1] < t_ws[2] < t_ws[3] < t_ws[4]
        assert t_ws[4] - t_ws[1] == pytest.approx((2 * 9.5 + 2 * 1.28) / 55.556, abs=0.01)
        assert v["targets"]["steps_within_3s"]["met"] is True
    else:
        assert v["patches"]["total"] == 1 and v["patches"]["found"] == 1 and v["patches"]["false_events"] == 0
        assert v["targets"]["every_patch_found"]["met"] is True


def test_oracle_constant_run_and_moment(tmp_path):
    cfg = load_config()
    path = _write(tmp_path, "const", {"base": 0.072})
    truth = simulate(load_scenario(path), cfg, frames=False).truth
    outs = run_scenario(path, [Variant("oracle")], cfg, replay_fn=_oracle(truth, cfg))
    doc = build_metrics(outs, cfg, suite="tmp", variants=["oracle"])
    v = doc["variants"]["oracle"]
    low = v["table1"]["by_class"]["low"]
    # 12 s at 10 Hz = 120 instants (+1), minus the 5 s warm-up: ~70 instants x 4 wheelsets, all in region.
    assert low["time_in_region"] == 1.0 and low["mae"] == 0.0 and low["instants"] >= 4 * 65
    assert v["confusion"]["low"]["low"] == low["instants"]
    # the harness scores against the truth CSV as written, which keeps the moment to 0.01 N m
    assert np.allclose(outs[0].fig["yaw_moment_est"], outs[0].fig["yaw_moment_true"], rtol=0.0, atol=0.00501)


def test_logs_folder_is_reused_with_its_truth_csv(tmp_path):
    """A second run with ``logs`` replays the kept log and reads the truth CSV instead of simulating."""
    cfg = load_config()
    path = _write(tmp_path, "reuse", {"base": 0.56, "steps": [{"at": 420.0, "mu": 0.072}]})
    truth = simulate(load_scenario(path), cfg, frames=False).truth
    logs = tmp_path / "logs"
    first = run_scenario(path, [Variant("oracle")], cfg, logs=logs, replay_fn=_oracle(truth, cfg))[0]
    assert (logs / "reuse.log").is_file() and (logs / "reuse.truth.csv").is_file()
    (logs / "reuse.log").write_bytes(
        b""
    )  # prove the log is not re-simulated: the oracle only needs it to exist
    with pytest.raises(AssertionError):
        run_scenario(path, [Variant("oracle")], cfg, logs=logs, replay_fn=_oracle(truth, cfg))
    (logs / "reuse.log").write_bytes(b"x")
    second = run_scenario(path, [Variant("oracle")], cfg, logs=logs, replay_fn=_oracle(truth, cfg))[0]
    assert [(c.wheelset, c.t, c.mu_after) for c in second.changes] == [
        (c.wheelset, pytest.approx(c.t, abs=1e-6), c.mu_after) for c in first.changes
    ]
    assert second.distance == pytest.approx(first.distance, abs=1e-3)
    assert np.array_equal(second.traces[2].mu_true, first.traces[2].mu_true)
