"""Frame arrival -> estimate received over Zenoh in another process: p50/p99 and each stage's share.

The demo scenario's frames are played in real time onto a python-can virtual bus (restamped with
the wall-clock send time, so ``msg.timestamp`` is the frame's arrival instant); the real service
(LiveFrameSource -> Pipeline -> publisher) runs in a thread; the subscriber is another process
(:mod:`edge.bench._subscriber`), connected over TCP loopback, which records the wall time each
estimate arrives. For every estimate received:

    latency = receive wall time - arrival time of the frame whose processing produced it

which covers queueing, decoding, alignment (incl. its ``align.latency`` wait, in frame time), the
estimator, JSON, and the Zenoh hop. The RMS window is not in it (an estimate's content is windowed,
its *publication* is not delayed by the window). The service hands frames to the pipeline in batches
(``handle_frames``); the frame an estimate is timed from is then the earliest of its batch that could
have made the estimate due (an upper bound: the frame that did complete the block came no earlier).
Stages (p50 / p99): *queue* (arrival -> dequeue of
that frame), *pipeline* (dequeue -> publish call: decode, align, the estimator call), *publish*
(JSON + put), *transport* (put returned -> received in the other process). Also printed: the
estimate's own tick -> received (the frames carry wall-clock times, so the tick does too), which adds
``align.latency`` and the wait for the estimator's block to the above.
Run: ``python -m edge.bench latency`` (options: ``--duration S``; ``--vector-min-frames N``, the
pipeline's switch between frame-by-frame and vectorised work per block, default
:data:`edge.pipeline.VECTOR_MIN_FRAMES`; 0 = always vectorised).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time

import numpy as np


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv: list[str] | float | None = None) -> dict:
    import argparse

    import can

    from edge.config import load_config
    from edge.paths import SCENARIO_DIR
    from edge.service import EdgeService
    from edge.sim.frames import send_realtime
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    ap = argparse.ArgumentParser(prog="python -m edge.bench latency")
    ap.add_argument("--duration", type=float, default=20.0, help="seconds of the demo scenario")
    ap.add_argument("--vector-min-frames", type=int, default=None,
                    help="frames per block from which the live path vectorises (default: the pipeline's)")
    if isinstance(argv, (int, float)):
        args = ap.parse_args([f"--duration={argv}"])
    else:
        args = ap.parse_args(argv or [])
    duration = args.duration
    channel = f"latency-{os.getpid()}"
    cfg = load_config(None, ["can.interface=virtual", f"can.channel={channel}",
                             "zenoh.publish_rate=1000", "can.receive_queue=1000000"])
    scenario = load_scenario(SCENARIO_DIR / "demo.yaml", {"duration": duration})
    frames = simulate(scenario, cfg).frames or []
    port = _free_port()
    tmp = f"/tmp/adhesion-latency-{os.getpid()}.sqlite"
    svc = EdgeService(cfg, zenoh_overrides={"listen/endpoints": f'["tcp/127.0.0.1:{port}"]'}, store_path=tmp)
    svc.start()
    if args.vector_min_frames is not None:
        svc.pipeline.vector_min_frames = args.vector_min_frames
    current: dict = {"arrival": 0.0, "dequeued": 0.0, "batch": None, "block_end": None}
    orig_handle, orig_pub = svc.handle_frame, svc.publisher.publish_estimates
    orig_on_block = svc.pipeline.on_block

    def on_block(block):
        # the newest tick of the block the estimator is given: the frame that made it due completed it
        current["block_end"] = float(block.t[-1])
        if orig_on_block is not None:
            orig_on_block(block)

    svc.pipeline.on_block = on_block
    orig_batch = svc.handle_frames
    lat = cfg.align.latency

    def handle_frame(msg):
        current["arrival"], current["dequeued"], current["batch"] = msg.timestamp, time.time(), None
        return orig_handle(msg)

    def handle_frames(frames):
        current["batch"], current["dequeued"] = [m.timestamp for m in frames], time.time()
        return orig_batch(frames)

    def arrival_of(estimates) -> float:
        """The arrival of the frame that made these estimates due. Per frame: that frame. In a batch:
        the earliest frame of the batch late enough to make the newest tick of the estimator's block
        due (tick + align.latency), as on the per-frame path the frame that completes the block; the
        frame that completed it is that one or a later one, so this errs long, never short. (An
        estimate's own tick can lie earlier in the block: the wait for the rest of the block is in
        the estimate's tick -> received figure on both paths.)"""
        batch = current["batch"]
        if batch is None:
            return current["arrival"]
        end = current["block_end"]
        need = (end if end is not None else max(e.t for e in estimates)) + lat
        late_enough = [t for t in batch if t >= need - 1e-9]
        return min(late_enough) if late_enough else batch[0]

    publish_cost: list[float] = []
    stamps: dict[tuple[int, float], tuple[float, float, float, float]] = {}

    def publish_estimates(estimates, position=None):
        t_call = time.time()
        t = time.perf_counter()
        n = orig_pub(estimates, position)
        t_done = time.time()
        if n:
            publish_cost.append(time.perf_counter() - t)
        arrival = arrival_of(estimates) if estimates else 0.0
        for e in estimates:
            stamps[(e.wheelset, round(e.t, 6))] = (arrival, current["dequeued"], t_call, t_done)
        return n

    svc.handle_frame = handle_frame
    svc.handle_frames = handle_frames
    svc.publisher.publish_estimates = publish_estimates
    sub_proc = subprocess.Popen(
        [sys.executable, "-m", "edge.bench._subscriber", "--connect", f"tcp/127.0.0.1:{port}"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    if "ready" not in (sub_proc.stdout.readline() or ""):
        sub_proc.kill()
        raise RuntimeError("subscriber process did not start")
    t_wait = time.monotonic() + 5
    while not svc.publisher.link_up() and time.monotonic() < t_wait:
        time.sleep(0.05)
    time.sleep(0.3)
    stop = threading.Event()
    tx = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    loop = threading.Thread(target=svc.run, args=(stop,), daemon=True)
    loop.start()
    t0 = time.monotonic()
    send_realtime(frames, tx, restamp=True)
    sent_for = time.monotonic() - t0
    time.sleep(1.0)
    stop.set()
    loop.join(10)
    backlog = svc.source.stats() if hasattr(svc.source, "stats") else {}
    time.sleep(0.5)  # the last puts reach the subscriber
    received, _ = sub_proc.communicate("stop\n", timeout=30)
    svc.close()
    tx.shutdown()
    for suffix in ("", "-wal", "-shm"):
        if os.path.exists(tmp + suffix):
            os.unlink(tmp + suffix)
    lat_total, lat_service, arrived, tick_age = [], [], [], []
    stage: dict[str, list[float]] = {"queue": [], "pipeline": [], "publish": [], "transport": []}
    lines = received.strip().splitlines()
    for ws, t_est, t_recv in json.loads(lines[-1]) if lines else []:
        a = stamps.get((ws, round(t_est, 6)))
        if a is None:
            continue
        arrival, dequeued, t_call, t_done = a
        lat_total.append(t_recv - arrival)
        tick_age.append(t_recv - t_est)  # frames are stamped with wall-clock time: so is the tick
        lat_service.append(t_recv - dequeued)
        arrived.append(arrival)
        stage["queue"].append(dequeued - arrival)
        stage["pipeline"].append(t_call - dequeued)
        stage["publish"].append(t_done - t_call)
        stage["transport"].append(t_recv - t_done)
    tot = np.array(lat_total) * 1e3
    ser = np.array(lat_service) * 1e3
    # steady state: frames that arrived 5 s or more after the first (start-up transients aside)
    arr = np.array(arrived)
    steady = tot[arr >= arr.min() + 5.0] if arr.size else tot
    res = {
        "frames": len(frames),
        "frame_rate": len(frames) / max(sent_for, 1e-9),
        "estimates_received": int(tot.size),
        "p50_ms": float(np.percentile(tot, 50)) if tot.size else float("nan"),
        "p99_ms": float(np.percentile(tot, 99)) if tot.size else float("nan"),
        "max_ms": float(tot.max()) if tot.size else float("nan"),
        "service_p50_ms": float(np.percentile(ser, 50)) if ser.size else float("nan"),
        "service_p99_ms": float(np.percentile(ser, 99)) if ser.size else float("nan"),
        "steady_p50_ms": float(np.percentile(steady, 50)) if steady.size else float("nan"),
        "steady_p99_ms": float(np.percentile(steady, 99)) if steady.size else float("nan"),
        "publish_p50_ms": float(np.percentile(publish_cost, 50) * 1e3) if publish_cost else float("nan"),
        "publish_p99_ms": float(np.percentile(publish_cost, 99) * 1e3) if publish_cost else float("nan"),
        "target_p99_ms": 5.0,
        # the estimate's own tick -> received: align.latency, the wait for the block, the service
        "tick_to_received_p50_ms": float(np.percentile(tick_age, 50) * 1e3) if tick_age else float("nan"),
        "tick_to_received_p99_ms": float(np.percentile(tick_age, 99) * 1e3) if tick_age else float("nan"),
        "stages_ms": {
            k: {
                "p50": float(np.percentile(v, 50) * 1e3) if v else float("nan"),
                "p99": float(np.percentile(v, 99) * 1e3) if v else float("nan"),
            }
            for k, v in stage.items()
        },
        "vector_min_frames": svc.pipeline.vector_min_frames,
        "load_average": list(os.getloadavg()),
        "bus": backlog,
    }
    print(f"latency frame arrival -> estimate received over Zenoh: p50 {res['p50_ms']:.2f} ms, "
          f"p99 {res['p99_ms']:.2f} ms (max {res['max_ms']:.1f} ms, n={res['estimates_received']}); "
          f"dequeue -> received: p50 {res['service_p50_ms']:.2f} ms, p99 {res['service_p99_ms']:.2f} ms; "
          f"after the first 5 s: p50 {res['steady_p50_ms']:.2f} ms, p99 {res['steady_p99_ms']:.2f} ms; "
          f"JSON + put of one batch: p50 {res['publish_p50_ms']:.2f} ms, p99 {res['publish_p99_ms']:.2f} ms; "
          f"{res['frame_rate']:.0f} frames/s offered; target p99 <= 5 ms; load {os.getloadavg()[0]:.2f}; "
          f"vector_min_frames {res['vector_min_frames']}")
    print(f"  estimate's tick -> received: p50 {res['tick_to_received_p50_ms']:.2f} ms, "
          f"p99 {res['tick_to_received_p99_ms']:.2f} ms (align.latency {1e3 * lat:.0f} ms included)")
    print("  stages p50 / p99 ms: " + "; ".join(
        f"{k} {v['p50']:.2f} / {v['p99']:.2f}" for k, v in res["stages_ms"].items()))
    return res


if __name__ == "__main__":
    main(sys.argv[1:])
