"""Per-output-instant assessment features of kept logs, for designing the μ rule offline.

Replaying a log through the pipeline takes seconds; scoring a candidate μ rule on arrays takes
milliseconds. :func:`dump_features` replays every kept log of a leave-one-law-out folder
(``<logs>/<law>/<role>/<stem>.log`` with its ``.truth.csv``) once, with no look-up and the absolute
measure, and writes one ``.npz`` with, per wheelset and output instant (``assessment.output_rate``):
the law, role (calibration / heldout), run, true μ, speed, quality bits, the windowed moments the
measure is computed from (slow and fast window, pooled as ``assessment.combine`` pools them) and the
windowed creepage RMS. Everything the assessment computes is a function of these columns.

    python -m edge.verify.features /tmp/lolo/logs /tmp/features.npz
    python -m edge.verify.features --summary /tmp/features.npz      # the feature table of docs/accuracy.md
    python -m edge.verify.features --score /tmp/features.npz        # offline leave-one-law-out (worst law)
    python -m edge.verify.features --nested /tmp/features.npz       # law_margin chosen without the law scored

:func:`feature_table` derives from them, per law and true μ on the calibration runs, the features a μ
rule could rest on: the normalised creep slope (the measure over the law's own dry baseline), the
windowed force RMS over the axle load (F_rms / W: the Coulomb bound says μ >= |F| / W for the creep
force), the 99 % quantile of |F| / W over the window, the large-creepage slope ratio k4 / k2 (below 1
when the creep curve saturates) and the creepage RMS.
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


def derived(f: dict[str, np.ndarray], cfg: EdgeConfig) -> dict[str, np.ndarray]:
    """Per row: measure (absolute), s (over the law's dry baseline), F_rms / W, q99 |F| / W, k4 / k2."""
    from edge.assess.adhesion import Classifier
    from edge.verify.lolo import DRY_MIN_MU

    mm = f["mm"]
    measure, _ = Classifier(cfg.assessment, 1.0 / cfg.align.step, None).measure(mm)
    steady = (f["quality"] & 8) == 0  # Quality.WARMUP clear
    s = np.full(measure.shape, np.nan)
    for law in np.unique(f["law"]):
        sel = (f["law"] == law) & (f["role"] == "calibration") & steady & (f["mu_true"] >= DRY_MIN_MU)
        sel &= np.isfinite(measure)
        if sel.any():
            s[f["law"] == law] = measure[f["law"] == law] / np.median(measure[sel])
    load = cfg.vehicle.axle_load
    with np.errstate(invalid="ignore", divide="ignore"):
        # the pooled moments are sums over the sources in use: their number from the creepage RMS
        n_used = mm[:, 3] / f["xi_rms"] ** 2
        out = {
            "measure": measure,
            "s": s,
            "f_rms_w": np.sqrt(mm[:, 0] / n_used) / load,
            "f_q99_w": f["f_own_q99"] / load,
            "k4_k2": (mm[:, 5] / mm[:, 6]) / (mm[:, 2] / mm[:, 3]),
            "xi_rms": f["xi_rms"],
            "steady": steady & np.isfinite(f["mu_true"]) & np.isfinite(measure),
        }
    return out


def feature_table(path: str | Path, mus: Sequence[float] = (0.56, 0.15, 0.1, 0.072, 0.038)) -> str:
    """Markdown: per law and μ (calibration runs, steady), the 5 / 50 / 95 % points of each feature."""
    f = dict(np.load(path))
    cfg = load_config(None, list(BARE))
    d = derived(f, cfg)
    cols = (
        ("s", 1.0, "{:.2f}"),
        ("f_rms_w", 1.0, "{:.3f}"),
        ("f_q99_w", 1.0, "{:.3f}"),
        ("k4_k2", 1.0, "{:.2f}"),
        ("xi_rms", 1e4, "{:.1f}"),
    )
    head = (
        "| law | μ | slope / dry slope | F_rms / W | q99 abs(F) / W | k4 / k2 | creepage RMS (1e-4) |\n"
        "|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for law in sorted(
        np.unique(f["law"]),
        key=lambda x: (
            ("polach", "kalker_she", "fastsim").index(x) if x in ("polach", "kalker_she", "fastsim") else 9
        ),
    ):
        for mu in mus:
            sel = (f["law"] == law) & (f["role"] == "calibration") & d["steady"] & (f["mu_true"] == mu)
            if sel.sum() < 10:
                continue
            cells = []
            for key, scale, fmt in cols:
                v = d[key][sel] * scale
                p = np.nanpercentile(v, [5, 50, 95])
                cells.append(f"{fmt.format(p[1])} [{fmt.format(p[0])}, {fmt.format(p[2])}]")
            rows.append(f"| {law} | {mu:g} | " + " | ".join(cells) + " |")
    return head + "\n".join(rows) + "\n"


TARGETS = {"dry": 0.90, "low": 0.90, "very_low": 0.99}  # issue 11's time-in-region targets, worst law
MU_01_DRY_MAX = 0.01  # μ 0.1 classed dry at most 1 % of the time
MARGINS = (0.0, 0.25, 0.5, 0.75, 1.0)  # the law_margin grid of the nested check


def meets_targets(r: dict[str, float]) -> bool:
    """Whether one (worst-law) row of time-in-region figures meets issue 11's targets."""
    return all(r[k] >= v for k, v in TARGETS.items()) and r["mu_0.1_classed_dry"] <= MU_01_DRY_MAX


def _law_order(present: set[str]) -> list[str]:
    """The calibration laws of a dump: the simulator's (in its order), then any others (synthetic ones in
    tests), never a scored-only law."""
    from edge.sim.contact_laws import LAWS, SCORED_ONLY_LAWS

    return [x for x in LAWS if x in present] + sorted(present - set(LAWS) - set(SCORED_ONLY_LAWS))


class _Dump:
    """A feature dump prepared for offline scoring: per-law calibration measures (normalised by each law's
    own dry baseline) and the steady rows of the constant held-out runs, as ``verify --lolo`` scores."""

    def __init__(self, path: str | Path, overrides: Sequence[str], min_creepage_rms: bool) -> None:
        f = dict(np.load(path))
        self.cfg = cfg = load_config(None, [*BARE, *overrides])
        d = derived(f, cfg)
        self.f, self.d = f, d
        self.laws = _law_order(set(f["law"].tolist()))
        cal = d["steady"] & (f["role"] == "calibration")
        self.per_law = {
            law: {
                float(mu): d["s"][cal & (f["law"] == law) & (f["mu_true"] == mu)]
                for mu in np.unique(f["mu_true"][cal & (f["law"] == law)])
            }
            for law in self.laws
        }
        const = np.char.startswith(f["run"].astype(str), "lolo-const")
        self.held = d["steady"] & (f["role"] == "heldout") & const
        self.floor_xi = cfg.assessment.min_creepage_rms if min_creepage_rms else None

    def fit(self, laws: Sequence[str], dry_floor: float | None, law_margin: float):
        from edge.verify.lolo import fit_safe

        return fit_safe(self.per_law, self.cfg, laws, dry_floor, law_margin)

    def score(self, lk, law: str) -> dict[str, float]:
        """Time in region per level and μ 0.1 classed dry of ``law``'s constant held-out runs."""
        f, d, a = self.f, self.d, self.cfg.assessment
        sel = self.held & (f["law"] == law)
        mu = lk(d["s"][sel])
        if self.floor_xi is not None:
            weak = (f["xi_rms"][sel] < self.floor_xi) & (mu < a.classes.low)
            mu = np.where(weak, min(p[1] for p in lk.points), mu)
        mu = np.where((f["quality"][sel] & 16) != 0, np.nan, mu)  # Quality.LOW_SPEED
        mt = f["mu_true"][sel]
        ok = np.isfinite(mu)
        res = {}
        for name, lv in (
            ("dry", mt >= a.classes.low),
            ("low", (mt < a.classes.low) & (mt >= a.classes.very_low)),
        ):
            bound = np.where(name == "dry", 0.8, 1.2) * mt[lv]
            res[name] = float(np.mean(ok[lv] & ((mu[lv] > bound) if name == "dry" else (mu[lv] < bound))))
        vl = mt < a.classes.very_low
        res["very_low"] = float(np.mean(ok[vl] & (mu[vl] < 1.2 * mt[vl])))
        res["mu_0.1_classed_dry"] = float(np.mean(mu[mt == 0.1] >= a.classes.low))
        return res


def _worst(rows: Sequence[dict[str, float]]) -> dict[str, float]:
    return {k: (max if k == "mu_0.1_classed_dry" else min)(r[k] for r in rows) for k in rows[0]}


def offline_lolo(
    path: str | Path,
    *,
    overrides: Sequence[str] = (),
    law_margin: float = 0.5,
    dry_floor: float | None = 0.75,
    min_creepage_rms: bool = True,
) -> dict[str, dict[str, float]]:
    """Leave-one-law-out on a feature dump, as ``verify --lolo`` scores its constant runs: per look-up
    (in_law, left_out, ensemble) the worst law's time in region (dry 0.56; low 0.1 and 0.072 pooled;
    very low 0.038) and share of μ 0.1 classed dry. Seconds instead of minutes; the step, event and
    patch figures need ``verify --lolo`` itself."""
    dump = _Dump(path, overrides, min_creepage_rms)
    laws = dump.laws
    out: dict[str, dict[str, float]] = {}
    for name in ("in_law", "left_out", "ensemble"):
        rows = []
        for law in laws:
            use = {"in_law": [law], "left_out": [x for x in laws if x != law], "ensemble": laws}[name]
            rows.append(dump.score(dump.fit(use, dry_floor, law_margin), law))
        out[name] = _worst(rows)
    return out


def nested_lolo(
    path: str | Path,
    *,
    margins: Sequence[float] = MARGINS,
    inner: str = "lolo",
    overrides: Sequence[str] = (),
    dry_floor: float | None = 0.75,
    min_creepage_rms: bool = True,
) -> dict:
    """Nested leave-one-law-out: ``law_margin`` is chosen without the law it is scored on.

    For every outer law L, with R the other calibration laws: every margin of ``margins`` is scored by an
    inner check on R alone, and the **smallest margin whose inner worst-law figures meet issue 11's
    targets** is chosen (:func:`meets_targets`); if none does, the largest of the grid (a larger margin
    only lowers the μ a wet reading gets: the safe side). L's constant held-out runs are then scored
    with the look-up fitted on R at that margin. Inner checks:

    * ``lolo`` — leave one law of R out in turn, fit on the rest of R, score the law left out. With three
      calibration laws the inner fits hold one law each, where the envelope has no spread and the margin
      does nothing: the inner figures are then the same for every margin (``inner_margin_inert``).
    * ``runs`` — fit on all of R at the margin and score the held-out runs of R's laws (new runs, known
      laws).

    Returns per outer law the chosen margin, whether the inner check met the targets, the inner
    worst-law figures per margin and the outer figures; and the outer worst law."""
    dump = _Dump(path, overrides, min_creepage_rms)
    laws = dump.laws
    if inner not in ("lolo", "runs"):
        raise ValueError(f"inner must be 'lolo' or 'runs', got {inner!r}")
    if len(laws) < (3 if inner == "lolo" else 2):
        raise ValueError(f"a nested '{inner}' check needs more laws than {laws}")
    folds: dict[str, dict] = {}
    for outer in laws:
        rest = [x for x in laws if x != outer]
        inner_rows: dict[float, dict[str, float]] = {}
        for margin in margins:
            if inner == "lolo":
                rows = [dump.score(dump.fit([x for x in rest if x != j], dry_floor, margin), j) for j in rest]
            else:
                lk = dump.fit(rest, dry_floor, margin)
                rows = [dump.score(lk, j) for j in rest]
            inner_rows[float(margin)] = _worst(rows)
        passing = [m for m in inner_rows if meets_targets(inner_rows[m])]
        chosen = min(passing) if passing else max(inner_rows)
        first = next(iter(inner_rows.values()))
        folds[outer] = {
            "chosen_margin": chosen,
            "inner_met": bool(passing),
            "inner_margin_inert": all(r == first for r in inner_rows.values()),
            "inner": inner_rows,
            "outer": dump.score(dump.fit(rest, dry_floor, chosen), outer),
        }
    return {"inner": inner, "margins": [float(m) for m in margins], "folds": folds,
            "worst": _worst([fo["outer"] for fo in folds.values()])}


def format_nested(result: dict) -> str:
    """Markdown: per outer law the chosen margin, the inner figures at it and the outer figures."""

    def row(r):
        return (f"{100 * r['dry']:.1f} | {100 * r['low']:.1f} | {100 * r['very_low']:.1f} | "
                f"{100 * r['mu_0.1_classed_dry']:.1f}")

    lines = [
        f"inner check: {result['inner']}; margins {result['margins']}",
        "| outer (left-out) law | chosen law_margin | inner met targets | inner margin-inert | "
        "inner worst dry / low / very low / μ 0.1 dry % | outer dry % | outer low % | outer very low % | "
        "outer μ 0.1 classed dry % |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for law, fo in result["folds"].items():
        i = fo["inner"][fo["chosen_margin"]]
        lines.append(
            f"| {law} | {fo['chosen_margin']:g} | {'yes' if fo['inner_met'] else 'no'} | "
            f"{'yes' if fo['inner_margin_inert'] else 'no'} | "
            f"{100 * i['dry']:.1f} / {100 * i['low']:.1f} / {100 * i['very_low']:.1f} / "
            f"{100 * i['mu_0.1_classed_dry']:.1f} | {row(fo['outer'])} |"
        )
    lines.append(f"| **worst law** | – | – | – | – | {row(result['worst'])} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="?", help="folder of kept logs: <law>/<role>/<stem>.log + .truth.csv")
    ap.add_argument("out", nargs="?", help="output .npz")
    ap.add_argument("--set", action="append", default=[], help="config override key.path=value")
    ap.add_argument("--summary", metavar="NPZ", help="print the feature table of a dump instead")
    ap.add_argument("--score", metavar="NPZ", help="offline leave-one-law-out of a dump (worst law)")
    ap.add_argument("--law-margin", type=float, default=0.5, help="--score: fit_envelope's law_margin")
    ap.add_argument("--dry-floor", type=float, default=0.75, help="--score: fit_envelope's dry_floor")
    ap.add_argument("--no-min-creepage", action="store_true", help="--score: min_creepage_rms off")
    ap.add_argument("--nested", metavar="NPZ", help="nested leave-one-law-out of a dump (law_margin chosen "
                    "per outer law by an inner check on the other laws)")
    ap.add_argument("--inner", choices=("lolo", "runs"), default="lolo", help="--nested: the inner check")
    ap.add_argument("--margins", default=",".join(f"{m:g}" for m in MARGINS),
                    help="--nested: the law_margin grid, comma-separated")
    args = ap.parse_args(argv)
    if args.summary:
        print(feature_table(args.summary), end="")
        return 0
    if args.nested:
        res = nested_lolo(
            args.nested,
            margins=[float(x) for x in args.margins.split(",")],
            inner=args.inner,
            overrides=args.set,
            dry_floor=args.dry_floor,
            min_creepage_rms=not args.no_min_creepage,
        )
        print(format_nested(res), end="")
        return 0
    if args.score:
        res = offline_lolo(
            args.score,
            overrides=args.set,
            law_margin=args.law_margin,
            dry_floor=args.dry_floor,
            min_creepage_rms=not args.no_min_creepage,
        )
        for name, r in res.items():
            print(f"{name:9s} " + "  ".join(f"{k} {100 * v:.1f} %" for k, v in r.items()))
        return 0
    if not (args.logs and args.out):
        ap.error("give LOGS and OUT, or --summary NPZ")
    dump_features(args.logs, args.out, args.set)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
