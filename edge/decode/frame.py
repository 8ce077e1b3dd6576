"""Per-frame DBC decoding with every integrity check (the reference path).

:class:`FrameDecoder` turns one :class:`~edge.records.Frame` (or anything with ``can.Message``'s
attribute names) into a :class:`~edge.records.DecodedFrame` (sensor
sample, values in SI units keyed by canonical channel), a :class:`~edge.records.GnssFix`, or
``None`` (status frame, or a rejected frame). Nothing here raises on bad frames: every fault is a
counted reason, per node, and is logged at a bounded rate.

Checks, in this order (the vectorised path in :mod:`edge.decode.batch` applies the same ones in
the same order, so both give the same counts and values):

1. error / remote frames (counted, dropped);
2. unknown frame id;
3. DLC (payload length != the DBC length), then a non-finite timestamp (``bad_timestamp``), then
   the frame time against the running timeline (``time_jump``, ``clock_step``:
   :class:`edge.decode.plausibility.TimelineGuard`);
4. time order per frame id: a frame older than the previous one of its id is rejected
   (``time_backwards``); after :data:`REBASE_AFTER` such frames in a row the decoder accepts the
   new time base (``time_rebase``) -- a sender's clock was reset, waiting for ever would lose it;
5. CRC (``edge.decode.integrity.frame_crc``, byte 7) when the node has a CRC signal;
6. decode (``decode_choices=False`` -> plain numbers): by the message's precompiled bit layout
   (:func:`compile_layout`, identical values and types to cantools, tested against it), or by cantools
   where the layout cannot be compiled (big-endian or float signals, multiplexing);
7. rolling counter: a repeat is a duplicate and is dropped, a jump counts the lost frames; after a
   silence longer than the node's timeout the counter is re-synchronised, not counted;
8. per channel: NaN, or a value outside the DBC's [min, max] (raw -32768 = "not available") drops
   that channel from the frame; a frame with no usable channel left is dropped;
9. sample plausibility (status bits, full scale, bogie consistency, gradient:
   :class:`edge.decode.plausibility.PlausibilityGate`, in :meth:`FrameDecoder.decode`; the batch path runs
   it over the whole log's decoded arrays).

Staleness: a node whose sample frames stop for more than ``node.timeout`` is counted once per
silence (``stale``) and reported ``silent`` in :meth:`FrameDecoder.stats`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from edge.config import EdgeConfig
from edge.decode import dbc_cache
from edge.decode.integrity import counter_step, frame_crc
from edge.decode.plausibility import INFO as PLAUSIBILITY_INFO
from edge.decode.plausibility import REASONS as PLAUSIBILITY_REASONS
from edge.decode.plausibility import PlausibilityGate, TimelineGuard
from edge.errors import ConfigError
from edge.paths import DBC_DIR
from edge.records import DecodedFrame, Frame, GnssFix

log = logging.getLogger(__name__)

REBASE_AFTER = 3  # consecutive backwards frames of one id after which the new time base is accepted
EXTENDED_FLAG = 1 << 31  # key bit that keeps 11-bit and 29-bit ids apart
GNSS_NODE = "GNSS"
POSITION_MAX_AGE = 1.0  # s; a GNSS_Position older than this is not paired with a GNSS_Motion
LOG_INTERVAL = 10.0  # s of wall time between repeated log lines for one (node, reason)

REASONS = (
    "accepted",
    "dlc",
    "bad_timestamp",
    "time_backwards",
    "time_rebase",
    "crc",
    "decode_error",
    "counter_repeat",
    "counter_jump",
    "lost_frames",
    "nan",
    "out_of_range",
    "stale",
    "time_jump",  # frame time far from the running timeline (edge.decode.plausibility.TimelineGuard)
    "clock_step",  # the timeline moved: several nodes agreed on a new frame time (not a rejection)
    *PLAUSIBILITY_REASONS,  # flagged channel samples (edge.decode.plausibility.PlausibilityGate)
    *PLAUSIBILITY_INFO,
)
NOT_REJECTIONS = (
    "accepted", "lost_frames", "stale", "time_rebase", "counter_jump", "clock_step", *PLAUSIBILITY_INFO
)


def frame_key(arbitration_id: int, is_extended: bool) -> int:
    """Lookup key of a frame id (extended ids carry :data:`EXTENDED_FLAG`)."""
    return arbitration_id | EXTENDED_FLAG if is_extended else arbitration_id


@dataclass
class ChannelSpec:
    channel: str  # canonical channel name (ax ... gz)
    signal: Any  # cantools Signal (or its edge.decode.dbc_cache.SignalView)
    scale: float  # DBC physical value -> SI
    minimum: float | None
    maximum: float | None


@dataclass
class MessageSpec:
    """What the decoder knows about one frame id."""

    key: int
    frame_id: int
    kind: str  # "sample" | "status" | "gnss_position" | "gnss_motion"
    node: str
    message: Any  # cantools Message (or its edge.decode.dbc_cache.MessageView)
    channels: list[ChannelSpec] = field(default_factory=list)
    counter: str | None = None
    crc: bool = False
    timeout: float = 0.05
    status: str | None = None  # the sample status nibble's signal (plausibility.status_signal), if any
    limits: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)
    layout: Callable[[bytes], dict] | None = None  # compile_layout(message); None: cantools decodes

    def __post_init__(self) -> None:
        self.limits = {s.name: (s.minimum, s.maximum) for s in self.message.signals}
        self.layout = compile_layout(self.message)


def _conversion(sig: Any) -> tuple[Any, Any] | None:
    """(scale, offset) of a signal's raw -> scaled conversion as cantools applies it with
    ``decode_choices=False``, (None, None) for the identity, or None when it is of another kind."""
    conv = sig.conversion
    if isinstance(conv, dbc_cache.ConversionView):  # from the DBC layout cache: no cantools import
        if conv.kind == "named":
            conv = conv._conversion  # choices are not decoded (decode_choices=False)
        if conv.kind == "identity":
            return None, None
        if conv.kind in ("linear", "linear_integer"):
            return conv.scale, conv.offset
        return None
    from cantools.database.conversion import (
        IdentityConversion,
        LinearConversion,
        LinearIntegerConversion,
        NamedSignalConversion,
    )

    if isinstance(conv, NamedSignalConversion):
        conv = conv._conversion  # choices are not decoded (decode_choices=False)
    if type(conv) is IdentityConversion:
        return None, None
    if type(conv) in (LinearConversion, LinearIntegerConversion):
        return conv.scale, conv.offset
    return None


def compile_layout(message: Any) -> Callable[[bytes], dict] | None:
    """A decoder of ``message``'s payload equal to ``message.decode(data, decode_choices=False,
    scaling=True)`` for a payload of the DBC length, compiled from its bit layout: the payload as one
    little-endian integer, each signal a shift and a mask (two's complement when signed), then cantools'
    own arithmetic ``raw * scale + offset`` with the same scale and offset objects (so the same values
    and types). None (use cantools) for anything else: big-endian, float or multiplexed signals, an
    unknown conversion kind."""
    if message.is_multiplexed() or not message.signals:
        return None
    lines = ["def decode(data):", "    v = from_bytes(data, 'little')"]
    consts: dict[str, Any] = {"from_bytes": int.from_bytes}
    items = []
    for i, sig in enumerate(message.signals):
        if sig.byte_order != "little_endian" or sig.is_float or sig.start + sig.length > 8 * message.length:
            return None
        conv = _conversion(sig)
        if conv is None:
            return None
        mask = (1 << sig.length) - 1
        lines.append(f"    r{i} = (v >> {sig.start}) & {mask}")
        if sig.is_signed:
            lines.append(f"    if r{i} >> {sig.length - 1}: r{i} -= {1 << sig.length}")
        scale, offset = conv
        if scale is None:
            items.append(f"{sig.name!r}: r{i}")
        else:
            consts[f"s{i}"], consts[f"o{i}"] = scale, offset
            items.append(f"{sig.name!r}: r{i} * s{i} + o{i}")
    lines.append("    return {" + ", ".join(items) + "}")
    exec("\n".join(lines), consts)  # noqa: S102 - code built from the DBC's integers above
    return consts["decode"]


def _message_index(dbs: list[Any]) -> dict[str, Any]:
    out = {}
    for db in dbs:
        for m in db.messages:
            out[m.name] = m
    return out


def load_databases(cfg: EdgeConfig) -> list[Any]:
    """Load every DBC of ``cfg.dbc.files`` (config folder first, then the repo's dbc/): cantools
    databases, or their views from the DBC layout cache when :mod:`edge.decode.dbc_cache` is
    configured and holds them (then cantools is imported only if something the views do not hold is
    asked for)."""
    dbs = []
    for i, rel in enumerate(cfg.dbc.files):
        path = cfg.resolve(rel)
        if not path.exists() and (DBC_DIR / rel).exists():
            path = DBC_DIR / rel
        try:
            db = dbc_cache.load(path, cfg.dbc.strict)
        except FileNotFoundError:
            raise ConfigError(
                f"DBC file not found: {path}", file=cfg.source_file, key=f"dbc.files[{i}]"
            ) from None
        except Exception as exc:  # cantools raises many parser exception types
            raise ConfigError(
                f"cannot load DBC {path}: {exc}", file=cfg.source_file, key=f"dbc.files[{i}]"
            ) from exc
        if not hasattr(db, "messages"):
            raise ConfigError(f"{path} is not a CAN database", file=cfg.source_file, key=f"dbc.files[{i}]")
        dbs.append(db)
    return dbs


def build_specs(cfg: EdgeConfig, dbs: list[Any]) -> dict[int, MessageSpec]:
    """Map frame key -> :class:`MessageSpec` from the node map; config faults -> ConfigError."""
    by_name = _message_index(dbs)
    specs: dict[int, MessageSpec] = {}
    src = cfg.source_file

    def get_message(name: str, key: str) -> Any:
        if name not in by_name:
            raise ConfigError(f"message {name!r} is not in the DBC files", file=src, key=key)
        return by_name[name]

    def add(spec: MessageSpec, key: str) -> None:
        other = specs.get(spec.key)
        if other is not None and (other.node != spec.node or other.kind != spec.kind):
            raise ConfigError(
                f"frame id 0x{spec.frame_id:X} is claimed by {other.node} and {spec.node}", file=src, key=key
            )
        specs[spec.key] = spec

    for n_i, node in enumerate(cfg.nodes):
        base = f"nodes.{node.name}"
        per_message: dict[str, MessageSpec] = {}
        for ch, ref in node.signals.items():
            key = f"{base}.signals.{ch}"
            msg = get_message(ref.message, f"{key}.message")
            try:
                sig = msg.get_signal_by_name(ref.signal)
            except KeyError:
                raise ConfigError(
                    f"signal {ref.signal!r} is not in message {ref.message!r}", file=src, key=f"{key}.signal"
                ) from None
            spec = per_message.get(msg.name)
            if spec is None:
                spec = MessageSpec(
                    key=frame_key(msg.frame_id, msg.is_extended_frame),
                    frame_id=msg.frame_id,
                    kind="sample",
                    node=node.name,
                    message=msg,
                    timeout=node.timeout,
                )
                per_message[msg.name] = spec
            spec.channels.append(ChannelSpec(ch, sig, float(ref.scale), sig.minimum, sig.maximum))
        if node.status_message:
            msg = get_message(node.status_message, f"{base}.status_message")
            per_message[msg.name] = MessageSpec(
                key=frame_key(msg.frame_id, msg.is_extended_frame),
                frame_id=msg.frame_id,
                kind="status",
                node=node.name,
                message=msg,
                timeout=node.timeout,
            )
        for spec in per_message.values():
            _attach_e2e(spec, node.counter_signal, node.crc_signal, src, base)
            status = cfg.plausibility.status_signal
            if spec.kind == "sample" and status in {s.name for s in spec.message.signals}:
                spec.status = status
            add(spec, base)
        del n_i
    gnss = cfg.dbc.gnss
    if gnss is not None:
        for kind, name, key in (
            ("gnss_position", gnss.position_message, "dbc.gnss.position_message"),
            ("gnss_motion", gnss.motion_message, "dbc.gnss.motion_message"),
        ):
            msg = get_message(name, key)
            spec = MessageSpec(
                key=frame_key(msg.frame_id, msg.is_extended_frame),
                frame_id=msg.frame_id,
                kind=kind,
                node=GNSS_NODE,
                message=msg,
                timeout=1.0,
            )
            names = {s.name for s in msg.signals}
            # The GNSS messages follow the sensor DBC's convention: E2E signals, if any, are named so.
            _attach_e2e(
                spec, "Counter" if "Counter" in names else None, "CRC" if "CRC" in names else None, src, key
            )
            add(spec, key)
    return specs


def _attach_e2e(spec: MessageSpec, counter: str | None, crc: str | None, src: str | None, base: str) -> None:
    msg = spec.message
    names = {s.name for s in msg.signals}
    if counter is not None:
        if counter not in names:
            raise ConfigError(
                f"counter signal {counter!r} is not in message {msg.name!r} (use null for none)",
                file=src,
                key=f"{base}.counter_signal",
            )
        spec.counter = counter
    if crc is not None:
        if crc not in names:
            raise ConfigError(
                f"CRC signal {crc!r} is not in message {msg.name!r} (use null for none)",
                file=src,
                key=f"{base}.crc_signal",
            )
        sig = msg.get_signal_by_name(crc)
        # frame_crc covers id + bytes 0..6 and expects the CRC in byte 7.
        if not (
            sig.start == 56 and sig.length == 8 and sig.byte_order == "little_endian" and msg.length == 8
        ):
            raise ConfigError(
                f"CRC signal {crc!r} of {msg.name!r} must be byte 7 of an 8-byte frame (CRC-8/SAE-J1850)",
                file=src,
                key=f"{base}.crc_signal",
            )
        spec.crc = True


class _IdState:
    __slots__ = ("last_ts", "back_run", "last_counter", "last_counter_ts", "gen")

    def __init__(self) -> None:
        self.gen = 0  # the timeline generation this id's state belongs to
        self.last_ts: float | None = None
        self.back_run = 0
        self.last_counter: int | None = None
        self.last_counter_ts = 0.0


def new_node_stats() -> dict[str, Any]:
    return {r: 0 for r in REASONS}


class FrameDecoder:
    """cantools per-frame reference decoder with every check, counted per node and reason."""

    def __init__(self, cfg: EdgeConfig) -> None:
        self.cfg = cfg
        self.dbs = load_databases(cfg)
        self.specs = build_specs(cfg, self.dbs)
        self.counts: dict[str, dict[str, Any]] = {n.name: new_node_stats() for n in cfg.nodes}
        if any(s.node == GNSS_NODE for s in self.specs.values()):
            self.counts[GNSS_NODE] = new_node_stats()
        self.totals = {"frames": 0, "unknown_id": 0, "error_frame": 0, "remote_frame": 0}
        self.unknown_ids: dict[str, int] = {}
        self.health: dict[str, dict[str, Any]] = {}
        self.last_seen: dict[str, float] = {}
        self.timeouts = {n.name: n.timeout for n in cfg.nodes}
        self.now: float | None = None
        self.latest_fix: GnssFix | None = None
        self._ids: dict[int, _IdState] = {}
        self._position: tuple[float, float, float] | None = None  # ts, lat, lon
        self._log_times: dict[tuple[str, str], float] = {}
        self.timeline = TimelineGuard(cfg, len({s.node for s in self.specs.values()}))
        self.gate = PlausibilityGate(cfg, self.specs, self.count)

    # -- public ---------------------------------------------------------------------------------

    def frame_ids(self) -> list[tuple[int, bool]]:
        """(arbitration id, extended) of every frame the config uses (for kernel filters)."""
        return sorted({(s.frame_id, s.message.is_extended_frame) for s in self.specs.values()})

    def decode(self, msg: Frame) -> DecodedFrame | GnssFix | None:
        """Decode and check one frame; rejected frames are counted and give None."""
        item = self._decode(msg, track_stale=True)
        return self.gate.check_frame(item) if isinstance(item, DecodedFrame) else item

    def stats(self, now: float | None = None) -> dict[str, Any]:
        """Counters per node and reason; ``silent`` nodes have sent nothing for > their timeout.

        Silence is judged against the newest frame time seen, or against ``now`` if given (a live
        service can pass the receive clock, so a bus that went quiet altogether shows as silent).
        """
        ref_now = self.now if now is None else now
        nodes = {}
        for name, c in self.counts.items():
            entry = dict(c)
            if name in self.timeouts:
                seen = self.last_seen.get(name)
                entry["last_seen"] = seen
                entry["silent"] = seen is None or (
                    ref_now is not None and ref_now - seen > self.timeouts[name]
                )
                if name in self.health:
                    entry["health"] = dict(self.health[name])
            nodes[name] = entry
        return {
            **self.totals,
            "unknown_ids": dict(self.unknown_ids),
            "now": self.now,
            "rejected": sum(
                c[r]
                for c in self.counts.values()
                for r in REASONS
                if r not in NOT_REJECTIONS
            )
            + self.totals["unknown_id"]
            + self.totals["error_frame"]
            + self.totals["remote_frame"],
            "nodes": nodes,
        }

    # -- internals ------------------------------------------------------------------------------

    def count(self, node: str, reason: str, n: int = 1, detail: str = "") -> None:
        self.counts[node][reason] += n
        if reason in ("accepted", "lost_frames", "stale"):
            if reason == "stale":
                self._log(
                    node, reason, f"node {node} silent for more than {self.timeouts.get(node)} s {detail}"
                )
            return
        self._log(node, reason, f"frame rejected/flagged: node {node}, reason {reason} {detail}")

    def _log(self, node: str, reason: str, text: str) -> None:
        # Wall clock only rate-limits log lines; it never touches the data.
        key = (node, reason)
        now = time.monotonic()
        last = self._log_times.get(key)
        if last is None or now - last >= LOG_INTERVAL:
            self._log_times[key] = now
            log.warning("%s (total %d)", text, self.counts.get(node, {}).get(reason, 0))

    def count_total(self, reason: str, detail: str = "") -> None:
        self.totals[reason] += 1
        if reason != "frames":
            self._log("-", reason, f"frame rejected: {reason} {detail}".rstrip())

    def _decode(
        self, msg: Frame, *, track_stale: bool, timeline_gen: int | None = None
    ) -> DecodedFrame | GnssFix | None:
        # timeline_gen: the batch path has already run the frame-time guard; this frame's generation
        self.totals["frames"] += 1
        ts = float(msg.timestamp)
        if msg.is_error_frame:
            self.count_total("error_frame")
            return None
        if msg.is_remote_frame:
            self.count_total("remote_frame", f"id 0x{msg.arbitration_id:X}")
            return None
        key = frame_key(msg.arbitration_id, msg.is_extended_id)
        spec = self.specs.get(key)
        if spec is None:
            self.totals["unknown_id"] += 1
            hid = f"0x{msg.arbitration_id:X}"
            if hid in self.unknown_ids or len(self.unknown_ids) < 64:
                self.unknown_ids[hid] = self.unknown_ids.get(hid, 0) + 1
            self._log("-", "unknown_id", f"unknown frame id {hid}")
            return None
        node = spec.node
        data = bytes(msg.data)
        if len(data) != spec.message.length:
            self.count(
                node,
                "dlc",
                detail=f"({spec.message.name}: {len(data)} bytes, DBC says {spec.message.length})",
            )
            return None
        if not math.isfinite(ts):
            self.count(node, "bad_timestamp", detail=f"({spec.message.name}: {ts})")
            return None
        # integrity before time: a frame that fails its CRC says nothing about the timeline
        if spec.crc and data[7] != frame_crc(spec.frame_id, data):
            self.count(node, "crc", detail=f"({spec.message.name})")
            return None
        if timeline_gen is None:
            jump = self.timeline.check(node, ts)
            if jump is not None:
                self.count(node, jump, detail=f"({spec.message.name}: {ts:.6f} vs {self.timeline.now})")
                if jump == "time_jump":
                    return None
            timeline_gen = self.timeline.generation
        st = self._ids.get(key)
        if st is None:
            st = self._ids[key] = _IdState()
        if not self._time_ok(st, ts, node, spec, timeline_gen):
            return None
        try:
            if spec.layout is not None:
                values = spec.layout(data)  # the length was checked above
            else:
                values = spec.message.decode(data, decode_choices=False, scaling=True, allow_truncated=False)
        except Exception as exc:  # cantools DecodeError and friends: a payload it cannot read
            self.count(node, "decode_error", detail=f"({spec.message.name}: {exc})")
            return None
        counter = None
        if spec.counter is not None:
            counter = int(values[spec.counter])
            if not self._counter_ok(st, ts, counter, node, spec):
                return None
        if self.now is None or ts > self.now:
            self.now = ts
        if spec.kind == "sample":
            return self._sample(spec, values, ts, counter, track_stale)
        if spec.kind == "status":
            self.count(node, "accepted")
            self.health[node] = {
                k: (float(v) if isinstance(v, float) else int(v))
                for k, v in values.items()
                if k not in (spec.counter, "CRC")
            } | {"t": ts}
            return None
        return self._gnss(spec, values, ts)

    def _time_ok(self, st: _IdState, ts: float, node: str, spec: MessageSpec, gen: int = 0) -> bool:
        if st.gen != gen:  # a clock step: this id's time and counter restart
            st.gen, st.last_ts, st.back_run, st.last_counter = gen, None, 0, None
        if st.last_ts is not None and ts < st.last_ts:
            st.back_run += 1
            if st.back_run <= REBASE_AFTER:
                self.count(
                    node, "time_backwards", detail=f"({spec.message.name}: {ts:.6f} < {st.last_ts:.6f})"
                )
                return False
            self.count(node, "time_rebase", detail=f"({spec.message.name})")
            st.last_counter = None
        st.back_run = 0
        st.last_ts = ts
        return True

    def _counter_ok(self, st: _IdState, ts: float, counter: int, node: str, spec: MessageSpec) -> bool:
        prev, prev_ts = st.last_counter, st.last_counter_ts
        st.last_counter, st.last_counter_ts = counter, ts
        if prev is None or ts - prev_ts > spec.timeout:
            return True  # first frame, or back after a silence: re-synchronise
        step = counter_step(prev, counter)
        if step < 0:
            self.count(node, "counter_repeat", detail=f"({spec.message.name} counter {counter})")
            return False
        if step > 0:
            self.count(node, "counter_jump", detail=f"({spec.message.name}: {step} lost)")
            self.counts[node]["lost_frames"] += step
        return True

    def _sample(
        self, spec: MessageSpec, values: dict, ts: float, counter: int | None, track_stale: bool
    ) -> DecodedFrame | None:
        node = spec.node
        out: dict[str, float] = {}
        for ch in spec.channels:
            phys = float(values[ch.signal.name])
            if math.isnan(phys):
                self.count(node, "nan", detail=f"({spec.message.name}.{ch.signal.name})")
                continue
            if (ch.minimum is not None and phys < ch.minimum) or (
                ch.maximum is not None and phys > ch.maximum
            ):
                self.count(node, "out_of_range", detail=f"({spec.message.name}.{ch.signal.name} = {phys})")
                continue
            out[ch.channel] = phys * ch.scale
        if not out:
            return None
        self.count(node, "accepted")
        if track_stale:
            self.mark_seen(node, ts)
        status = int(values[spec.status]) if spec.status is not None else None
        return DecodedFrame(
            timestamp=ts, node=node, message=spec.message.name, values=out, counter=counter, status=status
        )

    def mark_seen(self, node: str, ts: float) -> None:
        last = self.last_seen.get(node)
        if last is not None and ts - last > self.timeouts[node]:
            self.count(node, "stale", detail=f"(gap {ts - last:.3f} s)")
        self.last_seen[node] = ts

    def _gnss(self, spec: MessageSpec, values: dict, ts: float) -> GnssFix | None:
        limits = spec.limits

        def num(name: str) -> float | None:
            if name not in values:
                return None
            lo, hi = limits[name]
            v = float(values[name])
            if math.isnan(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
                return math.nan
            return v

        if spec.kind == "gnss_position":
            lat, lon = num("Latitude"), num("Longitude")
            if lat is None or lon is None or math.isnan(lat) or math.isnan(lon):
                self.count(GNSS_NODE, "out_of_range", detail="(GNSS position)")
                return None
            self.count(GNSS_NODE, "accepted")
            self._position = (ts, lat, lon)
            return None
        mode = num("FixMode")
        speed, heading, hdop, sats = num("Speed"), num("Heading"), num("HDOP"), num("Satellites")
        if any(v is not None and math.isnan(v) for v in (mode, speed, heading, hdop, sats)):
            self.count(GNSS_NODE, "out_of_range", detail="(GNSS motion)")
            return None
        self.count(GNSS_NODE, "accepted")
        mode_i = int(mode) if mode is not None else 0
        lat = lon = None
        if self._position is not None and 0.0 <= ts - self._position[0] <= POSITION_MAX_AGE:
            _, lat, lon = self._position
        fix = GnssFix(
            timestamp=ts,
            lat=lat,
            lon=lon,
            mode=mode_i,
            speed=speed if mode_i >= 2 else None,
            heading=heading if mode_i >= 2 else None,
            hdop=hdop,
            satellites=int(sats) if sats is not None else None,
        )
        self.latest_fix = fix
        return fix
