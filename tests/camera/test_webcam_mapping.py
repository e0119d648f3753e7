"""MediaPipe world landmarks → Kinect v2 joints (recordings/mediapipe_map.py), on synthetic landmarks."""

import numpy as np
import pytest

from cuffguard.biomech.camera_pipeline import CameraConfig, run
from cuffguard.recordings.mediapipe_map import kinect_joints_from_mediapipe
from cuffguard.recordings.skeleton_io import KINECT_V2_JOINTS
from cuffguard.recordings.synthetic import pointing_protocol

#: MediaPipe landmark → Kinect joint for the landmarks that map one to one.
ONE_TO_ONE = {11: "ShoulderLeft", 12: "ShoulderRight", 13: "ElbowLeft", 14: "ElbowRight", 15: "WristLeft",
              16: "WristRight", 19: "HandTipLeft", 20: "HandTipRight", 23: "HipLeft", 24: "HipRight"}


def _full(joints: dict) -> dict:
    """The synthetic recording's joints plus a hanging left arm and the hips."""
    ss = joints["SpineShoulder"]
    extra = {"ElbowLeft": (-0.18, -0.31, 0.0), "WristLeft": (-0.18, -0.57, 0.0), "HandTipLeft": (-0.18, -0.76, 0.0),
             "HipLeft": (-0.1, -0.55, 0.0), "HipRight": (0.1, -0.55, 0.0)}
    return {**joints, **{k: ss + np.asarray(v) for k, v in extra.items()}}


def _landmarks_from(joints: dict, k: int) -> tuple[np.ndarray, np.ndarray]:
    """MediaPipe-convention landmarks (x right in the image, y down) of a Kinect-space frame."""
    joints = _full(joints)
    world = np.zeros((33, 3))
    flip = np.array([-1.0, -1.0, 1.0])
    for idx, name in ONE_TO_ONE.items():
        world[idx] = joints[name][k] * flip
    for idx, side in ((17, "Left"), (18, "Right"), (21, "Left"), (22, "Right")):
        world[idx] = joints[f"HandTip{side}"][k] * flip  # pinky and thumb: near the finger tips
    head = joints["Head"][k] * flip
    ear = np.array([0.07, 0.0, 0.0])
    world[7], world[8] = head + ear, head - ear
    world[0] = head
    return world, np.linspace(0.5, 1.0, 33)


def test_mapping_axes_sides_and_derived_joints():
    syn = pointing_protocol(2.0, 30.0, side="right")
    j = _full(syn.recording.joints)
    world, vis = _landmarks_from(j, 12)
    names, pos, conf = kinect_joints_from_mediapipe(world, vis)
    assert names == KINECT_V2_JOINTS and pos.shape == (25, 3) and conf.dtype == np.float32
    p = dict(zip(names, pos, strict=True))
    for name in ONE_TO_ONE.values():
        assert p[name] == pytest.approx(j[name][12], abs=1e-12)  # x and y flipped back, z kept
    assert p["ShoulderRight"][0] > p["ShoulderLeft"][0]  # the subject's right is +x (Kinect)
    assert p["SpineShoulder"] == pytest.approx(0.5 * (j["ShoulderLeft"][12] + j["ShoulderRight"][12]))
    assert p["HandRight"] == pytest.approx((j["WristRight"][12] + 2 * j["HandTipRight"][12]) / 3)
    assert p["Head"] == pytest.approx(j["Head"][12], abs=1e-12)
    c = dict(zip(names, conf, strict=True))
    assert c["ShoulderRight"] == pytest.approx(vis[12]) and c["SpineShoulder"] == pytest.approx(min(vis[11], vis[12]))
    assert c["HandRight"] == pytest.approx(min(vis[16], vis[18], vis[20]))


def test_low_visibility_is_marked_not_hidden_and_bad_shapes_refused():
    world, vis = _landmarks_from(pointing_protocol(1.0, 30.0).recording.joints, 0)
    vis[14] = 0.0
    names, pos, conf = kinect_joints_from_mediapipe(world, vis)
    i = names.index("ElbowRight")
    assert conf[i] == 0.0 and np.all(np.isfinite(pos[i]))
    with pytest.raises(ValueError, match="33"):
        kinect_joints_from_mediapipe(np.zeros((32, 3)), np.zeros(32))


def test_mapped_frames_give_the_pipeline_the_same_torque():
    syn = pointing_protocol(20.0, 30.0)
    j = syn.recording.joints
    mapped: dict[str, list] = {}
    for k in range(syn.recording.t.size):
        names, pos, _ = kinect_joints_from_mediapipe(*_landmarks_from(j, k))
        for name, p in zip(names, pos, strict=True):
            mapped.setdefault(name, []).append(p)
    mapped_arr = {k: np.array(v) for k, v in mapped.items()}
    # Shoulder, Elbow and SpineShoulder map exactly; the mapped Hand lies on the forearm line here.
    cfg = CameraConfig(tmax_nm=40.0, upper_arm_m=0.33, forearm_m=0.26, hand_m=0.19)
    a = run(syn.recording.t, j, cfg).torque.shoulder_torque_nm
    b = run(syn.recording.t, mapped_arr, cfg).torque.shoulder_torque_nm
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9)
