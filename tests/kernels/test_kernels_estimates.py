"""The fused estimator's rows as AdhesionEstimate objects by one C call (``estimates_from_rows``,
edge/kernels/src/estimates.c) against the Python loop it replaces (``_FusedBlock._estimates``): the
same class, the same ``__dict__`` (keys in order, values of the same types and bits), equal and
hashing alike."""

from __future__ import annotations

import math
import struct
import types

import numpy as np
import pytest

import edge.kernels as kernels
from edge.assess.adhesion import CLASS_CODES
from edge.estimate import vehicle
from edge.records import AdhesionEstimate, Quality


def _python_rows(ef: np.ndarray, ei: np.ndarray, rows: int) -> list:
    fake = types.SimpleNamespace(ef=ef, ei=ei, _rows_fn=None)
    return vehicle._FusedBlock._estimates(fake, rows)


def _bits(v):
    return struct.pack("<d", v) if type(v) is float else v


def _same(a: AdhesionEstimate, b: AdhesionEstimate) -> None:
    assert type(a) is type(b) is AdhesionEstimate
    assert list(vars(a)) == list(vars(b))
    for k in vars(a):
        va, vb = vars(a)[k], vars(b)[k]
        assert type(va) is type(vb), k
        assert _bits(va) == _bits(vb), k
    if not any(isinstance(v, float) and math.isnan(v) for v in vars(a).values()):
        assert a == b and hash(a) == hash(b)


def _rows(rng: np.random.Generator, rows: int) -> tuple[np.ndarray, np.ndarray]:
    special = [math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308]
    ef = rng.normal(0.0, 1e4, 9 * rows)
    pick = rng.random(ef.size) < 0.2
    ef[pick] = rng.choice(special, int(pick.sum()))
    ei = np.empty(3 * rows, dtype=np.int64)
    ei[0::3] = rng.integers(1, 9, rows)
    ei[1::3] = rng.integers(0, len(CLASS_CODES), rows)
    ei[2::3] = rng.integers(0, 1 << 12, rows)
    ei[2::3][::7] = np.iinfo(np.int64).max  # beyond any Quality bit: still an int
    return ef, ei


@pytest.fixture
def rows_fn(compiled):
    if not vehicle._DIRECT_ESTIMATES:
        pytest.skip("AdhesionEstimate is not the plain frozen dataclass the direct build assumes")
    return kernels.extension("estimates_from_rows")


def test_rows_as_objects_equal_the_python_loop(rows_fn):
    rng = np.random.default_rng(11)
    for rows in (0, 1, 4, 37, 1024):
        ef, ei = _rows(rng, rows)
        # the buffers are longer than the rows asked for, as the fused block's are
        ef = np.concatenate([ef, rng.normal(size=9 * 5)])
        ei = np.concatenate([ei, np.zeros(15, dtype=np.int64)])
        got, want = rows_fn(AdhesionEstimate, CLASS_CODES, ef, ei, rows), _python_rows(ef, ei, rows)
        assert len(got) == len(want) == rows
        for a, b in zip(got, want, strict=True):
            _same(a, b)
            assert isinstance(a.adhesion_class, type(CLASS_CODES[0]))
            Quality(a.quality & int(max(Quality)))  # a plain int, usable as the bits


def test_the_fused_estimator_builds_its_estimates_so(rows_fn):
    """On the estimator's own blocks (a simulated run, 10-tick blocks): the fused path with the C
    builder and with the Python loop."""
    from edge.config import load_config
    from edge.estimate.vehicle import VehicleEstimator, block_from_streams
    from edge.records import AlignedBlock
    from edge.sim.run import simulate
    from edge.sim.scenario import load_scenario

    cfg = load_config()
    res = simulate(load_scenario("irregular-low", overrides={"duration": 4.0}), frames=False)
    blk = block_from_streams(cfg, res.sensors, speed=res.scenario.speed)
    with_c, with_py = VehicleEstimator(cfg, compiled=True), VehicleEstimator(cfg, compiled=True)
    assert with_c._fz is not None and with_c._fz._rows_fn is not None
    with_py._fz._rows_fn = None
    out_c, out_py = [], []
    for a in range(0, len(blk), 10):
        part = AlignedBlock(
            t=blk.t[a : a + 10],
            data={k: v[a : a + 10] for k, v in blk.data.items()},
            quality={k: v[a : a + 10] for k, v in blk.quality.items()},
            speed=blk.speed[a : a + 10],
            reset=np.zeros(len(blk.t[a : a + 10]), dtype=bool),
        )
        out_c += with_c.process(part)
        out_py += with_py.process(part)
    assert len(out_c) == len(out_py) > 50
    for a, b in zip(out_c, out_py, strict=True):
        _same(a, b)


def test_bad_arguments_are_refused(rows_fn):
    ef, ei = _rows(np.random.default_rng(2), 3)
    with pytest.raises(TypeError):
        rows_fn(AdhesionEstimate, CLASS_CODES, np.zeros(27, dtype=np.float32), ei, 3)
    with pytest.raises(TypeError):
        rows_fn(AdhesionEstimate, CLASS_CODES, ef, ei.astype(np.int32), 3)
    with pytest.raises(TypeError):
        rows_fn(AdhesionEstimate, CLASS_CODES, ef[:-1], ei, 3)  # shorter than 3 rows
    with pytest.raises(TypeError):
        rows_fn(AdhesionEstimate, list(CLASS_CODES), ef, ei, 3)
    with pytest.raises(ValueError):
        rows_fn(AdhesionEstimate, CLASS_CODES, ef, ei, -1)
    bad = ei.copy()
    bad[1] = len(CLASS_CODES)
    with pytest.raises(IndexError):
        rows_fn(AdhesionEstimate, CLASS_CODES, ef, bad, 3)
    with pytest.raises(ValueError):  # a row count whose array sizes do not fit a size_t
        rows_fn(AdhesionEstimate, CLASS_CODES, ef, ei, 2**62)

    class Slotted:
        __slots__ = ("t",)

    with pytest.raises(TypeError):  # no __dict__ to fill
        rows_fn(Slotted, CLASS_CODES, ef, ei, 3)
    with pytest.raises(TypeError):  # made by another __new__ than object's
        rows_fn(int, CLASS_CODES, ef, ei, 3)
