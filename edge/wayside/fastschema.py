"""A one-call JSON decoder + *acceptance* check built from a JSON Schema (msgspec), in front of the
full validator.

The fleet ingest checks every estimate (20 000 a second). orjson + fastjsonschema cost about 11 us
a message (the dict, then an ``isinstance`` per keyword and one ``set.remove`` per property for
``additionalProperties``). msgspec decodes straight into a typed ``Struct`` and checks the types,
constants, enums and bounds while parsing, in C: about 2 us, and one object per message (plus one
per nested object) instead of a dict of a dozen entries.

It only ever *accepts*: a document msgspec decodes satisfies the schema; one it refuses goes to the
full path (orjson, fastjsonschema), which gives the verdict, the counter and the message. The
combined check therefore accepts and rejects exactly what the full validator does, provided every
acceptance here is one the schema gives too. Where msgspec's rules differ from JSON Schema's it is
the stricter: an ``integer`` field refuses ``2.0`` (an integer to JSON Schema), ``const: 1``
refuses ``1.0``, a ``bool`` is never a number; each such document is decided by the full path.
Duplicate keys: msgspec checks every occurrence and keeps the last, as orjson does.

Supported keywords: ``type``, ``const``, ``enum``, ``required``, ``properties``,
``additionalProperties: false``, ``minimum``, ``maximum``, ``items``; annotations (``title``,
``description``, ``$id``, ``$schema``) are ignored. A schema with any other keyword (``$ref``,
``anyOf``, ``pattern``, an object without ``additionalProperties: false`` ...) gives ``None``: no
fast path, the full validator alone.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

import msgspec

_ANNOTATIONS = {"title", "description", "$id", "$schema", "$comment", "examples", "default"}
_SUPPORTED = {"type", "const", "enum", "required", "properties", "additionalProperties", "minimum",
              "maximum", "items"} | _ANNOTATIONS
_SCALARS = {"string": str, "integer": int, "number": float, "boolean": bool, "null": type(None)}


class UnsupportedSchemaError(Exception):
    """The schema uses a keyword this compiler does not handle."""


def compile_decoder(schema: dict, name: str = "Doc") -> msgspec.json.Decoder | None:
    """A msgspec JSON decoder whose successful decodes are exactly documents ``schema`` accepts
    (it may refuse some the schema accepts), or ``None`` if ``schema`` is outside the subset."""
    try:
        return msgspec.json.Decoder(_type(schema, name))
    except (UnsupportedSchemaError, TypeError, ValueError):
        return None


def _type(s: dict, name: str) -> Any:
    if not isinstance(s, dict) or set(s) - _SUPPORTED:
        raise UnsupportedSchemaError(sorted(set(s) - _SUPPORTED) if isinstance(s, dict) else s)
    types = s.get("type")
    alts = [types] if isinstance(types, str) else list(types) if types is not None else None
    if "const" in s or "enum" in s:
        vals = [s["const"]] if "const" in s else list(s["enum"])
        if "const" in s and "enum" in s or not vals or not all(type(v) in (str, int) for v in vals):
            raise UnsupportedSchemaError("const/enum other than strings and integers")
        fits = [_json_type(v) in alts or (_json_type(v) == "integer" and "number" in alts)
                for v in vals] if alts is not None else [True]
        if not all(fits):
            raise UnsupportedSchemaError("const/enum outside its type")
        return Literal[tuple(vals)]
    if alts is None:
        raise UnsupportedSchemaError("no type")
    out = []
    for t in alts:
        if t in ("integer", "number"):
            meta = {k: s[k] for k in ("minimum", "maximum") if k in s}
            base = _SCALARS[t]
            out.append(Annotated[base, msgspec.Meta(ge=meta.get("minimum"), le=meta.get("maximum"))]
                       if meta else base)
        elif t in _SCALARS:
            out.append(_SCALARS[t])
        elif t == "array":
            out.append(list[_type(s["items"], name + "Item")] if "items" in s else list)
        elif t == "object":
            out.append(_struct(s, name))
        else:
            raise UnsupportedSchemaError(t)
    if "integer" in alts and "number" in alts:
        raise UnsupportedSchemaError("integer and number together")
    return out[0] if len(out) == 1 else Union[tuple(out)]  # noqa: UP007 - built at run time


def _struct(s: dict, name: str) -> type:
    if s.get("additionalProperties") is not False:
        raise UnsupportedSchemaError("an object must say additionalProperties: false")
    required = set(s.get("required") or ())
    props = s.get("properties") or {}
    if required - set(props):
        raise UnsupportedSchemaError("required property without a schema")
    fields = []
    for prop, sub in props.items():
        t = _type(sub, name + prop.title().replace("_", ""))
        if prop in required:
            fields.append((prop, t))
        else:
            fields.append((prop, Union[t, msgspec.UnsetType], msgspec.UNSET))  # noqa: UP007
    return msgspec.defstruct(name, fields, kw_only=True, forbid_unknown_fields=True)


def _json_type(v) -> str:
    return "string" if type(v) is str else "integer"
