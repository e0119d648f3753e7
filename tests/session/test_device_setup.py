"""A device's set-up turns its messages into shoulder angles; bad set-ups are refused."""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.biomech.robot_angles import angles_to_flange
from cuffguard.bus import codec
from cuffguard.bus.messages import RobotState, ShoulderAngles
from cuffguard.session.device_setup import angles_of, arm_wrench_of, robot_setup, setup_json


def _state(flange: np.ndarray) -> RobotState:
    z7 = np.zeros(7)
    return codec.new(RobotState, seq=0, q=z7, qd=z7, tau=z7, flange_pose=flange, wrench=np.zeros(6),
                     mode="impedance", heartbeat_ok=True)


def test_a_robot_state_gives_the_angles_of_its_own_set_up() -> None:
    yaw = np.radians(20.0)  # the patient sits turned by 20° from facing the robot
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1.0]])
    rot = rz @ np.array([[-1.0, 0, 0], [0, 0, 1], [0, 1, 0]])
    setup = robot_setup({"shoulder_pos": [0.6, -0.5, 0.4], "shoulder_rot": rot.tolist()}, humerus_m=0.3)
    assert setup.humerus_m == 0.3 and setup.shoulder_pos == (0.6, -0.5, 0.4)
    theta = np.array([0.5, 1.1, -0.3])
    msg = _state(angles_to_flange(theta, setup))
    np.testing.assert_allclose(angles_of(msg, setup), theta, atol=1e-9)
    # The lab default set-up reads the same flange pose as another pose: the set-up matters.
    assert not np.allclose(angles_of(msg, robot_setup()), theta, atol=1e-3)
    assert arm_wrench_of(msg, setup).shape == (6,)
    assert robot_setup(setup_json(setup)) == setup


def test_measured_angles_pass_through_and_others_give_none() -> None:
    msg = codec.new(ShoulderAngles, seq=0, angles=np.array([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(angles_of(msg), [0.1, 0.2, 0.3])
    assert arm_wrench_of(msg) is None


@pytest.mark.parametrize("bad", [{"elbow": 1}, {"shoulder_rot": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]},
                                 {"humerus_m": -0.1}, {"shoulder_pos": [0, float("nan"), 0]}])
def test_bad_set_ups_are_refused(bad: dict) -> None:
    with pytest.raises(ValueError):
        robot_setup(bad)


def _device(setup: str):
    from cuffguard.session.device_hub import DeviceState

    return DeviceState("kuka-1", "robot", "kuka-sim", True, True, None, None, setup)


def test_the_set_up_a_device_reports_is_used_and_a_malformed_one_ignored() -> None:
    import json

    from cuffguard.session.device_setup import reported_setup

    setup = robot_setup({"shoulder_pos": [0.7, -0.4, 0.3]}, humerus_m=0.29)
    reported = reported_setup(_device(json.dumps(setup_json(setup))))
    assert robot_setup(reported) == setup
    assert reported_setup(_device("")) == {} and reported_setup(None) == {}
    assert reported_setup(_device("[1, 2]")) == {}
    assert reported_setup(_device('{"shoulder_pos": [1, 2]}')) == {}  # wrong shape: refused, not guessed
    assert reported_setup(_device('{"bogus": 1}')) == {}
    assert reported_setup(_device("{not json")) == {}


def test_the_live_preview_reads_a_robot_with_its_reported_set_up_and_not_before_its_info() -> None:
    """The device page's angles: none until the robot's info has arrived (a flange pose means nothing
    without the set-up), then the reported set-up's, not the lab defaults'."""
    import json

    from cuffguard.session.device_hub import DeviceState, Received
    from cuffguard.session.device_setup import device_state_payload

    setup = robot_setup({"shoulder_pos": [0.6, -0.5, 0.4]}, humerus_m=0.28)
    theta = np.array([0.4, 1.0, 0.2])
    latest = Received(_state(angles_to_flange(theta, setup)), 0.0)

    def payload(text: str, info_seen: bool) -> dict:
        state = DeviceState("kuka", "robot", "kuka-sim", True, True, latest, 0.0, text, info_seen)
        out = device_state_payload(state)
        assert out is not None
        return out

    assert payload("", info_seen=False)["angles_rad"] is None
    np.testing.assert_allclose(payload(json.dumps(setup_json(setup)), info_seen=True)["angles_rad"], theta, atol=1e-9)
    lab = payload("", info_seen=True)["angles_rad"]  # a robot that reports no set-up: the lab defaults
    np.testing.assert_allclose(lab, angles_of(latest.msg, robot_setup()), atol=1e-12)


def test_a_robot_tells_whether_it_reported_its_set_up() -> None:
    from cuffguard.session.device_hub import setup_status

    assert setup_status("robot", "", info_seen=False) == "pending"
    assert setup_status("robot", "", info_seen=True) == "none"  # sessions then use the lab defaults
    assert setup_status("robot", '{"humerus_m": 0.3}', info_seen=True) == "reported"
    assert setup_status("camera", "", info_seen=True) is None


def test_a_sessions_start_names_whose_set_up_it_uses() -> None:
    from cuffguard.session.device_setup import SETUP_SOURCES, setup_source

    reported = {"shoulder_pos": [0.6, -0.5, 0.4]}
    assert setup_source({"humerus_m": 0.3}, reported) == "session"  # the session's own wins
    assert setup_source({}, reported) == "robot"
    assert setup_source(None, {}) == "lab_defaults"
    assert SETUP_SOURCES["lab_defaults"] == "lab defaults (the robot reported none)"
