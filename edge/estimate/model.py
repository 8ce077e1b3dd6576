"""Linear plan-view wheelset model of the paper (eqs 1-9), augmented with the contact force states.

Continuous model of one wheelset elastically coupled to its bogie frame through the primary suspension:

    m  y_w''   = F_FF + F_sy                                                      (eq 1, with eq 3)
    I  psi_w'' = M_FF + M_sy                                                      (eq 2, eq 4; I yaw inertia)
    F_sy = 2 k_y (y_b + a psi_b - y_w) [+ 2 c_y (y_b' + a psi_b' - y_w')]         (eq 5)
    M_sy = 2 k_x d^2 (psi_b - psi_w)   [+ 2 c_x d^2 (psi_b' - psi_w')]           (eq 6)

with ``a`` the wheelset's longitudinal position in the bogie (+semi_wheelbase for the leading wheelset
1/3, -semi_wheelbase for 2/4), ``d`` the primary lateral semi-spacing (the paper's l_axlebox), ``k_x``,
``k_y`` the per-axlebox primary stiffnesses. Mapping to the paper's symbols: 2k_y -> 2*primary.ky,
2(k_x + k_bx) l_axlebox^2 -> 2*primary.kx*d^2, k_by = 0 (the benchmark vehicle has no separate bush,
physics-facts 3.1), and the paper's ``psi_b l_bush`` lever arm of the first term of eq 5 is ``a psi_b``.
Damping is included when ``cfg.estimator.include_damping`` (the paper neglects it).

F_FF and M_FF (total lateral contact force and yaw moment, creep + gravitational stiffness + flange) are
augmented states driven by white noise (random walk), so the filter attributes the "left-over" of the
force balance to them.

    X = [y_w, y_w', psi_w, psi_w', F_FF, M_FF]        (eq 8)
    U = [y_b, y_b', psi_b, psi_b']                    (eq 9: bogie-centre motion, absolute)
    Z = [y_w'', psi_w', y_w, psi_w]                   (what the inertial boxes give after conditioning)

The lateral acceleration has direct feed-through (y_w'' = (F_FF + F_sy)/m), hence ``D``.

Discretisation is exact for the chosen input hold: zero-order hold (``hold="zoh"``, the textbook form
x[k+1] = F x[k] + G u[k]) or first-order (triangle) hold (``hold="foh"``, inputs linear between samples:
x[k+1] = F x[k] + G u[k] + G1 u[k+1]), both from one matrix exponential of an augmented matrix; the
process-noise covariance of the sampled system is computed exactly by Van Loan's method.

Or, ``hold="tustin"`` (selected by ``estimator.tuning.discretisation: tustin``, which overrides the
caller's hold), the trapezoidal rule x[k+1] - x[k] = dt/2 (A (x[k+1] + x[k]) + B (u[k+1] + u[k])):
F = (I - A dt/2)^-1 (I + A dt/2), G = G1 = (I - A dt/2)^-1 B dt/2, with the physical state kept (so H, D
are unchanged). This is the bilinear transform that :mod:`edge.estimate.conditioning` uses for its integrators
and differentiator (angle = W/s of the rate, displacement = W/s^2 of the acceleration, yaw acceleration
= W s of the rate): the conditioned signals satisfy the trapezoidal relations between each other
exactly, not the matrix-exponential ones. The stiff primary yaw mode makes the difference large at very
low adhesion: with the noise-free boxes' filter and the half-sample lag of the force states accounted
for, the yaw-moment error at mu 0.038 is 31 % (exact) against 6 % (tustin); dry the exact form is the
better one (3 % against 3.5 %) and the ``paper`` assessment's dry reading rests on it, so it stays the
default (docs/sensors.md). What is left is the frequency warping common to both,
tan(pi f / fs) / (pi f / fs) - 1 (0.8 % at 10 Hz, 1.9 % at 15 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from edge.config import EstimatorTuning, VehicleParams
from edge.estimate import design_cache

STATE_NAMES = ("y_w", "vy_w", "psi_w", "r_w", "F_FF", "M_FF")
INPUT_NAMES = ("y_b", "vy_b", "psi_b", "r_b")
MEAS_NAMES = ("ay_w", "r_w", "y_w", "psi_w")
MEAS_NAMES_YAW_ACC = (*MEAS_NAMES, "yaw_acc_w")  # with the measured yaw acceleration (see continuous_model)
I_F = 4  # index of F_FF in the state
I_M = 5  # index of M_FF in the state


@dataclass(frozen=True)
class ContinuousModel:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Qc: np.ndarray  # continuous white-noise intensity on the states (spectral density)
    R: np.ndarray  # measurement noise covariance per sample
    lever: float  # a: wheelset position in its bogie (m)


@dataclass(frozen=True)
class DiscreteModel:
    """x[k+1] = F x[k] + G u[k] + G1 u[k+1] + w[k];   z[k] = H x[k] + D u[k] + v[k].

    ``G1`` is zero for a zero-order hold. ``Q = cov(w)``, ``R = cov(v)``.
    """

    F: np.ndarray
    G: np.ndarray
    H: np.ndarray
    D: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    dt: float
    G1: np.ndarray | None = None
    state_names: tuple[str, ...] = STATE_NAMES
    input_names: tuple[str, ...] = INPUT_NAMES
    meas_names: tuple[str, ...] = MEAS_NAMES
    hold: str = field(default="zoh")

    def __post_init__(self) -> None:
        n = self.F.shape[0] if self.F.ndim == 2 else -1
        if self.F.ndim != 2 or self.F.shape != (n, n):
            raise ValueError(f"F must be square, got shape {self.F.shape}")
        if self.G.ndim != 2 or self.G.shape[0] != n:
            raise ValueError(f"G must be ({n}, m), got {self.G.shape}")
        m = self.G.shape[1]
        if self.G1 is None:
            object.__setattr__(self, "G1", np.zeros_like(self.G))
        elif self.G1.shape != self.G.shape:
            raise ValueError(f"G1 must have the shape of G {self.G.shape}, got {self.G1.shape}")
        if self.H.ndim != 2 or self.H.shape[1] != n:
            raise ValueError(f"H must be (p, {n}), got {self.H.shape}")
        p = self.H.shape[0]
        if self.D.shape != (p, m):
            raise ValueError(f"D must be ({p}, {m}), got {self.D.shape}")
        if self.Q.shape != (n, n):
            raise ValueError(f"Q must be ({n}, {n}), got {self.Q.shape}")
        if self.R.shape != (p, p):
            raise ValueError(f"R must be ({p}, {p}), got {self.R.shape}")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive number, got {self.dt}")
        for name in ("F", "G", "H", "D", "Q", "R"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} has non-finite entries")
        if len(self.state_names) != n:
            raise ValueError(f"state_names must have {n} names")

    @property
    def n(self) -> int:
        return self.F.shape[0]


def wheelset_lever(vehicle: VehicleParams, wheelset: int) -> float:
    """Longitudinal position of ``wheelset`` in its bogie: +b for the leading one (1, 3), -b otherwise."""
    b = vehicle.bogie.semi_wheelbase
    return b if wheelset % 2 == 1 else -b


def continuous_model(
    vehicle: VehicleParams,
    wheelset: int,
    tuning: EstimatorTuning,
    *,
    include_damping: bool = True,
    yaw_acceleration_noise: float | None = None,
) -> ContinuousModel:
    """Matrices of eqs 1-9 for ``wheelset`` (1..4) from the vehicle parameters.

    ``yaw_acceleration_noise`` (rad/s^2, measurement sd): add a 5th measurement, the wheelset's yaw
    acceleration psi_w'' = (M_FF + M_sy)/I with direct feed-through (as the lateral acceleration has for
    F_FF). The conditioning's band-limited differentiator (bilinear W s of the gyro rate) has no phase
    error, so M_FF is then pinned at each tick instead of being inferred from the next sample's rate: that
    removes the half-sample lag that is the estimator's noise-free moment floor (docs/sensors.md).
    """
    m = vehicle.wheelset.mass
    inertia = vehicle.wheelset.yaw_inertia
    p = vehicle.primary
    d2 = p.semi_spacing**2
    a = wheelset_lever(vehicle, wheelset)
    ky2 = 2.0 * p.ky  # two axleboxes
    kpsi = 2.0 * p.kx * d2  # primary yaw stiffness (longitudinal springs at +-d)
    cy2 = 2.0 * p.cy if include_damping else 0.0
    cpsi = 2.0 * p.cx * d2 if include_damping else 0.0

    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, :] = [-ky2 / m, -cy2 / m, 0.0, 0.0, 1.0 / m, 0.0]
    A[2, 3] = 1.0
    A[3, :] = [0.0, 0.0, -kpsi / inertia, -cpsi / inertia, 0.0, 1.0 / inertia]
    B = np.zeros((6, 4))
    # bogie lateral displacement at the wheelset is y_b + a psi_b (small angles)
    B[1, :] = [ky2 / m, cy2 / m, ky2 * a / m, cy2 * a / m]
    B[3, :] = [0.0, 0.0, kpsi / inertia, cpsi / inertia]
    p_meas = 4 if yaw_acceleration_noise is None else 5
    C = np.zeros((p_meas, 6))
    C[0, :] = A[1, :]  # lateral acceleration = (F_FF + F_sy)/m
    C[1, 3] = 1.0
    C[2, 0] = 1.0
    C[3, 2] = 1.0
    D = np.zeros((p_meas, 4))
    D[0, :] = B[1, :]
    if yaw_acceleration_noise is not None:
        C[4, :] = A[3, :]  # yaw acceleration = (M_FF + M_sy)/I
        D[4, :] = B[3, :]
    qm = tuning.motion_noise
    # motion noise enters the accelerations: m/s^2/sqrt(Hz) on y'' and the same number in rad/s^2 on psi''
    Qc = np.diag([0.0, qm**2, 0.0, qm**2, tuning.force_noise**2, tuning.moment_noise**2])
    sd = [tuning.accel_noise, tuning.rate_noise, tuning.displacement_noise, tuning.angle_noise]
    if yaw_acceleration_noise is not None:
        sd.append(yaw_acceleration_noise)
    R = np.diag(np.square(sd))
    return ContinuousModel(A=A, B=B, C=C, D=D, Qc=Qc, R=R, lever=a)


Hold = Literal["zoh", "foh", "tustin"]


def expm(M: np.ndarray) -> np.ndarray:
    """``scipy.linalg.expm(M)``: ``scipy.linalg`` is imported only when the design cache
    (:mod:`edge.estimate.design_cache`) does not already hold the result for exactly this ``M``."""

    def compute() -> tuple[np.ndarray]:
        from scipy.linalg import expm as scipy_expm

        return (scipy_expm(M),)

    return design_cache.cached("expm", [M], compute, [("E", M.dtype.str, M.shape)])[0]


def discretize(cm: ContinuousModel, dt: float, *, hold: Hold = "zoh") -> DiscreteModel:
    """Sampled model at step ``dt``: exact for a zero/first-order input hold (matrix exponential of an
    augmented matrix) or trapezoidal (``"tustin"``, matched to the conditioning's bilinear filters);
    the process noise by Van Loan's method in every case."""
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be positive, got {dt}")
    n, m = cm.B.shape
    if hold == "tustin":
        left = np.eye(n) - cm.A * (dt / 2)
        F = np.linalg.solve(left, np.eye(n) + cm.A * (dt / 2))
        G = np.linalg.solve(left, cm.B * (dt / 2))
        G1 = G.copy()
    elif hold == "zoh":
        # expm([[A, B], [0, 0]] dt) = [[Phi, Gamma0], [0, I]]
        M = np.zeros((n + m, n + m))
        M[:n, :n] = cm.A * dt
        M[:n, n:] = cm.B * dt
        E = expm(M)
        F = E[:n, :n]
        G = E[:n, n:]
        G1 = np.zeros_like(G)
    elif hold == "foh":
        # u(t) = u_k + (t - t_k)/dt (u_{k+1} - u_k).  expm([[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]) has
        # blocks Phi, Gamma0 = int_0^dt e^{A s} ds B and Gamma1 = (1/dt) int_0^dt e^{A (dt - s)} s ds B.
        M = np.zeros((n + 2 * m, n + 2 * m))
        M[:n, :n] = cm.A * dt
        M[:n, n : n + m] = cm.B * dt
        M[n : n + m, n + m :] = np.eye(m)
        E = expm(M)
        F = E[:n, :n]
        gamma0 = E[:n, n : n + m]
        gamma1 = E[:n, n + m :]
        G = gamma0 - gamma1
        G1 = gamma1
    else:
        raise ValueError(f"hold must be 'zoh', 'foh' or 'tustin', got {hold!r}")
    # Van Loan: expm([[-A, Qc], [0, A^T]] dt) = [[., Phi^-1 Qd], [0, Phi^T]]
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n] = -cm.A * dt
    V[:n, n:] = cm.Qc * dt
    V[n:, n:] = cm.A.T * dt
    EV = expm(V)
    Phi_T = EV[n:, n:]
    Qd = Phi_T.T @ EV[:n, n:]
    Qd = 0.5 * (Qd + Qd.T)
    names = MEAS_NAMES if cm.C.shape[0] == 4 else MEAS_NAMES_YAW_ACC
    return DiscreteModel(
        F=F, G=G, G1=G1, H=cm.C.copy(), D=cm.D.copy(), Q=Qd, R=cm.R.copy(), dt=dt, hold=hold, meas_names=names
    )


def wheelset_model(
    vehicle: VehicleParams,
    wheelset: int,
    tuning: EstimatorTuning,
    dt: float,
    *,
    include_damping: bool = True,
    hold: Hold = "zoh",
    yaw_acceleration_noise: float | None = None,
) -> DiscreteModel:
    """Convenience: continuous model of ``wheelset`` discretised at ``dt``.

    ``tuning.discretisation == "tustin"`` selects the trapezoidal form whatever ``hold`` says (it is the
    form the conditioning's filters obey); ``"exact"`` keeps ``hold``.
    """
    if getattr(tuning, "discretisation", "exact") == "tustin":
        hold = "tustin"
    cm = continuous_model(
        vehicle,
        wheelset,
        tuning,
        include_damping=include_damping,
        yaw_acceleration_noise=yaw_acceleration_noise,
    )
    return discretize(cm, dt, hold=hold)
