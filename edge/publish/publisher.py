"""Zenoh 1.x publishing: estimates, events, status, liveliness, and the event history queryable.

Key space (``cfg.zenoh``; ``P = key_prefix`` = ``rail/<fleet>/<vehicle>`` by default):

* ``P/adhesion/<wheelset>`` — estimates, at most ``publish_rate`` per second per wheelset;
  ``CongestionControl.DROP`` (a newer one follows soon); not express unless
  ``zenoh.estimates_express`` (the puts of one tick then share a batch).
* ``P/events/low-adhesion/<event_id>`` — every event state (opened, updated, closed); one key per
  event, so a zenohd storage keeps every event (storages hold the latest value per key).
  ``CongestionControl.BLOCK``, ``Priority.INTERACTIVE_HIGH``.
* ``P/events/**`` queryable — answers from the local SQLite store: the latest state of the newest
  ``zenoh.history`` events in retention (selector parameters ``since=<epoch s>``, ``limit=<n>``).
  Late joiners and restarted watchers use it; it works across service restarts, unlike an
  in-memory cache.
* ``P/<delivery_key>/<event_id>`` — acknowledged delivery: every event state not yet acknowledged
  is sent as the payload of a ``get`` on this key; a receiver (the wayside storage / control
  centre, :class:`edge.wayside.watch.Watcher`) stores it and replies with an ack naming the event id and
  seq, and only then does the state leave the store's "to send" set. Unacknowledged states are
  sent again every ``zenoh.ack_retry`` seconds while a link is up, and at once when a link comes
  (back) up; the receiver deduplicates by (event id, seq). See ``docs/delivery.md``.
* ``P/status`` — health; a ``zenoh.ext`` advanced publisher with a one-sample cache, so a watcher
  that joins late gets the latest status at once (``HistoryConfig(detect_late_publishers=True)``).
* ``P/alive`` — liveliness token of the vehicle.

Payloads are JSON (``Encoding.APPLICATION_JSON``) with ``schema`` and ``schema_version`` fields, each
described by a JSON Schema in ``config/schemas/``. If the session cannot be opened (client mode and
an unreachable router), the service keeps running: :meth:`ZenohPublisher.tick` retries with back-off,
and the store re-offers every event that did not reach anyone: a never-put wildcard publisher on
``P/events/low-adhesion/*`` tells, by its matching status, whether a subscriber or a storage (local
or behind a router) takes event keys right now.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from pathlib import Path
from typing import Any

from edge.errors import ConfigError
from edge.publish.store import as_doc
from edge.records import AdhesionClass, AdhesionEstimate

log = logging.getLogger(__name__)

ESTIMATE_SCHEMA = "adhesion-edge/estimate"
STATUS_SCHEMA = "adhesion-edge/status"
ACK_SCHEMA = "adhesion-edge/ack"
SCHEMA_VERSION = 1


def jsonable(obj: Any) -> Any:
    """Plain JSON types: non-finite floats -> None, numpy scalars -> Python, tuples/sets -> lists."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (bool, int, str)) or obj is None:
        return obj
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "item"):  # numpy scalar
        return jsonable(obj.item())
    if hasattr(obj, "value"):  # enums
        return jsonable(obj.value)
    return str(obj)


def dumps(doc: dict) -> str:
    return json.dumps(jsonable(doc), allow_nan=False, separators=(",", ":"))


def load_zenoh_config(path: str | Path | None, overrides: dict[str, str] | None = None):
    """Load a Zenoh JSON5 session config; a missing or malformed file is a ConfigError naming it."""
    import zenoh

    try:
        conf = zenoh.Config.from_file(str(path)) if path is not None else zenoh.Config()
    except Exception as exc:  # zenoh raises ZError with the parser's message
        if path is not None and not Path(path).exists():
            raise ConfigError("Zenoh config file not found", file=str(path), key="zenoh.config_file") \
                from None
        first = str(exc).strip().splitlines()
        detail = " ".join(line.strip() for line in first[:6])
        raise ConfigError(f"malformed Zenoh config: {detail}", file=str(path),
                          key="zenoh.config_file") from None
    for key, value in (overrides or {}).items():
        try:
            conf.insert_json5(key, value)
        except Exception as exc:
            raise ConfigError(f"bad Zenoh setting {value!r}: {exc}", file=str(path), key=key) from None
    return conf


_ESCAPE = json.encoder.encode_basestring_ascii  # the function json.dumps uses for str (ensure_ascii)
_FLAG_NAMES: dict[int, str] = {}  # quality bits -> the JSON of their names (a handful of values occur)
_POSITION_KEYS = ("fix", "lat", "lon", "fix_age", "distance_since_fix")


def _num(x: Any) -> str | None:
    """``x`` as :func:`dumps` writes it (a float's repr, null for NaN/inf or None, an int's digits);
    None when ``x`` is of a type only the generic path handles."""
    if isinstance(x, float):  # (numpy float64 too: json.dumps writes float.__repr__ of it)
        return float.__repr__(x) if x - x == 0.0 else "null"
    if type(x) is int:
        return int.__repr__(x)
    if x is None:
        return "null"
    return None


def estimate_json(est: AdhesionEstimate, *, fleet: str, vehicle: str, position: dict | None,
                  tail: str | None = None) -> str:
    """``dumps(estimate_payload(...))``, the same string, built directly: on the live path an estimate
    is encoded per wheelset per tick between the estimator and the put, and the generic encoder
    (``as_dict`` + ``jsonable`` + ``json.dumps``) costs ~100 us of it. Any field of a type other than
    float, int, str or None takes the generic path. ``tail``: the constant
    ``,"schema":...,"vehicle":...`` part, precomputed by the caller (:func:`estimate_tail`)."""
    nums = []
    for x in (est.t, est.wheelset, est.lateral_force, est.yaw_moment, est.lateral_force_rms,
              est.yaw_moment_rms, est.measure, est.mu):
        j = _num(x)
        if j is None:
            return dumps(estimate_payload(est, fleet=fleet, vehicle=vehicle, position=position))
        nums.append(j)
    conf, speed, cls = _num(est.confidence), _num(est.speed), est.adhesion_class
    q = est.quality
    if conf is None or speed is None or type(q) is not int or not isinstance(cls, AdhesionClass):
        return dumps(estimate_payload(est, fleet=fleet, vehicle=vehicle, position=position))
    flags = _FLAG_NAMES.get(q)
    if flags is None:
        flags = _FLAG_NAMES[q] = json.dumps(est.as_dict()["quality_flags"], separators=(",", ":"))
    if position is None:
        pos = ""
    else:
        parts = []
        for k in _POSITION_KEYS:
            v = position.get(k)
            j = _ESCAPE(v) if type(v) is str else _num(v)
            if j is None:
                return dumps(estimate_payload(est, fleet=fleet, vehicle=vehicle, position=position))
            parts.append(f'"{k}":{j}')
        pos = ',"position":{' + ",".join(parts) + "}"
    if tail is None:
        tail = estimate_tail(fleet, vehicle)
    return (
        f'{{"t":{nums[0]},"wheelset":{nums[1]},"lateral_force":{nums[2]},"yaw_moment":{nums[3]},'
        f'"lateral_force_rms":{nums[4]},"yaw_moment_rms":{nums[5]},"measure":{nums[6]},"mu":{nums[7]},'
        f'"adhesion_class":{_ESCAPE(cls.value)},"confidence":{conf},"quality":{int.__repr__(q)},'
        f'"quality_flags":{flags},"speed":{speed}{tail}{pos}}}'
    )


def estimate_tail(fleet: str, vehicle: str) -> str:
    """The constant fields of every estimate payload, as :func:`estimate_json` appends them."""
    return (f',"schema":{dumps(ESTIMATE_SCHEMA)},"schema_version":{dumps(SCHEMA_VERSION)},'
            f'"fleet":{dumps(fleet)},"vehicle":{dumps(vehicle)}')


def estimate_payload(est: AdhesionEstimate, *, fleet: str, vehicle: str, position: dict | None) -> dict:
    d = est.as_dict()
    d.update(schema=ESTIMATE_SCHEMA, schema_version=SCHEMA_VERSION, fleet=fleet, vehicle=vehicle)
    if position is not None:
        d["position"] = {k: position.get(k) for k in ("fix", "lat", "lon", "fix_age", "distance_since_fix")}
    return d


class ZenohPublisher:
    """Owns the Zenoh session and every declared entity; safe to use while the link is down.

    ``store`` (an :class:`~edge.publish.store.EventStore`) backs the events queryable and the re-offer of
    unpublished states. ``overrides`` are ``insert_json5`` pairs applied on top of the JSON5 file
    (the demo and tests pick their ports this way).
    """

    def __init__(self, cfg, store=None, *, overrides: dict[str, str] | None = None) -> None:
        z = cfg.zenoh
        self.cfg = cfg
        self.store = store
        self.fleet, self.vehicle = z.fleet, z.vehicle
        self.prefix = z.key_prefix.format(fleet=z.fleet, vehicle=z.vehicle)
        self.events_base = f"{self.prefix}/{z.events_key}"
        self.delivery_base = f"{self.prefix}/{z.delivery_key}"
        self.status_key = f"{self.prefix}/{z.status_key}"
        self.min_interval = 1.0 / z.publish_rate
        self._est_tail = estimate_tail(self.fleet, self.vehicle)
        path = cfg.resolve(z.config_file) if z.config_file else None
        self._conf_path = path
        self._overrides = dict(overrides or {})
        self._conf = load_zenoh_config(path, self._overrides)  # fail fast on a malformed file
        self.session = None
        self._est_pubs: dict[int, Any] = {}
        self._last_est: dict[int, float] = {}
        self._status_pub = None
        self._queryable = None
        self._ev_probe = None
        self._token = None
        self._next_try = 0.0
        self._backoff = 1.0
        self._lock = threading.Lock()
        self._in_flight: dict[str, int] = {}  # event_id -> seq offered and not yet answered
        self._flight_lock = threading.Lock()
        self._next_round = 0.0
        self._was_up = False
        self.counters = {
            "estimates": 0, "estimates_skipped": 0, "events": 0, "events_deferred": 0,
            "events_reoffered": 0, "status": 0, "queries": 0, "open_failures": 0, "put_errors": 0,
            "deliveries": 0, "acked": 0, "ack_rejected": 0, "ack_timeouts": 0,
        }
        self.last_error: str | None = None

    # ------------------------------------------------------------------ session life cycle
    def start(self) -> bool:
        """Try to open the session now; False (and retry later from :meth:`tick`) if it fails."""
        import zenoh

        if self.session is not None:
            return True
        try:
            self.session = zenoh.open(self._conf)
        except Exception as exc:
            self.counters["open_failures"] += 1
            self.last_error = str(exc).splitlines()[0]
            log.warning("Zenoh session not available (%s); estimating and storing, retry in %.0f s",
                        self.last_error, self._backoff)
            self._next_try = time.monotonic() + self._backoff
            self._backoff = min(self._backoff * 2, 30.0)
            # a consumed Config cannot be reused: rebuild it for the next attempt
            self._conf = load_zenoh_config(self._conf_path, self._overrides)
            return False
        self._backoff = 1.0
        self.last_error = None
        self._declare()
        log.info("Zenoh session %s open; publishing under %s", self.session.zid(), self.prefix)
        self.reoffer()
        return True

    def _declare(self) -> None:
        import zenoh
        import zenoh.ext as ze

        s = self.session
        self._token = s.liveliness().declare_token(f"{self.prefix}/{self.cfg.zenoh.liveliness_key}")
        self._queryable = s.declare_queryable(f"{self.prefix}/events/**", self._on_query, complete=True)
        # never put on: its matching status says whether anyone (a subscriber, a router with a storage
        # or a subscriber behind it) takes event keys, i.e. whether an event put is delivered now
        self._ev_probe = s.declare_publisher(f"{self.events_base}/*")
        self._status_pub = ze.declare_advanced_publisher(
            s,
            self.status_key,
            encoding=zenoh.Encoding.APPLICATION_JSON,
            congestion_control=zenoh.CongestionControl.DROP,
            cache=ze.CacheConfig(max_samples=1),
            # sequence numbers instead of timestamps (peers/clients do not timestamp by default)
            sample_miss_detection=ze.MissDetectionConfig(heartbeat=None, sporadic_heartbeat=5.0),
            publisher_detection=True,
        )

    def _est_pub(self, ws: int):
        import zenoh

        pub = self._est_pubs.get(ws)
        if pub is None:
            key = f"{self.prefix}/{self.cfg.zenoh.estimates_key.format(wheelset=ws)}"
            pub = self.session.declare_publisher(
                key,
                encoding=zenoh.Encoding.APPLICATION_JSON,
                congestion_control=zenoh.CongestionControl.DROP,
                priority=zenoh.Priority.DATA,
                # express sends each put as its own batch: a tick's burst of one put per wheelset then
                # costs more and can overflow the DROP queue (docs/performance-latency.md)
                express=self.cfg.zenoh.estimates_express,
            )
            self._est_pubs[ws] = pub
        return pub

    def link_up(self) -> bool:
        """True when at least one peer or router is connected (something can receive our puts)."""
        if self.session is None:
            return False
        try:
            info = self.session.info
            return bool(info.routers_zid()) or bool(info.peers_zid())
        except Exception:
            return False

    def events_matched(self) -> bool:
        """True when some subscriber or storage matches the event keys (a put is delivered now)."""
        if self.session is None or self._ev_probe is None:
            return False
        try:
            return bool(self._ev_probe.matching_status.matching)
        except Exception:
            return self.link_up()

    def tick(self) -> None:
        """Periodic housekeeping from the service loop: reconnect, re-offer deferred events."""
        if self.session is None:
            if time.monotonic() >= self._next_try:
                self.start()
            return
        if self.counters["events_deferred"] and self.events_matched():
            self.reoffer()
        up = self.link_up()
        if up and not self._was_up:
            self._next_round = 0.0  # a link came (back) up: offer what is unacknowledged now
        self._was_up = up
        if up and time.monotonic() >= self._next_round:
            self.deliver_unacked()

    # ------------------------------------------------------------------ publishing
    def publish_estimates(self, estimates: list[AdhesionEstimate], position: dict | None = None) -> int:
        """Publish the latest estimate per wheelset if its rate allows; returns how many went out."""
        if self.session is None:
            self.counters["estimates_skipped"] += len(estimates)
            return 0
        n = 0
        latest: dict[int, AdhesionEstimate] = {}
        for e in estimates:
            latest[e.wheelset] = e
        for ws, e in latest.items():
            last = self._last_est.get(ws)
            if last is not None and e.t - last < self.min_interval - 1e-9 and e.t >= last:
                self.counters["estimates_skipped"] += 1
                continue
            self._last_est[ws] = e.t
            try:
                self._est_pub(ws).put(
                    estimate_json(e, fleet=self.fleet, vehicle=self.vehicle, position=position,
                                  tail=self._est_tail)
                )
                n += 1
            except Exception as exc:
                self.counters["put_errors"] += 1
                self.last_error = str(exc)
        self.counters["estimates"] += n
        self.counters["estimates_skipped"] += len(estimates) - len(latest)
        return n

    def publish_event(self, event) -> bool:
        """Put one event state (already in the store) on its live key and offer it for acknowledged
        delivery. True if a subscriber or storage matched the put."""
        import zenoh

        doc = as_doc(event)
        if self.session is None:
            self.counters["events_deferred"] += 1
            return False
        up = self.events_matched()
        try:
            self.session.put(
                f"{self.events_base}/{doc['event_id']}",
                dumps(doc),
                encoding=zenoh.Encoding.APPLICATION_JSON,
                congestion_control=zenoh.CongestionControl.BLOCK,
                priority=zenoh.Priority.INTERACTIVE_HIGH,
            )
        except Exception as exc:
            self.counters["put_errors"] += 1
            self.last_error = str(exc)
            self.counters["events_deferred"] += 1
            return False
        self.counters["events"] += 1
        self.deliver(doc)
        if not up:
            self.counters["events_deferred"] += 1
            return False
        if self.store is not None:
            self.store.mark_published(doc["event_id"], doc["seq"])
        return True

    # ------------------------------------------------------------------ acknowledged delivery
    def deliver(self, doc: dict) -> bool:
        """Offer one state to the receivers (a ``get`` carrying it); False if one is in flight."""
        import zenoh

        if self.session is None:
            return False
        eid, seq = doc["event_id"], int(doc["seq"])
        with self._flight_lock:
            if self._in_flight.get(eid, -1) >= seq:
                return False
            self._in_flight[eid] = seq
        acked = threading.Event()

        def on_reply(reply) -> None:
            if reply.ok is None:
                self.counters["ack_rejected"] += 1
                log.warning("receiver refused event %s seq %d: %s", eid, seq,
                            reply.err.payload.to_string()[:200])
                return
            try:
                ack = json.loads(reply.ok.payload.to_bytes()[:4096])
                ok = (isinstance(ack, dict) and ack.get("schema") == ACK_SCHEMA
                      and ack.get("event_id") == eid and ack.get("seq") == seq)
            except ValueError:
                ok = False
            if not ok:
                self.counters["ack_rejected"] += 1
                return
            if not acked.is_set():
                acked.set()
                self.counters["acked"] += 1
                if self.store is not None:
                    self.store.mark_acked(eid, seq)

        def on_done() -> None:
            with self._flight_lock:
                if self._in_flight.get(eid) == seq:
                    del self._in_flight[eid]
            if not acked.is_set():
                self.counters["ack_timeouts"] += 1

        try:
            self.session.get(
                f"{self.delivery_base}/{eid}",
                zenoh.handlers.Callback(on_reply, on_done),
                payload=dumps(doc),
                encoding=zenoh.Encoding.APPLICATION_JSON,
                target=zenoh.QueryTarget.ALL,  # every receiver stores it; any one ack is enough
                consolidation=zenoh.ConsolidationMode.NONE,
                timeout=self.cfg.zenoh.ack_timeout,
            )
        except Exception as exc:
            with self._flight_lock:
                self._in_flight.pop(eid, None)
            self.counters["put_errors"] += 1
            self.last_error = str(exc)
            return False
        self.counters["deliveries"] += 1
        return True

    def deliver_unacked(self) -> int:
        """Offer again the oldest unacknowledged states (at most ``zenoh.ack_batch`` per round)."""
        self._next_round = time.monotonic() + self.cfg.zenoh.ack_retry
        if self.store is None or self.session is None:
            return 0
        n = 0
        for doc in self.store.unacked(limit=self.cfg.zenoh.ack_batch):
            n += self.deliver(doc)
        return n

    def reoffer(self) -> int:
        """Put again every stored event state that went out while nobody matched the event keys."""
        if self.store is None or self.session is None or not self.events_matched():
            return 0
        docs = self.store.unpublished()
        self.counters["events_deferred"] = 0
        for doc in docs:
            self.publish_event(doc)
        self.counters["events_reoffered"] += len(docs)
        if docs:
            log.info("re-offered %d stored event state(s)", len(docs))
        return len(docs)

    def publish_status(self, status: dict) -> None:
        if self._status_pub is None:
            return
        doc = {"schema": STATUS_SCHEMA, "schema_version": SCHEMA_VERSION, "fleet": self.fleet,
               "vehicle": self.vehicle, **status}
        doc["zenoh"] = self.state()
        try:
            self._status_pub.put(dumps(doc))
            self.counters["status"] += 1
        except Exception as exc:
            self.counters["put_errors"] += 1
            self.last_error = str(exc)

    def _on_query(self, query) -> None:
        """History from the store (runs in a Zenoh callback thread: only reads SQLite and replies)."""
        import zenoh

        self.counters["queries"] += 1
        if self.store is None:
            return
        params = _parse_params(str(query.parameters))
        try:
            since = float(params["since"]) if "since" in params else None
            if since is not None and not math.isfinite(since):
                raise ValueError("since")
            # zenoh.history bounds one answer (the newest events); a query may ask for fewer
            limit = int(params["limit"]) if "limit" in params else self.cfg.zenoh.history
            if limit < 0:
                raise ValueError("limit")  # SQLite reads LIMIT -1 as 'no limit'
            limit = min(limit, self.cfg.zenoh.history)
        except ValueError:
            query.reply_err("bad parameters: since=<epoch s>, limit=<n >= 0>")
            return
        try:
            import zenoh as _z

            sel = _z.KeyExpr(str(query.key_expr))
            for doc in self.store.query(since=since, limit=limit):
                key = f"{self.events_base}/{doc['event_id']}"
                if sel.intersects(_z.KeyExpr(key)):
                    query.reply(key, dumps(doc), encoding=zenoh.Encoding.APPLICATION_JSON)
        except Exception as exc:  # the store may be closing during shutdown
            log.debug("history query failed: %s", exc)

    def state(self) -> dict:
        unacked = len(self.store.unacked()) if self.store is not None else 0
        return {
            "connected": self.session is not None,
            "link_up": self.link_up(),
            "events_matched": self.events_matched(),
            "unacked": unacked,
            "in_flight": len(self._in_flight),
            "zid": str(self.session.zid()) if self.session is not None else None,
            "last_error": self.last_error,
            **self.counters,
        }

    # ------------------------------------------------------------------ shutdown
    def close(self) -> None:
        """Undeclare the advanced entities first, then everything else, then close the session."""
        with self._lock:
            s, self.session = self.session, None
            if s is None:
                return
            for ent in [self._status_pub, self._queryable, self._ev_probe, *self._est_pubs.values(),
                        self._token]:
                if ent is None:
                    continue
                try:
                    ent.undeclare()
                except Exception as exc:
                    log.debug("undeclare: %s", exc)
            self._status_pub = self._queryable = self._token = self._ev_probe = None
            self._est_pubs.clear()
            try:
                s.close()
            except Exception as exc:
                log.warning("Zenoh session close: %s", exc)


def _parse_params(text: str) -> dict[str, str]:
    out = {}
    for part in text.split(";"):
        if "=" in part:
            k, v = part.split("=", 1)
            out[k.strip()] = v.strip()
    return out
