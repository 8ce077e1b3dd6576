"""Build of the optional compiled kernels (``edge.kernels._compiled``); everything else is in
pyproject.toml. Without a C compiler the install still succeeds (``optional=True``) and the pure
Python/numpy path runs (``edge.kernels``)."""

from pathlib import Path

from setuptools import Extension, setup

SOURCES = sorted(p.as_posix() for p in Path("edge/kernels/src").glob("*.c"))

setup(
    ext_modules=[
        Extension(
            "edge.kernels._compiled",
            sources=SOURCES,
            depends=sorted(p.as_posix() for p in Path("edge/kernels/src").glob("*.h")),
            # IEEE arithmetic as numpy does it: no fused multiply-add, no reassociation
            extra_compile_args=["-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math"],
            optional=True,
        )
    ]
)
