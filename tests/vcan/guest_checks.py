"""Helpers of the vcan guest harness: inputs made on the host, python-can checks run in the guest.

    python tests/vcan/guest_checks.py prepare --out DIR [--mode smoke|full]   (host, before boot)
    python tests/vcan/guest_checks.py socketcan --out DIR                     (guest, needs vcan0)

Every check inside the guest raises (exit 1, message on the console) on failure: the harness must
fail loudly when the guest boots but SocketCAN or python-can's socketcan interface does not work.
The host-side assertions on the files written here live in test_vcan_guest.py.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import can
import cantools

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from edge.integrity import frame_crc  # noqa: E402
from edge.recorder import format_candump  # noqa: E402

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


def prepare(out: Path, mode: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    frames = smoke_frames()
    with open(out / SMOKE_LOG, "w", encoding="ascii") as f:
        for m in frames:
            f.write(format_candump(m, "can0"))
    info = {"smoke_frames": len(frames), "mode": mode}
    (out / "prepare.json").write_text(json.dumps(info, indent=1))
    print(f"prepare: {len(frames)} smoke frames -> {out / SMOKE_LOG}")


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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["prepare", "socketcan"])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--mode", default="full", choices=["smoke", "full"])
    p.add_argument("--channel", default="vcan0")
    args = p.parse_args(argv)
    if args.what == "prepare":
        prepare(args.out, args.mode)
    else:
        socketcan_checks(args.out, args.channel)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
