"""``adhesion-edge config show [--config F] [--set K=V]`` and ``adhesion-edge config check F``.

``show`` prints the effective configuration as YAML: the embedded ``config/default.yaml`` overlaid
by the user's file and the ``--set`` options; every value that did not come from the embedded
default ends in ``# from FILE`` (or ``# from --set``). The output is itself a valid config file.

``check`` validates a file the way ``run`` would at start-up, without opening a bus or a Zenoh
session: the keys, types and ranges, the DBC files against the node map, and the calibration file.
It prints one line and exits 0 when the file is valid; otherwise the error (file and key path) and 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
from typing import Any

import yaml

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    show = sub.add_parser("show", help="print the effective config, marking the values from the user")
    show.add_argument("--config", default=None, help="user config YAML over the embedded default")
    show.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a key")
    check = sub.add_parser("check", help="validate a config file without starting anything")
    check.add_argument("file", metavar="FILE", help="config YAML to check (over the embedded default)")
    check.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a key")


def run(args: argparse.Namespace) -> int:
    from edge.config import load_layers

    if args.action == "show":
        loaded = load_layers(args.config, args.set)
        print(render(loaded), end="")
        return 0
    loaded = load_layers(args.file, args.set)
    print(check_summary(loaded))
    return 0


# --------------------------------------------------------------------------------------------
# show


def effective_tree(cfg: Any) -> dict:
    """The validated config as plain YAML data, in the schema's key order (nodes by name; file paths
    resolved)."""

    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, (list, tuple)):
            return [plain(v) for v in value]
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    from edge.config import ASSESSMENT_METHODS, method_keys, path_fields

    tree = plain(cfg)
    tree.pop("source_file", None)
    for section, key in path_fields():  # written resolved, so the output works from any folder
        v = tree[section][key]
        if isinstance(v, list):
            tree[section][key] = [os.path.abspath(cfg.resolve(x)) for x in v]
        elif isinstance(v, str) and not v.startswith("/dev/"):
            tree[section][key] = os.path.abspath(cfg.resolve(v))
    tree["nodes"] = {n.pop("name"): n for n in tree["nodes"]}
    a = tree["assessment"]
    for method in ASSESSMENT_METHODS:  # method-specific keys under their method, as in the YAML
        a[method] = {k: a.pop(k) for k, m in method_keys().items() if m == method}
    return tree


def _flat_key(path: str) -> str:
    """The key a nested method key is recorded under (``assessment.creep_slope.x`` -> ``assessment.x``)."""
    from edge.config import ASSESSMENT_METHODS

    for method in ASSESSMENT_METHODS:
        head = f"assessment.{method}."
        if path.startswith(head):
            return "assessment." + path[len(head):]
    return path


def _flow(value: Any) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9, sort_keys=False).strip()
    return text[:-4].rstrip() if text.endswith("\n...") else text


def render(loaded: Any) -> str:
    """YAML of the effective config; a value set by the user's file or ``--set`` ends in a comment
    naming where it came from."""
    lines = [
        "# effective adhesion-edge config: the embedded default"
        + (f", overlaid by {loaded.user_file}" if loaded.user_file else "")
        + ("" if not loaded.origins.by_key else "; '# from ...' marks the values not from the default"),
    ]

    from edge.config import load_config

    default = effective_tree(load_config()) if loaded.origins.by_key else {}

    def emit(tree: dict, base: Any, prefix: str, indent: int) -> None:
        pad = " " * indent
        for k, v in tree.items():
            path = f"{prefix}.{k}" if prefix else str(k)
            dv = base.get(k) if isinstance(base, dict) else None
            if isinstance(v, dict) and v:
                lines.append(f"{pad}{k}:")
                emit(v, dv, path, indent + 2)
                continue
            src = loaded.origins.user_source(_flat_key(path))
            mark = ""
            if src:
                mark = f"  # from {src}" + (", same as the default" if v == dv else "")
            lines.append(f"{pad}{k}: {_flow(v)}{mark}")

    emit(effective_tree(loaded.config), default, "", 0)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# check


def check_summary(loaded: Any) -> str:
    """Validate what start-up validates beyond the schema, and say what the file sets."""
    from edge.assess.calibration import load_lookup
    from edge.decode.frame import build_specs, load_databases

    cfg = loaded.config
    dbs = load_databases(cfg)
    specs = build_specs(cfg, dbs)
    lookup = load_lookup(cfg)
    n_user = sum(1 for s in loaded.origins.by_key.values() if s == loaded.user_file)
    n_set = sum(1 for s in loaded.origins.by_key.values() if s != loaded.user_file)
    wheelsets = len({n.index for n in cfg.nodes if n.role == "wheelset"})  # two boxes may share one
    calib = (
        f"{lookup.method} look-up of {len(lookup.points)} points" if lookup is not None else "uncalibrated"
    )
    sets = f" and {n_set} by --set" if n_set else ""
    return (
        f"{loaded.user_file}: valid; {n_user} keys set by the file{sets} over the embedded default; "
        f"{len(cfg.nodes)} nodes ({wheelsets} wheelsets); {len(specs)} frame ids from {len(dbs)} DBC "
        f"file(s); assessment {cfg.assessment.method}, {calib}"
    )
