"""IIR filter kernels for the live path without importing ``scipy.signal`` (whose import takes seconds).

:func:`sosfilt` and :func:`lfilter` take the arguments of their ``scipy.signal`` namesakes (the subset
this project uses: ``axis=0`` and ``zi`` given) and return the same bits: they call the compiled
kernels scipy's own functions end in (``_sosfilt`` and ``_sigtools._linear_filter``), loaded by
:mod:`edge.estimate.scipy_kernels` without running the ``scipy.signal`` package, and skip the per-call
argument
checks that cost more than the filtering of a tick-sized block. If those files cannot be loaded
(another scipy layout), they fall back to the public ``scipy.signal`` functions: slower to import,
same results. ``tests/estimator/test_iir.py`` checks the bits against the public functions.

:func:`first_order` is the modal recursion of the constant-gain Kalman filter (``edge.estimate.kalman``),
bit-identical to one ``lfilter`` call per mode (the kernel per mode; without the kernels, a numpy loop
over all modes at once for short blocks). The filter design is in
:mod:`edge.estimate.filterdesign`.
"""

from __future__ import annotations

import numpy as np

from edge.estimate.scipy_kernels import extension

SMALL = 64  # samples: without the kernels, first_order runs its numpy loop up to this many

_signal = None
_kernels: tuple | None = None


def signal():
    """``scipy.signal``, imported on first use (the fallback of every function here)."""
    global _signal
    if _signal is None:
        import scipy.signal

        _signal = scipy.signal
    return _signal


def _load_kernels() -> tuple:
    """(``_sosfilt``, ``_linear_filter``) from scipy's extension files, or (None, None)."""
    global _kernels
    if _kernels is None:
        sos, sig = extension("signal", "_sosfilt"), extension("signal", "_sigtools")
        ok = hasattr(sos, "_sosfilt") and hasattr(sig, "_linear_filter")
        _kernels = (sos._sosfilt, sig._linear_filter) if ok else (None, None)
    return _kernels


def sosfilt(sos: np.ndarray, x: np.ndarray, axis: int = 0, zi: np.ndarray | None = None):
    """``scipy.signal.sosfilt(sos, x, axis=0, zi=zi)`` for float64 1-D (N,) or 2-D (N, C) ``x``; (y, zf)."""
    kernel = _load_kernels()[0]
    x = np.asarray(x)
    if kernel is None or axis != 0 or zi is None or x.dtype != np.float64 or x.ndim > 2:
        return signal().sosfilt(sos, x, axis=axis, zi=zi)
    sos = np.asarray(sos, dtype=np.float64)
    ns = sos.shape[0]
    if x.ndim == 1:
        xs = np.array(x[None, :], order="C")
        zs = np.array(np.asarray(zi, dtype=np.float64).reshape(1, ns, 2), order="C")
        kernel(sos, xs, zs)
        return xs[0], zs[0]
    xs = np.array(x.T, order="C")  # (C, N): the kernel filters rows in place
    zs = np.array(np.asarray(zi, dtype=np.float64).transpose(2, 0, 1), order="C")  # (C, S, 2)
    kernel(sos, xs, zs)
    return xs.T, zs.transpose(1, 2, 0)


def _sosfilt_rows():
    kernel = _load_kernels()[0]
    if kernel is None:
        return None

    def rows(sos: np.ndarray, xs: np.ndarray, zs: np.ndarray) -> None:
        """scipy's ``_sosfilt`` kernel in place: ``xs`` (C, N) and ``zs`` (C, S, 2) C-contiguous float64
        (what :func:`sosfilt` hands it), ``sos`` (S, 6) float64."""
        kernel(sos, xs, zs)

    return rows


def first_order_lfilter(n: int, loop_max: int = 0) -> bool:
    """Whether :func:`first_order` runs ``n`` samples through scipy's complex ``lfilter`` kernel (else
    its real-arithmetic loop): the two give the same bits on finite numbers and differ only in how a
    non-finite input reaches the imaginary part (the compiled Kalman kernel follows either)."""
    kernel = _load_kernels()[1]
    return n > loop_max if kernel is not None else n > SMALL


def first_order(lam: np.ndarray, beta: np.ndarray, xi0: np.ndarray, loop_max: int = 0) -> np.ndarray:
    """xi[k] = lam xi[k-1] + beta[k] per column (complex), as ``lfilter([1], [1, -lam], beta, zi=[lam xi0])``
    computes it column by column; ``beta`` (N, C), ``lam`` and ``xi0`` (C,). Returns xi (N, C).

    ``loop_max``: up to this many samples the numpy loop over all columns at once is used even when the
    kernel is there (the same bits; one kernel call per column costs more than a short loop)."""
    n = beta.shape[0]
    kernel = _load_kernels()[1]
    if kernel is not None and n > loop_max:  # scipy's kernel per mode, called as lfilter calls it
        out = np.empty(beta.shape, dtype=complex)
        b = np.array([1.0 + 0.0j])
        for i, lm in enumerate(lam):
            a = np.array([1.0, -lm], dtype=complex)
            out[:, i], _ = kernel(b, a, beta[:, i].astype(complex, copy=False), 0, np.array([lm * xi0[i]]))
        return out
    if kernel is None and n > SMALL:
        out = np.empty_like(beta)
        for i, lm in enumerate(lam):
            out[:, i], _ = lfilter([1.0], [1.0, -lm], beta[:, i], zi=[lm * xi0[i]])
        return out
    # scipy's complex kernel, in real arithmetic: y = z + x; z = 0 x - y (-lam), with (-y)(-lam)
    # expanded as its C code does (numpy's complex product rounds differently):
    #   z_re = -(y_re (-lam_re) - y_im (-lam_im)) = y_re lam_re + y_im (-lam_im)
    #   z_im = -(y_re (-lam_im) + y_im (-lam_re)) = y_re lam_im + y_im lam_re
    # (IEEE negation is exact and rounding is sign-symmetric, so each right side has the left's bits);
    # real and imaginary parts side by side in one (2, C) array: 4 array operations per sample
    # the initial state as lfilter(zi=[lam * xi0]) gets it: the product of numpy complex scalars
    # (re = a c - b d, im = a d + b c, each product rounded; numpy's array product of complex arrays may
    # round differently), in real arithmetic over all columns at once
    c = lam.shape[0]
    lr, li = lam.real, lam.imag
    xr, xim = xi0.real, xi0.imag
    z = np.empty((2, c))
    z[0] = lr * xr - li * xim
    z[1] = lr * xim + li * xr
    b = np.empty((n, 2, c))
    b[:, 0] = beta.real
    b[:, 1] = beta.imag
    y = np.empty((n, 2, c))
    p_coef = np.array([lr, li])  # multiplies y_re
    q_coef = np.array([-li, lr])  # multiplies y_im
    for k in range(n):
        yk = y[k]
        np.add(z, b[k], out=yk)
        z = yk[0] * p_coef + yk[1] * q_coef
    out = np.empty(beta.shape, dtype=complex)
    out.real = y[:, 0]
    out.imag = y[:, 1]
    return out


def lfilter(b, a, x: np.ndarray, axis: int = 0, zi=None):
    """``scipy.signal.lfilter(b, a, x, axis=axis, zi=zi)`` for ``len(a) > 1`` and ``zi`` given; (y, zf)."""
    kernel = _load_kernels()[1]
    a = np.asarray(a)
    if kernel is None or zi is None or a.ndim != 1 or a.shape[0] < 2:
        return signal().lfilter(b, a, x, axis=axis, zi=zi)
    x = np.asarray(x)
    b = np.asarray(b)
    zi = np.asarray(zi)
    dtype = np.result_type(b, a, x, zi)
    return kernel(b.astype(dtype), a.astype(dtype), x.astype(dtype, copy=False), axis, zi.astype(dtype))


sosfilt_rows = _sosfilt_rows()  # None without the kernels (then sosfilt's fallback is used)
