"""The ``adhesion-edge`` command line.

Each subcommand is a module ``edge.commands.<name>`` exposing ``add_arguments(parser)`` and
``run(args) -> int``; modules are imported only when their command runs, so ``adhesion-edge
replay`` never imports zenoh and a missing optional piece breaks only its own command.
Only this module turns exceptions into exit codes and configures logging.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from edge.errors import EdgeError

COMMANDS = {
    "simulate": "simulate a vehicle run: CAN log + truth CSV (+ NMEA)",
    "replay": "run the estimation pipeline over a recorded CAN log",
    "run": "the live service: CAN bus -> estimates -> Zenoh",
    "demo": "simulated sensor nodes on a virtual bus -> the service -> a Zenoh watcher",
    "watch": "control-centre subscriber: live table, history, SQLite, CSV/GeoJSON/PNG export",
    "serve": "control centre: fleet ingest, track sites, live web map and RHTT site list, /metrics",
    "calibrate": "fit the adhesion look-up from simulated runs at known adhesion",
    "verify": "run a scenario suite through the pipeline and write the verification report",
    "config": "show the effective config (marking the user's values) or check a config file",
}


def package_version() -> str:
    """The installed distribution's version (``unknown`` when run from a bare source tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("adhesion-edge")
    except PackageNotFoundError:
        return "unknown"


class _VersionAction(argparse.Action):
    """``--version``, with the version looked up only when asked (``importlib.metadata`` costs ~50 ms of
    every start otherwise)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show program's version number and exit"):  # noqa: A002 - argparse's name
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from edge import kernels

        print(f"adhesion-edge {package_version()} ({kernels.status()})")
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="adhesion-edge", description=__doc__.splitlines()[0])
    parser.add_argument("--log-level", default="INFO", help="DEBUG, INFO, WARNING or ERROR")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_text in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=f"edge.commands.{name}")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    # Two passes: find the command (ignoring -h, so a command's help lists its own options), then
    # let its module add its arguments before the real parse.
    known, _ = parser.parse_known_args([a for a in argv if a not in ("-h", "--help")])
    if not known.command:
        parser.print_help()
        return 0 if ("-h" in argv or "--help" in argv) else 2
    module = importlib.import_module(known._module)
    sub_action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    module.add_arguments(sub_action.choices[known.command])
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=getattr(logging, str(args.log_level).upper(), logging.INFO),
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(module.run(args) or 0)
    except EdgeError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
