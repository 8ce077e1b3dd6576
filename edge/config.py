"""YAML configuration, validated at load into frozen dataclasses.

Every section of ``config/default.yaml`` is a dataclass below; the numerical core receives these
objects, never raw dicts. ``config/default.yaml`` (shipped inside the package, :mod:`edge.paths`) is
the one source of default values: a user's file and then ``--set`` options overlay it key by key
(:func:`load_config`). The dataclass defaults repeat the YAML's values only so that a section can be
built in code (``CanBusConfig(channel=...)``); ``tests/test_config.py`` holds them equal to the YAML.

Validation is strict: an unknown key, a wrong type, a missing value, a non-finite number or a value
outside its range raises :class:`~edge.errors.ConfigError` naming the file that set the key and the
dotted key path (``estimator.tuning.force_noise``). The YAML reader rejects duplicate keys and
bounds aliases (no "billion laughs"); error messages show values cut to a bounded length. It runs on
libyaml's parser where PyYAML has it (``yaml.cyaml.CParser``), with the bounded composition in Python
on top, and on PyYAML's pure-Python parser otherwise: the same values and the same checks (the
parsers word some syntax errors differently).

The same loader (:func:`load_dataclass`) validates simulator scenario files.

Constraints live in field metadata: ``field(metadata={"min": 0, "max": 1, "exclusive_min": True})``.
Adding a key is one line in ``config/default.yaml`` and one field here with the same default.
"""

from __future__ import annotations

import dataclasses
import math
import re
import reprlib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

import yaml

from edge.errors import ConfigError
from edge.paths import DEFAULT_CONFIG

T = TypeVar("T")


def _positive(**extra: Any) -> dict[str, Any]:
    return {"metadata": {"min": 0.0, "exclusive_min": True, **extra}}


def _nonneg(**extra: Any) -> dict[str, Any]:
    return {"metadata": {"min": 0.0, **extra}}


def _range(lo: float, hi: float, **extra: Any) -> dict[str, Any]:
    return {"metadata": {"min": lo, "max": hi, **extra}}


# --------------------------------------------------------------------------------------------
# Bounded text of a value for error messages

_SHOWN = reprlib.Repr()
_SHOWN.maxlevel, _SHOWN.maxdict, _SHOWN.maxlist, _SHOWN.maxtuple = 2, 4, 4, 4
_SHOWN.maxstring, _SHOWN.maxother, _SHOWN.maxlong = 40, 40, 40
SHOW_LIMIT = 60  # characters of a value an error message shows at most


def shown(value: Any) -> str:
    """``repr`` of ``value`` for an error message, bounded in length and in the work it takes (a
    deeply shared YAML structure is never walked whole)."""
    text = _SHOWN.repr(value)
    return text if len(text) <= SHOW_LIMIT else text[: SHOW_LIMIT - 3] + "..."


# --------------------------------------------------------------------------------------------
# Which file set each key (a user's file overlays the shipped default, then --set)

SET_OPTION = "--set"  # the source named in errors about a --set value


class Origins:
    """Source of every key of a layered config: the shipped default unless a later layer set it.

    ``file_for(key)`` is what errors name; ``user_source(key)`` is what ``config show`` marks.
    Keys are dotted paths as :func:`from_mapping` builds them (``nodes.WS1.timeout``,
    ``dbc.files[0]``); a key inherits the source of its nearest set ancestor (a list or a replaced
    node map is set as a whole).
    """

    def __init__(self, default: str) -> None:
        self.default = default
        self.by_key: dict[str, str] = {}
        self._file_for: dict[str | None, str] = {}  # answers of file_for since the last set()

    def set(self, key: str, source: str) -> None:
        """``key`` (and everything below it) now comes from ``source``."""
        self._file_for.clear()
        below = (key + ".", key + "[")
        for k in [k for k in self.by_key if k.startswith(below)]:
            del self.by_key[k]
        self.by_key.pop(key, None)  # re-inserted last: the order is the order of the layers
        self.by_key[key] = source

    def user_source(self, key: str) -> str | None:
        while key:
            if key in self.by_key:
                return self.by_key[key]
            key = _parent_key(key)
        return None

    def file_for(self, key: str | None) -> str:
        """The source of ``key``; for a section whose own check failed, the last layer that set a
        key inside it."""
        if not key:
            return self.default
        known = self._file_for.get(key)
        if known is not None:
            return known
        src = self.user_source(key)
        if src is None:
            below = [s for k, s in self.by_key.items() if k.startswith((key + ".", key + "["))]
            src = below[-1] if below else None
        self._file_for[key] = src = src or self.default
        return src


def _parent_key(key: str) -> str:
    m = re.match(r"^(.*)(?:\.[^.\[]*|\[\d+\])$", key)
    return m.group(1) if m else ""


def _file(file: str | Origins | None, key: str | None) -> str | None:
    return file.file_for(key) if isinstance(file, Origins) else file


# --------------------------------------------------------------------------------------------
# Generic loader


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _finite(value: float, key: str, file: str | Origins | None) -> float:
    if not math.isfinite(value):
        raise ConfigError(f"must be a finite number, got {value}", file=_file(file, key), key=key)
    return value


def _convert(value: Any, tp: Any, key: str, file: str | Origins | None) -> Any:
    """Convert ``value`` to type ``tp`` or raise ConfigError naming ``key``."""
    where = {"file": _file(file, key), "key": key}
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin is typing.Union or origin is types.UnionType:
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, key, file)
            except ConfigError:
                pass
        names = [("null" if a is type(None) else _type_name(a)) for a in args]
        raise ConfigError(f"value {shown(value)} does not fit any of {names}", **where)
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"must be one of {list(get_args(tp))}, got {shown(value)}", **where)
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"expected a list, got {type(value).__name__}", **where)
        args = get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"expected {len(args)} items, got {len(value)}", **where)
            return tuple(
                _convert(v, a, f"{key}[{i}]", file) for i, (v, a) in enumerate(zip(value, args, strict=True))
            )
        item = args[0] if args else Any
        items = [_convert(v, item, f"{key}[{i}]", file) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"expected a mapping, got {type(value).__name__}", **where)
        kt, vt = get_args(tp) or (Any, Any)

        def sub(k: Any) -> str:
            return f"{key}.{k if isinstance(k, str) and len(k) <= SHOW_LIMIT else shown(k)}"

        return {_convert(k, kt, sub(k), file): _convert(v, vt, sub(k), file) for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):  # already validated (a node built under its own name)
            return value
        return from_mapping(tp, value, key=key, file=file)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            # numbers written as strings ("1e-3" in YAML 1.1) are accepted explicitly
            if isinstance(value, str):
                try:
                    value = float(value)
                except ValueError:
                    raise ConfigError(f"expected a number, got {shown(value)}", **where) from None
            else:
                raise ConfigError(f"expected a number, got {shown(value)}", **where)
        try:
            value = float(value)
        except OverflowError:
            raise ConfigError(f"number too large, got {shown(value)}", **where) from None
        return _finite(value, key, file)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"expected an integer, got {shown(value)}", **where)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, got {shown(value)}", **where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"expected a string, got {shown(value)}", **where)
        return value
    raise ConfigError(f"unsupported config type {_type_name(tp)}", **where)


def _check_range(value: Any, meta: typing.Mapping[str, Any], key: str, file: str | Origins | None) -> None:
    if value is None or not isinstance(value, (int, float)) or isinstance(value, bool):
        return
    where = {"file": _file(file, key), "key": key}
    lo, hi = meta.get("min"), meta.get("max")
    if lo is not None:
        if meta.get("exclusive_min") and not value > lo:
            raise ConfigError(f"must be > {lo}, got {shown(value)}", **where)
        if not meta.get("exclusive_min") and not value >= lo:
            raise ConfigError(f"must be >= {lo}, got {shown(value)}", **where)
    if hi is not None and not value <= hi:
        raise ConfigError(f"must be <= {hi}, got {shown(value)}", **where)


_HINTS: dict[type, dict[str, Any]] = {}


def _type_hints(cls: type) -> dict[str, Any]:
    """``get_type_hints(cls)``, evaluated once per class (the annotations are strings: evaluating them
    was ~40 % of a config load)."""
    hints = _HINTS.get(cls)
    if hints is None:
        hints = _HINTS[cls] = get_type_hints(cls)
    return hints


def from_mapping(cls: type[T], data: Any, *, key: str = "", file: str | Origins | None = None) -> T:
    """Build dataclass ``cls`` from a mapping, strictly (unknown keys and missing values fail).

    ``file`` names the source in errors: a file name, or the :class:`Origins` of a layered config.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"expected a mapping for {cls.__name__}, got {type(data).__name__}",
            file=_file(file, key or None),
            key=key or None,
        )
    hints = _type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted((k for k in data if k not in fields), key=str)
    if unknown:
        name = unknown[0]
        if not isinstance(name, str) or len(name) > SHOW_LIMIT:
            name = shown(name)
        path = f"{key}.{name}" if key else str(name)
        raise ConfigError(
            f"unknown key '{name}' (allowed: {', '.join(sorted(fields))})", file=_file(file, path), key=path
        )
    kwargs = {}
    for name, f in fields.items():
        path = f"{key}.{name}" if key else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError("missing required value", file=_file(file, key or None), key=path)
            continue
        value = _convert(data[name], hints[name], path, file)
        _check_range(value, f.metadata, path, file)
        kwargs[name] = value
    where = {"file": _file(file, key or None), "key": key or None}
    try:
        obj = cls(**kwargs)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc), **where) from exc
    validate = getattr(obj, "validate", None)
    if callable(validate):
        try:
            validate()
        except ConfigError as exc:
            if exc.file is not None:
                raise
            # a validate() names its key but cannot know the file: add it
            at = exc.key or key or None
            msg = str(exc)
            suffix = f" (at key '{exc.key}')"
            msg = msg[: -len(suffix)] if exc.key and msg.endswith(suffix) else msg
            raise ConfigError(msg, file=_file(file, at), key=at) from exc
        except ValueError as exc:
            raise ConfigError(str(exc), **where) from exc
    return obj


# --------------------------------------------------------------------------------------------
# Reading YAML: strict and bounded

MAX_YAML_BYTES = 10_000_000  # a config, scenario or look-up file is a few kB
MAX_ALIASES = 100  # *alias uses per document
MAX_NODES = 100_000  # YAML nodes per document with every alias expanded (the default has ~1 000)


class _BoundedComposer(yaml.composer.Composer):
    """PyYAML's composer with aliases bounded in number and in what they expand to (a "billion laughs"
    document fails at once instead of growing exponentially). It composes from the parser's events, so
    it works on top of PyYAML's pure-Python parser and of libyaml's (``yaml.cyaml.CParser``) alike."""

    def __init__(self) -> None:
        super().__init__()
        self._aliases = 0
        self._expanded: dict[int, int] = {}

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise yaml.composer.ComposerError(
                    None, None, f"more than {MAX_ALIASES} aliases", self.peek_event().start_mark
                )
        node = super().compose_node(parent, index)
        if id(node) not in self._expanded:
            if isinstance(node, yaml.SequenceNode):
                size = 1 + sum(self._expanded.get(id(c), 1) for c in node.value)
            elif isinstance(node, yaml.MappingNode):
                size = 1 + sum(self._expanded.get(id(k), 1) + self._expanded.get(id(v), 1)
                               for k, v in node.value)
            else:
                size = 1
            if size > MAX_NODES:
                raise yaml.composer.ComposerError(
                    None, None, f"aliases expand to more than {MAX_NODES} nodes", node.start_mark
                )
            self._expanded[id(node)] = size
        return node


class _StrictConstructor(yaml.constructor.SafeConstructor):
    """``safe_load``'s constructor plus: duplicate keys are errors, ``.inf`` and ``.nan`` are errors."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # '<<' merges may be overridden by explicit keys
                key = self.construct_object(key_node, deep=deep)
                try:
                    first = seen.get(key)
                except TypeError:
                    continue  # an unhashable key: safe_load's own error follows
                if first is not None:
                    problem = f"duplicate key {shown(key)} (first at line {first + 1})"
                    raise yaml.constructor.ConstructorError(None, None, problem, key_node.start_mark)
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)

    def construct_finite_float(self, node: Any) -> float:
        value = self.construct_yaml_float(node)
        if not math.isfinite(value):
            raise yaml.constructor.ConstructorError(
                None, None, f"non-finite number {shown(node.value)} is not allowed", node.start_mark
            )
        return value


class _StrictResolver(yaml.resolver.Resolver):
    """``1e-3`` / ``2.0e6`` are numbers (YAML 1.2; YAML 1.1 reads them as strings)."""


_StrictConstructor.add_constructor("tag:yaml.org,2002:float", _StrictConstructor.construct_finite_float)
_StrictResolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


class _StrictLoader(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser, _BoundedComposer,
                    _StrictConstructor, _StrictResolver):
    """``safe_load`` plus the bounds and checks above, all in pure Python (the reference, and the
    fallback where PyYAML was built without libyaml)."""

    def __init__(self, stream: Any) -> None:
        yaml.reader.Reader.__init__(self, stream)
        yaml.scanner.Scanner.__init__(self)
        yaml.parser.Parser.__init__(self)
        _BoundedComposer.__init__(self)
        _StrictConstructor.__init__(self)
        _StrictResolver.__init__(self)


_CParser = getattr(getattr(yaml, "cyaml", None), "CParser", None) if yaml.__with_libyaml__ else None

if _CParser is not None:

    class _StrictCLoader(_BoundedComposer, _CParser, _StrictConstructor, _StrictResolver):  # type: ignore[misc, valid-type]
        """The same loader with libyaml's scanner and parser (C, ~8x faster on the default config).
        The nodes are composed by :class:`_BoundedComposer` from libyaml's events rather than by
        libyaml's own composer, so the alias bounds hold before anything is expanded, and deep nesting
        is Python's RecursionError rather than a C stack overflow."""

        def __init__(self, stream: Any) -> None:
            _CParser.__init__(self, stream)
            _BoundedComposer.__init__(self)
            _StrictConstructor.__init__(self)
            _StrictResolver.__init__(self)

    _LOADER: type = _StrictCLoader
else:  # pragma: no cover - PyYAML without libyaml
    _LOADER = _StrictLoader


def parse_yaml(text: str, *, source: str | None = None) -> Any:
    """Parse YAML ``text`` with the strict, bounded loader; any fault is a ConfigError naming ``source``."""
    if len(text) > MAX_YAML_BYTES:
        raise ConfigError(f"larger than {MAX_YAML_BYTES} bytes", file=source)
    try:
        return yaml.load(text, Loader=_LOADER)  # noqa: S506 - SafeLoader's parts, stricter
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = str(getattr(exc, "problem", None) or exc)[:200]
        if "maximum nesting depth" in problem:  # libyaml's own bound (1 000 levels)
            problem = "nested too deeply"
        raise ConfigError(f"invalid YAML{where}: {problem}", file=source) from None
    except RecursionError:
        raise ConfigError("invalid YAML: nested too deeply", file=source) from None


def read_yaml(path: str | Path) -> Any:
    """Read a YAML file with the strict loader; a missing or unparsable file is a ConfigError."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_YAML_BYTES:
            raise ConfigError(f"larger than {MAX_YAML_BYTES} bytes", file=str(path))
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("file not found", file=str(path)) from None
    except UnicodeDecodeError:
        raise ConfigError("not UTF-8 text", file=str(path)) from None
    except OSError as exc:
        raise ConfigError(f"cannot read file: {exc.strerror}", file=str(path)) from exc
    return parse_yaml(text, source=str(path))


def load_dataclass(cls: type[T], path: str | Path, *, overrides: dict | None = None) -> T:
    """Load YAML file ``path`` into dataclass ``cls``, applying nested ``overrides`` first."""
    data = read_yaml(path)
    if overrides:
        data = deep_merge(data or {}, overrides)
    return from_mapping(cls, data, file=str(path))


def deep_merge(base: dict, extra: dict) -> dict:
    """Recursively merge ``extra`` into a copy of ``base`` (mappings merge, other values replace)."""
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def parse_set_option(text: str) -> dict:
    """Turn ``a.b.c=value`` (value parsed as YAML) into ``{"a": {"b": {"c": value}}}``."""
    if "=" not in text:
        raise ConfigError(f"--set expects KEY=VALUE, got {shown(text)}")
    path, raw = text.split("=", 1)
    parts = path.strip().split(".")
    if not all(parts):
        raise ConfigError(f"--set expects a dotted key path, got {shown(path)}", file=SET_OPTION)
    value = parse_yaml(raw, source=f"{SET_OPTION} {path.strip()}")
    out: dict = {}
    node = out
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return out


# --------------------------------------------------------------------------------------------
# Vehicle (shared by the simulator and the estimator's nominal model)


@dataclass(frozen=True)
class CarBodyParams:
    mass: float = field(**_positive(max=2.0e5))  # kg
    yaw_inertia: float = field(**_positive(max=1.0e8))  # kg m^2
    roll_inertia: float = field(**_positive(max=1.0e7))  # kg m^2
    cog_height: float = field(**_range(0.0, 5.0))  # m above rail


@dataclass(frozen=True)
class BogieParams:
    mass: float = field(**_positive(max=5.0e4))  # kg, one bogie frame
    yaw_inertia: float = field(**_positive(max=1.0e6))  # kg m^2
    semi_wheelbase: float = field(**_positive(max=5.0))  # m, bogie centre to wheelset
    semi_bogie_centres: float = field(**_positive(max=30.0))  # m, car-body centre to bogie centre


@dataclass(frozen=True)
class WheelsetParams:
    mass: float = field(**_positive(max=1.0e4))  # kg
    yaw_inertia: float = field(**_positive(max=1.0e5))  # kg m^2
    rolling_radius: float = field(**_positive(max=1.5))  # r0, m
    contact_semi_spacing: float = field(**_positive(max=1.5))  # l0, m (half the contact-point distance)
    conicity: float = field(**_positive(max=1.0))  # equivalent conicity lambda_e
    contact_angle: float = field(**_range(0.0, 1.5))  # delta0, rad, for gravitational stiffness
    flangeway_clearance: float = field(**_positive(max=0.05))  # m, lateral play before flange contact
    flange_stiffness: float = field(**_positive(max=1.0e10))  # N/m, lateral stiffness past the clearance


@dataclass(frozen=True)
class PrimarySuspension:
    """Per axlebox (two per wheelset)."""

    kx: float = field(**_positive(max=1.0e10))  # longitudinal stiffness, N/m
    ky: float = field(**_positive(max=1.0e10))  # lateral stiffness, N/m
    cx: float = field(**_range(0.0, 1.0e8))  # longitudinal damping, N s/m
    cy: float = field(**_range(0.0, 1.0e8))  # lateral damping, N s/m
    semi_spacing: float = field(**_positive(max=3.0))  # lateral semi-spacing of the axleboxes (l_axlebox), m


@dataclass(frozen=True)
class SecondarySuspension:
    """Per bogie side (two per bogie) unless noted."""

    ky: float = field(**_range(0.0, 1.0e9))  # lateral stiffness, N/m
    cy: float = field(**_range(0.0, 1.0e8))  # lateral damper, N s/m
    kx: float = field(**_range(0.0, 1.0e9))  # longitudinal stiffness, N/m
    semi_spacing: float = field(**_positive(max=3.0))  # m
    # bogie-body bending (yaw) stiffness, N m/rad, per bogie
    yaw_stiffness: float = field(**_range(0.0, 1.0e9))
    yaw_damper: float = field(**_range(0.0, 1.0e9))  # yaw damper per side, N s/m (0 = none)
    yaw_damper_semi_spacing: float = field(**_positive(max=3.0))  # m
    # series (end-bush) stiffness of each yaw damper, N/m; 0 = an ideal damper (no series spring)
    yaw_damper_series_stiffness: float = field(default=0.0, **_range(0.0, 1.0e10))


@dataclass(frozen=True)
class ContactParams:
    """Hertz contact and Kalker linear-theory coefficients at nominal load (physics-facts sec. 2)."""

    semi_axis_a: float = field(**_positive(max=0.05))  # m, rolling direction
    semi_axis_b: float = field(**_positive(max=0.05))  # m, lateral
    shear_modulus: float = field(**_positive(max=1.0e12))  # Pa
    c11: float = field(**_positive(max=100.0))
    c22: float = field(**_positive(max=100.0))
    c23: float = field(**_range(0.0, 100.0))


@dataclass(frozen=True)
class VehicleParams:
    name: str
    car_body: CarBodyParams
    bogie: BogieParams
    wheelset: WheelsetParams
    primary: PrimarySuspension
    secondary: SecondarySuspension
    contact: ContactParams
    assumed: list[str] = field(default_factory=list)  # which values are assumptions, for the record

    @property
    def axle_load(self) -> float:
        """Static axle load W in N (total mass / 4 axles * g)."""
        total = self.car_body.mass + 2 * self.bogie.mass + 4 * self.wheelset.mass
        return total / 4.0 * 9.81


# --------------------------------------------------------------------------------------------
# CAN input, DBC and node map


@dataclass(frozen=True)
class CanBusConfig:
    interface: str = "virtual"  # any python-can interface name: socketcan, virtual, socketcand, slcan...
    channel: str = "adhesion-edge"
    bitrate: int = field(default=1_000_000, **_range(10_000, 8_000_000))
    fd: bool = False
    ignore_config: bool = True  # never let ~/.canrc or CAN_* env redirect the service's bus
    kernel_filters: bool = True  # pass the DBC's frame ids as can_filters (kernel filters on SocketCAN)
    receive_queue: int = field(default=20_000, **_range(1, 10_000_000))  # bounded; overflow is counted
    # s without any frame after which the reader re-opens the bus (0 = never): python-can's socketcand
    # driver does not notice a dropped TCP connection, it just goes quiet
    idle_reopen: float = field(default=0.0, **_range(0.0, 3600.0))
    extra: dict[str, Any] = field(default_factory=dict)  # more python-can kwargs (host, port, ...)


@dataclass(frozen=True)
class SignalRef:
    """Where one canonical channel comes from: a DBC message/signal and a factor to SI units."""

    message: str
    signal: str
    scale: float = field(default=1.0, **_range(-1.0e6, 1.0e6))  # DBC physical value x scale = SI


@dataclass(frozen=True)
class NodeConfig:
    name: str
    role: Literal["wheelset", "bogie"]
    index: int = field(metadata={"min": 1, "max": 4})  # wheelset 1..4 or bogie 1..2
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m from its body's centre, vehicle axes
    orientation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # roll, pitch, yaw sensor->vehicle
    # canonical channel (ax, ay, az, gx, gy, gz) -> source signal; missing channels are read as 0
    signals: dict[str, SignalRef] = field(default_factory=dict)
    counter_signal: str | None = "Counter"  # None for third-party boxes without E2E protection
    crc_signal: str | None = "CRC"
    status_message: str | None = None  # heartbeat message name, if the box sends one
    timeout: float = field(default=0.05, **_positive(max=10.0))  # s

    def validate(self) -> None:
        bad = set(self.signals) - {"ax", "ay", "az", "gx", "gy", "gz"}
        if bad:
            raise ConfigError(
                f"unknown channel {shown(sorted(bad)[0])} (use ax, ay, az, gx, gy, gz)",
                key=f"nodes.{self.name}.signals",
            )
        if self.role == "bogie" and self.index > 2:
            raise ConfigError(f"a bogie index is 1 or 2, got {self.index}", key=f"nodes.{self.name}.index")
        if any(abs(p) > 50.0 for p in self.position):
            raise ConfigError("a box sits within 50 m of its body's centre",
                              key=f"nodes.{self.name}.position")
        if any(abs(a) > 360.0 for a in self.orientation_deg):
            raise ConfigError("angles are within +-360 deg", key=f"nodes.{self.name}.orientation_deg")


@dataclass(frozen=True)
class GnssCanConfig:
    position_message: str = "GNSS_Position"
    motion_message: str = "GNSS_Motion"


@dataclass(frozen=True)
class DbcConfig:
    # relative to the file that sets them (then the embedded dbc/)
    files: list[str] = field(default_factory=lambda: ["../dbc/adhesion_sensors.dbc"], metadata={"path": True})
    strict: bool = True
    gnss: GnssCanConfig | None = field(default_factory=GnssCanConfig)
    # keep what the decoder reads from each DBC in a file cache (edge.decode.dbc_cache): no cantools import
    cache: bool = True
    # the cache's folder; null = dbc-layout beside the estimator design cache's default folder
    cache_dir: str | None = field(default=None, metadata={"path": True})


# --------------------------------------------------------------------------------------------
# Fixed-step alignment, conditioning, estimator, assessment


@dataclass(frozen=True)
class AlignConfig:
    step: float = field(default=0.005, **_range(1.0e-4, 0.1))  # s; the fixed step of the whole pipeline
    latency: float = field(default=0.02, **_range(0.0, 5.0))  # s a tick waits for late frames (frame time)
    hold_limit: float = field(default=0.05, **_positive(max=5.0))  # s a channel may be held before 'missing'
    reset_gap: float = field(default=0.5, **_positive(max=60.0))  # s of missing data resetting the estimators
    # ticks gathered before the live path calls the estimator (amortises its per-call cost; the
    # estimator is chunk-invariant, so the estimates do not depend on this value)
    block_ticks: int = field(default=10, **_range(1, 10_000))


@dataclass(frozen=True)
class ConditioningConfig:
    highpass_hz: float = field(default=1.0, **_positive(max=50.0))  # corner of the band-limited integration
    highpass_order: int = field(default=3, **_range(1, 8))
    lowpass_hz: float = field(default=20.0, **_positive(max=500.0))  # anti-noise corner before the estimator
    # yaw from the longitudinal accelerometer of a box mounted off the centre line (a_x = -psi'' y):
    # above this crossover (Hz) the box's yaw rate comes from a_x, below it from the gyro (2nd-order
    # complementary pair); null = gyro only. Worth it where a_x is the quieter yaw sensor: BMI088-class
    # at y = 1 m crosses over at ~1.1 Hz (edge/estimate/conditioning.py)
    yaw_from_accel_hz: float | None = field(default=None, **_positive(max=50.0))
    # m: boxes nearer the centre line than this keep the gyro only
    yaw_from_accel_min_offset: float = field(default=0.3, **_positive(max=5.0))
    # Hz: a wheelset with two boxes (one per axlebox) takes its yaw rate from the averaged gyros below
    # this and from the differential longitudinal acceleration (a_x,L - a_x,R) / (y_R - y_L) = psi''
    # above it (2nd-order complementary pair); null = averaged gyros only. The noise spectra of
    # BMI088-class boxes 2 m apart cross at ~1.1 Hz; the pair's gyro branch leaks a decade above its
    # crossover, so it sits below the conditioning's 1 Hz high-pass (docs/sensors.md)
    pair_yaw_crossover_hz: float | None = field(default=0.1, **_positive(max=50.0))


@dataclass(frozen=True)
class EstimatorTuning:
    force_noise: float = field(default=2.0e6, **_positive(max=1.0e12))  # random walk of F_FF, N/s^0.5
    moment_noise: float = field(default=2.0e6, **_positive(max=1.0e12))  # of M_FF, N m/s^0.5
    motion_noise: float = field(default=1.0e-3, **_positive(max=1.0e6))  # process noise on the motion states
    accel_noise: float = field(default=0.05, **_positive(max=1.0e3))  # measurement sd, m/s^2
    rate_noise: float = field(default=5.0e-4, **_positive(max=10.0))  # measurement sd, rad/s
    displacement_noise: float = field(default=2.0e-4, **_positive(max=1.0))  # m
    angle_noise: float = field(default=5.0e-5, **_positive(max=1.0))  # rad
    # how the model is sampled: "tustin" (trapezoidal, the conditioning filters' own calculus) or
    # "exact" (matrix exponential with the estimator's input hold); see edge/estimate/model.py
    discretisation: Literal["tustin", "exact"] = "exact"
    # rad/s^2, sd of the wheelset yaw acceleration: the 5th measurement a wheelset with two boxes adds
    # (null = not used); the BMI088-class pair's differential a_x noise through the conditioning
    yaw_acceleration_noise: float | None = field(default=6.0e-3, **_positive(max=1.0e3))


@dataclass(frozen=True)
class EstimatorConfig:
    gain: Literal["steady_state", "time_varying"] = "steady_state"
    include_damping: bool = True  # primary damping in the suspension forces (the paper neglects it)
    tuning: EstimatorTuning = field(default_factory=EstimatorTuning)
    divergence_limit: float = field(default=1.0e6, **_positive(max=1.0e12))  # |F| in N beyond which we reset
    # keep the design's sampled matrices and steady-state gains in a file cache (edge.estimate.design_cache)
    design_cache: bool = True
    # the cache's folder; null = $CACHE_DIRECTORY (systemd), else ~/.cache/adhesion-edge (XDG)
    design_cache_dir: str | None = field(default=None, metadata={"path": True})


@dataclass(frozen=True)
class CalibrationPoint:
    measure: float
    mu: float = field(**_positive(max=1.0))


@dataclass(frozen=True)
class ClassThresholds:
    low: float = field(default=0.15, **_positive(max=1.0))  # mu below this is 'low'
    very_low: float = field(default=0.05, **_positive(max=1.0))  # mu below this is 'very_low'

    def validate(self) -> None:
        if not self.very_low < self.low:
            raise ValueError("class thresholds need very_low < low")


@dataclass(frozen=True)
class AssessmentConfig:
    """The keys only one method reads carry ``metadata["method"]``: in YAML they sit under
    ``assessment.<method>`` (``assessment.creep_slope.fast_window``), and the flat spelling
    (``assessment.fast_window``) is accepted too (:func:`flatten_methods`)."""

    method: Literal["paper", "creep_slope"] = "creep_slope"
    window: float = field(default=4.0, **_positive(max=600.0))  # s; moving window (paper: a fixed 5 s boxcar)
    band_hz: tuple[float, float] = (1.5, 6.0)  # band-limit of the force estimates, Hz
    output_rate: float = field(default=10.0, **_positive(max=1000.0))  # estimates per second per wheelset
    calibration: list[CalibrationPoint] = field(default_factory=list)  # measure -> mu, monotonic
    # YAML written by `adhesion-edge calibrate` (wins over the list); relative to the file that sets it
    calibration_file: str | None = field(default="calibration.yaml", metadata={"path": True})
    classes: ClassThresholds = field(default_factory=ClassThresholds)
    speed_fallback: float = field(default=55.6, **_positive(max=150.0))  # m/s when GNSS has no speed
    min_speed: float = field(default=8.0, **_range(0.0, 150.0))  # m/s; below this no adhesion estimate
    window_kind: Literal["boxcar", "ewm"] = "ewm"  # moving window shape (ewm: same mean age)
    # creep_slope only: whose creep slope a wheelset reports: its own, its bogie's trailing wheelset
    # (less flange contact, a cleaner creep force), both wheelsets of the bogie pooled, or the trailing
    # wheelsets of all bogies pooled (vehicle_trailing)
    combine: Literal["own", "trailing", "bogie", "vehicle_trailing"] = field(
        default="vehicle_trailing", metadata={"method": "creep_slope"}
    )
    # creep_slope only: a second, shorter window (s); the reported measure is the smaller of the two, so
    # the estimate falls fast at a drop in adhesion and recovers at the slow pace (the safe side); null = off
    fast_window: float | None = field(default=1.0, **_positive(max=600.0, method="creep_slope"))
    # creep_slope only: weight of the large-creepage slope (F xi^3 / xi^4) in the measure, 0..1; it
    # falls below the plain slope when the creep force saturates (what separates low from very low)
    saturation_weight: float = field(default=0.25, **_range(0.0, 1.0, method="creep_slope"))
    # creep_slope only: this vehicle's creep-slope measure on dry rail (N, the median over dry running);
    # the measure is divided by it, so the look-up reads the slope relative to the vehicle's own dry
    # slope (docs/accuracy.md). null = the absolute slope. A per-vehicle value: calibrate it on the fleet
    dry_baseline: float | None = field(default=1.243e7, **_positive(max=1e12, method="creep_slope"))
    # creep_slope only: below this band-limited lateral creepage RMS (over the window; pooled like the
    # measure) a reading below the dry threshold cannot tell low from very low (every wet mu has the same
    # unsaturated slope; only saturation at larger creepage separates them), so its mu is reported as the
    # look-up's lowest level and flagged LOW_EXCITATION. null = off
    min_creepage_rms: float | None = field(default=1.6e-4, **_positive(max=1.0, method="creep_slope"))
    # s after every estimator (re)start during which samples do not enter the windowed moments: the
    # conditioning filters are primed with the first sample, which also takes that instant's motion for
    # a constant, and ring for about a second (3rd-order 1 Hz high-pass: slowest pole 0.32 s)
    settle: float = field(default=2.0, **_range(0.0, 600.0))

    def validate(self) -> None:
        lo, hi = self.band_hz
        if not 0.0 < lo < hi <= 500.0:
            raise ConfigError(f"needs 0 < low < high <= 500 Hz, got {shown(self.band_hz)}",
                              key="assessment.band_hz")


@dataclass(frozen=True)
class PlausibilityConfig:
    """Checks on decoded samples and frame times before estimation (edge/decode/plausibility.py)."""

    enabled: bool = True
    status_signal: str | None = "Status"  # per-sample status nibble of a sample message, if it has one
    accel_saturated_mask: int = field(default=1, metadata={"min": 0})  # status bits: accel saturated
    gyro_saturated_mask: int = field(default=2, metadata={"min": 0})  # status bits: gyro saturated
    fault_mask: int = field(default=12, metadata={"min": 0})  # status bits that void the whole sample
    # fraction of a signal's DBC half-range next to its end values read as saturated (full scale)
    full_scale_margin: float = field(default=0.01, metadata={"min": 0.0, "max": 1.0})
    limits: dict[str, float] = field(default_factory=dict)  # channel -> |value| limit, SI (optional)
    accel_rate: float = field(default=3000.0, **_positive())  # m/s^3, largest plausible change rate
    gyro_rate: float = field(default=16.0, **_positive())  # rad/s^2
    gradient_gap: float = field(default=0.05, **_positive())  # s; an older reference is not compared
    yaw_rate_tolerance: float = field(default=0.08, **_positive())  # rad/s between boxes of one bogie
    consistency_age: float = field(default=0.02, **_positive())  # s; peers' samples older are ignored
    min_peers: int = field(default=2, metadata={"min": 1})  # fresh peers needed to judge a box
    max_lead: float = field(default=0.025, **_positive())  # s a frame may be ahead of the timeline
    max_lag: float = field(default=0.1, **_positive())  # s a frame may be behind it
    step_nodes: int = field(default=2, metadata={"min": 1})  # nodes that must agree on a clock step
    step_frames: int = field(default=4, metadata={"min": 2})  # consecutive frames that must agree

    def validate(self) -> None:
        bad = set(self.limits) - {"ax", "ay", "az", "gx", "gy", "gz"}
        if bad:
            raise ValueError(f"unknown channel {sorted(bad)[0]!r} in limits (use ax, ay, az, gx, gy, gz)")
        for ch, v in self.limits.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"limits.{ch} must be a positive finite number")


# --------------------------------------------------------------------------------------------
# Events, GPS, Zenoh, store, recorder


@dataclass(frozen=True)
class EventConfig:
    open_after: float = field(default=1.0, **_range(0.0, 600.0))  # s at low class before an event opens
    close_after: float = field(default=2.0, **_range(0.0, 600.0))  # s back at dry before it closes
    hysteresis: float = field(default=0.02, **_range(0.0, 1.0))  # mu margin above 'low' needed to recover
    update_interval: float = field(default=5.0, **_positive(max=3600.0))  # s between 'updated' messages
    combine: Literal["leading", "any", "majority"] = "leading"  # vehicle-level view of wheelsets
    # s by which event start times and positions are moved back to undo the assessment's delay (with
    # onset_ratio: the delay of the measure's fall below onset_ratio x its dry level after the patch
    # starts); None = half the assessment window (a boxcar's mean age: where a step crosses the threshold)
    time_offset: float | None = field(default=0.55, **_range(0.0, 600.0))
    # s, the same for event ends (the start of the measure's final rise); None = time_offset
    end_offset: float | None = field(default=0.0, **_range(0.0, 600.0))
    # back-track an event's start to where the measure fell below this fraction of its median over the
    # onset_window s before (see edge/events/detector.py); None = start where the class turned low
    onset_ratio: float | None = field(default=0.9, **_positive(max=1.0))
    onset_window: float = field(default=5.0, **_positive(max=600.0))  # s, the dry level's window
    onset_lookback: float = field(default=20.0, **_positive(max=3600.0))  # s, how far back the start may move


@dataclass(frozen=True)
class GpsConfig:
    source: Literal["none", "gpsd", "nmea", "can"] = "can"
    host: str = "127.0.0.1"
    port: int = field(default=2947, **_range(1, 65535))
    # serial device (/dev/...) or file for source 'nmea'; a file is relative to the config that sets it
    nmea_path: str | None = field(default=None, metadata={"path": True})
    stale_after: float = field(default=3.0, **_positive(max=3600.0))  # s; older fixes are flagged stale
    reconnect_max: float = field(default=30.0, **_positive(max=3600.0))  # s, back-off ceiling


@dataclass(frozen=True)
class ZenohConfig:
    # relative to the file that sets it; None = zenoh defaults
    config_file: str | None = field(default="zenoh-peer.json5", metadata={"path": True})
    fleet: str = "demo-fleet"
    vehicle: str = "unit-001"
    key_prefix: str = "rail/{fleet}/{vehicle}"
    estimates_key: str = "adhesion/{wheelset}"
    events_key: str = "events/low-adhesion"
    status_key: str = "status"
    liveliness_key: str = "alive"
    publish_rate: float = field(default=2.0, **_positive(max=1000.0))  # estimate messages per s per wheelset
    estimates_express: bool = False  # Zenoh express for the estimate puts (see docs/performance-latency.md)
    status_interval: float = field(default=1.0, **_positive(max=3600.0))  # s
    history: int = field(default=1000, **_range(1, 1_000_000))  # events kept in the publisher cache
    delivery_key: str = "delivery/low-adhesion"  # under key_prefix: the receivers' ack queryable
    ack_timeout: float = field(default=2.0, **_positive(max=600.0))  # s a delivery query waits for its ack
    ack_retry: float = field(default=2.0, **_positive(max=3600.0))  # s between re-sends of unacked states
    ack_batch: int = field(default=50, **_range(1, 100_000))  # unacknowledged states offered per round


@dataclass(frozen=True)
class StoreConfig:
    path: str = "adhesion-events.sqlite"  # rel. to the working directory
    retention_days: float = field(default=30.0, **_positive(max=36_500.0))
    max_events: int = field(default=100_000, **_range(1, 100_000_000))
    busy_timeout: float = field(default=0.2, **_nonneg(max=600.0))  # s SQLite waits on a lock per write
    retry_interval: float = field(default=1.0, **_positive(max=3600.0))  # s between writes while degraded
    pending_max: int = field(default=1000, **_range(1, 10_000_000))  # event states held in memory


@dataclass(frozen=True)
class WatchConfig:
    """The control-centre watcher (``adhesion-edge watch``): what it accepts and keeps."""

    max_message: int = field(default=65536, **_range(1024, 1 << 30))  # bytes; larger is rejected
    queue_max: int = field(default=10_000, **_range(10, 100_000_000))  # messages waiting for the worker
    queue_bytes: int = field(default=16_000_000, **_range(65536, 1 << 40))  # bytes waiting, all messages
    estimates_retention: float = field(default=86400.0, **_positive(max=3.2e9))  # s of estimates kept
    estimates_max_rows: int = field(default=1_000_000, **_range(1, 10**12))  # estimate rows kept
    max_seq_rate: float = field(default=10.0, **_positive(max=1e6))  # event states per s of event time
    log_interval: float = field(default=10.0, **_positive(max=86400.0))  # s between rejection logs per reason


@dataclass(frozen=True)
class RecorderConfig:
    enabled: bool = False
    path: str = "blackbox/frames.log"  # candump -L format, rotated; rel. to the working directory
    max_bytes: int = field(default=20_000_000, **_range(1024, 10**12))
    max_files: int = field(default=5, **_range(1, 10_000))


@dataclass(frozen=True)
class ServiceConfig:
    vehicle_id: str = "unit-001"
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = "INFO"
    watchdog: bool = True  # feed the systemd watchdog from the estimator loop when WATCHDOG_USEC set


@dataclass(frozen=True)
class WaysideConfig:
    """The control centre's fleet view (edge/wayside): track sites, ingest limits, web page."""

    cell_m: float = field(default=200.0, **_positive())  # m, side of a track site's grid cell
    pass_gap: float = field(default=120.0, **_positive())  # s of a vehicle's silence in a site ending a pass
    report_confidence: float = field(default=0.5, **_positive(max=1.0))  # weight of one fresh report
    half_life: float = field(default=3600.0, **_positive())  # s in which a report's weight halves
    dry_passes_to_clear: int = field(default=2, metadata={"min": 1})  # dry passes that return a site to green
    recent_passes: int = field(default=8, metadata={"min": 1})  # passes kept per site for display
    clock: Literal["wall", "data"] = "wall"  # ages from the wall clock or from the latest data time
    key: str = "rail/**"  # key expression the control centre subscribes to
    key_prefix: str = "rail"  # estimates/events/status must arrive on <key_prefix>/<fleet>/<vehicle>/...
    vehicle_id_pattern: str = "^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"  # ids outside it are rejected
    max_payload_bytes: int = field(default=65536, metadata={"min": 256})  # larger messages are rejected
    queue_max: int = field(default=200_000, metadata={"min": 1000})  # messages waiting for ingest
    batch_max: int = field(default=5000, metadata={"min": 1})  # messages per store transaction
    batch_wait: float = field(default=0.02, metadata={"min": 0.0})  # s a short batch waits for more
    store_sites_interval: float = field(default=1.0, **_positive())  # s between writes of changed sites
    estimate_retention: float = field(default=86400.0, **_positive())  # s of raw estimates kept in the store
    map_max_features: int = field(default=4000, metadata={"min": 10})  # map items per reply before clustering
    tiles_url: str | None = None  # base-map tile URL template ({z}/{x}/{y}); None = plain background
    tiles_attribution: str = ""  # credit shown with the tiles
    vehicle_stale_after: float = field(default=300.0, **_positive())  # s after which a vehicle shows as stale


# --------------------------------------------------------------------------------------------
# Whole service config


MIN_AXLEBOX_SPAN = 0.5  # m: two boxes of one wheelset closer than this are not on opposite axleboxes


@dataclass(frozen=True)
class EdgeConfig:
    vehicle: VehicleParams
    nodes: list[NodeConfig]
    can: CanBusConfig = field(default_factory=CanBusConfig)
    dbc: DbcConfig = field(default_factory=DbcConfig)
    align: AlignConfig = field(default_factory=AlignConfig)
    conditioning: ConditioningConfig = field(default_factory=ConditioningConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    assessment: AssessmentConfig = field(default_factory=AssessmentConfig)
    events: EventConfig = field(default_factory=EventConfig)
    plausibility: PlausibilityConfig = field(default_factory=PlausibilityConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    zenoh: ZenohConfig = field(default_factory=ZenohConfig)
    store: StoreConfig = field(default_factory=StoreConfig)
    watch: WatchConfig = field(default_factory=WatchConfig)
    wayside: WaysideConfig = field(default_factory=WaysideConfig)
    recorder: RecorderConfig = field(default_factory=RecorderConfig)
    service: ServiceConfig = field(default_factory=ServiceConfig)
    source_file: str | None = None  # set by load_config; relative paths resolve against its folder

    def validate(self) -> None:
        if not self.nodes:
            raise ConfigError("the node map is empty: the service would estimate nothing", key="nodes")
        names = [n.name for n in self.nodes]
        if len(set(names)) != len(names):
            raise ValueError("node names must be unique")
        self._check_axlebox_pairs()
        nyquist = 0.5 / self.align.step
        c = self.conditioning
        if not c.lowpass_hz < nyquist:
            raise ConfigError(f"must be below the Nyquist frequency of align.step ({nyquist:g} Hz)",
                              key="conditioning.lowpass_hz")
        if not c.highpass_hz < c.lowpass_hz:
            raise ConfigError("must be below conditioning.lowpass_hz", key="conditioning.highpass_hz")
        if not self.assessment.band_hz[1] < nyquist:
            raise ConfigError(f"must be below the Nyquist frequency of align.step ({nyquist:g} Hz)",
                              key="assessment.band_hz")
        if self.assessment.output_rate > 1.0 / self.align.step:
            raise ConfigError(f"must be at most the tick rate 1 / align.step ({1.0 / self.align.step:g} /s)",
                              key="assessment.output_rate")

    def _check_axlebox_pairs(self) -> None:
        """A wheelset carries one box, or two: one on each axlebox (opposite sides of the centre line)."""
        by_ws: dict[int, list[NodeConfig]] = {}
        for n in self.nodes:
            if n.role == "wheelset":
                by_ws.setdefault(n.index, []).append(n)
        for ws, group in sorted(by_ws.items()):
            names = ", ".join(n.name for n in group)
            if len(group) > 2:
                raise ConfigError(f"wheelset {ws} has {len(group)} boxes ({names}): at most two, one per "
                                  "axlebox", key=f"nodes.{group[2].name}.index")
            if len(group) == 2:
                ya, yb = (float(n.position[1]) for n in group)
                if not (ya * yb < 0.0 and abs(ya - yb) >= MIN_AXLEBOX_SPAN):
                    raise ConfigError(
                        f"the two boxes of wheelset {ws} ({names}) sit on opposite axleboxes: position y of "
                        f"opposite sign and at least {MIN_AXLEBOX_SPAN:g} m apart, got {ya:g} and {yb:g} m",
                        key=f"nodes.{group[1].name}.position",
                    )

    def axlebox_pairs(self) -> dict[int, tuple[NodeConfig, NodeConfig | None]]:
        """Per wheelset index: (its box, the box on the other axlebox or None). With two boxes the
        first is the left-hand one (position y > 0), the second the right-hand one."""
        out: dict[int, list[NodeConfig]] = {}
        for n in self.nodes:
            if n.role == "wheelset":
                out.setdefault(n.index, []).append(n)
        pairs: dict[int, tuple[NodeConfig, NodeConfig | None]] = {}
        for ws, group in out.items():
            if len(group) == 1:
                pairs[ws] = (group[0], None)
            else:
                left, right = sorted(group, key=lambda n: -float(n.position[1]))
                pairs[ws] = (left, right)
        return pairs

    def resolve(self, relative: str) -> Path:
        """Resolve a path from the config. Paths set in a file were made absolute at load, against that
        file's folder; what is left (a ``--set`` value, a name the code asks for) resolves against the
        user's config file's folder, or the embedded config folder when there is none."""
        p = Path(relative)
        if p.is_absolute():
            return p
        base = Path(self.source_file).parent if self.source_file else DEFAULT_CONFIG.parent
        return base / p

    def node(self, name: str) -> NodeConfig:
        for n in self.nodes:
            if n.name == name:
                return n
        raise KeyError(name)

    def bogie_of(self, wheelset_index: int) -> int:
        """Bogie index carrying ``wheelset_index`` (wheelsets 1,2 -> bogie 1; 3,4 -> bogie 2)."""
        return (wheelset_index + 1) // 2

    def wheelset_position(self, wheelset_index: int) -> float:
        """Longitudinal position (m, forward +) of a wheelset from the car-body centre: wheelset 1
        leads bogie 1 (the front one), wheelset 2 trails it, 3 and 4 likewise on bogie 2."""
        b = self.vehicle.bogie
        centre = b.semi_bogie_centres if self.bogie_of(wheelset_index) == 1 else -b.semi_bogie_centres
        return centre + (b.semi_wheelbase if wheelset_index % 2 == 1 else -b.semi_wheelbase)


# --------------------------------------------------------------------------------------------
# Method-specific assessment keys: assessment.<method>.<key> in YAML, flat fields in code

ASSESSMENT_METHODS = ("creep_slope", "paper")


def method_keys() -> dict[str, str]:
    """Flat assessment key -> the method whose section it sits in (``fast_window`` -> ``creep_slope``)."""
    fields = dataclasses.fields(AssessmentConfig)
    return {f.name: f.metadata["method"] for f in fields if f.metadata.get("method")}


def flatten_methods(data: Any, source: str | None) -> Any:
    """``assessment.creep_slope.X`` -> ``assessment.X`` (the field), so both spellings load; the same key
    in both spellings in one file, or a key under the wrong method, is an error."""
    if not isinstance(data, dict) or not isinstance(data.get("assessment"), dict):
        return data
    given = data["assessment"]
    owner = method_keys()
    out = {k: v for k, v in given.items() if k not in ASSESSMENT_METHODS}
    for method in ASSESSMENT_METHODS:
        sub = given.get(method)
        where = f"assessment.{method}"
        if sub is None:
            continue
        if not isinstance(sub, dict):
            raise ConfigError(f"expected a mapping, got {type(sub).__name__}", file=source, key=where)
        for k, v in sub.items():
            if owner.get(k) != method:
                allowed = ", ".join(sorted(n for n, m in owner.items() if m == method)) or "none"
                name = k if isinstance(k, str) and len(k) <= SHOW_LIMIT else shown(k)
                raise ConfigError(f"unknown key '{name}' (allowed: {allowed})", file=source,
                                  key=f"{where}.{name}")
            if k in given:
                raise ConfigError(f"given twice, also as assessment.{k}", file=source, key=f"{where}.{k}")
            out[k] = v
    return {**data, "assessment": out}


# --------------------------------------------------------------------------------------------
# Layered loading: the shipped default, then a user's file, then --set

REPLACED_WHOLE = ("nodes",)  # a user's file gives the whole node map (the boxes its vehicle carries)


@dataclass(frozen=True)
class LoadedConfig:
    """A validated config with the source of each key (for ``adhesion-edge config show``)."""

    config: EdgeConfig
    data: dict  # the merged YAML tree that was validated (nodes as a mapping name -> node)
    origins: Origins
    user_file: str | None


def _overlay(base: dict, extra: dict, origins: Origins, source: str, prefix: str = "", *,
             whole: tuple[str, ...] = ()) -> dict:
    """``extra`` over a copy of ``base``, key by key; records ``source`` for every key it sets. A
    mapping merges into a mapping, except an empty one and the keys in ``whole``, which replace."""
    out = dict(base)
    for k, v in extra.items():
        path = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and v and isinstance(out.get(k), dict) and path not in whole:
            out[k] = _overlay(out[k], v, origins, source, path, whole=whole)
        else:
            out[k] = v
            origins.set(path, source)
    return out


def path_fields() -> list[tuple[str, str]]:
    """(section, key) of every field that holds a file path relative to the config that sets it."""
    out = []
    for sec in dataclasses.fields(EdgeConfig):
        tp = get_type_hints(EdgeConfig).get(sec.name)
        if dataclasses.is_dataclass(tp):
            out += [(sec.name, f.name) for f in dataclasses.fields(tp) if f.metadata.get("path")]
    return out


def _anchor_paths(data: dict, origins: Origins, base: str) -> None:
    """Relative paths resolve against the folder of the file that set them, then the embedded config
    folder. :meth:`EdgeConfig.resolve` knows one folder (that of ``base``, the user's file or the
    default), so a path found elsewhere is made absolute here: the default's ``../dbc/...`` under a
    user's file in another folder, or ``calibration.yaml`` in a user's copy of the default. A path
    found nowhere stays as written, for the error that names it (and decode's fallback to dbc/)."""
    from edge.paths import CONFIG_DIR

    def anchored(value: Any, source: str) -> Any:
        if not isinstance(value, str) or not value or value.startswith("/dev/") or Path(value).is_absolute():
            return value
        for folder in (Path(source).parent, CONFIG_DIR):
            candidate = folder / value
            if candidate.is_file():
                return value if source == base and folder == Path(base).parent else str(candidate.resolve())
        return value

    for section, key in path_fields():
        sec = data.get(section)
        if not isinstance(sec, dict) or key not in sec:
            continue
        source = origins.file_for(f"{section}.{key}")
        if source == SET_OPTION:
            source = base
        v = sec[key]
        sec[key] = [anchored(x, source) for x in v] if isinstance(v, list) else anchored(v, source)


def _read_mapping(path: Path) -> dict:
    data = read_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError("the config file must contain a mapping", file=str(path))
    if "source_file" in data:
        raise ConfigError("unknown key 'source_file'", file=str(path), key="source_file")
    return data


def load_layers(path: str | Path | None = None, overrides: list[str] | None = None) -> LoadedConfig:
    """The effective config: the embedded ``config/default.yaml``, a user's file ``path`` over it key by
    key (its ``nodes`` map, when it has one, replaces the default's whole), then ``overrides``
    (``key.path=value``, the CLI's ``--set``), validated at the end. Errors name the file (or ``--set``)
    that set the offending key."""
    origins = Origins(str(DEFAULT_CONFIG))
    data = flatten_methods(_read_mapping(DEFAULT_CONFIG), str(DEFAULT_CONFIG))
    user = str(path) if path else None
    if path and Path(path).resolve() != DEFAULT_CONFIG.resolve():
        layer = flatten_methods(_read_mapping(Path(path)), user)
        data = _overlay(data, layer, origins, user, whole=REPLACED_WHOLE)
    for text in overrides or []:
        data = _overlay(data, flatten_methods(parse_set_option(text), SET_OPTION), origins, SET_OPTION)
    base = user or str(DEFAULT_CONFIG)
    _anchor_paths(data, origins, base)
    tree = dict(data)
    nodes = tree.get("nodes")
    if isinstance(nodes, dict):
        # the node map name -> node; each node validated under its own name (nodes.WS1.timeout)
        built = []
        for name, node in nodes.items():
            key = f"nodes.{name}"
            if node is not None and not isinstance(node, dict):
                raise ConfigError(f"expected a mapping, got {type(node).__name__}",
                                  file=origins.file_for(key), key=key)
            if isinstance(node, dict) and "name" in node and node["name"] != name:
                raise ConfigError("a node's name is its key in the node map", file=origins.file_for(key),
                                  key=f"{key}.name")
            built.append(from_mapping(NodeConfig, {**(node or {}), "name": name}, key=key, file=origins))
        tree["nodes"] = built
    tree["source_file"] = base
    cfg = from_mapping(EdgeConfig, tree, file=origins)
    _check_files(cfg, origins)
    return LoadedConfig(config=cfg, data=data, origins=origins, user_file=user)


def _check_files(cfg: EdgeConfig, origins: Origins) -> None:
    """Files the service cannot run without are start-up errors, not warnings after which no event
    can open (the DBC files are checked when the decoder loads them)."""
    a = cfg.assessment
    if a.calibration_file:
        p = cfg.resolve(a.calibration_file)
        if not p.is_file():
            key = "assessment.calibration_file"
            raise ConfigError(f"calibration file not found: {p} (null = run uncalibrated)",
                              file=origins.file_for(key), key=key)


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> EdgeConfig:
    """Load and validate the service config: the embedded default, overlaid by the user's file ``path``
    and the ``--set`` strings ``overrides`` (:func:`load_layers`)."""
    return load_layers(path, overrides).config
