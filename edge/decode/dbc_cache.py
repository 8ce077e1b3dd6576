"""A file cache of what the decoder reads from each DBC, so that start-up need not import cantools.

``import cantools`` costs ~0.2-0.3 s on a small machine (its package ``__init__`` imports
``cantools.tester``, which imports python-can: ``importlib.metadata``, ``can.io``, ``asyncio``...) and
parsing the sensor DBC another ~0.06-0.1 s. The decoder (:mod:`edge.decode.frame`,
:mod:`edge.decode.batch`) reads only a few plain attributes of cantools' ``Message``, ``Signal`` and
conversion objects, so those are kept in a JSON file per DBC, named by a SHA-256 of

* the DBC file's bytes exactly, its suffix (cantools picks the parser and the text encoding by it) and
  ``dbc.strict``,
* which cantools would parse it: the name of its ``dist-info`` folder (name and version) and the size
  and modification time of the parser's and the object model's source files, all found with
  ``importlib.util.find_spec`` (which does not import the package; ``importlib.metadata`` would cost
  ~0.05 s itself),
* a format number (:data:`FORMAT`).

A hit builds read-only views (:class:`DatabaseView`, :class:`MessageView`, :class:`SignalView`,
:class:`ConversionView`) with the same attribute names, values and types as cantools gives (tested
attribute by attribute against cantools on every shipped and fixture DBC). Anything a view does not
hold -- ``Message.decode`` (the per-frame path calls it for messages
:func:`edge.decode.frame.compile_layout` cannot compile: big-endian, float, multiplexed), a choice
name, any other attribute -- imports cantools then, parses the same bytes the key was made of and
answers from the real object: only slower, never different.

A miss (no file, another DBC, another cantools) parses with cantools from the bytes that were hashed,
returns the real database and writes the file atomically (temporary file, then rename). A file is
used only if it is valid JSON of exactly the expected shape and types and its own copy of the key
equals the key asked for; anything else (damaged, truncated, foreign) is logged and parsed again.
The file is written only when the views built from it equal the real objects (a conversion of a kind
this module does not know, say, means no file and cantools at every start).

The cache is off until :func:`configure` names a folder (the service and the ``replay`` command do,
from ``dbc.cache`` / ``dbc.cache_dir``); library use and the tests parse with cantools, as before. A
folder that cannot be created or written means "no cache", with the reason logged once, never an
error. At most :data:`MAX_FILES` files are kept (the oldest removed when a new one is written).
"""

from __future__ import annotations

import hashlib
import importlib.util
import io
import json
import logging
import os
import threading
from pathlib import Path
from typing import Any

from edge.cachefolder import CacheFolder

log = logging.getLogger(__name__)

FORMAT = 1  # bump when what is stored, or how it is keyed, changes
SUBDIR = "dbc-layout"
MAX_FILES = 64  # one file of ~5-50 kB per DBC (and per edit of it); beyond this the oldest are removed
# the cantools sources whose change could change what a parse gives (size and mtime go into the key;
# a file absent in this version is keyed as absent)
_CANTOOLS_FILES = (
    "database/__init__.py",
    "database/conversion.py",
    "database/utils.py",
    "database/can/database.py",
    "database/can/formats/dbc/dbc_loader.py",
    "database/can/formats/dbc.py",  # (the DBC parser's place in older cantools)
    "database/can/message.py",
    "database/can/signal.py",
)

_folder = CacheFolder("DBC layout cache", SUBDIR, log)
stats = {"hits": 0, "misses": 0, "rejected": 0, "write_failures": 0, "uncacheable": 0, "real_loads": 0}


# ------------------------------------------------------------------------------------------------
# configuration (edge.cachefolder, as the estimator design cache)


def default_dir() -> Path | None:
    """``dbc-layout`` beside the estimator design cache's default folder (``$CACHE_DIRECTORY`` under
    systemd, else ``$XDG_CACHE_HOME/adhesion-edge`` or ``~/.cache/adhesion-edge``); None without a
    home to put it in."""
    return _folder.default_dir()


def configure(directory: str | Path | None) -> Path | None:
    """Use ``directory`` for the cache (created if missing), or no cache when it is None or unusable.
    Returns the directory in use."""
    return _folder.configure(directory)


def configure_from(cfg: Any) -> Path | None:
    """:func:`configure` from a loaded config: ``dbc.cache`` (on/off) and ``dbc.cache_dir``
    (null = :func:`default_dir`)."""
    return _folder.configure_from(cfg, cfg.dbc.cache, cfg.dbc.cache_dir)


def directory() -> Path | None:
    return _folder.path


_note = _folder.note


# ------------------------------------------------------------------------------------------------
# keying


_CANTOOLS_ID: str | None = None


def cantools_identity() -> str:
    """Which cantools would parse a DBC, without importing it: its ``dist-info`` folder name(s) and the
    size and mtime of its parser and object-model sources. '' when cantools cannot be found."""
    global _CANTOOLS_ID
    if _CANTOOLS_ID is None:
        parts: list[Any] = []
        spec = importlib.util.find_spec("cantools")
        locations = list(spec.submodule_search_locations or []) if spec is not None else []
        if locations:
            pkg = Path(locations[0])
            try:
                parts.append(
                    sorted(
                        n
                        for n in os.listdir(pkg.parent)
                        if n.startswith("cantools-") and n.endswith((".dist-info", ".egg-info"))
                    )
                )
            except OSError:
                parts.append(None)
            parts.append(str(pkg))
            for rel in _CANTOOLS_FILES:
                try:
                    st = (pkg / rel).stat()
                    parts.append((rel, st.st_size, st.st_mtime_ns))
                except OSError:
                    parts.append((rel, None))
        _CANTOOLS_ID = repr(parts) if locations else ""
    return _CANTOOLS_ID


def key(data: bytes, suffix: str, strict: bool) -> str:
    """The SHA-256 naming the parse of a DBC of these bytes, suffix and strictness by this cantools."""
    h = hashlib.sha256(repr((FORMAT, suffix.lower(), bool(strict), cantools_identity())).encode())
    h.update(b"\0")
    h.update(data)
    return h.hexdigest()


# ------------------------------------------------------------------------------------------------
# the views


class _Lazy:
    """Shared by the views: anything not held is read from the real cantools object (parsed on first
    need). Private and special names are never delegated (copy, pickle and friends probe them)."""

    __slots__ = ()

    def _real(self) -> Any:  # pragma: no cover - each view defines it
        raise NotImplementedError

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._real(), name)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")


CONVERSION_KINDS = {
    "IdentityConversion": "identity",
    "LinearIntegerConversion": "linear_integer",
    "LinearConversion": "linear",
    "NamedSignalConversion": "named",
}


class ConversionView(_Lazy):
    """A signal's raw -> scaled conversion: ``kind`` (identity, linear_integer, linear, named), ``scale``,
    ``offset``, ``is_float``; a named one's numeric conversion as ``_conversion`` (as cantools)."""

    __slots__ = ("kind", "scale", "offset", "is_float", "_conversion", "_signal", "_inner")

    def __init__(self, doc: dict, signal: SignalView, inner: bool = False) -> None:
        for name in CONVERSION_FIELDS:
            object.__setattr__(self, name, doc[name])
        sub = ConversionView(doc["inner"], signal, True) if doc["kind"] == "named" else None
        object.__setattr__(self, "_conversion", sub)
        object.__setattr__(self, "_signal", signal)
        object.__setattr__(self, "_inner", inner)

    def _real(self) -> Any:
        conv = self._signal._real().conversion
        return conv._conversion if self._inner else conv

    def raw_to_scaled(self, raw_value: Any, decode_choices: bool = True) -> Any:
        """cantools' arithmetic: identity -> the raw value, linear -> ``raw * scale + offset``; a choice
        name (named, ``decode_choices``) from cantools."""
        kind = self.kind
        if kind == "named":
            if decode_choices:
                return self._real().raw_to_scaled(raw_value, True)
            return self._conversion.raw_to_scaled(raw_value, False)
        if kind == "identity":
            return raw_value
        return raw_value * self.scale + self.offset

    def __repr__(self) -> str:
        return f"ConversionView({self.kind}, scale={self.scale!r}, offset={self.offset!r})"


class SignalView(_Lazy):
    __slots__ = (
        "name",
        "start",
        "length",
        "byte_order",
        "is_float",
        "is_signed",
        "minimum",
        "maximum",
        "conversion",
        "_message",
        "_index",
    )

    def __init__(self, d: dict, message: MessageView, index: int) -> None:
        for name in SIGNAL_FIELDS:
            object.__setattr__(self, name, d[name])
        object.__setattr__(self, "_message", message)
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "conversion", ConversionView(d["conversion"], self))

    def _real(self) -> Any:
        return self._message._real().signals[self._index]

    def __repr__(self) -> str:
        return f"SignalView({self.name!r}, start={self.start}, length={self.length})"


class MessageView(_Lazy):
    __slots__ = (
        "name",
        "frame_id",
        "is_extended_frame",
        "length",
        "signals",
        "_multiplexed",
        "_by_name",
        "_database",
        "_index",
    )

    def __init__(self, d: dict, database: DatabaseView, index: int) -> None:
        for name in MESSAGE_ATTRS:
            object.__setattr__(self, name, d[name])
        object.__setattr__(self, "_multiplexed", d["is_multiplexed"])
        object.__setattr__(self, "_database", database)
        object.__setattr__(self, "_index", index)
        signals = [SignalView(s, self, i) for i, s in enumerate(d["signals"])]
        object.__setattr__(self, "signals", signals)
        object.__setattr__(self, "_by_name", {s.name: s for s in signals})  # the last of a name, as cantools

    def is_multiplexed(self) -> bool:
        return self._multiplexed

    def get_signal_by_name(self, name: str) -> SignalView:
        return self._by_name[name]  # KeyError when absent, as cantools

    def decode(self, *args: Any, **kwargs: Any) -> Any:
        """cantools' own ``Message.decode`` (imports and parses on first use)."""
        return self._real().decode(*args, **kwargs)

    def _real(self) -> Any:
        return self._database._real().messages[self._index]

    def __repr__(self) -> str:
        return f"MessageView({self.name!r}, frame_id=0x{self.frame_id:x})"


class DatabaseView(_Lazy):
    """The messages of one DBC as views; the real cantools database parsed on first need."""

    __slots__ = ("messages", "path", "_data", "_strict", "_db", "_db_lock")

    def __init__(self, doc: dict, path: Path, data: bytes, strict: bool) -> None:
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "_data", data)
        object.__setattr__(self, "_strict", strict)
        object.__setattr__(self, "_db", None)
        object.__setattr__(self, "_db_lock", threading.Lock())
        object.__setattr__(self, "messages", [MessageView(m, self, i) for i, m in enumerate(doc["messages"])])

    def _real(self) -> Any:
        db = self._db
        if db is None:
            with self._db_lock:
                db = self._db
                if db is None:
                    db = parse(self.path, self._data, self._strict)
                    stats["real_loads"] += 1
                    object.__setattr__(self, "_db", db)
        return db

    def __repr__(self) -> str:
        return f"DatabaseView({str(self.path)!r}, {len(self.messages)} messages)"


SIGNAL_FIELDS = ("name", "start", "length", "byte_order", "is_float", "is_signed", "minimum", "maximum")
MESSAGE_ATTRS = ("name", "frame_id", "is_extended_frame", "length")  # a message's plain attributes
MESSAGE_FIELDS = (*MESSAGE_ATTRS, "is_multiplexed", "signals")
CONVERSION_FIELDS = ("kind", "scale", "offset", "is_float")


# ------------------------------------------------------------------------------------------------
# parse, describe, check


def parse(path: Path, data: bytes, strict: bool) -> Any:
    """cantools' ``load_file(path, strict=strict)`` on exactly ``data`` (the bytes that were hashed):
    the format and encoding ``load_file`` picks from the name, the text read as ``open`` reads it."""
    import cantools.database as cdb

    resolve = getattr(cdb, "_resolve_database_format_and_encoding", None)
    if resolve is None:  # another cantools layout: its own file reader
        return cdb.load_file(str(path), strict=strict)
    database_format, encoding = resolve(None, None, str(path))
    with io.TextIOWrapper(io.BytesIO(data), encoding=encoding, errors="replace") as fin:
        return cdb.load(fin, database_format, strict=strict)


def _conversion_doc(conv: Any, inner: bool = False) -> dict | None:
    kind = CONVERSION_KINDS.get(type(conv).__name__)
    if kind is None or type(conv).__module__ != "cantools.database.conversion" or (inner and kind == "named"):
        return None
    doc = {"kind": kind, "scale": conv.scale, "offset": conv.offset, "is_float": conv.is_float}
    if kind == "named":
        sub = _conversion_doc(conv._conversion, inner=True)
        if sub is None:
            return None
        doc["inner"] = sub
    return doc


def describe(db: Any) -> dict | None:
    """The document stored for a cantools database; None when it holds something the views cannot
    represent (an unknown conversion kind)."""
    messages = []
    for m in db.messages:
        signals = []
        for s in m.signals:
            conv = _conversion_doc(s.conversion)
            if conv is None:
                return None
            signals.append({**{n: getattr(s, n) for n in SIGNAL_FIELDS}, "conversion": conv})
        plain = {n: getattr(m, n) for n in MESSAGE_ATTRS}
        messages.append({**plain, "is_multiplexed": m.is_multiplexed(), "signals": signals})
    return {"messages": messages}


def _same(a: Any, b: Any) -> bool:
    """Equal value and type (NaN equal to NaN: the same bits as far as the decoder can tell)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float) and a != a:
        return b != b
    return a == b


def mismatches(view: Any, real: Any) -> list[str]:
    """Every attribute the decoder reads on which ``view`` (a :class:`DatabaseView`) and ``real`` (the
    cantools database) differ in value or type; [] when they agree."""
    out = []
    if len(view.messages) != len(real.messages):
        return [f"{len(view.messages)} messages, cantools {len(real.messages)}"]
    for mv, mr in zip(view.messages, real.messages, strict=True):
        for n in MESSAGE_ATTRS:
            if not _same(getattr(mv, n), getattr(mr, n)):
                out.append(f"{mr.name}.{n}")
        if not _same(mv.is_multiplexed(), mr.is_multiplexed()):
            out.append(f"{mr.name}.is_multiplexed()")
        if len(mv.signals) != len(mr.signals):
            out.append(f"{mr.name}.signals")
            continue
        for sv, sr in zip(mv.signals, mr.signals, strict=True):
            where = f"{mr.name}.{sr.name}"
            for n in SIGNAL_FIELDS:
                if not _same(getattr(sv, n), getattr(sr, n)):
                    out.append(f"{where}.{n}")
            if mv.get_signal_by_name(sr.name).name != mr.get_signal_by_name(sr.name).name:
                out.append(f"{where} by name")
            cv, cr = sv.conversion, sr.conversion
            pairs = [(cv, cr)] + ([(cv._conversion, cr._conversion)] if cv.kind == "named" else [])
            for v, r in pairs:
                if CONVERSION_KINDS.get(type(r).__name__) != v.kind:
                    out.append(f"{where}.conversion kind")
                for n in ("scale", "offset", "is_float"):
                    if not _same(getattr(v, n), getattr(r, n)):
                        out.append(f"{where}.conversion.{n}")
                for raw in (0, 1, -1, 7, 255, -32768, 32767, 1 << 20):
                    if not _same(v.raw_to_scaled(raw, False), r.raw_to_scaled(raw, False)):
                        out.append(f"{where}.conversion.raw_to_scaled({raw})")
                        break
    return out


def _number(x: Any) -> bool:
    return type(x) in (int, float)


def _check_conversion(c: Any, inner: bool) -> None:
    if not isinstance(c, dict):
        raise ValueError("a conversion is not an object")
    want = set(CONVERSION_FIELDS) | ({"inner"} if c.get("kind") == "named" else set())
    if set(c) != want:
        raise ValueError(f"a conversion holds {sorted(c)}")
    kinds = set(CONVERSION_KINDS.values()) - ({"named"} if inner else set())
    if (
        c["kind"] not in kinds
        or not _number(c["scale"])
        or not _number(c["offset"])
        or type(c["is_float"]) is not bool
    ):
        raise ValueError("a conversion has a wrong kind or type")
    if c["kind"] == "named":
        _check_conversion(c["inner"], True)


def check(doc: Any, k: str) -> None:
    """Raise ValueError unless ``doc`` is a stored document of exactly the expected shape for key ``k``."""
    if not isinstance(doc, dict) or set(doc) != {"format", "key", "messages"}:
        raise ValueError("not a DBC layout document")
    if doc["format"] != FORMAT or type(doc["format"]) is not int:
        raise ValueError(f"format {doc['format']!r}, expected {FORMAT}")
    if doc["key"] != k:
        raise ValueError("its key differs")
    if not isinstance(doc["messages"], list):
        raise ValueError("messages is not a list")
    for m in doc["messages"]:
        if not isinstance(m, dict) or set(m) != set(MESSAGE_FIELDS):
            raise ValueError("a message has other fields")
        if (
            type(m["name"]) is not str
            or type(m["frame_id"]) is not int
            or type(m["length"]) is not int
            or type(m["is_extended_frame"]) is not bool
            or type(m["is_multiplexed"]) is not bool
            or not isinstance(m["signals"], list)
        ):
            raise ValueError(f"message {m.get('name')!r} has a wrong type")
        for s in m["signals"]:
            if not isinstance(s, dict) or set(s) != {*SIGNAL_FIELDS, "conversion"}:
                raise ValueError(f"a signal of {m['name']!r} has other fields")
            if (
                type(s["name"]) is not str
                or type(s["start"]) is not int
                or type(s["length"]) is not int
                or s["byte_order"] not in ("little_endian", "big_endian")
                or type(s["is_float"]) is not bool
                or type(s["is_signed"]) is not bool
                or not all(s[n] is None or _number(s[n]) for n in ("minimum", "maximum"))
            ):
                raise ValueError(f"signal {m['name']}.{s.get('name')!r} has a wrong type")
            if s["length"] < 1 or s["start"] < 0:
                raise ValueError(f"signal {m['name']}.{s['name']} has a bad bit field")
            _check_conversion(s["conversion"], False)


# ------------------------------------------------------------------------------------------------
# load


def _read(path: Path, k: str) -> dict | None:
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        return None
    except OSError as exc:
        stats["rejected"] += 1
        log.warning("DBC layout cache: %s unreadable (%s); parsing the DBC", path, exc.strerror or exc)
        return None
    try:
        doc = json.loads(raw)
        check(doc, k)
        return doc
    except Exception as exc:  # noqa: BLE001 - any damage means "parse again", never a failure
        stats["rejected"] += 1
        log.warning("DBC layout cache: %s rejected (%s); parsing the DBC", path.name, exc)
        return None


def _store(path: Path, doc: dict) -> None:
    def write(fh) -> None:
        fh.write(json.dumps(doc, separators=(",", ":")).encode("utf-8"))

    if not _folder.store(path, write, MAX_FILES, "cantools at each start"):
        stats["write_failures"] += 1


def load(path: Path, strict: bool) -> Any:
    """The database of DBC ``path``: views from the cache when it holds this file's parse, else cantools'
    database (stored for the next start). Raises what reading and parsing raise (FileNotFoundError,
    cantools' parser errors), as ``cantools.database.load_file`` would."""
    path = Path(path)
    folder = _folder.path
    if folder is None:
        import cantools.database as cdb

        return cdb.load_file(str(path), strict=strict)
    with open(path, "rb") as fh:
        data = fh.read()
    k = key(data, path.suffix, strict)
    if not cantools_identity():  # no cantools to key by: parse (and fail) as without the cache
        return parse(path, data, strict)
    file = folder / f"{k[:40]}.json"
    doc = _read(file, k)
    if doc is not None:
        stats["hits"] += 1
        return DatabaseView(doc, path, data, strict)
    stats["misses"] += 1
    db = parse(path, data, strict)
    if not hasattr(db, "messages"):
        return db
    body = describe(db)
    if body is None:
        stats["uncacheable"] += 1
        _note(f"kind:{path}", "DBC layout cache: %s has a conversion of an unknown kind; not cached", path)
        return db
    doc = {"format": FORMAT, "key": k, **body}
    try:
        stored = json.loads(json.dumps(doc))
        check(stored, k)
        bad = mismatches(DatabaseView(stored, path, data, strict), db)
    except Exception as exc:  # noqa: BLE001 - not representable: never stored
        bad = [str(exc)]
    if bad:
        stats["uncacheable"] += 1
        _note(
            f"same:{path}",
            "DBC layout cache: %s not cached (the views would differ: %s)",
            path,
            ", ".join(bad[:3]),
        )
        return db
    _store(file, doc)
    return db
