"""The control centre's fleet store: raw estimates (kept ``estimate_retention`` s), events (one row per
event id, the highest seq wins), vehicles' last positions and the track sites.

One interface, two back ends: ``SqliteFleetStore`` (embedded default, WAL, one transaction per
ingest batch) and ``PostgresFleetStore`` (psycopg 3, estimates by COPY) for a fleet that outgrows
one machine's disk or wants several readers. ``open_store("sqlite:///path")`` /
``open_store("postgresql://...")`` picks one.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Protocol

import orjson

ESTIMATE_COLUMNS = ("fleet", "vehicle", "wheelset", "t", "mu", "class", "lat", "lon", "fix", "received")

_SQLITE_SCHEMA = """
CREATE TABLE IF NOT EXISTS fleet_estimates (
    fleet TEXT, vehicle TEXT, wheelset INTEGER, t REAL, mu REAL, class TEXT,
    lat REAL, lon REAL, fix TEXT, received REAL
);
CREATE INDEX IF NOT EXISTS fleet_estimates_t ON fleet_estimates(t);
CREATE TABLE IF NOT EXISTS fleet_events (
    event_id TEXT PRIMARY KEY, seq INTEGER NOT NULL, state TEXT NOT NULL, fleet TEXT, vehicle TEXT,
    adhesion_class TEXT, start_time REAL, end_time REAL, doc TEXT NOT NULL, received REAL
);
CREATE TABLE IF NOT EXISTS fleet_vehicles (
    vehicle TEXT PRIMARY KEY, fleet TEXT, t REAL, lat REAL, lon REAL, class TEXT, received REAL
);
CREATE TABLE IF NOT EXISTS fleet_sites (
    site_id TEXT PRIMARY KEY, status TEXT, lat REAL, lon REAL, last_seen REAL, doc TEXT NOT NULL, state TEXT
);
"""
# a store made before the site state was kept gets the column (its old rows have none: not restored)
_SITE_STATE_COLUMN = "ALTER TABLE fleet_sites ADD COLUMN state TEXT"

_PG_SCHEMA = _SQLITE_SCHEMA.replace(" REAL", " DOUBLE PRECISION").replace("INTEGER", "BIGINT")


class FleetStore(Protocol):
    """What the ingest needs from a store; both back ends implement exactly this."""

    def write_batch(self, estimates: list[tuple], events: list[tuple[dict, float]], vehicles: list[tuple],
                    sites: list[tuple[dict, dict]]) -> None:
        """One transaction: estimate rows (``ESTIMATE_COLUMNS``), events ``(doc, received)`` (the highest
        seq wins), vehicle rows, sites ``(summary, state)``."""

    def events(self) -> list[dict]: ...

    def sites(self) -> list[dict]: ...

    def site_states(self) -> dict[str, dict]:
        """Site id -> the state ``SiteIndex.restore`` rebuilds the site from."""

    def vehicles(self) -> dict[str, dict]:
        """Vehicle -> its last position row (fleet, t, lat, lon, class, received)."""

    def event_seqs(self) -> dict[str, int]: ...

    def count(self, table: str) -> int: ...

    def prune(self, before: float) -> int: ...

    def close(self) -> None: ...


def _event_row(doc: dict, received: float) -> tuple:
    return (doc["event_id"], doc["seq"], doc["state"], doc.get("fleet"), doc.get("vehicle"),
            doc.get("adhesion_class"), doc.get("start_time"), doc.get("end_time"), json.dumps(doc), received)


def _site_row(summary_state: tuple[dict, dict | None]) -> tuple:
    s, state = summary_state  # orjson: ~10x json's speed; every observed site is rewritten each second
    return (s["site_id"], s["status"], s["lat"], s["lon"], s["last_seen"], orjson.dumps(s).decode(),
            orjson.dumps(state).decode() if state is not None else None)


VEHICLE_COLUMNS = ("vehicle", "fleet", "t", "lat", "lon", "class", "received")


def _vehicle_rows(rows) -> dict[str, dict]:
    return {r[0]: dict(zip(VEHICLE_COLUMNS[1:], r[1:], strict=True)) for r in rows}


def _states(rows) -> dict[str, dict]:
    return {sid: orjson.loads(st) for sid, st in rows if st}


class SqliteFleetStore:
    """Embedded default. Batches make 20 000 rows/s cheap: one commit per batch, WAL, NORMAL sync."""

    TABLES = ("fleet_estimates", "fleet_events", "fleet_vehicles", "fleet_sites")

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        self.db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: durable across a process crash
        self.db.executescript(_SQLITE_SCHEMA)
        if "state" not in {r[1] for r in self.db.execute("PRAGMA table_info(fleet_sites)")}:
            self.db.execute(_SITE_STATE_COLUMN)

    def write_batch(self, estimates, events, vehicles, sites) -> None:
        db = self.db
        db.execute("BEGIN")
        try:
            if estimates:
                db.executemany("INSERT INTO fleet_estimates VALUES(?,?,?,?,?,?,?,?,?,?)", estimates)
            for doc, received in events:
                db.execute(
                    "INSERT INTO fleet_events VALUES(?,?,?,?,?,?,?,?,?,?) ON CONFLICT(event_id) DO UPDATE "
                    "SET seq=excluded.seq, state=excluded.state, end_time=excluded.end_time, "
                    "doc=excluded.doc, received=excluded.received WHERE excluded.seq > fleet_events.seq",
                    _event_row(doc, received))
            if vehicles:
                db.executemany("INSERT OR REPLACE INTO fleet_vehicles VALUES(?,?,?,?,?,?,?)", vehicles)
            if sites:
                db.executemany("INSERT OR REPLACE INTO fleet_sites VALUES(?,?,?,?,?,?,?)",
                               [_site_row(s) for s in sites])
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise

    def events(self) -> list[dict]:
        return [json.loads(d) for (d,) in self.db.execute("SELECT doc FROM fleet_events ORDER BY start_time")]

    def event_seqs(self) -> dict[str, int]:
        return dict(self.db.execute("SELECT event_id, seq FROM fleet_events"))

    def sites(self) -> list[dict]:
        return [json.loads(d) for (d,) in self.db.execute("SELECT doc FROM fleet_sites")]

    def site_states(self) -> dict[str, dict]:
        return _states(self.db.execute("SELECT site_id, state FROM fleet_sites"))

    def vehicles(self) -> dict[str, dict]:
        return _vehicle_rows(self.db.execute(f"SELECT {', '.join(VEHICLE_COLUMNS)} FROM fleet_vehicles"))

    def count(self, table: str) -> int:
        if table not in self.TABLES:
            raise ValueError(table)
        return self.db.execute(f"SELECT count(*) FROM {table}").fetchone()[0]

    def prune(self, before: float) -> int:
        return self.db.execute("DELETE FROM fleet_estimates WHERE t < ?", (before,)).rowcount

    def close(self) -> None:
        self.db.close()


class PostgresFleetStore:
    """PostgreSQL behind the same interface (psycopg 3); estimates go in by COPY."""

    TABLES = SqliteFleetStore.TABLES

    def __init__(self, dsn: str) -> None:
        import psycopg

        self.conn = psycopg.connect(dsn, autocommit=False, connect_timeout=5)
        with self.conn.cursor() as cur:
            cur.execute(_PG_SCHEMA)
            cur.execute(_SITE_STATE_COLUMN.replace("ADD COLUMN", "ADD COLUMN IF NOT EXISTS"))
        self.conn.commit()

    def write_batch(self, estimates, events, vehicles, sites) -> None:
        try:
            with self.conn.cursor() as cur:
                if estimates:
                    with cur.copy(f"COPY fleet_estimates ({', '.join(ESTIMATE_COLUMNS)}) FROM STDIN") as cp:
                        for row in estimates:
                            cp.write_row(row)
                for doc, received in events:
                    cur.execute(
                        "INSERT INTO fleet_events VALUES(%s,%s,%s,%s,%s,%s,%s,%s,%s,%s) "
                        "ON CONFLICT(event_id) DO UPDATE SET seq=excluded.seq, state=excluded.state, "
                        "end_time=excluded.end_time, doc=excluded.doc, received=excluded.received "
                        "WHERE excluded.seq > fleet_events.seq", _event_row(doc, received))
                up = ("INSERT INTO {t} VALUES({v}) ON CONFLICT({k}) DO UPDATE SET {s}")
                if vehicles:
                    cur.executemany(up.format(t="fleet_vehicles", v=",".join(["%s"] * 7), k="vehicle",
                                              s=_excluded(["fleet", "t", "lat", "lon", "class", "received"])),
                                    vehicles)
                if sites:
                    cols = ["status", "lat", "lon", "last_seen", "doc", "state"]
                    cur.executemany(up.format(t="fleet_sites", v=",".join(["%s"] * 7), k="site_id",
                                              s=_excluded(cols)),
                                    [_site_row(s) for s in sites])
            self.conn.commit()
        except BaseException:
            self.conn.rollback()
            raise

    def _all(self, sql: str, args=()) -> list:
        with self.conn.cursor() as cur:
            cur.execute(sql, args)
            rows = cur.fetchall()
        self.conn.commit()
        return rows

    def events(self) -> list[dict]:
        return [json.loads(d) for (d,) in self._all("SELECT doc FROM fleet_events ORDER BY start_time")]

    def event_seqs(self) -> dict[str, int]:
        return dict(self._all("SELECT event_id, seq FROM fleet_events"))

    def sites(self) -> list[dict]:
        return [json.loads(d) for (d,) in self._all("SELECT doc FROM fleet_sites")]

    def site_states(self) -> dict[str, dict]:
        return _states(self._all("SELECT site_id, state FROM fleet_sites"))

    def vehicles(self) -> dict[str, dict]:
        return _vehicle_rows(self._all(f"SELECT {', '.join(VEHICLE_COLUMNS)} FROM fleet_vehicles"))

    def count(self, table: str) -> int:
        if table not in self.TABLES:
            raise ValueError(table)
        return self._all(f"SELECT count(*) FROM {table}")[0][0]

    def prune(self, before: float) -> int:
        with self.conn.cursor() as cur:
            cur.execute("DELETE FROM fleet_estimates WHERE t < %s", (before,))
            n = cur.rowcount
        self.conn.commit()
        return n

    def close(self) -> None:
        self.conn.close()


def _excluded(cols: list[str]) -> str:
    return ", ".join(f"{c}=excluded.{c}" for c in cols)


def open_store(url: str) -> SqliteFleetStore | PostgresFleetStore:
    """``postgresql://...`` -> PostgreSQL; ``sqlite:///path`` or a plain path -> SQLite."""
    if url.startswith(("postgresql://", "postgres://")):
        return PostgresFleetStore(url)
    if url.startswith("sqlite:///"):
        url = url[len("sqlite:///"):]
    return SqliteFleetStore(url)
