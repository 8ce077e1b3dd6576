"""``adhesion-edge replay LOG --config CFG --out estimates.csv``: run the pipeline over a log.

CSV columns (one row per wheelset per output instant):

``t`` frame time of the tick, s (epoch) | ``wheelset`` 1..4 | ``lateral_force`` F_FF, N |
``yaw_moment`` M_FF, N m | ``lateral_force_rms``, ``yaw_moment_rms`` windowed RMS |
``measure`` the normalised quantity fed to the look-up | ``mu`` estimated adhesion (empty = n/a) |
``adhesion_class`` dry/low/very_low/unknown | ``confidence`` 0..1 | ``quality`` Quality bits
(integer) | ``quality_flags`` the same bits by name, ``|``-separated | ``speed`` m/s used.

``--jsonl`` writes the same records as JSON lines (``AdhesionEstimate.as_dict()``). At the end the
decoder's counters (accepted and every rejection reason per node) are printed. Output folders are
created. Exit status: 0 when the log was read whole; 1 when no frame could be read (an empty or a
foreign file) or the log is damaged (a cut file, a malformed line or object: the estimates of the
frames read are still written, and the first damage is named with its line or object number).
A progress bar runs on a terminal (``--progress``/``--no-progress`` force it).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import math
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from edge.config import load_config
from edge.decode import dbc_cache
from edge.errors import SourceError
from edge.estimate import design_cache
from edge.pipeline import replay

COLUMNS = (
    "t",
    "wheelset",
    "lateral_force",
    "yaw_moment",
    "lateral_force_rms",
    "yaw_moment_rms",
    "measure",
    "mu",
    "adhesion_class",
    "confidence",
    "quality",
    "quality_flags",
    "speed",
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", metavar="LOG", help="recorded CAN log (.log candump -L, .asc, .blf)")
    parser.add_argument("--config", default=None, help="service config YAML (default: the embedded one)")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key"
    )
    parser.add_argument("--out", default="estimates.csv", help="CSV output (default: estimates.csv)")
    parser.add_argument("--jsonl", default=None, help="also write JSON lines here")
    parser.add_argument("--per-frame", action="store_true", help="use the per-frame reference path")
    parser.add_argument("--pace", choices=("fast", "recorded"), default="fast", help="replay pace")
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return v


def _csv_field(text: str) -> str:
    """``text`` as ``csv.writer`` writes it among other fields (quoted when it must be)."""
    buf = io.StringIO()
    csv.writer(buf).writerow([text, ""])
    return buf.getvalue()[:-3]  # (the trailing empty field and the line end)


class CsvWriter:
    """The CSV of estimates, written as they come (``write`` batch by batch, then ``close``).

    The usual row (every float field a ``float``, the wheelset and the quality bits ``int``) is
    formatted directly, as ``csv.writer`` would write :func:`_fmt` of its fields (a float's ``repr``,
    empty for NaN; the class and flag names quoted when they must be, looked up once per value);
    any other row goes through ``csv.writer`` itself. The bytes are the same either way. With the
    compiled kernels (``compiled``, as :func:`edge.kernels.wanted`) the usual rows are formatted by
    one C call per batch (``csv_rows``, edge/kernels/src/csvrows.c), each float by the function
    ``float.__repr__`` calls; a row it cannot take comes back to the Python code here."""

    def __init__(self, path: str | Path, compiled: bool | None = None) -> None:
        from edge import kernels

        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(path, "w", newline="", encoding="utf-8")  # noqa: SIM115 - closed in close()
        self._w = csv.writer(self._fh)
        self._w.writerow(COLUMNS)
        self._flags: dict[int, str] = {}  # quality bits -> names, once per distinct value (as as_dict)
        self._text: dict[tuple[Any, int], tuple[str, str]] = {}  # (class, quality bits) -> their CSV fields
        # the compiled row formatter (edge/kernels/src/csvrows.c): the same bytes, floats by the
        # function float.__repr__ calls
        self._rows_fn = kernels.extension("csv_rows") if kernels.wanted(compiled) else None
        self.rows = 0

    def _names(self, q: int) -> str:
        from edge.records import Quality

        names = self._flags.get(q)
        if names is None:
            names = self._flags[q] = "|".join(f.name for f in Quality if f and (q & f))
        return names

    def write(self, estimates: list) -> None:
        fn = self._rows_fn
        if fn is None:
            self._fh.write(self._lines(estimates))
        else:
            if type(estimates) is not list:
                estimates = list(estimates)
            start, n, parts = 0, len(estimates), []
            while start < n:
                text, stop = fn(estimates, start, self._text)
                parts.append(text)
                if stop < n:  # a row it leaves to Python (this also caches a new class/bits pair)
                    parts.append(self._lines(estimates[stop : stop + 1]))
                start = stop + 1
            self._fh.write("".join(parts))
        self.rows += len(estimates)

    def _lines(self, estimates: list) -> str:
        text, rows, r = self._text, [], repr
        for e in estimates:
            t, lf, ym, lfr, ymr, me, mu, conf, sp = (
                e.t, e.lateral_force, e.yaw_moment, e.lateral_force_rms, e.yaw_moment_rms, e.measure,
                e.mu, e.confidence, e.speed,
            )
            q, ws = e.quality, e.wheelset
            if not (
                type(t) is type(lf) is type(ym) is type(lfr) is type(ymr) is type(me) is type(mu)
                is type(conf) is type(sp) is float and type(q) is type(ws) is int
            ):
                rows.append(self._row(e))
                continue
            tail = text.get((e.adhesion_class, q))
            if tail is None:
                cls = _csv_field(e.adhesion_class.value)
                tail = text[(e.adhesion_class, q)] = (cls, f"{q},{_csv_field(self._names(q))}")
            rows.append(
                f"{r(t) if t == t else ''},{ws},{r(lf) if lf == lf else ''},{r(ym) if ym == ym else ''},"
                f"{r(lfr) if lfr == lfr else ''},{r(ymr) if ymr == ymr else ''},{r(me) if me == me else ''},"
                f"{r(mu) if mu == mu else ''},{tail[0]},{r(conf) if conf == conf else ''},{tail[1]},"
                f"{r(sp) if sp == sp else ''}\r\n"
            )
        return "".join(rows)

    def _row(self, e: Any) -> str:
        """One estimate's line through ``csv.writer`` (the fields as :func:`_fmt` gives them)."""
        q = int(e.quality)
        buf = io.StringIO()
        csv.writer(buf).writerow(
            [
                _fmt(e.t), e.wheelset, _fmt(e.lateral_force), _fmt(e.yaw_moment), _fmt(e.lateral_force_rms),
                _fmt(e.yaw_moment_rms), _fmt(e.measure), _fmt(e.mu), e.adhesion_class.value,
                _fmt(e.confidence), q, self._names(q), _fmt(e.speed),
            ]
        )
        return buf.getvalue()

    def close(self) -> None:
        self._fh.close()


class JsonlWriter:
    """JSON lines of estimates (``AdhesionEstimate.as_dict()``), written as they come."""

    def __init__(self, path: str | Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(path, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def write(self, estimates: list) -> None:
        for e in estimates:
            d = e.as_dict()
            self._fh.write(
                json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()})
            )
            self._fh.write("\n")

    def close(self) -> None:
        self._fh.close()


def write_csv(estimates: list, path: str | Path) -> None:
    w = CsvWriter(path)
    try:
        w.write(estimates)
    finally:
        w.close()


def write_jsonl(estimates: list, path: str | Path) -> None:
    w = JsonlWriter(path)
    try:
        w.write(estimates)
    finally:
        w.close()


def summary(stats: dict[str, Any]) -> str:
    dec = stats["decoder"]
    read = stats["read"]
    lines = [
        f"path {stats['path']}: {stats['frames']} frames, {stats['ticks']} ticks, "
        f"{stats['estimates']} estimates",
        f"read errors {read.get('read_errors', 0)}, malformed lines {read.get('malformed', 0)}"
        + (f" ({read['error']})" if read.get("error") else ""),
        f"unknown id {dec['unknown_id']}, error frames {dec['error_frame']}, "
        f"remote frames {dec['remote_frame']}",
    ]
    for name, c in dec["nodes"].items():
        bad = {
            k: v
            for k, v in c.items()
            if isinstance(v, int) and not isinstance(v, bool) and v and k != "accepted"
        }
        text = ", ".join(f"{k} {v}" for k, v in bad.items()) or "clean"
        lines.append(f"  {name}: accepted {c['accepted']}; {text}" + ("; SILENT" if c.get("silent") else ""))
    al = stats["aligner"]
    lines.append("aligner: " + ", ".join(f"{k} {v}" for k, v in al.items()))
    return "\n".join(lines)


M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


def keep_freed_heap(trim: int = 256 << 20, mmap: int = 64 << 20) -> bool:
    """Ask glibc's allocator to keep freed memory for reuse (``mallopt``): each chunk of a replay
    allocates arrays of hundreds of kB, which glibc would otherwise map and unmap, or trim, each
    time, so the next chunk takes its pages afresh (page faults: a fifth of the 600 s replay's CPU).
    Not done when ``GLIBC_TUNABLES`` or ``MALLOC_*_`` already set the allocator, or on another C
    library. True when applied. See docs/performance-kernels.md."""
    import ctypes
    import os

    if "glibc.malloc." in os.environ.get("GLIBC_TUNABLES", "") or any(
        k.startswith("MALLOC_") and k.endswith("_") for k in os.environ
    ):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_TRIM_THRESHOLD, trim)) and bool(mallopt(M_MMAP_THRESHOLD, mmap))


def run(args: argparse.Namespace) -> int:
    keep_freed_heap()
    cfg = load_config(args.config, args.set)
    design_cache.configure_from(cfg)  # the estimator's design from the cache: no scipy.linalg import
    dbc_cache.configure_from(cfg)  # the decoder's DBC layout from the cache: no cantools import
    if not Path(args.log).is_file():
        raise SourceError(f"{args.log}: log file not found")
    # SIGINT/SIGTERM stop a replay cleanly (between chunks or frames): what was estimated so far is written
    stop = threading.Event()
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        # not in the main thread (e.g. called from a test harness) there are no handlers
        with contextlib.suppress(ValueError):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    show = sys.stderr.isatty() if args.progress is None else args.progress
    bar = _progress_bar(args.log, show)
    # the estimates go to the files as they are made (a long log needs no memory for them); the
    # files are written to temporary names and moved into place only when something was read
    out_tmp = Path(str(args.out) + ".part")
    writers = [CsvWriter(out_tmp)]
    jsonl_tmp = Path(str(args.jsonl) + ".part") if args.jsonl else None
    if jsonl_tmp is not None:
        writers.append(JsonlWriter(jsonl_tmp))

    def sink(estimates: list) -> None:
        for w in writers:
            w.write(estimates)

    try:
        result = replay(
            args.log, cfg, batch=not args.per_frame, pace=args.pace, stop=stop,
            progress=bar.step if bar else None, on_estimates=sink,
        )
    except BaseException:
        for w in writers:
            w.close()
        out_tmp.unlink(missing_ok=True)
        if jsonl_tmp is not None:
            jsonl_tmp.unlink(missing_ok=True)
        raise
    finally:
        if bar is not None:
            bar.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    for w in writers:
        w.close()
    read = result.stats["read"]
    if result.stats["frames"] == 0:
        out_tmp.unlink(missing_ok=True)
        if jsonl_tmp is not None:
            jsonl_tmp.unlink(missing_ok=True)
        detail = f": {read['error']}" if read.get("error") else " (empty, or not a candump -L/ASC/BLF log)"
        raise SourceError(f"{args.log}: no frame read{detail}; nothing written")
    out_tmp.replace(args.out)
    if jsonl_tmp is not None:
        jsonl_tmp.replace(args.jsonl)
    print(summary(result.stats))
    print(
        f"wrote {writers[0].rows} estimates to {args.out}"
        + (f" and {args.jsonl}" if args.jsonl else "")
    )
    if stop.is_set():
        print("interrupted: the output covers the frames replayed before the signal")
    sys.stdout.flush()
    if stop.is_set():
        return 130
    if read.get("read_errors") or read.get("malformed"):
        more = read.get("malformed", 0) + read.get("read_errors", 0) - 1
        print(
            f"error: {read['error']}" + (f" (and {more} more)" if more > 0 else "")
            + f"; the output covers the {result.stats['frames']} frames read",
            file=sys.stderr,
        )
        return 1
    return 0


class _Bar:
    """A tqdm bar fed by :func:`edge.pipeline.replay`'s ``progress(done, total)``."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar

    def step(self, done: int, total: int | None) -> None:
        if total is not None and self.bar.total != total:
            self.bar.total = total
            self.bar.unit = "tick"
        self.bar.n = done
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


def _progress_bar(log: str, show: bool) -> _Bar | None:
    if not show:
        return None
    from tqdm import tqdm

    return _Bar(tqdm(desc=f"replay {Path(log).name}", unit="frame", leave=False, file=sys.stderr))
