"""The live path at a full bus, driven from another process: CPU per frame, drops, backlog, saturation.

    python -m edge.bench live                       # 8 000 frames/s for 10 s, then the saturation search
    python -m edge.bench.live --rate 8000 --seconds 60 [--no-saturation] [--pairs N]

A load generator in its own process (:mod:`edge.bench._sender`, a socketcand-protocol hub on loopback)
sends the 6-node synthetic log at ``--rate`` frames/s, each frame stamped with its send instant, and
prints the frames it sent per second of sending. In this process, one consumer at a time reads them
through python-can's ``socketcand`` interface:

* **plain**: the yardstick, a python-can ``recv`` + cantools ``decode_message`` loop;
* **pipeline**: the service's input path: :class:`~edge.sources.bus.LiveFrameSource` with the service's
  own ``can.receive_queue`` (config default) handing the reader's column batches (``get_columns``:
  everything queued, held until a block can be due) to :meth:`~edge.pipeline.Pipeline.feed_batch`
  (chunked decode and align, the estimator per tick block);
* **per-frame** (``--per-frame``, not in the default run): the reference path, ``get`` +
  :meth:`~edge.pipeline.Pipeline.feed` frame by frame.

CPU per frame is this process's CPU time (``time.process_time``: the consumer and the reader thread,
python-can's parsing included, the sender excluded) divided by the frames it processed; the sender
is stopped before the consumer drains, and the drain is counted as work (it is). The reader
thread's own share (its pthread CPU clock) is printed too. Drops are the
source's counted queue overflows; the backlog is the queue length sampled every 0.25 s while
sending (max) and at the moment sending ended. The saturation search doubles the rate (then bisects)
with short runs; the saturation rate is the highest tested rate with 0 drops and a backlog at the end
of sending below 1 % of the frames sent. ``uptime`` is printed: the machine's load moves every figure.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
from typing import Any

SECONDS = 10.0
RATE = 8000.0
OVERRIDES: list[str] = []  # config overrides for the pipeline consumer (``--set``)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_sender(rate: float, seconds: float) -> tuple[subprocess.Popen, int]:
    port = _free_port()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "edge.bench._sender", "--port", str(port), "--rate", str(rate),
         "--seconds", str(seconds)],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    line = proc.stdout.readline()
    if not line or not json.loads(line).get("ready"):
        proc.kill()
        raise RuntimeError("load generator did not start")
    return proc, port


def _bus_kwargs(port: int) -> dict[str, Any]:
    return {"interface": "socketcand", "host": "127.0.0.1", "port": port, "channel": "can0"}


def _run(kind: str, rate: float, seconds: float) -> dict[str, Any]:
    """One run: sender process at ``rate`` for ``seconds``; consumer ``kind`` here."""
    import can

    proc, port = _start_sender(rate, seconds)
    sender: dict[str, Any] = {}

    def read_sender() -> None:
        line = proc.stdout.readline()
        if line:
            sender.update(json.loads(line))

    watcher = threading.Thread(target=read_sender, daemon=True)
    watcher.start()
    processed = 0
    backlog_max = 0
    backlog_end = None
    dropped = 0
    batches = 0
    if kind == "plain":
        import cantools

        from edge.config import load_config

        cfg = load_config()
        db = cantools.database.load_file(str(cfg.resolve(cfg.dbc.files[0])))
        bus = can.Bus(**_bus_kwargs(port))
        c0 = time.process_time()
        idle_since = None
        try:
            while True:
                msg = bus.recv(0.2)
                if msg is None:
                    if sender:  # sending has ended and nothing more comes
                        break
                    continue
                db.decode_message(msg.arbitration_id, msg.data)
                processed += 1
        finally:
            cpu = time.process_time() - c0
            bus.shutdown()
        del idle_since
    else:
        from edge.config import CanBusConfig, load_config
        from edge.pipeline import Pipeline
        from edge.sources.bus import LiveFrameSource

        cfg = load_config(overrides=list(OVERRIDES))
        can_cfg = CanBusConfig(
            interface="socketcand",
            channel="can0",
            kernel_filters=False,  # on SocketCAN the kernel filters; socketcand would filter in Python
            receive_queue=cfg.can.receive_queue,
            extra={"host": "127.0.0.1", "port": port},
        )
        pipe = Pipeline(cfg)
        c0 = time.process_time()
        src = LiveFrameSource(can_cfg)
        next_sample = time.monotonic()
        try:
            while True:
                now = time.monotonic()
                if now >= next_sample:
                    q = src.stats()["queued"]
                    backlog_max = max(backlog_max, q)
                    next_sample = now + 0.25
                if sender and backlog_end is None:
                    backlog_end = src.stats()["queued"]
                if kind == "per-frame":
                    msg = src.get(0.2)
                    if msg is None:
                        if sender:
                            break
                        continue
                    pipe.feed(msg)
                    processed += 1
                    continue
                # as the service's run loop: the reader's columns, held until a block can be due
                frames = src.get_columns(0.2, hold=pipe.hold_window())
                if not frames:
                    if sender:
                        break
                    continue
                pipe.feed_batch(frames)
                processed += len(frames)
                batches += 1
        finally:
            reader_cpu = src.reader_cpu_time()
            src.close()
            cpu = time.process_time() - c0
        dropped = src.stats()["dropped"]
    if kind == "plain":
        reader_cpu = None
    watcher.join(seconds + 30)
    proc.wait(30)
    return {
        "consumer": kind,
        "offered_rate": rate,
        "sent": sender.get("sent", 0),
        "sender_rate": round(sender.get("rate", 0.0), 1),
        "sender_seconds": round(sender.get("seconds", 0.0), 2),
        "processed": processed,
        "dropped": dropped,
        "backlog_max": backlog_max,
        "backlog_end_of_sending": backlog_end if backlog_end is not None else 0,
        "cpu_s": round(cpu, 3),
        "cpu_us_per_frame": round(1e6 * cpu / max(processed, 1), 2),
        "cpu_pct_of_sending_time": round(100.0 * cpu / max(sender.get("seconds", 1e-9), 1e-9), 1),
        "mean_batch": round(processed / batches, 1) if batches else None,
        # the reader thread's own CPU (python-can's recv and the hand-over into columns)
        "reader_us_per_frame": (
            round(1e6 * reader_cpu / max(processed, 1), 2) if reader_cpu is not None else None
        ),
    }


def _line(r: dict[str, Any]) -> str:
    return (
        f"  {r['consumer']:8s} offered {r['offered_rate']:.0f}/s: sender {r['sent']} frames in "
        f"{r['sender_seconds']} s = {r['sender_rate']:.0f}/s; processed {r['processed']}, dropped "
        f"{r['dropped']}, backlog max {r['backlog_max']} / at end of sending "
        f"{r['backlog_end_of_sending']}; CPU {r['cpu_us_per_frame']} us/frame "
        f"({r['cpu_pct_of_sending_time']} % of a core over the sending time)"
        + (f"; {r['mean_batch']} frames per batch" if r.get("mean_batch") else "")
        + (f"; reader thread {r['reader_us_per_frame']} us/frame" if r.get("reader_us_per_frame") else "")
    )


def _keeps_up(r: dict[str, Any]) -> bool:
    return r["dropped"] == 0 and r["backlog_end_of_sending"] <= 0.01 * max(r["sent"], 1)


def saturation(start: float = 8000.0, seconds: float = 5.0, max_rate: float = 64000.0) -> dict[str, Any]:
    """Highest tested rate the pipeline keeps up with (see the module doc)."""
    runs = []
    lo, hi = 0.0, None
    rate = start
    while rate <= max_rate:
        r = _run("pipeline", rate, seconds)
        runs.append(r)
        print(_line(r), flush=True)
        if _keeps_up(r):
            lo = rate
            rate *= 2
        else:
            hi = rate
            break
    if hi is not None and lo > 0:
        for _ in range(2):  # two bisection steps
            mid = round((lo + hi) / 2, -2)
            r = _run("pipeline", mid, seconds)
            runs.append(r)
            print(_line(r), flush=True)
            lo, hi = (mid, hi) if _keeps_up(r) else (lo, mid)
    return {"saturation_rate": lo, "runs": runs}


def main(
    rate: float = RATE,
    seconds: float = SECONDS,
    search: bool = True,
    per_frame: bool = False,
    pairs: int = 1,
) -> dict[str, Any]:
    """The yardstick and the pipeline ``pairs`` times in turn (plain, pipeline, plain, ...: a change
    of the machine's speed hits both alike), each pair's CPU ratio and their median; then the
    per-frame path and the saturation search if asked."""
    logging.disable(logging.WARNING)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        load = os.getloadavg()
        print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (2-core machine: figures are noisy)")
        runs = []
        for _ in range(max(1, int(pairs))):
            plain = _run("plain", rate, seconds)
            print(_line(plain), flush=True)
            pipe = _run("pipeline", rate, seconds)
            print(_line(pipe), flush=True)
            r = pipe["cpu_us_per_frame"] / plain["cpu_us_per_frame"] if plain["cpu_us_per_frame"] else None
            print(f"  CPU per frame, pipeline / plain python-can + cantools loop: {r:.2f} (target <= 1.0)")
            runs.append({"plain": plain, "pipeline": pipe, "ratio_cpu_per_frame": r})
        ratios = [p["ratio_cpu_per_frame"] for p in runs if p["ratio_cpu_per_frame"] is not None]
        ratio = statistics.median(ratios) if ratios else None
        if len(runs) > 1:
            print(
                f"  {len(runs)} pairs: ratio median {ratio:.2f}, range {min(ratios):.2f}-{max(ratios):.2f}; "
                f"dropped {sum(p['pipeline']['dropped'] for p in runs)} in all"
            )
        # the last pair's runs, and the median ratio of all pairs
        out: dict[str, Any] = {**runs[-1], "ratio_cpu_per_frame": ratio}
        if len(runs) > 1:
            out["pairs"] = runs
        if per_frame:
            ref = _run("per-frame", rate, seconds)
            print(_line(ref), flush=True)
            out["per_frame"] = ref
        if search:
            sat = saturation(start=rate / 2)
            print(f"  saturation: {sat['saturation_rate']:.0f} frames/s with 0 drops (runs of 5 s)")
            out["saturation"] = sat
        load = os.getloadavg()
        print(f"load average after {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
        return out
    finally:
        logging.disable(logging.NOTSET)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="live path at a full bus (load generator in another process)")
    ap.add_argument("--rate", type=float, default=RATE)
    ap.add_argument("--seconds", type=float, default=SECONDS)
    ap.add_argument("--no-saturation", action="store_true")
    ap.add_argument("--per-frame", action="store_true", help="also run the per-frame reference path")
    ap.add_argument("--pairs", type=int, default=1,
                    help="plain and pipeline runs in turn, this many pairs; the median ratio is printed")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override for the pipeline, e.g. align.block_ticks=40")
    a = ap.parse_args()
    OVERRIDES.extend(a.set)
    fig = main(a.rate, a.seconds, not a.no_saturation, a.per_frame, a.pairs)
    print(json.dumps(fig, indent=2, default=float))
