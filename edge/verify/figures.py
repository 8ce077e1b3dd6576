"""The paper's Figures 2-4 from verification outcomes (matplotlib, Agg backend, PNG).

* Figure 2 — recorded (simulator truth) vs estimated contact yaw moment M_FF of wheelset 1 around
  the 5 mm lateral step on smooth track, at dry and at low adhesion.
* Figure 3 — 5 s moving RMS of recorded vs estimated M_FF on irregular track at the three levels.
* Figure 4 — estimated μ of wheelset 1 through the adhesion steps, one line per variant, with the
  true μ dashed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display on a gateway or in CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from edge.verify import metrics as m  # noqa: E402
from edge.verify.suite import RunOutcome  # noqa: E402

# The paper's three levels (Figure 3) and a tolerance for picking runs at them.
_FIG3_LEVELS = (0.56, 0.072, 0.038)
_DPI = 110
PAPER_WINDOW_S = 5.0  # the paper's moving-RMS window (Figure 3)
_FIG2_SKIP = 2.0  # s at the start of the Figure 2 runs not drawn (estimator start-up)


def _save(fig, path: Path) -> str:
    # A fixed metadata set keeps the PNG bytes independent of the matplotlib build date.
    fig.savefig(path, dpi=_DPI, metadata={"Software": None})
    plt.close(fig)
    return str(path)


def figure2(outcomes: Sequence[RunOutcome], out_dir: Path) -> str | None:
    runs = [o for o in outcomes if o.kind == "force" and o.fig]
    if not runs:
        return None
    runs = sorted(runs, key=lambda o: -o.base_mu)[:2]
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 3.2 * len(runs)), squeeze=False)
    for ax, o in zip(axes[:, 0], runs, strict=True):
        t = o.fig["t"] - o.fig["t"][0]
        sel = t >= _FIG2_SKIP  # past the filters' start-up, so the step response is what one sees
        ax.plot(
            t[sel],
            o.fig["yaw_moment_true"][sel] / 1e3,
            "-",
            color="0.6",
            lw=0.8,
            label="recorded (simulator), raw",
        )
        ax.plot(
            t[sel],
            o.fig["yaw_moment_true_w"][sel] / 1e3,
            "k-",
            lw=1.2,
            label="recorded, through the estimator's band W",
        )
        ax.plot(t[sel], o.fig["yaw_moment_est"][sel] / 1e3, "r--", lw=1.0, label="estimated")
        ax.set_title(f"{o.scenario}: μ = {o.base_mu}")
        ax.set_ylabel("M_FF, kN m")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time, s")
    fig.suptitle("Figure 2: contact yaw moment, 5 mm lateral step, wheelset 1")
    fig.tight_layout()
    return _save(fig, out_dir / "figure2_step_moment.png")


def figure3(outcomes: Sequence[RunOutcome], out_dir: Path, window: float) -> str | None:
    picks = []
    for level in _FIG3_LEVELS:
        cand = [o for o in outcomes if o.kind == "constant" and o.fig and abs(o.base_mu - level) < 1e-6]
        if cand:
            # the paper's conditions where the suite has them: nominal vehicle, highest speed (200 km/h)
            picks.append(sorted(cand, key=lambda o: (o.vehicle_overrides, -round(o.speed, 1), o.file))[0])
    if not picks:
        return None
    fig, ax = plt.subplots(figsize=(8, 4.6))
    colours = ["tab:blue", "tab:orange", "tab:red"]
    for o, c in zip(picks, colours, strict=False):
        t = o.fig["t"] - o.fig["t"][0]
        dt = float(np.median(np.diff(o.fig["t"]))) if t.size > 1 else 0.005
        n = max(1, int(round(window / dt)))
        sel = t >= window  # only where the window is full
        ax.plot(
            t[sel],
            m.moving_rms(o.fig["yaw_moment_true_w"], n)[sel] / 1e3,
            "-",
            color=c,
            lw=1.2,
            label=f"recorded (band W) μ = {o.base_mu}",
        )
        ax.plot(
            t[sel],
            m.moving_rms(o.fig["yaw_moment_est"], n)[sel] / 1e3,
            "--",
            color=c,
            lw=1.0,
            label=f"estimated μ = {o.base_mu}",
        )
    ax.set_xlabel("time, s")
    ax.set_ylabel(f"{window:g} s RMS of M_FF, kN m")
    ax.set_title(
        "Figure 3: moving RMS of recorded and estimated contact yaw moment, wheelset 1\n"
        + "\n".join(o.scenario for o in picks),
        fontsize=8,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    return _save(fig, out_dir / "figure3_rms_moment.png")


def figure4(outcomes: Sequence[RunOutcome], out_dir: Path, variants: Sequence[str]) -> str | None:
    steps = [o for o in outcomes if o.kind == "steps" and 1 in o.traces]
    files = sorted({o.file for o in steps})
    if not files:
        return None
    # One run per distinct lowest μ (the paper's two cases: dry->low, dry->very low), lowest first.
    by_file = {f: [o for o in steps if o.file == f] for f in files}
    first_by_low: dict[float, str] = {}
    # per level prefer the run that also steps back up (most changes), then the file name
    for f in sorted(files, key=lambda f: (-len(by_file[f][0].changes), f)):
        lo = round(min((c.mu_after for c in by_file[f][0].changes), default=1.0), 6)
        first_by_low.setdefault(lo, f)
    picked = [first_by_low[lo] for lo in sorted(first_by_low, reverse=True)][-2:]
    fig, axes = plt.subplots(len(picked), 1, figsize=(8, 3.2 * len(picked)), squeeze=False)
    styles = ["tab:blue", "tab:green", "tab:purple", "tab:olive", "tab:cyan"]
    for ax, f in zip(axes[:, 0], picked, strict=True):
        runs = {o.variant: o for o in by_file[f]}
        first = next(iter(runs.values()))
        tr0 = first.traces[1]
        t0 = tr0.t[0]
        ax.plot(tr0.t - t0, tr0.mu_true, "k--", lw=1.2, label="true μ")
        for v, c in zip(variants, styles, strict=False):
            if v in runs:
                tr = runs[v].traces[1]
                ax.plot(tr.t - t0, tr.mu_est, "-", color=c, lw=1.0, label=f"estimate ({v})")
        ax.set_yscale("log")
        ax.set_ylim(0.01, 1.2)
        ax.set_ylabel("μ")
        ax.set_title(first.scenario, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("time, s")
    fig.suptitle("Figure 4: adhesion estimate through steps (wheelset 1); dashed: true level")
    fig.tight_layout()
    return _save(fig, out_dir / "figure4_adhesion_steps.png")


def draw_all(
    outcomes: Sequence[RunOutcome],
    out_dir: str | Path,
    variants: Sequence[str],
    window: float = PAPER_WINDOW_S,
) -> list[str]:
    """Figures 2-4; Figure 3 uses the paper's 5 s window; Figure 4 draws the first two variants (the
    paper's method and ours: more lines make it unreadable; every variant's numbers are in the report)."""
    out_dir = Path(out_dir)
    first = [o for o in outcomes if o.variant == variants[0]]
    made = [
        figure2(first, out_dir),
        figure3(first, out_dir, window),
        figure4(outcomes, out_dir, list(variants)[:2]),
    ]
    return [p for p in made if p]
