"""Kalman filter numerics: textbook predict/update, steady-state gain, and a fast constant-gain filter.

Model (see :mod:`edge.estimate.model`):
x[k] = F x[k-1] + G u[k-1] + G1 u[k] + w,   z[k] = H x[k] + D u[k] + v.

The fast path runs the steady-state (constant-gain) filter over a whole segment at once. With
A_cl = (I - K H) F the filter is the linear recursion

    x[k] = A_cl x[k-1] + b[k],    b[k] = (I - K H)(G u[k-1] + G1 u[k]) + K (z[k] - D u[k]),

which is diagonalised once, A_cl = V diag(lam) V^-1, and run as one first-order complex IIR per mode
(:func:`edge.estimate.iir.first_order`: scipy's ``lfilter`` kernel per mode, loaded without
``scipy.signal``; a
bit-identical numpy loop over all modes when the kernel cannot be loaded). The mode's state is carried
between calls, so any split of the samples gives the same result (to rounding). :func:`run_reference` is
the per-step implementation it is tested against.

Both constant-gain filters (:class:`ConstantGainFilter`, :class:`StackedConstantGain`) can run the same
arithmetic as one compiled kernel (``ae_kalman_stacked_run`` in ``edge/kernels/src/kalman.c``,
docs/kernels-kalman.md), chosen once at construction by :func:`edge.kernels.wanted`; the numpy code
stays as the reference it is tested against.
"""

from __future__ import annotations

import numpy as np

import edge.kernels as kernels
from edge.estimate import design_cache
from edge.estimate.iir import first_order, first_order_lfilter
from edge.estimate.model import DiscreteModel

# scipy.linalg is imported when first needed (0.25-0.85 s at start-up otherwise): the design's results
# come from the design cache when it holds them (:mod:`edge.estimate.design_cache`)


def cho_factor(a: np.ndarray):
    """``scipy.linalg.cho_factor``, imported on first use."""
    from scipy.linalg import cho_factor as scipy_cho_factor

    return scipy_cho_factor(a)


def cho_solve(c_and_lower, b: np.ndarray) -> np.ndarray:
    """``scipy.linalg.cho_solve``, imported on first use."""
    from scipy.linalg import cho_solve as scipy_cho_solve

    return scipy_cho_solve(c_and_lower, b)


def solve_discrete_are(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``scipy.linalg.solve_discrete_are``, imported on first use."""
    from scipy.linalg import solve_discrete_are as scipy_dare

    return scipy_dare(a, b, q, r)


def matrix_balance(A: np.ndarray, permute: bool = True, scale: bool = True, separate: bool = False):
    """``scipy.linalg.matrix_balance``, imported on first use; the ``separate=True`` form (the one the
    design uses) through the design cache."""

    def compute():
        from scipy.linalg import matrix_balance as scipy_balance

        return scipy_balance(A, permute=permute, scale=scale, separate=separate)

    if not separate:
        return compute()

    def compute_flat() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        B, (sc, perm) = compute()
        return B, sc, perm

    n = A.shape[0]
    spec = [("B", A.dtype.str, A.shape), ("scale", A.dtype.str, (n,)), ("perm", np.dtype(np.intp).str, (n,))]
    B, sc, perm = design_cache.cached(f"matrix_balance-p{int(permute)}s{int(scale)}", [A], compute_flat, spec)
    return B, (sc, perm)


def predict(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray, Bu: np.ndarray | None = None):
    """Time update. Returns (x_prior, P_prior)."""
    x = F @ x  # x- = F x
    if Bu is not None:
        x = x + Bu  # x- += G u[k-1] + G1 u[k]
    P = F @ P @ F.T + Q  # P- = F P F^T + Q
    return x, P


def update(
    x: np.ndarray,
    P: np.ndarray,
    z: np.ndarray,
    H: np.ndarray,
    R: np.ndarray,
    Du: np.ndarray | None = None,
):
    """Measurement update (Joseph form). Returns (x_post, P_post, innovation, K)."""
    zhat = H @ x if Du is None else H @ x + Du  # z^ = H x- + D u
    y = z - zhat  # innovation
    PHt = P @ H.T
    S = H @ PHt + R  # S = H P- H^T + R
    c = cho_factor(S)
    K = cho_solve(c, PHt.T).T  # K = P- H^T S^-1   (S symmetric positive definite)
    x = x + K @ y  # x+ = x- + K y
    IKH = np.eye(P.shape[0]) - K @ H
    P = IKH @ P @ IKH.T + K @ R @ K.T  # Joseph form keeps P symmetric positive
    return x, P, y, K


def steady_state(dm: DiscreteModel) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state prior covariance P- (discrete Riccati equation) and gain K = P- H^T (H P- H^T + R)^-1;
    from the design cache when it holds them for exactly these F, H, Q, R."""
    n, p = dm.n, dm.H.shape[0]
    f8 = np.dtype(float).str
    spec = [("P", f8, (n, n)), ("K", f8, (n, p))]
    P, K = design_cache.cached("steady_state", [dm.F, dm.H, dm.Q, dm.R], lambda: _steady_state(dm), spec)
    return P, K


def _steady_state(dm: DiscreteModel) -> tuple[np.ndarray, np.ndarray]:
    P = solve_discrete_are(dm.F.T, dm.H.T, dm.Q, dm.R)
    P = 0.5 * (P + P.T)
    S = dm.H @ P @ dm.H.T + dm.R
    K = cho_solve(cho_factor(S), (P @ dm.H.T).T).T
    return P, K


def closed_loop(dm: DiscreteModel, K: np.ndarray) -> np.ndarray:
    """Error dynamics of the predict-update filter: e[k] = (I - K H) F e[k-1] + noise."""
    return (np.eye(dm.n) - K @ dm.H) @ dm.F


def drive(dm: DiscreteModel, K: np.ndarray, u_prev: np.ndarray, u: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The input sequence b[k] of the constant-gain recursion, for samples (N, m) and (N, p) -> (N, n)."""
    IKH = np.eye(dm.n) - K @ dm.H
    up = np.vstack([u_prev[None, :], u[:-1]])  # u[k-1]
    b = (up @ dm.G.T + u @ dm.G1.T) @ IKH.T
    b += (z - u @ dm.D.T) @ K.T
    return b


KERNEL_MAX = 32  # largest state, input or measurement size of the compiled kernel (AE_KALMAN_MAX)


def _kernel_run():
    """The compiled ``ae_kalman_stacked_run`` with its signature."""
    F64, I64 = kernels.F64, kernels.I64
    return kernels.function("ae_kalman_stacked_run", [I64] * 5 + [F64] * 15 + [I64])


class _KernelMatrices:
    """The matrices of W constant-gain filters as the compiled kernel reads them: C-contiguous copies
    of the transposed matrices run() multiplies by (the same numbers), with their data pointers.

    Reading an array's data pointer costs more than the kernel's arithmetic on a 10-tick block, so the
    pointers are read once: of the matrices here, of the state arrays while they stay the same objects,
    and of input/output buffers kept here for blocks up to ``BUFFERED`` ticks (the inputs are copied in,
    the output copied out); longer blocks use their own arrays (no buffer grows with a long replay)."""

    BUFFERED = 256  # ticks

    def __init__(self, Gt, G1t, Dt, IKHt, Kt, Vinvt, Vt, lam: np.ndarray) -> None:
        self.arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (Gt, G1t, Dt, IKHt, Kt)]
        cplx = (np.ascontiguousarray(a, dtype=np.complex128) for a in (Vinvt, Vt, lam))
        self.arrays += [a.view(np.float64) for a in cplx]  # interleaved re/im
        # b Vinvt is a complex product only when Vinv is complex (else real, then cast: imaginary +0)
        self.complex_v = bool(np.iscomplexobj(Vinvt))
        self.ptrs = tuple(a.ctypes.data for a in self.arrays)
        w, m, n = self.arrays[0].shape
        self.sizes = (w, n, m, self.arrays[2].shape[2])
        self.fn = _kernel_run()
        self._state: tuple = ()  # (xi, x, u_prev, has_prev, their pointers)
        cap = self.BUFFERED
        self._ubuf, self._zbuf = np.empty(w * cap * m), np.empty(w * cap * self.sizes[3])
        self._obuf = np.empty(w * cap * n)
        self._bptrs = (self._ubuf.ctypes.data, self._zbuf.ctypes.data, self._obuf.ctypes.data)

    @staticmethod
    def fits(n: int, m: int, p: int) -> bool:
        return max(n, m, p) <= KERNEL_MAX

    def holds(self, xi: np.ndarray, x: np.ndarray, u_prev: np.ndarray, has_prev: np.ndarray) -> bool:
        """Whether these state arrays are the ones whose pointers are held (those of the last call)."""
        st = self._state
        return bool(st) and st[0] is xi and st[1] is x and st[2] is u_prev and st[3] is has_prev

    def _state_ptrs(self, xi: np.ndarray, x: np.ndarray, u_prev: np.ndarray, has_prev: np.ndarray) -> tuple:
        if self.holds(xi, x, u_prev, has_prev):
            return self._state[4]
        w, n, m, _ = self.sizes
        for a, shape in ((xi, (w, n)), (x, (w, n)), (u_prev, (w, m)), (has_prev, (w,))):
            if a.shape != shape:
                raise ValueError(f"state array {a.shape}: expected {shape}")
        ptrs = (
            kernels.ptr(xi, np.complex128),
            kernels.ptr(x),
            kernels.ptr(u_prev),
            kernels.ptr(has_prev, np.bool_),
        )
        self._state = (xi, x, u_prev, has_prev, ptrs)
        return ptrs

    def run(
        self,
        xi: np.ndarray,
        x: np.ndarray,
        u_prev: np.ndarray,
        has_prev: np.ndarray,
        u: np.ndarray,
        z: np.ndarray,
        lfilter_form: bool,
    ) -> np.ndarray:
        """The kernel over u (W, N, m), z (W, N, p): the posterior states (W, N, n); the state arrays
        (xi (W, n) complex, x (W, n), u_prev (W, m), has_prev (W,) bool, C-contiguous) advance in place."""
        w, n, m, p = self.sizes
        N = u.shape[1]
        if u.shape != (w, N, m) or z.shape != (w, N, p):
            raise ValueError(f"u {u.shape}, z {z.shape}: expected ({w}, N, {m}) and ({w}, N, {p})")
        state = self._state_ptrs(xi, x, u_prev, has_prev)
        flags = (1 if lfilter_form else 0) | (2 if self.complex_v else 0)
        if N <= self.BUFFERED:
            ub = self._ubuf[: w * N * m].reshape(w, N, m)
            zb = self._zbuf[: w * N * p].reshape(w, N, p)
            np.copyto(ub, u)
            np.copyto(zb, z)
            rc = self.fn(w, N, n, m, p, *self.ptrs, *state, *self._bptrs, flags)
            out = self._obuf[: w * N * n].reshape(w, N, n).copy()
        else:
            u = np.ascontiguousarray(u, dtype=np.float64)
            z = np.ascontiguousarray(z, dtype=np.float64)
            out = np.empty((w, N, n))
            data = (kernels.ptr(u), kernels.ptr(z), kernels.ptr(out))
            rc = self.fn(w, N, n, m, p, *self.ptrs, *state, *data, flags)
        if rc != 0:
            raise ValueError(f"ae_kalman_stacked_run: sizes n={n}, m={m}, p={p} out of range")
        return out


def _own(a: np.ndarray, dtype: type) -> np.ndarray:
    """``a`` itself when the kernel can update it in place (C-contiguous, of ``dtype``), else a copy."""
    if a.dtype == dtype and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=dtype, order="C")


class ConstantGainFilter:
    """Steady-state Kalman filter over whole segments (modal form), with its state carried between calls.

    ``compiled``: run :meth:`run` as the compiled kernel (True), the numpy code (False), or as
    ``ADHESION_EDGE_KERNELS`` says (None, :func:`edge.kernels.wanted`); the same formula, agreeing to
    rounding (the modal form amplifies it to ~1e-12 in some states: docs/kernels-kalman.md)."""

    def __init__(
        self, dm: DiscreteModel, K: np.ndarray | None = None, *, compiled: bool | None = None
    ) -> None:
        self.dm = dm
        self.K = steady_state(dm)[1] if K is None else K
        self.A_cl = closed_loop(dm, self.K)
        # the states span m .. N m (12 orders of magnitude): balance before the eigen-decomposition so the
        # eigenvector matrix is well conditioned; A_cl = S A_b S^-1 with S diagonal
        A_b, S = matrix_balance(self.A_cl, permute=False, separate=True)
        s = S[0]
        lam, Vb = np.linalg.eig(A_b)
        V = Vb * s[:, None]
        if np.max(np.abs(lam)) >= 1.0:
            raise ValueError(f"closed-loop filter is unstable (max |eig| = {np.max(np.abs(lam)):.6f})")
        cond = np.linalg.cond(Vb)
        if not np.isfinite(cond) or cond > 1e8:
            raise ValueError(f"closed-loop matrix is (nearly) defective: cond(V) = {cond:.3g}")
        self.lam = lam
        self.V = V
        self.Vinv = np.linalg.inv(Vb) / s[None, :]
        self._kernel: _KernelMatrices | None = None
        m, p = dm.G.shape[1], dm.H.shape[0]
        if kernels.wanted(compiled) and _KernelMatrices.fits(dm.n, m, p):
            IKH = np.eye(dm.n) - self.K @ dm.H  # as drive() computes it
            mats = (dm.G.T, dm.G1.T, dm.D.T, IKH.T, self.K.T, self.Vinv.T, self.V.T)
            self._kernel = _KernelMatrices(*(a[None] for a in mats), lam)
            # the kernel's state arrays (xi, x, u_prev, has_prev), copied from and to the attributes
            self._kstate = (
                np.zeros((1, dm.n), complex),
                np.zeros((1, dm.n)),
                np.zeros((1, m)),
                np.zeros(1, bool),
            )
        self.reset()

    @property
    def compiled(self) -> bool:
        """Whether :meth:`run` runs the compiled kernel."""
        return self._kernel is not None

    def reset(self, x0: np.ndarray | None = None, u0: np.ndarray | None = None) -> None:
        """Restart from state ``x0`` (default 0), with ``u0`` taken as the input before the first sample."""
        n, m = self.dm.n, self.dm.G.shape[1]
        self.x = np.zeros(n) if x0 is None else np.asarray(x0, float).copy()
        self.u_prev = None if u0 is None else np.asarray(u0, float).copy()
        self._xi = self.Vinv @ self.x.astype(complex)
        self._m = m

    def run(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Filter samples u (N, m), z (N, p); returns the posterior states (N, n)."""
        N = u.shape[0]
        if N == 0:
            return np.zeros((0, self.dm.n))
        if self._kernel is not None:
            return self._run_kernel(u, z)
        u_prev = u[0] if self.u_prev is None else self.u_prev
        b = drive(self.dm, self.K, u_prev, u, z)
        beta = (b @ self.Vinv.T).astype(complex)  # modal inputs (N, n)
        xi = first_order(self.lam, beta, self._xi)  # xi[k] = lam xi[k-1] + beta[k], per mode
        self._xi = xi[-1].copy()
        x = (xi @ self.V.T).real
        self.x = x[-1].copy()
        self.u_prev = u[-1].copy()
        return x

    def _run_kernel(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """:meth:`run` as the compiled kernel (one wheelset), on state buffers kept for it; the state is
        left as the numpy code leaves it (new arrays, ``u_prev`` the last input)."""
        xi, x, u_prev, has_prev = self._kstate
        xi[0] = self._xi
        has_prev[0] = self.u_prev is not None
        if self.u_prev is not None:
            u_prev[0] = self.u_prev
        out = self._kernel.run(xi, x, u_prev, has_prev, u[None], z[None], first_order_lfilter(u.shape[0]))
        self._xi, self.x, self.u_prev = xi[0].copy(), x[0].copy(), u_prev[0].copy()
        return out[0]


class TimeVaryingFilter:
    """Per-step Kalman filter with the covariance propagated (``estimator.gain: time_varying``).

    Starts from a broad prior (the steady-state covariance x 100) after every reset. Slow (tens of us per
    step); the steady-state filter is the production path.
    """

    def __init__(self, dm: DiscreteModel) -> None:
        self.dm = dm
        self.P_ss = steady_state(dm)[0]
        self.reset()

    def reset(self, x0: np.ndarray | None = None, u0: np.ndarray | None = None) -> None:
        self.x = np.zeros(self.dm.n) if x0 is None else np.asarray(x0, float).copy()
        self.P = 100.0 * self.P_ss  # prior covariance of the next sample
        self.u_prev = None if u0 is None else np.asarray(u0, float).copy()

    def run(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        dm = self.dm
        out = np.empty((u.shape[0], dm.n))
        up = u[0] if self.u_prev is None else self.u_prev
        x, P = self.x, self.P
        for k in range(u.shape[0]):
            xk = dm.F @ x + dm.G @ up + dm.G1 @ u[k]  # x- = F x + G u[k-1] + G1 u[k]
            x, P_post, _, _ = update(xk, P, z[k], dm.H, dm.R, dm.D @ u[k])
            P = dm.F @ P_post @ dm.F.T + dm.Q  # prior covariance of the next sample
            out[k] = x
            up = u[k]
        self.x, self.P = x, P
        if u.shape[0]:
            self.u_prev = u[-1].copy()
        return out


def run_reference(
    dm: DiscreteModel,
    u: np.ndarray,
    z: np.ndarray,
    *,
    x0: np.ndarray | None = None,
    P0: np.ndarray | None = None,
    u_prev: np.ndarray | None = None,
    K: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step Kalman filter (predict, then update at every sample). Returns (states (N, n), last prior P).

    ``P0`` is the prior covariance of the first sample (default: the steady-state one, so the gain stays
    at the steady-state gain and this is the per-step reference of :class:`ConstantGainFilter`). With
    ``K`` given the covariance is not propagated and ``K`` is used at every step.
    """
    n = dm.n
    x = np.zeros(n) if x0 is None else np.asarray(x0, float).copy()
    P_prior = steady_state(dm)[0] if P0 is None else np.asarray(P0, float).copy()
    up = u[0] if u_prev is None else np.asarray(u_prev, float)
    out = np.empty((u.shape[0], n))
    P_post = None
    for k in range(u.shape[0]):
        Bu = dm.G @ up + dm.G1 @ u[k]
        if K is not None:
            xk = dm.F @ x + Bu  # x- = F x + G u[k-1] + G1 u[k]
            x = xk + K @ (z[k] - dm.H @ xk - dm.D @ u[k])  # x+ = x- + K (z - H x- - D u)
        else:
            if P_post is None:
                xk = dm.F @ x + Bu  # first step: the prior covariance is given
            else:
                xk, P_prior = predict(x, P_post, dm.F, dm.Q, Bu)
            x, P_post, _, _ = update(xk, P_prior, z[k], dm.H, dm.R, dm.D @ u[k])
        out[k] = x
        up = u[k]
    return out, P_prior


class StackedConstantGain:
    """The constant-gain filters of W wheelsets (:class:`ConstantGainFilter`, the same state, input and
    measurement sizes) run together: per wheelset the arithmetic of :meth:`ConstantGainFilter.run`, on
    arrays with a leading wheelset axis (numpy's stacked matrix product gives each slice the bits of the
    2-D product), and the modal recursion of all W x n modes in one :func:`first_order` call.

    The state lives here (``xi``, ``x``, ``u_prev`` per row); :meth:`to_filter` / :meth:`from_filter`
    hand one wheelset's state to and from its ConstantGainFilter (the per-wheelset path after a
    divergence)."""

    LOOP_MAX = 16  # ticks: up to this, the modal recursion is the numpy loop over all modes

    def __init__(self, filters: list[ConstantGainFilter], *, compiled: bool | None = None) -> None:
        self.filters = list(filters)
        dms = [f.dm for f in self.filters]
        self.w = len(dms)
        self.n = dms[0].n
        # the matrices as drive() and run() use them (transposed views of the stacked originals)
        self.Gt = np.stack([dm.G for dm in dms]).transpose(0, 2, 1)
        self.G1t = np.stack([dm.G1 for dm in dms]).transpose(0, 2, 1)
        self.Dt = np.stack([dm.D for dm in dms]).transpose(0, 2, 1)
        self.IKHt = np.stack(
            [np.eye(dm.n) - f.K @ dm.H for f, dm in zip(self.filters, dms, strict=True)]
        ).transpose(0, 2, 1)
        self.Kt = np.stack([f.K for f in self.filters]).transpose(0, 2, 1)
        self.Vinvt = np.stack([f.Vinv for f in self.filters]).transpose(0, 2, 1)
        self.Vt = np.stack([f.V for f in self.filters]).transpose(0, 2, 1)
        self.lam = np.concatenate([f.lam for f in self.filters])
        self.xi = np.zeros((self.w, self.n), dtype=complex)
        self.x = np.zeros((self.w, self.n))
        self.u_prev = np.zeros((self.w, dms[0].G.shape[1]))
        self.has_prev = np.zeros(self.w, dtype=bool)
        # the compiled kernel (``compiled``: True, False, or None = ADHESION_EDGE_KERNELS)
        m, p = self.Gt.shape[1], self.Dt.shape[2]
        self._kernel: _KernelMatrices | None = None
        if kernels.wanted(compiled) and _KernelMatrices.fits(self.n, m, p):
            self._kernel = _KernelMatrices(
                self.Gt, self.G1t, self.Dt, self.IKHt, self.Kt, self.Vinvt, self.Vt, self.lam
            )
        for i in range(self.w):
            self.reset(i)

    @property
    def compiled(self) -> bool:
        """Whether :meth:`run` runs the compiled kernel."""
        return self._kernel is not None

    def reset(self, i: int) -> None:
        """Restart wheelset ``i`` as :meth:`ConstantGainFilter.reset` does (state 0, no input before)."""
        f = self.filters[i]
        f.reset()
        self.from_filter(i)

    def to_filter(self, i: int) -> ConstantGainFilter:
        f = self.filters[i]
        f._xi = self.xi[i].copy()
        f.x = self.x[i].copy()
        f.u_prev = self.u_prev[i].copy() if self.has_prev[i] else None
        return f

    def from_filter(self, i: int) -> None:
        f = self.filters[i]
        self.xi[i] = f._xi
        self.x[i] = f.x
        self.has_prev[i] = f.u_prev is not None
        if f.u_prev is not None:
            self.u_prev[i] = f.u_prev

    def run(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """u (W, N, m), z (W, N, p) -> posterior states (W, N, n); every wheelset's state advances."""
        w, N = u.shape[0], u.shape[1]
        if N == 0:
            return np.zeros((w, 0, self.n))
        if self._kernel is not None:
            return self._run_kernel(u, z)
        u_prev = np.where(self.has_prev[:, None], self.u_prev, u[:, 0])
        up = np.concatenate([u_prev[:, None, :], u[:, :-1]], axis=1)  # u[k-1]
        b = (up @ self.Gt + u @ self.G1t) @ self.IKHt
        b += (z - u @ self.Dt) @ self.Kt
        beta = (b @ self.Vinvt).astype(complex)  # modal inputs (W, N, n)
        flat = np.ascontiguousarray(beta.transpose(1, 0, 2)).reshape(N, w * self.n)
        xi = first_order(self.lam, flat, self.xi.reshape(-1), self.LOOP_MAX)
        self.xi = xi[-1].reshape(w, self.n).copy()
        xs = np.ascontiguousarray(xi.reshape(N, w, self.n).transpose(1, 0, 2))
        x = (xs @ self.Vt).real
        self.x = x[:, -1].copy()
        self.u_prev = u[:, -1].copy()
        self.has_prev[:] = True
        return x

    def kernel_state(self) -> tuple[int, int, int, int]:
        """The data pointers of the state arrays (xi, x, u_prev, has_prev) as the compiled kernel updates
        them in place (copied first if they are not C-contiguous arrays of their dtype, e.g. after an
        assignment from outside); for a caller that runs ``ae_kalman_stacked_run`` itself (the fused
        estimator block). Requires the kernel (:attr:`compiled`)."""
        if not self._kernel.holds(self.xi, self.x, self.u_prev, self.has_prev):
            self.xi = _own(self.xi, np.complex128)
            self.x = _own(self.x, np.float64)
            self.u_prev = _own(self.u_prev, np.float64)
            self.has_prev = _own(self.has_prev, np.bool_)
        return self._kernel._state_ptrs(self.xi, self.x, self.u_prev, self.has_prev)

    def _run_kernel(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """:meth:`run` as the compiled kernel: the state arrays advance in place (copied first if they
        are not C-contiguous arrays of their dtype, e.g. after an assignment from outside)."""
        self.kernel_state()
        lfilter_form = first_order_lfilter(u.shape[1], self.LOOP_MAX)
        return self._kernel.run(self.xi, self.x, self.u_prev, self.has_prev, u, z, lfilter_form)
