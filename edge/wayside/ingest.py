"""Fleet ingest: Zenoh samples -> checks -> track sites + the fleet store, in batches.

``submit()`` is what a Zenoh callback calls: it only checks the size and appends to a bounded
queue (a full queue is a counted drop). ``process()`` runs on one worker thread. An estimate is
first decoded by one msgspec call built from its JSON Schema (``fastschema``: parse and check in
C, ~1.3 us); whatever that refuses, and every event and status, takes the full path: JSON
(orjson), the project's JSON Schemas (``config/schemas``, compiled by fastjsonschema; a generic
validator costs ~140 us), which give the verdict. Then the key check (fleet and vehicle in the key
must be the payload's, and match ``vehicle_id_pattern``), the site index and one store
transaction per batch. Every rejection is counted by reason and logged (rate-limited); nothing
rejected is stored or shown. On start the sites, vehicles and open events are restored from the
store (``_restore``).
"""

from __future__ import annotations

import json
import logging
import math
import re
import threading
import time
from collections import deque
from pathlib import Path

import msgspec
import orjson
from msgspec import UNSET

from edge.wayside.fastschema import compile_decoder
from edge.wayside.sites import GOOD_FIXES, SiteIndex, SiteRules

log = logging.getLogger(__name__)

SCHEMAS = Path(__file__).resolve().parents[2] / "config" / "schemas"
KINDS = {"adhesion-edge/estimate": "estimate", "adhesion-edge/event": "event",
         "adhesion-edge/status": "status"}
REJECT_REASONS = ("oversized", "json", "schema", "key", "unknown_schema")


def compile_validators(folder: Path = SCHEMAS) -> dict:
    import fastjsonschema

    out = {}
    for kind in ("estimate", "event", "status"):
        schema = json.loads((folder / f"{kind}.schema.json").read_text())
        schema.pop("$schema", None)  # the keywords used are common to drafts 7 and 2020-12
        out[kind] = fastjsonschema.compile(schema)
    return out


class FleetIngest:
    """Checks and aggregates; thread-safe ``submit``, single-threaded ``process``."""

    def __init__(self, cfg, store=None, *, clock=None) -> None:
        import fastjsonschema

        self.cfg = cfg
        self.store = store
        self.sites = SiteIndex(SiteRules.from_config(cfg))
        self._validators = compile_validators()
        # estimates first go through one msgspec decode built from the same schema (it only accepts
        # what the schema accepts; anything it refuses takes the full path above)
        self._estimate_decoder = compile_decoder(
            json.loads((SCHEMAS / "estimate.schema.json").read_text()), "Estimate")
        self._schema_error = fastjsonschema.JsonSchemaException
        self._id_re = re.compile(cfg.vehicle_id_pattern)
        self._prefix = cfg.key_prefix.strip("/").split("/") if cfg.key_prefix.strip("/") else []
        self._q: deque = deque()
        self._busy = False
        self._dirty: set[str] = set()  # sites changed since the last flush to the store
        self._last_flush = time.monotonic()
        self._store_lock = threading.Lock()  # the worker's batches vs flush() from another thread
        self._keys_ok: dict[str, tuple[str, str]] = {}  # keys already checked -> their (fleet, vehicle)
        self._clock = clock
        self.lock = threading.Lock()  # held by process(); readers take it for a consistent view
        self.vehicles: dict[str, dict] = {}
        self._touched: dict[str, dict] = {}  # vehicles moved in this batch (written to the store)
        self.open_events: dict[str, dict] = {}
        self.statuses: dict[str, dict] = {}
        self._seqs: dict[str, int] = store.event_seqs() if store is not None else {}
        self.restored = self._restore() if store is not None else {}
        self.delays: deque = deque(maxlen=200_000)  # submit -> committed, s
        self.listeners: list = []  # callables(kind, doc) for new/updated events (the web page's push)
        self.counters = {"received": 0, "estimates": 0, "events_new": 0, "events_updated": 0,
                         "duplicates": 0, "statuses": 0, "dropped": 0, "batches": 0, "store_errors": 0,
                         "ignored_no_position": 0, **{f"rejected_{r}": 0 for r in REJECT_REASONS}}
        self._last_warn = 0.0
        self.last_batch_at: float | None = None  # wall time the latest batch was committed

    def _restore(self) -> dict[str, int]:
        """A restarted centre carries on from its store: the sites (their full evidence state, so
        confirmations, passes and the age of every report are as before and the confidence keeps
        decaying from the reports' own times), the vehicles' last positions and the open events."""
        n_sites = self.sites.restore(self.store.site_states())
        for veh, row in self.store.vehicles().items():
            self.vehicles[veh] = {**row, "mu": None}  # the vehicle row keeps no mu; the next estimate does
        for doc in self.store.events():
            if doc.get("state") != "closed":
                self.open_events[doc["event_id"]] = doc
        out = {"sites": n_sites, "vehicles": len(self.vehicles), "open_events": len(self.open_events)}
        if n_sites or self.vehicles:
            log.info("restored from the fleet store: %s", out)
        return out

    # ------------------------------------------------------------------ any thread
    def submit(self, key: str, payload: bytes) -> bool:
        self.counters["received"] += 1
        if len(payload) > self.cfg.max_payload_bytes:
            self._reject("oversized", key, f"{len(payload)} bytes")
            return False
        if len(self._q) >= self.cfg.queue_max:
            self.counters["dropped"] += 1
            return False
        self._q.append((time.monotonic(), key, payload))
        return True

    def now(self) -> float:
        if self._clock is not None:
            return self._clock()
        return self.sites.data_time if self.cfg.clock == "data" else time.time()

    def backlog(self) -> int:
        return len(self._q)

    def idle(self) -> bool:
        """Nothing queued and no batch being applied or written."""
        return not self._q and not self._busy

    # ------------------------------------------------------------------ the worker
    def process(self, max_items: int | None = None) -> int:
        """Take up to ``batch_max`` queued messages, apply them, commit; returns how many."""
        n_max = max_items or self.cfg.batch_max
        q = self._q
        items = []
        while q and len(items) < n_max:
            items.append(q.popleft())
        if not items:
            return 0
        self._busy = True
        est_rows: list[tuple] = []
        ev_rows: list[tuple] = []
        pushed: list[tuple[str, dict]] = []
        recv = time.time()
        decode = self._estimate_decoder.decode if self._estimate_decoder is not None else None
        keys_ok = self._keys_ok
        with self.lock:
            for _t, key, payload in items:
                if decode is not None:
                    try:
                        e = decode(payload)
                    except msgspec.MsgspecError:  # not a valid estimate: the full path decides
                        pass
                    else:
                        ok = keys_ok.get(key)  # a key already checked for this fleet and vehicle
                        if (ok is not None and ok[0] == e.fleet and ok[1] == e.vehicle) or \
                                self._key_ok(key, e.fleet, e.vehicle):
                            pos = e.position
                            if pos is UNSET:
                                lat = lon = fix = None
                            else:
                                lat, lon, fix = pos.lat, pos.lon, pos.fix
                                lat = None if lat is UNSET else lat
                                lon = None if lon is UNSET else lon
                                fix = None if fix is UNSET else fix
                            self._estimate(e.fleet, e.vehicle, e.wheelset, e.t, e.mu, e.adhesion_class, lat,
                                           lon, fix, recv, est_rows)
                        continue
                self._apply(key, payload, recv, est_rows, ev_rows, pushed)
            self._dirty |= self.sites.take_changed()
        if self.store is not None:
            try:
                with self._store_lock:
                    self.store.write_batch(est_rows, ev_rows, [], [])
            except Exception as exc:  # a store failure is counted and logged, the live view goes on
                self.counters["store_errors"] += 1
                log.error("fleet store write failed (%d estimates lost from the store): %s",
                          len(est_rows), exc)
        done = time.monotonic()
        if done - self._last_flush >= self.cfg.store_sites_interval:
            self.flush()
        self.delays.extend([done - t for t, _k, _p in items])
        self.counters["batches"] += 1
        self.last_batch_at = time.time()
        self._busy = False
        for kind, doc in pushed:
            for fn in list(self.listeners):
                try:
                    fn(kind, doc)
                except Exception as exc:
                    log.debug("listener: %s", exc)
        return len(items)

    def _estimate(self, fleet, veh, wheelset, t, mu, cls, lat, lon, fix, recv, est_rows) -> None:
        """One checked estimate: its row, its site, its vehicle's last position."""
        self.counters["estimates"] += 1
        est_rows.append((fleet, veh, wheelset, t, mu, cls, lat, lon, fix, recv))
        placed = lat is not None and lon is not None and fix in GOOD_FIXES
        if placed:
            self.sites.observe(veh, t, lat, lon, cls, mu)
        else:
            self.counters["ignored_no_position"] += 1
        v = self.vehicles.get(veh)
        if v is None:
            v = self.vehicles[veh] = {"fleet": fleet, "t": t, "lat": lat if placed else None,
                                      "lon": lon if placed else None, "class": cls, "mu": mu,
                                      "received": recv}
            self._touched[veh] = v
        elif t >= v["t"]:  # in place: readers take the lock
            v["fleet"], v["t"], v["class"], v["mu"], v["received"] = fleet, t, cls, mu, recv
            if placed:
                v["lat"], v["lon"] = lat, lon
            self._touched[veh] = v

    def _apply(self, key, payload, recv, est_rows, ev_rows, pushed) -> None:
        """The full path: any message the estimate decoder did not accept (events, statuses, bad
        input, and estimates only the JSON Schema's own rules accept, e.g. a wheelset of 2.0)."""
        try:
            doc = orjson.loads(payload)
        except ValueError:  # orjson.JSONDecodeError (also bad UTF-8, NaN literals) is a ValueError
            self._reject("json", key, "not JSON")
            return
        if not isinstance(doc, dict):
            self._reject("json", key, "not an object")
            return
        name = doc.get("schema")
        kind = KINDS.get(name) if isinstance(name, str) else None  # a list or object is unhashable
        if kind is None:
            self._reject("unknown_schema", key, str(doc.get("schema"))[:40])
            return
        try:
            self._validators[kind](doc)
        except self._schema_error as exc:
            self._reject("schema", key, getattr(exc, "message", str(exc)))
            return
        if not self._key_ok(key, doc["fleet"], doc["vehicle"]):
            return
        veh = doc["vehicle"]
        if kind == "estimate":
            pos = doc.get("position") or {}
            self._estimate(doc["fleet"], veh, doc["wheelset"], doc["t"], doc["mu"], doc["adhesion_class"],
                           pos.get("lat"), pos.get("lon"), pos.get("fix"), recv, est_rows)
        elif kind == "event":
            eid, seq = doc["event_id"], doc["seq"]
            prev = self._seqs.get(eid)
            if prev is not None and prev >= seq:
                self.counters["duplicates"] += 1
                return
            self._seqs[eid] = seq
            self.counters["events_new" if prev is None else "events_updated"] += 1
            ev_rows.append((doc, recv))
            if doc["state"] == "closed":
                self.open_events.pop(eid, None)
            else:
                self.open_events[eid] = doc
            self.sites.observe_event(doc)
            pushed.append(("event", doc))
        else:
            self.counters["statuses"] += 1
            self.statuses[veh] = doc

    def _key_ok(self, key: str, fleet: str, veh: str) -> bool:
        ok = self._keys_ok.get(key)
        if ok is not None and ok[0] == fleet and ok[1] == veh:
            return True
        parts = key.split("/")
        n = len(self._prefix)
        if parts[:n] != self._prefix or len(parts) < n + 3:
            self._reject("key", key, "outside the key space")
            return False
        kf, kv = parts[n], parts[n + 1]
        if kf != fleet or kv != veh:
            self._reject("key", key, f"payload says {fleet}/{veh}")
            return False
        if not (self._id_re.match(veh) and self._id_re.match(fleet)):
            self._reject("key", key, "vehicle or fleet id outside vehicle_id_pattern")
            return False
        if len(self._keys_ok) >= 200_000:  # bounded: a churn of keys costs re-checks, not memory
            self._keys_ok.clear()
        self._keys_ok[key] = (fleet, veh)
        return True

    def _reject(self, reason: str, key: str, detail: str) -> None:
        self.counters[f"rejected_{reason}"] += 1
        now = time.monotonic()
        if now - self._last_warn > 5.0:  # a flood of bad input must not flood the log
            self._last_warn = now
            log.warning("rejected a message on %s (%s: %s); counters: %s", key[:120], reason, detail[:200],
                        {k: v for k, v in self.counters.items() if k.startswith("rejected_") and v})

    def flush(self) -> None:
        """Write the sites and vehicles changed since the last flush (derived state: their rows are
        rewritten every ``store_sites_interval`` s, not per message)."""
        self._last_flush = time.monotonic()
        with self.lock:
            self._dirty |= self.sites.take_changed()
            dirty, self._dirty = self._dirty, set()
            now = self.now()
            sites, rules = self.sites.sites, self.sites.rules
            site_rows = [(sites[s].summary(now, rules), sites[s].state()) for s in dirty]
            veh_rows = [(v, d["fleet"], d["t"], d["lat"], d["lon"], d["class"], d["received"])
                        for v, d in self._touched.items()]
            self._touched = {}
        if self.store is None or not (site_rows or veh_rows):
            return
        try:
            with self._store_lock:
                self.store.write_batch([], [], veh_rows, site_rows)
        except Exception as exc:
            self.counters["store_errors"] += 1
            log.error("fleet store write of %d sites failed: %s", len(site_rows), exc)

    # ------------------------------------------------------------------ housekeeping and reading
    def tick(self) -> None:
        """Close finished passes and prune old raw estimates, both at ``now()`` (the configured clock:
        with the wall clock a pass also finishes when the whole fleet falls silent)."""
        with self.lock:
            self.sites.tick(self.now())
        if self.store is not None:
            try:
                with self._store_lock:
                    self.store.prune(self.now() - self.cfg.estimate_retention)
            except Exception as exc:
                self.counters["store_errors"] += 1
                log.error("fleet store prune failed: %s", exc)

    def delay_percentile(self, q: float) -> float:
        d = sorted(self.delays)
        if not d:
            return math.nan
        return d[min(len(d) - 1, int(q * len(d)))]


class IngestWorker:
    """The worker thread: process() until stopped, tick() every second."""

    def __init__(self, ingest: FleetIngest) -> None:
        self.ingest = ingest
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, name="fleet-ingest", daemon=True)

    def start(self) -> IngestWorker:
        self._th.start()
        return self

    def _run(self) -> None:
        last_tick = time.monotonic()
        cfg = self.ingest.cfg
        while not self._stop.is_set():
            n = self.ingest.process()
            if n == 0:
                self._stop.wait(0.01)
            elif n < cfg.batch_max and cfg.batch_wait > 0:
                self._stop.wait(cfg.batch_wait)  # let the next batch fill: one commit per ~batch_wait
            if time.monotonic() - last_tick >= 1.0:
                last_tick = time.monotonic()
                self.ingest.tick()
        while self.ingest.process():
            pass
        self.ingest.flush()

    def stop(self) -> None:
        self._stop.set()
        self._th.join(10)
