"""Track lateral alignment: synthesised irregularity (ERRI/ORE B176), a smoothed lateral step, sums.

A :class:`TrackProfile` is a lateral alignment ``y_t(x)`` (m, positive to the left) sampled on a uniform
fine grid and evaluated anywhere by linear interpolation; outside its grid it holds the end values (so a
step profile is 0 before and ``size`` after without storing the whole line). Each wheelset evaluates it at
its own position along the track, which gives the wheelset-to-wheelset delay for free.

Irregularity synthesis (physics-facts 4.1, 4.4): ``y(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x +
phi_k)`` with ``S`` one-sided in Omega, phases uniform on [0, 2 pi) from ``np.random.default_rng(seed)``,
and Omega_k restricted to the wavelength band. The cosines sit on the bins of an FFT of the grid's period,
so the sum is evaluated exactly on the grid by one inverse real FFT.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

# ERRI / ORE B176 alignment spectrum constants (physics-facts 4.1): S = A Oc^2 / ((O^2+Or^2)(O^2+Oc^2))
OMEGA_C = 0.8246  # rad/m
OMEGA_R = 0.0206  # rad/m
SPECTRA: dict[str, float] = {
    "erri_low": 2.119e-7,  # m rad, [M] in the facts file
    "erri_high": 6.125e-7,  # m rad, [V] against GENSYS TRC_IPSD
}


def alignment_psd(omega: ArrayLike, spectrum: str = "erri_low") -> FloatArray:
    """One-sided alignment PSD ``S(Omega)`` in m^2/(rad/m) for spatial angular frequency ``omega`` rad/m."""
    if spectrum not in SPECTRA:
        raise ValueError(f"unknown track spectrum {spectrum!r} (have {sorted(SPECTRA)})")
    om2 = np.asarray(omega, dtype=float) ** 2
    return SPECTRA[spectrum] * OMEGA_C**2 / ((om2 + OMEGA_R**2) * (om2 + OMEGA_C**2))


def alignment_rms(spectrum: str = "erri_low", band: tuple[float, float] = (3.0, 70.0)) -> float:
    """RMS (m) of the alignment over the wavelength band, ``sqrt(integral S dOmega)`` (closed form)."""
    lo, hi = 2 * np.pi / max(band), 2 * np.pi / min(band)
    a = SPECTRA[spectrum] * OMEGA_C**2 / (OMEGA_C**2 - OMEGA_R**2)

    def prim(om: float) -> float:  # partial fractions: 1/((w2+r2)(w2+c2)) = (1/(w2+r2) - 1/(w2+c2))/(c2-r2)
        return np.arctan(om / OMEGA_R) / OMEGA_R - np.arctan(om / OMEGA_C) / OMEGA_C

    return float(np.sqrt(a * (prim(hi) - prim(lo))))


@dataclass(frozen=True)
class TrackProfile:
    """Lateral alignment on a uniform grid ``x_start + k*dx``, evaluated by ``np.interp`` (ends held)."""

    x_start: float
    dx: float
    y: FloatArray
    name: str = "track"
    _x: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.dx > 0:
            raise ValueError("TrackProfile.dx must be > 0")
        y = np.ascontiguousarray(self.y, dtype=float)
        if y.ndim != 1 or y.size < 2:
            raise ValueError("TrackProfile.y must be a 1-D array of at least 2 samples")
        if not np.all(np.isfinite(y)):
            raise ValueError("TrackProfile.y contains non-finite values")
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "_x", self.x_start + self.dx * np.arange(y.size))

    @property
    def x_end(self) -> float:
        return float(self._x[-1])

    @property
    def x(self) -> FloatArray:
        return self._x

    def lateral(self, x: ArrayLike) -> FloatArray:
        """Lateral alignment (m) at track position(s) ``x`` (m)."""
        return np.interp(np.asarray(x, dtype=float), self._x, self.y)

    def slope(self, x: ArrayLike) -> FloatArray:
        """Track direction dy_t/dx (rad) at ``x``: the yaw angle of the rails."""
        g = np.gradient(self.y, self.dx)
        return np.interp(np.asarray(x, dtype=float), self._x, g)

    def smooth(self, length: float) -> TrackProfile:
        """Moving average over ``length`` m (removes features shorter than a contact patch can follow)."""
        n = max(1, int(round(length / self.dx)))
        if n <= 1:
            return self
        pad = np.pad(self.y, (n, n), mode="edge")
        kernel = np.ones(n) / n
        ys = np.convolve(pad, kernel, mode="same")[n:-n]
        return TrackProfile(self.x_start, self.dx, ys, name=f"{self.name}~{length:g}m")

    @staticmethod
    def flat() -> TrackProfile:
        """Perfectly aligned track (y_t = 0 everywhere)."""
        return TrackProfile(0.0, 1.0, np.zeros(2), name="flat")


def synthesize_alignment(
    spectrum: str = "erri_low",
    length: float = 5000.0,
    seed: int = 0,
    band: tuple[float, float] = (3.0, 70.0),
    dx: float = 0.05,
    x_start: float = -100.0,
) -> TrackProfile:
    """Random lateral alignment from ``spectrum`` over ``[x_start, x_start + length]`` m.

    Wavelengths outside ``band`` (m) carry no energy. Same seed gives the identical profile.
    ``x_start`` defaults to -100 m so wheelsets behind the car-body centre at x = 0 are on irregular track.
    """
    if spectrum not in SPECTRA:
        raise ValueError(f"unknown track spectrum {spectrum!r} (have {sorted(SPECTRA)})")
    lam_lo, lam_hi = min(band), max(band)
    if not (lam_lo > 2 * dx and lam_hi > lam_lo and length > lam_hi):
        raise ValueError(f"bad band {band} for dx {dx} and length {length}")
    n = int(np.ceil(length / dx)) + 1
    n += n % 2  # even FFT length
    period = n * dx
    k = np.arange(n // 2 + 1)
    omega = 2 * np.pi * k / period
    d_omega = 2 * np.pi / period
    in_band = (omega >= 2 * np.pi / lam_hi) & (omega <= 2 * np.pi / lam_lo)
    amp = np.zeros_like(omega)
    amp[in_band] = np.sqrt(2.0 * alignment_psd(omega[in_band], spectrum) * d_omega)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2 * np.pi, size=omega.size)
    # irfft(c)[j] = (1/n) sum_k c_k e^{i 2 pi k j / n} (Hermitian): c_k = (n/2) amp e^{i phi} gives
    # sum amp cos(omega_k x_j + phi_k) with x_j measured from x_start.
    coeff = 0.5 * n * amp * np.exp(1j * phase)
    y = np.fft.irfft(coeff, n=n)
    return TrackProfile(float(x_start), float(dx), y, name=f"{spectrum}(seed={seed})")


def lateral_step(at: float, size: float = 0.005, ramp: float = 1.0, dx: float = 0.01) -> TrackProfile:
    """A lateral step of ``size`` m at ``at`` m, as a raised-cosine ramp of ``ramp`` m centred on ``at``.

    A mathematically sharp step would demand infinite wheelset acceleration; a 1 m ramp is passed in
    18 ms at 200 km/h, still a step for the 0.5-10 Hz dynamics the estimator looks at.
    """
    if ramp <= 0:
        raise ValueError("lateral_step ramp must be > 0")
    x0 = at - 0.5 * ramp
    n = max(3, int(np.ceil(ramp / dx)) + 1)
    xs = np.linspace(0.0, ramp, n)
    y = size * 0.5 * (1.0 - np.cos(np.pi * xs / ramp))
    return TrackProfile(float(x0), float(xs[1] - xs[0]), y, name=f"step({size * 1e3:g}mm@{at:g}m)")


def combine(*profiles: TrackProfile) -> TrackProfile:
    """Sum of profiles, on a grid spanning all of them at the finest spacing (ends are held)."""
    if not profiles:
        return TrackProfile.flat()
    if len(profiles) == 1:
        return profiles[0]
    x0 = min(p.x_start for p in profiles)
    x1 = max(p.x_end for p in profiles)
    dx = min(p.dx for p in profiles)
    n = int(np.ceil((x1 - x0) / dx)) + 1
    xs = x0 + dx * np.arange(n)
    y = np.zeros(n)
    for p in profiles:
        y += p.lateral(xs)
    return TrackProfile(x0, dx, y, name="+".join(p.name for p in profiles))


def profile_from_function(
    fn: Callable[[FloatArray], FloatArray], x0: float, x1: float, dx: float = 0.05
) -> TrackProfile:
    """Sample an analytic alignment ``fn(x)`` on ``[x0, x1]`` (e.g. a sine for tests)."""
    xs = np.arange(x0, x1 + 0.5 * dx, dx)
    return TrackProfile(float(x0), float(dx), np.asarray(fn(xs), dtype=float), name="function")
