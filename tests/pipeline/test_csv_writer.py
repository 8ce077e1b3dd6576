"""The replay CSV writer's direct formatting against ``csv.writer`` of the documented fields
(``edge.commands.replay._fmt``): the same bytes for every kind of value an estimate can carry, on the
Python path and on the compiled row formatter (``csv_rows``, edge/kernels/src/csvrows.c)."""

from __future__ import annotations

import csv
import enum
import io
import math
import os

import numpy as np
import pytest

import edge.kernels as kernels
from edge.commands.replay import COLUMNS, CsvWriter, _fmt
from edge.records import AdhesionClass, AdhesionEstimate, Quality

FLOATS = (
    "t",
    "lateral_force",
    "yaw_moment",
    "lateral_force_rms",
    "yaw_moment_rms",
    "measure",
    "mu",
    "confidence",
    "speed",
)


def _reference(estimates) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(COLUMNS)
    for e in estimates:
        q = int(e.quality)
        w.writerow(
            [
                _fmt(e.t),
                e.wheelset,
                _fmt(e.lateral_force),
                _fmt(e.yaw_moment),
                _fmt(e.lateral_force_rms),
                _fmt(e.yaw_moment_rms),
                _fmt(e.measure),
                _fmt(e.mu),
                e.adhesion_class.value,
                _fmt(e.confidence),
                q,
                "|".join(f.name for f in Quality if f and (q & f)),
                _fmt(e.speed),
            ]
        )
    return buf.getvalue()


def _estimates(rng: np.random.Generator, n: int) -> list[AdhesionEstimate]:
    special = [math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1e308, 1765000000.005, 0.1 + 0.2]
    bits = [int(b) for b in Quality if b]
    out = []
    for k in range(n):
        vals = {}
        for name in FLOATS:
            x = (
                rng.choice(special)
                if rng.random() < 0.2
                else float(rng.normal(0, 10.0 ** rng.integers(-3, 9)))
            )
            vals[name] = float(x)
        if k % 17 == 0:
            vals["mu"] = np.float64(vals["mu"])  # a numpy float: the generic path
        if k % 23 == 0:
            vals["speed"] = 7  # an int where a float is expected: the generic path
        q = 0
        for b in bits:
            if rng.random() < 0.2:
                q |= b
        out.append(
            AdhesionEstimate(
                wheelset=int(rng.integers(1, 5)),
                adhesion_class=list(AdhesionClass)[k % 4],
                quality=Quality(q) if k % 5 == 0 else q,
                **vals,
            )
        )
    return out


@pytest.fixture(params=[False, True], ids=["python", "compiled"])
def compiled(request) -> bool:
    """Both writers; the compiled one skips without a build (fails under ADHESION_EDGE_KERNELS=compiled)."""
    if request.param:
        request.getfixturevalue("compiled_only")
    return request.param


@pytest.fixture
def compiled_only() -> None:
    lib, why = kernels._load()
    if lib is None:
        if os.environ.get(kernels.ENV, "").strip().lower() == "compiled":
            pytest.fail(why)
        pytest.skip(why)


def _written(tmp_path, estimates, compiled: bool, batch: int = 257) -> str:
    path = tmp_path / f"out-{compiled}.csv"
    w = CsvWriter(path, compiled=compiled)
    for a in range(0, len(estimates), batch):
        w.write(estimates[a : a + batch])
    w.close()
    assert w.rows == len(estimates)
    return path.read_bytes().decode("utf-8")


def _plain(**over) -> AdhesionEstimate:
    vals = dict.fromkeys(FLOATS, 1.5)
    vals.update(over)
    vals.setdefault("wheelset", 1)
    vals.setdefault("adhesion_class", AdhesionClass.DRY)
    vals.setdefault("quality", 0)
    return AdhesionEstimate(**vals)


def test_repeated_values_keep_their_own_text(tmp_path, compiled):
    # the compiled writer reuses a column's text while the value's bits repeat: -0.0 / 0.0, NaN
    # between equal values, and a value that differs in its last bit must each be written afresh
    x = 0.1 + 0.2
    seq = [0.0, -0.0, -0.0, 0.0, math.nan, 0.0, x, x, math.nextafter(x, 1.0), x]
    seq += [math.inf, math.inf, -math.inf]
    est = [_plain(t=v, mu=v, speed=seq[-1 - k], wheelset=1 + k % 4) for k, v in enumerate(seq)]
    assert _written(tmp_path, est, compiled, batch=len(est)) == _reference(est)


class _OddClass(enum.Enum):
    QUOTED = 'lo,w "wet"'  # a class text csv.writer must quote


def test_rows_left_to_python_in_the_middle_of_a_batch(tmp_path, compiled):
    est = [
        _plain(t=1.0),
        _plain(t=2.0, wheelset=2**70),  # beyond a C long long
        _plain(t=3.0),
        _plain(t=4.0, wheelset=True),  # a bool is not an int here (csv.writer writes True)
        _plain(t=5.0, lateral_force=np.float64(2.5)),
        _plain(t=6.0, adhesion_class=_OddClass.QUOTED, quality=int(Quality.WARMUP)),
        _plain(t=7.0, adhesion_class=_OddClass.QUOTED, quality=int(Quality.WARMUP)),
        _plain(t=8.0, quality=Quality.RESET),
        _plain(t=9.0, quality=int(Quality.RESET | Quality.NO_SPEED)),
        _plain(t=10.0, quality=int(Quality.RESET | Quality.NO_SPEED)),
    ]
    assert _written(tmp_path, est, compiled, batch=len(est)) == _reference(est)


def test_compiled_rows_stop_where_python_must_take_over(compiled_only):
    fn = kernels.extension("csv_rows")
    est = [_plain(t=1.0), _plain(t=2.0), _plain(t=3.0, speed=3), _plain(t=4.0)]
    key = (AdhesionClass.DRY, 0)
    assert fn(est, 0, {}) == ("", 0)  # the (class, bits) text not cached yet
    tails = {key: ("dry", "0,")}
    text, stop = fn(est, 0, tails)
    row = ",1,1.5,1.5,1.5,1.5,1.5,1.5,dry,1.5,0,,1.5\r\n"
    assert (text, stop) == ("1.0" + row + "2.0" + row, 2)
    assert fn(est, 3, tails) == ("4.0" + row, 4)
    assert fn(est, 4, tails) == ("", 4)
    assert fn([object()], 0, tails) == ("", 0)  # no such attributes: Python's writer names them
    with pytest.raises(TypeError):
        fn(tuple(est), 0, tails)
    with pytest.raises(ValueError):
        fn(est, -1, tails)


def test_replayed_estimates_write_the_same_bytes(tmp_path, compiled):
    from edge.bench.fuzz import clean_log
    from edge.bench.replay import write_log
    from edge.config import load_config
    from edge.pipeline import replay

    _, frames = clean_log(4.0)  # the simulator's bus, written by python-can's candump writer
    log = tmp_path / "run.log"
    write_log(frames, log)
    est: list = []
    replay(log, load_config(), on_estimates=est.extend)
    assert len(est) > 100
    assert _written(tmp_path, est, compiled, batch=97) == _reference(est)


def test_direct_rows_are_the_bytes_csv_writer_gives(tmp_path, compiled):
    rng = np.random.default_rng(3)
    est = _estimates(rng, 3000)
    path = tmp_path / "out.csv"
    w = CsvWriter(path, compiled=compiled)
    for a in range(0, len(est), 257):
        w.write(est[a : a + 257])
    w.write([])
    w.close()
    assert w.rows == len(est)
    assert path.read_bytes().decode("utf-8") == _reference(est)

