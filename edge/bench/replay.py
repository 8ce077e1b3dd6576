"""Replay and live-input speed. ``python -m edge.bench replay``.

1. Replay of a 6-node 200 Hz 60 s log (the simulator's ``irregular-dry``; a synthetic log built with
   ``edge.decode.integrity`` if the simulator is unavailable): x real time for the batch path and the
   per-frame path, wall and CPU, split into input (read + decode + align) and estimator, and the ratio
   of the two (issue 16: batch >= 25x the per-frame path). Replay as a whole process, start-up
   included, on a 600 s log is measured by :mod:`edge.bench.startup`.
2. Live path: :mod:`edge.bench.live` at 8,000 frames/s (a fully loaded 1 Mbit/s bus) for a few
   seconds, the load generator in another process: CPU per frame of ``LiveFrameSource`` +
   ``Pipeline`` next to the plain python-can + cantools ``decode_message`` loop, drops and backlog.

Figures depend on what else runs on the machine: both wall and CPU time are printed.

``python -m edge.bench.replay stages LOG`` prints the CPU seconds of each stage of the streaming
replay of ``LOG`` (config, set-up, read, decode, align, estimator, CSV) in this process;
``calls LOG [120,400,2000]`` the CPU per call of each stage when the chunked path gets that many
frames at a time; ``cold LOG [325] [0.02]`` the same for the live consumer's column batches of that
size with the thread asleep that long between calls (as between blocks on the live path);
``break-even LOG [10,17,34]`` frame-by-frame against vectorised ``feed_batch`` for those
``align.block_ticks``; ``csv LOG`` the CPU per row of the CSV writer, Python and compiled.
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import can
import numpy as np

from edge.config import EdgeConfig, load_config
from edge.paths import SCENARIO_DIR
from edge.records import Frame

LIVE_RATE = 8000.0  # frames/s: ~1 Mbit/s fully loaded with 8-byte standard frames
LIVE_SECONDS = 5.0
PER_FRAME_SECONDS = 10.0  # the per-frame path is timed on the first 10 s of the log


def synth_frames(cfg: EdgeConfig, duration: float, seed: int = 7) -> list[can.Message]:
    """A 6-node 200 Hz log with valid counters and CRCs (fallback when the simulator is missing)."""
    import cantools

    from edge.decode.integrity import frame_crc_batch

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
        return "synthetic (edge.decode.integrity)", 60.0


def _estimator(cfg: EdgeConfig) -> tuple[Any, str]:
    try:
        from edge.estimate.vehicle import VehicleEstimator

        return VehicleEstimator(cfg), "VehicleEstimator"
    except ImportError:
        return _NullEstimator(), "none (edge.estimate.vehicle missing)"


class _NullEstimator:
    """Consumes blocks and returns nothing: isolates the input path's own cost."""

    def process(self, block: Any) -> list:
        return []


def write_log(frames: Iterable[Frame], path: str | Path) -> int:
    """Write ``frames`` (as the log readers hand them over) with python-can's writer for ``path``'s
    suffix (``.log``, ``.asc``, ``.blf``); returns the number written."""
    n = 0
    with can.Logger(str(path)) as logger:
        for f in frames:
            logger.on_message_received(can.Message(
                timestamp=f.timestamp, arbitration_id=f.arbitration_id, is_extended_id=f.is_extended_id,
                is_error_frame=f.is_error_frame, is_remote_frame=f.is_remote_frame, dlc=f.dlc,
                data=f.data, channel=f.channel, is_fd=f.is_fd, bitrate_switch=f.bitrate_switch,
                error_state_indicator=f.error_state_indicator))
            n += 1
    return n


def stages(path: str | Path, cfg: EdgeConfig | None = None) -> dict[str, float]:
    """CPU seconds of each stage of the streaming replay of ``path`` (this process's time):
    config, set-up (DBC, estimator design), reading the chunks, decode, align, estimator, CSV."""
    from edge.align import ChunkAligner
    from edge.commands.replay import CsvWriter
    from edge.decode.batch import BatchDecoder, LogChunks
    from edge.pipeline import make_estimator

    pt = time.process_time
    a = pt()
    cfg = cfg or load_config()
    out = {"config": pt() - a}
    a = pt()
    dec, al, est = BatchDecoder(cfg), ChunkAligner(cfg), make_estimator(cfg)
    out["set-up"] = pt() - a
    for k in ("read", "decode", "align", "estimator", "csv"):
        out[k] = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        w = CsvWriter(Path(tmp) / "out.csv")
        it = iter(LogChunks(path))
        while True:
            a = pt()
            fa = next(it, None)
            b = pt()
            out["read"] += b - a
            if fa is None:
                break
            items = dec.decode(fa)
            c = pt()
            blocks = al.push(items.ts, items.node_idx, items.values, items.speed)
            d = pt()
            done = [e for blk in blocks for e in est.process(blk)]
            e = pt()
            w.write(done)
            f = pt()
            out["decode"] += c - b
            out["align"] += d - c
            out["estimator"] += e - d
            out["csv"] += f - e
        w.close()
    return {k: round(v, 3) for k, v in out.items()}


STAGES = ("arrays", "decode", "align", "estimator")


def _stage_times(arrays: Any, dec: Any, al: Any, est: Any) -> tuple[float, float, float, float]:
    """CPU s of this thread for each of :data:`STAGES` on one call: ``arrays()`` makes the frame
    arrays, then decode, align and the estimator on the blocks that became due."""
    tt = time.thread_time
    a = tt()
    part = arrays()
    b = tt()
    items = dec.decode(part)
    c = tt()
    blocks = al.push(items.ts, items.node_idx, items.values, items.speed)
    d = tt()
    for blk in blocks:
        est.process(blk)
    return b - a, c - b, d - c, tt() - d


def call_costs(path: str | Path, sizes: list[int], frames: int = 48_000) -> dict[int, dict[str, float]]:
    """CPU ms per call of each stage of the chunked path when it is handed ``size`` frames at a time
    (the first ``frames`` frames of ``path``): frame arrays, decode, align, estimator (per call that
    had ticks to estimate); and us per frame in all. Shows the fixed cost of one vectorised call."""
    from edge.align import ChunkAligner
    from edge.decode.batch import BatchDecoder, LogChunks, arrays_from_messages
    from edge.pipeline import make_estimator

    cfg = load_config()
    fa = next(iter(LogChunks(path, frames)))
    msgs = [fa.message(i) for i in range(len(fa))]
    out = {}
    for size in sizes:
        dec, al, est = BatchDecoder(cfg), ChunkAligner(cfg), make_estimator(cfg)
        tot = dict.fromkeys(STAGES, 0.0)
        calls = 0
        for i in range(0, len(msgs), size):
            part = msgs[i : i + size]
            times = _stage_times(lambda p=part: arrays_from_messages(p), dec, al, est)
            for k, v in zip(tot, times, strict=True):
                tot[k] += v
            calls += 1
        out[size] = {f"{k}_ms_per_call": round(1e3 * v / calls, 2) for k, v in tot.items()}
        out[size]["us_per_frame"] = round(1e6 * sum(tot.values()) / len(msgs), 1)
    return out


def cold_calls(
    path: str | Path, size: int, pause: float, frames: int = 96_000, warm: int = 20
) -> dict[str, float]:
    """CPU ms per call of each stage of the live consumer (the reader's column batches of ``size``
    frames -> arrays, decode, align, estimator) over the first ``frames`` frames of ``path``, with the
    thread asleep ``pause`` s between calls as the live consumer is between blocks (its caches and
    branch predictors then start cold: on a small VM a 20 ms pause doubles the cost of a call);
    the first ``warm`` calls are not counted. ``pause`` 0: back-to-back calls."""
    from edge.align import ChunkAligner
    from edge.decode.batch import BatchDecoder, LogChunks, arrays_from_columns
    from edge.pipeline import make_estimator
    from edge.sources.bus import FrameColumns

    cfg = load_config()
    fa = next(iter(LogChunks(path, frames)))
    msgs = [fa.message(i) for i in range(len(fa))]
    cols = [FrameColumns.of(msgs[i : i + size]) for i in range(0, len(msgs), size)]
    dec, al, est = BatchDecoder(cfg), ChunkAligner(cfg), make_estimator(cfg)
    tot = dict.fromkeys(STAGES, 0.0)
    calls = 0
    for k, c in enumerate(cols):
        times = _stage_times(lambda c=c: arrays_from_columns(c.timestamp, c.arbitration_id, c.flags, c.data),
                             dec, al, est)  # fmt: skip
        if k >= warm:
            for key, v in zip(tot, times, strict=True):
                tot[key] += v
            calls += 1
        if pause:
            time.sleep(pause)
    out = {f"{k}_ms_per_call": round(1e3 * v / max(calls, 1), 3) for k, v in tot.items()}
    out["us_per_frame"] = round(1e6 * sum(tot.values()) / max(calls * size, 1), 2)
    return out


def csv_costs(path: str | Path, rounds: int = 3, batch: int = 1100) -> dict[str, Any]:
    """CPU us per row of the replay CSV writer on the estimates of ``path`` (written ``batch`` rows
    per call, as the replay hands them over): the Python formatter and the compiled one
    (``csv_rows``, when built), alternately for ``rounds`` rounds; and whether their bytes agree."""
    from edge import kernels
    from edge.commands.replay import CsvWriter
    from edge.pipeline import replay

    est: list = []
    replay(path, load_config(), on_estimates=est.extend)
    ways = [False] + ([True] if kernels.wanted() else [])
    out: dict[str, Any] = {"rows": len(est)}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(rounds):
            for compiled in ways:
                w = CsvWriter(Path(tmp) / f"{compiled}.csv", compiled=compiled)
                c0 = time.process_time()
                for a in range(0, len(est), batch):
                    w.write(est[a : a + batch])
                cpu = time.process_time() - c0
                w.close()
                key = "compiled_us_per_row" if compiled else "python_us_per_row"
                out.setdefault(key, []).append(round(1e6 * cpu / max(len(est), 1), 2))
        if len(ways) == 2:
            files = [(Path(tmp) / f"{c}.csv").read_bytes() for c in ways]
            out["same_bytes"] = files[0] == files[1]
    return out


def break_even(path: str | Path, block_ticks: list[int], batch: int = 9, frames: int = 36_000) -> dict:
    """CPU us per frame of ``Pipeline.feed_batch`` fed ``batch`` frames at a time, frame by frame
    (``vector_min_frames`` huge) and vectorised per block (0), for several ``align.block_ticks``:
    where one vectorised call per block becomes the cheaper way (``pipeline.VECTOR_MIN_FRAMES``)."""
    from edge.decode.batch import LogChunks
    from edge.pipeline import Pipeline

    fa = next(iter(LogChunks(path, frames)))
    msgs = [fa.message(i) for i in range(len(fa))]
    out = {}
    for bt in block_ticks:
        cfg = load_config(overrides=[f"align.block_ticks={bt}"])
        row = {}
        for label, vmin in (("frame_by_frame", 10**9), ("vectorised", 0)):
            p = Pipeline(cfg)
            p.vector_min_frames = vmin
            c0 = time.thread_time()
            for i in range(0, len(msgs), batch):
                p.feed_batch(msgs[i : i + batch])
            p.finish()
            row[f"{label}_us_per_frame"] = round(1e6 * (time.thread_time() - c0) / len(msgs), 1)
        row["frames_per_block"] = round(len(msgs) / max(1, p.ticks) * bt)
        out[bt] = row
    return out


def bench_replay(path: Path, cfg: EdgeConfig, duration: float) -> dict[str, Any]:
    from edge.align import ChunkAligner
    from edge.decode.batch import BatchDecoder, LogChunks
    from edge.pipeline import replay

    out: dict[str, Any] = {}
    # input stages alone, the streaming chunked path (best of 3: other jobs share this machine)
    best = math.inf
    for _ in range(3):
        c0 = time.perf_counter()
        dec, al = BatchDecoder(cfg), ChunkAligner(cfg)
        blocks, n = [], 0
        for fa in LogChunks(path):
            items = dec.decode(fa)
            blocks.extend(al.push(items.ts, items.node_idx, items.values, items.speed))
            n += len(fa)
        blocks.extend(al.flush())
        best = min(best, time.perf_counter() - c0)
    out["frames"] = n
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
    from edge.sources.bus import read_log

    with tempfile.TemporaryDirectory() as tmp:
        blf = Path(tmp) / "bench.blf"
        write_log(read_log(path), blf)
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


def main() -> dict:
    import sys

    if len(sys.argv) > 2 and sys.argv[1] in ("stages", "calls", "cold", "break-even", "csv"):
        logging.disable(logging.WARNING)
        load0 = os.getloadavg()[0]
        if sys.argv[1] == "stages":  # python -m edge.bench.replay stages LOG
            st = stages(sys.argv[2])
            print(f"streaming replay of {sys.argv[2]}, CPU s per stage (load {load0:.2f}): "
                  + ", ".join(f"{k} {v:.2f}" for k, v in st.items()) + f"; sum {sum(st.values()):.2f}")
            return st
        if sys.argv[1] == "cold":  # python -m edge.bench.replay cold LOG [SIZE] [PAUSE]
            size = int(sys.argv[3]) if len(sys.argv) > 3 else 325
            pause = float(sys.argv[4]) if len(sys.argv) > 4 else 0.02
            res = cold_calls(sys.argv[2], size, pause)
            print(f"cold {size} frames per call, {pause:g} s between calls: {res} (load {load0:.2f})")
            return res
        if sys.argv[1] == "csv":  # python -m edge.bench.replay csv LOG
            res = csv_costs(sys.argv[2])
            print(f"CSV writer on the estimates of {sys.argv[2]}: {res} (load {load0:.2f})")
            return res
        if sys.argv[1] == "calls":  # python -m edge.bench.replay calls LOG [SIZES]
            sizes = [int(x) for x in (sys.argv[3] if len(sys.argv) > 3 else "120,400,2000").split(",")]
            res = call_costs(sys.argv[2], sizes)
        else:  # python -m edge.bench.replay break-even LOG [BLOCK_TICKS]
            bts = [int(x) for x in (sys.argv[3] if len(sys.argv) > 3 else "10,17,34").split(",")]
            res = break_even(sys.argv[2], bts)
        for k, v in res.items():
            print(f"{sys.argv[1]} {k}: {v} (load {load0:.2f})")
        return res
    logging.disable(logging.WARNING)  # the estimator may log per-wheelset warnings; not the point here
    try:
        cfg = load_config()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "bench.log"
            source, duration = make_log(path, cfg)

            replay_fig = bench_replay(path, cfg, duration)
        from edge.bench.live import main as live_main

        live_fig = live_main(seconds=LIVE_SECONDS, search=False)
    finally:
        logging.disable(logging.NOTSET)
    fig = {"log": source, "duration_s": duration, **replay_fig, "live": live_fig}
    print(f"log: {source}, {duration:g} s, {fig['frames']} frames, {fig['ticks']} ticks")
    print(
        f"batch replay: {fig['batch_total_wall_s']:.3f} s wall = {fig['batch_x_realtime']}x real time "
        f"({fig['batch_x_realtime_cpu']}x on CPU time); input stages alone "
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
    fig["batch_over_per_frame"] = round(fig["batch_x_realtime"] / fig["per_frame_x_realtime"], 1)
    print(f"batch replay / per-frame replay, wall: {fig['batch_over_per_frame']}x (target >= 25x)")
    lv = live_fig
    print(
        f"live @ {LIVE_RATE:.0f} frames/s from another process (edge.bench.live): plain python-can + "
        f"cantools {lv['plain']['cpu_us_per_frame']} us/frame, LiveFrameSource + Pipeline "
        f"{lv['pipeline']['cpu_us_per_frame']} us/frame "
        f"(ratio {lv['ratio_cpu_per_frame']:.2f}, target <= 1.0), "
        f"dropped {lv['pipeline']['dropped']}"
    )
    return fig


if __name__ == "__main__":
    main()
