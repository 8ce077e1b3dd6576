"""Service start-up order: the bus reader starts before the estimator is designed, so frames sent
while the estimator, the store and Zenoh are being set up are read (queued), not lost; the
estimator is in place when ``start`` returns."""

from __future__ import annotations

import os
import time

import can

import edge.pipeline
from edge.config import load_config
from edge.estimate.vehicle import VehicleEstimator
from edge.service import EdgeService


def test_frames_sent_during_the_estimator_design_are_read(tmp_path, monkeypatch):
    channel = f"startup-{os.getpid()}"
    cfg = load_config(None, ["can.interface=virtual", f"can.channel={channel}",
                             f"estimator.design_cache_dir={tmp_path / 'design'}"])
    real = edge.pipeline.make_estimator
    tx = can.Bus(interface="virtual", channel=channel)
    sent: list[tuple[int, bytes]] = []
    seen: dict[str, bool] = {}

    def design_while_frames_arrive(cfg_, *args, **kwargs):
        svc_now = service
        seen["reader_open_before_design"] = svc_now.source is not None
        fid, ext = svc_now.pipeline.decoder.frame_ids()[0]
        for i in range(50):
            data = bytes([i, 0, 0, 0, 0, 0, 0, i])
            tx.send(can.Message(arbitration_id=fid, is_extended_id=ext, data=data))
            sent.append((fid, data))
        return real(cfg_, *args, **kwargs)

    monkeypatch.setattr(edge.pipeline, "make_estimator", design_while_frames_arrive)
    service = EdgeService(cfg, zenoh_overrides={"listen/endpoints": '["tcp/127.0.0.1:0"]'},
                          store_path=tmp_path / "events.sqlite")
    try:
        service.start()
        assert seen == {"reader_open_before_design": True}
        assert isinstance(service.pipeline.estimator, VehicleEstimator)
        got = []
        deadline = time.monotonic() + 60.0  # a bound for a stuck reader, not a timing expectation
        while len(got) < len(sent) and time.monotonic() < deadline:
            got.extend(service.source.get_batch(1.0))
        assert [(f.arbitration_id, bytes(f.data)) for f in got] == sent
        assert service.source.counters["dropped"] == 0
    finally:
        service.close()
        tx.shutdown()
