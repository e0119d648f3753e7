"""The fake adapter over a real Zenoh session pair on loopback: liveliness, info, commands, samples."""

from __future__ import annotations

import threading

import pytest

from cuffguard.adapters.fake import FakeAdapter, FakeConfig
from cuffguard.bus import codec, keys
from cuffguard.bus.connection import BusConfig, open_connection
from cuffguard.bus.messages import DeviceInfo, RobotCmd, ShoulderAngles
from tests.helpers import wait_for

pytestmark = pytest.mark.integration


def test_fake_adapter_lives_answers_publishes_and_counts_bad_commands(zenoh_endpoint: str) -> None:
    with open_connection(BusConfig(listen=(zenoh_endpoint,))) as server, \
            open_connection(BusConfig(connect=(zenoh_endpoint,))) as device_side:
        alive: list[str] = []
        angles: list[ShoulderAngles] = []
        live_sub = server.liveliness().declare_subscriber(keys.ALL_ALIVE, lambda s: alive.append(str(s.kind)),
                                                          history=True)
        data_sub = server.declare_subscriber(keys.key("angles", "fake-1"),
                                             lambda s: angles.append(codec.decode(s.payload.to_bytes(),
                                                                                  ShoulderAngles)))
        adapter = FakeAdapter(FakeConfig(id="fake-1", rate_hz=100.0, se_rad=0.7), device_side)
        stop = threading.Event()
        runner = threading.Thread(target=adapter.run, args=(stop,))
        runner.start()
        try:
            wait_for(lambda: "SampleKind.PUT" in alive, what="liveliness token")
            replies = list(server.get(keys.key("info", "fake-1"), timeout=5.0))
            info = codec.decode(replies[0].ok.payload.to_bytes(), DeviceInfo)
            assert (info.device_id, info.kind, info.adapter) == ("fake-1", "angles", "fake")
            wait_for(lambda: len(angles) >= 5, what="angle samples")
            assert codec.array(angles[-1], "angles")[1] == 0.7
            assert [m.seq for m in angles] == sorted(m.seq for m in angles)
            pub = server.declare_publisher(keys.key("robot_cmd", "fake-1"))
            wait_for(lambda: pub.matching_status.matching, what="command subscriber matched")
            pub.put(codec.encode(codec.new(RobotCmd, seq=0, command="hold")))
            pub.put(b"\x01garbage")
            wait_for(lambda: adapter.commands and adapter.rejected.total() == 1, what="command and rejection")
            assert [c.command for c in adapter.commands] == ["hold"]
            pub.undeclare()
        finally:
            stop.set()
            runner.join()
            adapter.close()
        wait_for(lambda: "SampleKind.DELETE" in alive, what="token gone after close")
        live_sub.undeclare()
        data_sub.undeclare()
