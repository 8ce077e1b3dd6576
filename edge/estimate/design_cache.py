"""A file cache of the estimator design's linear algebra, so that start-up need not import ``scipy.linalg``.

The estimator's design (:mod:`edge.estimate.model`, :mod:`edge.estimate.kalman`) ends in four
``scipy.linalg`` functions: ``expm`` (the discretisation and Van Loan's noise integral), the discrete
Riccati solution with the gain from it (``solve_discrete_are``, ``cho_factor``/``cho_solve``) and
``matrix_balance`` (before the closed loop's eigen-decomposition). ``import scipy.linalg`` costs
0.25-0.85 s on a small machine, most of the service's start-up. Each of these results is a pure function
of its input arrays, so each is kept in a ``.npz`` file named by a SHA-256 of

* what is computed (the function and its options) and a format number,
* every input array exactly (dtype, shape and bytes: the vehicle, the tuning and the step all reach the
  result only through these arrays),
* the versions of Python, numpy and scipy, the BLAS/LAPACK each links, the machine's architecture and
  its CPU model and features (OpenBLAS picks its kernels by the CPU: another build or another CPU may
  round differently), and what sets the BLAS's thread count (the ``*_NUM_THREADS`` variables and the
  CPUs the process may use: a threaded product sums in another order),

and a hit returns the stored arrays: the bytes a computation on this machine with these libraries
gave, i.e. the same bits as computing again. A file is used only if it holds exactly the expected
arrays, with the expected dtypes and shapes, all finite, and its own copy of the key equals the key
asked for; anything else (a damaged, truncated or foreign file) is logged and recomputed. A miss
computes exactly as without the cache and writes the file atomically (temporary file, then rename).

The cache is off until :func:`configure` names a directory (the service and the ``replay`` command do,
from ``estimator.design_cache`` / ``estimator.design_cache_dir``); library use and the tests compute.
A directory that cannot be created or written means "no cache" with the reason logged once, never an
error. At most :data:`MAX_FILES` results are kept (the oldest removed when a new one is written).
"""

from __future__ import annotations

import hashlib
import logging
import os
import platform
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from edge.cachefolder import CacheFolder

log = logging.getLogger(__name__)

FORMAT = 1  # bump when what is stored, or how it is keyed, changes
SUBDIR = "estimator-design"
MAX_FILES = 512  # a design is 7 files of ~1-3 kB; beyond this the oldest files are removed at a write

_folder = CacheFolder("estimator design cache", SUBDIR, log)
stats = {"hits": 0, "misses": 0, "rejected": 0, "write_failures": 0}


def default_dir() -> Path | None:
    """``$CACHE_DIRECTORY`` (systemd's ``CacheDirectory=``), else ``$XDG_CACHE_HOME/adhesion-edge``, else
    ``~/.cache/adhesion-edge``; with ``estimator-design`` under it. None when there is no home to
    put it in."""
    return _folder.default_dir()


def configure(directory: str | Path | None) -> Path | None:
    """Use ``directory`` for the cache (created if missing), or no cache when it is None or unusable.
    Returns the directory in use."""
    return _folder.configure(directory)


def configure_from(cfg) -> Path | None:
    """:func:`configure` from a loaded config: ``estimator.design_cache`` (on/off) and
    ``estimator.design_cache_dir`` (null = :func:`default_dir`)."""
    return _folder.configure_from(cfg, cfg.estimator.design_cache, cfg.estimator.design_cache_dir)


def directory() -> Path | None:
    return _folder.path


_note = _folder.note


def _build(module) -> tuple:
    """The BLAS/LAPACK a numpy or scipy build links (name and version), from its ``__config__``."""
    try:
        deps = module.__config__.CONFIG["Build Dependencies"]
        return tuple((k, deps[k].get("name"), deps[k].get("version"))
                     for k in ("blas", "lapack") if k in deps)
    except Exception:  # noqa: BLE001 - an older layout: the library versions alone
        return ()


def _cpu() -> tuple:
    """What OpenBLAS picks its kernels by: the CPU's model and features (``/proc/cpuinfo``, first CPU)
    and ``OPENBLAS_CORETYPE``. A cache folder copied to another CPU then misses instead of giving
    that CPU's rounding."""
    keep = ("vendor_id", "model name", "flags", "Features", "CPU implementer", "CPU architecture",
            "CPU variant", "CPU part", "cpu model", "isa")
    lines = []
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if not line.strip():
                    if lines:
                        break
                    continue
                name = line.split(":", 1)[0].strip()
                if name in keep:
                    lines.append(line.strip())
    except OSError:
        pass
    return (tuple(lines), os.environ.get("OPENBLAS_CORETYPE", ""))


_ENV: bytes | None = None


def _blas_threads() -> tuple:
    """What sets the BLAS's thread count: a threaded product sums in another order, so a design
    computed with one thread and read back with several would not be the bits computing gives."""
    names = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count()
    return tuple(os.environ.get(n) for n in names) + (cpus,)


def _environment() -> bytes:
    global _ENV
    if _ENV is None:
        import scipy  # already imported by edge.estimate.scipy_kernels; cheap, unlike scipy.linalg
        import scipy.__config__  # noqa: F401 - a small generated module

        _ENV = repr((FORMAT, sys.version_info[:3], np.__version__, scipy.__version__, _build(np),
                     _build(scipy), platform.machine(), sys.byteorder, _cpu(), _blas_threads())).encode()
    return _ENV


def key(what: str, inputs: Sequence[np.ndarray]) -> str:
    """The SHA-256 naming the result of ``what`` on exactly these ``inputs``."""
    h = hashlib.sha256(_environment())
    h.update(what.encode())
    for a in inputs:
        a = np.ascontiguousarray(a)
        h.update(repr((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


Spec = Sequence[tuple[str, str, tuple[int, ...]]]  # (name, dtype.str, shape) of each stored array


def _load(path: Path, k: str, spec: Spec) -> tuple[np.ndarray, ...] | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            if names != {"key", *(n for n, _, _ in spec)}:
                raise ValueError(f"holds {sorted(names)}")
            if str(z["key"]) != k:
                raise ValueError("its key differs")
            out = []
            for name, dtype, shape in spec:
                a = z[name]
                if a.dtype.str != dtype or a.shape != tuple(shape):
                    raise ValueError(f"{name} is {a.dtype.str} {a.shape}, expected {dtype} {tuple(shape)}")
                if a.dtype.kind in "fc" and not np.all(np.isfinite(a)):
                    raise ValueError(f"{name} has non-finite entries")
                out.append(a)
            return tuple(out)
    except FileNotFoundError:
        return None
    except Exception as exc:  # noqa: BLE001 - any damage means "recompute", never a failure
        stats["rejected"] += 1
        log.warning("estimator design cache: %s rejected (%s); recomputing", path.name, exc)
        return None


def _store(path: Path, k: str, names: Sequence[str], arrays: Sequence[np.ndarray]) -> None:
    def write(fh) -> None:
        np.savez(fh, key=np.array(k), **dict(zip(names, arrays, strict=True)))

    if not _folder.store(path, write, MAX_FILES, "computing at each start"):
        stats["write_failures"] += 1


def cached(
    what: str,
    inputs: Sequence[np.ndarray],
    compute: Callable[[], Sequence[np.ndarray]],
    spec: Spec,
) -> tuple[np.ndarray, ...]:
    """The arrays ``compute()`` returns, laid out as ``spec`` says, from the cache when it holds them
    for ``what`` on ``inputs``; computed (and stored) otherwise."""
    directory = _folder.path
    if directory is None:
        return tuple(compute())
    k = key(what, inputs)
    path = directory / f"{what}-{k[:40]}.npz"
    hit = _load(path, k, spec)
    if hit is not None:
        stats["hits"] += 1
        return hit
    stats["misses"] += 1
    out = tuple(compute())
    if [(n, a.dtype.str, a.shape) for (n, _, _), a in zip(spec, out, strict=True)] == [
        (n, d, tuple(sh)) for n, d, sh in spec
    ]:
        _store(path, k, [n for n, _, _ in spec], out)
    else:  # not what the caller expects: computed each time, never stored
        _note(f"spec:{what}", "estimator design cache: %s gave an unexpected layout; not cached", what)
    return out
