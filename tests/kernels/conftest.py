"""Shared fixture of the compiled-kernel tests: each compares a kernel with its Python/numpy reference.

Without a build the tests skip, naming why; with ``ADHESION_EDGE_KERNELS=compiled`` (what CI sets) a
missing or stale build fails them instead, so CI cannot pass without having run the kernels."""

from __future__ import annotations

import os

import pytest

import edge.kernels as kernels


@pytest.fixture
def compiled() -> bool:
    """True when the compiled kernels can be used; otherwise skip (or fail under ``compiled``)."""
    lib, why = kernels._load()
    if lib is None:
        if os.environ.get(kernels.ENV, "").strip().lower() == "compiled":
            pytest.fail(why)
        pytest.skip(why)
    return True
