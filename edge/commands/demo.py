"""``adhesion-edge demo``: simulated sensor nodes -> virtual CAN bus -> the service -> a Zenoh watcher.

1. the simulator runs the leaf-patch scenario ``config/scenarios/demo.yaml`` (sensor boxes, GNSS);
2. its frames are played onto a python-can *virtual* bus in a thread (``--speedup`` x real time;
   frame timestamps are kept, and the pipeline runs on frame time, so speeding up changes nothing
   in the results);
3. the service runs in this process on the same virtual channel, with its Zenoh session listening
   on ``tcp/127.0.0.1:<free port>`` (multicast scouting off);
4. ``adhesion-edge watch --connect tcp/127.0.0.1:<port>`` runs as a separate process and prints
   the estimates table and the GPS-tagged events as they arrive, then writes a GeoJSON file and a
   PNG route map into ``--out``.

It ends by itself and prints one time-ordered story: local clock times, positions in km along
the line beside lat/lon, the true patches and the detected events (each once), then the detected
events beside the true patches and the wheelsets' final readings (with the reason when a class
differs from what its mu alone would say: too little creepage to tell low from very low). The
service's log goes to ``demo-service.log`` and the watcher's own output to ``demo-watch.txt`` in
``--out``, so the terminal shows only the story (and a progress bar on a terminal). The map
``demo-map.png`` is drawn by the demo (it knows the true patches) from the watcher's store, with
equal axes in km.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

import numpy as np

log = logging.getLogger("edge.demo")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help="scenario YAML (default config/scenarios/demo.yaml)")
    parser.add_argument("--config", help="service YAML (default: the embedded config)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--speedup", type=float, default=2.0, help="playback speed vs real time (default 2)")
    parser.add_argument("--duration", type=float, help="scenario duration override, s")
    parser.add_argument("--out", default="demo-output", help="folder for the stores, GeoJSON and map")
    parser.add_argument("--no-watcher", action="store_true", help="do not start the watcher process")
    parser.add_argument("--http", default=None, metavar="HOST:PORT",
                        help="address of the control-centre page (default: a free port on 127.0.0.1)")
    parser.add_argument("--no-page", action="store_true", help="do not start the control-centre page")
    parser.add_argument("--linger", type=float, default=0.0, metavar="S",
                        help="keep the control-centre page up this many seconds after the run (Ctrl-C ends)")
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar while the frames play (default: when stderr is a terminal)",
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(args: argparse.Namespace) -> int:
    from edge.config import load_config
    from edge.paths import SCENARIO_DIR
    from edge.service import EdgeService
    from edge.sim.frames import send_realtime
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario
    from edge.sources.bus import open_virtual_sender

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("demo-events.sqlite", "demo-watch.sqlite", "demo-centre.sqlite"):
        for suffix in ("", "-wal", "-shm"):
            (out / (stale + suffix)).unlink(missing_ok=True)
    restore_logging = _log_to_file(out / "demo-service.log")
    channel = f"adhesion-demo-{os.getpid()}"
    cfg = load_config(args.config, [
        "can.interface=virtual", f"can.channel={channel}",
        "can.receive_queue=1000000",  # the demo may play faster than the per-frame path: queue, never drop
        *args.set,
    ])
    scenario_path = Path(args.scenario) if args.scenario else SCENARIO_DIR / "demo.yaml"
    scenario = load_scenario(scenario_path, {"duration": args.duration} if args.duration else None)
    print(f"demo: simulating '{scenario.name}' ({scenario.duration:.0f} s) ...", flush=True)
    t0 = time.monotonic()
    result = simulate(scenario, cfg)
    frames = result.frames or []
    print(f"demo: {len(frames)} frames from {len(result.sensors)} sensor nodes in "
          f"{time.monotonic() - t0:.1f} s; playing them at {args.speedup:g}x onto virtual bus '{channel}'",
          flush=True)

    port = _free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    tx = open_virtual_sender(channel)
    service = EdgeService(cfg, zenoh_overrides={"listen/endpoints": f'["{endpoint}"]',
                                                "connect/endpoints": "[]"},
                          store_path=out / "demo-events.sqlite")
    stop = threading.Event()
    watcher = page = None

    def on_signal(signum, _frame):
        if stop.is_set():
            os._exit(128 + signum)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        service.start()
        if not args.no_watcher:
            watch_txt = open(out / "demo-watch.txt", "w", encoding="utf-8")  # noqa: SIM115 (closed below)
            watcher = subprocess.Popen(
                [sys.executable, "-m", "edge.cli", "watch", "--connect", endpoint,
                 "--db", str(out / "demo-watch.sqlite"), "--refresh", "5",
                 "--export-geojson", str(out / "demo-events.geojson"),
                 "--export-csv", str(out / "demo-events.csv")],
                stdout=watch_txt, stderr=subprocess.STDOUT)
        if not args.no_page:
            http = args.http or f"127.0.0.1:{_free_port()}"
            page_txt = open(out / "demo-page.txt", "w", encoding="utf-8")  # noqa: SIM115 (closed below)
            page = subprocess.Popen(
                [sys.executable, "-m", "edge.cli", "serve", "--connect", endpoint, "--http", http,
                 "--store", str(out / "demo-centre.sqlite"), "--set", "wayside.clock=data"],
                stdout=page_txt, stderr=subprocess.STDOUT)
            print(f"demo: control-centre page at http://{http}/ (live map, track sites, RHTT site list)",
                  flush=True)
        if watcher is not None:
            t_wait = time.monotonic() + 15.0
            # wait until the watcher's subscriptions have reached the service (matching status)
            while time.monotonic() < t_wait and not service.publisher.events_matched():
                time.sleep(0.05)
            time.sleep(0.2)
        sender = threading.Thread(target=send_realtime, args=(frames, tx),
                                  kwargs={"speedup": args.speedup, "stop_event": stop}, daemon=True)
        sender.start()
        bar = _PlayProgress(service, len(frames), args.progress)
        while not stop.is_set():
            service.run(stop, idle_exit=1.0)
            if not sender.is_alive():
                break
        sender.join(2.0)
        bar.close()
        service.finish()
        for _ in range(10):  # a last status and the final event states go out
            service.housekeeping()
            time.sleep(0.1)
    finally:
        if page is not None and args.linger > 0 and not stop.is_set():
            print(f"demo: the page stays up for {args.linger:g} s (Ctrl-C ends)", flush=True)
            stop.wait(args.linger)
        if page is not None:
            page.send_signal(signal.SIGTERM)
            try:
                page.wait(20)
            except subprocess.TimeoutExpired:
                page.kill()
            page_txt.close()
        if watcher is not None:
            time.sleep(1.0)
            watcher.send_signal(signal.SIGTERM)
            try:
                watcher.wait(20)
            except subprocess.TimeoutExpired:
                watcher.kill()
            watch_txt.close()
        service.close()
        tx.shutdown()
        restore_logging()
    print(story(service, scenario, result))
    watched(out / "demo-watch.sqlite", scenario, result)
    print(f"demo: outputs in {out}/ (demo-map.png, demo-events.geojson, demo-events.csv, demo-service.log, "
          "demo-watch.txt, demo-page.txt, *.sqlite)")
    return 0


def _log_to_file(path: Path):
    """Send the service's log to ``path``; the terminal keeps warnings and errors only (so the story
    is not interleaved with INFO lines). Returns a function that undoes it."""
    root = logging.getLogger()
    handler = logging.FileHandler(path, mode="w", encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    saved = [(h, h.level) for h in root.handlers]
    for h, level in saved:
        h.setLevel(max(level, logging.WARNING))
    root.addHandler(handler)

    def restore() -> None:
        root.removeHandler(handler)
        handler.close()
        for h, level in saved:
            h.setLevel(level)

    return restore


class _PlayProgress:
    """A progress bar of the frames the service has taken in (a terminal, or ``--progress``)."""

    def __init__(self, service, total: int, show: bool | None) -> None:
        self._stop = threading.Event()
        self._thread = None
        if not (sys.stderr.isatty() if show is None else show) or total == 0:
            return
        from tqdm import tqdm

        self._bar = tqdm(total=total, desc="demo: frames through the service", unit="frame", leave=False,
                         file=sys.stderr)
        self._thread = threading.Thread(target=self._run, args=(service,), daemon=True)
        self._thread.start()

    def _run(self, service) -> None:
        while not self._stop.wait(0.5):
            self._bar.n = min(service.frames, self._bar.total)
            self._bar.refresh()

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(2.0)
            self._bar.n = self._bar.total
            self._bar.close()


def _clock(t: float | None) -> str:
    """Local wall-clock time of an epoch instant, to the tenth of a second."""
    if t is None:
        return "--:--:--.-"
    return datetime.fromtimestamp(t).astimezone().strftime("%H:%M:%S.%f")[:10]


class LineRef:
    """Positions along the line from the simulation: km of the train's centre at a time, the time
    it passes a km, and the lat/lon of a km (the simulator's own route)."""

    def __init__(self, scenario, result) -> None:
        from edge.sim.gnss import Route

        self.t0 = float(scenario.start_time)
        self.t_rel = np.asarray(result.motion.t, dtype=float)
        self.x = np.maximum.accumulate(np.asarray(result.motion.x, dtype=float))  # the train only moves on
        r = scenario.route
        self.route = (Route(r.polyline) if r.polyline else
                      Route.straightish(tuple(r.start), r.heading,
                                        max(60_000.0, scenario.x0 + scenario.distance_covered() + 1000.0)))

    def km_at(self, t: float | None) -> float | None:
        return None if t is None else float(np.interp(t - self.t0, self.t_rel, self.x)) / 1000.0

    def time_at(self, x_m: float) -> float:
        return self.t0 + float(np.interp(x_m, self.x, self.t_rel))

    def latlon(self, x_m: float) -> tuple[float, float]:
        lat, lon, _ = self.route.position(x_m)
        return float(lat[0]), float(lon[0])


def _where(km: float | None, lat: float | None, lon: float | None) -> str:
    k = "   -    " if km is None else f"{km:7.3f} km"
    return f"{k}  ({_f(lat, 5)}, {_f(lon, 5)})"


def _events(service) -> list[dict]:
    """The last state of each event, once (the service keeps every state it published)."""
    last: dict[str, dict] = {}
    for d in service.events_emitted:
        last[d["event_id"]] = d
    return sorted(last.values(), key=lambda d: d.get("start_time") or 0.0)


def story(service, scenario, result) -> str:
    """The demo's one time-ordered story (see the module docstring)."""
    line = LineRef(scenario, result)
    patches = list(getattr(getattr(scenario, "adhesion", None), "patches", []) or [])
    events = _events(service)
    rows: list[tuple[float, int, str]] = []
    t_start, t_end = line.t0, line.t0 + float(line.t_rel[-1])
    rows.append((t_start, 0, f"{_where(line.km_at(t_start), *line.latlon(line.x[0]))}  run starts, "
                             f"{float(np.asarray(result.motion.speed)[0]) * 3.6:.0f} km/h"))
    for i, p in enumerate(patches, start=1):
        for x, what in ((p.start, "begins"), (p.start + p.length, "ends")):
            if line.x[0] <= x <= line.x[-1]:
                where = _where(x / 1000.0, *line.latlon(x))
                rows.append((line.time_at(x), 1, f"{where}  true patch {i} {what} (mu {p.mu:g})"))
    for d in events:
        sp, ep = d.get("start_position") or {}, d.get("end_position") or {}
        where = _where(line.km_at(d["start_time"]), sp.get("lat"), sp.get("lon"))
        rows.append((d["start_time"], 2, f"{where}  event {d['event_id']} opens: {d['adhesion_class']}, "
                                         f"wheelsets {d.get('wheelsets')}"))
        if d["state"] == "closed" and d.get("end_time") is not None:
            where = _where(line.km_at(d["end_time"]), ep.get("lat"), ep.get("lon"))
            rows.append((d["end_time"], 3, f"{where}  event {d['event_id']} closes: worst mu "
                                           f"{_f(d.get('worst_mu'))}, {d.get('distance', 0):.0f} m"))
    rows.append((t_end, 9, f"{_where(line.km_at(t_end), *line.latlon(line.x[-1]))}  run ends"))
    tz = datetime.fromtimestamp(t_start).astimezone().strftime("%Z")
    pub = service.publisher.counters if service.publisher is not None else {}
    out = ["", "==== demo summary ====",
           f"{service.frames} frames, {service.estimates} estimates ({pub.get('estimates', 0)} published), "
           f"{len(events)} low-adhesion event(s) ({pub.get('events', 0)} event states published)",
           "", f"the run, in order (local time {tz}; km along the line of the train's centre; lat/lon):"]
    out += [f"  {_clock(t)}  {text}" for t, _, text in sorted(rows, key=lambda r: (r[0], r[1]))]
    out += ["", "detected beside true:"]
    out += _compare(line, patches, events)
    out += ["", "wheelsets at the end:"]
    out += _readings(service)
    return "\n".join(out)


def _compare(line: LineRef, patches, events: list[dict]) -> list[str]:
    spans = []
    for d in events:
        a = line.km_at(d.get("start_time"))
        b = line.km_at(d.get("end_time")) if d.get("end_time") is not None else a
        spans.append((a, b, d))
    used: set[str] = set()
    out = []
    for i, p in enumerate(patches, start=1):
        a, b = p.start / 1000.0, (p.start + p.length) / 1000.0
        hits = [s for s in spans if s[0] is not None and s[0] <= b + 0.2 and s[1] >= a]
        head = f"  true patch {i}: km {a:.3f}-{b:.3f} (mu {p.mu:g})"
        if not hits:
            end_km = float(line.x[-1]) / 1000.0
            if a >= end_km:
                out.append(f"{head}  |  beyond the end of the run (km {end_km:.3f})")
            elif b > end_km:
                out.append(f"{head}  |  no event yet: the run ends {1000 * (end_km - a):.0f} m into it")
            else:
                out.append(f"{head}  |  not detected")
        for s in hits:
            used.add(s[2]["event_id"])
            d = s[2]
            out.append(f"{head}  |  event {d['event_id']}: km {s[0]:.3f}-{s[1]:.3f}, {d['adhesion_class']}, "
                       f"worst mu {_f(d.get('worst_mu'))}; opened {1000 * (s[0] - a):+.0f} m from the patch "
                       f"start, closed {1000 * (s[1] - b):+.0f} m from its end")
    for s in spans:
        if s[2]["event_id"] not in used:
            out.append(f"  no true patch  |  event {s[2]['event_id']}: km {_f(s[0])}-{_f(s[1])}, "
                       f"{s[2]['adhesion_class']}")
    return out or ["  (no true patch in this scenario, no event)"]


def _readings(service) -> list[str]:
    """Each wheelset's last class and mu; where the class is not what mu alone gives, why."""
    clf = getattr(getattr(getattr(service, "pipeline", None), "estimator", None), "classifier", None)
    out = []
    for ws, e in sorted(service.last_estimates.items()):
        mu = None if e.mu is None or not math.isfinite(e.mu) else float(e.mu)
        cls = e.adhesion_class.value
        text = f"  ws{ws}: {cls}, mu {_f(mu)}"
        if clf is not None and mu is not None:
            by_mu = "very_low" if mu < clf.very_low else "low" if mu < clf.low else "dry"
            if by_mu != cls:
                if "LOW_EXCITATION" in e.as_dict().get("quality_flags", []):
                    text += " -- too little creepage to tell low from very low: the safe side"
                else:
                    text += f" -- (mu alone reads {by_mu})"
        out.append(text)
    return out or ["  (no estimate)"]


def _f(x, nd: int = 3) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def watched(db_path: Path, scenario, result) -> None:
    """What reached the control centre over Zenoh (the watcher's own store), and the map from it."""
    if not db_path.exists():
        return
    from edge.wayside.export import TruePatch, export_map
    from edge.wayside.watch import WatchDB

    text = db_path.with_name("demo-watch.txt")
    if text.exists():
        for row in text.read_text(encoding="utf-8", errors="replace").splitlines():
            if row.startswith("VEHICLE "):
                print(f"control centre: {row}")
    line = LineRef(scenario, result)
    patches = [
        TruePatch(line.latlon(p.start), line.latlon(p.start + p.length), f"true mu {p.mu:g}")
        for p in getattr(getattr(scenario, "adhesion", None), "patches", []) or []
    ]
    db = WatchDB(db_path)
    try:
        events = db.events()
        n_est = db.db.execute("SELECT COUNT(*) FROM estimates").fetchone()[0]
        export_map(db, db_path.with_name("demo-map.png"), title=f"adhesion-edge demo: {scenario.name}",
                   patches=patches)
    finally:
        db.close()
    print(f"watcher received {n_est} estimates and {len(events)} event(s) over Zenoh:")
    for e in events:
        sp = e.get("start_position") or {}
        print(f"  {_clock(e.get('start_time'))}  {e['event_id']} {e['state']} {e.get('adhesion_class')} at "
              f"{_where(line.km_at(e.get('start_time')), sp.get('lat'), sp.get('lon'))} fix {sp.get('fix')}")
