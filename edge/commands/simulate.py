"""``adhesion-edge simulate``: run a scenario and write the CAN log, the truth CSV and optionally NMEA.

    adhesion-edge simulate --scenario config/scenarios/leaf-patches.yaml --out run.log --truth truth.csv \
        [--nmea gps.nmea] [--config CFG] [--seed N] [--set adhesion.base=0.1]

``--scenario`` also takes a bare name from ``config/scenarios/`` (``--scenario demo``). The log format
follows the ``--out`` suffix (.log candump, .asc, .blf); without ``--out`` the scenario's
``output.format`` names ``<scenario>.<format>`` in the working directory.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from edge.config import deep_merge, load_config, parse_set_option

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help="scenario YAML (or a name in config/scenarios/)")
    parser.add_argument("--out", help="CAN log to write: .log (candump -L), .asc or .blf")
    parser.add_argument("--truth", help="truth CSV to write (columns: see edge.sim.run)")
    parser.add_argument("--nmea", help="NMEA (GGA+RMC) file to write, e.g. for gpsfake")
    parser.add_argument("--config", help="service config (default: the scenario's, else the embedded one)")
    parser.add_argument("--seed", type=int, help="override the scenario's seed")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key (repeatable), e.g. --set adhesion.base=0.072",
    )


def run(args: argparse.Namespace) -> int:
    from edge.sim.run import simulate, write_log, write_nmea, write_truth_csv
    from edge.sim.scenario import load_scenario

    overrides: dict = {}
    for text in args.overrides:
        overrides = deep_merge(overrides, parse_set_option(text))
    if args.seed is not None:
        overrides["seed"] = args.seed
    scenario = load_scenario(args.scenario, overrides or None)
    cfg = load_config(args.config) if args.config else None

    t0 = time.perf_counter()
    result = simulate(scenario, cfg, frames=True)
    elapsed = time.perf_counter() - t0
    out = Path(args.out) if args.out else Path(f"{scenario.name}.{scenario.output.format}")
    n_frames = write_log(result.frames or [], out)
    print(f"{out}: {n_frames} frames, {scenario.duration:g} s simulated in {time.perf_counter() - t0:.2f} s")
    if args.truth:
        rows = write_truth_csv(result, args.truth)
        print(f"{args.truth}: {rows} truth rows")
    if args.nmea:
        n = write_nmea(result.gnss, args.nmea, altitude=scenario.route.altitude)
        print(f"{args.nmea}: {n} NMEA sentences")
    log.info("stage timings (s): %s", {k: round(v, 3) for k, v in result.timings.items()})
    log.debug("simulation alone took %.2f s", elapsed)
    return 0
