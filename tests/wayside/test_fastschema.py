"""The ingest's one-call estimate decoder (msgspec, built from config/schemas/estimate.schema.json)
accepts only what the JSON Schema accepts, and the ingest as a whole accepts and rejects exactly what
the JSON Schema (fastjsonschema over orjson's parse) does, over a few thousand mutated estimates."""

from __future__ import annotations

import itertools
import json

import orjson
import pytest

from edge.config import WaysideConfig
from edge.wayside.fastschema import compile_decoder
from edge.wayside.ingest import SCHEMAS, FleetIngest, compile_validators

BASE = {"schema": "adhesion-edge/estimate", "schema_version": 1, "fleet": "f", "vehicle": "v1",
        "t": 1.8e9, "wheelset": 2, "mu": 0.3, "adhesion_class": "dry", "confidence": 0.9, "quality": 0,
        "speed": 20.0, "position": {"fix": "3d", "lat": 52.0, "lon": -1.2, "fix_age": 0.2}}
VALUES = [None, True, False, 0, 1, -1, 2, 1.0, 2.0, 0.0, -0.5, 0.5, 1.5, 1e300, 10**19, "", "x", "dry",
          "very_low", "3d", "adhesion-edge/estimate", [], ["a"], [1], {}, {"fix": "3d"}, {"lat": "x"}]
OPTIONAL = ["lateral_force", "yaw_moment", "measure", "quality_flags", "extra", "Position"]
POSITION_KEYS = ["fix", "lat", "lon", "fix_age", "distance_since_fix", "heading"]


def mutations():
    yield BASE
    for k in BASE:
        yield {x: v for x, v in BASE.items() if x != k}  # each field missing
    for k, v in itertools.product(list(BASE) + OPTIONAL, VALUES):
        yield dict(BASE, **{k: v})
    for k, v in itertools.product(POSITION_KEYS, VALUES):
        yield dict(BASE, position=dict(BASE["position"], **{k: v}))
    for k in BASE["position"]:
        yield dict(BASE, position={x: v for x, v in BASE["position"].items() if x != k})


@pytest.fixture(scope="module")
def checks():
    decoder = compile_decoder(json.loads((SCHEMAS / "estimate.schema.json").read_text()), "Estimate")
    assert decoder is not None
    return decoder, compile_validators()["estimate"]


def full_ok(validate, payload: bytes) -> bool:
    try:
        validate(orjson.loads(payload))
        return True
    except Exception:
        return False


def test_the_decoder_accepts_only_what_the_schema_accepts(checks):
    decoder, validate = checks
    n = fast_only_refused = 0
    for doc in mutations():
        payload = json.dumps(doc).encode()
        try:
            decoder.decode(payload)
            fast = True
        except Exception:
            fast = False
        full = full_ok(validate, payload)
        assert full or not fast, doc  # never accepts what the schema rejects
        fast_only_refused += full and not fast
        n += 1
    assert n > 600
    # the schema's looser rules (2.0 is an integer, 1.0 equals const 1) are left to the full path
    assert fast_only_refused > 0


def test_the_ingest_verdict_equals_the_json_schema_verdict(checks, tmp_path):
    """The ingest's verdict, counter by counter, equals the full path's: the schema picked by the
    payload's own ``schema`` field (none or unknown: rejected_unknown_schema), the JSON Schema
    (rejected_schema), then the key (rejected_key)."""
    _decoder, validate = checks
    ing = FleetIngest(WaysideConfig(clock="data"), None)
    n_ok = n_bad = 0
    names = ("estimates", "rejected_schema", "rejected_key", "rejected_unknown_schema")
    for doc in mutations():
        payload = json.dumps(doc).encode()
        if doc.get("schema") != "adhesion-edge/estimate":
            expect = "rejected_unknown_schema"
        elif not full_ok(validate, payload):
            expect = "rejected_schema"
        elif (doc["fleet"], doc["vehicle"]) != ("f", "v1"):
            expect = "rejected_key"
        else:
            expect = "estimates"
        before = dict(ing.counters)
        ing.submit("rail/f/v1/adhesion/2", payload)
        ing.process()
        assert {k: ing.counters[k] - before[k] for k in names} == {k: int(k == expect) for k in names}, doc
        n_ok += expect == "estimates"
        n_bad += expect == "rejected_schema"
    assert n_ok > 100 and n_bad > 300


def test_an_estimate_only_the_schema_accepts_is_stored_like_any_other(tmp_path):
    from edge.wayside.store import SqliteFleetStore

    ing = FleetIngest(WaysideConfig(clock="data"), SqliteFleetStore(tmp_path / "s.sqlite"))
    ing.submit("rail/f/v1/adhesion/2", json.dumps(BASE).encode())
    ing.submit("rail/f/v1/adhesion/2", json.dumps(dict(BASE, wheelset=2.0, t=1.8e9 + 1)).encode())
    ing.process()
    rows = ing.store.db.execute("SELECT wheelset, t, mu, class, lat, lon, fix FROM fleet_estimates")
    rows = rows.fetchall()
    assert rows == [(2, 1.8e9, 0.3, "dry", 52.0, -1.2, "3d"), (2, 1.8e9 + 1, 0.3, "dry", 52.0, -1.2, "3d")]
    assert ing.counters["estimates"] == 2 and ing.vehicles["v1"]["t"] == 1.8e9 + 1
    ing.store.close()


def test_schemas_outside_the_subset_get_no_fast_path():
    assert compile_decoder({"type": "object", "properties": {"a": {"$ref": "#/x"}},
                            "additionalProperties": False}) is None
    assert compile_decoder({"type": "object", "properties": {"a": {"type": "string"}}}) is None  # open object
    assert compile_decoder({"type": "string", "pattern": "^a"}) is None
