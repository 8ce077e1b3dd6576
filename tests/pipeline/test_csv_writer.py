"""The replay CSV writer's direct formatting against ``csv.writer`` of the documented fields
(``edge.commands.replay._fmt``): the same bytes for every kind of value an estimate can carry."""

from __future__ import annotations

import csv
import io
import math

import numpy as np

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


def test_direct_rows_are_the_bytes_csv_writer_gives(tmp_path):
    rng = np.random.default_rng(3)
    est = _estimates(rng, 3000)
    path = tmp_path / "out.csv"
    w = CsvWriter(path)
    for a in range(0, len(est), 257):
        w.write(est[a : a + 257])
    w.write([])
    w.close()
    assert w.rows == len(est)
    assert path.read_bytes().decode("utf-8") == _reference(est)
