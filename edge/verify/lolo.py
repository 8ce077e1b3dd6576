"""Leave-one-law-out (LOLO) validation: is the μ scale assured on a contact law it was not fitted on?

For every contact law L of the simulator (:mod:`edge.sim.contact_laws`):

1. the calibration suite is run on L (no look-up loaded) and its measures are collected per true μ;
2. three look-ups are fitted (:func:`edge.assess.calibration.fit_envelope`: at each measure the lowest
   μ the fitted laws allow): **in-law** (L's own runs), **left-out** (every law's runs but L's) and the
   **ensemble** (every law's runs, what ``calibrate --laws`` ships);
3. the held-out suite is run on L and scored under each look-up (and under ``shipped``, the config's
   own ``assessment.calibration_file``, when one is given).

The figures per law and the worst law per look-up are what docs/accuracy.md reports. Logs are kept per
law (``<logs>/<law>/...``), so a second run with the same folders only replays.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from edge.assess.calibration import Lookup, fit_envelope
from edge.config import EdgeConfig, load_config
from edge.sim.contact_laws import LAWS
from edge.verify import metrics as m
from edge.verify.suite import RunOutcome, Variant, run_suite, scenario_files, scenario_kind, steady_mask

LOOKUPS = ("in_law", "left_out", "ensemble")
DRY_MIN_MU = 0.4  # calibration levels at or above this are 'dry running' for the dry baseline
MU_NEAR_LOW = 0.1  # the level whose 'classed dry' share the issue asks for (never dry > 1 % of the time)
LAW_MARGIN = 0.5  # fit_envelope's: an uncalibrated law may lie half the known laws' spread beyond them


def collect_measures(outcomes: Sequence[RunOutcome]) -> dict[float, np.ndarray]:
    """Per true μ: the steady (post-warm-up) finite measures of every wheelset of constant runs."""
    by_mu: dict[float, list[np.ndarray]] = {}
    for out in outcomes:
        if out.kind != "constant":
            raise ValueError(f"calibration run {out.scenario} is '{out.kind}', not constant adhesion")
        for tr in out.traces.values():
            sel = steady_mask(tr) & np.isfinite(tr.measure)
            by_mu.setdefault(round(float(out.base_mu), 6), []).append(tr.measure[sel])
    return {mu: np.concatenate(v) for mu, v in by_mu.items()}


def pool_measures(
    per_law: dict[str, dict[float, np.ndarray]], laws: Sequence[str]
) -> dict[float, np.ndarray]:
    """The measures of ``laws`` pooled per μ level (each law weighs by its number of samples)."""
    pooled: dict[float, list[np.ndarray]] = {}
    for law in laws:
        for mu, v in per_law[law].items():
            pooled.setdefault(mu, []).append(v)
    return {mu: np.concatenate(v) for mu, v in pooled.items()}


def dry_baseline(measures: dict[float, np.ndarray]) -> float:
    """The vehicle's dry creep-slope measure: the median of its raw measures on dry rail (μ >= 0.4).

    It needs no μ label beyond 'dry', which a fleet has for most of its running."""
    dry = [v for mu, v in measures.items() if mu >= DRY_MIN_MU]
    if not dry:
        raise ValueError(f"no calibration level at mu >= {DRY_MIN_MU} for the dry baseline")
    return float(np.median(np.concatenate(dry)))


def normalised(measures: dict[float, np.ndarray], baseline: float) -> dict[float, np.ndarray]:
    return {mu: v / baseline for mu, v in measures.items()}


def fit_safe(
    per_law: dict[str, dict[float, np.ndarray]],
    cfg: EdgeConfig,
    laws: Sequence[str],
    dry_floor: float | None = None,
    law_margin: float = LAW_MARGIN,
) -> Lookup:
    """The project's safe-side look-up of ``laws`` (calibrate's defaults: quantile 0.95, very low 0.99):
    at each measure the lowest μ any of them allows (:func:`edge.assess.calibration.fit_envelope`)."""
    a = cfg.assessment
    return fit_envelope(
        {law: per_law[law] for law in laws},
        method=a.method,
        quantile=0.95,
        low_threshold=a.classes.low,
        quantile_very_low=0.99,
        very_low_threshold=a.classes.very_low,
        dry_floor=dry_floor,
        law_margin=law_margin,
        provenance={"command": "edge.verify.lolo", "laws": list(laws)},
    )


def summarise(outcomes: Sequence[RunOutcome], cfg: EdgeConfig) -> dict:
    """The issue's figures for one law under one look-up."""
    from edge.verify.report import variant_metrics

    vm = variant_metrics(outcomes, cfg)
    bc = vm["table1"]["by_class"]
    t = vm["targets"]
    near = [
        tr.cls_est[steady_mask(tr)]
        for out in outcomes
        if out.kind == "constant" and abs(out.base_mu - MU_NEAR_LOW) < 1e-9
        for tr in out.traces.values()
    ]
    near_cls = np.concatenate(near) if near else np.zeros(0, dtype=object)
    a = cfg.assessment
    per_run = {}
    for out in outcomes:
        if out.kind != "constant":
            continue
        level = str(m.classify_mu(out.base_mu, a.classes.low, a.classes.very_low)[0])
        trs = list(out.traces.values())
        sel = [steady_mask(tr) for tr in trs]
        mu_true = np.concatenate([tr.mu_true[k] for tr, k in zip(trs, sel, strict=True)])
        mu_est = np.concatenate([tr.mu_est[k] for tr, k in zip(trs, sel, strict=True)])
        cls = np.concatenate([tr.cls_est[k] for tr, k in zip(trs, sel, strict=True)])
        per_run[out.scenario] = {
            "mu": float(out.base_mu),
            "level": level,
            "time_in_region": m.time_in_region(level, mu_true, mu_est),
            "classed": {c: float(np.mean(cls == c)) if cls.size else None for c in m.LEVELS},
            "mean_mu_est": float(np.nanmean(mu_est)) if np.isfinite(mu_est).any() else None,
        }
    return {
        "per_run": per_run,
        "time_in_region": {lv: bc[lv]["time_in_region"] for lv in m.LEVELS},
        "mu_0.1_classed_dry": float(np.mean(near_cls == m.DRY)) if near_cls.size else None,
        # the step figure: the class leaves dry (low or very low) and stays out, worst wheelset
        "worst_step_s": t["steps_detected_within_3s"]["value"],
        "steps": t["steps_detected_within_3s"]["count"],  # dry -> wet steps scored (0: suite has none)
        "steps_not_settled": t["steps_detected_within_3s"]["not_settled"],
        "worst_settle_s": t["steps_within_3s"]["value"],
        "dry_run_events": vm["false_alarms"]["events"],
        "patches_found": vm["patches"]["found"],
        "patches_total": vm["patches"]["total"],
    }


def worst(rows: Sequence[dict]) -> dict:
    """The worst value of every figure over laws (lowest time in region, most else)."""

    def lo(xs):
        xs = [x for x in xs if x is not None and x == x]
        return min(xs) if xs else None

    def hi(xs):
        if any(x is None for x in xs):
            return None  # a step that never settled is the worst possible
        return max(xs) if xs else None

    return {
        "time_in_region": {lv: lo([r["time_in_region"][lv] for r in rows]) for lv in m.LEVELS},
        "mu_0.1_classed_dry": hi(
            [r["mu_0.1_classed_dry"] for r in rows if r["mu_0.1_classed_dry"] is not None]
        ),
        # rows without steps (a suite of constant runs) carry None there: not 'never settled'
        "worst_step_s": hi([r["worst_step_s"] for r in rows if r.get("steps", 1)]),
        "worst_settle_s": hi([r["worst_settle_s"] for r in rows if r.get("steps", 1)]),
        "steps": sum(r.get("steps", 0) for r in rows),
        "steps_not_settled": sum(r["steps_not_settled"] for r in rows),
        "dry_run_events": sum(r["dry_run_events"] for r in rows),
        "patches_found": sum(r["patches_found"] for r in rows),
        "patches_total": sum(r["patches_total"] for r in rows),
    }


def run_lolo(
    calibration_suite: str | Path,
    heldout_suite: str | Path,
    out_dir: str | Path,
    *,
    laws: Sequence[str] = LAWS,
    config_path: str | Path | None = None,
    overrides: Sequence[str] = (),
    shipped: str | Path | None = None,
    logs: str | Path | None = None,
    jobs: int = 1,
    progress: Callable[[str, Iterator], Iterator] | None = None,
    normalise: bool | None = None,
    dry_floor: float | None = None,
    law_margin: float = LAW_MARGIN,
) -> dict:
    """The whole leave-one-law-out check; writes the look-ups to ``out_dir`` and returns the figures.

    ``normalise`` (default: whether the config sets ``assessment.dry_baseline``): every law's measures
    are divided by that law's own dry baseline (:func:`dry_baseline`, from its dry calibration runs: the
    vehicle's own dry running) before the look-ups are fitted, and its held-out runs are scored with
    ``assessment.dry_baseline`` set to it; ``dry_floor`` and ``law_margin`` are
    :func:`edge.assess.calibration.fit_envelope`'s."""
    cfg = load_config(config_path, list(overrides))
    method = cfg.assessment.method
    if normalise is None:
        normalise = cfg.assessment.dry_baseline is not None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bare = Variant(
        method,
        (f"assessment.method={method}", "assessment.calibration_file=null", "assessment.dry_baseline=null"),
    )

    def law_logs(law: str, role: str) -> str | None:
        return str(Path(logs) / law / role) if logs else None

    def prog(label: str):
        return (lambda it: progress(label, it)) if progress else None

    per_law = {}
    for law in laws:
        cal = run_suite(
            calibration_suite,
            [bare],
            config_path=config_path,
            overrides=overrides,
            jobs=jobs,
            logs=law_logs(law, "calibration"),
            progress=prog(f"calibrate {law}"),
            scenario_overrides={"contact": {"law": law}},
        )
        per_law[law] = collect_measures(cal)
    baselines = {law: dry_baseline(per_law[law]) for law in laws} if normalise else {}
    if normalise:
        per_law = {law: normalised(v, baselines[law]) for law, v in per_law.items()}
    lookups: dict[str, dict[str, Path]] = {}
    floor = dry_floor if normalise else None
    ens = fit_safe(per_law, cfg, laws, floor, law_margin)
    ens_path = out_dir / "lookup-ensemble.yaml"
    ens.save(ens_path)
    for law in laws:
        others = [x for x in laws if x != law]
        paths = {"ensemble": ens_path}
        for name, use in (("in_law", [law]), ("left_out", others)):
            if not use:
                continue
            path = out_dir / f"lookup-{name}-{law}.yaml"
            fit_safe(per_law, cfg, use, floor, law_margin).save(path)
            paths[name] = path
        if shipped:
            paths["shipped"] = Path(shipped)
        lookups[law] = paths
    result: dict = {
        "laws": list(laws),
        "method": method,
        "dry_baselines": baselines,
        "per_law": {},
        "worst": {},
    }
    for law in laws:
        base = (
            (f"assessment.dry_baseline={baselines[law]!r}",)
            if normalise
            else ("assessment.dry_baseline=null",)
        )
        variants = [
            Variant(
                name, (f"assessment.method={method}", f"assessment.calibration_file={path.resolve()}", *base)
            )
            for name, path in lookups[law].items()
        ]
        held = run_suite(
            heldout_suite,
            variants,
            config_path=config_path,
            overrides=overrides,
            jobs=jobs,
            logs=law_logs(law, "heldout"),
            progress=prog(f"held-out {law}"),
            scenario_overrides={"contact": {"law": law}},
        )
        result["per_law"][law] = {
            v.label: summarise([o for o in held if o.variant == v.label], cfg) for v in variants
        }
    names = sorted({n for per in result["per_law"].values() for n in per})
    for name in names:
        rows = [per[name] for per in result["per_law"].values() if name in per]
        result["worst"][name] = worst(rows)
    return result


def score_law(
    law: str,
    calibration_suite: str | Path,
    heldout_suite: str | Path,
    lookup: str | Path,
    *,
    label: str = "shipped",
    config_path: str | Path | None = None,
    overrides: Sequence[str] = (),
    logs: str | Path | None = None,
    jobs: int = 1,
    progress: Callable[[str, Iterator], Iterator] | None = None,
) -> dict:
    """Score a given look-up on a contact law it was **not** fitted on (nothing is fitted here).

    The law's dry baseline is taken as :func:`run_lolo` takes every law's: the median measure of its
    dry constant calibration runs (μ >= ``DRY_MIN_MU``; only those runs of ``calibration_suite`` are
    simulated, no μ label beyond 'dry'). The held-out suite is then run on the law with ``lookup`` and
    that baseline. Returns the same layout as :func:`run_lolo` (``per_law``, ``worst``), so
    :func:`format_table` and :func:`format_runs` print it."""
    import shutil
    import tempfile

    from edge.sim.scenario import load_scenario

    cfg = load_config(config_path, list(overrides))
    method = cfg.assessment.method
    scen_over = {"contact": {"law": law}}
    with tempfile.TemporaryDirectory() as tmp:
        for f in scenario_files(calibration_suite):
            sc = load_scenario(f, scen_over)
            if scenario_kind(sc) == "constant" and sc.adhesion.base >= DRY_MIN_MU:
                shutil.copy(f, Path(tmp) / f.name)
        bare = Variant(
            method,
            (
                f"assessment.method={method}",
                "assessment.calibration_file=null",
                "assessment.dry_baseline=null",
            ),
        )
        cal = run_suite(
            tmp,
            [bare],
            config_path=config_path,
            overrides=overrides,
            jobs=jobs,
            logs=str(Path(logs) / law / "calibration") if logs else None,
            progress=(lambda it: progress(f"dry baseline {law}", it)) if progress else None,
            scenario_overrides=scen_over,
        )
    baseline = dry_baseline(collect_measures(cal))
    variant = Variant(
        label,
        (
            f"assessment.method={method}",
            f"assessment.calibration_file={Path(lookup).resolve()}",
            f"assessment.dry_baseline={baseline!r}",
        ),
    )
    held = run_suite(
        heldout_suite,
        [variant],
        config_path=config_path,
        overrides=overrides,
        jobs=jobs,
        logs=str(Path(logs) / law / "heldout") if logs else None,
        progress=(lambda it: progress(f"held-out {law}", it)) if progress else None,
        scenario_overrides=scen_over,
    )
    row = summarise(held, cfg)
    return {
        "laws": [law],
        "method": method,
        "lookup": str(lookup),
        "dry_baselines": {law: baseline},
        "per_law": {law: {label: row}},
        "worst": {label: worst([row])},
    }


def format_table(result: dict) -> str:
    """Markdown: one row per (law, look-up), then the worst law per look-up."""

    def pct(x):
        return "–" if x is None or x != x else f"{100 * x:.1f}"

    def sec(x, steps=1):
        if not steps:
            return "– (no steps)"
        return "not settled" if x is None else f"{x:.1f}"

    head = (
        "| held-out law | look-up | dry % | low % | very low % | μ 0.1 classed dry % | dry→wet: leaves dry, "
        "worst s | events on dry runs | patches found |\n|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []

    def row(law, name, r):
        t = r["time_in_region"]
        rows.append(
            f"| {law} | {name} | {pct(t['dry'])} | {pct(t['low'])} | {pct(t['very_low'])} | "
            f"{pct(r['mu_0.1_classed_dry'])} | {sec(r['worst_step_s'], r.get('steps', 1))} | "
            f"{r['dry_run_events']} | "
            f"{r['patches_found']} / {r['patches_total']} |"
        )

    for law, per in result["per_law"].items():
        for name, r in per.items():
            row(law, name, r)
    for name, r in result["worst"].items():
        row("**worst law**", name, r)
    return head + "\n".join(rows) + "\n"


def format_runs(result: dict) -> str:
    """Markdown: every constant held-out run under every look-up (time in region, class shares)."""

    def pct(x):
        return "–" if x is None or x != x else f"{100 * x:.1f}"

    lines = [
        "| held-out law | look-up | run | μ | in region % | classed dry / low / very low % | mean μ_est |",
        "|---|---|---|---|---|---|---|",
    ]
    for law, per in result["per_law"].items():
        for name, r in per.items():
            for run, x in r.get("per_run", {}).items():
                c = x["classed"]
                mean = "–" if x["mean_mu_est"] is None else f"{x['mean_mu_est']:.3f}"
                lines.append(
                    f"| {law} | {name} | {run} | {x['mu']:g} | {pct(x['time_in_region'])} | "
                    f"{pct(c['dry'])} / {pct(c['low'])} / {pct(c['very_low'])} | {mean} |"
                )
    return "\n".join(lines) + "\n"
