"""Helpers of the vcan guest harness: inputs made on the host, python-can checks run in the guest.

    python tests/vcan/guest_checks.py prepare --out DIR [--mode smoke|full]   (host, before boot)
    python tests/vcan/guest_checks.py socketcan --out DIR                     (guest, needs vcan0)
    python tests/vcan/guest_checks.py zenoh-sink --out DIR                    (guest, records Zenoh)
    python tests/vcan/guest_checks.py replay-when-ready --out DIR             (guest, after the service)

Every check inside the guest raises (exit 1, message on the console) on failure: the harness must
fail loudly when the guest boots but SocketCAN or python-can's socketcan interface does not work.
The host-side assertions on the files written here live in test_vcan_guest.py.
"""

from __future__ import annotations

import argparse
import copy
import json
import subprocess
import sys
import time
from pathlib import Path

import can
import cantools

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from edge.decode.integrity import frame_crc  # noqa: E402
from edge.sources.recorder import format_candump  # noqa: E402

DBC = REPO / "dbc" / "adhesion_sensors.dbc"
SMOKE_LOG = "smoke.log"
SMOKE_T0 = 1_765_000_000.0  # fixed epoch start: the log's own timestamps, replayed by canplayer


def smoke_frames(seconds: float = 1.0, rate: float = 100.0) -> list[can.Message]:
    """WS1 accel + gyro frames encoded with the project DBC, rolling counter and E2E CRC."""
    db = cantools.database.load_file(str(DBC))
    accel, gyro = db.get_message_by_name("WS1_Accel"), db.get_message_by_name("WS1_Gyro")
    out: list[can.Message] = []
    for k in range(int(seconds * rate)):
        t = SMOKE_T0 + k / rate
        for j, (msg, sig) in enumerate(((accel, "Accel"), (gyro, "Gyro"))):
            scale = 0.0025 if sig == "Accel" else 5e-5
            values = {f"{sig}X": (k % 50) * scale, f"{sig}Y": -(k % 30) * scale,
                      f"{sig}Z": (9.81 if sig == "Accel" else 0.0) + j * scale,
                      "Counter": k % 16, "Status": 0, "CRC": 0}
            data = bytearray(msg.encode(values, strict=True))
            data[7] = frame_crc(msg.frame_id, data)
            out.append(can.Message(timestamp=round(t + j * 0.0005, 6), arbitration_id=msg.frame_id,
                                   is_extended_id=False, data=bytes(data), channel="can0"))
    return out


def write_log(frames: list[can.Message], path: Path) -> None:
    """Plain candump -L (no python-can ' R' suffix), channel can0: what canplayer maps to vcan0."""
    with open(path, "w", encoding="ascii") as f:
        for m in frames:
            # the source channel name is dropped: canplayer skips lines whose interface has no
            # assignment, and the harness assigns exactly "can0"
            m = copy.copy(m)
            m.channel = None
            f.write(format_candump(m, "can0"))


# The service run in the guest. TCG moves only ~1.2-1.4k frames/s through Python, so the played
# log is the paper's irregular-dry scenario cut to GUEST_DURATION s at 100 Hz per sensor instead
# of 200 Hz (6 nodes x 2 frames x 100 Hz + GNSS + heartbeats, about 1230 frames/s).
SCENARIO = "config/scenarios/irregular-dry.yaml"
GUEST_DURATION = 6.0
GUEST_RATE = 100
PART1_END = 1.5  # s into the log: part 1 is played, then the malformed burst, then part 2
SILENT_NODE = "WS3"
SILENT_WINDOW = (3.0, 5.0)  # s into the log: the silent node's frames are removed here
ZENOH_SINK = "tcp/127.0.0.1:17501"  # the vcan tests' port range 17500-17599
ZENOH_SERVICE = "tcp/127.0.0.1:17502"


def prepare_service(out: Path) -> dict:
    """Simulated log -> play1.log + play2.log (with a 2 s gap of one node) + the cansend burst."""
    venv_bin = Path(sys.executable).parent
    sim = out / "sim.log"
    cmd = [str(venv_bin / "adhesion-edge"), "simulate", "--scenario", str(REPO / SCENARIO), "--out", str(sim),
           "--truth", str(out / "truth.csv"), "--set", f"duration={GUEST_DURATION}",
           "--set", f"output.sample_rate={GUEST_RATE}"]
    print("prepare:", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    with can.LogReader(str(sim)) as reader:
        frames = list(reader)
    db = cantools.database.load_file(str(DBC))
    silent_ids = sorted(m.frame_id for m in db.messages if SILENT_NODE in m.senders)
    t0 = frames[0].timestamp
    a, b = t0 + SILENT_WINDOW[0], t0 + SILENT_WINDOW[1]
    kept = [m for m in frames if not (m.arbitration_id in silent_ids and a <= m.timestamp < b)]
    part1 = [m for m in kept if m.timestamp < t0 + PART1_END]
    part2 = kept[len(part1):]
    write_log(part1, out / "play1.log")
    write_log(part2, out / "play2.log")
    write_log(kept, out / "played.log")  # what reaches the bus from canplayer, in order

    # The malformed burst, sent with cansend between the two parts. A bad-CRC frame: a genuine
    # WS4_Accel payload (counter continuing) with its CRC byte inverted.
    ws4 = db.get_message_by_name("WS4_Accel")
    last = next(m for m in reversed(part1) if m.arbitration_id == ws4.frame_id)
    bad = bytearray(last.data)
    bad[6] = (bad[6] & 0xF0) | ((bad[6] + 1) & 0x0F)  # Counter (bits 48..51) + 1
    bad[7] = frame_crc(ws4.frame_id, bad) ^ 0xFF
    inject = [
        {"frame": "101#01020304", "kind": "dlc", "node": "WS1"},  # WS1_Accel with 4 bytes, DBC says 8
        {"frame": "112#AA", "kind": "dlc", "node": "WS2"},  # WS2_Gyro with 1 byte
        {"frame": f"{ws4.frame_id:03X}#{bytes(bad).hex().upper()}", "kind": "crc", "node": "WS4"},
        {"frame": "7AB#0011223344556677", "kind": "unknown_id", "node": None},  # not in the DBC
        {"frame": "18DA00F1#0102", "kind": "unknown_id", "node": None},  # extended, not in the DBC
    ]
    (out / "inject.txt").write_text("".join(f"{x['frame']}\n" for x in inject))
    dbc_ids = {m.frame_id for m in db.messages}
    plan = {
        "scenario": SCENARIO, "duration": GUEST_DURATION, "sample_rate": GUEST_RATE,
        "frames_simulated": len(frames), "frames_played": len(kept),
        "part1": len(part1), "part2": len(part2),
        "silent_node": SILENT_NODE, "silent_ids": silent_ids, "silent_removed": len(frames) - len(kept),
        "silent_window_log": [a, b], "inject": inject,
        # frames that pass the service's kernel filters (DBC ids): what its recorder must hold
        "expected_recorded": len(kept) + sum(1 for x in inject
                                             if int(x["frame"].split("#")[0], 16) in dbc_ids
                                             and len(x["frame"].split("#")[0]) == 3),
        "zenoh_sink": ZENOH_SINK, "zenoh_service": ZENOH_SERVICE,
    }
    (out / "service-plan.json").write_text(json.dumps(plan, indent=1))
    (out / "service-plan.env").write_text(  # for guest_service.sh (no Python start-up under TCG)
        f"EXPECTED={plan['expected_recorded']}\nSINK={ZENOH_SINK}\nLISTEN={ZENOH_SERVICE}\n"
        f"SILENT_NODE={SILENT_NODE}\n")
    print(f"prepare: {len(kept)} frames to play ({len(part1)} + {len(part2)}), "
          f"{plan['silent_removed']} of {SILENT_NODE} removed, {len(inject)} to inject")
    return plan


def prepare(out: Path, mode: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    frames = smoke_frames()
    write_log(frames, out / SMOKE_LOG)
    info: dict = {"smoke_frames": len(frames), "mode": mode}
    if mode == "full":
        info["service"] = prepare_service(out)
    (out / "prepare.json").write_text(json.dumps(info, indent=1))
    print(f"prepare: {len(frames)} smoke frames -> {out / SMOKE_LOG}")


def zenoh_sink(out: Path, endpoint: str = ZENOH_SINK, key: str = "rail/**") -> None:
    """A Zenoh peer on the guest's loopback that writes every sample it gets to zenoh.jsonl."""
    import signal
    import threading

    import zenoh

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    conf.insert_json5("connect/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    lock = threading.Lock()
    with open(out / "zenoh.jsonl", "w", encoding="utf-8", buffering=1) as fh, zenoh.open(conf) as session:
        def on_sample(sample: zenoh.Sample) -> None:
            line = json.dumps({"key": str(sample.key_expr), "payload": sample.payload.to_string()})
            with lock:
                fh.write(line + "\n")

        sub = session.declare_subscriber(key, on_sample)
        (out / "zenoh-sink.ready").write_text(endpoint)
        print(f"guest: zenoh sink listening on {endpoint}", flush=True)
        while not stop.wait(0.2):
            pass
        sub.undeclare()
    print("guest: zenoh sink stopped", flush=True)


def _check(cond: bool, what: str) -> None:
    if not cond:
        raise SystemExit(f"guest: FAIL {what}")
    print(f"guest: ok   {what}", flush=True)


def socketcan_checks(out: Path, channel: str = "vcan0") -> None:
    """python-can's socketcan interface on a real (virtual) SocketCAN device."""
    results: dict = {"channel": channel}
    tx = can.Bus(interface="socketcan", channel=channel, ignore_config=True)
    # kernel filter: only 0x101 may reach this socket
    rx = can.Bus(interface="socketcan", channel=channel, ignore_config=True,
                 can_filters=[{"can_id": 0x101, "can_mask": 0x7FF, "extended": False}])
    try:
        _check(rx._is_filtered, "CAN_RAW_FILTER accepted by the kernel (socket filters, not software)")
        before = time.time()
        tx.send(can.Message(arbitration_id=0x555, is_extended_id=False, data=b"\x55" * 8))
        payload = bytes(range(1, 9))
        tx.send(can.Message(arbitration_id=0x101, is_extended_id=False, data=payload))
        # _recv_internal bypasses python-can's software filter: the first frame the socket gives
        # must already be 0x101, proving the kernel dropped 0x555.
        raw, filtered = rx._recv_internal(timeout=5.0)
        _check(raw is not None and raw.arbitration_id == 0x101 and bytes(raw.data) == payload,
               f"kernel-filtered receive gives 0x101 {payload.hex()} first (got {raw})")
        _check(rx.recv(timeout=0.3) is None, "nothing else passes the filter")
        _check(abs(raw.timestamp - before) < 5.0, "frame carries a kernel (epoch) receive timestamp")
        results["kernel_filter"] = True

        # unfiltered round trip of a whole small log, in order, bytes identical
        rx_all = can.Bus(interface="socketcan", channel=channel, ignore_config=True)
        frames = smoke_frames(seconds=0.2)
        for m in frames:
            tx.send(can.Message(arbitration_id=m.arbitration_id, is_extended_id=False, data=m.data))
        got = []
        while len(got) < len(frames):
            m = rx_all.recv(timeout=5.0)
            if m is None:
                break
            got.append(m)
        rx_all.shutdown()
        same = [(g.arbitration_id, bytes(g.data)) for g in got] == [
            (m.arbitration_id, bytes(m.data)) for m in frames]
        _check(same, f"round trip of {len(frames)} frames: ids and data identical, in order ({len(got)} got)")
        results["roundtrip_frames"] = len(got)
        ts = [g.timestamp for g in got]
        _check(all(b >= a for a, b in zip(ts, ts[1:], strict=False)), "receive timestamps are monotonic")
    finally:
        tx.shutdown()
        rx.shutdown()

    # CAN FD on the same vcan (MTU 72 set by vcan-setup.sh)
    fdtx = can.Bus(interface="socketcan", channel=channel, fd=True, ignore_config=True)
    fdrx = can.Bus(interface="socketcan", channel=channel, fd=True, ignore_config=True)
    try:
        data = bytes(range(64))
        fdtx.send(can.Message(arbitration_id=0x7A0, is_extended_id=False, is_fd=True, bitrate_switch=True,
                              data=data))
        m = fdrx.recv(timeout=5.0)
        _check(m is not None and m.is_fd and bytes(m.data) == data, "CAN FD 64-byte frame round trip")
        results["fd"] = True
    finally:
        fdtx.shutdown()
        fdrx.shutdown()
    (out / "socketcan.json").write_text(json.dumps(results, indent=1))


def replay_when_ready(out: Path, timeout: float = 600.0) -> None:
    """`adhesion-edge replay --per-frame --jsonl` of the service's black box, inside the guest.

    Same code as the CLI (edge.pipeline.replay with batch=False, the CLI's JSONL writer), but the
    imports and set-up (a minute under TCG) happen while the service runs; the replay itself
    starts once guest_service.sh writes OUT/replay.go (the service has exited, its recording is
    complete). Running it on the guest's CPU matters: numpy/BLAS pick SIMD paths by CPU, so
    only the same CPU can reproduce the live numbers bit for bit.
    """
    from edge.commands.replay import write_jsonl
    from edge.config import load_config
    from edge.pipeline import replay

    cfg = load_config(None, [])
    (out / "replay.ready").write_text("")
    t_end = time.monotonic() + timeout
    while not (out / "replay.go").exists():
        if time.monotonic() > t_end:
            raise SystemExit("guest: FAIL replay-when-ready: no replay.go")
        time.sleep(0.2)  # the host's file over the shared folder has no signal to wait on: polled
    log = Path((out / "replay.go").read_text().strip())
    result = replay(log, cfg, batch=False)
    write_jsonl(result.estimates, out / "guest-replay.jsonl")
    print(f"guest: replay of {log}: {len(result.estimates)} estimates", flush=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["prepare", "socketcan", "zenoh-sink", "replay-when-ready"])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--mode", default="full", choices=["smoke", "full"])
    p.add_argument("--channel", default="vcan0")
    args = p.parse_args(argv)
    if args.what == "prepare":
        prepare(args.out, args.mode)
    elif args.what == "zenoh-sink":
        zenoh_sink(args.out)
    elif args.what == "replay-when-ready":
        replay_when_ready(args.out)
    else:
        socketcan_checks(args.out, args.channel)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
