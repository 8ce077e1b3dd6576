"""Creep-force laws from the literature, each with its own contamination model (docs/contact-laws.md).

Every law here is written as a *normalised* saturation function of one wheel: with Kalker's linear force
``F_lin = k_r G a b c_jj s`` (``c_jj`` as in :mod:`edge.sim.contact`, ``k_r`` the law's reduction factor)
and the friction bound ``mu Q`` (``mu`` possibly falling with the slip velocity ``w = s V``),

    |F| = mu Q h(u),     u = F_lin / (mu Q),     h(u) ~ u for small u,  h -> 1 for large u,

and what differs between laws is ``h``, how ``k_r`` and the other parameters follow the friction level
(the *contamination model*: how water, leaves or oil change the curve, not only its top), and whether
friction falls with slip velocity.

Laws (``contact.law`` in a scenario):

* ``polach`` — Polach 2005 (Wear 258: 992-1000); ``edge.sim.contact`` evaluates it. Contamination
  model: k_A, k_S, B interpolated in mu0 between Polach's published dry set (mu0 0.55: k_A 1.0, k_S 0.4,
  B 0.6 s/m) and the condition's set; for ``wet`` that is Polach's wet set at mu0 0.30 (k_A 0.3, k_S 0.1,
  B 0.2), which is exactly the OpenRails straight lines the project's simulator always used.
* ``kalker_she`` — Kalker's linear theory (Kalker 1967 thesis; coefficients Kalker 1990 Table E.3) with a
  reduction factor and the Shen-Hedrick-Elkins saturation (Shen, Hedrick, Elkins 1983, 8th IAVSD,
  Cambridge MA): ``h(u) = u - u^2/3 + u^3/27`` for u < 3, else 1 (the Johnson-Vermeulen cubic). No falling
  friction. Contamination model after Pearce & Rose 1986 (VSD 15 suppl.): the full theoretical
  coefficients while mu >= 0.15, then a reduction factor falling linearly to the condition's value.
* ``fastsim`` — Kalker's simplified theory, FASTSIM (Kalker 1982, VSD 11: 1-13): the contact ellipse cut
  into strips along the rolling direction, a parabolic traction bound, the traction marched from the
  leading edge with flexibility ``L = 8a / (3 C G)`` divided by the reduction factor. Without spin (the
  planar simulator has none) the strip result depends on ``u`` only; it is tabulated once
  (:func:`fastsim_table`) and interpolated. Friction falls with slip velocity as in Polach 2005 with
  fixed A and B (Vollebregt 2014, Wear 314: 87-95, fits measured locomotive curves that way).
  Contamination model: a reduction factor interpolated in mu0 between dry (0.65, the usual FASTSIM
  calibration to measured dry curves) and the condition's value.

Scored only, never calibrated on (``SCORED_ONLY_LAWS``; ``calibrate --laws`` and ``verify --lolo`` keep to
``LAWS``):

* ``polach1999`` — Polach 1999 (VSD 33 suppl.: 728-739), the published original form: Polach 2005's
  function with ``k_A = k_S = 1`` (full Kalker slope) and constant friction; it has no contamination
  model, so mu0 lowers only the saturation, whatever the condition. It is the stiff extreme (Pearce &
  Rose measured reduced coefficients below mu 0.15): a check that the shipped look-up, fitted on the three
  laws above, does not read a law that keeps its slope at low mu as dry.

Conditions: ``wet`` (water), ``leaves`` (crushed leaf layer), ``oil`` (lubricant / grease). A scenario's
mu profile still says where the rail is dry and where it is contaminated; the condition says what the
contaminant does to the curve below the dry level.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

LAWS = ("polach", "kalker_she", "fastsim")  # the laws look-ups are fitted on
SCORED_ONLY_LAWS = ("polach1999",)  # simulated and scored, never fitted on (docs/accuracy.md)
ALL_LAWS = LAWS + SCORED_ONLY_LAWS
CONDITIONS = ("wet", "leaves", "oil")
LawName = Literal["polach", "kalker_she", "fastsim"]
ConditionName = Literal["wet", "leaves", "oil"]

# ------------------------------------------------------------------------------------------------
# Contamination models: anchor points (mu0, parameters...) interpolated linearly in mu0, held constant
# beyond the first and last anchor. Each anchor's source is in docs/contact-laws.md.

# Polach 2005: (mu0, k_A, k_S, B s/m); A = 0.4 throughout (Polach's value for both published sets).
POLACH_DRY = (0.55, 1.0, 0.4, 0.6)  # Polach 2005, dry
# above 0.55 the OpenRails lines (k_S = 1.2 mu0 - 0.26, B = 1.6 mu0 - 0.28, k_A capped at 1) go on
POLACH_ABOVE_DRY = (1.0, 1.0, 0.94, 1.32)
POLACH_ANCHORS: dict[str, tuple[tuple[float, float, float, float], ...]] = {
    # Polach 2005 wet set at 0.30; below it the wet set is held (the OpenRails floors)
    "wet": ((0.30, 0.3, 0.1, 0.2), POLACH_DRY, POLACH_ABOVE_DRY),
    # leaves: the layer lowers the initial slope further than water (Arias-Cuevas et al. 2010 twin-disc,
    # creep curves of leaf layers markedly flatter than wet ones); the low-mu set is a modelling choice
    "leaves": ((0.05, 0.12, 0.04, 0.1), (0.30, 0.3, 0.1, 0.2), POLACH_DRY, POLACH_ABOVE_DRY),
    # oil: a thin boundary film, curve shape close to wet at its own level (modelling choice)
    "oil": ((0.08, 0.25, 0.08, 0.15), (0.30, 0.3, 0.1, 0.2), POLACH_DRY, POLACH_ABOVE_DRY),
}
POLACH_A = 0.4

# Kalker + SHE: (mu0, reduction factor k_r); full coefficients while mu >= 0.15 (Pearce & Rose 1986)
SHE_ANCHORS: dict[str, tuple[tuple[float, float], ...]] = {
    "wet": ((0.05, 0.35), (0.15, 1.0)),
    "leaves": ((0.04, 0.15), (0.15, 1.0)),
    "oil": ((0.05, 0.5), (0.15, 1.0)),
}

# FASTSIM: (mu0, reduction factor k_r); falling friction with fixed A, B
FASTSIM_DRY = (0.55, 0.65)
FASTSIM_ANCHORS: dict[str, tuple[tuple[float, float], ...]] = {
    "wet": ((0.05, 0.25), (0.30, 0.45), FASTSIM_DRY),
    "leaves": ((0.04, 0.1), (0.30, 0.4), FASTSIM_DRY),
    "oil": ((0.05, 0.3), (0.30, 0.5), FASTSIM_DRY),
}
FASTSIM_A = 0.5  # mu_inf / mu0
FASTSIM_B = 0.3  # s/m


def _interp_anchors(mu0: FloatArray, anchors: tuple[tuple[float, ...], ...], column: int) -> FloatArray:
    xs = np.array([a[0] for a in anchors])
    ys = np.array([a[column] for a in anchors])
    return np.interp(mu0, xs, ys)


# ------------------------------------------------------------------------------------------------
# Saturation functions


def she_saturation(u: ArrayLike) -> FloatArray:
    """Shen-Hedrick-Elkins: ``u - u^2/3 + u^3/27`` for 0 <= u < 3, 1 beyond (u = F_lin / (mu Q))."""
    u = np.minimum(np.abs(np.asarray(u, dtype=float)), 3.0)
    return u * (1.0 - u / 3.0 + u * u / 27.0)


def fastsim_force(u: float, n_strips: int = 60, n_elements: int = 60) -> float:
    """FASTSIM total force / (mu Q) for pure creepage with normalised linear force ``u`` (Kalker 1982).

    Unit ellipse (a = b = 1; without spin the normalised result does not depend on a/b), parabolic
    traction bound ``g = (2/pi) (1 - x^2 - y^2)`` (integrates to 1 = mu Q). In the adhesion zone the
    traction grows by ``xi / L`` per unit length from the leading edge; ``xi / L = 3 u / 8`` makes the
    unsaturated total ``8 a^2 b xi / (3 L) = u``. Each element takes the mid-point traction.
    """
    k = 3.0 * float(u) / 8.0
    dy = 2.0 / n_strips
    y = -1.0 + (np.arange(n_strips) + 0.5) * dy
    ay = np.sqrt(1.0 - y * y)  # strip half-lengths
    dx = 2.0 * ay / n_elements
    p = np.zeros(n_strips)
    total = 0.0
    # march every strip from its leading edge: elastic increment, then the traction bound
    for i in range(n_elements):
        x = ay - (i + 0.5) * dx
        bound = (2.0 / np.pi) * (1.0 - x * x - y * y)
        p = np.minimum(p + k * dx, bound)
        total += float(np.sum(p * dx)) * dy
    return total


@lru_cache(maxsize=4)
def fastsim_table(n: int = 241) -> tuple[FloatArray, FloatArray]:
    """(u, h(u)) tabulated from :func:`fastsim_force` on a grid 0 .. 6 (h = 1 beyond)."""
    u = np.concatenate(([0.0], np.geomspace(1e-3, 6.0, n - 1)))
    h = np.array([fastsim_force(x, 80, 80) for x in u])
    # the discretisation leaves the small-u slope a hair off 1; pin it to the exact linear limit
    h[1:] *= np.where(u[1:] < 1e-2, u[1:] / np.maximum(h[1:], 1e-300), 1.0)
    return u, np.minimum(h, 1.0)


def fastsim_saturation(u: ArrayLike) -> FloatArray:
    """h(u) of FASTSIM by interpolation of :func:`fastsim_table`."""
    grid, h = fastsim_table()
    return np.interp(np.abs(np.asarray(u, dtype=float)), grid, h, right=1.0)


# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LawParameters:
    """Per-position parameters of a law: reduction/shape parameters p1, p2 and the falling friction
    ``mu = mu0 ((1 - A) exp(-B w) + A)``."""

    p1: FloatArray  # polach: k_A; kalker_she / fastsim: reduction factor k_r
    p2: FloatArray  # polach: k_S; others: unused (0)
    a_ratio: FloatArray
    b: FloatArray  # s/m


def law_parameters(law: str, condition: str, mu0: ArrayLike) -> LawParameters:
    """The contamination model of ``law`` under ``condition`` at friction level(s) ``mu0``."""
    mu0 = np.asarray(mu0, dtype=float)
    if condition not in CONDITIONS:
        raise ValueError(f"unknown contact condition {condition!r} (one of {', '.join(CONDITIONS)})")
    zero = np.zeros_like(mu0)
    if law == "polach":
        anchors = POLACH_ANCHORS[condition]
        return LawParameters(
            _interp_anchors(mu0, anchors, 1),
            _interp_anchors(mu0, anchors, 2),
            np.full_like(mu0, POLACH_A),
            _interp_anchors(mu0, anchors, 3),
        )
    if law == "kalker_she":
        return LawParameters(_interp_anchors(mu0, SHE_ANCHORS[condition], 1), zero, np.ones_like(mu0), zero)
    if law == "fastsim":
        return LawParameters(
            _interp_anchors(mu0, FASTSIM_ANCHORS[condition], 1),
            zero,
            np.full_like(mu0, FASTSIM_A),
            np.full_like(mu0, FASTSIM_B),
        )
    if law == "polach1999":
        # Polach 1999: k_A = k_S = 1, constant friction (A = 1, B = 0), no contamination model
        one = np.ones_like(mu0)
        return LawParameters(one, one.copy(), one.copy(), zero)
    raise ValueError(f"unknown contact law {law!r} (one of {', '.join(ALL_LAWS)})")


def normalised_force(law: str, eps: FloatArray, p1: FloatArray, p2: FloatArray) -> FloatArray:
    """|F| / (mu Q) of one wheel from Polach's ``eps = G pi a b c_jj s / (4 Q mu)`` (so that
    ``u = k_r F_lin/(mu Q) = k_r 4 eps / pi``)."""
    if law in ("polach", "polach1999"):
        kae = p1 * eps
        return (2.0 / np.pi) * (kae / (1.0 + kae * kae) + np.arctan(p2 * eps))
    u = p1 * (4.0 / np.pi) * eps
    if law == "kalker_she":
        return she_saturation(u)
    if law == "fastsim":
        return fastsim_saturation(u)
    raise ValueError(f"unknown contact law {law!r}")


def slope_factor(law: str, condition: str, mu0: ArrayLike) -> FloatArray:
    """Initial creep slope of the law as a fraction of Kalker's full linear coefficient."""
    p = law_parameters(law, condition, mu0)
    if law in ("polach", "polach1999"):
        return 0.5 * (p.p1 + p.p2)
    return p.p1
