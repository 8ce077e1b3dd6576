"""Control-centre watcher (the wayside receiver): validate, acknowledge, record to SQLite, export.

* Live: a subscriber on the key space (estimates, events, status) and a liveliness subscriber
  (vehicles appearing/disappearing). Zenoh callbacks only size-check and enqueue into a queue
  bounded in messages and bytes; the run loop does the parsing, validation and SQLite work in
  bounded slices, so a flood neither grows memory nor delays SIGTERM.
* Delivery: a queryable on every vehicle's ``<key_prefix>/<delivery_key>/*`` receives the event
  states the vehicles send for acknowledged delivery; each is validated, stored (committed,
  ``synchronous=FULL``) and only then acknowledged (``adhesion-edge/ack``, see
  ``docs/delivery.md``). Duplicates are acknowledged and not stored or shown again.
* History: each time a vehicle connects (a new peer/router appears), a ``get`` on
  ``rail/**/events/**`` asks every vehicle's store-backed queryable (and any zenohd storage) for
  the latest state of every event, so a watcher that was down misses nothing.
* Validation (:class:`PayloadValidator`): size cap before parsing, strict JSON (no NaN/Infinity,
  bounded nesting, integers within +-2**53), the published JSON Schema of its kind
  (``config/schemas/*.schema.json``, compiled with ``fastjsonschema``), the key's fleet/vehicle equal to the
  payload's, the key's last segment equal to the event id / wheelset. Per event: a state is
  accepted only from the vehicle (and fleet) that opened it, with a start time that does not
  change, a seq that increases (equal or lower: a duplicate) by no more than the elapsed event
  time allows (``watch.max_seq_rate``), and no state after a close. Every rejection is counted
  per reason (:attr:`Watcher.rejections`) and logged at most once per ``watch.log_interval`` per
  reason; nothing rejected is stored or shown.
* Dedupe: one row per event id, replaced only by a higher ``seq``; duplicates are counted.
* Retention: estimates older than ``watch.estimates_retention`` s (receipt time) or beyond
  ``watch.estimates_max_rows`` rows are deleted.
* Connection state: the table and a ``WATCH`` line say whether any vehicle or router is connected;
  without one the watcher keeps retrying the ``--connect`` endpoints.
* Exports: CSV (one row per event), GeoJSON (event start/end points and segments, plus the route
  as a LineString per vehicle from the estimates' positions), PNG route map (matplotlib, Agg).

The store's tables (``events``, ``estimates``, ``status``, ``vehicles``) keep their columns; the
``watcher`` table (key, value JSON, changed) holds the watcher's own connection state and counters.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import sqlite3
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import fastjsonschema

from edge.records import AdhesionEvent

log = logging.getLogger(__name__)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS events (
    event_id TEXT PRIMARY KEY, seq INTEGER NOT NULL, state TEXT NOT NULL,
    fleet TEXT, vehicle TEXT, start_time REAL, end_time REAL, doc TEXT NOT NULL,
    first_received REAL NOT NULL, last_received REAL NOT NULL, deliveries INTEGER NOT NULL DEFAULT 1,
    via TEXT
);
CREATE TABLE IF NOT EXISTS estimates (
    key TEXT NOT NULL, vehicle TEXT, wheelset INTEGER, t REAL, mu REAL, class TEXT,
    lat REAL, lon REAL, fix TEXT, received REAL
);
CREATE INDEX IF NOT EXISTS estimates_t ON estimates(vehicle, t);
CREATE INDEX IF NOT EXISTS estimates_received ON estimates(received);
CREATE TABLE IF NOT EXISTS status (vehicle TEXT PRIMARY KEY, received REAL, doc TEXT);
CREATE TABLE IF NOT EXISTS vehicles (key TEXT PRIMARY KEY, alive INTEGER, changed REAL);
CREATE TABLE IF NOT EXISTS watcher (key TEXT PRIMARY KEY, value TEXT, changed REAL);
"""

ACK_SCHEMA = "adhesion-edge/ack"
MAX_DEPTH = 8  # the deepest published payload (status.gps.position) nests 3 levels
MAX_INT = 2**53  # JSON numbers beyond this are not exact in any consumer (and overflow floats/SQLite)

def watcher_zenoh_config(connect: list[str], listen: list[str] | None = None,
                         overrides: dict[str, str] | None = None):
    """Peer mode, explicit endpoints, no scouting: retries the connect endpoints in the background.
    ``overrides`` are further ``insert_json5`` pairs (tests shorten the lease this way)."""
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("connect/endpoints", json.dumps(connect))
    c.insert_json5("listen/endpoints", json.dumps(listen or []))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("scouting/delay", "0")
    for key, value in (overrides or {}).items():
        c.insert_json5(key, value)
    return c


# ---------------------------------------------------------------------- validation


class RejectedError(Exception):
    """A message the watcher does not trust; ``reason`` is the counter it is counted under."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail


def _no_constant(name: str):
    raise ValueError(f"non-finite number {name}")


def _check_tree(doc: Any) -> None:
    """Bounded nesting and numbers every consumer can hold exactly (iterative: no recursion)."""
    stack = [(doc, 1)]
    while stack:
        d, depth = stack.pop()
        if isinstance(d, dict):
            if depth > MAX_DEPTH:
                raise RejectedError("too_deep", f"nesting beyond {MAX_DEPTH}")
            stack.extend((v, depth + 1) for v in d.values())
        elif isinstance(d, list):
            if depth > MAX_DEPTH:
                raise RejectedError("too_deep", f"nesting beyond {MAX_DEPTH}")
            stack.extend((v, depth + 1) for v in d)
        elif isinstance(d, bool):
            continue
        elif isinstance(d, int):
            if abs(d) > MAX_INT:
                raise RejectedError("number_range", "integer beyond +-2**53")
        elif isinstance(d, float) and not math.isfinite(d):
            raise RejectedError("number_range", "non-finite number")


# keywords whose meaning is the same in JSON Schema draft-07 (what fastjsonschema implements) and
# 2020-12 (what the schema files declare); a schema using any other keyword is refused at start
_KEYWORDS = {"$schema", "$id", "$ref", "$defs", "title", "description", "type", "required", "properties",
             "additionalProperties", "enum", "const", "items", "minimum", "maximum", "anyOf"}


def _check_keywords(schema: Any, name: str) -> None:
    stack = [(schema, False)]
    while stack:
        node, is_map = stack.pop()
        if not isinstance(node, dict):
            continue
        if is_map:  # 'properties' / '$defs': the keys are names, the values schemas
            stack.extend((v, False) for v in node.values())
            continue
        extra = set(node) - _KEYWORDS
        if extra:
            from edge.errors import ConfigError

            raise ConfigError(f"schema keyword(s) {sorted(extra)} not supported by the watcher's validator",
                              file=name)
        for k, v in node.items():
            if k in ("properties", "$defs"):
                stack.append((v, True))
            elif k in ("items", "additionalProperties"):
                stack.append((v, False))
            elif k == "anyOf":
                stack.extend((x, False) for x in v)


def _split_template(template: str) -> list[str]:
    return [seg for seg in template.split("/") if seg]


class PayloadValidator:
    """Checks one (key, payload) against the published schemas and the key layout.

    ``zenoh`` is a :class:`~edge.config.ZenohConfig` (key layout), ``max_message`` the size cap in
    bytes. :meth:`check` returns ``(kind, doc)`` with kind ``event``/``estimate``/``status`` or
    raises :class:`RejectedError`.
    """

    KINDS = {"adhesion-edge/event": "event", "adhesion-edge/estimate": "estimate",
             "adhesion-edge/status": "status"}

    def __init__(self, zenoh, max_message: int, schema_dir: str | Path | None = None) -> None:
        import fastjsonschema

        from edge.paths import SCHEMA_DIR

        d = Path(schema_dir) if schema_dir is not None else SCHEMA_DIR
        self.validators = {}
        for kind in ("event", "estimate", "status"):
            schema = json.loads((d / f"{kind}.schema.json").read_text(encoding="utf-8"))
            _check_keywords(schema, f"{kind}.schema.json")
            # compiled once to plain Python (tens of us per message, against hundreds with a
            # schema-walking validator); use_default=False: validation never changes the payload
            self.validators[kind] = fastjsonschema.compile(schema, use_default=False)
        self.max_message = max_message
        self.prefix = _split_template(zenoh.key_prefix)
        self.events_key = _split_template(zenoh.events_key)
        self.status_key = _split_template(zenoh.status_key)
        self.estimates_key = _split_template(zenoh.estimates_key)
        self.delivery_key = _split_template(zenoh.delivery_key)

    def selector(self, suffix: str) -> str:
        """The key expression over every fleet/vehicle of the prefix template, plus ``suffix``."""
        segs = ["*" if "{" in seg else seg for seg in self.prefix]
        return "/".join([*segs, suffix])

    def _split_key(self, key: str) -> tuple[dict[str, str], list[str]]:
        segs = key.split("/")
        if len(segs) < len(self.prefix):
            raise RejectedError("key_mismatch", "key shorter than the prefix")
        ids: dict[str, str] = {}
        for tmpl, seg in zip(self.prefix, segs, strict=False):
            if tmpl in ("{fleet}", "{vehicle}"):
                ids[tmpl[1:-1]] = seg
            elif tmpl != seg:
                raise RejectedError("key_mismatch", "key outside the prefix")
        return ids, segs[len(self.prefix):]

    def parse(self, payload: bytes) -> dict:
        if len(payload) > self.max_message:
            raise RejectedError("oversized", f"{len(payload)} bytes > {self.max_message}")
        try:
            doc = json.loads(payload, parse_constant=_no_constant)
        except RecursionError:
            raise RejectedError("too_deep", "nesting beyond the JSON parser's limit") from None
        except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, int digit limit, NaN
            raise RejectedError("not_json", str(exc)[:80]) from None
        if not isinstance(doc, dict):
            raise RejectedError("not_object", type(doc).__name__)
        _check_tree(doc)
        return doc

    def check(self, key: str, payload: bytes, *, delivery: bool = False) -> tuple[str, dict]:
        doc = self.parse(payload)
        kind = self.KINDS.get(doc.get("schema")) if isinstance(doc.get("schema"), str) else None
        if kind is None:
            raise RejectedError("unknown_schema", str(doc.get("schema"))[:40])
        try:
            self.validators[kind](doc)
        except fastjsonschema.JsonSchemaException as err:
            raise RejectedError("schema", f"{kind}: {str(err.message)[:120]}") from None
        ids, rest = self._split_key(key)
        for name in ("fleet", "vehicle"):
            if name in ids and ids[name] != doc[name]:
                raise RejectedError("key_mismatch", f"payload {name} {doc[name]!r} under key {ids[name]!r}")
        if kind == "event":
            base = self.delivery_key if delivery else self.events_key
            if rest[:-1] != base or not rest or rest[-1] != doc["event_id"]:
                raise RejectedError("key_mismatch", "event id is not the key's last segment")
            if not doc["event_id"].startswith(f"{doc['vehicle']}-"):
                raise RejectedError("foreign_event", "event id of another vehicle")
        elif delivery:
            raise RejectedError("key_mismatch", f"{kind} sent for delivery")
        elif kind == "estimate":
            want = [seg.replace("{wheelset}", str(doc["wheelset"])) for seg in self.estimates_key]
            if rest != want:
                raise RejectedError("key_mismatch", "wheelset is not the key's")
        elif kind == "status" and rest != self.status_key:
            raise RejectedError("key_mismatch", "status under another key")
        return kind, doc


class RateLimitedLog:
    """One warning per reason per ``interval`` seconds, with the count suppressed in between."""

    def __init__(self, interval: float) -> None:
        self.interval = interval
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warn(self, reason: str, msg: str) -> None:
        now = time.monotonic()
        if now - self._last.get(reason, -1e18) >= self.interval:
            n = self._suppressed.pop(reason, 0)
            self._last[reason] = now
            log.warning("rejected (%s) %s%s", reason, msg, f" [+{n} more since]" if n else "")
        else:
            self._suppressed[reason] = self._suppressed.get(reason, 0) + 1


# ---------------------------------------------------------------------- the store


class WatchDB:
    """The watcher's own SQLite file (WAL, ``synchronous=FULL``: an acknowledged state is on disk)."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        self.db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=5.0)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=FULL")
        self.db.executescript(_SCHEMA)

    def put_event(self, doc: Mapping | AdhesionEvent, via: str) -> str:
        """Returns 'new', 'updated' (higher seq) or 'duplicate'."""
        if isinstance(doc, AdhesionEvent):
            doc = doc.as_dict()
        now = time.time()
        row = self.db.execute("SELECT seq FROM events WHERE event_id=?", (doc["event_id"],)).fetchone()
        if row is not None and row[0] >= doc["seq"]:
            self.db.execute("UPDATE events SET deliveries=deliveries+1 WHERE event_id=?", (doc["event_id"],))
            return "duplicate"
        if row is None:
            self.db.execute(
                "INSERT INTO events(event_id, seq, state, fleet, vehicle, start_time, end_time, doc, "
                "first_received, last_received, via) VALUES(?,?,?,?,?,?,?,?,?,?,?)",
                (doc["event_id"], doc["seq"], doc["state"], doc.get("fleet"), doc.get("vehicle"),
                 doc.get("start_time"), doc.get("end_time"), json.dumps(doc), now, now, via),
            )
            return "new"
        self.db.execute(
            "UPDATE events SET seq=?, state=?, end_time=?, doc=?, last_received=?, deliveries=deliveries+1, "
            "via=? WHERE event_id=?",
            (doc["seq"], doc["state"], doc.get("end_time"), json.dumps(doc), now, via, doc["event_id"]),
        )
        return "updated"

    def event(self, event_id: str) -> dict | None:
        """The stored latest state of one event (None if unknown)."""
        row = self.db.execute("SELECT doc FROM events WHERE event_id=?", (event_id,)).fetchone()
        return json.loads(row[0]) if row else None

    def put_estimate(self, key: str, doc: dict) -> None:
        pos = doc.get("position") or {}
        self.db.execute(
            "INSERT INTO estimates VALUES(?,?,?,?,?,?,?,?,?,?)",
            (key, doc.get("vehicle"), doc.get("wheelset"), doc.get("t"), doc.get("mu"),
             doc.get("adhesion_class"), pos.get("lat"), pos.get("lon"), pos.get("fix"), time.time()),
        )

    def prune_estimates(self, retention: float, max_rows: int, now: float | None = None) -> int:
        """Delete estimates received more than ``retention`` s ago, then the oldest beyond ``max_rows``."""
        now = time.time() if now is None else now
        n = self.db.execute("DELETE FROM estimates WHERE received < ?", (now - retention,)).rowcount
        total = self.db.execute("SELECT COUNT(*) FROM estimates").fetchone()[0]
        if total > max_rows:
            n += self.db.execute(
                "DELETE FROM estimates WHERE rowid IN "
                "(SELECT rowid FROM estimates ORDER BY received LIMIT ?)",
                (total - max_rows,),
            ).rowcount
        return n

    def put_status(self, doc: dict) -> None:
        self.db.execute("INSERT OR REPLACE INTO status VALUES(?,?,?)",
                        (doc.get("vehicle"), time.time(), json.dumps(doc)))

    def put_vehicle(self, key: str, alive: bool) -> None:
        self.db.execute("INSERT OR REPLACE INTO vehicles VALUES(?,?,?)", (key, int(alive), time.time()))

    def put_watcher_state(self, key: str, value: Any) -> None:
        self.db.execute("INSERT OR REPLACE INTO watcher VALUES(?,?,?)", (key, json.dumps(value), time.time()))

    def watcher_state(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self.db.execute("SELECT key, value FROM watcher")}

    def events(self) -> list[dict]:
        rows = self.db.execute("SELECT doc, deliveries FROM events ORDER BY start_time").fetchall()
        return [dict(json.loads(d), _deliveries=n) for d, n in rows]

    def route(self) -> dict[str, list[tuple[float, float, float | None]]]:
        out: dict[str, list] = {}
        for veh, lat, lon, mu in self.db.execute(
            "SELECT vehicle, lat, lon, mu FROM estimates WHERE lat IS NOT NULL ORDER BY vehicle, t"
        ):
            out.setdefault(veh, []).append((lat, lon, mu))
        return out

    def close(self) -> None:
        self.db.close()


# ---------------------------------------------------------------------- the watcher


class Watcher:
    """Subscribe, acknowledge, fetch history, record. ``run(duration)`` or ``start()``/``stop()``.

    ``cfg`` is an :class:`~edge.config.EdgeConfig` (``watch`` and the ``zenoh`` key layout; the
    shipped default when None). ``zenoh_overrides`` are ``insert_json5`` pairs for the session.
    """

    def __init__(self, connect: list[str], db_path: str | Path, *, key: str = "rail/**",
                 out=None, refresh: float = 2.0, listen: list[str] | None = None, cfg=None,
                 zenoh_overrides: dict[str, str] | None = None) -> None:
        if cfg is None:
            from edge.config import load_config

            cfg = load_config()
        self.settings = cfg.watch
        self.connect = connect
        self.listen = listen
        self.zenoh_overrides = zenoh_overrides
        self.key = key
        self.db = WatchDB(db_path)
        self.out = out if out is not None else sys.stdout
        self.refresh = refresh
        self.validator = PayloadValidator(cfg.zenoh, self.settings.max_message)
        self._q: queue.Queue = queue.Queue(maxsize=self.settings.queue_max)
        self._q_bytes = 0
        self._q_lock = threading.Lock()
        self.session = None
        self._ents: list = []
        self._adv = None
        self._status_ke = None
        self._peers: set[str] = set()
        self.counters = {"samples": 0, "events_new": 0, "events_updated": 0, "duplicates": 0,
                         "history_replies": 0, "history_queries": 0, "bad_payloads": 0, "dropped": 0,
                         "deliveries": 0, "acks": 0, "estimates_pruned": 0}
        self.rejections: dict[str, int] = {}
        self._rlog = RateLimitedLog(self.settings.log_interval)
        self.wheelsets: dict[tuple[str, int], dict] = {}
        self.vehicles: dict[str, dict] = {}
        self.connected: bool | None = None  # None until the first check
        self._since = time.monotonic()  # when the connection state last changed
        self._t_prune = 0.0
        self._t_state = 0.0
        # tap(key, payload): every message's bytes once past the size cap, on the Zenoh thread (live,
        # history and delivered states); ``watch --http`` sets it to the control centre's
        # ``FleetIngest.submit``, so the page gets the same stream the watcher records
        self.tap = None

    # ------------------------------------------------------------------ zenoh side
    def open(self) -> None:
        import zenoh

        self.session = zenoh.open(watcher_zenoh_config(self.connect, self.listen, self.zenoh_overrides))
        self._ents.append(self.session.declare_subscriber(self.key, self._on_sample))
        self._ents.append(
            self.session.liveliness().declare_subscriber(self.key, self._on_alive, history=True)
        )
        self._ents.append(self.session.declare_queryable(self.delivery_selector, self._on_delivery))
        # the vehicles' status publishers are advanced publishers with a 1-sample cache: an advanced
        # subscriber with history gets each vehicle's latest status as soon as it is discovered
        import zenoh.ext as ze

        status_key = self.key.rstrip("*").rstrip("/") + "/**/status" if self.key.endswith("**") else self.key
        self._status_ke = zenoh.KeyExpr(status_key)
        self._adv = ze.declare_advanced_subscriber(
            self.session, status_key, self._on_status,
            history=ze.HistoryConfig(detect_late_publishers=True, max_samples=1),
            subscriber_detection=True,
        )
        self.db.prune_estimates(self.settings.estimates_retention, self.settings.estimates_max_rows)

    @property
    def delivery_selector(self) -> str:
        return self.validator.selector("/".join([*self.validator.delivery_key, "*"]))

    def _reject(self, reason: str, key: str, detail: str = "") -> None:
        with self._q_lock:
            self.rejections[reason] = self.rejections.get(reason, 0) + 1
            self.counters["bad_payloads"] += 1
        self._rlog.warn(reason, f"{key[:120]}: {detail[:160]}" if detail else key[:120])

    def _enqueue(self, item, nbytes: int = 0) -> bool:
        with self._q_lock:
            if self._q_bytes + nbytes > self.settings.queue_bytes:
                self.counters["dropped"] += 1
                return False
            try:
                self._q.put_nowait((item, nbytes))
            except queue.Full:
                self.counters["dropped"] += 1
                return False
            self._q_bytes += nbytes
        return True

    def _payload(self, via: str, key: str, zbytes) -> bytes | None:
        """The payload's bytes if within the size cap (checked before copying it out)."""
        if zbytes is None:
            self._reject("not_json", key, f"{via}: no payload")
            return None
        n = len(zbytes)
        if n > self.settings.max_message:
            self._reject("oversized", key, f"{via}: {n} bytes > {self.settings.max_message}")
            return None
        return zbytes.to_bytes()

    def _on_sample(self, sample) -> None:
        # the advanced subscriber takes the status keys (with history): count each message once
        if self._status_ke is not None and self._status_ke.includes(sample.key_expr):
            return
        self._on_status(sample)

    def _on_status(self, sample) -> None:
        # Zenoh callback thread: size check, copy out and enqueue only
        key = str(sample.key_expr)
        data = self._payload("live", key, sample.payload)
        if data is not None and self.tap is not None:
            self.tap(key, data)
        if data is not None and not self._enqueue(("live", key, data), len(data)):
            self._rlog.warn("queue_full", "live messages dropped: the watcher's queue is full")

    def _on_alive(self, sample) -> None:
        import zenoh

        self._enqueue(("alive", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def _on_delivery(self, query) -> None:
        # an event state sent for acknowledged delivery: the run loop stores it, then replies
        key = str(query.key_expr)
        if "*" in key or "$" in key:
            return  # a wildcard query (e.g. someone's history get) is not a delivery: no reply
        data = self._payload("delivery", key, query.payload)
        if data is None:
            return  # no reply: the vehicle's query times out (nothing acknowledged)
        if self.tap is not None:
            self.tap(key, data)
        if not self._enqueue(("delivery", key, data, query), len(data)):
            self._rlog.warn("queue_full", "delivery dropped (the vehicle sends it again)")

    def _on_history_reply(self, reply) -> None:
        if reply.ok is None:
            return
        key = str(reply.ok.key_expr)
        data = self._payload("history", key, reply.ok.payload)
        if data is not None and self.tap is not None:
            self.tap(key, data)
        if data is not None:
            with self._q_lock:
                self.counters["history_replies"] += 1
            self._enqueue(("history", key, data), len(data))

    def request_history(self, timeout: float = 3.0) -> None:
        """Ask every store/queryable for the events of the key space, without waiting: the replies
        are queued and go through validation and dedupe like live messages."""
        import zenoh

        self.counters["history_queries"] += 1
        selector = self.key.rstrip("*").rstrip("/") + "/**/events/**" if self.key.endswith("**") else self.key
        try:
            self.session.get(selector, zenoh.handlers.Callback(self._on_history_reply), timeout=timeout)
        except Exception as exc:
            log.warning("history query failed: %s", exc)

    def fetch_history(self, timeout: float = 3.0) -> int:
        """Ask for the history and process the replies now (blocking); returns how many came."""
        self.counters["history_queries"] += 1
        n = 0
        selector = self.key.rstrip("*").rstrip("/") + "/**/events/**" if self.key.endswith("**") else self.key
        for reply in self.session.get(selector, timeout=timeout):
            if reply.ok is not None:
                data = self._payload("history", str(reply.ok.key_expr), reply.ok.payload)
                if data is not None:
                    if self.tap is not None:
                        self.tap(str(reply.ok.key_expr), data)
                    self._handle("history", str(reply.ok.key_expr), data)
                n += 1
        self.counters["history_replies"] += n
        return n

    def _check_peers(self) -> None:
        info = self.session.info
        now = {str(z) for z in list(info.peers_zid()) + list(info.routers_zid())}
        if now - self._peers:
            self.request_history()  # a (re)connected vehicle or router: pull what we missed
        self._peers = now
        self._set_connected(bool(now))

    def _set_connected(self, up: bool) -> None:
        if up == self.connected:
            return
        self.connected = up
        self._since = time.monotonic()
        where = ", ".join(self.connect) or "(listening only)"
        line = (f"WATCH connected ({len(self._peers)} peer(s)/router(s) via {where})" if up
                else f"WATCH not connected: nothing reachable at {where}; retrying")
        print(line, file=self.out, flush=True)
        self.db.put_watcher_state("connection", {"connected": up, "endpoints": self.connect,
                                                 "since": time.time()})

    def connection_line(self) -> str:
        where = ", ".join(self.connect) or "(listening only)"
        age = time.monotonic() - self._since
        if self.connected:
            return f"-- connected: {len(self._peers)} peer(s)/router(s) via {where} --"
        return f"-- NOT CONNECTED to {where}: retrying ({age:.0f} s) --"

    # ------------------------------------------------------------------ processing
    def _handle(self, via: str, key: str, payload: bytes, query=None) -> str | None:
        """Validate and record one message; returns the event result (new/updated/duplicate),
        'ok' for other kinds, or None when rejected."""
        self.counters["samples"] += 1
        try:
            kind, doc = self.validator.check(key, payload, delivery=via == "delivery")
            if kind == "event":
                return self._accept_event(AdhesionEvent.from_dict(doc), via)
        except RejectedError as exc:
            self._reject(exc.reason, key, exc.detail)
            return None
        except (KeyError, TypeError, ValueError, OverflowError) as exc:  # the schema should have caught it
            self._reject("invalid", key, f"{type(exc).__name__}: {exc}")
            return None
        if kind == "estimate":
            self.db.put_estimate(key, doc)
            self.wheelsets[(doc["vehicle"], doc["wheelset"])] = doc
        else:
            self.db.put_status(doc)
            self.vehicles.setdefault(doc["vehicle"], {})["status"] = doc
        return "ok"

    def _accept_event(self, ev: AdhesionEvent, via: str) -> str:
        old = self.db.event(ev.event_id)
        if old is not None:
            if (old.get("vehicle"), old.get("fleet")) != (ev.vehicle, ev.fleet):
                raise RejectedError("foreign_event", f"{ev.event_id} was opened by {old.get('vehicle')!r}")
            if ev.seq > old["seq"]:
                if old.get("state") == "closed":
                    raise RejectedError("after_close", f"{ev.event_id} seq {ev.seq} after its close")
                if ev.start_time != old.get("start_time"):
                    raise RejectedError("immutable_changed", f"{ev.event_id} start time changed")
                old_last = float(old.get("last_time", old.get("start_time", ev.last_time)))
                if ev.last_time < old_last:
                    raise RejectedError("time_backwards", f"{ev.event_id} last time went back")
                allowed = 1 + self.settings.max_seq_rate * (ev.last_time - old_last)
                if ev.seq - old["seq"] > allowed:
                    raise RejectedError("seq_jump", f"{ev.event_id} seq {old['seq']} -> {ev.seq} in "
                                               f"{ev.last_time - old_last:.1f} s")
        res = self.db.put_event(ev, via)
        if res == "duplicate":
            self.counters["duplicates"] += 1
        else:
            self.counters["events_new" if res == "new" else "events_updated"] += 1
            self._print_event(ev.as_dict(), via)
        return res

    def _deliver(self, key: str, payload: bytes, query) -> None:
        """An event state sent for acknowledged delivery: store, then acknowledge (or refuse)."""
        self.counters["deliveries"] += 1
        res = self._handle("delivery", key, payload)
        try:
            if res in ("new", "updated", "duplicate"):
                doc = json.loads(payload)
                query.reply(key, json.dumps({"schema": ACK_SCHEMA, "schema_version": 1,
                                             "event_id": doc["event_id"], "seq": doc["seq"], "result": res}))
                self.counters["acks"] += 1
            else:
                query.reply_err("rejected by the receiver's validation")
        except Exception as exc:  # the query may have timed out meanwhile
            log.debug("delivery reply: %s", exc)

    def _print_event(self, doc: dict, via: str) -> None:
        pos = doc.get("start_position") or {}
        end = doc.get("end_position") or {}
        mu = doc.get("worst_mu")
        line = (f"EVENT {doc['state']:<7} {doc['event_id']} class={doc.get('adhesion_class')} "
                f"worst_mu={'-' if mu is None else f'{mu:.3f}'} wheelsets={doc.get('wheelsets')} "
                f"start=({_c(pos.get('lat'))}, {_c(pos.get('lon'))}) fix={pos.get('fix')}")
        if doc["state"] == "closed":
            line += (f" end=({_c(end.get('lat'))}, {_c(end.get('lon'))}) "
                     f"length={doc.get('distance', 0):.0f} m")
        if via == "history":
            line += "  [history]"
        print(line, file=self.out, flush=True)

    def drain(self, timeout: float = 0.1, budget: float = 0.1, stop: threading.Event | None = None) -> int:
        """Process queued messages: wait up to ``timeout`` for the first, then work at most ``budget``
        seconds (so a flood cannot keep the loop from its stop flag)."""
        n = 0
        deadline = time.monotonic() + timeout
        t_end = None
        while stop is None or not stop.is_set():
            try:
                if n == 0:
                    item, nbytes = self._q.get(timeout=max(0.0, deadline - time.monotonic()))
                else:
                    item, nbytes = self._q.get_nowait()
            except queue.Empty:
                return n
            with self._q_lock:
                self._q_bytes -= nbytes
            if t_end is None:
                t_end = time.monotonic() + budget
            n += 1
            self._process(item)
            if time.monotonic() >= t_end:
                break
        return n

    def _process(self, item) -> None:
        if item[0] == "alive":
            self.db.put_vehicle(item[1], item[2])
            # rail/<fleet>/<vehicle>/alive -> the vehicle id the payloads carry
            parts = item[1].split("/")
            veh = parts[2] if len(parts) >= 4 else item[1]
            self.vehicles.setdefault(veh, {})["alive"] = item[2]
            print(f"VEHICLE {veh} {'online' if item[2] else 'offline'} ({item[1]})", file=self.out,
                  flush=True)
            if item[2] and self.session is not None:
                # a vehicle (re)appeared, possibly behind a router: ask for what we missed
                self.request_history()
        elif item[0] == "delivery":
            self._deliver(item[1], item[2], item[3])
        else:
            self._handle(*item)

    def table(self) -> str:
        lines = [self.connection_line(), "-- vehicles --"]
        for veh, d in sorted(self.vehicles.items(), key=lambda kv: str(kv[0])):
            st = d.get("status") or {}
            pos = (st.get("gps") or {}).get("position") or {}
            store = st.get("store") or {}
            extra = ("" if store.get("writable", True)
                     else f" STORE NOT WRITABLE ({store.get('pending')} held)")
            lines.append(f"  {veh}: alive={d.get('alive', '?')} frames={st.get('frames', '-')} "
                         f"gps={pos.get('fix', '-')} ({_c(pos.get('lat'))}, {_c(pos.get('lon'))}){extra}")
        lines.append("-- wheelsets --")
        for (veh, ws), e in sorted(self.wheelsets.items(), key=lambda kv: (str(kv[0][0]), kv[0][1] or 0)):
            mu = e.get("mu")
            lines.append(f"  {veh} ws{ws}: class={e.get('adhesion_class')} "
                         f"mu={'-' if mu is None else f'{mu:.3f}'} speed={e.get('speed') or 0:.1f} m/s")
        opened = [e for e in self.db.events() if e["state"] != "closed"]
        lines.append(f"-- open events ({len(opened)}) --")
        for e in opened:
            lines.append(f"  {e['event_id']} class={e.get('adhesion_class')} since {e.get('start_time'):.1f}")
        if self.rejections or self.counters["dropped"]:
            rej = " ".join(f"{k}={v}" for k, v in sorted(self.rejections.items()))
            lines.append(f"-- rejected: {rej or '-'}; dropped (queue full): {self.counters['dropped']} --")
        return "\n".join(lines)

    def housekeeping(self) -> None:
        now = time.monotonic()
        if now - self._t_prune >= 60.0:
            self._t_prune = now
            n = self.db.prune_estimates(self.settings.estimates_retention, self.settings.estimates_max_rows)
            self.counters["estimates_pruned"] += n
        if now - self._t_state >= 5.0:  # for readers of the database (the web control centre)
            self._t_state = now
            self.db.put_watcher_state("counters", {**self.counters, "rejections": self.rejections})

    def run(self, duration: float | None = None, stop: threading.Event | None = None) -> None:
        if self.session is None:
            self.open()
        stop = stop or threading.Event()
        t_end = None if duration is None else time.monotonic() + duration
        t_table = t_peers = 0.0
        tty = hasattr(self.out, "isatty") and self.out.isatty()
        while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
            self.drain(0.1, stop=stop)
            now = time.monotonic()
            if now - t_peers >= 0.25:
                t_peers = now
                self._check_peers()
                self.housekeeping()
            if self.refresh > 0 and now - t_table >= self.refresh:
                t_table = now
                print(("\x1b[2J\x1b[H" if tty else "") + self.table(), file=self.out, flush=True)
        if not stop.is_set():
            self.drain(0.2, budget=0.5)
        self.db.put_watcher_state("counters", {**self.counters, "rejections": self.rejections})

    def undeclare(self) -> None:
        """Advanced subscriber first (a live one can hang session.close()), then the rest."""
        if getattr(self, "_adv", None) is not None:
            try:
                self._adv.undeclare()
            except Exception as exc:
                log.debug("undeclare: %s", exc)
            self._adv = None
        for ent in self._ents:
            try:
                ent.undeclare()
            except Exception as exc:
                log.debug("undeclare: %s", exc)
        self._ents.clear()
        # queued messages are not processed after a stop; drop them (and their queries) now
        while True:
            try:
                self._q.get_nowait()
            except queue.Empty:
                break
        with self._q_lock:
            self._q_bytes = 0

    def close(self) -> None:
        self.undeclare()
        if self.session is not None:
            self.session.close()
            self.session = None
        self.db.close()


def _c(x) -> str:
    return "-" if x is None else f"{x:.5f}"


# ---------------------------------------------------------------------- exports
# CSV, GeoJSON and the PNG map live in edge.wayside.export (units in the CSV header, no repeated route
# points, a map in km with equal axes and a scale bar); re-exported here for existing callers.
from edge.wayside.export import export_csv, export_geojson, export_map  # noqa: E402, F401
