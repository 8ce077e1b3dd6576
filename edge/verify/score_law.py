"""Score a fitted look-up on a contact law it was not fitted on (``edge.verify.lolo.score_law``).

    python -m edge.verify.score_law --law polach1999 --lookup config/calibration.yaml \\
        --calibration config/suites/lolo-calibration --suite config/suites/lolo-heldout \\
        --report /tmp/score --logs /tmp/logs [--set KEY=VALUE ...] [--jobs N]

Nothing is fitted: the law's dry baseline comes from its dry calibration runs (as ``verify --lolo``
takes every law's), then the held-out suite is scored with the given look-up. Writes ``score.json``
and ``score.md`` (the LOLO table and one row per constant run) into ``--report``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from edge.sim.contact_laws import ALL_LAWS
from edge.verify.lolo import format_runs, format_table, score_law


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m edge.verify.score_law", description=__doc__.splitlines()[0])
    ap.add_argument("--law", required=True, choices=ALL_LAWS, help="contact law the held-out runs use")
    ap.add_argument("--lookup", required=True, help="calibration file (look-up) to score")
    ap.add_argument(
        "--calibration", required=True, help="suite whose dry constant runs give the dry baseline"
    )
    ap.add_argument("--suite", required=True, help="held-out suite")
    ap.add_argument("--report", required=True, help="output folder")
    ap.add_argument("--logs", default=None, help="kept logs, <logs>/<law>/{calibration,heldout}")
    ap.add_argument("--config", default=None)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    started = time.perf_counter()
    result = score_law(
        args.law,
        args.calibration,
        args.suite,
        args.lookup,
        config_path=args.config,
        overrides=args.set,
        logs=args.logs,
        jobs=args.jobs,
    )
    out = Path(args.report)
    out.mkdir(parents=True, exist_ok=True)
    (out / "score.json").write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    text = format_table(result) + "\n" + format_runs(result)
    (out / "score.md").write_text(
        f"# {args.lookup} on law {args.law}\n\nheld-out suite `{args.suite}`, dry baseline "
        f"{result['dry_baselines'][args.law]:.4e}\n\n" + text
    )
    print(text)
    print(f"score_law: {args.law} in {time.perf_counter() - started:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
