"""Fleet ingest at fleet scale: 5 000 vehicles x 4 wheelsets x 1 Hz = 20 000 estimates/s.

``live``: the control centre runs in a process of its own, exactly as ``serve`` runs it
(``ControlCentre``: a Zenoh peer listening on TCP loopback, the subscriber callback handing bytes to
``FleetIngest.submit``, one worker thread doing the checks, the track sites and one SQLite
transaction per batch; the web server up as well). Sender processes play the fleet: each owns a
share of the vehicles, every vehicle runs along its own line at 30 m/s and publishes one
schema-valid estimate per wheelset per second on ``rail/bench/<vehicle>/adhesion/<ws>`` (Zenoh peer
session, congestion control BLOCK so nothing is dropped on the way: a slow ingest slows the
senders, which shows in the rate sent), paced in 20 slices a second. The payloads are encoded
before the run (only the slice's timestamp is joined in at send time), so a sender costs little
CPU on the shared cores; the rate each sender achieved is measured and printed.

Printed: the rate sent (all senders, over their sending span), estimates stored, the rate achieved
(stored over first send -> last commit), dropped (queue overflow + sent but never received; must be
0), the ingest process's CPU (its own ``getrusage``: all its threads, Zenoh's included) per
estimate and as % of one core, p50/p99 ingest delay (Zenoh callback -> committed), publish ->
applied p99, the senders' CPU, and the machine's load average (2 cores shared with other jobs).

``capacity``: the CPU per estimate of the same ingest fed from memory (no Zenoh, no pacing, the
sites and vehicles written once per second of data as the live ingest does every
``store_sites_interval``): the core's ceiling, best and median of 3 runs. ``web``: the page API's
response times over HTTP with 50 000 sites and 5 000 vehicles in memory.
Run: ``python -m edge.bench ingest`` (env ``BENCH_INGEST_SECONDS``, ``BENCH_INGEST_VEHICLES``,
``BENCH_INGEST_SENDERS``, ``BENCH_INGEST_PIN=1``: the ingest process on one CPU, the senders on the others).
"""

from __future__ import annotations

import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# one estimate as the vehicle service publishes it; {t} is joined in at send time
ESTIMATE = ('{{"schema":"adhesion-edge/estimate","schema_version":1,"fleet":"bench","vehicle":"veh{v:05d}",'
            '"t":{t},"wheelset":{w},"mu":{mu:.4f},"adhesion_class":"{cls}","confidence":0.9,"quality":0,'
            '"speed":30.0,"position":{{"fix":"3d","lat":{lat:.7f},"lon":{lon:.7f},"fix_age":0.2}}}}')
SLICES = 20  # sends per second


def fleet_estimate(v: int, sec: int, w: int, t: float | str) -> str:
    """Vehicle ``v`` in second ``sec``: on its own line, 30 m/s north; every 7th vehicle sees low
    adhesion in seconds 2 and 3 of every 5."""
    low = (v % 7 == 0) and sec % 5 in (2, 3)
    return ESTIMATE.format(v=v, t=t, w=w, mu=0.06 if low else 0.3, cls="low" if low else "dry",
                           lat=50.0 + (v % 100) * 0.05 + sec * 30.0 / 111320.0, lon=-4.0 + (v // 100) * 0.08)


SENDER = r'''
import json, math, resource, sys, time
import zenoh
from edge.bench.ingest import SLICES, fleet_estimate
port, v0, v1, wheelsets, seconds = (int(a) for a in sys.argv[1:6])
c = zenoh.Config()
c.insert_json5("mode", '"peer"')
c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
c.insert_json5("scouting/multicast/enabled", "false")
c.insert_json5("scouting/gossip/enabled", "false")
s = zenoh.open(c)
pubs = {(v, w): s.declare_publisher(f"rail/bench/veh{v:05d}/adhesion/{w}",
                                    congestion_control=zenoh.CongestionControl.BLOCK)
        for v in range(v0, v1) for w in range(1, wheelsets + 1)}
# every payload encoded now, split around its timestamp: (publisher, head, tail) per slice
per_slice = math.ceil((v1 - v0) / SLICES)
plan = []
for sec in range(seconds):
    for k in range(SLICES):
        items = []
        for v in range(v0 + k * per_slice, min(v1, v0 + (k + 1) * per_slice)):
            for w in range(1, wheelsets + 1):
                head, tail = fleet_estimate(v, sec, w, "@").encode().split(b"@")
                items.append((pubs[(v, w)].put, head, tail))
        plan.append((sec + k / SLICES, items))
deadline = time.monotonic() + 20
probe = pubs[(v0, 1)]
while not probe.matching_status.matching and time.monotonic() < deadline:
    time.sleep(0.01)  # the control centre's subscription has not reached this session yet
print("READY" if probe.matching_status.matching else "NO-SUBSCRIBER", flush=True)
t0 = float(sys.stdin.readline().split()[1])
time.sleep(max(0.0, t0 - time.time()))
r0 = resource.getrusage(resource.RUSAGE_SELF)
n = 0
first = time.time()
for offset, items in plan:
    time.sleep(max(0.0, t0 + offset - time.time()))
    tb = b"%.3f" % time.time()
    for put, head, tail in items:
        put(head + tb + tail)
    n += len(items)
last = time.time()
r1 = resource.getrusage(resource.RUSAGE_SELF)
cpu = r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime
print(json.dumps({"sent": n, "first": first, "last": last, "cpu_s": cpu}), flush=True)
sys.stdin.readline()
s.close()
'''

INGEST = r'''
import json, resource, sys, time
from edge.config import WaysideConfig
from edge.wayside.server import ControlCentre
port, store = int(sys.argv[1]), sys.argv[2]
cc = ControlCentre(WaysideConfig(), connect=[], listen=[f"tcp/127.0.0.1:{port}"], store_url=store,
                   http_port=0).start()
ing = cc.ingest
print("READY", cc.url, flush=True)
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
for line in sys.stdin:
    cmd = line.split()[0]
    if cmd == "mark":
        print(json.dumps({"cpu_s": cpu(), "wall": time.time(), "received": ing.counters["received"],
                          "backlog": ing.backlog(), "idle": ing.idle(), "last_batch": ing.last_batch_at}),
              flush=True)
    elif cmd == "final":
        e2e = sorted(r[0] for r in cc.store.db.execute("SELECT received - t FROM fleet_estimates"))
        print(json.dumps({"counters": dict(ing.counters), "p50": ing.delay_percentile(0.5),
                          "p99": ing.delay_percentile(0.99), "sites": len(ing.sites.sites),
                          "stored": len(e2e),
                          "publish_to_applied_p99": e2e[int(0.99 * (len(e2e) - 1))] if e2e else None}),
              flush=True)
    elif cmd == "bye":
        break
cc.close()
'''

# the Zenoh receive floor: the same session and subscription with a callback that only counts
FLOOR = r'''
import json, resource, sys, time
import zenoh
from edge.wayside.watch import watcher_zenoh_config
port = int(sys.argv[1])
s = zenoh.open(watcher_zenoh_config([], [f"tcp/127.0.0.1:{port}"]))
n = [0, None]
def cb(sample):
    n[0] += 1
    n[1] = time.time()
sub = s.declare_subscriber("rail/**", cb)
print("READY", flush=True)
for line in sys.stdin:
    cmd = line.split()[0]
    r = resource.getrusage(resource.RUSAGE_SELF)
    if cmd == "mark":
        print(json.dumps({"cpu_s": r.ru_utime + r.ru_stime, "wall": time.time(), "received": n[0],
                          "idle": True, "last_batch": n[1]}), flush=True)
    elif cmd == "final":
        print(json.dumps({"counters": {"received": n[0], "dropped": 0}}), flush=True)
    elif cmd == "bye":
        break
sub.undeclare()
s.close()
'''


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def capacity(vehicles: int = 5000, wheelsets: int = 4, seconds: int = 3, repeats: int = 3) -> dict:
    """CPU per estimate of submit + process + SQLite fed from memory (no Zenoh, no pacing), the
    sites and vehicles flushed once per second of data as live: one core's ceiling."""
    from edge.config import WaysideConfig
    from edge.wayside.ingest import FleetIngest
    from edge.wayside.store import SqliteFleetStore

    per_sec = [[(f"rail/bench/veh{v:05d}/adhesion/{w}", fleet_estimate(v, s, w, f"{1.8e9 + s:.3f}").encode())
                for v in range(vehicles) for w in range(1, wheelsets + 1)] for s in range(seconds + 1)]
    runs = []
    for _r in range(repeats):
        tmp = Path(tempfile.mkdtemp(prefix="bench-ingest-"))
        # sites and vehicles flushed below once per second of data (as live), not by the wall clock
        cfg = WaysideConfig(clock="data", queue_max=len(per_sec[0]) + 1, store_sites_interval=1e9)
        ing = FleetIngest(cfg, SqliteFleetStore(tmp / "c.sqlite"))
        cpu, n = 0.0, 0
        for s, msgs in enumerate(per_sec):
            t0 = time.process_time()
            for k, p in msgs:
                ing.submit(k, p)
            while ing.process():
                pass
            ing.flush()
            if s:  # the first second warms the key cache and creates the sites: not counted
                cpu += time.process_time() - t0
                n += len(msgs)
        assert ing.counters["estimates"] == len(per_sec) * len(per_sec[0]) and ing.counters["dropped"] == 0
        ing.store.close()
        runs.append(cpu / n * 1e6)
    best, med = min(runs), statistics.median(runs)
    load = round(os.getloadavg()[0], 2)
    out = {"messages_per_run": n, "runs": repeats, "cpu_us_per_estimate_best": round(best, 2),
           "cpu_us_per_estimate_median": round(med, 2), "one_core_capacity_per_s_best": round(1e6 / best),
           "one_core_capacity_per_s_median": round(1e6 / med), "load_average_1min": load}
    print(f"capacity: {best:.1f} us (best of {repeats}; median {med:.1f}) of CPU per estimate (JSON, schema, "
          f"key check, sites, vehicles, SQLite) -> {1e6 / best:.0f} ({1e6 / med:.0f}) estimates/s on one "
          f"core; load average {load:.1f}", flush=True)
    return out


def web(n_sites: int = 50_000, n_vehicles: int = 5000, repeats: int = 5) -> dict:
    """Page API response times over real HTTP with 50 000 sites and 5 000 vehicles in memory."""
    import statistics
    import urllib.request

    from edge.config import WaysideConfig
    from edge.wayside.server import ControlCentre

    tmp = Path(tempfile.mkdtemp(prefix="bench-web-"))
    cc = ControlCentre(WaysideConfig(clock="data"), connect=[], store_url=str(tmp / "w.sqlite"),
                       http_port=0).start(zenoh_on=False)
    try:
        idx = cc.ingest.sites
        side = int(n_sites ** 0.5) + 1
        k = 0
        for i in range(side):
            for j in range(side):
                if k >= n_sites:
                    break
                cls = "low" if k % 20 == 0 else "very_low" if k % 97 == 0 else "dry"
                idx.observe(f"veh{k % n_vehicles:05d}", 1.8e9 + k * 0.01, 50.0 + i * 250 / 111320.0,
                            -4.0 + j * 400 / 111320.0, cls, 0.1)
                k += 1
        for v in range(n_vehicles):
            cc.ingest.vehicles[f"veh{v:05d}"] = {"fleet": "bench", "t": 1.8e9, "lat": 50.0 + v * 1e-4,
                                                 "lon": -4.0, "class": "dry", "mu": 0.3,
                                                 "received": time.time()}
        base = cc.url
        ext = cc.app.state.view.extent()
        zoom = f"{ext[1]:.5f},{ext[0]:.5f},{ext[1] + 0.05:.5f},{ext[0] + 0.03:.5f}"
        whole = f"{ext[1]:.5f},{ext[0]:.5f},{ext[3]:.5f},{ext[2]:.5f}"
        urls = {"sites_page": "api/sites?hours=all&limit=50",
                "map_whole_network_clustered": f"api/map?hours=all&bbox={whole}",
                "map_zoomed": f"api/map?hours=all&bbox={zoom}", "vehicles": "api/vehicles",
                "rhtt_csv": "api/sites.csv?hours=all", "metrics": "metrics"}
        out = {"sites": len(idx.sites), "vehicles": n_vehicles}
        for name, u in urls.items():
            times, size = [], 0
            for r in range(repeats):
                if name == "sites_page":
                    cc.app.state.view._rank_cache = None  # cold: the 1 s cache would hide the sort
                t0 = time.perf_counter()
                size = len(urllib.request.urlopen(base + u, timeout=60).read())
                times.append(time.perf_counter() - t0)
                del r
            out[f"{name}_ms"] = round(1e3 * statistics.median(times), 1)
            out[f"{name}_bytes"] = size
        print("web: " + ", ".join(f"{k} {v}" for k, v in out.items()), flush=True)
        return out
    finally:
        cc.close()


def main(seconds: float | None = None, vehicles: int | None = None, wheelsets: int = 4) -> dict:
    return {"capacity": capacity(), "live": live(seconds, vehicles, wheelsets),
            "zenoh_floor": floor(seconds, vehicles, wheelsets), "web": web()}


def _drive(child: str, args: list[str], seconds: int, vehicles: int, wheelsets: int, senders: int,
           port: int) -> tuple[list[dict], dict, dict, dict]:
    """Start ``child`` (the receiving process), then the senders; run the fleet once. Returns what
    each sender reports, the child's marks before and after, and its final report."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    sender = SENDER
    if _pinned():
        # BENCH_INGEST_PIN=1: the receiving process (every thread it starts, Zenoh's included) on the
        # first CPU, the senders on the others, so "one core" is one core, not a share of two
        cpus = sorted(os.sched_getaffinity(0))
        child = f"import os; os.sched_setaffinity(0, {{{cpus[0]}}})\n" + child
        sender = f"import os; os.sched_setaffinity(0, {set(cpus[1:]) or {cpus[0]}})\n" + SENDER
    cc = subprocess.Popen([sys.executable, "-c", child, str(port), *args], env=env,
                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(cmd: str) -> dict:
        cc.stdin.write(cmd + "\n")
        cc.stdin.flush()
        return json.loads(cc.stdout.readline())

    pubs = []
    try:
        ready = cc.stdout.readline().split()
        assert ready and ready[0] == "READY", f"the receiving process did not start: {ready}"
        share = -(-vehicles // senders)
        for i in range(senders):
            v0, v1 = i * share, min(vehicles, (i + 1) * share)
            pubs.append(subprocess.Popen([sys.executable, "-c", sender, str(port), str(v0), str(v1),
                                          str(wheelsets), str(seconds)], env=env, stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, text=True))
        for p in pubs:
            line = p.stdout.readline().strip()
            assert line == "READY", f"a sender did not see the subscription: {line!r}"
        start = ask("mark")
        t0 = time.time() + 0.3
        for p in pubs:
            p.stdin.write(f"go {t0}\n")
            p.stdin.flush()
        sent = [json.loads(p.stdout.readline()) for p in pubs]
        total = sum(x["sent"] for x in sent)
        deadline = time.monotonic() + 120
        while True:  # until everything sent has arrived and been committed (or the deadline)
            end = ask("mark")
            if (end["received"] - start["received"] >= total and end["idle"]) or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        final = ask("final")
        cc.stdin.write("bye\n")
        cc.stdin.flush()
        cc.wait(30)
    finally:
        for p in pubs:
            try:
                p.stdin.write("bye\n")
                p.stdin.flush()
            except (BrokenPipeError, ValueError):
                pass
            p.wait(20)
        if cc.poll() is None:
            cc.kill()
    return sent, start, end, final


def _pinned() -> bool:
    return os.environ.get("BENCH_INGEST_PIN", "0") == "1" and len(os.sched_getaffinity(0)) > 1


def _settings(seconds, vehicles, senders) -> tuple[int, int, int]:
    return (int(seconds or os.environ.get("BENCH_INGEST_SECONDS", 10)),
            int(vehicles or os.environ.get("BENCH_INGEST_VEHICLES", 5000)),
            int(senders or os.environ.get("BENCH_INGEST_SENDERS", 2)))


def live(seconds: float | None = None, vehicles: int | None = None, wheelsets: int = 4,
         senders: int | None = None) -> dict:
    seconds, vehicles, senders = _settings(seconds, vehicles, senders)
    tmp = Path(tempfile.mkdtemp(prefix="bench-ingest-"))
    sent, start, end, final = _drive(INGEST, [str(tmp / "fleet.sqlite")], seconds, vehicles, wheelsets,
                                     senders, _free_port())
    total = sum(x["sent"] for x in sent)
    c = final["counters"]
    first, last = min(x["first"] for x in sent), max(x["last"] for x in sent)
    span = max(end["last_batch"], last) - first
    cpu = end["cpu_s"] - start["cpu_s"]
    load = os.getloadavg()
    out = {
        "vehicles": vehicles, "wheelsets": wheelsets, "seconds": seconds, "senders": senders,
        "sent": total, "sent_rate_per_s": round(total / (last - first), 1),
        "senders_cpu_percent_of_one_core": round(100 * sum(x["cpu_s"] for x in sent) / (last - first), 1),
        "received": c["received"], "stored": final["stored"],
        "rate_per_s": round(final["stored"] / span, 1),
        "ingest_cpu_us_per_estimate": round(1e6 * cpu / max(1, final["stored"]), 2),
        "ingest_cpu_percent_of_one_core": round(100 * cpu / (end["wall"] - start["wall"]), 1),
        "ingest_delay_p50_ms": round(1e3 * final["p50"], 2),
        "ingest_delay_p99_ms": round(1e3 * final["p99"], 2),
        "publish_to_applied_p99_ms": round(1e3 * final["publish_to_applied_p99"], 2),
        "drops": c["dropped"] + (total - c["received"]),
        "rejected": sum(v for k, v in c.items() if k.startswith("rejected_")),
        "batches": c["batches"], "sites": final["sites"], "load_average_1min": round(load[0], 2),
        "cores": os.cpu_count(), "ingest_pinned_to_one_cpu": _pinned(),
    }
    print(f"ingest: sent {total} at {out['sent_rate_per_s']:.0f}/s by {senders} sender process(es) "
          f"(their CPU {out['senders_cpu_percent_of_one_core']} % of one core); stored {final['stored']}, "
          f"{out['rate_per_s']:.0f} estimates/s (first send -> last commit); dropped {out['drops']}; "
          f"ingest process CPU {out['ingest_cpu_us_per_estimate']} us/estimate, "
          f"{out['ingest_cpu_percent_of_one_core']} % of one core; ingest delay p50 "
          f"{out['ingest_delay_p50_ms']} ms p99 {out['ingest_delay_p99_ms']} ms; publish->applied p99 "
          f"{out['publish_to_applied_p99_ms']} ms; rejected {out['rejected']}; {out['sites']} sites; "
          f"load average {load[0]:.1f} on {os.cpu_count()} cores"
          f"{'; ingest pinned to one CPU' if _pinned() else ''}", flush=True)
    return out


def floor(seconds: float | None = None, vehicles: int | None = None, wheelsets: int = 4,
          senders: int | None = None) -> dict:
    """The same fleet into a process that only receives (a counting Zenoh callback): the part of the
    ingest process's CPU that is Zenoh's and the Python callback's, not the ingest's."""
    seconds, vehicles, senders = _settings(seconds, vehicles, senders)
    sent, start, end, final = _drive(FLOOR, [], seconds, vehicles, wheelsets, senders, _free_port())
    total = sum(x["sent"] for x in sent)
    cpu = end["cpu_s"] - start["cpu_s"]
    out = {"sent": total, "received": final["counters"]["received"],
           "cpu_us_per_message": round(1e6 * cpu / max(1, final["counters"]["received"]), 2),
           "load_average_1min": round(os.getloadavg()[0], 2)}
    print(f"zenoh floor: a subscriber that only counts: {out['cpu_us_per_message']} us of CPU per message "
          f"({out['received']} of {total}); load average {out['load_average_1min']:.1f}", flush=True)
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
