"""Estimator figures (``python -m edge.bench estimator``): speed, force tracking, adhesion separation.

1. Speed: :class:`~edge.estimate.vehicle.VehicleEstimator` alone (4 wheelsets, 6 boxes, 200 Hz) over a 60 s
   block in one call and in 10-tick blocks (what the live aligner hands over), x real time and CPU per
   call; the 10-tick blocks also through the per-wheelset reference path (``stacked=False``).
2. Force tracking on the simulator's 60 s irregular-track runs at mu 0.56 / 0.072 / 0.038
   (``config/scenarios/irregular-*.yaml``): correlation and RMS error / truth RMS of the estimated F_FF
   and M_FF per wheelset, both in the stated band (Butterworth 2nd-order band-pass) after passing the
   truth through the conditioning filter W (the estimator estimates W-filtered forces, see
   :mod:`edge.estimate.conditioning`); the first 8 s (start-up and window warm-up) are skipped.
3. Adhesion: the median and 5-95 % range of the creep-slope measure per level, and the Table 1
   time-in-region with the committed calibration.

Sensor streams are turned into blocks directly (no CAN), so this measures the numerics only.
"""

from __future__ import annotations

import logging
import time

import numpy as np
from scipy.signal import butter, sosfilt

from edge.config import load_config
from edge.estimate.conditioning import reference_filter
from edge.estimate.vehicle import VehicleEstimator, block_from_streams
from edge.records import AlignedBlock, Quality

BAND = (2.0, 15.0)
LEVELS = {"irregular-dry": 0.56, "irregular-low": 0.072, "irregular-verylow": 0.038}


def _chunks(block: AlignedBlock, size: int):
    for a in range(0, len(block), size):
        b = min(len(block), a + size)
        yield AlignedBlock(
            t=block.t[a:b],
            data={k: v[a:b] for k, v in block.data.items()},
            quality={k: v[a:b] for k, v in block.quality.items()},
            speed=block.speed[a:b],
            reset=block.reset[a:b],
        )


def _tracking(cfg, series, res, ws, key, skip=8.0):
    fs = 1.0 / cfg.align.step
    band = butter(2, BAND, "bandpass", fs=fs, output="sos")
    W = reference_filter(cfg.conditioning, fs)
    s = series[ws]
    true = np.interp(s["t"], res.truth.t, res.truth.column(ws, key))
    e = sosfilt(band, s[key])
    g = sosfilt(band, sosfilt(W, true))
    sl = s["t"] >= s["t"][0] + skip
    # correlation, RMS error / truth RMS, and the truth RMS itself (N or N m): a relative error is only
    # as telling as the size of the force it is relative to
    rms = float(np.std(g[sl]))
    return float(np.corrcoef(e[sl], g[sl])[0, 1]), float(np.sqrt(np.mean((e - g)[sl] ** 2)) / rms), rms


def main(overrides: list[str] | None = None) -> dict:
    """``overrides``: config ``key=value`` strings for the estimator (the simulator keeps its defaults)."""
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    logging.getLogger("edge").setLevel(logging.ERROR)
    cfg = load_config(None, overrides)
    out: dict = {"band_hz": list(BAND)}
    sims = {name: simulate(load_scenario(name), frames=False) for name in LEVELS}

    blk = block_from_streams(cfg, sims["irregular-dry"].sensors, speed=sims["irregular-dry"].scenario.speed)
    duration = len(blk) * cfg.align.step
    runs = (
        ("one_block", len(blk), True),
        ("blocks_of_10_ticks", 10, True),
        ("blocks_of_10_ticks_per_wheelset_path", 10, False),  # the reference the stacked path replaced
    )
    for label, size, stacked in runs:
        est = VehicleEstimator(cfg, stacked=stacked)
        t0, c0 = time.perf_counter(), time.thread_time()
        for part in _chunks(blk, size):
            est.process(part)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        out[f"speed_{label}_x_realtime"] = round(duration / wall, 1)
        out[f"cpu_{label}_ms_per_call"] = round(1e3 * cpu / max(1, -(-len(blk) // size)), 3)
        print(
            f"estimator, {label}: {duration:.0f} s of data in {wall:.3f} s = {duration / wall:.0f}x real time"
            f" (CPU {out[f'cpu_{label}_ms_per_call']:.3f} ms per call)"
        )

    for name, mu in LEVELS.items():
        res = sims[name]
        est = VehicleEstimator(cfg, keep_series=True)
        estimates = est.process(block_from_streams(cfg, res.sensors, speed=res.scenario.speed))
        row = {}
        for ws in est.wheelsets:
            cf, ef, rf = _tracking(cfg, est.series, res, ws, "lateral_force")
            cm, em, rm = _tracking(cfg, est.series, res, ws, "yaw_moment")
            row[ws] = {
                "F_corr": round(cf, 3),
                "F_err": round(ef, 3),
                "F_truth_rms": round(rf, 1),
                "M_corr": round(cm, 3),
                "M_err": round(em, 3),
                "M_truth_rms": round(rm, 1),
            }
        steady = [e for e in estimates if not e.quality & int(Quality.WARMUP)]
        meas = np.array([e.measure for e in steady])
        mus = np.array([e.mu for e in steady])
        region = np.mean(mus > 0.8 * mu) if mu > 0.3 else np.mean(mus < 1.2 * mu)
        out[name] = {
            "mu": mu,
            "tracking": row,
            "measure_p5_median_p95": [float(np.percentile(meas, q)) for q in (5, 50, 95)],
            "time_in_region_pct": round(100 * float(region), 1),
        }
        print(f"{name} (mu {mu}):")
        for ws, r in row.items():
            print(
                f"  ws{ws}: F corr {r['F_corr']:.3f} err {r['F_err']:.3f} (truth {r['F_truth_rms']:.0f} N) |"
                f" M corr {r['M_corr']:.3f} err {r['M_err']:.3f} (truth {r['M_truth_rms']:.0f} N m)"
            )
        p = out[name]["measure_p5_median_p95"]
        print(
            f"  measure 5/50/95 %: {p[0]:.3g} / {p[1]:.3g} / {p[2]:.3g}; time in region {100 * region:.1f} %"
        )
    return out


if __name__ == "__main__":
    import sys

    # python -m edge.bench.estimator [key=value ...]: the same figures with config overrides
    main([a for a in sys.argv[1:] if "=" in a])
