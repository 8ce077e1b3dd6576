"""``adhesion-edge watch --connect tcp/HOST:PORT``: the control-centre view of the fleet.

Subscribes to ``rail/**`` (or ``--key``), acknowledges the event states the vehicles send for
delivery, validates every message against the published schemas (rejections are counted and
logged, never stored or shown), prints each event as it arrives and a table of the connection
state, vehicles, wheelsets and open events every ``--refresh`` seconds, says when nothing is
connected (and keeps retrying), fetches the event history it missed on connect, records everything
to ``--db``, and on exit writes the requested exports. ``--config``/``--set`` give the ``watch``
limits and the key layout (``zenoh.key_prefix`` ...). ``--export-only`` skips the network and only
exports what ``--db`` already holds.

``--http 127.0.0.1:8080`` also serves the control centre's web page (the live map, the sites by
risk, the RHTT lists, ``/metrics``) from this process: the same ``ControlCentre`` that ``serve``
runs, without a Zenoh session of its own: the watcher hands it every message it receives (live,
history, delivered event states), and its fleet store is ``--store``. ``serve`` remains the verb
for a control centre that does not also record and acknowledge like ``watch``.
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading

log = logging.getLogger("edge.wayside.watch")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh endpoint of a vehicle or router, e.g. tcp/127.0.0.1:7447 (repeatable)",
    )
    parser.add_argument("--config", help="YAML with the watch.* and zenoh key settings (default: embedded)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config value, e.g. --set watch.max_message=32768 (repeatable)")
    parser.add_argument("--key", default="rail/**", help="key expression to watch (default rail/**)")
    parser.add_argument("--db", default="watch.sqlite", help="the watcher's SQLite file")
    parser.add_argument("--duration", type=float, help="stop after this many seconds")
    parser.add_argument("--refresh", type=float, default=5.0, help="table refresh period, s (0 = never)")
    parser.add_argument("--export-csv", metavar="F.csv")
    parser.add_argument("--export-geojson", metavar="F.geojson")
    parser.add_argument("--map", metavar="F.png", help="route map with the events drawn (PNG)")
    parser.add_argument("--export-only", action="store_true", help="no network: export --db and exit")
    parser.add_argument("--http", metavar="HOST:PORT",
                        help="also serve the control centre's web page here (as serve --http does)")
    parser.add_argument("--store", default="control-centre.sqlite",
                        help="the web page's fleet store with --http: SQLite file or postgresql://... "
                             "(default control-centre.sqlite)")


def run(args: argparse.Namespace) -> int:
    from edge.config import load_config
    from edge.errors import ConfigError
    from edge.wayside.watch import WatchDB, Watcher, export_csv, export_geojson, export_map

    if args.export_only:
        db = WatchDB(args.db)
    else:
        if not args.connect:
            raise ConfigError("watch needs --connect tcp/HOST:PORT (or --export-only)")
        cfg = load_config(args.config, args.set)
        watcher = Watcher(args.connect, args.db, key=args.key, refresh=args.refresh, cfg=cfg)
        centre = _start_centre(args, cfg, watcher) if args.http else None
        stop = threading.Event()

        def handler(signum, _frame):
            stop.set()

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)
        try:
            watcher.open()
        except Exception as exc:
            if centre is not None:
                centre.close()
            raise ConfigError(f"cannot open a Zenoh session to {args.connect}: {exc}") from None
        try:
            watcher.run(args.duration, stop)
            print(watcher.table(), flush=True)
            c = watcher.counters
            rej = ", ".join(f"{k} {v}" for k, v in sorted(watcher.rejections.items())) or "none"
            print(
                f"watch: {c['events_new']} new event(s), {c['events_updated']} update(s), "
                f"{c['duplicates']} duplicate(s) ignored, {c['history_replies']} history repl(ies), "
                f"{c['acks']} delivery ack(s); rejected: {rej}; dropped (queue full): {c['dropped']}",
                flush=True,
            )
        finally:
            watcher.undeclare()
            if watcher.session is not None:
                watcher.session.close()
                watcher.session = None
            if centre is not None:
                centre.close()
        db = watcher.db
    try:
        if args.export_csv:
            print(f"wrote {export_csv(db, args.export_csv)} event(s) to {args.export_csv}")
        if args.export_geojson:
            print(f"wrote {export_geojson(db, args.export_geojson)} feature(s) to {args.export_geojson}")
        if args.map:
            export_map(db, args.map)
            print(f"wrote the route map to {args.map}")
    finally:
        db.close()
    return 0


def _start_centre(args: argparse.Namespace, cfg, watcher):
    """The web page of ``serve``, fed by the watcher's session (``Watcher.tap``)."""
    from edge.commands.serve import parse_http
    from edge.errors import ConfigError
    from edge.wayside.server import ControlCentre

    host, port = parse_http(args.http)
    try:
        centre = ControlCentre(cfg.wayside, connect=[], store_url=args.store, http_host=host, http_port=port)
    except Exception as exc:
        raise ConfigError(f"cannot open the fleet store {args.store!r}: {exc}") from None
    try:
        centre.start(zenoh_on=False)
    except Exception as exc:
        raise ConfigError(f"cannot start the control centre's web page: {exc}") from None
    watcher.tap = centre.ingest.submit
    print(f"control centre: {centre.url} (metrics {centre.url}metrics)", flush=True)
    return centre
