"""Compiled kernels of the numerical stages, optional, with the pure Python/numpy code as reference.

The kernels are plain C functions in one shared object, ``edge.kernels._compiled``, built by
``pip install`` when a C compiler is there (``setup.py``; without one the install still succeeds and
every stage runs its Python/numpy code). They are called through :mod:`ctypes`, which releases the
GIL for the call, on arrays the calling stage owns: a kernel keeps no state of its own, so a stage
can switch between its kernel and its Python code between two calls and carry on.

Which path runs is chosen by the environment variable ``ADHESION_EDGE_KERNELS``:

* ``auto`` (default): the compiled kernels when they are built and current, else Python;
* ``python``: always the Python/numpy reference;
* ``compiled``: the compiled kernels, or :class:`KernelsUnavailableError` naming why not.

Each stage reads it once, when it is built (:func:`wanted`), and takes an explicit ``compiled=``
argument that overrides it (the tests build both and compare them).
"""

from __future__ import annotations

import ctypes
import importlib.util
import logging
import os
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import numpy as np

from edge.errors import EdgeError

log = logging.getLogger(__name__)

ENV = "ADHESION_EDGE_KERNELS"
MODES = ("auto", "python", "compiled")
ABI_VERSION = 1  # edge/kernels/src/abi.c: a build of another version is not used

F64 = ctypes.c_void_p  # argument types: every array goes as its data pointer
I64 = ctypes.c_int64
DBL = ctypes.c_double


class KernelsUnavailableError(EdgeError, RuntimeError):
    """``ADHESION_EDGE_KERNELS=compiled`` (or ``compiled=True``) but the kernels cannot be used."""


def mode() -> str:
    """The environment's choice, checked: one of :data:`MODES`."""
    value = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if value not in MODES:
        raise KernelsUnavailableError(f"{ENV}={value!r}: expected one of {', '.join(MODES)}")
    return value


def stale(built: Path, package: Path) -> str:
    """Why the build ``built`` is older than its sources, or ''. Only in a checkout (an editable
    install builds in place, and a C edit after it leaves the old build): ``package`` is
    ``edge/kernels`` with ``setup.py`` two levels up. An installed wheel carries no build script, and
    its files' times are those of the install, so it is never stale."""
    src = package / "src"
    if not (package.parents[1] / "setup.py").is_file() or not src.is_dir():
        return ""
    newest = max((p.stat().st_mtime for p in src.iterdir() if p.suffix in (".c", ".h")), default=0.0)
    if newest > built.stat().st_mtime:
        return f"{built.name} is older than edge/kernels/src (rebuild: pip install -e .)"
    return ""


@cache
def _load() -> tuple[ctypes.CDLL | None, str]:
    """(the shared object, '') or (None, why not)."""
    spec = importlib.util.find_spec("edge.kernels._compiled")
    if spec is None or not spec.origin:
        return None, "edge.kernels._compiled is not built (no C compiler at install time?)"
    path = Path(spec.origin)
    why = stale(path, Path(__file__).parent)
    if why:
        return None, why
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        return None, f"{path.name} cannot be loaded: {exc}"
    lib.ae_abi_version.restype = ctypes.c_int
    lib.ae_abi_version.argtypes = []
    version = lib.ae_abi_version()
    if version != ABI_VERSION:
        return None, f"{path.name} has ABI version {version}, this code needs {ABI_VERSION} (rebuild)"
    return lib, ""


def status() -> str:
    """One line for logs and ``--version``: which path the stages take by default, and why."""
    try:
        m = mode()
    except KernelsUnavailableError as exc:
        return f"compiled kernels: {exc}"
    if m == "python":
        return f"compiled kernels: off ({ENV}=python)"
    lib, why = _load()
    return f"compiled kernels: {'loaded' if lib is not None else 'not used: ' + why}"


def wanted(compiled: bool | None = None) -> bool:
    """Whether a stage being built now should use the compiled kernels.

    ``compiled`` True/False overrides the environment; True when they cannot be used raises
    :class:`KernelsUnavailableError`, as does ``ADHESION_EDGE_KERNELS=compiled``."""
    m = mode() if compiled is None else ("compiled" if compiled else "python")
    if m == "python":
        return False
    lib, why = _load()
    if lib is None:
        if m == "compiled":
            raise KernelsUnavailableError(why)
        return False
    return True


def function(name: str, argtypes: Sequence[type], restype: type | None = ctypes.c_int):
    """The kernel ``name`` with its ctypes signature; raises :class:`KernelsUnavailableError` if the build
    lacks it (a build older than the code)."""
    lib, why = _load()
    if lib is None:
        raise KernelsUnavailableError(why)
    try:
        fn = getattr(lib, name)
    except AttributeError:
        why = f"the compiled kernels lack {name} (rebuild: pip install -e .)"
        raise KernelsUnavailableError(why) from None
    fn.argtypes = list(argtypes)
    fn.restype = restype
    return fn


def extension(name: str):
    """The Python-level function ``name`` of the compiled module (called with the GIL held, unlike the
    ctypes kernels; e.g. ``csv_rows``); raises :class:`KernelsUnavailableError` when the kernels
    cannot be used or the build lacks it."""
    lib, why = _load()
    if lib is None:
        raise KernelsUnavailableError(why)
    from edge.kernels import _compiled  # already loaded by _load's ctypes.CDLL: the same object file

    fn = getattr(_compiled, name, None)
    if fn is None:
        raise KernelsUnavailableError(f"the compiled kernels lack {name} (rebuild: pip install -e .)")
    return fn


_DTYPES = {t: np.dtype(t) for t in (np.float64, np.int64, np.uint64, np.uint8, np.bool_)}


def ptr(a: np.ndarray, dtype: type | np.dtype = np.float64) -> int:
    """The data pointer of ``a``, checked to be C-contiguous and of ``dtype`` (a wrong array would be
    read as garbage by C, so it is refused here).

    Taken through the buffer protocol where it can be (~0.8 us against ~3-4 us for ``a.ctypes.data``,
    which a kernel call taking tens of arrays would otherwise pay per array); a read-only or empty
    array (no writable buffer) goes the ``ctypes`` way."""
    if a.dtype == _DTYPES.get(dtype, dtype):
        try:
            return ctypes.addressof(ctypes.c_char.from_buffer(a))  # refuses a non-C-contiguous array
        except (TypeError, ValueError, BufferError):
            pass
    if a.dtype != dtype or not a.flags.c_contiguous:
        want = np.dtype(dtype).name
        raise TypeError(f"kernel argument must be C-contiguous {want}, got {a.dtype} {a.shape}")
    return a.ctypes.data
