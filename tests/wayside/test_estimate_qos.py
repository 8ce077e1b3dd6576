"""The estimate puts' Zenoh QoS as a subscriber in this process receives them (real sessions on
loopback): DROP congestion control and data priority always, express as ``zenoh.estimates_express``
says (off by default: a tick's burst of one put per wheelset then shares a batch)."""

from __future__ import annotations

import threading

import pytest
import wayside_support as ws
import zenoh

from edge.config import load_config
from edge.publish.publisher import ZenohPublisher
from edge.records import AdhesionClass, AdhesionEstimate


def _estimate(t: float, wheelset: int) -> AdhesionEstimate:
    return AdhesionEstimate(
        t=t,
        wheelset=wheelset,
        lateral_force=1000.0,
        yaw_moment=100.0,
        lateral_force_rms=800.0,
        yaw_moment_rms=80.0,
        measure=0.5,
        mu=0.3,
        adhesion_class=AdhesionClass.DRY,
        confidence=0.9,
        quality=0,
        speed=30.0,
    )


def test_default_config_leaves_express_off():
    assert load_config().zenoh.estimates_express is False


@pytest.mark.parametrize("express", [False, True])
def test_estimate_samples_carry_the_configured_qos(tmp_path, express):
    port = ws.free_port()
    cfg = ws.make_config(tmp_path, port, extra=[f"zenoh.estimates_express={str(express).lower()}"])
    pub = ZenohPublisher(cfg, overrides=ws.zenoh_listen(port))
    assert pub.start()
    got: list[zenoh.Sample] = []
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        with lock:
            got.append(sample)

    s = zenoh.open(zenoh.Config.from_json5(ws.peer_config_json(connect_port=port)))
    sub = s.declare_subscriber("rail/**/adhesion/*", on_sample)
    try:
        assert ws.wait_for(lambda: bool(s.info.peers_zid()))
        t = 100.0

        # a burst per tick until the subscription is matched and a whole burst has arrived
        def whole_burst() -> bool:
            nonlocal t
            t += 1.0
            pub.publish_estimates([_estimate(t, w) for w in (1, 2, 3, 4)])
            with lock:
                return {str(x.key_expr).rsplit("/", 1)[1] for x in got} == {"1", "2", "3", "4"}

        assert ws.wait_for(whole_burst)
        with lock:
            samples = list(got)
        assert {x.express for x in samples} == {express}
        assert all(x.congestion_control == zenoh.CongestionControl.DROP for x in samples)
        assert all(x.priority == zenoh.Priority.DATA for x in samples)
    finally:
        sub.undeclare()
        s.close()
        pub.close()
