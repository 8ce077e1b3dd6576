"""Per-output-instant assessment features of kept logs, for designing the μ rule offline.

Replaying a log through the pipeline takes seconds; scoring a candidate μ rule on arrays takes
milliseconds. :func:`dump_features` replays every kept log of a leave-one-law-out folder
(``<logs>/<law>/<role>/<stem>.log`` with its ``.truth.csv``) once, with no look-up and the absolute
measure, and writes one ``.npz`` with, per wheelset and output instant (``assessment.output_rate``):
the law, role (calibration / heldout), run, true μ, speed, quality bits, the windowed moments the
measure is computed from (slow and fast window, pooled as ``assessment.combine`` pools them) and the
windowed creepage RMS. Everything the assessment computes is a function of these columns.

    python -m edge.verify.features /tmp/lolo/logs /tmp/features.npz
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from edge.config import EdgeConfig, load_config
from edge.verify.suite import read_truth_csv

BARE = ("assessment.calibration_file=null", "assessment.dry_baseline=null", "assessment.calibration=[]")


def run_features(log_path: Path, cfg: EdgeConfig) -> dict[str, np.ndarray]:
    """Replay one log; per wheelset and output instant: t, wheelset, quality, speed, moments, xi_rms."""
    from edge.pipeline import make_estimator, replay

    est = make_estimator(cfg, keep_series=False)
    rows: dict[int, list[dict[str, np.ndarray]]] = {ws: [] for ws in est.pairs}
    orig_measure = est.classifier.measure
    seen: dict[str, np.ndarray] = {}

    def measure(mm):
        seen["mm"] = mm
        return orig_measure(mm)

    est.classifier.measure = measure
    orig_assess = est._assess

    def assess(ws, parts, pooled, t, n):
        r = orig_assess(ws, parts, pooled, t, n)
        rows[ws].append(
            {
                "t": np.asarray(t, dtype=float),
                "mm": np.array(seen["mm"], dtype=float),
                "xi_rms": np.asarray(r["creepage_rms"], dtype=float),
                "quality": np.asarray(r["quality"], dtype=np.int64),
                "speed": np.asarray(r["speed"], dtype=float),
                "f_own": np.asarray(parts[ws]["lateral_force_band"], dtype=float),
            }
        )
        return r

    est._assess = assess
    replay(log_path, cfg, batch=True, estimator=est)
    out: dict[str, list[np.ndarray]] = {}
    stride = est.stride
    for ws, chunks in rows.items():
        if not chunks:
            continue
        cat = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
        k_abs = np.rint(cat["t"] / est.dt).astype(np.int64)
        idx = np.flatnonzero(k_abs % stride == 0)
        # own band-limited force: windowed RMS and 95/99 % quantiles of |F| over the slow window
        w = max(1, int(round(cfg.assessment.window * est.fs)))
        f = np.abs(cat["f_own"])
        q95 = np.array([np.quantile(f[max(0, i - w + 1) : i + 1], 0.95) for i in idx])
        q99 = np.array([np.quantile(f[max(0, i - w + 1) : i + 1], 0.99) for i in idx])
        for k, v in (
            ("t", cat["t"][idx]),
            ("wheelset", np.full(idx.size, ws)),
            ("quality", cat["quality"][idx]),
            ("speed", cat["speed"][idx]),
            ("mm", cat["mm"][idx]),
            ("xi_rms", cat["xi_rms"][idx]),
            ("f_own_q95", q95),
            ("f_own_q99", q99),
        ):
            out.setdefault(k, []).append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


def dump_features(logs: str | Path, out: str | Path, overrides: Sequence[str] = ()) -> int:
    """Replay every kept log under ``logs`` (``<law>/<role>/*.log``) and write the features to ``out``."""
    cfg = load_config(None, [*BARE, *overrides])
    logs = Path(logs)
    cols: dict[str, list[np.ndarray]] = {}
    files = sorted(logs.glob("*/*/*.log"))
    for i, log_path in enumerate(files):
        truth_path = log_path.with_suffix(".truth.csv")
        if not truth_path.is_file():
            continue
        law, role = log_path.parent.parent.name, log_path.parent.name
        f = run_features(log_path, cfg)
        truth = read_truth_csv(truth_path)
        mu = np.full(f["t"].shape, np.nan)
        for ws, m in truth.mu.items():
            sel = f["wheelset"] == ws
            k = np.clip(np.searchsorted(truth.t, f["t"][sel], side="right") - 1, 0, truth.t.size - 1)
            mu[sel] = m[k]
        n = f["t"].size
        f.update(
            mu_true=mu,
            law=np.full(n, law),
            role=np.full(n, role),
            run=np.full(n, log_path.stem),
        )
        for k, v in f.items():
            cols.setdefault(k, []).append(v)
        print(f"[{i + 1}/{len(files)}] {law}/{role}/{log_path.stem}: {n} rows", file=sys.stderr)
    np.savez_compressed(out, **{k: np.concatenate(v) for k, v in cols.items()})
    return len(files)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", help="folder of kept logs: <law>/<role>/<stem>.log + .truth.csv")
    ap.add_argument("out", help="output .npz")
    ap.add_argument("--set", action="append", default=[], help="config override key.path=value")
    args = ap.parse_args(argv)
    dump_features(args.logs, args.out, args.set)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
