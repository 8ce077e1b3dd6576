"""Signal conditioning: sensor-box samples on the tick grid -> the estimator's inputs per wheelset.

Steps, per node (sensor box):

1. **Mounting rotation.** ``v_vehicle = R v_box`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)`` from
   ``node.orientation_deg`` (contracts: x forward, y left, z up). Only the lateral specific force a_y and the
   yaw rate r (vehicle axes) are used; gravity sits on z and constant offsets are removed by step 3.
2. **Lever arm.** A box at longitudinal offset x from the centre of the body that carries it (wheelset or
   bogie frame; ``node.position[0]``) sees the lateral motion of that point: y_P = y_c + x sin(psi) ~ y_c +
   x psi, so y_c = y_P - x psi, v_c = v_P - x r and a_c = a_P - x r'. This matters for the bogie box; the
   lateral offset only adds a centripetal -y r^2 term to a_x, which is not used. The correction is applied
   in the filtered domain: y_c = II(a_P) - x I(r), v_c = I(a_P) - x HP(r), a_c = HP(a_P) - x DIFF(r).
3. **Band-limited integration.** Every signal passes through the same LTI filter
   W(s) = HP(s) LP(s): a Butterworth high-pass of order ``conditioning.highpass_order`` (>= 2) at
   ``conditioning.highpass_hz`` and a 2nd-order Butterworth low-pass at ``conditioning.lowpass_hz``.
   Displacement is W(s)/s^2 applied to acceleration, velocity W(s)/s, angle W(s)/s applied to rate, and
   yaw acceleration W(s) s (a band-limited differentiator). Each is realised by the bilinear transform
   (corners pre-warped), so the integrator poles at z = 1 cancel exactly against the high-pass zeros and
   every output is stable and bias-free. Because W is the SAME LTI filter on every input and output of
   the (LTI) wheelset model, the model equations hold exactly for the filtered signals: the filtered states
   and filtered contact forces satisfy eqs 1-9 with the filtered inputs. The estimator therefore estimates
   W-filtered F_FF and M_FF; compare with truth passed through W (see :func:`reference_filter`).

4. **Yaw from the lever arm (optional, ``conditioning.yaw_from_accel_hz``).** A box at lateral offset
   y from its body's centre line sees a_x = a_x0 - psi'' y (the alpha x p term; the body's own
   longitudinal acceleration a_x0 is slow). BMI088-class noise densities (1.7e-3 m/s^2/sqrt(Hz) against
   2.4e-4 rad/s/sqrt(Hz)) make -a_x / y the quieter yaw sensor above f = 1.7e-3 / (2 pi 2.4e-4 y) ~ 1.1 Hz
   at y = 1 m. The yaw rate used is then the 2nd-order complementary blend
   r = L(s) r_gyro + H(s) (psi''_acc / s), L = (2 zeta w s + w^2) / D, H = s^2 / D,
   D = s^2 + 2 zeta w s + w^2, zeta = 1/sqrt(2): exactly r when both sensors are exact (L + H = 1),
   so the model stays exact; the accelerometer branch H(s)/s has no DC gain, so a constant a_x0
   (traction, braking, a pitched box) adds no yaw-rate offset. Because the integrated noise is
   dominated by the band's low end, a crossover well below 1 Hz (0.1 Hz) did best in the simulator.
   Off by default: the simulator has no vertical, pitch or longitudinal wheelset dynamics, so its a_x
   holds nothing but yaw; on a vehicle, an axlebox's large vertical acceleration leaks into a_x through
   any mounting misalignment (0.5 deg: ~1 % of it, more than the yaw signal at low adhesion), and
   longitudinal axlebox vibration adds to it. Check both on track data before turning this on.

5. **Two boxes per wheelset** (a node map with a box on each axlebox of a wheelset, e.g.
   ``config/two-boxes.yaml``; ``partners`` below). The pair is fused into the one column pair the
   wheelset's estimator reads: the lateral acceleration and the gyro yaw rate are the means of the two
   boxes (independent white noise: half the noise power; the mirrored lateral offsets cancel the
   -y r^2 term), the longitudinal accelerations give the yaw acceleration from their difference,
   psi'' = -(a_x,L - a_x,R) / (y_L - y_R) (the common-mode a_x0, traction and braking, cancels), and the
   yaw rate is the complementary blend of 4. with that psi'' above ``conditioning.pair_yaw_crossover_hz``.
   Crossover: the yaw-acceleration noise density of the averaged gyros is 2 pi f n_g / sqrt(2), that of
   the differential accelerometers sqrt(2) n_a / (y_L - y_R); they cross at f = 2 n_a / (2 pi n_g
   (y_L - y_R)) = 1.1 Hz for BMI088-class boxes (n_a 1.7e-3 m/s^2/sqrt(Hz), n_g 2.4e-4 rad/s/sqrt(Hz))
   2 m apart, and the measured spectra (:func:`yaw_noise_crossover`, ``python -m edge.bench sensors``)
   put it at the same place: the accelerometer pair is the quieter yaw sensor everywhere the
   conditioning passes (its high-pass is at 1 Hz). The 2nd-order pair's gyro branch L falls off only as
   2 zeta f_c / f above the crossover, so the crossover goes a decade below that band: 0.1 Hz (the
   M_FF error at mu 0.072 grows monotonically from 0.1 to 3 Hz, docs/sensors.md). M_FF rests on the
   small difference psi_b - psi_w, and a part's accelerometer and gyro filters differ in delay (BMI088:
   2.8 against 3.5 ms), so the bogie boxes' yaw should come from their accelerometers as well
   (``yaw_from_accel_hz``, as config/two-boxes.yaml sets). The same caveat as 4. holds for a vehicle
   (vertical axlebox acceleration leaking into a_x through misalignment does not cancel in the
   difference unless both boxes are aligned alike).
   A missing sample of either box is a missing sample of the wheelset.

Filters are stateful (``sosfilt`` with carried ``zi``), so processing a record in one call or in any split
gives the same output. Per-node resets zero that node's filter states.

The stacked path (:meth:`Conditioner.vehicle_axes_stacked`, :meth:`Conditioner.filter`,
:meth:`Conditioner.wheelsets`, or the three at once, :meth:`Conditioner.signals_stacked`) has a compiled
kernel (``edge/kernels/src/conditioning.c``, docs/kernels-conditioning.md), chosen once at construction
(``compiled=``, :func:`edge.kernels.wanted`); the numpy code here is its reference. Both read and write
the same state arrays in place, so they can alternate between calls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import edge.estimate.filterdesign as fd
import edge.kernels as kernels
from edge.config import ConditioningConfig, EdgeConfig, NodeConfig
from edge.estimate.iir import sosfilt, sosfilt_rows

LP_ORDER = 2  # the anti-noise low-pass (order 2 keeps the differentiator proper)
KINDS = ("acc", "int1", "int2", "diff")  # W, W/s, W/s^2, W s


def rotation_matrix(orientation_deg: tuple[float, float, float] | list[float]) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), taking box axes to vehicle axes."""
    roll, pitch, yaw = np.deg2rad(np.asarray(orientation_deg, dtype=float))
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _analog_w(cfg: ConditioningConfig, fs: float):
    """Zeros, poles, gain of W(s) = HP(s) LP(s) with pre-warped corners (rad/s)."""
    if cfg.highpass_order < 2:
        raise ValueError("conditioning.highpass_order must be >= 2 (double integration of acceleration)")
    if not cfg.highpass_hz < cfg.lowpass_hz < fs / 2:
        raise ValueError(
            f"need highpass_hz < lowpass_hz < fs/2, got {cfg.highpass_hz}, {cfg.lowpass_hz}, fs {fs}"
        )
    whp = 2 * fs * np.tan(np.pi * cfg.highpass_hz / fs)
    wlp = 2 * fs * np.tan(np.pi * cfg.lowpass_hz / fs)
    zh, ph, kh = fd.butter_analog(cfg.highpass_order, whp, "highpass")
    _, pl, kl = fd.butter_analog(LP_ORDER, wlp, "lowpass")
    return np.asarray(zh), np.concatenate([ph, pl]), kh * kl


def design_sos(cfg: ConditioningConfig, fs: float, kind: str) -> np.ndarray:
    """Digital SOS of W(s) times 1 ('acc'), 1/s ('int1'), 1/s^2 ('int2') or s ('diff')."""
    z, p, k = _analog_w(cfg, fs)
    if kind == "acc":
        pass
    elif kind == "int1":
        z = z[1:]  # W/s: one high-pass zero at s = 0 cancels the integrator pole
    elif kind == "int2":
        z = z[2:]
    elif kind == "diff":
        z = np.concatenate([z, [0.0]])
    else:
        raise ValueError(f"unknown filter kind {kind!r}")
    zd, pd, kd = fd.bilinear_zpk(z, p, k, fs)
    return fd.zpk2sos(zd, pd, kd)


def reference_filter(cfg: ConditioningConfig, fs: float) -> np.ndarray:
    """SOS of W itself: pass truth through this to compare it with the estimates on equal terms."""
    return design_sos(cfg, fs, "acc")


@dataclass
class WheelsetSignals:
    """Conditioned (W-filtered) signals of one wheelset over a segment, all (N,) arrays."""

    z: np.ndarray  # (N, 4) measurements [ay_w, r_w, y_w, psi_w]
    u: np.ndarray  # (N, 4) inputs [y_b, vy_b, psi_b, r_b] (bogie centre)
    vy_w: np.ndarray  # wheelset lateral velocity (for the lateral creepage)
    yaw_acc_w: np.ndarray  # wheelset yaw acceleration (the paper's normaliser)


def yaw_blend_sos(crossover_hz: float, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Digital SOS of the complementary pair (L(s) on the gyro rate, H(s)/s on the yaw acceleration)."""
    w = 2 * fs * np.tan(np.pi * crossover_hz / fs)
    zeta = 1.0 / np.sqrt(2.0)
    den = [1.0, 2 * zeta * w, w * w]
    low = fd.bilinear_zpk(*fd.tf2zpk([2 * zeta * w, w * w], den), fs)
    high = fd.bilinear_zpk(*fd.tf2zpk([1.0, 0.0], den), fs)  # H(s)/s = s / D
    return fd.zpk2sos(*low), fd.zpk2sos(*high)


_ROTATION_SUM: list[tuple[int, int, bool]] = []  # the probe's answer, once per process


def rotation_summation() -> tuple[int, int, bool]:
    """How this process's numpy sums the 3x3 products of :meth:`Conditioner.vehicle_axes_stacked`
    (BLAS), for a block of one sample (a matrix-vector product) and of more (a matrix product): the
    summation order of the kernel's ``rot()`` that gives the same bits, signed zeros included (0
    rounded products in index order, 1 and 2 fused multiply-adds as OpenBLAS's FMA kernels chain
    them), or 0 when none does
    (then the kernel's rotations agree to ~1e-16 relative instead of in bits); and whether both were
    found (the kernel then gives the reference's bits throughout). Found once per process
    by comparing numpy's products with the kernel's ``ae_conditioning_rotate`` on random data, in the
    array shapes the reference uses (stacked and per node)."""
    if not _ROTATION_SUM:
        fn = kernels.function(
            "ae_conditioning_rotate", [kernels.I64, kernels.F64, kernels.F64, kernels.I64, kernels.F64]
        )
        rng = np.random.default_rng(20261217)
        answer = []
        for rows, sizes in ((64, (1,)), (2, (2, 3, 10, 700))):
            R = np.stack([rotation_matrix(rng.normal(0.0, 30.0, 3)) for _ in range(rows)])
            ok = {0: True, 1: True, 2: True}
            for n in sizes:
                x = rng.normal(size=(rows, n, 6)) * 5.0
                x[rng.random(x.shape) < 0.2] = 0.0  # zeros and signed zeros: the sign of a zero result
                x[rng.random(x.shape) < 0.1] = -0.0
                for got in (x[:, :, 0:3] @ R.transpose(0, 2, 1), (x[0][:, 0:3] @ R[0].T)[None]):
                    for order in ok:
                        for k in range(got.shape[0]):
                            v = np.ascontiguousarray(x[k, :, 0:3])
                            out = np.empty((n, 3))
                            fn(n, kernels.ptr(v), kernels.ptr(R[k]), order, kernels.ptr(out))
                            same = np.array_equal(
                                out.view(np.uint64), np.ascontiguousarray(got[k]).view(np.uint64)
                            )
                            ok[order] = ok[order] and bool(same)
            answer.append(next((order for order, good in ok.items() if good), -1))
        _ROTATION_SUM.append((max(answer[0], 0), max(answer[1], 0), min(answer) >= 0))
    return _ROTATION_SUM[0]


class Conditioner:
    """Stateful conditioning of the nodes of one vehicle (the nodes that feed wheelset estimators).

    ``partners`` maps a wheelset node's name to the box on that wheelset's other axlebox: the pair is
    fused into the node's columns (5. above); the partner has no columns of its own.
    """

    def __init__(
        self,
        cfg: EdgeConfig,
        fs: float,
        nodes: list[NodeConfig],
        partners: dict[str, NodeConfig] | None = None,
        compiled: bool | None = None,
    ) -> None:
        """``compiled``: the compiled kernel for the stacked path (None: ``ADHESION_EDGE_KERNELS``)."""
        self.cfg = cfg
        self.fs = fs
        self.nodes = list(nodes)
        self.names = [n.name for n in self.nodes]
        self.partners = {k: v.name for k, v in (partners or {}).items()}
        self.primary_of = {v: k for k, v in self.partners.items()}
        boxes = [*self.nodes, *(partners or {}).values()]
        self.R = {n.name: rotation_matrix(n.orientation_deg) for n in boxes}
        self.lever = {n.name: float(n.position[0]) for n in self.nodes}
        c = cfg.conditioning
        # a fused pair: lever arm of the pair's mid-point, lateral distance y_L - y_R of the two boxes
        self.pair_span: dict[str, float] = {}
        for name, q in (partners or {}).items():
            node = self.nodes[self.names.index(name)]
            self.lever[name] = 0.5 * (float(node.position[0]) + float(q.position[0]))
            self.pair_span[name] = float(node.position[1]) - float(q.position[1])
        # boxes whose yaw rate blends in -a_x / y (see 4. above)
        self.yaw_arm = {
            n.name: float(n.position[1])
            for n in self.nodes
            if c.yaw_from_accel_hz is not None
            and abs(float(n.position[1])) >= c.yaw_from_accel_min_offset
            and n.name not in self.partners
        }
        if self.yaw_arm:
            self.blend = yaw_blend_sos(c.yaw_from_accel_hz, fs)
            self.blend_unit = (fd.sosfilt_zi(self.blend[0]), fd.sosfilt_zi(self.blend[1]))
        self.pair_blend = None
        if self.partners and c.pair_yaw_crossover_hz is not None:
            sos = yaw_blend_sos(c.pair_yaw_crossover_hz, fs)
            self.pair_blend = (sos, (fd.sosfilt_zi(sos[0]), fd.sosfilt_zi(sos[1])))
        self.sos = {
            k: np.ascontiguousarray(design_sos(cfg.conditioning, fs, k), dtype=np.float64) for k in KINDS
        }
        self.ncol = 2 * len(self.nodes)  # per node: lateral acceleration, yaw rate
        # filter state giving a steady output for a constant unit input (per filter kind)
        self.zi_unit = {k: fd.sosfilt_zi(s) for k, s in self.sos.items()}
        self._plans: dict = {}
        self._stack_idx: dict = {}
        self._init_state()
        self.compiled = kernels.wanted(compiled)
        if self.compiled:
            self._init_kernel()
        self.reset()

    def _init_state(self) -> None:
        """The carried state, allocated once and always changed in place (the kernel holds pointers).

        W-filters: kind k's state ``self.zi[k]`` (sections, 2, ncol) is a view of a C-contiguous
        (ncol, sections, 2) block (``self._zc[k]``, the layout scipy's ``_sosfilt`` and the kernel use) of
        one buffer. Yaw blends: one row of ``self._bstate`` per blended node (low branch's sections,
        then the high branch's), ``self._bunprimed[i]`` 1 until its first sample primes it."""
        ncol = self.ncol
        ns = [self.sos[k].shape[0] for k in KINDS]
        self._soff = np.concatenate([[0], np.cumsum(ns)]).astype(np.int64)
        self._sos_all = np.ascontiguousarray(np.concatenate([self.sos[k] for k in KINDS]), dtype=np.float64)
        self._zunit_all = np.ascontiguousarray(np.concatenate([self.zi_unit[k] for k in KINDS]), dtype=float)
        self._zbuf = np.zeros(2 * ncol * int(self._soff[-1]))
        self.unprimed = np.ones(ncol, dtype=bool)
        # blend filters: the yaw-arm set (4.), then the pair set (5.), each (low, high) branch
        yaw_set = self.blend if self.yaw_arm else (np.zeros((0, 6)), np.zeros((0, 6)))
        pair_set = self.pair_blend[0] if self.pair_blend is not None else (np.zeros((0, 6)), np.zeros((0, 6)))
        sets = [*yaw_set, *pair_set]
        self._bsec = np.array([s.shape[0] for s in sets], dtype=np.int64)
        self._bsos = np.ascontiguousarray(np.concatenate(sets), dtype=np.float64)
        none = (np.zeros((0, 2)), np.zeros((0, 2)))
        units = [
            *(self.blend_unit if self.yaw_arm else none),
            *(self.pair_blend[1] if self.pair_blend else none),
        ]
        self._bunit = np.ascontiguousarray(np.concatenate(units), dtype=np.float64)
        blended = [*self.yaw_arm, *(self.partners if self.pair_blend is not None else ())]
        self._blend_index = {name: i for i, name in enumerate(blended)}
        self._bstride = 2 * max(int(self._bsec[0] + self._bsec[1]), int(self._bsec[2] + self._bsec[3]), 1)
        self._bstate = np.zeros((len(blended), self._bstride))
        self._bunprimed = np.ones(len(blended), dtype=np.uint8)
        self._state_views()

    def _state_views(self) -> None:
        """The per-kind and per-node views of the state buffers (rebuilt for a copy, whose arrays
        would otherwise no longer share memory)."""
        ncol, ns = self.ncol, np.diff(self._soff)
        self._zc = {
            k: self._zbuf[2 * ncol * self._soff[i] : 2 * ncol * self._soff[i + 1]].reshape(ncol, ns[i], 2)
            for i, k in enumerate(KINDS)
        }
        self.zi = {k: z.transpose(1, 2, 0) for k, z in self._zc.items()}
        self._bviews: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, i in self._blend_index.items():
            nl, nh = (
                (self._bsec[2], self._bsec[3]) if name in self.partners else (self._bsec[0], self._bsec[1])
            )
            row = self._bstate[i]
            self._bviews[name] = (row[: 2 * nl].reshape(nl, 2), row[2 * nl : 2 * (nl + nh)].reshape(nh, 2))

    def __getstate__(self) -> dict:
        """Copies and pickles without the kernel's functions and cached pointers (which would point
        into the original's arrays); :meth:`__setstate__` takes the copy's own."""
        drop = ("_k_", "_p_", "_last_")
        views = ("_scratch", "_zc", "zi", "_bviews")
        return {k: v for k, v in self.__dict__.items() if not k.startswith(drop) and k not in views}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._state_views()
        if self.compiled:
            self._init_kernel()

    def _init_kernel(self) -> None:
        """ctypes functions and the pointers of the state arrays (which are never reallocated)."""
        P, I = kernels.F64, kernels.I64
        self._k_axes = kernels.function("ae_conditioning_axes", [I, I, P, I, I, I, P, P, P, P, P, P, I, P, P])
        self._k_filter = kernels.function("ae_conditioning_filter", [I, I, P, I, P, P, P, P, P, P])
        self._k_wheelsets = kernels.function("ae_conditioning_wheelsets", [I, I, P, I, P, P, P])
        self._k_stacked = kernels.function(
            "ae_conditioning_stacked", [I, I, P, I, I, I, *[P] * 6, I, P, I, *[P] * 5, I, *[P] * 4]
        )
        u8 = np.uint8
        self._fma_sum = rotation_summation()
        self._p_blend = (
            kernels.ptr(self._bsec, np.int64),
            kernels.ptr(self._bsos),
            kernels.ptr(self._bunit),
            kernels.ptr(self._bstate),
            self._bstride,
            kernels.ptr(self._bunprimed, u8),
        )
        self._p_bank = (
            len(KINDS),
            kernels.ptr(self._soff, np.int64),
            kernels.ptr(self._sos_all),
            kernels.ptr(self._zunit_all),
            kernels.ptr(self._zbuf),
            kernels.ptr(self.unprimed, np.bool_),
        )
        self._k_plans: dict = {}
        self._k_pairs: dict = {}
        self._last_raw: tuple = (None, 0)  # (the raw vehicle_axes_stacked() returned, its pointer)
        self._last_f: tuple | None = None  # (the dict filter() returned, its buffer's pointer, the buffer)
        self._scratch = np.empty(0)
        self._p_scratch = kernels.ptr(self._scratch)

    def reset(self, names: list[str] | None = None) -> None:
        """Restart the filters of ``names`` (default: all nodes).

        The next sample primes them in steady state for that sample's value, so a constant offset
        (sensor bias, a tilted box's share of gravity) starts without a transient instead of ringing
        through the integrators for several seconds.
        """
        if names is None:  # in place: the kernel holds the arrays' pointers
            self._zbuf[:] = 0.0
            self.unprimed[:] = True
            self._bstate[:] = 0.0
            self._bunprimed[:] = 1
            return
        # a partner box restarts the columns of the pair it is fused into
        names = list(dict.fromkeys(self.primary_of.get(n, n) for n in names))
        for name in names:
            j = self.names.index(name)
            for zi in self.zi.values():
                zi[:, :, 2 * j : 2 * j + 2] = 0.0
            self.unprimed[2 * j : 2 * j + 2] = True
            if name in self._blend_index:
                self._bunprimed[self._blend_index[name]] = 1

    def vehicle_axes(self, data: dict[str, np.ndarray]) -> np.ndarray:
        """(N, 2*nodes) raw [a_y, r] per node in vehicle axes (non-finite values replaced by 0)."""
        cols = []
        for name in self.names:
            x = data[name]
            acc = x[:, 0:3] @ self.R[name].T
            gyr = x[:, 3:6] @ self.R[name].T
            if name in self.partners:
                ay, rate = self._fuse_pair(name, acc, gyr, data[self.partners[name]])
                cols.append(ay)
                cols.append(rate)
                continue
            cols.append(acc[:, 1])
            cols.append(self._yaw_rate(name, gyr[:, 2], acc[:, 0]) if name in self.yaw_arm else gyr[:, 2])
        raw = np.column_stack(cols) if cols else np.zeros((0, 0))
        return np.where(np.isfinite(raw), raw, 0.0)

    def vehicle_axes_stacked(self, x: np.ndarray, order: list[str]) -> np.ndarray:
        """:meth:`vehicle_axes` of stacked node data ``x`` (K, N, 6), node ``order[k]`` in row k: the
        boxes with a plain rotation (no pair, no yaw blend) in one stacked matrix product (each slice
        the bits of the per-node product), the others as in :meth:`vehicle_axes`."""
        if self.compiled:
            return self._axes_kernel(x, order)
        key = tuple(order)
        plan = self._plans.get(key)
        if plan is None:
            row = {name: k for k, name in enumerate(order)}
            plain = [
                j
                for j, name in enumerate(self.names)
                if name not in self.partners and name not in self.yaw_arm
            ]
            rows = np.array([row[self.names[j]] for j in plain], dtype=np.int64)
            every = rows.tolist() == list(range(len(order))) and len(plain) == len(order)
            rt = np.stack([self.R[self.names[j]] for j in plain]).transpose(0, 2, 1) if plain else None
            cols = np.array(plain, dtype=np.int64)
            others = [j for j in range(len(self.names)) if j not in plain]
            plan = (slice(None) if every else rows, rt, 2 * cols, 2 * cols + 1, others, row)
            self._plans[key] = plan
        rows, rt, ca, cr, others, row = plan
        n = x.shape[1]
        raw = np.empty((n, self.ncol))
        if rt is not None:
            xp = x[rows]
            acc = xp[:, :, 0:3] @ rt
            gyr = xp[:, :, 3:6] @ rt
            raw[:, ca] = acc[:, :, 1].T
            raw[:, cr] = gyr[:, :, 2].T
        for j in others:
            name = self.names[j]
            xn = x[row[name]]
            acc = xn[:, 0:3] @ self.R[name].T
            gyr = xn[:, 3:6] @ self.R[name].T
            if name in self.partners:
                ay, rate = self._fuse_pair(name, acc, gyr, x[row[self.partners[name]]])
            else:
                ay, rate = acc[:, 1], self._yaw_rate(name, gyr[:, 2], acc[:, 0])
            raw[:, 2 * j] = ay
            raw[:, 2 * j + 1] = rate
        return np.where(np.isfinite(raw), raw, 0.0)

    def _fuse_pair(
        self, name: str, acc: np.ndarray, gyr: np.ndarray, other: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(lateral acceleration, yaw rate) of a two-box wheelset (5. above), vehicle axes."""
        q = self.partners[name]
        acc_q = other[:, 0:3] @ self.R[q].T
        gyr_q = other[:, 3:6] @ self.R[q].T
        ay = 0.5 * (acc[:, 1] + acc_q[:, 1])
        rate = 0.5 * (gyr[:, 2] + gyr_q[:, 2])
        if self.pair_blend is None:
            return ay, rate
        # a_x = a_x0 - psi'' y on each box: the difference over the boxes' lateral distance is -psi''
        yaw_acc = -(acc[:, 0] - acc_q[:, 0]) / self.pair_span[name]
        return ay, self._yaw_rate(name, rate, yaw_acc, blend=self.pair_blend, accel_is_yaw_acc=True)

    def _yaw_rate(
        self,
        name: str,
        rate: np.ndarray,
        ax: np.ndarray,
        *,
        blend: tuple | None = None,
        accel_is_yaw_acc: bool = False,
    ) -> np.ndarray:
        """Gyro yaw rate blended with -a_x / y (or a given yaw acceleration) above the crossover
        (stateful, primed like the W filters)."""
        rate = np.where(np.isfinite(rate), rate, 0.0)
        if accel_is_yaw_acc:
            yaw_acc = np.where(np.isfinite(ax), ax, 0.0)
        else:
            yaw_acc = np.where(np.isfinite(ax), -ax / self.yaw_arm[name], 0.0)
        if rate.shape[0] == 0:
            return rate
        (low, high), unit = blend if blend is not None else (self.blend, self.blend_unit)
        i = self._blend_index[name]
        zi = self._bviews[name]
        if self._bunprimed[i]:  # steady state for the first sample (L has unit DC gain, H(s)/s none)
            zi = (unit[0] * rate[0], unit[1] * 0.0)
        r_low, z_low = sosfilt(low, rate, zi=zi[0])
        r_high, z_high = sosfilt(high, yaw_acc, zi=zi[1])
        self._bviews[name][0][...] = z_low
        self._bviews[name][1][...] = z_high
        self._bunprimed[i] = 0
        return r_low + r_high

    def filter(self, raw: np.ndarray) -> dict[str, np.ndarray]:
        """Run the four filters over raw (N, ncol), carrying state."""
        if self.compiled:
            return self._filter_kernel(raw)
        out = {}
        if raw.shape[0] and self.unprimed.any():
            cols = np.flatnonzero(self.unprimed)
            for k, zi in self.zi.items():
                zi[:, :, cols] = self.zi_unit[k][:, :, None] * raw[0, cols][None, None, :]
            self.unprimed[:] = False
        if raw.shape[0] and sosfilt_rows is not None:
            # the kernel's own layout: rows (C, N), states (C, S, 2); one transposed copy of raw
            xt = np.array(raw.T, order="C")
            for k, sos in self.sos.items():
                xs = xt.copy()
                sosfilt_rows(sos, xs, self._zc[k])  # the carried state, in place
                out[k] = xs.T
            return out
        for k, sos in self.sos.items():
            out[k], zf = sosfilt(sos, raw, axis=0, zi=self.zi[k])
            self.zi[k][...] = zf
        return out

    def wheelsets(self, f: dict[str, np.ndarray], pairs: list[tuple[str, str]]) -> WheelsetSignals:
        """:meth:`wheelset` of several wheelsets at once, stacked: z, u (W, N, 4), vy_w, yaw_acc_w (W, N)
        (the same arithmetic per element; the column indices and lever arms are looked up once)."""
        key = tuple(pairs)
        idx = self._stack_idx.get(key)
        if idx is None:
            jw = np.array([self.names.index(w) for w, _ in pairs])
            jb = np.array([self.names.index(b) for _, b in pairs])
            xw = np.array([self.lever[w] for w, _ in pairs])
            xb = np.array([self.lever[b] for _, b in pairs])
            idx = (2 * jw, 2 * jw + 1, 2 * jb, 2 * jb + 1, xw, xb)
            self._stack_idx[key] = idx
        if self.compiled:
            return self._wheelsets_kernel(f, pairs)
        aw, rw, ab, rb, xw, xb = idx
        acc, int1, int2, diff = f["acc"], f["int1"], f["int2"], f["diff"]
        acc_rw, int1_rw, acc_rb, int1_rb = acc[:, rw].T, int1[:, rw].T, acc[:, rb].T, int1[:, rb].T
        w, n = acc_rw.shape
        xw, xb = xw[:, None], xb[:, None]
        z = np.empty((w, n, 4))  # [ay_w, r_w, y_w, psi_w] as wheelset() builds them
        np.subtract(acc[:, aw].T, xw * diff[:, rw].T, out=z[:, :, 0])
        z[:, :, 1] = acc_rw
        np.subtract(int2[:, aw].T, xw * int1_rw, out=z[:, :, 2])
        z[:, :, 3] = int1_rw
        vy_w = int1[:, aw].T - xw * acc_rw
        u = np.empty((w, n, 4))  # [y_b, vy_b, psi_b, r_b]
        np.subtract(int2[:, ab].T, xb * int1_rb, out=u[:, :, 0])
        np.subtract(int1[:, ab].T, xb * acc_rb, out=u[:, :, 1])
        u[:, :, 2] = int1_rb
        u[:, :, 3] = acc_rb
        return WheelsetSignals(z=z, u=u, vy_w=vy_w, yaw_acc_w=diff[:, rw].T)

    def signals_stacked(
        self, x: np.ndarray, order: list[str], pairs: list[tuple[str, str]]
    ) -> WheelsetSignals:
        """``wheelsets(filter(vehicle_axes_stacked(x, order)), pairs)``: with the kernel, one call."""
        if not self.compiled:
            return self.wheelsets(self.filter(self.vehicle_axes_stacked(x, order)), pairs)
        x, sk, sn, pplan = self._axes_args(x, order)
        pidx, w = self._pairs_args(pairs)
        n = x.shape[1]
        need = n * self.ncol * (1 + len(KINDS))
        if self._scratch.shape[0] < need:
            self._scratch = np.empty(max(need, 2 * self._scratch.shape[0]))
            self._p_scratch = kernels.ptr(self._scratch)
        buf = np.empty(10 * w * n)
        head = (n, len(self.names), x.ctypes.data, sk, sn, self._fma_sum[n > 1])
        rc = self._k_stacked(
            *head, *pplan, *self._p_blend, *self._p_bank, w, *pidx, self._p_scratch, buf.ctypes.data
        )
        if rc:
            raise RuntimeError(f"ae_conditioning_stacked failed ({rc})")
        self._last_f = None
        return self._signals_from(buf, w, n)

    # --- the compiled kernel (edge/kernels/src/conditioning.c) ---------------------------------------
    def _axes_args(self, x: np.ndarray, order: list[str]) -> tuple[np.ndarray, int, int, tuple[int, int]]:
        """x checked (float64, unit channel stride) with its row and sample strides (in elements), and the
        pointers of the plan for ``order`` (built once per order)."""
        key = tuple(order)
        plan = self._k_plans.get(key)
        if plan is None:
            row = {name: k for k, name in enumerate(order)}
            ip = np.zeros((len(self.names), 4), dtype=np.int64)
            dp = np.zeros((len(self.names), 19))
            for j, name in enumerate(self.names):
                ip[j, 1] = row[name]
                dp[j, 0:9] = self.R[name].ravel()
                if name in self.partners:
                    q = self.partners[name]
                    ip[j, 0] = 2 if self.pair_blend is None else 3
                    ip[j, 2] = row[q]
                    dp[j, 9:18] = self.R[q].ravel()
                    dp[j, 18] = self.pair_span[name]
                elif name in self.yaw_arm:
                    ip[j, 0] = 1
                    dp[j, 18] = self.yaw_arm[name]
                ip[j, 3] = self._blend_index.get(name, 0)
            top = int(ip[:, 1:3].max()) if len(self.names) else -1
            plan = (ip, dp, (kernels.ptr(ip, np.int64), kernels.ptr(dp)), top)
            self._k_plans[key] = plan
        if x.ndim != 3 or x.shape[2] < 6:
            raise ValueError(f"stacked node data must be (nodes, N, 6), got {x.shape}")
        if x.shape[0] <= plan[3]:
            raise IndexError(f"stacked node data has {x.shape[0]} rows, the node order {len(order)}")
        st = x.strides
        if x.dtype != np.float64 or st[2] != 8 or st[0] % 8 or st[1] % 8:
            x = np.ascontiguousarray(x, dtype=np.float64)
            st = x.strides
        return x, st[0] // 8, st[1] // 8, plan[2]

    def _pairs_args(self, pairs: list[tuple[str, str]]) -> tuple[tuple[int, int], int]:
        key = tuple(pairs)
        got = self._k_pairs.get(key)
        if got is None:
            idx = np.array(
                [
                    [2 * self.names.index(w), 2 * self.names.index(w) + 1]
                    + [2 * self.names.index(b), 2 * self.names.index(b) + 1]
                    for w, b in pairs
                ],
                dtype=np.int64,
            ).reshape(len(pairs), 4)
            lev = np.array([[self.lever[w], self.lever[b]] for w, b in pairs], dtype=np.float64).reshape(
                len(pairs), 2
            )
            got = (idx, lev, (kernels.ptr(idx, np.int64), kernels.ptr(lev)), len(pairs))
            self._k_pairs[key] = got
        return got[2], got[3]

    @staticmethod
    def _signals_from(buf: np.ndarray, w: int, n: int) -> WheelsetSignals:
        """z, u, vy_w, yaw_acc_w as views of the kernel's one output buffer (10 w n)."""
        m = w * n
        return WheelsetSignals(
            z=buf[: 4 * m].reshape(w, n, 4),
            u=buf[4 * m : 8 * m].reshape(w, n, 4),
            vy_w=buf[8 * m : 9 * m].reshape(w, n),
            yaw_acc_w=buf[9 * m :].reshape(w, n),
        )

    def _axes_kernel(self, x: np.ndarray, order: list[str]) -> np.ndarray:
        x, sk, sn, pplan = self._axes_args(x, order)
        n = x.shape[1]
        raw = np.empty((n, self.ncol))
        praw = raw.ctypes.data
        self._last_raw = (raw, praw)  # filter() of this raw reuses the pointer
        rc = self._k_axes(
            n,
            len(self.names),
            x.ctypes.data,
            sk,
            sn,
            self._fma_sum[n > 1],
            *pplan,
            *self._p_blend,
            praw,
        )
        if rc:
            raise RuntimeError(f"ae_conditioning_axes failed ({rc})")
        return raw

    def _filter_kernel(self, raw: np.ndarray) -> dict[str, np.ndarray]:
        if raw.ndim != 2 or raw.shape[1] != self.ncol:
            raise ValueError(f"raw must be (N, {self.ncol}), got {raw.shape}")
        if raw is self._last_raw[0]:
            praw = self._last_raw[1]
        else:
            if raw.dtype != np.float64 or not raw.flags.c_contiguous:
                raw = np.ascontiguousarray(raw, dtype=np.float64)
            praw = raw.ctypes.data
        n = raw.shape[0]
        buf = np.empty((len(KINDS), self.ncol, n))
        pbuf = buf.ctypes.data
        rc = self._k_filter(n, self.ncol, praw, *self._p_bank, pbuf)
        if rc:
            raise RuntimeError(f"ae_conditioning_filter failed ({rc})")
        out = {k: buf[i].T for i, k in enumerate(KINDS)}
        self._last_f = (out, pbuf, buf)
        return out

    def _wheelsets_kernel(self, f: dict[str, np.ndarray], pairs: list[tuple[str, str]]) -> WheelsetSignals:
        last = self._last_f
        n = f["acc"].shape[0]
        if last is not None and all(f[k] is v for k, v in last[0].items()):
            pf = last[1]  # filter()'s own buffer (4, ncol, N)
        else:
            if any(f[k].shape != (n, self.ncol) for k in KINDS):
                raise ValueError(f"filtered signals must be (N, {self.ncol}) each")
            fb = np.ascontiguousarray(np.stack([f[k].T for k in KINDS]), dtype=np.float64)
            pf = fb.ctypes.data
        pidx, w = self._pairs_args(pairs)
        buf = np.empty(10 * w * n)
        rc = self._k_wheelsets(n, self.ncol, pf, w, *pidx, buf.ctypes.data)
        if rc:
            raise RuntimeError(f"ae_conditioning_wheelsets failed ({rc})")
        return self._signals_from(buf, w, n)

    def wheelset(self, f: dict[str, np.ndarray], ws_node: str, bg_node: str) -> WheelsetSignals:
        """Assemble one wheelset's measurement and input vectors from the filtered node signals."""
        jw, jb = self.names.index(ws_node), self.names.index(bg_node)
        aw, rw = 2 * jw, 2 * jw + 1
        ab, rb = 2 * jb, 2 * jb + 1
        xw, xb = self.lever[ws_node], self.lever[bg_node]
        ay_w = f["acc"][:, aw] - xw * f["diff"][:, rw]
        vy_w = f["int1"][:, aw] - xw * f["acc"][:, rw]
        y_w = f["int2"][:, aw] - xw * f["int1"][:, rw]
        z = np.column_stack([ay_w, f["acc"][:, rw], y_w, f["int1"][:, rw]])
        y_b = f["int2"][:, ab] - xb * f["int1"][:, rb]
        vy_b = f["int1"][:, ab] - xb * f["acc"][:, rb]
        u = np.column_stack([y_b, vy_b, f["int1"][:, rb], f["acc"][:, rb]])
        return WheelsetSignals(z=z, u=u, vy_w=vy_w, yaw_acc_w=f["diff"][:, rw])


def yaw_noise_crossover(f: np.ndarray, rate_psd: np.ndarray, yaw_acc_psd: np.ndarray) -> float | None:
    """The frequency (Hz) above which the accelerometer-derived yaw acceleration is the quieter yaw sensor.

    ``rate_psd``: one-sided noise spectrum of the gyro yaw rate, (rad/s)^2/Hz; ``yaw_acc_psd``: that of
    the accelerometer-derived yaw acceleration, (rad/s^2)^2/Hz, both at the frequencies ``f`` (e.g. from
    Welch's method). The gyro's noise as a yaw acceleration is (2 pi f)^2 ``rate_psd``. Both spectra are
    averaged in third-octave bands (an estimated spectrum scatters bin to bin) and the crossover is the
    lowest band edge where the gyro turns from the quieter to the noisier, log-interpolated between
    band centres. None when they do not cross that way.
    """
    f = np.asarray(f, dtype=float)
    keep = f > 0
    f = f[keep]
    if f.shape[0] < 2:
        return None
    gyro = (2 * np.pi * f) ** 2 * np.asarray(rate_psd, dtype=float)[keep]
    acc = np.asarray(yaw_acc_psd, dtype=float)[keep]
    edges = f[0] * 2.0 ** (np.arange(0.0, np.log2(f[-1] / f[0]) + 1.0 / 3.0, 1.0 / 3.0))
    centres, ratio = [], []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (f >= lo) & (f < hi)
        if not sel.any():
            continue
        centres.append(np.sqrt(lo * hi))
        g, a = float(np.mean(gyro[sel])), float(np.mean(acc[sel]))
        ratio.append(np.log(max(g, 1e-300)) - np.log(max(a, 1e-300)))  # > 0: the gyro the noisier
    for i in range(1, len(ratio)):
        if ratio[i - 1] <= 0.0 < ratio[i]:
            w = -ratio[i - 1] / (ratio[i] - ratio[i - 1])
            return float(np.exp(np.log(centres[i - 1]) + w * (np.log(centres[i]) - np.log(centres[i - 1]))))
    return None
