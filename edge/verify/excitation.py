"""The excitation a creep-slope measure needs to tell wet from dry under a full-slope contact law.

A law that keeps Kalker's full creep coefficient at every μ (Polach 1999: ``k_A = k_S = 1``, constant
friction; ``polach1999`` in :mod:`edge.sim.contact_laws`) lets μ act through saturation alone. At small
creepage its wet curve is the dry line, so the slope measure of the assessment reads wet rail as dry
until the creepage is large enough for the curve to bend. This module computes, independently of the
pipeline, what the measure reads under that law for zero-mean Gaussian lateral creepage of RMS σ:

* the wheelset force ``F(ξ) = 2 μ Q (2/π) (ε/(1+ε²) + arctan ε)``, ``ε = (π/4) K ξ / (2 μ Q)``, with
  ``K`` the wheelset's linear creep slope (the vehicle's own dry slope, N per unit creepage) and ``Q``
  the wheel load — the Polach 1999 form summed over the two wheels, so ``F ≈ K ξ`` for small ξ and
  ``|F| → 2 μ Q`` for large ξ;
* the two slopes of ``edge.assess.adhesion`` (``Classifier._slope``): ``k2 = E[F ξ] / E[ξ²]`` and
  ``k4 = E[F ξ³] / E[ξ⁴]``, blended ``k2^(1−β) k4^β`` (β = ``assessment.saturation_weight``);
* their ratio to ``K`` — what the measure over the dry baseline reads — and the creepage RMS σ_min(μ)
  at which that ratio falls to the dry floor. Below σ_min a wet reading under such a law is above the
  floor: the slope cannot say "not dry".

    python -m edge.verify.excitation                 # σ_min table for the documented dry slopes
    python -m edge.verify.excitation --features NPZ [NPZ ...]   # and the dry availability of a gate

Expectations are integrals over the half line (F is odd), by adaptive quadrature in z = ξ/σ with a
break point at the saturation knee; the Gaussian tail beyond 12 σ is below 1e-30 and is dropped.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

# dry slopes of docs/accuracy.md (median measure on the dry LOLO calibration runs, N per unit creepage)
DRY_SLOPE_POLACH1999 = 1.7806e7
DRY_SLOPE_POLACH = 1.243e7
Z_MAX = 12.0  # Gaussian tail beyond this many σ is negligible (< 1e-30)


def polach1999_force(xi: np.ndarray | float, mu: float, wheel_load: float, slope: float) -> np.ndarray:
    """Wheelset lateral creep force (N) of the Polach 1999 law with full Kalker slope ``slope`` (N per
    unit creepage, both wheels) and saturation ``2 μ Q``; odd in ``xi``."""
    sat = 2.0 * mu * wheel_load
    eps = (math.pi / 4.0) * slope * np.asarray(xi, dtype=float) / sat
    return sat * (2.0 / math.pi) * (eps / (1.0 + eps * eps) + np.arctan(eps))


def clipped_force(xi: np.ndarray | float, mu: float, wheel_load: float, slope: float) -> np.ndarray:
    """Wheelset force (N) of the elastic-perfectly-plastic law ``clip(K ξ, ±2 μ Q)``: the largest |F|
    a concave creep law with initial slope at most ``slope`` and saturation ``2 μ Q`` can give at any
    creepage, so its slopes bound every such law's from above (k2 and k4 grow with |F| pointwise)."""
    sat = 2.0 * mu * wheel_load
    return np.clip(slope * np.asarray(xi, dtype=float), -sat, sat)


FORCES = {"polach1999": polach1999_force, "clipped": clipped_force}


def _gauss_moment(g, sigma: float, knee: float) -> float:
    """E[g(ξ)] for ξ ~ N(0, σ²) and an even integrand g (so 2 × the half line)."""
    phi = lambda z: math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)  # noqa: E731
    zk = knee / sigma
    pts = [zk] if 0.0 < zk < Z_MAX else None
    val, _ = quad(
        lambda z: g(z * sigma) * phi(z), 0.0, Z_MAX, points=pts, limit=200, epsabs=0.0, epsrel=1e-10
    )
    return 2.0 * val


def slope_ratio(
    sigma: float,
    mu: float,
    wheel_load: float,
    slope: float,
    saturation_weight: float = 0.25,
    law: str = "polach1999",
) -> dict[str, float]:
    """The assessment's slopes for Gaussian creepage of RMS ``sigma`` under a full-slope law (``law``:
    ``polach1999`` or ``clipped``), each over the law's linear slope: ``k2``, ``k4`` and the blended
    ``measure`` (k2^(1−β) k4^β)."""
    if sigma <= 0.0:
        raise ValueError("sigma must be > 0")
    knee = 2.0 * mu * wheel_load / slope * (4.0 / math.pi if law == "polach1999" else 1.0)  # the bend
    law_force = FORCES[law]
    force = lambda x: float(law_force(x, mu, wheel_load, slope))  # noqa: E731
    k2 = _gauss_moment(lambda x: force(x) * x, sigma, knee) / sigma**2
    k4 = _gauss_moment(lambda x: force(x) * x**3, sigma, knee) / (3.0 * sigma**4)
    beta = saturation_weight
    return {"k2": k2 / slope, "k4": k4 / slope, "measure": (k2 ** (1.0 - beta) * k4**beta) / slope}


def coulomb_slopes(sigma: float, mu: float, wheel_load: float) -> tuple[float, float]:
    """Closed-form k2, k4 (N per unit creepage) of a Coulomb law ``F = 2 μ Q sign ξ``: ``2 μ Q E|ξ| / σ²``
    and ``2 μ Q E|ξ|³ / E ξ⁴``, with E|ξ| = σ √(2/π), E|ξ|³ = 2 σ³ √(2/π), E ξ⁴ = 3 σ⁴."""
    sat = 2.0 * mu * wheel_load
    c = math.sqrt(2.0 / math.pi)
    return sat * c / sigma, sat * 2.0 * c / (3.0 * sigma)


def sigma_min(
    mu: float,
    wheel_load: float,
    slope: float,
    floor: float = 0.75,
    saturation_weight: float = 0.25,
    law: str = "polach1999",
) -> float:
    """Creepage RMS at which the blended measure over the linear slope falls to ``floor`` (the ratio
    falls monotonically with σ). Scales as 2 μ Q / K."""
    x0 = 2.0 * mu * wheel_load / slope  # the law's creepage scale

    def excess(log_scale: float) -> float:
        r = slope_ratio(math.exp(log_scale) * x0, mu, wheel_load, slope, saturation_weight, law)
        return r["measure"] - floor

    return math.exp(brentq(excess, math.log(1e-3), math.log(1e2), xtol=1e-10)) * x0


def _load_features(paths: Sequence[str]) -> dict[str, np.ndarray]:
    """Concatenate feature dumps (``edge.verify.features``), each (law, role, run) kept once."""
    keep = ("law", "role", "run", "mu_true", "xi_rms", "quality", "mm", "f_own_q99")
    cols: dict[str, list[np.ndarray]] = {k: [] for k in keep}
    seen: set[str] = set()
    for p in paths:
        f = np.load(p)
        key = np.char.add(np.char.add(f["law"].astype(str), "/"), np.char.add(f["role"].astype(str), "/"))
        key = np.char.add(key, f["run"].astype(str))
        new = ~np.isin(key, list(seen))
        seen.update(np.unique(key).tolist())
        for k in keep:
            cols[k].append(f[k][new])
    return {k: np.concatenate(v) for k, v in cols.items()}


def gate_report(
    paths: Sequence[str], mu_gate: float = 0.1, floor: float = 0.75, law: str = "polach1999"
) -> str:
    """Markdown: per law, the share of steady dry instants (μ ≥ 0.5) whose creepage RMS is above
    σ_min(μ_gate) for that law's own dry baseline (what a gate "dry only above σ_min" keeps), and, per
    wet run (0.05 ≤ μ < the low threshold), the instants the shipped look-up reads as dry and their
    creepage RMS."""
    from edge.assess.calibration import load_lookup
    from edge.config import load_config
    from edge.verify.features import BARE, derived

    cfg = load_config(None, list(BARE))
    lookup = load_lookup(load_config(None, []))
    if lookup is None:
        raise SystemExit("the shipped look-up (assessment.calibration_file) is missing")
    low = cfg.assessment.classes.low
    q = cfg.vehicle.axle_load / 2.0
    f = _load_features(paths)
    d = derived(f, cfg)
    lines = [
        f"| law | dry baseline (N) | σ_min(μ {mu_gate}) (1e-4) | dry instants | above σ_min (kept dry) |",
        "|---|---|---|---|---|",
    ]
    tot_n = tot_k = 0
    wet_lines = ["", "| law | wet run | μ | read dry % | creepage RMS of those, max (1e-4) | below σ_min |"]
    wet_lines.append("|---|---|---|---|---|---|")
    for name in sorted(set(f["law"].tolist())):
        of = f["law"] == name
        base = d["measure"][of & (f["role"] == "calibration") & d["steady"] & (f["mu_true"] >= 0.5)]
        base = float(np.median(base))
        smin = sigma_min(mu_gate, q, base, floor, cfg.assessment.saturation_weight, law)
        dry = of & d["steady"] & (f["mu_true"] >= 0.5)
        n, k = int(dry.sum()), int((f["xi_rms"][dry] > smin).sum())
        tot_n, tot_k = tot_n + n, tot_k + k
        lines.append(f"| {name} | {base:.4g} | {smin * 1e4:.2f} | {n} | {100.0 * k / n:.1f} % |")
        wet = of & d["steady"] & (f["mu_true"] < low) & (f["mu_true"] >= 0.05)  # wet read dry: unsafe
        read_dry = wet & (lookup(np.nan_to_num(d["s"], nan=0.0)) >= low)
        for run in sorted(set(f["run"][read_dry].tolist())):
            r = f["run"] == run
            x = f["xi_rms"][read_dry & r]
            share = 100.0 * (read_dry & r).sum() / (wet & r).sum()
            mu_run = float(np.median(f["mu_true"][wet & r]))
            wet_lines.append(
                f"| {name} | {run} | {mu_run:g} | {share:.1f} | {x.max() * 1e4:.2f} | "
                f"{100.0 * np.mean(x < smin):.1f} % |"
            )
    lines.append(f"| all | | | {tot_n} | {100.0 * tot_k / tot_n:.1f} % |")
    return "\n".join(lines + wet_lines)


def main(argv: Sequence[str] | None = None) -> int:
    from edge.config import load_config

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--floor", type=float, default=0.75, help="dry floor (measure over the dry slope)")
    ap.add_argument("--gate-mu", type=float, default=0.1, help="--features: μ whose σ_min the gate uses")
    ap.add_argument(
        "--features", nargs="+", metavar="NPZ", help="feature dumps: print the gate's dry availability"
    )
    ap.add_argument("--law", choices=sorted(FORCES), default="polach1999", help="--features: the gate's law")
    args = ap.parse_args(argv)
    cfg = load_config(None, [])
    q = cfg.vehicle.axle_load / 2.0
    beta = cfg.assessment.saturation_weight
    print(f"wheel load Q = {q:.1f} N, saturation_weight = {beta}, dry floor = {args.floor}")
    print(
        f"| law | μ | σ_min, K = {DRY_SLOPE_POLACH1999:.5g} (Polach 1999 runs) "
        f"| K = {DRY_SLOPE_POLACH:.4g} (Polach) |"
    )
    print("|---|---|---|---|")
    for law in FORCES:
        for mu in (0.15, 0.1, 0.072):
            s1 = sigma_min(mu, q, DRY_SLOPE_POLACH1999, args.floor, beta, law)
            s2 = sigma_min(mu, q, DRY_SLOPE_POLACH, args.floor, beta, law)
            print(f"| {law} | {mu} | {s1 * 1e4:.2f}e-4 | {s2 * 1e4:.2f}e-4 |")
    print("measure / K under polach1999, K = 1.7806e7:")
    for mu, sig in (
        (0.1, 1.4e-4),
        (0.072, 1.4e-4),
        (0.072, 1.3e-4),
        (0.072, 2.2e-4),
        (0.1, 2.9e-4),
        (0.1, 3.3e-4),
    ):
        r = slope_ratio(sig, mu, q, DRY_SLOPE_POLACH1999, beta)
        k2, k4, m = r["k2"], r["k4"], r["measure"]
        print(f"  μ {mu}, σ {sig:.1e}: k2 {k2:.3f} k4 {k4:.3f} measure {m:.3f}")
    if args.features:
        print(gate_report(args.features, args.gate_mu, args.floor, args.law))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
