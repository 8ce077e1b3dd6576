"""A CI-sized leave-one-law-out run (every contact law, 12 s runs) and calibrate on labelled logs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from edge.assess.calibration import Lookup
from edge.commands import calibrate
from edge.errors import ConfigError
from edge.paths import CONFIG_DIR
from edge.sim.contact_laws import LAWS
from edge.verify.lolo import format_runs, format_table, run_lolo, score_law

CI = CONFIG_DIR / "suites" / "lolo-ci"


@pytest.fixture(scope="module")
def lolo(tmp_path_factory):
    out = tmp_path_factory.mktemp("lolo")
    result = run_lolo(CI / "calibration", CI / "heldout", out / "report", logs=out / "logs")
    return result, out


def test_every_law_is_scored_under_lookups_that_left_it_out(lolo):
    result, out = lolo
    assert result["laws"] == list(LAWS)
    for law in LAWS:
        assert set(result["per_law"][law]) == {"in_law", "left_out", "ensemble"}
        left = Lookup.load(out / "report" / f"lookup-left_out-{law}.yaml")
        own = Lookup.load(out / "report" / f"lookup-in_law-{law}.yaml")
        assert left.provenance["laws"] == [x for x in LAWS if x != law]
        assert own.provenance["laws"] == [law]
    assert Lookup.load(out / "report" / "lookup-ensemble.yaml").provenance["laws"] == list(LAWS)
    # every law's held-out runs were simulated under that law (kept per law) and nowhere else
    for law in LAWS:
        assert sorted(p.name for p in (out / "logs" / law / "heldout").glob("*.log")) == sorted(
            p.stem + ".log" for p in (CI / "heldout").glob("*.yaml")
        )


def test_in_law_lookup_reads_its_own_dry_run_as_dry_and_worst_is_the_minimum(lolo):
    result, _ = lolo
    for law in LAWS:
        t = result["per_law"][law]["in_law"]["time_in_region"]
        assert t["dry"] >= 0.9, law
        assert 0.0 <= t["low"] <= 1.0
    for name in ("in_law", "left_out", "ensemble"):
        for lv in ("dry", "low"):
            vals = [result["per_law"][law][name]["time_in_region"][lv] for law in LAWS]
            assert result["worst"][name]["time_in_region"][lv] == pytest.approx(min(vals))
    table = format_table(result)
    assert table.count("| **worst law** |") == 3 and all(law in table for law in LAWS)


def _args(**kw) -> argparse.Namespace:
    base = dict(
        runs=None,
        labels=None,
        laws=None,
        out=None,
        method=None,
        config=None,
        set=[],
        statistic=None,
        quantile=0.95,
        quantile_very_low=0.99,
        jobs=1,
        logs=None,
        no_progress=True,
        dry_floor=None,
    )
    return argparse.Namespace(**{**base, **kw})


def test_calibrate_on_labelled_recorded_logs_matches_the_simulated_fit(lolo, tmp_path):
    # the CI calibration runs of one law, kept as CAN logs, labelled with their mu as a fleet would
    result, out = lolo
    law = LAWS[1]
    logs = sorted((out / "logs" / law / "calibration").glob("*.log"))
    mus = {p: float(p.name.split("-mu")[1].split("-")[0]) for p in logs}
    labels = tmp_path / "labels.yaml"
    labels.write_text(yaml.safe_dump({"runs": [{"log": str(p), "mu": mu} for p, mu in mus.items()]}))
    # the fleet's vehicle has its own dry baseline (with the default config, the lolo run found it)
    base = result["dry_baselines"].get(law)
    over = [f"assessment.dry_baseline={base!r}"] if base else []
    calibrate.run(_args(labels=str(labels), out=str(tmp_path / "fleet.yaml"), set=over))
    fleet = Lookup.load(tmp_path / "fleet.yaml")
    sim = Lookup.load(out / "report" / f"lookup-in_law-{law}.yaml")
    np.testing.assert_allclose(fleet.measures, sim.measures, rtol=1e-9)
    np.testing.assert_allclose(fleet.mus, sim.mus)
    assert fleet.provenance["labels"].endswith("labels.yaml")


def test_calibrate_labels_are_validated(tmp_path):
    bad = tmp_path / "labels.yaml"
    bad.write_text(yaml.safe_dump({"runs": [{"log": "missing.log", "mu": 0.1}]}))
    with pytest.raises(ConfigError, match="log not found"):
        calibrate.run(_args(labels=str(bad), out=str(tmp_path / "x.yaml")))
    bad.write_text(yaml.safe_dump({"runs": [{"log": "a.log", "mu": 1.5}]}))
    with pytest.raises(ConfigError, match=r"runs\[0\]\.mu"):
        calibrate.run(_args(labels=str(bad), out=str(tmp_path / "x.yaml")))
    with pytest.raises(ConfigError, match="exactly one of"):
        calibrate.run(_args(runs=str(CI / "calibration"), labels=str(bad), out=str(tmp_path / "x.yaml")))
    with pytest.raises(ConfigError, match="--laws"):
        calibrate.run(_args(runs=str(CI / "calibration"), laws="hertz", out=str(tmp_path / "x.yaml")))
    assert Path(CI / "calibration").is_dir()


def test_dry_floor_raises_only_the_dry_class_points():
    from edge.assess.calibration import fit_lookup

    rng = np.random.default_rng(1)
    measures = {
        0.038: rng.uniform(0.05, 0.1, 500),
        0.1: rng.uniform(0.2, 0.3, 500),
        0.3: rng.uniform(0.3, 0.4, 500),
    }
    measures[0.15] = rng.uniform(0.28, 0.36, 500)
    measures[0.56] = rng.uniform(0.95, 1.05, 500)
    plain = fit_lookup(measures, statistic="safe", quantile=0.95, low_threshold=0.15)
    floored = fit_lookup(measures, statistic="safe", quantile=0.95, low_threshold=0.15, dry_floor=0.75)
    p, f = dict((mu, x) for x, mu in plain.points), dict((mu, x) for x, mu in floored.points)
    assert f[0.038] == p[0.038] and f[0.1] == p[0.1]  # wet levels untouched
    assert p[0.15] < 0.75 and f[0.15] == pytest.approx(0.75)  # dry-class levels below the floor are raised
    assert f[0.3] == pytest.approx(0.75, abs=1e-5)
    assert f[0.56] == p[0.56] > 0.75
    # a reading at 0.6 of the dry slope is dry on the plain table, low (< 0.15) on the floored one
    assert float(plain(0.6)) >= 0.15 > float(floored(0.6))


def test_dry_baseline_divides_the_creep_slope_measure():
    import dataclasses

    from edge.assess.adhesion import NCOL, Classifier
    from edge.config import load_config

    a = load_config().assessment
    rng = np.random.default_rng(2)
    mm = np.abs(rng.normal(1.0, 0.2, (50, 2 * NCOL)))
    mm[:, 2] *= -1e7  # F xi: a positive slope
    mm[:, 5 + NCOL] *= 1.0
    raw, s_raw = Classifier(dataclasses.replace(a, dry_baseline=None), 200.0, None).measure(mm)
    rel, s_rel = Classifier(dataclasses.replace(a, dry_baseline=2.5e6), 200.0, None).measure(mm)
    np.testing.assert_allclose(rel, raw / 2.5e6, rtol=1e-12)
    np.testing.assert_array_equal(s_rel, s_raw)


def test_feature_dump_reproduces_the_pipelines_measure(lolo, tmp_path):
    # the offline design tool must see exactly what the estimator computes
    from edge.config import load_config
    from edge.verify.features import BARE, derived, dump_features
    from edge.verify.suite import Variant, run_suite

    _, out = lolo
    law = LAWS[0]
    one = tmp_path / "logs" / law / "calibration"
    one.mkdir(parents=True)
    src = sorted((out / "logs" / law / "calibration").glob("*.log"))[0]
    for p in (src, src.with_suffix(".truth.csv")):
        (one / p.name).symlink_to(p)
    assert dump_features(tmp_path / "logs", tmp_path / "f.npz") == 1
    f = dict(np.load(tmp_path / "f.npz"))
    d = derived(f, load_config(None, list(BARE)))
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / (src.stem + ".yaml")).write_text((CI / "calibration" / (src.stem + ".yaml")).read_text())
    outs = run_suite(
        suite,
        [Variant("bare", BARE)],
        logs=str(one),
        scenario_overrides={"contact": {"law": law}},
    )
    for ws, tr in outs[0].traces.items():
        sel = f["wheelset"] == ws
        np.testing.assert_array_equal(f["t"][sel], tr.t)
        np.testing.assert_allclose(d["measure"][sel], tr.measure, rtol=1e-12, equal_nan=True)
        np.testing.assert_array_equal(f["mu_true"][sel], tr.mu_true)
    # the Coulomb bound holds for the creep force: the windowed force RMS stays below mu x axle load
    steady = d["steady"]
    assert np.all(d["f_rms_w"][steady] < f["mu_true"][steady])


def test_with_the_dry_floor_left_out_and_ensemble_tables_meet_the_targets(lolo, tmp_path):
    # the CI-sized check with the shipped fitting (dry floor 0.75, law margin 0.5), replaying the logs
    # the fixture kept. Measured 22:50 on 2026-12-16: every left-out and ensemble figure 100.0 %
    # (in-law FASTSIM low 95.1 %); the targets are 90 % for dry and low.
    _, out = lolo
    report = tmp_path / "report"
    again = run_lolo(CI / "calibration", CI / "heldout", report, logs=out / "logs", dry_floor=0.75)
    for name in ("left_out", "ensemble"):
        t = again["worst"][name]["time_in_region"]
        assert t["dry"] >= 0.9 and t["low"] >= 0.9, (name, t)
        assert again["worst"][name]["dry_run_events"] == 0
    for law in LAWS:
        assert Lookup.load(tmp_path / "report" / f"lookup-left_out-{law}.yaml").upper is not None
        assert Lookup.load(tmp_path / "report" / f"lookup-in_law-{law}.yaml").upper is None


def test_score_law_scores_a_lookup_on_a_law_it_was_not_fitted_on(lolo):
    # Polach 1999 is never a calibration law: the three-law ensemble is scored on it, nothing refitted;
    # only the dry calibration run is simulated for its dry baseline
    result, out = lolo
    score = score_law(
        "polach1999",
        CI / "calibration",
        CI / "heldout",
        out / "report" / "lookup-ensemble.yaml",
        logs=out / "logs",
    )
    assert sorted(p.name for p in (out / "logs" / "polach1999" / "calibration").glob("*.log")) == [
        "lolo-ci-cal-mu0.560-200kmh-erri_high-s4201.log"
    ]
    assert set(score["per_law"]) == {"polach1999"} and set(score["per_law"]["polach1999"]) == {"shipped"}
    # both laws keep Kalker's full slope on dry rail (Polach 1999 k_A = k_S = 1; Kalker/SHE k_r = 1 at
    # mu >= 0.15) and saturate little at the running creepage: their dry baselines agree to 15 %
    own = score["dry_baselines"]["polach1999"]
    assert own == pytest.approx(result["dry_baselines"]["kalker_she"], rel=0.15)
    row = score["per_law"]["polach1999"]["shipped"]
    runs = row["per_run"]
    assert sorted(runs) == sorted(p.stem for p in (CI / "heldout").glob("*.yaml"))
    dry_run = runs["lolo-ci-const-mu0.560-190kmh-erri_low-B-s4204"]
    # CI-sized (one 12 s dry run for the baseline, a three-run look-up): mostly dry (measured 87 %)
    assert dry_run["level"] == "dry" and dry_run["classed"]["dry"] > 0.5
    assert dry_run["time_in_region"] == pytest.approx(row["time_in_region"]["dry"])
    assert "polach1999" in format_table(score) and "s4205" in format_runs(score)
    # on a calibration law, score_law is verify --lolo's ensemble row: same baseline, same figures
    same = score_law(
        "kalker_she",
        CI / "calibration",
        CI / "heldout",
        out / "report" / "lookup-ensemble.yaml",
        label="ensemble",
        logs=out / "logs",
    )
    assert same["dry_baselines"]["kalker_she"] == result["dry_baselines"]["kalker_she"]
    # (compared as JSON: NaN, a level the suite lacks, compares equal there)
    assert json.dumps(same["per_law"]["kalker_she"]["ensemble"], sort_keys=True) == json.dumps(
        result["per_law"]["kalker_she"]["ensemble"], sort_keys=True
    )
