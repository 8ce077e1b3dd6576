"""Start-up as whole processes, one tree against another, alternately: the service to its first frame
read, and ``adhesion-edge replay`` of a short and a long log.

    python -m edge.bench startup                                     # this tree, 3 rounds, 60 s log
    python edge/bench/startup.py run [--tree DIR ...] [--rounds N] [--short LOG] [--long LOG]
                                     [--log NAME=LOG ...] [--cpu K] [--bytecode as-is|source|compiled]

Each measurement is a fresh ``python`` process with ``OPENBLAS_NUM_THREADS=1`` and
``PYTHONDONTWRITEBYTECODE=1``, pinned to one CPU (``--cpu``, default 0); the trees are taken in turn
in every round, so a change of the machine's load hits all of them alike; the load average is
printed with every round and the medians at the end.

*service*: ``EdgeService`` on a virtual bus with Zenoh on loopback, as ``adhesion-edge run`` builds
it, timed from the shell's clock at exec (passed in) to two instants: **bus open**, when the service's
bus is open (from then on every frame sent is kept: the kernel socket, or python-can's virtual
channel, queues it for the reader thread; ``edge.sources.bus.open_bus`` returning), and **ready**,
when ``start()`` has returned and the frame source has been asked for its first frame (the figure of
``edge/bench/_compare.py start``), each also as the process's CPU time (from exec; on a loaded
machine the wall time mostly measures the other processes). *replay*: ``adhesion-edge replay LOG``
of the tree (through ``_compare.py cli``), wall time, user + system CPU and peak RSS of that process
(``os.wait4``); the real-time factor is the log's span over the wall (or the CPU) time.

``--bytecode``: ``as-is`` leaves the trees' ``__pycache__`` as they are; ``source`` removes the
``__pycache__`` folders under each tree's ``edge/`` first (every start compiles the project's
modules, as an editable install run with ``PYTHONDONTWRITEBYTECODE`` does); ``compiled`` runs
``compileall`` on them first (as a wheel install does). Installed libraries keep their bytecode.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve()


def _use_tree(tree: str | None) -> None:
    if tree:
        sys.meta_path[:] = [
            f
            for f in sys.meta_path
            if "editable" not in (type(f).__name__ + getattr(f, "__name__", "")).lower()
        ]
        sys.path.insert(0, str(Path(tree).resolve()))


def child_service(t_exec: float) -> dict:
    """In the measured process: the service started on a virtual bus; seconds from exec."""
    import edge.sources.bus as bus_module

    opened: list[float] = []
    open_bus = bus_module.open_bus

    def timed_open_bus(*args, **kwargs):
        bus = open_bus(*args, **kwargs)
        if not opened:
            opened.extend((time.time() - t_exec, time.process_time()))
        return bus

    bus_module.open_bus = timed_open_bus
    from edge.config import load_config
    from edge.service import EdgeService

    store = Path(tempfile.gettempdir()) / f"adhesion-startup-{os.getpid()}.sqlite"
    cfg = load_config(None, ["can.interface=virtual", f"can.channel=startup-{os.getpid()}"])
    svc = EdgeService(cfg, zenoh_overrides={"listen/endpoints": '["tcp/127.0.0.1:0"]'}, store_path=store)
    try:
        svc.start()
        svc.source.get(timeout=0.0)
        ready = time.time() - t_exec
        ready_cpu = time.process_time()
    finally:
        svc.close()
        for suffix in ("", "-wal", "-shm"):
            Path(str(store) + suffix).unlink(missing_ok=True)
    return {
        "bus_open_s": round(opened[0], 4) if opened else None,
        "ready_s": round(ready, 4),
        "bus_open_cpu_s": round(opened[1], 4) if opened else None,  # CPU of the process (exec on)
        "ready_cpu_s": round(ready_cpu, 4),
        "scipy_linalg_loaded": "scipy.linalg" in sys.modules,
    }


def _env() -> dict:
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"}


def _pinned(cpu: int):
    def pin() -> None:
        os.sched_setaffinity(0, {cpu})

    return pin


def _run(argv: list[str], cpu: int) -> tuple[float, float, int, str]:
    """Wall s, user + system CPU s, peak RSS (kB) of one process; its stdout."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out:
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.DEVNULL, env=_env(),  # noqa: S603
                                preexec_fn=_pinned(cpu))  # noqa: PLW1509 - only sched_setaffinity
        _, status, ru = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {proc.returncode}: {text[-500:]}")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss, text


def log_span(path: str) -> float:
    """Seconds between the first and the last frame of a candump -L log."""
    with open(path, "rb") as fh:
        first = fh.readline()
        fh.seek(max(0, os.path.getsize(path) - 4096))
        last = fh.read().splitlines()[-1]
    t = [float(line.split(b")")[0].lstrip(b"(")) for line in (first, last)]
    return t[1] - t[0]


def _prepare(tree: Path, bytecode: str) -> None:
    if bytecode == "source":
        for d in (tree / "edge").rglob("__pycache__"):
            shutil.rmtree(d, ignore_errors=True)
    elif bytecode == "compiled":
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(tree / "edge")], check=True,  # noqa: S603
                       stdout=subprocess.DEVNULL)


def measure(trees: list[Path], rounds: int, logs: dict[str, str], cpu: int, bytecode: str) -> dict:
    for tree in trees:
        _prepare(tree, bytecode)
    py = sys.executable
    results: dict[str, dict[str, list]] = {str(t): {} for t in trees}
    spans = {name: log_span(p) for name, p in logs.items()}
    out_dir = Path(tempfile.mkdtemp(prefix="adhesion-startup-"))
    try:
        for tree in trees:  # one untimed start each: the design cache filled, the files in the page cache
            _run([py, str(HERE), "child", "--tree", str(tree), repr(time.time())], cpu)
        for r in range(rounds):
            load = os.getloadavg()[0]
            line = [f"round {r + 1}/{rounds} (load {load:.2f}):"]
            for tree in trees:
                res = results[str(tree)]
                _, _, _, text = _run([py, str(HERE), "child", "--tree", str(tree), repr(time.time())], cpu)
                svc = json.loads(text.strip().splitlines()[-1])
                res.setdefault("service_bus_open_s", []).append(svc["bus_open_s"])
                res.setdefault("service_ready_s", []).append(svc["ready_s"])
                res.setdefault("service_bus_open_cpu_s", []).append(svc["bus_open_cpu_s"])
                res.setdefault("service_ready_cpu_s", []).append(svc["ready_cpu_s"])
                res.setdefault("scipy_linalg_loaded", []).append(svc["scipy_linalg_loaded"])
                part = (f"{tree.name}: bus open {svc['bus_open_s']:.3f} ready {svc['ready_s']:.3f} "
                        f"(CPU {svc['bus_open_cpu_s']:.3f} / {svc['ready_cpu_s']:.3f})")
                for name, log in logs.items():
                    csv_out = out_dir / f"{tree.name}-{name}.csv"
                    cli = [py, str(tree / "edge" / "bench" / "_compare.py"), "cli", "--tree", str(tree), "--"]
                    argv = [*cli, "replay", log, "--out", str(csv_out), "--no-progress"]
                    wall, cpu_s, rss, _ = _run(argv, cpu)
                    res.setdefault(f"replay_{name}_wall_s", []).append(round(wall, 3))
                    res.setdefault(f"replay_{name}_cpu_s", []).append(round(cpu_s, 3))
                    res.setdefault(f"replay_{name}_max_rss_mb", []).append(round(rss / 1024, 1))
                    part += f", replay {name} {wall:.2f} s wall ({spans[name] / wall:.0f}x) {cpu_s:.2f} s CPU"
                line.append(part)
            res_load = results.setdefault("_load", {})
            res_load.setdefault("load_1min", []).append(round(load, 2))
            print(" ".join(line[:1]) + "\n  " + "\n  ".join(line[1:]), flush=True)
        same = {}
        for name in logs:
            blobs = [(out_dir / f"{t.name}-{name}.csv").read_bytes() for t in trees]
            same[name] = all(b == blobs[0] for b in blobs)
    finally:
        shutil.rmtree(out_dir, ignore_errors=True)
    summary: dict = {"bytecode": bytecode, "cpu": cpu, "rounds": rounds, "log_span_s": spans,
                     "csv_identical_across_trees": same, "load_1min": results.pop("_load")["load_1min"]}
    for tree, res in results.items():
        med = {}
        for k, v in res.items():
            if k == "scipy_linalg_loaded":
                med[k] = any(v)
            else:
                med[k] = round(statistics.median(v), 3)
                med[k + "_all"] = v
        for name in logs:
            med[f"replay_{name}_x_real_time_wall"] = round(spans[name] / med[f"replay_{name}_wall_s"], 1)
            med[f"replay_{name}_x_real_time_cpu"] = round(spans[name] / med[f"replay_{name}_cpu_s"], 1)
        summary[tree] = med
    return summary


def _print_summary(s: dict, trees: list[Path]) -> None:
    print(f"medians of {s['rounds']} rounds, bytecode {s['bytecode']}, CPU {s['cpu']}, "
          f"load {min(s['load_1min']):.2f}-{max(s['load_1min']):.2f}:")
    for t in trees:
        m = s[str(t)]
        text = (f"  {t}: service bus open {m['service_bus_open_s']:.3f} s, "
                f"ready {m['service_ready_s']:.3f} s "
                f"(CPU {m['service_bus_open_cpu_s']:.3f} / {m['service_ready_cpu_s']:.3f} s)")
        text += " (scipy.linalg loaded)" if m["scipy_linalg_loaded"] else " (no scipy.linalg)"
        for name, span in s["log_span_s"].items():
            text += (f"; replay {name} ({span:.0f} s) wall {m[f'replay_{name}_wall_s']:.2f} s = "
                     f"{m[f'replay_{name}_x_real_time_wall']:.0f}x, CPU {m[f'replay_{name}_cpu_s']:.2f} s = "
                     f"{m[f'replay_{name}_x_real_time_cpu']:.0f}x, "
                     f"RSS {m[f'replay_{name}_max_rss_mb']:.0f} MB")
        print(text)
    print("  replay CSVs byte-identical across trees: " + ", ".join(
        f"{k} {'yes' if v else 'NO'}" for k, v in s["csv_identical_across_trees"].items()))


def main(argv: list[str] | None = None) -> dict:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["child"]:
        p = argparse.ArgumentParser()
        p.add_argument("--tree", default=None)
        p.add_argument("t_exec", type=float)
        a = p.parse_args(argv[1:])
        _use_tree(a.tree)
        res = child_service(a.t_exec)
        print(json.dumps(res))
        return res
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("cmd", nargs="?", default="run", choices=["run"])
    p.add_argument("--tree", action="append", default=[], help="checkout to measure (repeat)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--short", default=None, help="short candump log (default: a 60 s synthetic one)")
    p.add_argument("--long", default=None, help="long candump log (e.g. the 600 s synthetic one)")
    p.add_argument("--log", action="append", default=[], metavar="NAME=LOG", help="more logs to replay")
    p.add_argument("--cpu", type=int, default=0)
    p.add_argument("--bytecode", choices=["as-is", "source", "compiled"], default="as-is")
    a = p.parse_args(argv[1:] if argv[:1] == ["startup"] else argv)
    trees = [Path(t).resolve() for t in a.tree] or [HERE.parent.parent.parent]
    tmp = None
    logs = {}
    try:
        if a.short is None:
            tmp = Path(tempfile.mkdtemp(prefix="adhesion-startup-log-"))
            a.short = str(tmp / "synth-60.log")
            subprocess.run([sys.executable, "-m", "edge.bench._synthlog", a.short, "60"], check=True,  # noqa: S603
                           stdout=subprocess.DEVNULL, env=_env())
        logs["short"] = a.short
        if a.long:
            logs["long"] = a.long
        for item in a.log:
            name, _, path = item.partition("=")
            logs[name] = path
        s = measure(trees, a.rounds, logs, a.cpu, a.bytecode)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    _print_summary(s, trees)
    return s


if __name__ == "__main__":
    main()
