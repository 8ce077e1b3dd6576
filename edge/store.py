"""SQLite (WAL) store-and-forward for event states.

The service writes every event state here *before* publishing it (:meth:`EventStore.put`, committed
with ``synchronous=FULL``, so it survives ``kill -9`` and power loss), marks it published when the
put went out while a subscriber or storage matched the event keys, and re-offers whatever is
unpublished when the link returns.
The Zenoh queryable answers history queries from :meth:`EventStore.query`, so a late-joining
watcher gets every event even if the service restarted in between. Open events are recovered from
:meth:`open_events` on restart.

One row per event id holds its latest state (higher ``seq`` wins); retention is bounded by age
(``retention_days``, wall clock of storage) and count (``max_events``, oldest closed events go first).
"""

from __future__ import annotations

import json
import logging
import sqlite3
import threading
import time
from pathlib import Path

from edge.errors import SourceError

log = logging.getLogger(__name__)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS events (
    event_id TEXT PRIMARY KEY,
    seq INTEGER NOT NULL,
    state TEXT NOT NULL,
    start_time REAL NOT NULL,
    end_time REAL,
    doc TEXT NOT NULL,
    stored_at REAL NOT NULL,
    published_seq INTEGER NOT NULL DEFAULT -1
);
CREATE INDEX IF NOT EXISTS events_start ON events(start_time);
CREATE INDEX IF NOT EXISTS events_state ON events(state);
"""


class EventStore:
    """Thread-safe (one connection behind a lock: the queryable answers from a Zenoh thread)."""

    def __init__(self, path: str | Path, *, retention_days: float = 30.0, max_events: int = 100_000) -> None:
        self.path = Path(path)
        self.retention_days = retention_days
        self.max_events = max_events
        self._lock = threading.Lock()
        try:
            if str(path) != ":memory:":
                self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(_SCHEMA)
        except sqlite3.Error as exc:
            raise SourceError(f"cannot open the event store {path}: {exc}") from exc

    # ------------------------------------------------------------------ writes
    def put(self, doc: dict) -> bool:
        """Upsert an event state; returns False if a newer state of that event is already stored."""
        with self._lock:
            row = self._db.execute("SELECT seq FROM events WHERE event_id=?", (doc["event_id"],)).fetchone()
            if row is not None and row[0] > doc["seq"]:
                return False
            self._db.execute(
                "INSERT INTO events(event_id, seq, state, start_time, end_time, doc, stored_at) "
                "VALUES(?,?,?,?,?,?,?) ON CONFLICT(event_id) DO UPDATE SET seq=excluded.seq, "
                "state=excluded.state, end_time=excluded.end_time, doc=excluded.doc, "
                "stored_at=excluded.stored_at",
                (
                    doc["event_id"],
                    int(doc["seq"]),
                    doc["state"],
                    float(doc["start_time"]),
                    doc.get("end_time"),
                    json.dumps(doc, allow_nan=False),
                    time.time(),
                ),
            )
            return True

    def mark_published(self, event_id: str, seq: int) -> None:
        with self._lock:
            self._db.execute(
                "UPDATE events SET published_seq=MAX(published_seq, ?) WHERE event_id=?", (int(seq), event_id)
            )

    def prune(self, now: float | None = None) -> int:
        """Apply the retention bounds; returns the number of events deleted. Open events are kept."""
        now = time.time() if now is None else now
        cutoff = now - self.retention_days * 86400.0
        with self._lock:
            n = self._db.execute(
                "DELETE FROM events WHERE state='closed' AND stored_at < ?", (cutoff,)
            ).rowcount
            total = self._db.execute("SELECT COUNT(*) FROM events").fetchone()[0]
            if total > self.max_events:
                n += self._db.execute(
                    "DELETE FROM events WHERE event_id IN (SELECT event_id FROM events WHERE state='closed' "
                    "ORDER BY start_time LIMIT ?)",
                    (total - self.max_events,),
                ).rowcount
        return n

    # ------------------------------------------------------------------ reads
    def _docs(self, sql: str, args: tuple = ()) -> list[dict]:
        with self._lock:
            rows = self._db.execute(sql, args).fetchall()
        return [json.loads(r[0]) for r in rows]

    def get(self, event_id: str) -> dict | None:
        docs = self._docs("SELECT doc FROM events WHERE event_id=?", (event_id,))
        return docs[0] if docs else None

    def open_events(self) -> list[dict]:
        return self._docs("SELECT doc FROM events WHERE state!='closed' ORDER BY start_time")

    def unpublished(self) -> list[dict]:
        return self._docs("SELECT doc FROM events WHERE published_seq < seq ORDER BY start_time")

    def query(self, *, since: float | None = None, limit: int | None = None) -> list[dict]:
        """Latest state of every stored event (start_time >= since), oldest first; with ``limit``,
        only the newest ``limit`` of them (still oldest first)."""
        sql = "SELECT doc FROM events WHERE start_time >= ? ORDER BY start_time DESC"
        args: tuple = (since if since is not None else float("-inf"),)
        if limit is not None:
            sql += " LIMIT ?"
            args += (int(limit),)
        return self._docs(sql, args)[::-1]

    def count(self) -> int:
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM events").fetchone()[0])

    def close(self) -> None:
        with self._lock:
            try:
                self._db.close()
            except sqlite3.Error as exc:  # closing must never mask the shutdown path
                log.warning("event store close: %s", exc)
