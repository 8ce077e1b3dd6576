"""Two boxes per wheelset: the yaw crossover and the bogie boxes' yaw source
(``python -m edge.bench pair_crossover``).

On the paper's low-adhesion case (``irregular-low``, mu 0.072, first 20 s) with the two-box node map
(``config/two-boxes.yaml``), BMI088-class boxes and noise-free boxes: the worst wheelset's F_FF and M_FF
correlation and RMS error / truth RMS in the bench band (as ``python -m edge.bench sensors``) for
``conditioning.pair_yaw_crossover_hz`` in ``CROSSOVERS`` (null: averaged gyros only) and the bogie
boxes' yaw from their gyro (``conditioning.yaw_from_accel_hz`` null) or from their accelerometer too
(0.1 Hz), and with the yaw-acceleration measurement off (``estimator.tuning.yaw_acceleration_noise``
null). One box per wheelset (the default node map) for reference.
"""

from __future__ import annotations

import logging

from edge.bench.estimator import _tracking
from edge.bench.moment_floor import _clean, _sense
from edge.config import load_config
from edge.estimate.vehicle import VehicleEstimator, block_from_streams
from edge.paths import DEFAULT_CONFIG

CROSSOVERS = ("null", 0.1, 0.3, 1.0, 3.0)
DURATION = 20.0


def _row(res, cfg, streams) -> dict:
    est = VehicleEstimator(cfg, keep_series=True)
    est.process(block_from_streams(cfg, streams, speed=res.scenario.speed))
    out = {}
    for key, short in (("lateral_force", "F"), ("yaw_moment", "M")):
        figs = [_tracking(cfg, est.series, res, ws, key, skip=4.0) for ws in est.wheelsets]
        out[f"{short}_corr_min"] = round(min(f[0] for f in figs), 3)
        out[f"{short}_err_max"] = round(max(f[1] for f in figs), 3)
    return out


def main() -> dict:
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    logging.getLogger("edge").setLevel(logging.ERROR)
    two = DEFAULT_CONFIG.parent / "two-boxes.yaml"
    cfg2 = load_config(two)
    sc = load_scenario("irregular-low", overrides={"duration": DURATION})
    res = simulate(sc, cfg2, frames=False)
    out: dict = {}
    for sensors, params in (("BMI088", sc.sensor), ("noise-free", _clean(sc.sensor))):
        streams = _sense(res, params, nodes=cfg2.nodes)
        cases = [("one box per wheelset", None, [])]
        for bogie in ("null", 0.1):
            for xo in CROSSOVERS:
                sets = [f"conditioning.pair_yaw_crossover_hz={xo}", f"conditioning.yaw_from_accel_hz={bogie}"]
                label = f"two boxes, crossover {xo} Hz, bogie yaw from accelerometer at {bogie} Hz"
                cases.append((label, two, sets))
        cases.append(("two boxes (config/two-boxes.yaml), no yaw-acceleration measurement", two,
                      ["estimator.tuning.yaw_acceleration_noise=null"]))
        for label, path, sets in cases:
            cfg = load_config(path, sets)
            names = {n.name for n in cfg.nodes}
            row = _row(res, cfg, {k: v for k, v in streams.items() if k in names})
            out[f"{sensors}: {label}"] = row
            print(f"{sensors:<10} {label}: F corr >= {row['F_corr_min']:.3f} err <= {row['F_err_max']:.3f} |"
                  f" M corr >= {row['M_corr_min']:.3f} err <= {row['M_err_max']:.3f}", flush=True)
    return out


if __name__ == "__main__":
    main()
