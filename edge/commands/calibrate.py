"""``adhesion-edge calibrate``: fit the measure -> μ look-up from simulated runs at known adhesion.

Every scenario of ``--runs`` must hold one constant μ (``adhesion.base``, no steps or patches). Each is
simulated, written as a CAN log and replayed through the full pipeline (the service's own code) with
the chosen assessment method; the normalised measure of every wheelset after the RMS warm-up is
collected per μ and handed to :func:`edge.calibration.fit_lookup`. The class thresholds are μ values
(``assessment.classes``), not fitted: they stay as configured.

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
    parser.add_argument("--runs", required=True, help="folder of constant-adhesion scenario YAML files")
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
        "on the safe side of each level, edge.calibration.fit_lookup; default for creep_slope)",
    )
    parser.add_argument("--quantile", type=float, default=0.95, help="quantile of the 'safe' statistic")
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


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from edge.calibration import fit_lookup
    from edge.verify.suite import Variant, run_suite, scenario_files

    started = time.perf_counter()
    cfg = load_config(args.config, args.set)
    method = args.method or cfg.assessment.method
    statistic = args.statistic or ("mean" if method == "paper" else "safe")
    files = scenario_files(args.runs)
    # the measures are what is being fitted: no look-up while collecting them (the config's file may be
    # another method's, which would only warn once per run)
    variant = Variant(method, (f"assessment.method={method}", "assessment.calibration_file=null"))

    def progress(it):
        return tqdm(it, total=len(files), desc="calibrate", unit="scenario", disable=args.no_progress)

    outcomes = run_suite(
        args.runs,
        [variant],
        config_path=args.config,
        overrides=args.set,
        jobs=args.jobs,
        logs=args.logs,
        progress=progress,
    )
    measures, runs = collect_measures(outcomes)
    try:
        lookup = fit_lookup(
            measures,
            method=method,
            statistic=statistic,
            **(_safe_options(args, cfg) if statistic == "safe" else {}),
            provenance={
                "command": "adhesion-edge calibrate",
                "suite": _rel(args.runs),
                "method": method,
                "assessment": _assessment_record(cfg, method),
                "selection": "all wheelsets, estimates after the RMS warm-up (Quality.WARMUP clear)",
                "runs": {str(mu): sorted(v) for mu, v in sorted(runs.items())},
                "seeds": sorted({o.seed for o in outcomes}),
            },
        )
    except ValueError as exc:
        raise ConfigError(f"cannot fit the look-up: {exc}", file=str(args.runs)) from exc
    lookup.save(args.out)
    for m_, mu in lookup.points:
        print(f"  mu {mu:<6g} <- measure {m_:.6g}  (n = {measures[round(mu, 6)].size})")
    print(
        f"calibrate: {len(files)} runs, method {method}, wrote {args.out} in "
        f"{time.perf_counter() - started:.1f} s"
    )
    return 0


def _safe_options(args: argparse.Namespace, cfg) -> dict:
    opts = {"quantile": args.quantile, "low_threshold": cfg.assessment.classes.low}
    if args.quantile_very_low is not None:
        opts.update(
            quantile_very_low=args.quantile_very_low, very_low_threshold=cfg.assessment.classes.very_low
        )
    return opts


def _assessment_record(cfg, method: str) -> dict:
    """The assessment settings the measure depends on (the look-up is only valid with them); what acts
    after the look-up (class thresholds, the dry hysteresis and its dwell, the low-excitation rule) is
    left out."""
    import dataclasses

    rec = dataclasses.asdict(cfg.assessment)
    after_lookup = ("classes", "dry_hysteresis", "dry_return_dwell", "min_creepage_rms")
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
