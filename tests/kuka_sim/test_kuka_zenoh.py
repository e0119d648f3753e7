"""A real adapter process on loopback: rate, decoding, commands and the heartbeat watchdog."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from cuffguard.biomech import robot_angles as ra
from cuffguard.bus import codec, keys
from cuffguard.bus.connection import BusConfig, open_connection
from cuffguard.bus.messages import DeviceInfo, PoseIntent, RobotCmd, RobotState
from cuffguard.robotsim.config import SimConfig, brace_geometry
from cuffguard.session.device_setup import robot_setup
from tests.conftest import free_port
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.integration


def test_adapter_publishes_decodable_states_at_rate_and_obeys_the_heartbeat() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    device = "kuka-test"
    states: list[RobotState] = []
    lock = threading.Lock()
    rejected = codec.DecodeStats()

    def on_state(sample) -> None:
        try:
            msg = codec.decode(sample.payload.to_bytes(), RobotState)
        except codec.DecodeError as exc:
            rejected.record(str(sample.key_expr), exc)
            return
        with lock:
            states.append(msg)

    def latest() -> RobotState | None:
        with lock:
            return states[-1] if states else None

    with open_connection(BusConfig(listen=(endpoint,))) as session:
        sub = session.declare_subscriber(keys.key("robot_state", device), on_state)
        alive = session.liveliness().declare_subscriber(keys.key("alive", device), lambda s: None, history=True)
        cmd_pub = session.declare_publisher(keys.key("robot_cmd", device))
        input_pub = session.declare_publisher(keys.key("input", device))
        proc = subprocess.Popen([sys.executable, "-m", "cuffguard.cli", "adapter", "kuka-sim", "--id", device,
                                 "--patient", "input", "--rate-hz", "200", "--connect", endpoint],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            wait_for(lambda: len(states) >= 400, timeout_s=30, what="400 robot states")
            with lock:
                window = states[-400:]
            span_s = (window[-1].t_ns - window[0].t_ns) * 1e-9
            # Configured 200 Hz, measured on the sender's clock; the bound is loose on purpose (a shared,
            # loaded machine must not fail it); `cuffguard bench kuka-sim` reports the real figure.
            assert (len(window) - 1) / span_s >= 100.0
            sim_span = window[-1].sim_time_s - window[0].sim_time_s
            assert sim_span == pytest.approx(span_s, rel=0.5)   # the simulation is paced by wall time
            seqs = [m.seq for m in window]
            assert seqs == sorted(seqs) and rejected.total() == 0
            msg = window[-1]
            assert codec.array(msg, "q").shape == (7,) and codec.array(msg, "wrench").shape == (6,)
            pose = codec.array(msg, "flange_pose")
            assert np.linalg.norm(pose[3:]) == pytest.approx(1.0)
            # The adapter says where its patient sits; the server reads its flange poses with that set-up.
            replies = list(session.get(keys.key("info", device), timeout=5.0))
            info = codec.decode(replies[0].ok.payload.to_bytes(), DeviceInfo)
            geom = robot_setup(json.loads(info.setup))
            np.testing.assert_allclose(geom.shoulder_pos, brace_geometry(SimConfig()).shoulder_pos, atol=1e-12)
            np.testing.assert_allclose(geom.brace_in_flange_rot, brace_geometry(SimConfig()).brace_in_flange_rot,
                                       atol=1e-12)
            assert np.all(np.isfinite(ra.flange_to_angles(pose, geom)))
            assert msg.mode == "impedance" and msg.heartbeat_ok
            assert session.liveliness().get(keys.key("alive", device))  # token is up

            # Intent from the input topic moves the arm.
            se0 = ra.flange_to_angles(pose, geom)[1]
            intent = codec.encode(codec.new(PoseIntent, seq=0, angles=np.radians([30.0, 75.0, 10.0]), source="test"))
            wait_for(lambda: (input_pub.put(intent), ra.flange_to_angles(
                codec.array(latest(), "flange_pose"), geom)[1] > se0 + np.radians(15))[1],
                timeout_s=20, interval_s=0.05, what="the arm to follow the input intent")

            # Supervised: heartbeats at 20 Hz, then silence → compliant hold, said in the state.
            beat = codec.encode(codec.new(RobotCmd, seq=0, command="heartbeat"))
            for _ in range(10):
                cmd_pub.put(beat)
                time.sleep(0.05)
            held = wait_for(lambda: (m := latest()) is not None and m.mode == "compliant_hold" and m,
                            timeout_s=10, what="compliant hold after heartbeat loss")
            assert not held.heartbeat_ok and "heartbeat" in held.note
        finally:
            stop_process(proc)
            err = proc.stderr.read().decode() if proc.stderr else ""
            for entity in (sub, alive, cmd_pub, input_pub):
                entity.undeclare()
        assert proc.returncode in (0, -15), err
