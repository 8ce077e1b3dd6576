"""Replay and live-input speed (issue 3 speed targets). ``python -m edge.bench replay``.

1. Replay of a 6-node 200 Hz 60 s log (helper A2's simulator, ``irregular-dry``; a synthetic log
   built with ``edge.integrity`` if the simulator is unavailable): x real time for the batch path
   (target >= 200x) and the per-frame path, wall and CPU, split into input (read + decode +
   align) and estimator.
2. Live path: a python-can virtual bus fed at ~8,000 frames/s (a fully loaded 1 Mbit/s bus) through
   ``LiveFrameSource`` + ``Pipeline`` for a few seconds: CPU use (process CPU minus the sender
   thread's own CPU, over wall time) next to a plain python-can + cantools ``decode_message`` loop
   fed the same way, and the ratio (target <= 50 % of one core).

Figures depend on what else runs on the machine: both wall and CPU time are printed.
"""

from __future__ import annotations

import logging
import math
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import can
import numpy as np

from edge.config import EdgeConfig, load_config
from edge.paths import SCENARIO_DIR

LIVE_RATE = 8000.0  # frames/s: ~1 Mbit/s fully loaded with 8-byte standard frames
LIVE_SECONDS = 4.0
PER_FRAME_SECONDS = 10.0  # the per-frame path is timed on the first 10 s of the log


def synth_frames(cfg: EdgeConfig, duration: float, seed: int = 7) -> list[can.Message]:
    """A 6-node 200 Hz log with valid counters and CRCs (fallback when the simulator is missing)."""
    import cantools

    from edge.integrity import frame_crc_batch

    db = cantools.database.load_file(str(cfg.resolve(cfg.dbc.files[0])))
    rng = np.random.default_rng(seed)
    n = int(duration * 200)
    t0 = 1765000000.0
    frames: list[tuple[float, int, bytes]] = []
    for ni, node in enumerate(cfg.nodes):
        t = t0 + np.arange(n) / 200.0 + 0.0005 + 0.0002 * ni + rng.uniform(0, 5e-4, n)
        for kind, scale, amp in (("Accel", 0.0025, 1.0), ("Gyro", 5e-5, 0.02)):
            msg = db.get_message_by_name(f"{node.name}_{kind}")
            vals = amp * np.sin(2 * np.pi * np.outer(np.arange(n) / 200.0, [1.1, 1.7, 2.3]) + ni)
            raw = np.round(vals / scale).astype("<i2")
            pay = np.zeros((n, 8), dtype=np.uint8)
            pay[:, 0:6] = raw.view(np.uint8).reshape(n, 6)
            pay[:, 6] = np.arange(n) % 16
            pay[:, 7] = frame_crc_batch(msg.frame_id, pay)
            ts = t if kind == "Accel" else t + 1.3e-4
            frames.extend(zip(np.round(ts * 1e6) / 1e6, [msg.frame_id] * n, map(bytes, pay), strict=True))
    frames.sort(key=lambda f: f[0])
    return [
        can.Message(timestamp=float(t), arbitration_id=i, data=d, is_extended_id=False) for t, i, d in frames
    ]


def make_log(path: Path, cfg: EdgeConfig) -> tuple[str, float]:
    try:
        from edge.sim.run import simulate, write_log
        from edge.sim.scenario import load_scenario

        scenario = load_scenario(SCENARIO_DIR / "irregular-dry.yaml")
        result = simulate(scenario, frames=True)
        write_log(result.frames, path)
        return f"simulator scenario {scenario.name}", scenario.duration
    except ImportError as exc:
        logging.getLogger(__name__).warning("simulator unavailable (%s); synthesising frames", exc)
        frames = synth_frames(cfg, 60.0)
        with can.Logger(str(path)) as logger:
            for m in frames:
                logger.on_message_received(m)
        return "synthetic (edge.integrity)", 60.0


def _estimator(cfg: EdgeConfig) -> tuple[Any, str]:
    try:
        from edge.estimation import VehicleEstimator

        return VehicleEstimator(cfg), "VehicleEstimator"
    except ImportError:
        return _NullEstimator(), "none (edge.estimation missing)"


class _NullEstimator:
    """Consumes blocks and returns nothing: isolates the input path's own cost."""

    def process(self, block: Any) -> list:
        return []


def bench_replay(path: Path, cfg: EdgeConfig, duration: float) -> dict[str, Any]:
    from edge.align import align_arrays
    from edge.batchdecode import BatchDecoder, read_frames
    from edge.pipeline import replay

    out: dict[str, Any] = {}
    # input stages alone (best of 3: other jobs share this machine)
    best = math.inf
    for _ in range(3):
        c0 = time.perf_counter()
        fa = read_frames(path)
        dec = BatchDecoder(cfg)
        items = dec.decode(fa)
        blocks, _ = align_arrays(cfg, items.ts, items.node_idx, items.values, items.speed)
        best = min(best, time.perf_counter() - c0)
    out["frames"] = len(fa)
    out["ticks"] = sum(len(b) for b in blocks)
    out["batch_input_wall_s"] = round(best, 4)
    out["batch_input_x_realtime"] = round(duration / best, 1)
    est, name = _estimator(cfg)
    out["estimator"] = name
    c0, p0 = time.perf_counter(), time.process_time()
    for b in blocks:
        est.process(b)
    out["batch_estimator_wall_s"] = round(time.perf_counter() - c0, 4)
    out["batch_estimator_cpu_s"] = round(time.process_time() - p0, 4)
    est, _ = _estimator(cfg)
    c0, p0 = time.perf_counter(), time.process_time()
    r = replay(path, cfg, batch=True, estimator=est)
    wall, cpu = time.perf_counter() - c0, time.process_time() - p0
    out["batch_total_wall_s"] = round(wall, 4)
    out["batch_total_cpu_s"] = round(cpu, 4)
    out["batch_x_realtime"] = round(duration / wall, 1)
    out["batch_x_realtime_cpu"] = round(duration / cpu, 1)
    out["estimates"] = len(r.estimates)
    # the same frames as .blf (vectorised BLF reader)
    from edge.bus import read_log

    with tempfile.TemporaryDirectory() as tmp:
        blf = Path(tmp) / "bench.blf"
        with can.Logger(str(blf)) as logger:
            for m in read_log(path):
                logger.on_message_received(m)
        est, _ = _estimator(cfg)
        c0, p0 = time.perf_counter(), time.process_time()
        replay(blf, cfg, batch=True, estimator=est)
        wall, cpu = time.perf_counter() - c0, time.process_time() - p0
        out["batch_blf_x_realtime"] = round(duration / wall, 1)
        out["batch_blf_x_realtime_cpu"] = round(duration / cpu, 1)
    # per-frame path on the first PER_FRAME_SECONDS of the log
    with tempfile.TemporaryDirectory() as tmp:
        lines = path.read_text().splitlines(keepends=True)
        t_first = float(lines[0].split(")")[0][1:])
        cut = [ln for ln in lines if float(ln.split(")")[0][1:]) < t_first + PER_FRAME_SECONDS]
        sub = Path(tmp) / "first.log"
        sub.write_text("".join(cut))
        for label, estimator in (("per_frame", _estimator(cfg)[0]), ("per_frame_input", _NullEstimator())):
            c0, p0 = time.perf_counter(), time.process_time()
            replay(sub, cfg, batch=False, estimator=estimator)
            wall, cpu = time.perf_counter() - c0, time.process_time() - p0
            out[f"{label}_wall_s"] = round(wall, 3)
            out[f"{label}_x_realtime"] = round(PER_FRAME_SECONDS / wall, 1)
            out[f"{label}_x_realtime_cpu"] = round(PER_FRAME_SECONDS / cpu, 1)
    return out


def _feed(frames: list[can.Message], channel: str, stop: threading.Event, cpu: dict) -> None:
    """Send ``frames`` (looping) at LIVE_RATE on a virtual bus; records this thread's CPU time."""
    t0 = time.thread_time()
    bus = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    try:
        start = time.monotonic()
        sent = 0
        burst = 40  # 5 ms of traffic per wake-up
        i = 0
        shift = 0.0
        span = frames[-1].timestamp - frames[0].timestamp + 0.005
        while not stop.is_set():
            due = start + sent / LIVE_RATE
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            for _ in range(burst):
                m = frames[i]
                if shift:
                    m = can.Message(
                        timestamp=m.timestamp + shift,
                        arbitration_id=m.arbitration_id,
                        data=m.data,
                        is_extended_id=False,
                    )
                bus.send(m)
                i += 1
                if i == len(frames):
                    i, shift = 0, shift + span  # loop the log with time moving on
            sent += burst
    finally:
        bus.shutdown()
        cpu["sender"] = time.thread_time() - t0
        cpu["sent"] = sent


def _live_run(frames: list[can.Message], consumer: Any, channel: str) -> dict[str, float]:
    stop = threading.Event()
    cpu: dict[str, float] = {}
    received = {"n": 0}
    sender = threading.Thread(target=_feed, args=(frames, channel, stop, cpu), daemon=True)
    p0, w0 = time.process_time(), time.perf_counter()
    done = threading.Event()

    def run_consumer() -> None:
        consumer(stop, received)
        done.set()

    c = threading.Thread(target=run_consumer, daemon=True)
    c.start()
    time.sleep(0.2)  # let the receiver's bus exist before anything is sent
    sender.start()
    time.sleep(LIVE_SECONDS)
    stop.set()
    sender.join()
    done.wait(10.0)
    wall = time.perf_counter() - w0
    proc = time.process_time() - p0
    own = proc - cpu.get("sender", 0.0)
    return {
        "frames_sent": cpu.get("sent", 0),
        "frames_processed": received["n"],
        "rate_fps": round(received["n"] / LIVE_SECONDS, 0),
        "cpu_pct_one_core": round(100.0 * own / wall, 1),
        "sender_cpu_pct": round(100.0 * cpu.get("sender", 0.0) / wall, 1),
    }


def bench_live(cfg: EdgeConfig, frames: list[can.Message]) -> dict[str, Any]:
    import cantools

    from edge.bus import LiveFrameSource
    from edge.config import CanBusConfig
    from edge.pipeline import Pipeline

    db = cantools.database.load_file(str(cfg.resolve(cfg.dbc.files[0])))

    def baseline(stop: threading.Event, received: dict) -> None:
        bus = can.Bus(interface="virtual", channel="bench-live-base")
        try:
            while True:
                msg = bus.recv(0.2)
                if msg is None:
                    if stop.is_set():
                        break
                    continue
                db.decode_message(msg.arbitration_id, msg.data)
                received["n"] += 1
        finally:
            bus.shutdown()

    def pipeline_consumer(estimator_factory: Any) -> Any:
        def consume(stop: threading.Event, received: dict) -> None:
            can_cfg = CanBusConfig(interface="virtual", channel="bench-live-pipe", receive_queue=50_000)
            pipe = Pipeline(cfg, estimator=estimator_factory())
            src = LiveFrameSource(can_cfg)
            try:
                while True:
                    msg = src.get(0.2)
                    if msg is None:
                        if stop.is_set():
                            break
                        continue
                    pipe.feed(msg)
                    received["n"] += 1
            finally:
                src.close()
            received["dropped"] = src.stats()["dropped"]

        return consume

    out: dict[str, Any] = {}
    out["baseline"] = _live_run(frames, baseline, "bench-live-base")
    est_name = _estimator(cfg)[1]
    out["pipeline_input_only"] = _live_run(frames, pipeline_consumer(_NullEstimator), "bench-live-pipe")
    out["pipeline"] = _live_run(frames, pipeline_consumer(lambda: _estimator(cfg)[0]), "bench-live-pipe")
    out["estimator"] = est_name
    base = out["baseline"]["cpu_pct_one_core"] or math.nan
    out["ratio_input_vs_baseline"] = round(out["pipeline_input_only"]["cpu_pct_one_core"] / base, 2)
    out["ratio_pipeline_vs_baseline"] = round(out["pipeline"]["cpu_pct_one_core"] / base, 2)
    return out


def main() -> dict:
    logging.disable(logging.WARNING)  # the estimator may log per-wheelset warnings; not the point here
    try:
        cfg = load_config()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "bench.log"
            source, duration = make_log(path, cfg)
            from edge.bus import read_log

            replay_fig = bench_replay(path, cfg, duration)
            frames = list(read_log(path))[:40_000]
        live_fig = bench_live(cfg, frames)
    finally:
        logging.disable(logging.NOTSET)
    fig = {"log": source, "duration_s": duration, **replay_fig, "live": live_fig}
    print(f"log: {source}, {duration:g} s, {fig['frames']} frames, {fig['ticks']} ticks")
    print(
        f"batch replay: {fig['batch_total_wall_s']:.3f} s wall = {fig['batch_x_realtime']}x real time "
        f"({fig['batch_x_realtime_cpu']}x on CPU time; target >= 200x); input stages alone "
        f"{fig['batch_input_wall_s']:.3f} s = {fig['batch_input_x_realtime']}x; "
        f"estimator ({fig['estimator']}) "
        f"{fig['batch_estimator_wall_s']:.3f} s"
    )
    print(
        f"batch replay of the same log as .blf: {fig['batch_blf_x_realtime']}x real time "
        f"({fig['batch_blf_x_realtime_cpu']}x on CPU time)"
    )
    print(
        f"per-frame replay (first {PER_FRAME_SECONDS:g} s): {fig['per_frame_x_realtime']}x real time; "
        f"input stages alone {fig['per_frame_input_x_realtime']}x"
    )
    lv = live_fig
    print(
        f"live @ {LIVE_RATE:.0f} frames/s on a virtual bus: baseline python-can + cantools "
        f"{lv['baseline']['cpu_pct_one_core']} % of one core ({lv['baseline']['rate_fps']:.0f} fps); "
        f"LiveFrameSource + Pipeline without estimator {lv['pipeline_input_only']['cpu_pct_one_core']} % "
        f"(ratio {lv['ratio_input_vs_baseline']}), "
        f"with {lv['estimator']} {lv['pipeline']['cpu_pct_one_core']} % "
        f"({lv['pipeline']['rate_fps']:.0f} fps, ratio {lv['ratio_pipeline_vs_baseline']}); target <= 50 %"
    )
    return fig
