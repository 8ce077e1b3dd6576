"""The compiled kernels' loader: the environment's choice, and a refused bad value."""

from __future__ import annotations

import numpy as np
import pytest

import edge.kernels as kernels


def test_python_mode_never_uses_the_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(kernels.ENV, "python")
    assert kernels.wanted() is False
    assert kernels.wanted(False) is False
    assert kernels.status() == "compiled kernels: off (ADHESION_EDGE_KERNELS=python)"


def test_a_bad_mode_is_refused_naming_the_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(kernels.ENV, "fast")
    with pytest.raises(kernels.KernelsUnavailableError, match="ADHESION_EDGE_KERNELS='fast'"):
        kernels.wanted()


def test_compiled_mode_loads_the_build(compiled: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(kernels.ENV, "compiled")
    assert kernels.wanted() is True
    assert kernels.status() == "compiled kernels: loaded"
    with pytest.raises(kernels.KernelsUnavailableError, match="lack ae_no_such_kernel"):
        kernels.function("ae_no_such_kernel", [])


def test_ptr_refuses_arrays_c_would_misread() -> None:
    a = np.zeros((3, 4))
    assert kernels.ptr(a) == a.ctypes.data
    with pytest.raises(TypeError, match="C-contiguous float64"):
        kernels.ptr(a.T)
    with pytest.raises(TypeError, match="C-contiguous float64"):
        kernels.ptr(a.astype(np.float32))




def test_a_bad_mode_stops_a_command_with_one_line(monkeypatch: pytest.MonkeyPatch, tmp_path, capsys) -> None:
    """The CLI turns the refusal into exit code 1 and one line naming the variable, not a traceback."""
    from edge.bench.fuzz import clean_log
    from edge.bench.replay import write_log
    from edge.cli import main

    _, frames = clean_log(1.0)
    log = tmp_path / "run.log"
    write_log(frames, log)
    monkeypatch.setenv(kernels.ENV, "fast")
    assert main(["replay", str(log), "--out", str(tmp_path / "e.csv")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "error: ADHESION_EDGE_KERNELS='fast': expected one of auto, python, compiled"


def test_a_build_older_than_its_sources_is_stale_only_in_a_checkout(tmp_path) -> None:
    """An editable install after a C edit keeps the old build: refused. An installed wheel's files
    all carry the install's times (sources after the build): never refused."""
    import os

    for checkout in (True, False):
        root = tmp_path / ("checkout" if checkout else "site-packages")
        package = root / "edge" / "kernels"
        (package / "src").mkdir(parents=True)
        if checkout:
            (root / "setup.py").write_text("")
        built = package / "_compiled.so"
        built.write_bytes(b"")
        source = package / "src" / "kalman.c"
        source.write_text("")
        os.utime(built, (1_000_000, 1_000_000))
        os.utime(source, (2_000_000, 2_000_000))
        why = kernels.stale(built, package)
        assert ("older than edge/kernels/src" in why) is checkout, (checkout, why)
        os.utime(built, (3_000_000, 3_000_000))
        assert kernels.stale(built, package) == ""
