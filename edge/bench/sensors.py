"""Force tracking against sensor grade (``python -m edge.bench sensors``): what issue 3's targets need.

The estimated contact force F_FF and yaw moment M_FF are algebraic in the measured motions (a 10x or
40x tighter force tuning, or a full RTS smoother, moves their error ratios by at most 0.01: the force
states are random walks the measurements pin down at every step). Their error is the sensors' white
noise carried through the model: the integrated wheelset-bogie yaw difference times the 62.8 MN m/rad
primary yaw stiffness for M_FF, the bogie yaw times the semi-wheelbase times 2 k_y and the integrated
lateral accelerations for F_FF.

So this sweeps the simulated boxes' noise densities (gyroscope and accelerometer, as factors of the
BMI088-class defaults of :class:`edge.sim.sensors.SensorParams`; biases, bandwidths and resolutions
unchanged) on the paper's three 60 s cases (``config/scenarios/irregular-*.yaml``) and prints, per
grade and adhesion level, the worst wheelset's correlation and RMS error / truth RMS in the bench's
band (:data:`edge.bench.estimator.BAND`, the same measure as ``python -m edge.bench estimator``), and
whether issue 3's targets (correlation >= 0.9, error <= 25 %) hold on every wheelset.

Then the named grades (:data:`edge.sim.sensors.GRADES`, real parts from their datasheets: Bosch BMI088,
TDK ICM-42688-P, Analog Devices ADIS16470, ADIS16495-1), with one box per wheelset (the default node map)
and with two (``config/two-boxes.yaml``: a box on each axlebox, fused by the conditioning, the yaw
acceleration measured), with which of issue 3's targets each meets at mu 0.56 and 0.072 for F_FF and
M_FF and by how much each missed one fails, and the least expensive option (``OPTIONS``, cheapest
first) that meets all four. Also the bus load of both node maps (:mod:`edge.sim.busload`), the two-box
yaw crossover from the measured noise spectra, two noise-free boxes per wheelset, and two BMI088 boxes
per wheelset with ADIS16495 bogie boxes.

The dynamics are simulated once per level; each grade re-samples the same motion with the same random
seeds (``sense_box``), so grades differ by their sensor model only.

Estimator config: the embedded default (``python -m edge.bench.sensors key=value ...`` overrides it).
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from edge.bench.estimator import BAND, LEVELS, _tracking
from edge.config import load_config
from edge.estimate.vehicle import VehicleEstimator, block_from_streams
from edge.sim.sensors import GRADES, SensorParams

# (gyro factor, accelerometer factor) on the default noise densities
FACTORS = ((1.0, 1.0), (0.3, 1.0), (0.1, 1.0), (0.1, 0.3), (0.1, 0.1), (0.03, 0.1), (0.0, 0.0))
CORR_MIN, ERR_MAX = 0.9, 0.25  # issue 3's targets
GRADE_ORDER = ("bmi088", "icm42688", "adis16470", "adis16495")  # by unit price, cheapest first
TARGET_LEVELS = (0.56, 0.072)  # the levels issue 15 asks the targets at


def _grade_label(g: float, a: float, base: SensorParams) -> str:
    gyro = math.degrees(base.gyro_noise_density * g)  # deg/s/sqrt(Hz)
    acc = base.accel_noise_density * a / 9.80665 * 1e6  # micro-g/sqrt(Hz)
    return f"gyro x{g:g} ({gyro:.2g} deg/s/rtHz), accel x{a:g} ({acc:.3g} ug/rtHz)"


TWO_BOX_ACCEL_FACTORS = (0.4, 0.2, 0.1)  # accelerometer noise factors on the BMI088, two boxes per wheelset
TWO_BOXES = "two-boxes.yaml"  # the two-box node map beside the embedded default config
# the sensor options in order of cost: a grade's unit price first (GRADE_ORDER), then one box per
# wheelset before two (four more boxes of a consumer part cost less than one industrial IMU)
OPTIONS = (("bmi088", 1), ("icm42688", 1), ("bmi088", 2), ("icm42688", 2),
           ("adis16470", 1), ("adis16470", 2), ("adis16495", 1), ("adis16495", 2))


def _shortfall(level: dict, key: str) -> str:
    """How far ``key`` (F or M) at one level is from the targets: 'corr 0.600 (-0.300 to 0.9), err ...'."""
    corr, err = level[f"{key}_corr_min"], level[f"{key}_err_max"]
    parts = []
    if corr < CORR_MIN:
        parts.append(f"corr {corr:.3f} ({corr - CORR_MIN:+.3f} to {CORR_MIN})")
    if err > ERR_MAX:
        parts.append(f"err {100 * err:.0f} % ({err / ERR_MAX:.1f}x the {100 * ERR_MAX:.0f} %)")
    return ", ".join(parts) or "met"


def measured_crossover(res, sensor: SensorParams, cfg2) -> dict:
    """The two-box yaw crossover from the measured noise spectra: the noise (reading minus noise-free
    reading) of the averaged gyro yaw rate and of the differential-a_x yaw acceleration of wheelset 1."""
    from scipy.signal import welch

    from edge.bench.moment_floor import _sense
    from edge.estimate.conditioning import yaw_noise_crossover

    left, right = cfg2.axlebox_pairs()[1]
    streams = _sense(res, sensor, nodes=[left, right])
    a, b = streams[left.name], streams[right.name]
    fs = res.scenario.output.sample_rate
    # the two boxes of wheelset 1 are mounted alike: box axes are the vehicle's up to the same rotation
    rate = 0.5 * ((a.values[:, 5] - a.truth[:, 5]) + (b.values[:, 5] - b.truth[:, 5]))
    span = float(left.position[1]) - float(right.position[1])
    yaw_acc = -((a.values[:, 0] - a.truth[:, 0]) - (b.values[:, 0] - b.truth[:, 0])) / span
    f, p_rate = welch(rate - rate.mean(), fs, nperseg=2048)
    _, p_acc = welch(yaw_acc - yaw_acc.mean(), fs, nperseg=2048)
    band = (f >= 2.0) & (f <= 15.0)
    closed = 2 * sensor.accel_noise_density / (2 * math.pi * sensor.gyro_noise_density * span)
    return {
        "crossover_hz": yaw_noise_crossover(f, p_rate, p_acc),
        "closed_form_hz": closed,
        # one-sided densities (a datasheet density over the part's noise bandwidth, spread to Nyquist)
        "rate_density": float(np.sqrt(np.median(p_rate[band]))),
        "yaw_acc_density": float(np.sqrt(np.median(p_acc[band]))),
    }


def main(overrides: list[str] | None = None) -> dict:
    from edge.bench.moment_floor import _clean, _sense
    from edge.paths import DEFAULT_CONFIG
    from edge.sim.busload import BITRATES, config_bus_load
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    logging.getLogger("edge").setLevel(logging.ERROR)
    cfg = load_config(None, overrides)
    cfg2 = load_config(DEFAULT_CONFIG.parent / TWO_BOXES, overrides)
    out: dict = {"band_hz": list(BAND), "targets": {"corr_min": CORR_MIN, "err_max": ERR_MAX}, "grades": []}
    for label, c in (("one", cfg), ("two", cfg2)):
        bl = config_bus_load(c)
        loads = ", ".join(f"{100 * bl.load(r):.1f} % at {r / 1e3:g} kbit/s" for r in BITRATES)
        print(f"bus load, {label} box(es) per wheelset ({len(c.nodes)} boxes): {bl.frames_per_s:.0f}"
              f" frames/s, {bl.bits_per_s / 1e3:.1f} kbit/s worst case = {loads}", flush=True)
        out[f"bus_load_{label}"] = {"frames_per_s": bl.frames_per_s, "bits_per_s": bl.bits_per_s}
    scenarios = {name: load_scenario(name) for name in LEVELS}
    base = next(iter(scenarios.values())).sensor  # the three cases share the default boxes
    sims = {name: simulate(sc, frames=False) for name, sc in scenarios.items()}

    def part(name: str) -> SensorParams:
        # the scenarios' boxes (latency, jitter, residual offsets) with the part's noise, bandwidth, range
        return SensorParams(**{**dataclasses.asdict(base), **GRADES[name]})

    xo = measured_crossover(sims["irregular-low"], part("bmi088"), cfg2)
    out["two_box_crossover"] = xo
    print(f"two BMI088 boxes 2 m apart, measured noise in 2-15 Hz: averaged gyro {xo['rate_density']:.3g}"
          f" rad/s/rtHz, differential a_x {xo['yaw_acc_density']:.3g} rad/s^2/rtHz; their yaw-acceleration"
          f" spectra cross at {xo['crossover_hz']:.2f} Hz (closed form {xo['closed_form_hz']:.2f} Hz);"
          f" conditioning.pair_yaw_crossover_hz = {cfg2.conditioning.pair_yaw_crossover_hz}", flush=True)

    def track(sensor: SensorParams, boxes: int = 1, bogie: SensorParams | None = None) -> dict:
        c = cfg2 if boxes == 2 else cfg
        row: dict = {}
        for name, mu in LEVELS.items():
            res = sims[name]
            streams = _sense(res, sensor, nodes=c.nodes, bogie_params=bogie)
            est = VehicleEstimator(c, keep_series=True)
            est.process(block_from_streams(c, streams, speed=res.scenario.speed))
            level = {}
            for key, short in (("lateral_force", "F"), ("yaw_moment", "M")):
                figs = [_tracking(c, est.series, res, ws, key) for ws in est.wheelsets]
                level[f"{short}_corr_min"] = round(min(f[0] for f in figs), 3)
                level[f"{short}_err_max"] = round(max(f[1] for f in figs), 3)
                level[f"{short}_met"] = all(f[0] >= CORR_MIN and f[1] <= ERR_MAX for f in figs)
            row[str(mu)] = level
        return row

    def show(label: str, row: dict) -> None:
        print(label)
        for mu in LEVELS.values():
            r = row[str(mu)]
            print(
                f"  mu {mu:<5}: F corr >= {r['F_corr_min']:.3f}, err <= {r['F_err_max']:.3f}"
                f" ({'met' if r['F_met'] else 'not met'}) | M corr >= {r['M_corr_min']:.3f},"
                f" err <= {r['M_err_max']:.3f} ({'met' if r['M_met'] else 'not met'})",
                flush=True,
            )

    for g, a in FACTORS:
        sensor = dataclasses.replace(
            base,
            gyro_noise_density=base.gyro_noise_density * g,
            accel_noise_density=base.accel_noise_density * a,
        )
        row = {"gyro_factor": g, "accel_factor": a, "label": _grade_label(g, a, base), **track(sensor)}
        out["grades"].append(row)
        show(row["label"], row)

    noise_free = track(_clean(base), boxes=2)
    out["two_boxes_noise_free"] = noise_free
    show("two noise-free boxes per wheelset (config/two-boxes.yaml)", noise_free)

    out["named"] = {}
    out["named_two_boxes"] = {}
    cheapest = None
    for name, boxes in OPTIONS:
        sensor = part(name)
        row = track(sensor, boxes=boxes)
        met = {f"{q}@{mu}": row[str(mu)][f"{q}_met"] for mu in TARGET_LEVELS for q in ("F", "M")}
        (out["named"] if boxes == 1 else out["named_two_boxes"])[name] = {
            "model": sensor.model, "targets_met": met, **row}
        short = "; ".join(f"{k} {_shortfall(row[k.split('@')[1]], k[0])}" for k, v in met.items() if not v)
        verdict = "all met" if all(met.values()) else "not met: " + short
        show(f"{boxes} x {name} per wheelset ({sensor.model}): targets (corr >= {CORR_MIN}, err <= {ERR_MAX})"
             f" {verdict}", row)
        if cheapest is None and all(met.values()):
            cheapest = (name, boxes)
    # the two-box accelerometer sweep: with the yaw from the accelerometers the gyro matters little
    out["two_boxes_accel_sweep"] = []
    for a in TWO_BOX_ACCEL_FACTORS:
        sensor = dataclasses.replace(part("bmi088"), accel_noise_density=base.accel_noise_density * a)
        row = {"accel_factor": a, **track(sensor, boxes=2)}
        out["two_boxes_accel_sweep"].append(row)
        show(f"2 boxes per wheelset, BMI088 but accel x{a:g}"
             f" ({base.accel_noise_density * a / 9.80665 * 1e6:.3g} ug/rtHz)", row)
    # a better part on the bogie frames only: as it is (its own filters), and with the wheelset
    # boxes' filters (bandwidths), which isolates its noise from the mismatch of filter delays
    tactical = part("adis16495")
    matched = dataclasses.replace(
        tactical, accel_bandwidth=base.accel_bandwidth, gyro_bandwidth=base.gyro_bandwidth
    )
    for key, bogie, label in (("two_bmi088_adis16495_bogies", tactical, "its own filters"),
                              ("two_bmi088_adis16495_bogies_matched", matched, "the BMI088's filters")):
        row = track(part("bmi088"), boxes=2, bogie=bogie)
        out[key] = row
        show(f"2 x bmi088 per wheelset, adis16495 noise on the bogie frames with {label}", row)
    out["least_expensive_meeting_targets"] = list(cheapest) if cheapest else None
    if cheapest:
        print(f"least expensive named option meeting F and M targets at mu {TARGET_LEVELS}: "
              f"{cheapest[1]} x {cheapest[0]} per wheelset")
    else:
        best = out["named_two_boxes"]["adis16495"]
        gaps = [f"{q}@{mu} {_shortfall(best[str(mu)], q)}" for mu in TARGET_LEVELS for q in ("F", "M")]
        print(f"no named option meets F and M at mu {TARGET_LEVELS}; the best, 2 x adis16495 per wheelset: "
              + "; ".join(gaps))
    return out


if __name__ == "__main__":
    import sys

    main([a for a in sys.argv[1:] if "=" in a])
