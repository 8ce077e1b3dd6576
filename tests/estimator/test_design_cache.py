"""The estimator design cache (edge.estimate.design_cache): a hit gives the computed design to the bit,
start-up on a hit does not import scipy.linalg, and a damaged file or an unusable folder means
"compute", logged, never an error."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from edge import cachefolder
from edge.config import load_config
from edge.estimate import design_cache
from edge.estimate.kalman import ConstantGainFilter, steady_state
from edge.estimate.model import wheelset_model
from edge.estimate.vehicle import VehicleEstimator


@pytest.fixture
def cache_dir(tmp_path):
    d = design_cache.configure(tmp_path / "design")
    yield d
    design_cache.configure(None)


def _design(cfg) -> dict[str, np.ndarray]:
    """Every array the estimator's design produced, per wheelset."""
    est = VehicleEstimator(cfg)
    out = {}
    for ws, f in est.filters.items():
        for name in ("K", "A_cl", "lam", "V", "Vinv"):
            out[f"{ws}.{name}"] = getattr(f, name)
        for name in ("F", "G", "G1", "Q", "H", "D", "R"):
            out[f"{ws}.dm.{name}"] = getattr(f.dm, name)
    return out


def _identical(a: np.ndarray, b: np.ndarray) -> bool:
    return (a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
            and a.flags.c_contiguous == b.flags.c_contiguous and a.flags.f_contiguous == b.flags.f_contiguous)


def test_a_hit_gives_the_computed_design_to_the_bit(cache_dir):
    cfg = load_config()
    design_cache.configure(None)
    computed = _design(cfg)
    design_cache.configure(cache_dir)
    before = dict(design_cache.stats)
    first = _design(cfg)  # fills the cache
    assert design_cache.stats["misses"] > before["misses"]
    files = sorted(cache_dir.glob("*.npz"))
    assert {f.name.split("-")[0] for f in files} == {"expm", "steady_state", "matrix_balance"}
    hits = design_cache.stats["hits"]
    misses = design_cache.stats["misses"]
    second = _design(cfg)  # every result from the files
    assert design_cache.stats["misses"] == misses and design_cache.stats["hits"] > hits
    assert computed.keys() == first.keys() == second.keys() and len(computed) >= 4 * 12
    for k in computed:
        assert _identical(first[k], computed[k]), k
        assert _identical(second[k], computed[k]), k
    # and the filter driven by the cached gain gives the same bits
    rng = np.random.default_rng(7)
    dm = wheelset_model(cfg.vehicle, 1, cfg.estimator.tuning, cfg.align.step)
    u, z = rng.normal(size=(500, dm.G.shape[1])), rng.normal(size=(500, dm.H.shape[0]))
    from_cache = ConstantGainFilter(dm).run(u, z)
    design_cache.configure(None)
    assert from_cache.tobytes() == ConstantGainFilter(dm).run(u, z).tobytes()


def test_the_key_covers_every_input(cache_dir, monkeypatch):
    monkeypatch.delenv("OPENBLAS_CORETYPE", raising=False)
    monkeypatch.setattr(design_cache, "_ENV", None)
    cfg = load_config()
    dm = wheelset_model(cfg.vehicle, 1, cfg.estimator.tuning, cfg.align.step)
    k = design_cache.key("steady_state", [dm.F, dm.H, dm.Q, dm.R])
    Q2 = dm.Q.copy()
    Q2[4, 4] = np.nextafter(Q2[4, 4], np.inf)  # one ulp of the force noise
    assert design_cache.key("steady_state", [dm.F, dm.H, Q2, dm.R]) != k
    assert design_cache.key("steady_state", [dm.F.astype(np.float32), dm.H, dm.Q, dm.R]) != k
    assert design_cache.key("expm", [dm.F, dm.H, dm.Q, dm.R]) != k
    other = wheelset_model(cfg.vehicle, 1, cfg.estimator.tuning, cfg.align.step / 2)
    assert design_cache.key("steady_state", [other.F, other.H, other.Q, other.R]) != k
    # and the machine: another OpenBLAS kernel choice is another key
    monkeypatch.setattr(design_cache, "_ENV", None)
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Prescott")
    assert design_cache.key("steady_state", [dm.F, dm.H, dm.Q, dm.R]) != k
    monkeypatch.setattr(design_cache, "_ENV", None)
    monkeypatch.delenv("OPENBLAS_CORETYPE")
    assert design_cache.key("steady_state", [dm.F, dm.H, dm.Q, dm.R]) == k
    # and the BLAS's thread count: a threaded product rounds differently (G, G1 of the design
    # differed in their last bits between one thread and the default before this was in the key)
    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    monkeypatch.setattr(design_cache, "_ENV", None)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1" if threads != "1" else "2")
    assert design_cache.key("steady_state", [dm.F, dm.H, dm.Q, dm.R]) != k
    monkeypatch.setattr(design_cache, "_ENV", None)


def test_a_hit_needs_no_scipy_linalg(tmp_path):
    """In a fresh process with a filled cache, building the estimator imports no scipy.linalg."""
    code = textwrap.dedent(f"""
        import sys
        from edge.config import load_config
        from edge.estimate import design_cache
        from edge.estimate.vehicle import VehicleEstimator
        design_cache.configure({str(tmp_path / "c")!r})
        VehicleEstimator(load_config())
        print("linalg" if "scipy.linalg" in sys.modules else "none", design_cache.stats["misses"])
    """)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
            for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[-1].stderr[-2000:]
    first, second = (r.stdout.split() for r in runs)
    assert first[0] == "linalg" and int(first[1]) > 0
    assert second == ["none", "0"]


@pytest.mark.parametrize("damage", ["truncated", "garbage", "wrong-key", "wrong-shape", "nan", "extra-array"])
def test_a_damaged_file_is_logged_and_recomputed(cache_dir, caplog, damage):
    cfg = load_config()
    dm = wheelset_model(cfg.vehicle, 2, cfg.estimator.tuning, cfg.align.step)
    design_cache.configure(None)
    P0, K0 = steady_state(dm)
    design_cache.configure(cache_dir)
    steady_state(dm)
    (path,) = cache_dir.glob("steady_state-*.npz")
    k = design_cache.key("steady_state", [dm.F, dm.H, dm.Q, dm.R])
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:200])
    elif damage == "garbage":
        path.write_bytes(b"not a zip file at all")
    elif damage == "wrong-key":
        np.savez(path, key=np.array("0" * 64), P=P0, K=K0)
    elif damage == "wrong-shape":
        np.savez(path, key=np.array(k), P=P0[:3], K=K0)
    elif damage == "nan":
        np.savez(path, key=np.array(k), P=np.full_like(P0, np.nan), K=K0)
    else:
        np.savez(path, key=np.array(k), P=P0, K=K0, extra=K0)
    rejected = design_cache.stats["rejected"]
    with caplog.at_level(logging.WARNING, logger="edge.estimate.design_cache"):
        P, K = steady_state(dm)
    assert design_cache.stats["rejected"] == rejected + 1
    assert "rejected" in caplog.text and path.name in caplog.text
    assert _identical(P, P0) and _identical(K, K0)
    # the file was rewritten whole: the next call is a hit with the same bits
    hits = design_cache.stats["hits"]
    P2, K2 = steady_state(dm)
    assert design_cache.stats["hits"] == hits + 1 and _identical(K2, K0) and _identical(P2, P0)


def test_an_unusable_folder_means_no_cache(tmp_path, caplog, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    with caplog.at_level(logging.WARNING, logger="edge.estimate.design_cache"):
        assert design_cache.configure(blocker / "design") is None  # cannot be created
    assert "cannot create" in caplog.text and design_cache.directory() is None
    cfg = load_config()
    computed = _design(cfg)
    # a folder that takes no files (read-only): the design is computed, the reason logged once
    ro = tmp_path / "ro"
    ro.mkdir()
    design_cache.configure(ro)
    try:
        ro.chmod(0o555)
        if os.access(ro, os.W_OK):  # root writes anyway: make the file system refuse instead

            def refuse(*_a, **_k):
                raise PermissionError(13, "Permission denied")

            monkeypatch.setattr(cachefolder.tempfile, "mkstemp", refuse)
        failures = design_cache.stats["write_failures"]
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="edge.estimate.design_cache"):
            again = _design(cfg)
            _design(cfg)
        assert design_cache.stats["write_failures"] > failures
        assert caplog.text.count("not written") == 1 and "Permission denied" in caplog.text
        assert not list(ro.glob("*.npz")) and not list(ro.glob(".tmp-*"))
        assert all(_identical(again[k], computed[k]) for k in computed)
    finally:
        ro.chmod(0o755)
        design_cache.configure(None)


def test_configured_from_the_config(tmp_path, monkeypatch):
    try:
        user = tmp_path / "user.yaml"
        user.write_text("estimator:\n  design_cache_dir: cache/design\n")
        assert design_cache.configure_from(load_config(user)) == tmp_path / "cache" / "design"
        assert design_cache.configure_from(load_config(None, ["estimator.design_cache=false"])) is None
        monkeypatch.setenv("CACHE_DIRECTORY", str(tmp_path / "systemd"))
        assert design_cache.configure_from(load_config()) == tmp_path / "systemd" / design_cache.SUBDIR
        monkeypatch.delenv("CACHE_DIRECTORY")
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
        assert design_cache.default_dir() == tmp_path / "xdg" / "adhesion-edge" / design_cache.SUBDIR
        assert Path(tmp_path / "systemd" / design_cache.SUBDIR).is_dir()
        # no home folder at all (a system user without one): no cache, not an error
        monkeypatch.delenv("XDG_CACHE_HOME")

        def no_home(cls):
            raise RuntimeError("Could not determine home directory.")

        monkeypatch.setattr(Path, "home", classmethod(no_home))
        assert design_cache.default_dir() is None
        assert design_cache.configure_from(load_config()) is None
    finally:
        design_cache.configure(None)


def test_the_cache_keeps_at_most_max_files(cache_dir, monkeypatch):
    monkeypatch.setattr(design_cache, "MAX_FILES", 5)
    rng = np.random.default_rng(3)
    for i in range(9):
        M = rng.normal(size=(4, 4)) * 0.1
        design_cache.cached("expm", [M], lambda M=M: (M * 2.0,), [("E", M.dtype.str, M.shape)])
        os.utime(sorted(cache_dir.glob("*.npz"), key=lambda f: f.stat().st_mtime)[-1], (i, i))
    assert sorted(int(f.stat().st_mtime) for f in cache_dir.glob("*.npz")) == [4, 5, 6, 7, 8]  # the newest
