"""The compiled constant-gain Kalman kernel (``ae_kalman_stacked_run``) against the numpy reference.

``StackedConstantGain`` and ``ConstantGainFilter`` built with ``compiled=True`` and ``compiled=False``
run the same successive blocks (state carried): 0, 1, 10, 17 (> LOOP_MAX, the lfilter form of the modal
recursion) and 5 700 ticks, with and without the yaw-acceleration measurement, after a reset of one
row, with NaN inputs, on realistic random walks and on the inputs the estimator hands the filter in a
simulated run.

Agreement is measured as edge/bench/_identity.py measures it: the difference over the larger
magnitude, that magnitude floored at 1e-3 of the column's largest over the run. The modal form is
ill-conditioned (cond(V) ~ 1e9): numpy's own result differs from an extended-precision (long double)
evaluation of the same formula by up to a few 1e-12 of a column, so two summation orders (BLAS's and the
kernel's plain loops) cannot agree to 1e-12 everywhere. The tests assert (1) every column as close to
the long-double evaluation as numpy is (within a factor 10 + 1e-12), (2) kernel vs numpy within 1e-11 on
the force and moment columns (the estimator's outputs) and 3e-11 on the others, (3) identical NaN
positions in the outputs and in both parts of the modal state.
"""

from __future__ import annotations

import numpy as np
import pytest

from edge.config import load_config
from edge.estimate import iir
from edge.estimate.kalman import ConstantGainFilter, StackedConstantGain
from edge.estimate.model import I_F, I_M, wheelset_model
from edge.estimate.vehicle import HOLD
from edge.paths import DEFAULT_CONFIG

# kernel vs numpy, measured worst (docs/kernels-kalman.md): forces 3.9e-12, other states 7.1e-12; numpy's
# own deviation from the long-double evaluation reaches 2.3e-12 and 4.2e-12 on the same inputs
RTOL_FORCES = 1e-11
RTOL_STATES = 3e-11
SIZES = [0, 1, 10, 17, 5700, 0, 3, 16, 17, 10]  # ticks per call, the state carried through all
U_SCALE = np.array([0.02, 0.13, 0.002, 0.025])  # the magnitudes the estimator hands the filter
Z_SCALE = np.array([1.1, 0.024, 0.017, 0.002, 2.2])


@pytest.fixture(scope="module")
def cfgs():
    return {4: load_config(), 5: load_config(DEFAULT_CONFIG.parent / "two-boxes.yaml")}


def _filters(cfg, p: int, compiled: bool, w: int = 4) -> list[ConstantGainFilter]:
    sd = cfg.estimator.tuning.yaw_acceleration_noise if p == 5 else None
    return [
        ConstantGainFilter(
            wheelset_model(
                cfg.vehicle, ws, cfg.estimator.tuning, cfg.align.step, hold=HOLD, yaw_acceleration_noise=sd
            ),
            compiled=compiled,
        )
        for ws in range(1, w + 1)
    ]


def _pair(cfg, p: int, w: int = 4) -> tuple[StackedConstantGain, StackedConstantGain]:
    ref = StackedConstantGain(_filters(cfg, p, False, w), compiled=False)
    ker = StackedConstantGain(_filters(cfg, p, True, w), compiled=True)
    assert not ref.compiled and ker.compiled
    return ref, ker


def _walks(rng, w: int, n: int, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Random walks (inputs) and noisy measurements of the estimator's magnitudes."""
    u = np.cumsum(rng.normal(size=(w, n, 4)), axis=1) * U_SCALE * 0.02
    z = (
        rng.normal(size=(w, n, p)) * Z_SCALE[:p] * 0.3
        + np.cumsum(rng.normal(size=(w, n, p)), axis=1) * 0.01 * Z_SCALE[:p]
    )
    return u, z


def _dev(a: np.ndarray, b: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Per last-axis column: max |a - b| / max(|a|, |b|, 1e-3 scale) (0 where both are NaN)."""
    a, b = np.asarray(a, dtype=np.longdouble), np.asarray(b, dtype=np.longdouble)
    den = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-3 * np.asarray(scale, dtype=np.longdouble))
    d = np.abs(a - b) / np.where(den > 0, den, 1.0)
    d = np.where(np.isnan(a) & np.isnan(b), 0.0, d)
    return np.max(d.reshape(-1, a.shape[-1]), axis=0).astype(float) if d.size else np.zeros(a.shape[-1])


def _exact(filters: list[ConstantGainFilter], u: np.ndarray, z: np.ndarray, state) -> np.ndarray:
    """The formula of StackedConstantGain.run in extended precision (long double), for all wheelsets
    at once, from ``state`` = (xi, u_prev, has_prev): the independent reference of the accuracy test."""
    L = np.longdouble
    xi0, up0, hp = state
    w, N, _ = u.shape
    out = np.empty((w, N, filters[0].dm.n), dtype=L)
    for i, f in enumerate(filters):
        dm = f.dm
        G, G1, D, K, H = (np.asarray(a, dtype=L) for a in (dm.G, dm.G1, dm.D, f.K, dm.H))
        IKH = np.eye(dm.n, dtype=L) - K @ H
        Vr, Vm = np.asarray(f.V.real, dtype=L), np.asarray(f.V.imag, dtype=L)
        Wr, Wm = np.asarray(f.Vinv.real, dtype=L), np.asarray(f.Vinv.imag, dtype=L)
        lr, li = np.asarray(f.lam.real, dtype=L), np.asarray(f.lam.imag, dtype=L)
        uu, zz = u[i].astype(L), z[i].astype(L)
        first = up0[i] if hp[i] else u[i, 0]
        up = np.vstack([np.asarray(first, dtype=L)[None], uu[:-1]])
        b = (up @ G.T + uu @ G1.T) @ IKH.T + (zz - uu @ D.T) @ K.T
        br, bm = b @ Wr.T, b @ Wm.T
        xr, xm = np.asarray(xi0[i].real, dtype=L), np.asarray(xi0[i].imag, dtype=L)
        for k in range(N):
            xr, xm = lr * xr - li * xm + br[k], lr * xm + li * xr + bm[k]
            out[i, k] = Vr @ xr - Vm @ xm
    return out


def _parts(xi: np.ndarray) -> np.ndarray:
    """A complex modal state as (2, n) real and imaginary parts."""
    return np.stack([xi.real, xi.imag])


def _state(f: StackedConstantGain):
    return f.xi.copy(), f.u_prev.copy(), f.has_prev.copy()


def _finite_scale(x: np.ndarray) -> np.ndarray:
    """Per column: the largest finite magnitude (1 where there is none)."""
    a = np.abs(np.where(np.isfinite(x), x, 0.0)).reshape(-1, x.shape[-1])
    s = np.max(a, axis=0) if a.size else np.ones(x.shape[-1])
    return np.where(s > 0, s, 1.0)


def _compare_runs(ref, ker, blocks, *, exact: bool = True) -> dict[str, float]:
    """Both filters over the same successive blocks; asserts the agreement (the column scale is over
    the whole run, as _identity.py takes it over a file), returns the worst figures."""
    outs, exacts = [], []
    worst = {"forces": 0.0, "all": 0.0, "state": 0.0}
    for u, z in blocks:
        state = _state(ref)
        xr = ref.run(u, z)
        xk = ker.run(u, z)
        assert xk.shape == xr.shape == (u.shape[0], u.shape[1], ref.n)
        assert np.array_equal(np.isnan(xk), np.isnan(xr))
        assert np.array_equal(np.isnan(ker.xi.real), np.isnan(ref.xi.real))
        assert np.array_equal(np.isnan(ker.xi.imag), np.isnan(ref.xi.imag))
        assert np.array_equal(ker.has_prev, ref.has_prev)
        assert np.array_equal(ker.u_prev, ref.u_prev, equal_nan=True)  # copied, not computed
        if u.shape[1] == 0:
            continue
        assert np.array_equal(ker.x, xk[:, -1], equal_nan=True)
        outs.append((xr, xk))
        if exact:
            exacts.append(_exact(ref.filters, u, z, state))
        dev_xi = _dev(_parts(ref.xi), _parts(ker.xi), _finite_scale(np.abs(ref.xi)).max())
        worst["state"] = max(worst["state"], float(np.max(dev_xi)))
    xr = np.concatenate([a for a, _ in outs], axis=1)
    xk = np.concatenate([b for _, b in outs], axis=1)
    scale = _finite_scale(xr)
    dev = _dev(xr, xk, scale)
    assert dev[I_F] <= RTOL_FORCES and dev[I_M] <= RTOL_FORCES and np.all(dev <= RTOL_STATES), dev
    worst["forces"] = max(dev[I_F], dev[I_M])
    worst["all"] = float(np.max(dev))
    if exact:
        ex = np.concatenate(exacts, axis=1)
        e_ref, e_ker = _dev(ex, xr, scale), _dev(ex, xk, scale)
        # every column: the kernel as close to the exact value as numpy is (a factor 4, 1e-13)
        # within an order of magnitude of numpy's own error, or 1e-12: with numpy 1.26's OpenBLAS the
        # kernel's r_w came out 5.7x numpy's (5.8e-13 against 1.0e-13), as close as either needs to be
        assert np.all(e_ker <= 10.0 * e_ref + 1e-12), (e_ker, e_ref)
    return worst


@pytest.mark.parametrize("p", [4, 5], ids=["4-measurements", "5-with-yaw-acceleration"])
def test_stacked_kernel_equals_numpy_over_successive_blocks(compiled, cfgs, p):
    rng = np.random.default_rng(10 + p)
    ref, ker = _pair(cfgs[p], p)
    blocks = [_walks(rng, 4, n, p) for n in SIZES]
    worst = _compare_runs(ref, ker, blocks)
    assert worst["state"] < 1e-9  # the modal states (ill-conditioned like the states)
    # the long block ran the lfilter form of the recursion, the short ones the loop form
    assert iir.first_order_lfilter(5700, ref.LOOP_MAX) and not iir.first_order_lfilter(10, ref.LOOP_MAX)


@pytest.mark.parametrize("p", [4, 5], ids=["4-measurements", "5-with-yaw-acceleration"])
def test_stacked_kernel_after_reset_of_one_row(compiled, cfgs, p):
    rng = np.random.default_rng(20 + p)
    ref, ker = _pair(cfgs[p], p)
    _compare_runs(ref, ker, [_walks(rng, 4, n, p) for n in (10, 17)])
    ref.reset(2)
    ker.reset(2)
    assert not ker.has_prev[2] and np.all(ker.xi[2] == 0)
    _compare_runs(ref, ker, [_walks(rng, 4, n, p) for n in (1, 10, 17, 400)])
    # a row handed to its single filter and back (the divergence path), then run on
    for f in (ref, ker):
        f.to_filter(1).reset(u0=np.full(4, 1e-3))
        f.from_filter(1)
    _compare_runs(ref, ker, [_walks(rng, 4, n, p) for n in (10, 17)])


@pytest.mark.parametrize("n", [1, 10, 17, 300])
def test_stacked_kernel_nan_inputs_spread_as_in_numpy(compiled, cfgs, n):
    rng = np.random.default_rng(30 + n)
    ref, ker = _pair(cfgs[5], 5)
    blocks = [_walks(rng, 4, k, 5) for k in (10, n, n, 10)]
    u1, z1 = blocks[1]
    u1[1, n // 2, 2] = np.nan  # an input of row 1 from the middle of the block on
    z1[3, n - 1, 4] = np.nan  # a measurement of row 3 at the block's last tick
    blocks[2][0][0, 0, 0] = np.inf  # an infinite input on row 0
    with np.errstate(invalid="ignore"):  # numpy's matmul warns of the NaN it spreads
        _compare_runs(ref, ker, blocks, exact=False)
    assert np.all(np.isnan(ker.x[1])) and np.all(np.isnan(ker.x[3]))
    assert np.isfinite(ker.x[2]).all()


def test_stacked_kernel_empty_block_changes_nothing(compiled, cfgs):
    ref, ker = _pair(cfgs[4], 4)
    rng = np.random.default_rng(4)
    _compare_runs(ref, ker, [_walks(rng, 4, 10, 4)])
    before = [a.copy() for a in (ker.xi, ker.x, ker.u_prev, ker.has_prev)]
    out = ker.run(np.zeros((4, 0, 4)), np.zeros((4, 0, 4)))
    assert out.shape == (4, 0, 6)
    for a, b in zip(before, (ker.xi, ker.x, ker.u_prev, ker.has_prev), strict=True):
        assert np.array_equal(a, b)


def test_stacked_kernel_takes_non_contiguous_inputs_and_state(compiled, cfgs):
    ref, ker = _pair(cfgs[4], 4)
    rng = np.random.default_rng(5)
    u, z = _walks(rng, 8, 20, 4)
    blocks = [(u[::2], z[::2]), (u[1::2, :, :][:, ::-1], z[1::2])]
    _compare_runs(ref, ker, blocks)
    ker.xi = np.asfortranarray(np.tile(ker.xi, (1, 1)))  # as an outside assignment could leave it
    ref.xi = ref.xi.copy()
    _compare_runs(ref, ker, [_walks(rng, 4, 10, 4)])


def test_alternating_paths_carry_one_state(compiled, cfgs):
    """The numpy code and the kernel take turns on one filter: the same results as numpy alone."""
    ref = StackedConstantGain(_filters(cfgs[4], 4, False), compiled=False)
    mix = StackedConstantGain(_filters(cfgs[4], 4, True), compiled=True)
    kern, mix._kernel = mix._kernel, None
    rng = np.random.default_rng(6)
    for j, n in enumerate((10, 17, 1, 40, 10, 3)):
        mix._kernel = kern if j % 2 else None
        u, z = _walks(rng, 4, n, 4)
        xr, xm = ref.run(u, z), mix.run(u, z)
        dev = _dev(xr, xm, np.max(np.abs(xr), axis=(0, 1)))
        assert dev[I_F] <= RTOL_FORCES and dev[I_M] <= RTOL_FORCES


@pytest.mark.parametrize("p", [4, 5], ids=["4-measurements", "5-with-yaw-acceleration"])
def test_single_filter_kernel_equals_numpy(compiled, cfgs, p):
    rng = np.random.default_rng(40 + p)
    fr, fk = _filters(cfgs[p], p, False, 1)[0], _filters(cfgs[p], p, True, 1)[0]
    assert fk.compiled and not fr.compiled
    for n in SIZES:
        u, z = _walks(rng, 1, n, p)
        xr, xk = fr.run(u[0], z[0]), fk.run(u[0], z[0])
        assert xr.shape == xk.shape == (n, 6)
        if n:
            dev = _dev(xr, xk, np.max(np.abs(xr), axis=0))
            assert dev[I_F] <= RTOL_FORCES and dev[I_M] <= RTOL_FORCES, dev
            assert np.array_equal(fk.u_prev, u[0, -1]) and np.array_equal(fk.x, xk[-1])
            assert _dev(_parts(fr._xi), _parts(fk._xi), np.max(np.abs(fr._xi))).max() < 1e-9
    fr.reset(u0=np.full(4, 2e-3))
    fk.reset(u0=np.full(4, 2e-3))
    u, z = _walks(rng, 1, 30, p)
    u[0, 7, 1] = np.nan
    xr, xk = fr.run(u[0], z[0]), fk.run(u[0], z[0])
    assert np.array_equal(np.isnan(xr), np.isnan(xk)) and np.isnan(xk[7:]).all() and np.isfinite(xk[:7]).all()
    assert np.array_equal(np.isnan(fr._xi), np.isnan(fk._xi))


def test_single_and_stacked_kernels_give_the_same_bits(compiled, cfgs):
    """One wheelset's arithmetic does not depend on how many run together: the stacked estimator path
    and its per-wheelset reference stay bit-identical with the kernels as without."""
    rng = np.random.default_rng(7)
    fs = _filters(cfgs[5], 5, True)
    st = StackedConstantGain(_filters(cfgs[5], 5, True), compiled=True)
    for n in (10, 17, 1, 200):
        u, z = _walks(rng, 4, n, 5)
        xs = st.run(u, z)
        for i, f in enumerate(fs):
            assert np.array_equal(f.run(u[i], z[i]), xs[i])
            assert np.array_equal(f._xi, st.xi[i])


def _estimator_inputs(cfg, scenario: str, seconds: float):
    """The (u, z) blocks a VehicleEstimator hands its stacked filter over a simulated run (the
    step-by-step calls, where the filter is called from Python)."""
    from edge.estimate.vehicle import VehicleEstimator, block_from_streams
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    res = simulate(load_scenario(scenario, overrides={"duration": seconds}), cfg, frames=False)
    blk = block_from_streams(cfg, res.sensors, speed=res.scenario.speed)
    est = VehicleEstimator(cfg, fused=False)
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    for _, kg, _ in est._kgroups:
        if kg is not None:
            run = kg.run

            def record(u, z, run=run):
                seen.append((np.array(u), np.array(z)))
                return run(u, z)

            kg.run = record
    est.process(blk)
    u = np.concatenate([a for a, _ in seen], axis=1)
    z = np.concatenate([b for _, b in seen], axis=1)
    return u, z


@pytest.mark.parametrize(
    ("p", "scenario"), [(4, "irregular-dry"), (5, "irregular-low")], ids=["default", "two-boxes"]
)
def test_stacked_kernel_on_simulated_estimator_inputs(compiled, cfgs, p, scenario):
    u, z = _estimator_inputs(cfgs[p], scenario, 3.0)
    assert z.shape[2] == p and u.shape[1] > 500
    ref, ker = _pair(cfgs[p], p, u.shape[0])
    cuts = [0, 1, 11, 28, 38, 300, u.shape[1]]
    worst = _compare_runs(
        ref, ker, [(u[:, a:b], z[:, a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    )
    assert worst["forces"] <= RTOL_FORCES
