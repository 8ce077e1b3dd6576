"""The noise-free force/moment floor and its causes (``python -m edge.bench.moment_floor [out.png]``).

Noise-free boxes (noise densities, biases and bias walks zero) on the paper's three 60 s cases
(``config/scenarios/irregular-*.yaml``, the estimator bench's levels and band). Each row removes one
candidate cause of the floor, the others kept, and prints the worst wheelset's correlation and RMS error
/ truth RMS of F_FF and M_FF and the worst absolute moment error (N m):

* ``exact, datasheet filters``: the estimator model sampled by the matrix exponential (the former
  default) and the boxes' own 64 Hz (gyro) / 80 Hz (accelerometer) 2nd-order low-pass and quantisation;
* ``tustin, datasheet filters``: the model sampled by the trapezoidal rule (``estimator.tuning.
  discretisation: tustin``), matched to the conditioning's bilinear integrators;
* ``tustin, no sensor filter``: the boxes' low-pass and quantisation removed in the simulator;
* ``... truth delayed dt/2``: the same estimates against the truth half a sample (2.5 ms at 200 Hz) late.
  A random-walk force state enters the measured motion only through the next sample, so a causal
  filter's F_FF/M_FF at tick k describe the interval (k-1, k], centred dt/2 earlier;
* ``tustin, datasheet filters, truth through them and dt/2``: the truth passed through the boxes' own
  low-pass (gyro's for M, accelerometer's for F) and delayed dt/2: what is left of the floor then
  (and the same with the exact discretisation, for the choice of the default);
* ``yaw acceleration measured (algebraic)``: F_FF and M_FF solved from eqs 1-6 on the conditioned
  signals with the conditioning's yaw acceleration (the bilinear W s of the rate, no phase error) in
  place of the filter's inference: what adding it as a measurement would give (no filter lag).

The figure (default ``moment_floor.png``) shows wheelset 1 at mu 0.072: estimate, truth and the truth
passed through the boxes' filters and the half-sample delay, and the error spectra of the rows.
"""

from __future__ import annotations

import dataclasses
import logging
import sys

import numpy as np
from scipy.signal import butter, sosfilt, welch

from edge.bench.estimator import BAND, LEVELS
from edge.config import load_config
from edge.estimate.conditioning import reference_filter
from edge.estimate.vehicle import VehicleEstimator, block_from_streams
from edge.sim.sensors import sense_box


def _clean(sensor):
    return dataclasses.replace(
        sensor,
        accel_noise_density=0.0,
        gyro_noise_density=0.0,
        accel_bias=0.0,
        gyro_bias=0.0,
        accel_bias_walk=0.0,
        gyro_bias_walk=0.0,
    )


def _sense(res, params, *, nodes=None, bogie_params=None):
    """Re-sample every box of ``res`` with ``params`` (the simulator's own seeds: same noise as the run).

    ``nodes``: the boxes of another node map instead of the run's (e.g. config/two-boxes.yaml: a box on
    each axlebox; every box draws from its own seed, by name, as in the simulator); ``bogie_params``:
    another part on the bogie frames.
    """
    from edge.sim.frames import FrameEncoder
    from edge.sim.run import _SEED_SENSOR, _dbc_scales, _name_tag, _rng

    sc = res.scenario
    enc = FrameEncoder(res.config)
    out = {}
    for node in res.config.nodes if nodes is None else nodes:
        ra, la, rg, lg = _dbc_scales(enc, node)
        part = bogie_params if bogie_params is not None and node.role == "bogie" else params
        out[node.name] = sense_box(
            node,
            res.motion,
            part,
            sample_rate=sc.output.sample_rate,
            start_time=sc.start_time,
            duration=sc.duration,
            rng=_rng(sc.seed, _SEED_SENSOR, _name_tag(node.name)),
            accel_resolution=ra,
            accel_limit=la,
            gyro_resolution=rg,
            gyro_limit=lg,
        )
    return out


def _figures(cfg, series, res, ws, key, *, delay=0.0, sensor_fc=None, order=2, skip=8.0):
    """Correlation, RMS error / truth RMS, RMS error, and the band-passed (estimate, truth) series."""
    fs = 1.0 / cfg.align.step
    band = butter(2, BAND, "bandpass", fs=fs, output="sos")
    W = reference_filter(cfg.conditioning, fs)
    s = series[ws]
    t_truth = res.truth.t
    col = res.truth.column(ws, key)
    if sensor_fc is not None:  # the box's own low-pass, run on the truth's (fine) grid
        fs_t = 1.0 / float(np.median(np.diff(t_truth)))
        if sensor_fc < 0.45 * fs_t:
            col = sosfilt(butter(order, sensor_fc, fs=fs_t, output="sos"), col)
    true = np.interp(s["t"] - delay, t_truth, col)
    e = sosfilt(band, s[key])
    g = sosfilt(band, sosfilt(W, true))
    sl = s["t"] >= s["t"][0] + skip
    rms = float(np.std(g[sl]))
    err = float(np.sqrt(np.mean((e - g)[sl] ** 2)))
    return float(np.corrcoef(e[sl], g[sl])[0, 1]), err / rms, err, e[sl], g[sl], s["t"][sl]


def _algebraic(cfg, block) -> tuple[dict, list[int]]:
    """F_FF and M_FF solved from eqs 1-6 on the conditioned signals, with the conditioning's yaw
    acceleration (bilinear W s of the rate) measured instead of inferred: what a 5th measurement row
    (psi_w'' with direct feed-through) would give the filter. No Kalman filter, so no force-state lag."""
    from edge.estimate.model import wheelset_lever

    est = VehicleEstimator(cfg)
    cond = est.conditioner
    filt = cond.filter(cond.vehicle_axes({k: block.data[k] for k in est.node_names}))
    v = cfg.vehicle
    p = v.primary
    damp = cfg.estimator.include_damping
    ky2, cy2 = 2 * p.ky, (2 * p.cy if damp else 0.0)
    kpsi, cpsi = 2 * p.kx * p.semi_spacing**2, (2 * p.cx * p.semi_spacing**2 if damp else 0.0)
    series = {}
    for ws, (wn, bn) in est.pairs.items():
        sig = cond.wheelset(filt, wn, bn)
        a = wheelset_lever(v, ws)
        z, u = sig.z, sig.u
        f_sy = ky2 * (u[:, 0] + a * u[:, 2] - z[:, 2]) + cy2 * (u[:, 1] + a * u[:, 3] - sig.vy_w)
        m_sy = kpsi * (u[:, 2] - z[:, 3]) + cpsi * (u[:, 3] - z[:, 1])
        series[ws] = {
            "t": np.asarray(block.t, dtype=float),
            "lateral_force": v.wheelset.mass * z[:, 0] - f_sy,
            "yaw_moment": v.wheelset.yaw_inertia * sig.yaw_acc_w - m_sy,
        }
    return series, sorted(series)


YAW_ACC_NOISE = 0.1  # rad/s^2: ~ the BMI088 gyro's noise through the conditioning's differentiator


def _kalman_yaw_acc(cfg, block) -> tuple[dict, list[int]]:
    """The estimator's steady-state filter on the 5-measurement model (the yaw acceleration added)."""
    from edge.estimate.kalman import ConstantGainFilter
    from edge.estimate.model import I_F, I_M, wheelset_model

    est = VehicleEstimator(cfg)
    cond = est.conditioner
    filt = cond.filter(cond.vehicle_axes({k: block.data[k] for k in est.node_names}))
    series = {}
    for ws, (wn, bn) in est.pairs.items():
        sig = cond.wheelset(filt, wn, bn)
        dm = wheelset_model(
            cfg.vehicle,
            ws,
            cfg.estimator.tuning,
            cfg.align.step,
            include_damping=cfg.estimator.include_damping,
            yaw_acceleration_noise=YAW_ACC_NOISE,
        )
        x = ConstantGainFilter(dm).run(sig.u, np.column_stack([sig.z, sig.yaw_acc_w]))
        series[ws] = {
            "t": np.asarray(block.t, dtype=float),
            "lateral_force": x[:, I_F],
            "yaw_moment": x[:, I_M],
        }
    return series, sorted(series)


ROWS = (
    ("exact, datasheet filters", "exact", True, 0.0, False),
    ("tustin, datasheet filters", "tustin", True, 0.0, False),
    ("tustin, no sensor filter", "tustin", False, 0.0, False),
    ("tustin, no sensor filter, truth delayed dt/2", "tustin", False, 0.5, False),
    ("tustin, datasheet filters, truth through them and dt/2", "tustin", True, 0.5, True),
    ("exact, datasheet filters, truth through them and dt/2", "exact", True, 0.5, True),
    ("yaw acceleration measured (algebraic), no sensor filter", "algebraic", False, 0.0, False),
    ("yaw acceleration measured (algebraic), datasheet filters", "algebraic", True, 0.0, False),
    ("tustin + yaw acceleration measurement, no sensor filter", "kalman5", False, 0.0, False),
    ("tustin + yaw acceleration measurement, datasheet filters", "kalman5", True, 0.0, False),
)


def main(png: str | None = "moment_floor.png") -> dict:
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    logging.getLogger("edge").setLevel(logging.ERROR)
    out: dict = {"band_hz": list(BAND), "rows": {}}
    keep: dict = {}
    for name, mu in LEVELS.items():
        sc = load_scenario(name)
        res = simulate(dataclasses.replace(sc, sensor=_clean(sc.sensor)), frames=False)
        p = res.scenario.sensor
        streams = {
            True: res.sensors,
            False: _sense(
                res, dataclasses.replace(p, quantise=False, accel_bandwidth=1e9, gyro_bandwidth=1e9)
            ),
        }
        series = {}
        for label, disc, filt, delay_steps, through in ROWS:
            special = {"algebraic": _algebraic, "kalman5": _kalman_yaw_acc}
            # the 5-measurement rows sample the model by the trapezoidal rule, as the conditioning
            cfg = load_config(
                None, [f"estimator.tuning.discretisation={'tustin' if disc in special else disc}"]
            )
            if (disc, filt) not in series and disc in special:
                block = block_from_streams(cfg, streams[filt], speed=sc.speed)
                series[(disc, filt)] = special[disc](cfg, block)
            elif (disc, filt) not in series:
                est = VehicleEstimator(cfg, keep_series=True)
                est.process(block_from_streams(cfg, streams[filt], speed=sc.speed))
                series[(disc, filt)] = (est.series, est.wheelsets)
            ser, wss = series[(disc, filt)]
            row = {}
            pairs = (("lateral_force", "F", p.accel_bandwidth), ("yaw_moment", "M", p.gyro_bandwidth))
            for key, short, fc in pairs:
                figs = {
                    ws: _figures(
                        cfg,
                        ser,
                        res,
                        ws,
                        key,
                        delay=delay_steps * cfg.align.step,
                        sensor_fc=fc if through else None,
                        order=p.filter_order,
                    )
                    for ws in wss
                }
                row[f"{short}_corr_min"] = round(min(f[0] for f in figs.values()), 3)
                row[f"{short}_err_max"] = round(max(f[1] for f in figs.values()), 3)
                row[f"{short}_abs_err_max"] = round(max(f[2] for f in figs.values()), 1)
                if name == "irregular-low" and short == "M":
                    keep[label] = figs[1]
            out["rows"].setdefault(label, {})[str(mu)] = row
            print(
                f"mu {mu:<5} {label:<56} F corr >= {row['F_corr_min']:.3f} err <= {row['F_err_max']:.3f} |"
                f" M corr >= {row['M_corr_min']:.3f} err <= {row['M_err_max']:.3f}"
                f" ({row['M_abs_err_max']:.0f} N m)",
                flush=True,
            )
    if png:
        _plot(png, keep, 1.0 / load_config(None, []).align.step)
        out["figure"] = png
        print(f"figure written to {png}")
    return out


def _plot(png: str, keep: dict, fs: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(12, 7.5))
    _, _, _, e, g, t = keep["exact, datasheet filters"]
    _, _, _, _, g2, _ = keep["tustin, datasheet filters, truth through them and dt/2"]
    _, _, _, e2, _, _ = keep["tustin, datasheet filters"]
    sl = (t >= t[0] + 20.0) & (t < t[0] + 20.6)
    ax1.plot(t[sl] - t[sl][0], g[sl], "k-", lw=2, label="truth (W, band)")
    ax1.plot(t[sl] - t[sl][0], e[sl], "r--", label="estimate, exact model")
    ax1.plot(t[sl] - t[sl][0], e2[sl], "b-", lw=1, label="estimate, tustin model")
    ax1.plot(t[sl] - t[sl][0], g2[sl], "g:", lw=2, label="truth through the box filter + dt/2")
    ax1.set_xlabel("s")
    ax1.set_ylabel("M_FF, N m")
    ax1.set_title("wheelset 1, mu 0.072, noise-free boxes: the estimate lags the truth")
    ax1.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    for label, (_, _, err, e, g, _) in keep.items():
        f, pxx = welch(e - g, fs=fs, nperseg=1024)
        ax2.semilogy(f, np.sqrt(pxx), label=f"{label}: {err:.0f} N m RMS")
    f, pxx = welch(keep["exact, datasheet filters"][4], fs=fs, nperseg=1024)
    ax2.semilogy(f, np.sqrt(pxx), "k-", lw=2, label="truth (W, band)")
    ax2.set_xlim(0, 25)
    ax2.set_ylim(1e-2, None)
    ax2.set_xlabel("Hz")
    ax2.set_ylabel("N m / sqrt(Hz)")
    ax2.set_title("moment error spectra (2-15 Hz band)")
    ax2.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(png, dpi=90, bbox_inches="tight")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "moment_floor.png")
