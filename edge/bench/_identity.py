"""Estimates of one code tree against reference CSVs written by another (the before/after identity check).

    # once, with the tree to compare against (e.g. main before the performance work):
    python edge/bench/_identity.py write --tree /work/main --logs DIR/logs --out DIR/ref
    # then with this tree:
    python edge/bench/_identity.py check --logs DIR/logs --ref DIR/ref

``write`` simulates every scenario of the held-out suite once (kept as ``<stem>.log`` in ``--logs``,
reused when present) and replays each log through ``edge.pipeline.replay`` of ``--tree`` in batch mode,
and the short ones (``--per-frame-max`` s) also frame by frame (the per-frame reference), writing every
estimate field with ``repr`` floats. ``check`` replays the same logs with this tree (the short ones also
through the live chunked path, ``Pipeline.feed_batch`` in batches of 8-64 frames, against the
per-frame reference) and compares field by field:
integers and classes exactly, floats to ``--rtol`` relative (default 1e-12) of the larger magnitude of
the two, that magnitude floored at 1e-3 of the column's largest magnitude in that file (a value that
passes through zero has no meaningful relative error). It prints the worst deviation per column
and exits 1 on any mismatch.

Run as a script (not ``-m``) so that ``--tree`` can put another checkout first on the import path.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path


def _tree_first() -> None:
    """``--tree DIR``: import ``edge`` from DIR (ahead of an editable install's finder) -- before the
    first ``edge`` import below, or this tree's package would be the one used."""
    argv = sys.argv[1:]
    tree = next((argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--tree"), None)
    tree = tree or next((a.split("=", 1)[1] for a in argv if a.startswith("--tree=")), None)
    if tree:
        sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__name__.lower()
                            and "editable" not in getattr(f, "__name__", "").lower()]
        sys.path.insert(0, str(Path(tree).resolve()))


if __name__ == "__main__":
    _tree_first()

from edge.commands.replay import COLUMNS  # noqa: E402 - after the import path is set

FIELDS = tuple(c for c in COLUMNS if c != "quality_flags")  # the flag names follow from quality
EXACT = ("wheelset", "adhesion_class", "quality")


def _use_tree(tree: str | None) -> Path:
    """The root of the tree whose ``edge`` is imported (``--tree``: set up by :func:`_tree_first`)."""
    import edge

    root = Path(edge.__file__).resolve().parent.parent
    if tree and root != Path(tree).resolve():
        raise SystemExit(f"--tree {tree}: edge was imported from {root} instead")
    return root


def _rows(estimates) -> list[list[str]]:
    out = []
    for e in estimates:
        row = []
        for f in FIELDS:
            v = getattr(e, f)
            if f == "adhesion_class":
                v = getattr(v, "value", v)
            elif f in ("wheelset", "quality"):
                v = int(v)
            row.append(repr(float(v)) if isinstance(v, float) else str(v))
        out.append(row)
    return out


def _replays(root: Path, logs: Path, per_frame_max: float, live_batches: bool = False):
    """(name, mode, estimates) for every held-out scenario; simulates missing logs."""
    from edge.config import load_config
    from edge.pipeline import replay

    cfg = load_config(None)
    logs.mkdir(parents=True, exist_ok=True)
    suite = sorted((root / "config" / "suites" / "heldout").glob("*.yaml"))
    for path in suite:
        log_path = logs / f"{path.stem}.log"
        from edge.sim.scenario import load_scenario

        scenario = load_scenario(path)
        if not log_path.is_file():
            from edge.sim.run import simulate, write_log

            result = simulate(scenario, cfg, frames=True)
            write_log(result.frames, log_path)
            del result
        yield path.stem, "batch", replay(log_path, cfg, batch=True).estimates
        if float(scenario.duration) <= per_frame_max:
            yield path.stem, "per-frame", replay(log_path, cfg, batch=False).estimates
            if live_batches:
                yield path.stem, "live-batches", _live_batches(log_path, cfg)


def _live_batches(log_path: Path, cfg, seed: int = 16) -> list:
    """The live chunked path (``Pipeline.feed_batch``, vectorised calls per block) over the log in
    small uneven batches, as a reader thread hands them over (8-64 frames); compared with the
    per-frame reference."""
    import numpy as np

    from edge.decode.batch import LogChunks
    from edge.pipeline import Pipeline

    rng = np.random.default_rng(seed)
    pipe = Pipeline(cfg)
    pipe.vector_min_frames = 0  # always the vectorised calls (on this bus it would go frame by frame)
    out: list = []
    for fa in LogChunks(log_path):
        i = 0
        while i < len(fa):
            j = min(len(fa), i + int(rng.integers(8, 65)))
            out.extend(pipe.feed_batch(fa.slice(i, j)))
            i = j
    out.extend(pipe.finish())
    return out


def write(args: argparse.Namespace) -> int:
    root = _use_tree(args.tree)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, mode, est in _replays(root, Path(args.logs), args.per_frame_max):
        with open(out / f"{name}.{mode}.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(FIELDS)
            w.writerows(_rows(est))
        print(f"{name} {mode}: {len(est)} estimates", flush=True)
    return 0


def _compare(ref: list[list[str]], new: list[list[str]], worst: dict[str, float]) -> list[str]:
    if len(ref) != len(new):
        return [f"{len(new)} estimates, reference {len(ref)}"]
    errors = []
    for j, f in enumerate(FIELDS):
        if f in EXACT:
            bad = sum(a[j] != b[j] for a, b in zip(ref, new, strict=True))
            if bad:
                errors.append(f"{f}: {bad} differ")
            continue
        a = [float(r[j]) for r in ref]
        b = [float(r[j]) for r in new]
        scale = max((abs(x) for x in a if math.isfinite(x)), default=0.0)
        for x, y in zip(a, b, strict=True):
            if math.isnan(x) or math.isnan(y):
                if math.isnan(x) != math.isnan(y):
                    errors.append(f"{f}: NaN in one only")
                    break
                continue
            rel = abs(x - y) / max(abs(x), abs(y), scale * 1e-3, 1e-300)
            worst[f] = max(worst.get(f, 0.0), rel)
    return errors


def check(args: argparse.Namespace) -> int:
    root = _use_tree(args.tree)
    ref_dir = Path(args.ref)
    worst: dict[str, float] = {}
    failed = 0
    n = 0
    for name, mode, est in _replays(root, Path(args.logs), args.per_frame_max, live_batches=True):
        ref_path = ref_dir / f"{name}.{'per-frame' if mode == 'live-batches' else mode}.csv"
        with open(ref_path, encoding="utf-8") as fh:
            ref = list(csv.reader(fh))[1:]
        mine: dict[str, float] = {}
        errors = _compare(ref, _rows(est), mine)
        for f, v in mine.items():
            worst[f] = max(worst.get(f, 0.0), v)
        over = {f: v for f, v in mine.items() if v > args.rtol}
        if over:
            errors.append(", ".join(f"{f} {v:.3g}" for f, v in over.items()))
        n += 1
        if errors:
            failed += 1
            print(f"MISMATCH {name} {mode}: {'; '.join(errors)}", flush=True)
    bad_cols = {f: v for f, v in worst.items() if v > args.rtol}
    print(f"{n} replays compared with {ref_dir}; worst relative deviation per column:")
    for f in FIELDS:
        if f in worst:
            print(f"  {f:18s} {worst[f]:.3g}" + ("  > rtol" if f in bad_cols else ""))
    ok = not failed and not bad_cols
    print(f"IDENTICAL to rtol {args.rtol:g}" if ok else "DIFFERENT")
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    for name in ("write", "check"):
        s = sub.add_parser(name)
        s.add_argument("--tree", default=None, help="checkout whose edge package to import")
        s.add_argument("--logs", required=True, help="folder of the simulated held-out logs")
        s.add_argument(
            "--per-frame-max", type=float, default=35.0, help="also per-frame up to this duration, s"
        )
        if name == "write":
            s.add_argument("--out", required=True)
        else:
            s.add_argument("--ref", required=True)
            s.add_argument("--rtol", type=float, default=1e-12)
    args = p.parse_args(argv)
    return write(args) if args.cmd == "write" else check(args)


if __name__ == "__main__":
    raise SystemExit(main())
