"""The whole pipeline with the compiled kernels against the whole pipeline on its Python reference.

Each kernel has its own test beside its stage's reference; this one runs every stage together, as
the service and replay do: the same frames, in the same live-sized batches and in replay-sized
chunks, through ``Pipeline`` built under ``ADHESION_EDGE_KERNELS=python`` and under ``compiled``.
Floats agree to 1e-12 relative (of the larger magnitude, floored at 1e-3 of the column's largest
value, as ``edge/bench/_identity.py`` compares: a value passing through zero has no meaningful
relative error); classes, quality bits and counters exactly. The one exception is the Kalman
filter's raw states (``lateral_force``, ``yaw_moment``, and the ``measure`` made from them): its
modal form amplifies a one-ulp difference in summation order by up to cond(V) ~ 2e9, so the kernel
and numpy's BLAS are two equally accurate roundings that agree to ~1e-11 there
(docs/kernels-kalman.md); they are held to :data:`RTOL_STATES`, and with the Kalman kernel held to
numpy every column is held to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import edge.kernels as kernels
from edge.bench import fuzz
from edge.pipeline import Pipeline

RTOL = 1e-12
RTOL_STATES = 1e-10  # the Kalman kernel's raw force and moment states (see the module doc)
# and the measure, which the look-up reads: a normalised quantity of the windowed states that inherits
# their rounding (1.2e-11 at worst on the held-out suite, docs/performance-kernels.md)
STATES = ("lateral_force", "yaw_moment", "measure")


@pytest.fixture(scope="module")
def runs():
    """A dry run and a very-low-adhesion run of the simulator, and the dry run with faults injected."""
    cfg, dry = fuzz.clean_log(8.0)
    _, very_low = fuzz.clean_log(8.0, "irregular-verylow")
    rng = np.random.default_rng(11)
    f = fuzz.Faults(cfg, dry)
    nodes = [n.name for n in cfg.nodes]
    for k, kind in enumerate(fuzz.CYCLE):
        fuzz.inject(f, kind, nodes[k % len(nodes)], 1.0 + 0.6 * k, rng)
    return cfg, {"dry": dry, "irregular-verylow": very_low, "faults": list(f.frames)}


def _feed(cfg, frames, mode: str, monkeypatch: pytest.MonkeyPatch, seed: int, vector_min: int | None):
    monkeypatch.setenv(kernels.ENV, mode)
    pipe = Pipeline(cfg)
    if vector_min is not None:
        pipe.vector_min_frames = vector_min
    rng = np.random.default_rng(seed)
    out = []
    i = 0
    while i < len(frames):
        j = i + int(rng.integers(1, 700))
        out.extend(pipe.feed_batch(frames[i:j]))
        i = j
    out.extend(pipe.finish())
    return out, pipe


def _assert_close(ref: list, new: list, rtol_states: float = RTOL) -> None:
    assert len(ref) == len(new) and len(ref) > 0
    rows_ref = [e.as_dict() for e in ref]
    rows_new = [e.as_dict() for e in new]
    scale: dict[str, float] = {}
    for row in rows_ref:
        for k, x in row.items():
            if isinstance(x, float) and math.isfinite(x):
                scale[k] = max(scale.get(k, 0.0), abs(x))
    for a, b in zip(rows_ref, rows_new, strict=True):
        for k, x in a.items():
            y = b[k]
            if isinstance(x, float):
                if math.isnan(x) or math.isnan(y):
                    assert math.isnan(x) and math.isnan(y), (k, a["t"], x, y)
                else:
                    floor = 1e-3 * scale.get(k, 0.0)
                    rtol = rtol_states if k in STATES else RTOL
                    assert abs(x - y) <= rtol * max(abs(x), abs(y), floor, 1e-300), (k, a["t"], x, y)
            else:
                assert x == y, (k, a["t"], x, y)


@pytest.mark.parametrize("kalman", ["compiled", "numpy"], ids=["all-kernels", "kalman-numpy"])
@pytest.mark.parametrize("run", ["dry", "irregular-verylow", "faults"])
@pytest.mark.parametrize("vector_min", [None, 0], ids=["service-switching", "always-vectorised"])
def test_compiled_pipeline_gives_the_python_estimates(compiled, runs, run, vector_min, kalman, monkeypatch):
    import edge.estimate.kalman as kalman_module

    cfg, logs = runs
    ref, pipe_ref = _feed(cfg, logs[run], "python", monkeypatch, 5, vector_min)
    if kalman == "numpy":
        monkeypatch.setattr(kalman_module._KernelMatrices, "fits", staticmethod(lambda *a: False))
    new, pipe_new = _feed(cfg, logs[run], "compiled", monkeypatch, 5, vector_min)
    _assert_close(ref, new, RTOL_STATES if kalman == "compiled" else RTOL)
    assert pipe_new.stats() == pipe_ref.stats()
    classes = {e.adhesion_class.value for e in ref}
    if run == "irregular-verylow":
        assert "very_low" in classes, classes  # the look-up and its classes ran, not only warm-up
    if run == "faults":
        assert pipe_ref.stats()["decoder"]["rejected"] > 0  # the counted rejections ran too
