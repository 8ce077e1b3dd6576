"""``adhesion-edge calibrate``: fit the measure -> μ look-up from simulated runs at known adhesion.

Every scenario of ``--runs`` must hold one constant μ (``adhesion.base``, no steps or patches). Each is
simulated, written as a CAN log and replayed through the full pipeline (the service's own code) with
the chosen assessment method; the normalised measure of every wheelset after the RMS warm-up is
collected per μ (per law with ``--laws``) and handed to :func:`edge.assess.calibration.fit_envelope`
(``safe``: at each measure the lowest μ the laws allow) or :func:`~edge.assess.calibration.fit_lookup`
(``median`` / ``mean``). The class thresholds are μ values
(``assessment.classes``), not fitted: they stay as configured.

``--laws polach,kalker_she,fastsim`` runs the suite once per simulator contact law and fits one look-up
on every law's measures (the ensemble: docs/accuracy.md). ``--labels FILE`` fits on *recorded* logs
instead (a fleet's own vehicles): FILE lists each log with the μ known for that run::

    runs:
      - {log: logs/2026-10-01-unit12-dry.blf, mu: 0.56}
      - {log: logs/2026-11-03-unit12-wet.asc, mu: 0.10}

(relative paths are resolved against FILE's folder). Every estimate after the warm-up, above
``assessment.min_speed`` and with a GNSS speed counts for its run's μ.

The output YAML records its provenance (suite, files, seeds, method, window, statistic) and no date,
so the same suite and code give the same file.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from edge.config import load_config
from edge.errors import ConfigError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", default=None, help="folder of constant-adhesion scenario YAML files")
    parser.add_argument(
        "--labels",
        default=None,
        metavar="FILE",
        help="fit on recorded logs instead of --runs: a YAML 'runs: [{log: PATH, mu: MU}, ...]'",
    )
    parser.add_argument(
        "--laws",
        default=None,
        metavar="LAW[,LAW]",
        help="simulate --runs under each of these contact laws and fit on the pooled measures",
    )
    parser.add_argument(
        "--out", required=True, help="calibration YAML to write (e.g. config/calibration.yaml)"
    )
    parser.add_argument(
        "--method",
        choices=["creep_slope", "paper"],
        default=None,
        help="assessment method to calibrate (default: the config's)",
    )
    parser.add_argument("--config", default=None, help="service config (default: the embedded one)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    parser.add_argument(
        "--statistic",
        choices=["median", "mean", "safe"],
        default=None,
        help="per-level statistic: the paper's 'mean' (default for paper), 'median', or 'safe' (a quantile "
        "on the safe side of each level and law, edge.assess.calibration.fit_envelope; creep_slope default)",
    )
    parser.add_argument("--quantile", type=float, default=0.95, help="quantile of the 'safe' statistic")
    parser.add_argument(
        "--dry-floor",
        type=float,
        default=None,
        help="with assessment.dry_baseline set: a reading is dry only at or above this fraction of the "
        "dry slope (edge.assess.calibration.fit_envelope dry_floor)",
    )
    parser.add_argument(
        "--law-margin",
        type=float,
        default=0.5,
        help="'safe' with --laws: a wet level's point lies this fraction of the laws' spread (in log) beyond "
        "the largest law's quantile (edge.assess.calibration.fit_envelope; default 0.5)",
    )
    parser.add_argument(
        "--quantile-very-low",
        type=float,
        default=0.99,
        help="the 'safe' quantile for the very-low levels (default 0.99: the very-low target is 99 %% of "
        "the time in region, the others 90 %%)",
    )
    parser.add_argument("--jobs", type=int, default=1, help="scenarios simulated in parallel (processes)")
    parser.add_argument(
        "--logs",
        default=None,
        metavar="DIR",
        help="keep each run's CAN log and truth CSV here and replay them when present (as in verify)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def collect_measures(outcomes) -> tuple[dict[float, np.ndarray], dict[float, list[str]]]:
    """Per true μ: every steady (post-warm-up) finite measure of every wheelset; and the runs used."""
    from edge.verify.suite import steady_mask

    by_mu: dict[float, list[np.ndarray]] = {}
    runs: dict[float, list[str]] = {}
    for out in outcomes:
        if out.kind != "constant":
            raise ConfigError(
                f"calibration runs must have one constant mu on irregular track (this one is '{out.kind}')",
                file=out.file,
            )
        mu = round(float(out.base_mu), 6)
        runs.setdefault(mu, []).append(out.scenario)
        for tr in out.traces.values():
            sel = steady_mask(tr) & np.isfinite(tr.measure)
            by_mu.setdefault(mu, []).append(tr.measure[sel])
    return {mu: np.concatenate(v) for mu, v in by_mu.items()}, runs


def labelled_log_measures(
    labels_file: str | Path, cfg
) -> tuple[dict[float, np.ndarray], dict[float, list[str]]]:
    """Per μ: the measures of recorded logs labelled with that μ (``--labels``); and the logs used.

    ``cfg`` must have the method set and no look-up (the measure does not depend on one). Estimates in
    the warm-up, below the minimum speed or without a GNSS speed do not count.
    """
    from edge.config import read_yaml
    from edge.pipeline import replay
    from edge.records import Quality

    path = Path(labels_file)
    data = read_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("runs"), list) or not data["runs"]:
        raise ConfigError("expected 'runs: [{log: PATH, mu: MU}, ...]'", file=str(path), key="runs")
    skip = int(Quality.WARMUP | Quality.LOW_SPEED | Quality.NO_SPEED | Quality.DIVERGED | Quality.RESET)
    by_mu: dict[float, list[np.ndarray]] = {}
    runs: dict[float, list[str]] = {}
    for i, item in enumerate(data["runs"]):
        key = f"runs[{i}]"
        if not isinstance(item, dict) or set(item) != {"log", "mu"}:
            raise ConfigError("each run needs exactly 'log' and 'mu'", file=str(path), key=key)
        mu = item["mu"]
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not 0.0 < float(mu) <= 1.0:
            raise ConfigError(f"mu must be a number in (0, 1], got {mu!r}", file=str(path), key=key + ".mu")
        log_path = Path(str(item["log"]))
        if not log_path.is_absolute():
            log_path = path.parent / log_path
        if not log_path.is_file():
            raise ConfigError(f"log not found: {log_path}", file=str(path), key=key + ".log")
        estimates = replay(log_path, cfg, batch=True).estimates
        v = np.array([e.measure for e in estimates if not (int(e.quality) & skip)], dtype=float)
        by_mu.setdefault(round(float(mu), 6), []).append(v[np.isfinite(v)])
        runs.setdefault(round(float(mu), 6), []).append(log_path.name)
    return {mu: np.concatenate(v) for mu, v in by_mu.items()}, runs


def _simulated_measures(args, method: str, laws: list[str] | None, normalise: bool):
    """Measures of the --runs suite, once per contact law with --laws (pooled); with ``normalise`` each
    law's measures are divided by that law's own dry baseline first (edge.verify.lolo.dry_baseline).
    Returns (measures per law per mu, runs per mu, outcomes, number of runs, dry baselines per law)."""
    from tqdm import tqdm

    from edge.verify.lolo import dry_baseline, normalised
    from edge.verify.suite import Variant, run_suite, scenario_files

    files = scenario_files(args.runs)
    # the measures are what is being fitted: no look-up while collecting them (the config's file may be
    # another method's, which would only warn once per run), and the raw slope (no dry baseline)
    variant = Variant(
        method,
        (f"assessment.method={method}", "assessment.calibration_file=null", "assessment.dry_baseline=null"),
    )
    outcomes, per_law, runs, baselines = [], {}, {}, {}
    for law in laws or [None]:

        def progress(it, law=law):
            desc = "calibrate" + (f" {law}" if law else "")
            return tqdm(it, total=len(files), desc=desc, unit="scenario", disable=args.no_progress)

        outs = run_suite(
            args.runs,
            [variant],
            config_path=args.config,
            overrides=args.set,
            jobs=args.jobs,
            # per law as verify --lolo keeps them, so one set of logs serves both
            logs=str(Path(args.logs) / law / "calibration") if (args.logs and law) else args.logs,
            progress=progress,
            scenario_overrides={"contact": {"law": law}} if law else None,
        )
        measures, law_runs = collect_measures(outs)
        if normalise:
            baselines[law or "default"] = dry_baseline(measures)
            measures = normalised(measures, baselines[law or "default"])
        per_law[law or "default"] = measures
        for mu, names in law_runs.items():
            runs.setdefault(mu, []).extend(f"{law}/{n}" if law else n for n in names)
        outcomes += outs
    return per_law, runs, outcomes, len(files) * len(laws or [None]), baselines


def run(args: argparse.Namespace) -> int:
    from edge.assess.calibration import fit_envelope, fit_lookup
    from edge.sim.contact_laws import LAWS
    from edge.verify.lolo import pool_measures

    started = time.perf_counter()
    cfg = load_config(args.config, args.set)
    method = args.method or cfg.assessment.method
    statistic = args.statistic or ("mean" if method == "paper" else "safe")
    if (args.runs is None) == (args.labels is None):
        raise ConfigError("give exactly one of --runs (simulated suite) or --labels (recorded logs)")
    laws = [x.strip() for x in args.laws.split(",")] if args.laws else None
    if laws and (args.labels or any(x not in LAWS for x in laws)):
        raise ConfigError(f"--laws takes simulator laws ({', '.join(LAWS)}) with --runs", key="--laws")
    if args.labels:
        from edge.verify.suite import Variant, variant_config

        bare = variant_config(
            cfg, Variant(method, (f"assessment.method={method}", "assessment.calibration_file=null"))
        )
        measures, runs = labelled_log_measures(args.labels, bare)
        per_law = {"labelled": measures}
        source, seeds, n_runs = {"labels": _rel(args.labels)}, None, sum(len(v) for v in runs.values())
    else:
        normalise = method == "creep_slope" and cfg.assessment.dry_baseline is not None
        per_law, runs, outcomes, n_runs, baselines = _simulated_measures(args, method, laws, normalise)
        measures = pool_measures(per_law, list(per_law))
        source = {"suite": _rel(args.runs), **({"laws": laws} if laws else {})}
        if normalise:
            # the look-up reads measure / dry baseline; each law's runs were divided by their own
            source["dry_baselines"] = baselines
        seeds = sorted({o.seed for o in outcomes})
    prov = {
        "command": "adhesion-edge calibrate",
        **source,
        "method": method,
        "assessment": _assessment_record(cfg, method),
        "selection": "all wheelsets, estimates after the RMS warm-up (Quality.WARMUP clear)",
        "runs": {str(mu): sorted(v) for mu, v in sorted(runs.items())},
        **({"seeds": seeds} if seeds is not None else {}),
    }
    try:
        if statistic == "safe":
            # the lowest mu the calibration laws allow (one 'law' without --laws: its safe quantiles)
            lookup = fit_envelope(per_law, method=method, provenance=prov, **_safe_options(args, cfg))
        else:
            lookup = fit_lookup(measures, method=method, statistic=statistic, provenance=prov)
    except ValueError as exc:
        raise ConfigError(f"cannot fit the look-up: {exc}", file=str(args.runs or args.labels)) from exc
    lookup.save(args.out)
    for m_, mu in lookup.points:
        print(f"  mu {mu:<6g} <- measure {m_:.6g}  (n = {measures[round(mu, 6)].size})")
    print(
        f"calibrate: {n_runs} runs, method {method}, wrote {args.out} in "
        f"{time.perf_counter() - started:.1f} s"
    )
    return 0


def _safe_options(args: argparse.Namespace, cfg) -> dict:
    opts = {
        "quantile": args.quantile,
        "low_threshold": cfg.assessment.classes.low,
        "very_low_threshold": cfg.assessment.classes.very_low,
        "law_margin": getattr(args, "law_margin", 0.5),
    }
    if getattr(args, "dry_floor", None) is not None:
        opts["dry_floor"] = args.dry_floor
    opts["quantile_very_low"] = args.quantile if args.quantile_very_low is None else args.quantile_very_low
    return opts


def _assessment_record(cfg, method: str) -> dict:
    """The assessment settings the measure depends on (the look-up is only valid with them); what acts
    after the look-up (class thresholds, the dry hysteresis and its dwell, the low-excitation rule) is
    left out."""
    import dataclasses

    rec = dataclasses.asdict(cfg.assessment)
    after_lookup = ("classes", "min_creepage_rms")
    not_measure = ("calibration", "calibration_file", "speed_fallback", "min_speed", "output_rate")
    for key in (*not_measure, *after_lookup):
        rec.pop(key, None)
    rec["method"] = method
    return {k: list(v) if isinstance(v, tuple) else v for k, v in rec.items()}


def _rel(path: str) -> str:
    from edge.paths import REPO_ROOT

    p = Path(path).resolve()
    try:
        return str(p.relative_to(REPO_ROOT))
    except ValueError:
        return p.name
