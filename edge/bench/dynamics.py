"""Speed of the vehicle-dynamics core alone: 60 s of the full vehicle at 200 km/h on ERRI-low track."""

from __future__ import annotations

import time

import numpy as np

from edge.config import load_config
from edge.sim.dynamics import simulate_motion
from edge.sim.track import synthesize_alignment


def main() -> dict:
    vehicle = load_config().vehicle
    speed = 200 / 3.6
    duration = 60.0
    t0 = time.perf_counter()
    track = synthesize_alignment("erri_low", length=speed * duration + 300.0, seed=1)
    t_track = time.perf_counter() - t0
    out: dict = {"track_s": round(t_track, 3)}
    for mu in (0.56, 0.072):
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate_motion(
            vehicle,
            duration=duration,
            speed=speed,
            mu_of_x=lambda x, m=mu: np.full_like(x, m),
            track=track,
            dt=0.002,
        )
        el = time.perf_counter() - t0
        # CPU time as well: on a shared machine the wall time includes waiting for a core
        out[f"dynamics_60s_mu{mu}_cpu_s"] = round(time.process_time() - c0, 3)
        out[f"dynamics_60s_mu{mu}_s"] = round(el, 3)
        out[f"realtime_factor_mu{mu}"] = round(duration / el, 1)
        out["steps"] = int(res.t.size)
    for k, v in out.items():
        print(f"{k}: {v}")
    return out


if __name__ == "__main__":
    main()
