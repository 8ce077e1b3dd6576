"""The direct estimate encoder writes exactly the bytes of the generic one (as_dict + jsonable + dumps)."""

from __future__ import annotations

import json
import math
import random

import numpy as np
import pytest

from edge.publish.publisher import dumps, estimate_json, estimate_payload, estimate_tail
from edge.records import AdhesionClass, AdhesionEstimate, Quality

SPECIAL = [0.0, -0.0, 1.0, -1.5, 1e300, -1e-300, 5e-324, 0.1 + 0.2, math.nan, math.inf, -math.inf, 1.2e8]


def _value(rng: random.Random):
    kind = rng.randrange(6)
    if kind == 0:
        return rng.choice(SPECIAL)
    if kind == 1:
        return np.float64(rng.uniform(-1e5, 1e5))
    if kind == 2:
        return np.float32(rng.uniform(-10, 10))  # not a float subclass: the generic path
    return rng.uniform(-1e6, 1e6) * 10 ** rng.randint(-8, 8)


def _estimate(rng: random.Random) -> AdhesionEstimate:
    return AdhesionEstimate(
        t=rng.choice([rng.uniform(0, 1e5), np.float64(rng.uniform(0, 10)), 1.7e9 + rng.random()]),
        wheelset=rng.choice([0, 1, 3, np.int64(2)]),
        lateral_force=_value(rng), yaw_moment=_value(rng), lateral_force_rms=_value(rng),
        yaw_moment_rms=_value(rng), measure=_value(rng), mu=rng.choice([math.nan, _value(rng)]),
        adhesion_class=rng.choice(list(AdhesionClass)),
        confidence=rng.choice([0.0, 1.0, rng.random(), np.float64(rng.random())]),
        quality=rng.choice([0, rng.randrange(512), int(Quality.WARMUP | Quality.HELD), np.uint16(3)]),
        speed=rng.choice([math.nan, rng.uniform(0, 90), np.float64(33.3)]),
    )


def _position(rng: random.Random) -> dict | None:
    kind = rng.randrange(5)
    if kind == 0:
        return None
    pos = {"fix": rng.choice(["3d", "2d", "stale", "none", "no_fix", "fïx \"q\""]),
           "mode": 3, "lat": rng.uniform(-90, 90), "lon": rng.uniform(-180, 180),
           "fix_age": round(rng.random(), 3), "distance_since_fix": round(rng.uniform(0, 500), 1),
           "source": "can"}
    if kind == 1:
        pos.update(lat=None, lon=None, fix_age=None, distance_since_fix=None)
    elif kind == 2:
        pos.update(lat=np.float64(52.1), fix_age=True, distance_since_fix=np.int64(4))
    elif kind == 3:
        del pos["fix_age"]
    return pos


@pytest.mark.parametrize("seed", range(4))
def test_direct_encoder_gives_the_generic_bytes(seed: int) -> None:
    rng = random.Random(seed)
    fleet, vehicle = rng.choice([("demo", "unit-1"), ("flöte", 'v"1\\')])
    tail = estimate_tail(fleet, vehicle)
    for _ in range(500):
        est, pos = _estimate(rng), _position(rng)
        want = dumps(estimate_payload(est, fleet=fleet, vehicle=vehicle, position=pos))
        assert estimate_json(est, fleet=fleet, vehicle=vehicle, position=pos, tail=tail) == want
        assert estimate_json(est, fleet=fleet, vehicle=vehicle, position=pos) == want


def test_direct_encoder_payload_reads_back() -> None:
    est = AdhesionEstimate(t=12.5, wheelset=1, lateral_force=-2500.25, yaw_moment=30.0,
                           lateral_force_rms=400.0, yaw_moment_rms=12.0, measure=0.02, mu=math.nan,
                           adhesion_class=AdhesionClass.LOW, confidence=0.75,
                           quality=int(Quality.HELD | Quality.NO_SPEED), speed=math.inf)
    doc = json.loads(estimate_json(est, fleet="f", vehicle="v", position=None))
    assert doc["t"] == 12.5 and doc["wheelset"] == 1 and doc["lateral_force"] == -2500.25
    assert doc["mu"] is None and doc["speed"] is None  # non-finite -> null, as the schema has it
    assert doc["adhesion_class"] == "low" and doc["quality"] == 129
    assert doc["quality_flags"] == ["HELD", "NO_SPEED"]
    assert doc["schema"] == "adhesion-edge/estimate" and doc["schema_version"] == 1
    assert "position" not in doc
