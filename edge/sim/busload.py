"""CAN bus load of a node map from its DBC: frame sizes and cycle times (``python -m edge.sim.busload``).

Worst-case frame length with bit stuffing (classical CAN, Davis, Burns, Bril, Lukkien 2007, "Controller
Area Network (CAN) schedulability analysis: refuted, revisited and revised", eq. 3): a frame of n data
bytes is 8n + g + 13 + floor((g + 8n - 1) / 4) bits with g = 34 stuffable control bits for an 11-bit
identifier (54 for a 29-bit one); the 13 are the CRC delimiter, ACK, end of frame and interframe space,
which are not stuffed. An 8-byte standard frame: 135 bits.

The rate of each message is 1 / ``GenMsgCycleTime`` (the DBC's cycle time, ms); the messages counted
are those the node map reads (sample and heartbeat frames per box) and the GNSS messages of ``dbc.gnss``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from edge.errors import ConfigError


def frame_bits(data_bytes: int, *, extended: bool = False) -> int:
    """Worst-case length in bits of a classical CAN data frame of ``data_bytes`` (0..8) bytes."""
    if not 0 <= data_bytes <= 8:
        raise ValueError(f"a classical CAN frame carries 0..8 data bytes, got {data_bytes}")
    g = 54 if extended else 34
    return 8 * data_bytes + g + 13 + (g + 8 * data_bytes - 1) // 4


@dataclass(frozen=True)
class BusLoad:
    frames_per_s: float
    bits_per_s: float  # worst case, with stuffing
    messages: tuple[str, ...]

    def load(self, bitrate: float) -> float:
        """Fraction of the bus at ``bitrate`` (bit/s) the frames take in the worst case."""
        return self.bits_per_s / float(bitrate)


def config_messages(cfg: Any) -> list[str]:
    """Names of the messages the node map reads (sample and heartbeat frames) and the GNSS ones."""
    names: list[str] = []
    for node in cfg.nodes:
        for ref in node.signals.values():
            names.append(ref.message)
        if node.status_message:
            names.append(node.status_message)
    if cfg.dbc.gnss is not None:
        names += [cfg.dbc.gnss.position_message, cfg.dbc.gnss.motion_message]
    return list(dict.fromkeys(names))


def bus_load(db: Any, messages: list[str]) -> BusLoad:
    """Frames and worst-case bits per second of ``messages`` of cantools database ``db``."""
    frames = bits = 0.0
    for name in messages:
        try:
            m = db.get_message_by_name(name)
        except KeyError:
            raise ConfigError(f"message {name!r} is not in the DBC", key="dbc.files") from None
        if not m.cycle_time:
            raise ConfigError(f"message {name!r} has no GenMsgCycleTime: its rate is unknown",
                              key="dbc.files")
        rate = 1000.0 / float(m.cycle_time)
        frames += rate
        bits += rate * frame_bits(int(m.length), extended=bool(m.is_extended_frame))
    return BusLoad(frames_per_s=frames, bits_per_s=bits, messages=tuple(messages))


def config_bus_load(cfg: Any) -> BusLoad:
    """The bus load of ``cfg``'s node map and GNSS messages from its DBC files."""
    from edge.sim.frames import FrameEncoder

    return bus_load(FrameEncoder(cfg).db, config_messages(cfg))


BITRATES = (1_000_000, 500_000)


def main(argv: list[str] | None = None) -> dict:
    """Print the load of the default node map and of ``config/two-boxes.yaml`` (or the configs given)."""
    from edge.config import load_config
    from edge.paths import DEFAULT_CONFIG

    paths = list(argv or []) or [None, str(DEFAULT_CONFIG.parent / "two-boxes.yaml")]
    out = {}
    for path in paths:
        cfg = load_config(path)
        bl = config_bus_load(cfg)
        label = Path(path).name if path else "default.yaml (one box per wheelset)"
        loads = {rate: bl.load(rate) for rate in BITRATES}
        out[label] = {"boxes": len(cfg.nodes), "frames_per_s": bl.frames_per_s, "bits_per_s": bl.bits_per_s,
                      **{f"load_{rate}": v for rate, v in loads.items()}}
        print(
            f"{label}: {len(cfg.nodes)} boxes, {bl.frames_per_s:.0f} frames/s, worst case "
            f"{bl.bits_per_s / 1e3:.1f} kbit/s = "
            + ", ".join(f"{100 * v:.1f} % at {rate / 1e3:g} kbit/s" for rate, v in loads.items())
        )
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
