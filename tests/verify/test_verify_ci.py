"""`adhesion-edge verify` on the committed CI suite: full pipeline, metric floors, determinism.

Six short held-out-like runs (config/suites/ci: own seeds, perturbed vehicles) go through the simulator,
a CAN log and the replay pipeline, scored with the committed look-ups (config/calibration.yaml,
config/calibration-paper.yaml). The floors are the measured values (recorded beside each, command
below) rounded down to the percent, less one point for floating-point differences between machines;
they are not loosened to pass: if a change moves a number below its floor, that is a regression to
look at (or, after a deliberate change and a re-measurement, a floor to move - up or down - in the
same commit, with the new measured value).

    adhesion-edge verify --suite config/suites/ci --report /tmp/ci --jobs 2
"""

from __future__ import annotations

import json

import pytest

from edge.cli import main
from edge.paths import CONFIG_DIR

CI_SUITE = CONFIG_DIR / "suites" / "ci"

# Measured 22:40 on 2026-12-14 with the committed look-ups, refitted on the calibration suite with 12 runs
# at each very-low level (was 4), assessment.saturation_weight 0.25 (was 0.5) and assessment.dry_hysteresis
# 0.1 (new), both chosen on the development suite:
#   creep_slope: dry 100.0 %, low 95.68 %, very low 96.60 %; detection (leaves dry for good) worst
#                dry->very low 1.185 s, dry->low 1.43 s; patches 2 of 2; events on the dry run 0
#   paper:       dry 46.82 %, low 36.46 %, very low 71.96 %; detection worst dry->very low 2.585 s,
#                dry->low 12.93 s; patches 1 of 2; events on the dry run 0 (its look-up refitted on the
#                same 48 runs: very low was 46.13 %; the dry hysteresis is creep_slope's only)
# (Before, 20:44, with 4 runs per very-low level and weight 0.5: creep_slope low 100.0 %, very low 87.7 %,
# dry->low 4.33 s; the more thorough calibration alone gave low 100.0 %, very low 94.1 %.)
# Re-measured after assessment.dry_return_dwell 0.5 s (new, chosen on the development suite): every figure
# above unchanged (the CI steps have no short excursion past the dry margin). Then (23:40 on 2026-12-14)
# after assessment.min_creepage_rms 1.6e-4 (new, chosen on the development suite): creep_slope low
# 95.68 -> 100.0 %, everything else unchanged.
# Re-measured 19:53 on 2026-12-16 after the look-up fitted on the ensemble of three contact laws with the
# measure relative to the dry baseline (assessment.dry_baseline 1.243e7, dry floor 0.75; docs/accuracy.md):
#   creep_slope: dry 95.81 % (was 100.0: the dry run's perturbed vehicle A has its own dry slope, which
#                the nominal baseline does not cancel), low 100.0 %, very low 100.0 % (was 96.60);
#                detection worst dry->very low 0.685 s (was 1.185), dry->low 0.73 s (was 1.43); patches
#                2 of 2; events on the dry run 0. paper: unchanged. Again with assessment.dry_hysteresis
#                and dry_return_dwell 0 (now the default): every figure identical.
# Re-measured 22:20 on 2026-12-16 after the look-up became the three laws' envelope (the lowest mu the
# laws allow, widened by half their spread; the dry class from the floor 0.75 with a 5 % ramp to mu 0.56;
# edge.assess.calibration.fit_envelope, docs/accuracy.md): creep_slope dry 100.0 % (was 95.81: the dry
# points no longer sit at the calibration runs' 5 % quantile, which perturbed vehicle A's own slope fell
# below), low 100.0 %, very low 100.0 %; detection worst dry->very low 0.69 s, dry->low 0.73 s (unchanged);
# patches 2 of 2; events on the dry run 0. paper: unchanged.
# Percentages: rounded down, less one point. Times: plus one output interval (0.1 s).
FLOORS = {
    "creep_slope": {"dry": 0.99, "low": 0.99, "very_low": 0.99},
    "paper": {"dry": 0.45, "low": 0.35, "very_low": 0.70},
}
DETECT_MAX_S = {  # worst 'leaves dry for good' time per step kind
    "creep_slope": {"dry->very_low": 0.785, "dry->low": 0.83},
    "paper": {"dry->very_low": 2.685, "dry->low": 13.03},
}
PATCHES_FOUND_MIN = {"creep_slope": 2, "paper": 1}  # of 2
DRY_EVENTS_MAX = {"creep_slope": 0, "paper": 0}


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    base = tmp_path_factory.mktemp("verify-ci")
    a, b = base / "a", base / "b"
    assert main(["verify", "--suite", str(CI_SUITE), "--report", str(a), "--jobs", "2", "--no-progress"]) == 0
    # The second run differs in what must not matter: one process, no figures, logs kept.
    assert (
        main(
            [
                "verify",
                "--suite",
                str(CI_SUITE),
                "--report",
                str(b),
                "--jobs",
                "1",
                "--no-progress",
                "--no-figures",
                "--logs",
                str(base / "logs"),
            ]
        )
        == 0
    )
    return a, b


def test_verify_is_deterministic(reports):
    a, b = reports
    assert (a / "metrics.json").read_bytes() == (b / "metrics.json").read_bytes()


def test_verify_from_kept_logs_gives_the_same_metrics(reports):
    # a third run replays the logs and truth CSVs the second one kept instead of simulating
    a, b = reports
    c = b.parent / "c"
    args = ["verify", "--suite", str(CI_SUITE), "--report", str(c), "--jobs", "2", "--no-progress"]
    assert main([*args, "--no-figures", "--logs", str(b.parent / "logs")]) == 0
    assert (a / "metrics.json").read_bytes() == (c / "metrics.json").read_bytes()


def test_verify_keeps_the_logs_it_was_asked_to(reports):
    _, b = reports
    logs = b.parent / "logs"
    stems = sorted(p.stem for p in CI_SUITE.glob("*.yaml"))
    assert sorted(p.stem for p in logs.glob("*.log")) == stems
    assert sorted(p.name.removesuffix(".truth.csv") for p in logs.glob("*.truth.csv")) == stems


def test_verify_writes_report_and_figures(reports):
    a, _ = reports
    text = (a / "report.md").read_text()
    assert "| dry (μ = 0.56) | 69 % |" in text and "`paper`" in text and "`creep_slope`" in text
    assert (a / "figure3_rms_moment.png").stat().st_size > 10_000
    assert (a / "figure4_adhesion_steps.png").stat().st_size > 10_000
    doc = json.loads((a / "metrics.json").read_text())
    assert set(doc["variants"]) == {"paper", "creep_slope"}
    assert len(doc["runs"]) == 6
    for run in doc["runs"]:  # every frame the simulator wrote was accepted by the decoder
        assert run["replay"]["rejected"] == 0 and run["replay"]["accepted"] > 0


@pytest.mark.parametrize("method", ["creep_slope", "paper"])
def test_verify_metrics_above_measured_floors(reports, method):
    a, _ = reports
    v = json.loads((a / "metrics.json").read_text())["variants"][method]
    for level, floor in FLOORS[method].items():
        assert v["table1"]["paper_levels"][level]["time_in_region"] >= floor, (method, level)
    for kind, worst in DETECT_MAX_S[method].items():
        det = v["step_summary"][kind]["detect"]
        assert det["detected"] == det["count"] == 4 and det["max"] <= worst, (method, kind)
    assert v["patches"]["total"] == 2 and v["patches"]["found"] >= PATCHES_FOUND_MIN[method]
    assert v["false_alarms"]["events"] <= DRY_EVENTS_MAX[method]
