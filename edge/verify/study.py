"""The committed verification study: calibrate every assessment variant, then verify them side by side.

``python -m edge.verify.study --report docs/report [--jobs 2] [--logs DIR] [--skip-calibration]``

1. For each variant below, ``adhesion-edge calibrate`` on ``config/suites/calibration`` (only that suite)
   with the variant's overrides, writing ``<report>/calibration/<label>.yaml``. A look-up is only valid
   for the measure it was fitted on, so every variant gets its own; the two methods' shipped look-ups
   (``config/calibration.yaml``, ``config/calibration-paper.yaml``) are fitted the same way.
2. ``adhesion-edge verify`` on ``config/suites/heldout`` with every variant, each using its own look-up.

Each suite is simulated once and its logs shared by every variant (``--logs DIR`` keeps them for the next
study; otherwise a temporary folder): the variants change only the replay (conditioning and assessment),
never what the simulator writes.

The 'paper' variant is the paper's method exactly (5 s boxcar RMS of M_FF over 5 s RMS of wheelset yaw
acceleration, own wheelset, look-up through the per-level means); the others are edge.assess.adhesion's
``creep_slope`` assessment with one setting changed from the service default, so each row measures
one design choice against the paper on the same logs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from edge.paths import CONFIG_DIR

# label -> (method, overrides beyond the method). The default creep_slope settings are config/default.yaml's.
VARIANTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "paper": ("paper", ()),
    "creep_slope": ("creep_slope", ()),
    "cs-own-wheelset": ("creep_slope", ("assessment.combine=own",)),
    "cs-bogie-trailing": ("creep_slope", ("assessment.combine=trailing",)),
    "cs-boxcar-5s": ("creep_slope", ("assessment.window_kind=boxcar", "assessment.window=5.0")),
    "cs-band-1-10hz": ("creep_slope", ("assessment.band_hz=[1.0, 10.0]",)),
    "cs-no-fast-window": ("creep_slope", ("assessment.fast_window=null",)),
    "cs-yaw-from-accel": ("creep_slope", ("conditioning.yaw_from_accel_hz=0.1",)),
    "cs-saturation-0.5": ("creep_slope", ("assessment.saturation_weight=0.5",)),
    "cs-no-excitation-guard": ("creep_slope", ("assessment.min_creepage_rms=null",)),
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m edge.verify.study", description=__doc__.splitlines()[0])
    p.add_argument("--report", default="docs/report")
    p.add_argument("--jobs", default="2")
    p.add_argument("--logs", default=None, help="cache folder for logs + truth (calibration and held-out)")
    p.add_argument("--skip-calibration", action="store_true", help="reuse <report>/calibration/*.yaml")
    p.add_argument("--only", action="append", default=None, help="variant labels to run (repeatable)")
    args = p.parse_args(argv)
    if args.logs is None:
        with tempfile.TemporaryDirectory(prefix="adhesion-study-") as tmp:
            return _study(args, argv, Path(tmp))
    return _study(args, argv, Path(args.logs))


def _study(args: argparse.Namespace, argv: list[str] | None, logs: Path) -> int:
    from edge.cli import main as cli

    report = Path(args.report)
    cal_dir = report / "calibration"
    cal_dir.mkdir(parents=True, exist_ok=True)
    labels = ["paper", *[x for x in args.only if x != "paper"]] if args.only else list(VARIANTS)
    common = ["--jobs", str(args.jobs), "--no-progress"]
    for label in labels:
        method, extra = VARIANTS[label]
        if args.skip_calibration and (cal_dir / f"{label}.yaml").is_file():
            continue
        argv_c = [
            "calibrate",
            "--runs",
            str(CONFIG_DIR / "suites" / "calibration"),
            "--method",
            method,
            "--out",
            str(cal_dir / f"{label}.yaml"),
            *common,
        ]
        argv_c += [x for o in extra for x in ("--set", o)]
        argv_c += ["--logs", str(logs / "calibration")]
        print("study:", " ".join(argv_c), flush=True)
        if cli(argv_c) != 0:
            return 1
    argv_v = ["verify", "--suite", str(CONFIG_DIR / "suites" / "heldout"), "--report", str(report), *common]
    argv_v += ["--method", "paper"]  # the baseline is always scored
    for label in labels:
        method, extra = VARIANTS[label]
        if label == "paper":
            argv_v += ["--calibration", f"paper={(cal_dir / 'paper.yaml').resolve()}"]
            continue
        over = [
            f"assessment.method={method}",
            *extra,
            f"assessment.calibration_file={(cal_dir / f'{label}.yaml').resolve()}",
        ]
        argv_v += ["--variant", f"{label}:" + ";".join(over)]
    argv_v += ["--logs", str(logs / "heldout")]
    argv_v += [
        "--command-line",
        "python -m edge.verify.study " + " ".join(argv if argv is not None else sys.argv[1:]),
    ]
    print("study:", " ".join(argv_v), flush=True)
    return cli(argv_v)


if __name__ == "__main__":
    sys.exit(main())
