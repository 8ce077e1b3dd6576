"""Simulator speed: 60 s of the full vehicle at 200 km/h on ERRI-low track, with every frame written.

``python -m edge.bench sim``. Target (issue 2): <= 10 s on one core, i.e. >= 6x faster than real time.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from edge.paths import SCENARIO_DIR


def main() -> dict:
    from edge.sim.run import simulate, write_log
    from edge.sim.scenario import load_scenario

    scenario = load_scenario(SCENARIO_DIR / "irregular-dry.yaml")
    t0 = time.perf_counter()
    c0 = time.process_time()  # CPU time too: the wall figure suffers when other jobs share the cores
    result = simulate(scenario, frames=True)
    with tempfile.TemporaryDirectory() as tmp:
        t1 = time.perf_counter()
        n = write_log(result.frames, Path(tmp) / "bench.log")
        t_write = time.perf_counter() - t1
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    figures = {
        "scenario": scenario.name,
        "simulated_s": scenario.duration,
        "frames": n,
        "wall_s": round(total, 3),
        "realtime_ratio": round(scenario.duration / total, 2),
        "cpu_s": round(cpu, 3),
        "target_wall_s": 10.0,
        **{f"stage_{k}_s": round(v, 3) for k, v in result.timings.items()},
        "stage_write_log_s": round(t_write, 3),
    }
    print(
        f"simulate {scenario.duration:g} s at {scenario.speed * 3.6:.0f} km/h, full vehicle, {n} frames "
        f"written: {total:.2f} s wall, {cpu:.2f} s CPU ({figures['realtime_ratio']}x real time; target 10 s)"
    )
    return figures
