"""The DBC layout cache (edge.decode.dbc_cache): views equal to cantools' objects on everything the
decoder reads, a cached replay that imports neither cantools nor python-can and writes the same CSV,
and every way the cache can be wrong (another DBC, a damaged or foreign file, a folder that takes no
files) ending in cantools' own parse with the same results."""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import cantools
import numpy as np
import pytest
from conftest import StandInEstimator, encode, make_frames, write_log

from edge import cachefolder
from edge.config import load_config
from edge.decode import dbc_cache
from edge.decode.batch import _field
from edge.decode.frame import FrameDecoder, compile_layout, load_databases
from edge.paths import DBC_DIR
from edge.pipeline import replay
from edge.records import Frame

ROOT = Path(__file__).resolve().parents[2]
DATA_DBC = ROOT / "tests" / "data" / "dbc"
FIXTURES = Path("/work/shared/fixtures/dbc")
DBCS = sorted(DBC_DIR.glob("*.dbc")) + sorted(DATA_DBC.glob("*.dbc"))
if FIXTURES.is_dir():
    DBCS += sorted(FIXTURES.glob("*.dbc"))
SENSORS = DBC_DIR / "adhesion_sensors.dbc"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setattr(dbc_cache._folder, "warned", set())
    folder = dbc_cache.configure(tmp_path / "dbc-layout")
    yield folder
    dbc_cache.configure(None)


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, float) and np.isnan(a):
        return bool(np.isnan(b))
    return a == b


def _raws(sig) -> list[int]:
    """Raw values across a signal's bit field: the ends, zero and a spread in between."""
    if sig.is_signed:
        lo, hi = -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    else:
        lo, hi = 0, (1 << sig.length) - 1
    return sorted({lo, hi, 0, 1, (lo + hi) // 2, lo + 1, hi - 1})


# ------------------------------------------------------------------------------------------------
# (a) the views equal cantools on every attribute the decoder reads


@pytest.mark.parametrize("path", DBCS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_views_equal_cantools_on_every_attribute_the_decoder_reads(path, cache):
    first = dbc_cache.load(path, True)  # a miss: cantools' own database, and the file written
    assert not isinstance(first, dbc_cache.DatabaseView) and len(list(cache.glob("*.json"))) == 1
    loads = dbc_cache.stats["real_loads"]
    view = dbc_cache.load(path, True)
    assert isinstance(view, dbc_cache.DatabaseView)
    real = cantools.database.load_file(str(path), strict=True)  # independent of the cache's parse
    assert [m.name for m in view.messages] == [m.name for m in real.messages]
    rng = np.random.default_rng(7)
    for mv, mr in zip(view.messages, real.messages, strict=True):
        for name in ("name", "frame_id", "is_extended_frame", "length"):
            assert _same(getattr(mv, name), getattr(mr, name)), (mr.name, name)
        assert _same(mv.is_multiplexed(), mr.is_multiplexed()), mr.name
        assert [s.name for s in mv.signals] == [s.name for s in mr.signals], mr.name
        with pytest.raises(KeyError):
            mv.get_signal_by_name("NoSuchSignal")
        for sv, sr in zip(mv.signals, mr.signals, strict=True):
            assert mv.get_signal_by_name(sr.name).name == mr.get_signal_by_name(sr.name).name
            for name in (
                "name",
                "start",
                "length",
                "byte_order",
                "is_float",
                "is_signed",
                "minimum",
                "maximum",
            ):
                assert _same(getattr(sv, name), getattr(sr, name)), (mr.name, sr.name, name)
            cv, cr = sv.conversion, sr.conversion
            for name in ("scale", "offset", "is_float"):
                assert _same(getattr(cv, name), getattr(cr, name)), (mr.name, sr.name, name)
            assert hasattr(cv, "scale") and hasattr(cv, "offset")
            inner_v = cv._conversion if type(cr).__name__ == "NamedSignalConversion" else cv
            inner_r = cr._conversion if type(cr).__name__ == "NamedSignalConversion" else cr
            for name in ("scale", "offset", "is_float"):
                assert _same(getattr(inner_v, name), getattr(inner_r, name)), (mr.name, sr.name, name)
            for raw in _raws(sr):
                assert _same(cv.raw_to_scaled(raw, False), cr.raw_to_scaled(raw, False)), (sr.name, raw)
            assert _field(sv) == _field(sr), (mr.name, sr.name)  # the batch path's bit field
        # the precompiled layout: compiled for the same messages, the same values and types
        lv, lr = compile_layout(mv), compile_layout(mr)
        assert (lv is None) == (lr is None), mr.name
        if lv is not None:
            for _ in range(50):
                data = rng.integers(0, 256, mr.length, dtype=np.uint8).tobytes()
                got, want = lv(data), mr.decode(data, decode_choices=False, scaling=True)
                assert got.keys() == want.keys() and all(_same(got[k], want[k]) for k in want)
    assert dbc_cache.stats["real_loads"] == loads and view._db is None  # nothing needed cantools
    assert "DatabaseView" in repr(view)


@pytest.mark.parametrize("path", DBCS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_what_the_views_do_not_hold_comes_from_cantools(path, cache):
    dbc_cache.load(path, True)
    view = dbc_cache.load(path, True)
    real = cantools.database.load_file(str(path))
    rng = np.random.default_rng(3)
    for mv, mr in zip(view.messages, real.messages, strict=True):
        assert mv.senders == mr.senders and mv.comment == mr.comment  # not held: delegated
        for _ in range(5):
            data = rng.integers(0, 256, mr.length, dtype=np.uint8).tobytes()
            try:
                want = mr.decode(data, decode_choices=False, scaling=True, allow_truncated=False)
            except Exception as exc:  # noqa: BLE001 - e.g. an unknown multiplexer value
                with pytest.raises(type(exc)):
                    mv.decode(data, decode_choices=False, scaling=True, allow_truncated=False)
                continue
            got = mv.decode(data, decode_choices=False, scaling=True, allow_truncated=False)
            assert got.keys() == want.keys() and all(_same(got[k], want[k]) for k in want)
        for sv, sr in zip(mv.signals, mr.signals, strict=True):
            assert sv.unit == sr.unit
            if sr.conversion.choices:  # a choice name, as cantools gives it
                raw = next(iter(sr.conversion.choices))
                assert str(sv.conversion.raw_to_scaled(raw, True)) == str(
                    sr.conversion.raw_to_scaled(raw, True)
                )
    assert view._db is not None and dbc_cache.stats["real_loads"] >= 1
    with pytest.raises(AttributeError):
        view.messages[0].name = "other"  # read-only


def test_the_key_covers_the_bytes_the_suffix_the_strictness_and_the_format(monkeypatch):
    data = SENSORS.read_bytes()
    k = dbc_cache.key(data, ".dbc", True)
    assert dbc_cache.key(data, ".DBC", True) == k  # cantools reads the suffix case-insensitively
    assert dbc_cache.key(data, ".dbc", False) != k
    assert dbc_cache.key(data, ".kcd", True) != k
    assert dbc_cache.key(data + b" ", ".dbc", True) != k
    monkeypatch.setattr(dbc_cache, "FORMAT", dbc_cache.FORMAT + 1)
    assert dbc_cache.key(data, ".dbc", True) != k
    monkeypatch.undo()
    monkeypatch.setattr(dbc_cache, "_CANTOOLS_ID", "another cantools")
    assert dbc_cache.key(data, ".dbc", True) != k
    monkeypatch.setattr(dbc_cache, "_CANTOOLS_ID", None)
    ident = dbc_cache.cantools_identity()
    assert f"cantools-{cantools.__version__}.dist-info" in ident
    parsers = ("database/can/formats/dbc/dbc_loader.py", "database/can/formats/dbc.py")
    # the DBC parser's size and mtime are keyed
    assert any(f"'{p}'" in ident and f"'{p}', None" not in ident for p in parsers)


# ------------------------------------------------------------------------------------------------
# (b) a replay with a warm cache imports neither cantools nor python-can, and writes the same CSV

_RUN = """
import json, runpy, sys
sys.argv = ["edge", "replay"] + sys.argv[1:]
try:
    runpy.run_module("edge", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    code = exc.code
from edge.decode import dbc_cache
mods = {"cantools": "cantools" in sys.modules, "can": "can" in sys.modules}
print("RESULT " + json.dumps({"code": code, "stats": dbc_cache.stats, **mods}))
"""


def _replay(log_path: Path, out: Path, tmp_path: Path, *sets: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "CACHE_DIRECTORY"}
    env.update(XDG_CACHE_HOME=str(tmp_path / "xdg"), OPENBLAS_NUM_THREADS="1")
    args = [
        sys.executable,
        "-c",
        _RUN,
        str(log_path),
        "--out",
        str(out),
        "--no-progress",
        "--set",
        f"estimator.design_cache_dir={tmp_path / 'design'}",
    ]
    for s in sets:
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    line = [x for x in done.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, done.stdout + done.stderr
    return json.loads(line[-1][7:])


def test_a_cached_replay_imports_neither_cantools_nor_python_can_and_writes_the_same_csv(tmp_path):
    log_path = tmp_path / "run.log"
    write_log(make_frames(duration=2.0), log_path)
    layout = tmp_path / "layout"
    plain = _replay(log_path, tmp_path / "plain.csv", tmp_path, "dbc.cache=false")
    assert plain["code"] == 0 and plain["cantools"] and plain["stats"]["misses"] == 0
    cold = _replay(log_path, tmp_path / "cold.csv", tmp_path, f"dbc.cache_dir={layout}")
    assert cold["code"] == 0 and cold["stats"]["misses"] == 1 and len(list(layout.glob("*.json"))) == 1
    warm = _replay(log_path, tmp_path / "warm.csv", tmp_path, f"dbc.cache_dir={layout}")
    assert warm["code"] == 0 and warm["stats"]["hits"] == 1 and warm["stats"]["real_loads"] == 0
    assert not warm["cantools"] and not warm["can"]
    ref = (tmp_path / "plain.csv").read_bytes()
    assert ref.count(b"\n") > 60  # 2 s of estimates of 4 wheelsets
    assert (tmp_path / "cold.csv").read_bytes() == ref and (tmp_path / "warm.csv").read_bytes() == ref
    # the default folder: dbc-layout beside the design cache's default
    default = _replay(log_path, tmp_path / "default.csv", tmp_path)
    assert default["stats"]["misses"] == 1
    assert len(list((tmp_path / "xdg" / "adhesion-edge" / "dbc-layout").glob("*.json"))) == 1


# ------------------------------------------------------------------------------------------------
# (c) a changed DBC misses and gives the new values


def _cfg_with(dbc: Path, base=None):
    cfg = base if base is not None else load_config(overrides=["plausibility.enabled=false"])
    return dataclasses.replace(cfg, dbc=dataclasses.replace(cfg.dbc, files=[str(dbc)]))


def _accel_frame(ax: float) -> Frame:
    fid, data = encode("WS1_Accel", {"AccelX": ax, "AccelY": 0.5, "AccelZ": 9.81, "Counter": 3})
    return Frame(timestamp=1765000000.0, arbitration_id=fid, dlc=8, data=data)


def test_a_changed_dbc_misses_and_gives_the_new_values(tmp_path, cache):
    dbc = tmp_path / "sensors.dbc"
    text = SENSORS.read_text(encoding="cp1252")
    old = " SG_ AccelX : 0|16@1- (0.0025,0) [-81.9175|81.9175]"
    assert text.index("BO_ 257 WS1_Accel") < text.index(old) < text.index("BO_ 273")  # WS1's is the first
    dbc.write_text(text, encoding="cp1252")
    cfg = _cfg_with(dbc)
    before = FrameDecoder(cfg).decode(_accel_frame(1.0))
    assert before.values["ax"] == pytest.approx(1.0)
    hits, misses = dbc_cache.stats["hits"], dbc_cache.stats["misses"]
    assert isinstance(load_databases(cfg)[0], dbc_cache.DatabaseView)
    assert dbc_cache.stats["hits"] == hits + 1
    # WS1's AccelX at twice the scale
    dbc.write_text(
        text.replace(old, " SG_ AccelX : 0|16@1- (0.005,0) [-163.835|163.835]", 1), encoding="cp1252"
    )
    dec = FrameDecoder(cfg)
    assert dbc_cache.stats["misses"] == misses + 1 and dbc_cache.stats["hits"] == hits + 1
    assert dec.specs[257].message.get_signal_by_name("AccelX").conversion.scale == 0.005
    after = dec.decode(_accel_frame(1.0))
    assert after.values["ax"] == pytest.approx(2.0) and after.values["ay"] == before.values["ay"]
    again = FrameDecoder(cfg)  # the new parse is cached in its turn
    assert isinstance(again.specs[257].message, dbc_cache.MessageView)
    assert again.decode(_accel_frame(1.0)).values == after.values
    assert len(list(cache.glob("*.json"))) == 2


# ------------------------------------------------------------------------------------------------
# (d) a damaged, truncated or foreign file: logged, parsed again, the same results


def _damage(kind: str, file: Path, other: Path) -> None:
    raw = file.read_bytes()
    if kind == "garbage":
        file.write_bytes(b"\x00\xffnot json at all")
    elif kind == "truncated":
        file.write_bytes(raw[: len(raw) // 2])
    elif kind == "empty":
        file.write_bytes(b"")
    elif kind == "foreign_key":  # another DBC's valid file under this name
        file.write_bytes(other.read_bytes())
    elif kind == "wrong_type":
        doc = json.loads(raw)
        doc["messages"][0]["signals"][0]["start"] = "0"
        file.write_text(json.dumps(doc))
    elif kind == "missing_field":
        doc = json.loads(raw)
        del doc["messages"][1]["length"]
        file.write_text(json.dumps(doc))
    elif kind == "old_format":
        doc = json.loads(raw)
        doc["format"] = dbc_cache.FORMAT - 1
        file.write_text(json.dumps(doc))
    elif kind == "not_an_object":
        file.write_text("[1, 2, 3]")
    else:  # pragma: no cover
        raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind",
    [
        "garbage",
        "truncated",
        "empty",
        "foreign_key",
        "wrong_type",
        "missing_field",
        "old_format",
        "not_an_object",
    ],
)
def test_a_damaged_or_foreign_file_is_logged_and_parsed_again(kind, tmp_path, cache, caplog):
    other = DATA_DBC / "float_imu.dbc"
    dbc_cache.load(other, True)
    (other_file,) = cache.glob("*.json")
    dbc_cache.load(SENSORS, True)
    (file,) = set(cache.glob("*.json")) - {other_file}
    good = file.read_bytes()
    _damage(kind, file, other_file)
    rejected, misses = dbc_cache.stats["rejected"], dbc_cache.stats["misses"]
    cfg = _cfg_with(SENSORS)
    with caplog.at_level(logging.WARNING, logger="edge.decode.dbc_cache"):
        dec = FrameDecoder(cfg)
    assert "rejected" in caplog.text and file.name in caplog.text
    assert dbc_cache.stats["rejected"] == rejected + 1 and dbc_cache.stats["misses"] == misses + 1
    assert not isinstance(dec.dbs[0], dbc_cache.DatabaseView)  # cantools' own parse
    assert file.read_bytes() == good  # written again, whole
    frame = _accel_frame(-3.25)
    want = FrameDecoder(load_config(overrides=["plausibility.enabled=false"])).decode(frame).values
    assert dec.decode(frame).values == want and want["ax"] == -3.25
    hit = FrameDecoder(cfg)
    assert isinstance(hit.dbs[0], dbc_cache.DatabaseView) and hit.decode(frame).values == want


# ------------------------------------------------------------------------------------------------
# (e) a folder that cannot be made or written: no cache, the same results


def test_a_folder_that_cannot_be_made_or_written_means_no_cache(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(dbc_cache._folder, "warned", set())
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with caplog.at_level(logging.WARNING, logger="edge.decode.dbc_cache"):
        assert dbc_cache.configure(blocker / "layout") is None
    assert "cannot create" in caplog.text and dbc_cache.directory() is None
    frame = _accel_frame(0.75)
    want = FrameDecoder(_cfg_with(SENSORS)).decode(frame).values
    ro = tmp_path / "ro"
    ro.mkdir()
    dbc_cache.configure(ro)
    try:
        ro.chmod(0o555)
        if os.access(ro, os.W_OK):  # root writes anyway: make the file system refuse instead

            def refuse(*_a, **_k):
                raise PermissionError(13, "Permission denied")

            monkeypatch.setattr(cachefolder.tempfile, "mkstemp", refuse)
        failures = dbc_cache.stats["write_failures"]
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="edge.decode.dbc_cache"):
            decs = [FrameDecoder(_cfg_with(SENSORS)) for _ in range(2)]
        assert dbc_cache.stats["write_failures"] == failures + 2
        assert caplog.text.count("not written") == 1 and "Permission denied" in caplog.text
        assert not list(ro.glob("*.json")) and not list(ro.glob(".tmp-*"))
        assert all(d.decode(frame).values == want for d in decs) and want["ax"] == 0.75
    finally:
        ro.chmod(0o755)
        dbc_cache.configure(None)


def test_the_cache_is_configured_from_dbc_cache_and_dbc_cache_dir(tmp_path, monkeypatch):
    try:
        monkeypatch.setenv("CACHE_DIRECTORY", str(tmp_path / "systemd"))
        assert dbc_cache.configure_from(load_config()) == tmp_path / "systemd" / "dbc-layout"
        assert dbc_cache.configure_from(load_config(None, ["dbc.cache=false"])) is None
        user = tmp_path / "user.yaml"
        user.write_text("dbc:\n  cache_dir: cache/layout\n")
        assert dbc_cache.configure_from(load_config(user)) == tmp_path / "cache" / "layout"
        monkeypatch.delenv("CACHE_DIRECTORY")
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
        assert dbc_cache.default_dir() == tmp_path / "xdg" / "adhesion-edge" / "dbc-layout"
    finally:
        dbc_cache.configure(None)
    assert load_config().dbc.cache is True and load_config().dbc.cache_dir is None
    assert dbc_cache.directory() is None  # library use: no cache
    assert not isinstance(load_databases(load_config())[0], dbc_cache.DatabaseView)


# ------------------------------------------------------------------------------------------------
# (f) the per-frame path and a message only cantools can decode: identical with the views


def _blocks_equal(a, b) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.t, y.t)
        np.testing.assert_array_equal(x.speed, y.speed)
        np.testing.assert_array_equal(x.reset, y.reset)
        assert x.data.keys() == y.data.keys()
        for node in x.data:
            np.testing.assert_array_equal(x.data[node], y.data[node])
            np.testing.assert_array_equal(x.quality[node], y.quality[node])


@pytest.mark.parametrize("batch", [False, True], ids=["per_frame", "batch"])
def test_per_frame_path_and_a_big_endian_message_decode_identically_with_views(
    batch, tmp_path, cfg, monkeypatch
):
    monkeypatch.setattr(dbc_cache._folder, "warned", set())
    dbc = tmp_path / "big-endian.dbc"
    text = SENSORS.read_text(encoding="cp1252")
    old = " SG_ AccelX : 0|16@1- (0.0025,0) [-81.9175|81.9175]"
    assert text.index("BO_ 257 WS1_Accel") < text.index(old) < text.index("BO_ 273")  # WS1's is the first
    dbc.write_text(
        text.replace(old, " SG_ AccelX : 7|16@0- (0.0025,0) [-81.9175|81.9175]", 1), encoding="cp1252"
    )
    c = _cfg_with(dbc, cfg)
    log_path = tmp_path / "run.log"
    write_log(make_frames(duration=1.0), log_path)

    def run():
        r = replay(log_path, c, batch=batch, estimator=StandInEstimator(), keep_blocks=True)
        return r.blocks, r.stats["decoder"]

    dbc_cache.configure(None)
    ref_blocks, ref_stats = run()
    try:
        dbc_cache.configure(tmp_path / "layout")
        run()  # fills the cache
        dec = FrameDecoder(c)
        spec = dec.specs[257]
        assert isinstance(spec.message, dbc_cache.MessageView) and spec.layout is None  # cantools decodes it
        assert spec.message.get_signal_by_name("AccelX").byte_order == "big_endian"
        assert compile_layout(dec.specs[273].message) is not None  # the others stay compiled
        loads = dbc_cache.stats["real_loads"]
        blocks, stats = run()
        assert dbc_cache.stats["real_loads"] == loads + 1  # the views asked cantools for that decode
    finally:
        dbc_cache.configure(None)
    assert stats == ref_stats and ref_stats["nodes"]["WS1"]["accepted"] > 100
    _blocks_equal(blocks, ref_blocks)
