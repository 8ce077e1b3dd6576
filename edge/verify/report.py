"""Aggregate run outcomes into ``metrics.json`` and write ``report.md`` beside the paper's numbers.

Everything in ``metrics.json`` is a function of the suite, the config and the code: no dates, no
wall-clock times, floats rounded to 6 significant digits and keys sorted, so two runs of the same
suite give the same file byte for byte (the run time goes to the console and ``timing.json``).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from edge.config import EdgeConfig
from edge.verify import metrics as m
from edge.verify.suite import RunOutcome, steady_mask

# The paper's Table 1 and step figure (percent of time in region; seconds).
PAPER_TABLE1 = {m.DRY: (0.56, 69.0), m.LOW: (0.072, 75.0), m.VERY_LOW: (0.038, 99.0)}
PAPER_STEP_S = 5.0
# Issue 5's targets on the held-out set.
TARGETS = {"time_in_region": {m.DRY: 0.90, m.LOW: 0.90, m.VERY_LOW: 0.99}, "step_s": 3.0}
# Constant runs at μ below this are 'wet-rail' levels near the low-class boundary: events there are
# counted and reported, but are not *false* alarms in the sense of the target.
DRY_RUN_MIN_MU = 0.3
# Printed in every report: what the numbers are and are not.
CAVEATS = (
    "The truth is adhesion-edge's own simulator (nonlinear Polach contact, ERRI track, BMI088-class sensor "
    "boxes), not VAMPIRE: the paper's figures and ours come from different vehicles, tracks and sensors.",
    "The paper's look-up is fitted on config/suites/calibration with the per-level mean of its ratio, as "
    "the paper does; creep_slope's on config/suites/lolo-calibration under three contact laws, at each "
    "measure the lowest μ the laws allow (edge.assess.calibration.fit_envelope, docs/accuracy.md). The "
    "held-out suite has other seeds and speeds, intermediate μ and a perturbed vehicle. Both tables "
    "interpolate in log-log (the paper says only 'linear look-up').",
    "Look-ups clamp at their ends (no extrapolation): any reading below the lowest calibrated level "
    "(μ = 0.038) reports 0.038, which is inside the very-low region by construction; a true μ below 0.038 "
    "(not in the held-out constant runs; leaf patches go to 0.03) would still read 0.038.",
    "Time in region pools all four wheelsets and every output instant (10 Hz) after the RMS warm-up.",
    "Step times are per wheelset, from the instant that wheelset reaches the step.",
)
# Seconds at the start of a run left out of the moment comparison (filter start-up transients).
FORCE_SKIP_S = 2.0


def _round(x):
    if isinstance(x, float):
        if not math.isfinite(x):
            return None
        return float(f"{x:.6g}")
    if isinstance(x, dict):
        return {str(k): _round(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v) for v in x]
    if isinstance(x, (np.floating,)):
        return _round(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _events(t: np.ndarray, cls: np.ndarray, cfg: EdgeConfig) -> list[m.Event]:
    return m.detect_events(t, cls, cfg.events.open_after, cfg.events.close_after)


def _vehicle_patches(out: RunOutcome) -> list[tuple[float, float]]:
    """Each patch from the first wheelset entering it to the last one leaving it."""
    lists = [out.patches[ws] for ws in sorted(out.patches)]
    if not lists:
        return []
    n = min(len(x) for x in lists)
    return [(min(x[i][0] for x in lists), max(x[i][1] for x in lists)) for i in range(n)]


def variant_metrics(outcomes: Sequence[RunOutcome], cfg: EdgeConfig) -> dict:
    """Every metric of one variant over its runs."""
    th = cfg.assessment.classes
    tol = cfg.assessment.window + cfg.events.open_after  # the estimate's lag behind the truth
    early = cfg.assessment.window  # the detector back-dates starts towards the measure's fall
    table1, confusion = _table1(outcomes, th)
    steps, step_groups = _step_response(outcomes, th)
    false_alarms = _false_alarms(outcomes, cfg)
    patches = _patches(outcomes, tol, early)
    targets = _targets(table1["paper_levels"], table1["by_class"], steps, false_alarms, patches)
    return {
        "table1": table1,
        "confusion": confusion,
        "steps": steps,
        "step_summary": step_groups,
        "false_alarms": false_alarms,
        "patches": patches,
        "force_tracking": _force_tracking(outcomes),
        "targets": targets,
    }


def _table1(outcomes: Sequence[RunOutcome], th) -> tuple[dict, dict]:
    """Table 1 on constant-adhesion runs: per level, per class, per run; and the confusion matrix."""
    by_mu: dict[float, dict[str, list]] = defaultdict(lambda: {"true": [], "est": [], "cls": [], "runs": []})
    true_cls_all: list = []
    est_cls_all: list = []
    per_run = {}
    for out in outcomes:
        if out.kind != "constant":
            continue
        key = round(out.base_mu, 4)
        by_mu[key]["runs"].append(out.scenario)
        level_r = str(m.classify_mu(out.base_mu, th.low, th.very_low)[0])
        oks = [
            m.in_region(level_r, tr.mu_true[steady_mask(tr)], tr.mu_est[steady_mask(tr)])
            for tr in out.traces.values()
        ]
        ok_r = np.concatenate(oks) if oks else np.zeros(0, dtype=bool)
        per_run[out.scenario] = float(ok_r.mean()) if ok_r.size else float("nan")
        for tr in out.traces.values():
            sel = steady_mask(tr)
            by_mu[key]["true"].append(tr.mu_true[sel])
            by_mu[key]["est"].append(tr.mu_est[sel])
            by_mu[key]["cls"].append(tr.cls_est[sel])
            true_cls_all.extend(m.classify_mu(tr.mu_true[sel], th.low, th.very_low))
            est_cls_all.extend(tr.cls_est[sel])
    levels = []
    pooled: dict[str, dict[str, list]] = {lv: {"ok": [], "err": []} for lv in m.LEVELS}
    for mu in sorted(by_mu, reverse=True):
        d = by_mu[mu]
        true = np.concatenate(d["true"]) if d["true"] else np.zeros(0)
        est = np.concatenate(d["est"]) if d["est"] else np.zeros(0)
        level = str(m.classify_mu(mu, th.low, th.very_low)[0])
        ok = m.in_region(level, true, est)
        pooled[level]["ok"].append(ok)
        pooled[level]["err"].append(np.abs(est - true))
        cls = np.concatenate(d["cls"]) if d["cls"] else np.zeros(0, dtype=object)
        levels.append(
            {
                "mu": mu,
                "level": level,
                "region": f"mu_est {'>' if level == m.DRY else '<'} {m.REGION_FACTOR[level] * mu:.4g}",
                "runs": len(d["runs"]),
                "instants": int(true.size),
                "time_in_region": float(ok.mean()) if ok.size else float("nan"),
                "mae": m.mean_abs_error(true, est),
                "mean_mu_est": float(np.nanmean(est)) if np.isfinite(est).any() else float("nan"),
                "class_correct": float(np.mean(cls == level)) if cls.size else float("nan"),
            }
        )
    by_class = {}
    for lv, d in pooled.items():
        ok = np.concatenate(d["ok"]) if d["ok"] else np.zeros(0, dtype=bool)
        err = np.concatenate(d["err"]) if d["err"] else np.zeros(0)
        err = err[np.isfinite(err)]
        by_class[lv] = {
            "instants": int(ok.size),
            "time_in_region": float(ok.mean()) if ok.size else float("nan"),
            "mae": float(err.mean()) if err.size else float("nan"),
        }
    confusion = m.confusion_matrix(true_cls_all, [str(c) for c in est_cls_all])
    # The paper's own three levels (Table 1 rows), from the rows at exactly those μ.
    paper_levels = {}
    for lv, (mu_p, _pct_p) in PAPER_TABLE1.items():
        row = next((r for r in levels if abs(r["mu"] - mu_p) < 1e-9), None)
        paper_levels[lv] = (
            {
                "mu": mu_p,
                "instants": row["instants"],
                "runs": row["runs"],
                "time_in_region": row["time_in_region"],
                "mae": row["mae"],
            }
            if row
            else {"mu": mu_p, "instants": 0, "runs": 0, "time_in_region": float("nan"), "mae": float("nan")}
        )

    table1 = {"levels": levels, "paper_levels": paper_levels, "by_class": by_class, "per_run": per_run}
    return table1, confusion


def _step_response(outcomes: Sequence[RunOutcome], th) -> tuple[list[dict], dict]:
    """Per wheelset and true change: settling, first entry and leaving-dry times; and per kind of step."""
    steps = []
    for out in outcomes:
        if out.kind != "steps":
            continue
        tr_by_ws = out.traces
        for ch in out.changes:
            tr = tr_by_ws.get(ch.wheelset)
            if tr is None:
                continue
            before = str(m.classify_mu(ch.mu_before, th.low, th.very_low)[0])
            target = str(m.classify_mu(ch.mu_after, th.low, th.very_low)[0])
            settle = m.settling_time(tr.t, tr.cls_est, ch.t, target, ch.t_end)
            low_now = np.isin(tr.cls_est, [m.LOW, m.VERY_LOW]).astype(object)
            detect = m.settling_time(tr.t, low_now, ch.t, True, ch.t_end) if target != m.DRY else None
            first = m.first_entry_time(tr.t, tr.cls_est, ch.t, target, ch.t_end)
            steps.append(
                {
                    "scenario": out.scenario,
                    "wheelset": ch.wheelset,
                    "t_step": ch.t - _t0(out),
                    "mu_before": ch.mu_before,
                    "mu_after": ch.mu_after,
                    "from": before,
                    "to": target,
                    "settle_s": settle,
                    "first_entry_s": first,
                    "detect_s": detect,
                }
            )
    step_groups = {}
    for key in ("dry->low", "dry->very_low", "low->dry", "very_low->dry"):
        a, b = key.split("->")
        sel = [s for s in steps if s["from"] == a and s["to"] == b]
        if sel:
            step_groups[key] = {
                "settle": m.summary_stats([s["settle_s"] for s in sel]),
                "first_entry": m.summary_stats([s["first_entry_s"] for s in sel]),
                "detect": m.summary_stats([s["detect_s"] for s in sel]) if b != m.DRY else None,
                "leading_settle": m.summary_stats([s["settle_s"] for s in sel if s["wheelset"] == 1]),
            }

    return steps, step_groups


def _false_alarms(outcomes: Sequence[RunOutcome], cfg: EdgeConfig) -> dict:
    """Events on dry constant-adhesion runs (the service's detector, and per wheelset)."""
    dry_runs = []
    for out in outcomes:
        if out.kind == "constant" and out.base_mu >= DRY_RUN_MIN_MU:
            per_ws = {ws: len(_events(tr.t, tr.cls_est, cfg)) for ws, tr in sorted(out.traces.items())}
            dry_runs.append(
                {
                    "scenario": out.scenario,
                    "mu": out.base_mu,
                    "distance_km": out.distance / 1000,
                    "events": len(out.events.get("service", [])),
                    "events_any": len(out.events.get("any", [])),
                    "events_per_wheelset": per_ws,
                }
            )
    dist = sum(r["distance_km"] for r in dry_runs) * 1000.0
    n_ev = sum(r["events"] for r in dry_runs)
    n_any = sum(r["events_any"] for r in dry_runs)
    false_alarms = {
        "runs": len(dry_runs),
        "distance_km": dist / 1000.0,
        "events": n_ev,
        "events_any": n_any,
        "per_100km": m.events_per_100km(n_ev, dist) if dist > 0 else None,
        "per_100km_any": m.events_per_100km(n_any, dist) if dist > 0 else None,
        "per_run": dry_runs,
    }
    return false_alarms


def _patches(outcomes: Sequence[RunOutcome], tol: float, early: float) -> dict:
    """Leaf patches found by the published events, events between patches, event timing errors."""
    patch_runs = []
    for out in outcomes:
        if out.kind != "patches":
            continue
        pv = _vehicle_patches(out)
        row = {"scenario": out.scenario, "patches": len(pv), "distance_km": out.distance / 1000}
        for view in ("service", "any"):
            ev = out.events.get(view, [])
            found = m.patches_found(pv, ev, tol, early)
            sfx = "" if view == "service" else "_any"
            row["found" + sfx] = int(sum(found))
            row["missed_at_s" + sfx] = [p[0] - _t0(out) for p, f in zip(pv, found, strict=True) if not f]
            row["false_events" + sfx] = m.false_events(ev, pv, tol, early)
            if view == "service":  # where the published event sits against the patch (s; + = late)
                pairs = [
                    (p, next(e for e in ev if e.start <= p[1] + tol and e.end >= p[0] - early))
                    for p, f in zip(pv, found, strict=True)
                    if f
                ]
                row["start_error_s"] = [e.start - p[0] for p, e in pairs]
                row["end_error_s"] = [e.end - p[1] for p, e in pairs]
        patch_runs.append(row)
    patches = {
        "runs": len(patch_runs),
        "total": sum(r["patches"] for r in patch_runs),
        "found": sum(r["found"] for r in patch_runs),
        "found_any": sum(r["found_any"] for r in patch_runs),
        "false_events": sum(r["false_events"] for r in patch_runs),
        "false_events_any": sum(r["false_events_any"] for r in patch_runs),
        "tolerance_s": tol,
        "early_s": early,
        "start_error_s_mean_abs": _mean_abs([x for r in patch_runs for x in r["start_error_s"]]),
        "end_error_s_mean_abs": _mean_abs([x for r in patch_runs for x in r["end_error_s"]]),
        "per_run": patch_runs,
    }

    return patches


def _force_tracking(outcomes: Sequence[RunOutcome]) -> dict:
    """M_FF estimate against the W-filtered truth, per run that kept figure series."""
    force = {}
    for out in outcomes:
        if not out.fig:
            continue
        est, true_w, true = (
            out.fig["yaw_moment_est"],
            out.fig["yaw_moment_true_w"],
            out.fig["yaw_moment_true"],
        )
        t = out.fig["t"]
        ok = np.isfinite(est) & np.isfinite(true_w) & (t - t[0] >= FORCE_SKIP_S)
        if ok.sum() > 2 and np.std(true_w[ok]) > 0 and np.std(est[ok]) > 0:
            err = est[ok] - true_w[ok]
            force[out.scenario] = {
                "kind": out.kind,
                "corr": float(np.corrcoef(est[ok], true_w[ok])[0, 1]),
                "rms_error_rel": float(np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(true_w[ok] ** 2))),
                "rms_true_w": float(np.sqrt(np.mean(true_w[ok] ** 2))),
                "rms_true_raw": float(np.sqrt(np.mean(true[ok] ** 2))),
                "rms_est": float(np.sqrt(np.mean(est[ok] ** 2))),
                "peak_true_w": float(np.max(np.abs(true_w[ok]))),
                "peak_est": float(np.max(np.abs(est[ok]))),
            }

    return force


def _mean_abs(xs) -> float | None:
    return float(np.mean(np.abs(xs))) if len(xs) else None


def _t0(out: RunOutcome) -> float:
    for tr in out.traces.values():
        if tr.t.size:
            return float(tr.t[0])
    return 0.0


def _targets(paper_levels, by_class, steps, false_alarms, patches) -> dict:
    t = {}
    for lv, floor in TARGETS["time_in_region"].items():
        for key, src in ((f"time_in_region_{lv}", paper_levels), (f"time_in_region_{lv}_pooled", by_class)):
            v = src[lv]["time_in_region"]
            t[key] = {
                "target": floor,
                "value": v,
                "met": bool(v == v and v >= floor) if src[lv]["instants"] else None,
            }
    down = [s for s in steps if s["from"] == m.DRY and s["to"] in (m.LOW, m.VERY_LOW)]
    worst = [s["settle_s"] for s in down]
    t["steps_within_3s"] = {
        "target": TARGETS["step_s"],
        "value": (None if any(v is None for v in worst) else max(worst)) if worst else None,
        "not_settled": sum(v is None for v in worst),
        "count": len(worst),
        "met": (all(v is not None and v <= TARGETS["step_s"] for v in worst)) if worst else None,
    }
    det = [s["detect_s"] for s in down]
    t["steps_detected_within_3s"] = {
        "target": TARGETS["step_s"],
        "value": (None if any(v is None for v in det) else max(det)) if det else None,
        "not_settled": sum(v is None for v in det),
        "count": len(det),
        "met": (all(v is not None and v <= TARGETS["step_s"] for v in det)) if det else None,
    }
    t["no_false_event_dry"] = {
        "target": 0,
        "value": false_alarms["events"],
        "met": false_alarms["events"] == 0 if false_alarms["runs"] else None,
    }
    t["every_patch_found"] = {
        "target": patches["total"],
        "value": patches["found"],
        "met": patches["found"] == patches["total"] if patches["runs"] else None,
    }
    return t


def build_metrics(
    outcomes: Sequence[RunOutcome],
    cfg: EdgeConfig,
    suite: str,
    variants: Sequence[str],
    overrides: dict[str, Sequence[str]] | None = None,
) -> dict:
    """The whole ``metrics.json`` document (``overrides``: each variant's config overrides, recorded)."""
    runs, seen = [], set()
    for out in outcomes:
        if out.file in seen:
            continue
        seen.add(out.file)
        runs.append(
            {
                "scenario": out.scenario,
                "file": out.file,
                "kind": out.kind,
                "seed": out.seed,
                "speed_kmh": out.speed * 3.6,
                "irregularity": out.irregularity,
                "base_mu": out.base_mu,
                "distance_km": out.distance / 1000.0,
                "duration_s": out.duration,
                "vehicle_overrides": out.vehicle_overrides,
                "replay": out.stats,
            }
        )
    th = cfg.assessment.classes
    doc = {
        "suite": suite,
        "definitions": {
            "time_in_region": "fraction of output instants (after the RMS warm-up) with mu_est > 0.8 mu_true "
            "at dry, mu_est < 1.2 mu_true at low and very low; NaN counts as outside",
            "levels": f"very_low: mu < {th.very_low}, low: mu < {th.low}, else dry",
            "step_settle": "time from the wheelset reaching the step to the estimated class entering the new "
            "class and staying there until the next change",
            "step_detect": "same, for 'class is low or very low'",
            "step_first_entry": "time from the step to the first instant the estimated class is the new one",
            "events": "the service's own detector (edge.events.detector.EventDetector, events.combine = "
            f"{cfg.events.combine}, open after {cfg.events.open_after} s, close after "
            f"{cfg.events.close_after} s); "
            "'any' = the same with combine=any (any wheelset low). Per-wheelset counts use the class "
            "debounce of edge.verify.metrics.detect_events",
            "dry_runs": f"constant-adhesion runs with mu >= {DRY_RUN_MIN_MU}",
            "patch_found": "a published event (times as the service reports them) overlaps [first wheelset "
            "on the patch - window, last wheelset off it + window + open_after]",
        },
        "paper": {"table1_percent": {k: v[1] for k, v in PAPER_TABLE1.items()}, "step_s": PAPER_STEP_S},
        "targets": TARGETS,
        "runs": runs,
        "variant_overrides": {k: list(v) for k, v in (overrides or {}).items()},
        "variants": {},
    }
    for label in variants:
        sel = [o for o in outcomes if o.variant == label]
        doc["variants"][label] = variant_metrics(sel, cfg)
    return _round(doc)


def write_metrics(doc: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n", encoding="utf-8")


# --------------------------------------------------------------------------------------------------
# report.md


def _pct(v) -> str:
    return "–" if v is None else f"{100.0 * v:.1f} %"


def _s(v) -> str:
    return "not settled" if v is None else f"{v:.2f} s"


def _met(v) -> str:
    return {True: "met", False: "**not met**", None: "n/a"}[v]


def write_report(
    doc: dict,
    path: str | Path,
    figures: Sequence[str] = (),
    runtime_s: float | None = None,
    command: str | None = None,
) -> None:
    """``report.md``: headline table beside the paper, per-level detail, steps, events, figures."""
    variants = list(doc["variants"])
    lines = _headline_section(doc, variants)
    lines += _targets_section(doc, variants)
    lines += _levels_section(doc, variants)
    lines += _per_run_section(doc, variants)
    lines += _confusion_section(doc, variants)
    lines += _steps_section(doc, variants)
    lines += _events_section(doc, variants)
    lines += _force_sections(doc, variants)
    lines += _figures_section(figures)
    lines += _runs_section(doc, variants)
    lines += _appendix_section(doc, runtime_s, command)
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def _headline_section(doc: dict, variants: list[str]) -> list[str]:
    """Title, how the report was made, the headline table beside the paper and the step rows."""
    lines = [f"# Verification report — suite `{doc['suite']}`", ""]
    lines += [
        "Generated by `adhesion-edge verify`. Every scenario was simulated, written as a CAN log and "
        "replayed through the full pipeline (decode, align, estimator, assessment: the live "
        "service's code). All "
        "variants score the same logs. Numbers are in `metrics.json`.",
        "",
        "## Headline: time in region (Table 1 definition) and step response",
        "",
    ]
    head = "| level | paper (Table 1) | " + " | ".join(f"`{v}`" for v in variants) + " | target |"
    lines += [head, "|" + "---|" * (3 + len(variants))]
    for lv in m.LEVELS:
        mu, paper = PAPER_TABLE1[lv]
        cells = [_pct(doc["variants"][v]["table1"]["paper_levels"][lv]["time_in_region"]) for v in variants]
        lines.append(
            f"| {lv} (μ = {mu}) | {paper:.0f} % | "
            + " | ".join(cells)
            + f" | ≥ {100 * TARGETS['time_in_region'][lv]:.0f} % |"
        )
    for lv in m.LEVELS:
        mus = sorted(
            {r["mu"] for v in variants for r in doc["variants"][v]["table1"]["levels"] if r["level"] == lv},
            reverse=True,
        )
        cells = [_pct(doc["variants"][v]["table1"]["by_class"][lv]["time_in_region"]) for v in variants]
        lines.append(
            f"| {lv}, every μ of the suite in this class ({', '.join(f'{x:g}' for x in mus)}) | – | "
            + " | ".join(cells)
            + f" | ≥ {100 * TARGETS['time_in_region'][lv]:.0f} % |"
        )
    for key in ("dry->low", "dry->very_low"):
        cells = []
        for v in variants:
            g = doc["variants"][v]["step_summary"].get(key)
            if not g:
                cells.append("–")
                continue
            st, fe, de = g["settle"], g["first_entry"], g["detect"]
            worst = "not settled" if st["detected"] < st["count"] else _s(st["max"])
            cells.append(
                f"settled: worst {worst} ({st['detected']}/{st['count']}); first entry: mean "
                f"{_s(fe['mean'])}, worst {_s(fe['max']) if fe['detected'] == fe['count'] else 'never'}; "
                f"left dry for good: worst {_s(de['max']) if de['detected'] == de['count'] else 'never'}"
            )
        lines.append(f"| step {key} | ≈ {PAPER_STEP_S:.0f} s | " + " | ".join(cells) + " | ≤ 3 s |")
    lines.append("")
    return lines


def _targets_section(doc: dict, variants: list[str]) -> list[str]:
    """The issue-5 targets, met or not, per variant."""
    lines: list[str] = []
    lines += [
        "## Targets of issue 5",
        "",
        "| target | " + " | ".join(f"`{v}`" for v in variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    names = {
        "time_in_region_dry": "time in region, dry (μ 0.56) ≥ 90 %",
        "time_in_region_low": "time in region, low (μ 0.072) ≥ 90 %",
        "time_in_region_very_low": "time in region, very low (μ 0.038) ≥ 99 %",
        "time_in_region_dry_pooled": "time in region, every dry-class μ ≥ 90 %",
        "time_in_region_low_pooled": "time in region, every low-class μ ≥ 90 %",
        "time_in_region_very_low_pooled": "time in region, every very-low-class μ ≥ 99 %",
        "steps_within_3s": "every dry→low / dry→very low step: new class within 3 s, every wheelset (worst)",
        "steps_detected_within_3s": "same, estimate leaves 'dry' for good within 3 s (worst)",
        "no_false_event_dry": "no low-adhesion event on dry runs (events)",
        "every_patch_found": "every leaf patch found (found)",
    }
    for key, label in names.items():
        cells = []
        for v in variants:
            tg = doc["variants"][v]["targets"][key]
            val = tg["value"]
            if key.startswith("time_in_region"):
                txt = _pct(val)
            elif key.startswith("steps_"):
                txt = (
                    f"{tg['not_settled']} of {tg['count']} not settled"
                    if tg.get("not_settled")
                    else _s(val)
                    if val is not None
                    else "–"
                )
            elif key == "every_patch_found":
                txt = f"{val} of {tg['target']}"
            else:
                txt = str(val)
            cells.append(f"{_met(tg['met'])}: {txt}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def _levels_section(doc: dict, variants: list[str]) -> list[str]:
    """Per adhesion level: time in region, MAE, mean estimate."""
    lines: list[str] = []
    lines += ["## Per adhesion level (constant-adhesion runs, all wheelsets pooled)", ""]
    lines += [
        "| μ | level | region | runs | "
        + " | ".join(f"`{v}` in region / MAE / mean μ_est" for v in variants)
        + " |",
        "|---|---|---|---|" + "---|" * len(variants),
    ]
    rows = {}
    for v in variants:
        for row in doc["variants"][v]["table1"]["levels"]:
            rows.setdefault(row["mu"], {})[v] = row
    for mu in sorted(rows, reverse=True):
        any_row = next(iter(rows[mu].values()))
        cells = []
        for v in variants:
            r = rows[mu].get(v)
            cells.append(
                "–"
                if r is None
                else f"{_pct(r['time_in_region'])} / {_num(r['mae'])} / {_num(r['mean_mu_est'])}"
            )
        lines.append(
            f"| {mu} | {any_row['level']} | {any_row['region']} | {any_row['runs']} | "
            + " | ".join(cells)
            + " |"
        )
    lines.append("")
    return lines


def _per_run_section(doc: dict, variants: list[str]) -> list[str]:
    """Time in region per constant-adhesion run."""
    lines: list[str] = []
    lines += [
        "## Time in region per constant-adhesion run",
        "",
        "| run | " + " | ".join(f"`{v}`" for v in variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    runs_tir = sorted({r for v in variants for r in doc["variants"][v]["table1"].get("per_run", {})})
    for r in runs_tir:
        lines.append(
            f"| {r} | "
            + " | ".join(_pct(doc["variants"][v]["table1"]["per_run"].get(r)) for v in variants)
            + " |"
        )
    lines.append("")
    return lines


def _confusion_section(doc: dict, variants: list[str]) -> list[str]:
    """Confusion matrix of the class per variant."""
    lines: list[str] = []
    lines += ["## Confusion matrix of the class (rows: true, columns: estimated; constant runs)", ""]
    for v in variants:
        cm = doc["variants"][v]["confusion"]
        lines += [
            f"`{v}`",
            "",
            "| true \\ est | " + " | ".join(m.CLASS_LABELS) + " |",
            "|---|" + "---|" * len(m.CLASS_LABELS),
        ]
        for a in m.LEVELS:
            lines.append(f"| {a} | " + " | ".join(str(cm[a][b]) for b in m.CLASS_LABELS) + " |")
        lines.append("")
    return lines


def _steps_section(doc: dict, variants: list[str]) -> list[str]:
    """Step response per scenario and wheelset."""
    lines: list[str] = []
    lines += [
        "## Steps (per wheelset)",
        "",
        "| scenario | ws | μ | " + " | ".join(f"`{v}` settle / detect" for v in variants) + " |",
        "|---|---|---|" + "---|" * len(variants),
    ]
    step_rows: dict = {}
    for v in variants:
        for s in doc["variants"][v]["steps"]:
            step_rows.setdefault((s["scenario"], s["wheelset"], s["t_step"]), {})[v] = s
    for (scen, ws, _t), per in sorted(step_rows.items()):
        s0 = next(iter(per.values()))
        cells = [
            f"{_s(per[v]['settle_s'])} / {_s(per[v]['detect_s']) if per[v]['to'] != 'dry' else '–'}"
            if v in per
            else "–"
            for v in variants
        ]
        lines.append(f"| {scen} | {ws} | {s0['mu_before']} → {s0['mu_after']} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def _events_section(doc: dict, variants: list[str]) -> list[str]:
    """False alarms on dry runs and leaf patches."""
    lines: list[str] = []
    lines += [
        "## False alarms and leaf patches",
        "",
        "| | " + " | ".join(f"`{v}`" for v in variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    fa = [doc["variants"][v]["false_alarms"] for v in variants]
    pa = [doc["variants"][v]["patches"] for v in variants]
    lines.append(
        "| dry runs: events (km run) | "
        + " | ".join(f"{f['events']} ({_num(f['distance_km'])} km)" for f in fa)
        + " |"
    )
    lines.append("| dry runs: events per 100 km | " + " | ".join(_num(f["per_100km"]) for f in fa) + " |")
    lines.append("| leaf patches found | " + " | ".join(f"{p['found']} of {p['total']}" for p in pa) + " |")
    lines.append(
        "| leaf patches found, combine=any | "
        + " | ".join(f"{p['found_any']} of {p['total']}" for p in pa)
        + " |"
    )
    lines.append("| events between patches | " + " | ".join(str(p["false_events"]) for p in pa) + " |")
    lines.append(
        "| event start / end vs patch ends, mean abs | "
        + " | ".join(
            f"{_num(p.get('start_error_s_mean_abs'))} s / {_num(p.get('end_error_s_mean_abs'))} s" for p in pa
        )
        + " |"
    )
    lines.append("")
    return lines


def _force_sections(doc: dict, variants: list[str]) -> list[str]:
    """M_FF tracking tables: the first variant, and each variant with its own estimator inputs."""
    lines: list[str] = []
    # the force estimates depend only on conditioning and estimator settings: one table for the first
    # variant, and one more for each variant that changes those
    overrides = doc.get("variant_overrides") or {}
    inputs = ("conditioning.", "estimator.")
    own_inputs = [v for v in variants[1:] if any(o.startswith(inputs) for o in overrides.get(v, []))]
    for label in [variants[0], *own_inputs]:
        ft = doc["variants"][label]["force_tracking"]
        lines += _force_table(ft, label if label != variants[0] else None)
    return lines


def _figures_section(figures: Sequence[str]) -> list[str]:
    """Links to the figure PNGs."""
    lines: list[str] = []
    if figures:
        lines += ["## Figures", ""]
        for fig in figures:
            lines += [f"![{Path(fig).stem}]({Path(fig).name})", ""]
    return lines


def _runs_section(doc: dict, variants: list[str]) -> list[str]:
    """The runs of the suite."""
    lines: list[str] = []
    lines += [
        "## Runs",
        "",
        "| file | kind | μ base | speed km/h | track | seed | km | vehicle perturbed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["runs"]:
        lines.append(
            f"| {r['file']} | {r['kind']} | {r['base_mu']} | {_num(r['speed_kmh'])} | {r['irregularity']} "
            f"| {r['seed']} | {_num(r['distance_km'])} | {'yes' if r['vehicle_overrides'] else 'no'} |"
        )
    return lines


def _appendix_section(doc: dict, runtime_s: float | None, command: str | None) -> list[str]:
    """Definitions, caveats, the variants' overrides, the command and the run time."""
    lines: list[str] = []
    lines += ["", "## Definitions", ""] + [f"- **{k}**: {v}" for k, v in doc["definitions"].items()]
    lines += ["", "## Caveats", ""] + [f"- {c}" for c in CAVEATS]
    if doc.get("variant_overrides"):
        lines += ["", "## Variants (config overrides on top of the service config)", ""]
        lines += [
            f"- `{k}`: " + (", ".join(f"`{o}`" for o in v) or "none")
            for k, v in doc["variant_overrides"].items()
        ]
    if command:
        lines += ["", "## Reproduce", "", "```", command, "```"]
    if runtime_s is not None:
        lines += ["", f"Run time of this verification: {runtime_s:.0f} s."]
    return lines


def _force_table(ft: dict, label: str | None) -> list[str]:
    """The M_FF tracking table of one variant (``label`` None: the estimator of the first variant)."""
    if not ft:
        return []
    title = "## Contact yaw moment M_FF of wheelset 1: estimate vs truth through the conditioning filter W"
    lines = [
        title + (f" (`{label}`)" if label else ""),
        "",
        f"(after the first {FORCE_SKIP_S:g} s; the estimator sees only the W band of the motion, so "
        "truth is compared through the same W; 'raw' is the unfiltered truth RMS)",
        "",
        "| scenario | kind | correlation | RMS error / RMS truth | RMS truth (W) N m | RMS truth raw N m "
        "| RMS estimate N m |",
        "|---|---|---|---|---|---|---|",
    ]
    for scen, f in sorted(ft.items()):
        lines.append(
            f"| {scen} | {f['kind']} | {_num(f['corr'])} | {_num(f['rms_error_rel'])} | "
            f"{_num(f['rms_true_w'])} | {_num(f['rms_true_raw'])} | {_num(f['rms_est'])} |"
        )
    lines.append("")
    return lines


def _num(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)
