"""Helper process: the real EdgeService with the scripted pipeline on a python-can virtual bus.

Reads commands on stdin: ``mu X`` (adhesion of the frames sent from now on), ``fix M`` (GNSS fix
mode), ``quit``. Frames go out at 50 Hz (wall time), with a 3D fix every 0.1 s. Prints READY.
Usage: service_proc.py PORT STORE [INITIAL_MU]
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import can
import wayside_support as ws

from edge.service import EdgeService
from edge.sources.bus import LiveFrameSource


def main() -> int:
    port, store = int(sys.argv[1]), Path(sys.argv[2])
    channel = f"svc-{port}"
    cfg = ws.make_config(store.parent, port, channel=channel)
    overrides = ws.zenoh_listen(port)
    state = {"mu": float(sys.argv[3]) if len(sys.argv) > 3 else 0.3, "fix": 3}
    stop = threading.Event()
    tx = can.Bus(interface="virtual", channel=channel)
    svc = EdgeService(cfg, pipeline=ws.ScriptedPipeline(cfg), frame_source=LiveFrameSource(cfg.can, None),
                      zenoh_overrides=overrides, store_path=store)
    svc.start()

    def feed():
        k = 0
        lat = 52.0
        while not stop.is_set():
            if k % 5 == 0:
                for m in ws.pos_frame(0.0, lat, -1.0, state["fix"]):
                    tx.send(m)
            tx.send(ws.mu_frame(0.0, state["mu"]))
            lat += 1.0 / 111_000.0  # 50 m/s at 50 Hz
            k += 1
            time.sleep(0.02)  # the boxes' 50 Hz frame rate, not a wait

    def commands():
        for line in sys.stdin:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "quit":
                break
            state[parts[0]] = float(parts[1]) if parts[0] == "mu" else int(parts[1])
        stop.set()

    threading.Thread(target=feed, daemon=True).start()
    threading.Thread(target=commands, daemon=True).start()
    print("READY", flush=True)
    try:
        svc.run(stop)
    finally:
        svc.close()
        tx.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
