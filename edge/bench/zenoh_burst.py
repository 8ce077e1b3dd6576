"""A tick's burst of estimate puts over Zenoh, express against batched: cost of the puts, delivery
time and losses. ``python -m edge.bench zenoh_burst [--publishers N] [--rounds R] [--interval S]``.

The service publishes one estimate per wheelset when a block of ticks is estimated: a burst of
``N`` puts on ``N`` keys, ``CongestionControl.DROP``. This bench declares ``N`` publishers as
:class:`edge.publish.publisher.ZenohPublisher` does (JSON, DROP, ``Priority.DATA``), once with
``express=True`` and once with ``express=False`` (the ``zenoh.estimates_express`` setting), and
puts ``R`` bursts ``--interval`` s apart to a subscriber in another process over TCP loopback
(peer mode, no scouting). Printed per setting: the wall and CPU time of one burst's puts in this
thread (p50 / p99), put -> received in the other process (p50 / p99: each payload carries the wall
time just before its burst), and how many of the ``N * R`` puts never arrived.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time
from typing import Any

import numpy as np

PAYLOAD_PAD = 560  # characters: an estimate with a position is ~600 bytes of JSON


def _config(listen: str | None = None, connect: str | None = None):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps([listen] if listen else []))
    if connect:
        c.insert_json5("connect/endpoints", json.dumps([connect]))
    return c


def _subscribe(connect: str) -> int:
    """The other process: print ready, collect put -> received times, print them on stdin EOF."""
    import zenoh

    session = zenoh.open(_config(connect=connect))
    got: list[float] = []

    def on_sample(sample) -> None:
        got.append(time.time() - json.loads(sample.payload.to_bytes())["t"])

    sub = session.declare_subscriber("bench/burst/**", on_sample)
    print(json.dumps({"ready": True}), flush=True)
    sys.stdin.read()  # EOF: the caller has put its last burst and waited for it to arrive
    sub.undeclare()
    print(json.dumps(list(got)), flush=True)
    session.close()
    return 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(express: bool, publishers: int, rounds: int, interval: float) -> dict[str, Any]:
    import zenoh

    port = _free_port()
    session = zenoh.open(_config(listen=f"tcp/127.0.0.1:{port}"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "edge.bench.zenoh_burst", "--subscribe", f"tcp/127.0.0.1:{port}"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        if not line or not json.loads(line).get("ready"):
            raise RuntimeError("subscriber did not start")
        deadline = time.monotonic() + 30.0
        while not session.info.peers_zid():  # the subscriber's session has connected
            if time.monotonic() > deadline:
                raise RuntimeError("subscriber did not connect")
            time.sleep(0.01)
        pubs = [
            session.declare_publisher(
                f"bench/burst/{k}",
                encoding=zenoh.Encoding.APPLICATION_JSON,
                congestion_control=zenoh.CongestionControl.DROP,
                priority=zenoh.Priority.DATA,
                express=express,
            )
            for k in range(publishers)
        ]
        time.sleep(0.5)  # declarations propagate (matching) before the first burst
        wall, cpu = [], []
        pad = "x" * PAYLOAD_PAD
        for _ in range(rounds):
            t0 = time.time()
            a, c = time.perf_counter(), time.thread_time()
            for k, p in enumerate(pubs):
                p.put(f'{{"t":{t0!r},"wheelset":{k},"pad":"{pad}"}}')
            wall.append(time.perf_counter() - a)
            cpu.append(time.thread_time() - c)
            time.sleep(interval)
        time.sleep(0.5)
        out, _ = proc.communicate("", timeout=60)
        lat = np.array(json.loads(out.strip().splitlines()[-1])) * 1e3
    finally:
        if proc.poll() is None:
            proc.kill()
        session.close()
    w, c = np.array(wall) * 1e3, np.array(cpu) * 1e3

    def p50_p99(x: np.ndarray) -> list[float] | None:
        return [round(float(v), 3) for v in np.percentile(x, [50, 99])] if x.size else None

    sent = publishers * rounds
    return {
        "express": express,
        "burst_wall_ms": p50_p99(w),
        "burst_cpu_ms": p50_p99(c),
        "put_to_received_ms": p50_p99(lat),
        "sent": sent,
        "lost": sent - int(lat.size),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m edge.bench zenoh_burst")
    ap.add_argument("--publishers", type=int, default=4, help="puts per burst (wheelsets)")
    ap.add_argument("--rounds", type=int, default=400)
    ap.add_argument("--interval", type=float, default=0.05, help="s between bursts (a 10-tick block)")
    ap.add_argument("--repeat", type=int, default=2, help="alternating runs of each setting")
    ap.add_argument("--subscribe", metavar="ENDPOINT", help=argparse.SUPPRESS)
    a = ap.parse_args(argv or [])
    if a.subscribe:
        raise SystemExit(_subscribe(a.subscribe))
    runs = []
    for _ in range(a.repeat):
        for express in (True, False):
            r = run(express, a.publishers, a.rounds, a.interval)
            runs.append(r)
            print(
                f"  express={str(express):5s} burst of {a.publishers} puts: wall p50/p99"
                f" {r['burst_wall_ms']} ms,"
                f" CPU {r['burst_cpu_ms']} ms; put -> received p50/p99 {r['put_to_received_ms']} ms;"
                f" lost {r['lost']} of {r['sent']}",
                flush=True,
            )
    return {"runs": runs}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
