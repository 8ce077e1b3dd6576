"""``adhesion-edge verify``: run a scenario suite through the full pipeline and write the report.

Each scenario is simulated, written as a CAN log and replayed through :func:`edge.pipeline.replay`
(the live service's code) once per variant. Writes ``metrics.json`` (deterministic), ``report.md``
and the figures (PNG) into ``--report``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from edge.config import load_config

DEFAULT_VARIANTS = ("paper", "creep_slope")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", required=True, help="folder of scenario YAML files")
    parser.add_argument("--report", required=True, help="output folder (metrics.json, report.md, PNGs)")
    parser.add_argument("--config", default=None, help="service config (default: the embedded one)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key for every variant (repeatable)",
    )
    parser.add_argument(
        "--method",
        action="append",
        default=None,
        choices=["paper", "creep_slope"],
        help="assessment method to score (repeatable; default: paper and creep_slope)",
    )
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="LABEL:KEY=VAL[,KEY=VAL]",
        help="an extra assessment variant, e.g. 'w3:assessment.method=creep_slope,"
        "assessment.window=3' (repeatable)",
    )
    parser.add_argument(
        "--calibration",
        action="append",
        default=[],
        metavar="METHOD=PATH",
        help="look-up file for a method (repeatable); default: the config's "
        "calibration_file, and calibration-paper.yaml beside the config for 'paper'",
    )
    parser.add_argument("--jobs", type=int, default=1, help="scenarios simulated in parallel (processes)")
    parser.add_argument(
        "--logs",
        default=None,
        metavar="DIR",
        help="keep each run's CAN log and truth CSV here; replay them instead of simulating "
        "when both exist (<scenario stem>.log / .truth.csv)",
    )
    parser.add_argument(
        "--lolo",
        default=None,
        metavar="CALIBRATION_SUITE",
        help="leave-one-law-out check instead of a plain report: calibrate on this suite under every "
        "contact law, score --suite on each law with the in-law, left-out and ensemble look-ups (and the "
        "config's own, 'shipped'); writes lolo.json, lolo.md and the look-ups into --report",
    )
    parser.add_argument(
        "--laws",
        default=None,
        metavar="LAW[,LAW]",
        help="contact laws of the --lolo check (default: every law of edge.sim.contact_laws)",
    )
    parser.add_argument(
        "--dry-floor",
        type=float,
        default=None,
        help="--lolo with a dry baseline: fit the look-ups with this dry floor "
        "(edge.assess.calibration.fit_envelope)",
    )
    parser.add_argument(
        "--law-margin",
        type=float,
        default=0.5,
        help="--lolo: how far beyond the calibration laws' spread (a fraction of it, in log) a wet level's "
        "point is placed (edge.assess.calibration.fit_envelope; default 0.5)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    # the command to print under 'Reproduce' when verify is driven by another tool (edge.verify.study)
    parser.add_argument("--command-line", default=None, help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from edge.verify import figures, report
    from edge.verify.suite import Variant, run_suite, scenario_files

    started = time.perf_counter()
    if args.lolo:
        return run_lolo(args, started)
    cfg = load_config(args.config, args.set)
    calib = method_calibrations(cfg, args.calibration)
    variants = []
    for method in args.method or DEFAULT_VARIANTS:
        extra = (f"assessment.calibration_file={calib[method]}",) if method in calib else ()
        variants.append(Variant(method, (f"assessment.method={method}", *extra)))
    variants += [Variant.parse(v) for v in args.variant]
    labels = [v.label for v in variants]
    if len(set(labels)) != len(labels):
        from edge.errors import ConfigError

        raise ConfigError(f"variant labels must be unique, got {labels}", key="--variant")
    n = len(scenario_files(args.suite))
    out_dir = Path(args.report)
    out_dir.mkdir(parents=True, exist_ok=True)

    def progress(it):
        return tqdm(it, total=n, desc="verify", unit="scenario", disable=args.no_progress)

    outcomes = run_suite(
        args.suite,
        variants,
        config_path=args.config,
        overrides=args.set,
        jobs=args.jobs,
        progress=progress,
        logs=args.logs,
    )
    doc = report.build_metrics(
        outcomes,
        cfg,
        suite=_suite_label(args.suite),
        variants=labels,
        overrides={v.label: [_repo_relative_text(o) for o in v.overrides] for v in variants},
    )
    report.write_metrics(doc, out_dir / "metrics.json")
    figs = [] if args.no_figures else figures.draw_all(outcomes, out_dir, labels)
    elapsed = time.perf_counter() - started
    import shlex
    import sys

    argv = sys.argv[1:]  # the command line as typed (None when called from a test)
    command = (
        "adhesion-edge " + " ".join(shlex.quote(_repo_relative_text(a)) for a in argv)
        if "verify" in argv
        else None
    )
    report.write_report(doc, out_dir / "report.md", figs, runtime_s=elapsed, command=command)
    # Wall-clock figures stay out of metrics.json (which must be identical run to run).
    (out_dir / "timing.json").write_text(
        json.dumps({"seconds": round(elapsed, 1), "jobs": args.jobs, "scenarios": n, "variants": labels})
        + "\n"
    )
    for label in labels:
        bc = doc["variants"][label]["table1"]["by_class"]
        print(
            f"{label:>14}: in region dry {_pct(bc['dry']['time_in_region'])}, low "
            f"{_pct(bc['low']['time_in_region'])}, very low {_pct(bc['very_low']['time_in_region'])}"
        )
    print(f"verify: {n} scenarios x {len(labels)} variants in {elapsed:.1f} s -> {out_dir}")
    return 0


def run_lolo(args: argparse.Namespace, started: float) -> int:
    """``verify --lolo``: the leave-one-law-out check (edge.verify.lolo)."""
    from tqdm import tqdm

    from edge.sim.contact_laws import LAWS
    from edge.verify.lolo import format_table
    from edge.verify.lolo import run_lolo as lolo
    from edge.verify.suite import scenario_files

    laws = tuple(x.strip() for x in args.laws.split(",")) if args.laws else LAWS
    unknown = [x for x in laws if x not in LAWS]
    if unknown:
        from edge.errors import ConfigError

        raise ConfigError(f"unknown contact law(s) {unknown} (one of {', '.join(LAWS)})", key="--laws")
    cfg = load_config(args.config, args.set)
    shipped = cfg.resolve(cfg.assessment.calibration_file) if cfg.assessment.calibration_file else None
    out_dir = Path(args.report)

    def progress(label, it):
        suite = args.lolo if label.startswith("calibrate") else args.suite
        n = len(scenario_files(suite))
        return tqdm(it, total=n, desc=label, unit="scenario", disable=args.no_progress)

    result = lolo(
        args.lolo,
        args.suite,
        out_dir,
        laws=laws,
        config_path=args.config,
        overrides=args.set,
        shipped=shipped if shipped is not None and Path(shipped).is_file() else None,
        logs=args.logs,
        jobs=args.jobs,
        progress=progress,
        dry_floor=args.dry_floor,
        law_margin=args.law_margin,
    )
    elapsed = time.perf_counter() - started
    (out_dir / "lolo.json").write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    table = format_table(result)
    (out_dir / "lolo.md").write_text(
        f"# Leave-one-law-out check\n\ncalibration suite `{_repo_relative_text(args.lolo)}`, held-out suite "
        f"`{_repo_relative_text(args.suite)}`, laws {', '.join(laws)}, method {result['method']}\n\n" + table
    )
    print(table)
    print(f"verify --lolo: {len(laws)} laws in {elapsed:.1f} s -> {out_dir}")
    return 0


def method_calibrations(cfg, specs: list[str]) -> dict[str, str]:
    """Look-up file per method: ``--calibration METHOD=PATH`` wins; a look-up is fitted for one method,
    so the paper baseline needs its own (``calibration-paper.yaml`` beside the config by default)."""
    from edge.errors import ConfigError

    out: dict[str, str] = {}
    paper = cfg.resolve("calibration-paper.yaml")
    if paper.is_file():
        out["paper"] = str(paper.resolve())  # absolute: a relative --config would resolve it twice
    for spec in specs:
        if "=" not in spec:
            raise ConfigError(f"expected METHOD=PATH, got {spec!r}", key="--calibration")
        method, path = spec.split("=", 1)
        if not Path(path).is_file():
            raise ConfigError("calibration file not found", file=path, key="--calibration")
        out[method.strip()] = str(Path(path).resolve())
    return out


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def _repo_relative_text(text: str) -> str:
    """An override with any absolute path inside the repo written relative to it (portable record)."""
    from edge.paths import REPO_ROOT

    return text.replace(str(REPO_ROOT) + "/", "")


def _suite_label(path: str) -> str:
    """The suite as a repo-relative path when it is inside the repo (keeps metrics.json portable)."""
    from edge.paths import REPO_ROOT

    p = Path(path).resolve()
    try:
        return str(p.relative_to(REPO_ROOT))
    except ValueError:
        return p.name
