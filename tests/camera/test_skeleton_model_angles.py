"""Skeleton joints → the muscle model's shoulder coordinates (skeleton_model_angles.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.biomech.model_angles import model_q_to_humerus_rotation
from cuffguard.biomech.skeleton_model_angles import SkeletonModelAngles, skeleton_to_model_q, thorax_axes

# A subject facing a Kinect: anterior = −z, up = +y, right = +x (camera space).
THORAX = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])
SS = np.array([0.05, 1.40, 2.4])


def _skeleton(q, side="right", elbow_flex_deg=90.0, lean=None):
    """Joint positions of a pose with model coordinates ``q``: the forearm along the humerus x axis
    (rotated towards −y_h by the elbow flexion)."""
    r = model_q_to_humerus_rotation(q)  # thorax ← humerus, right arm
    mirror = np.diag([1.0, 1.0, -1.0 if side == "left" else 1.0])
    thorax = THORAX if lean is None else lean @ THORAX
    to_cam = thorax @ mirror
    a = np.deg2rad(elbow_flex_deg)
    y_h, x_h = r[:, 1], r[:, 0]
    fore = np.cos(np.pi - a) * y_h + np.sin(np.pi - a) * x_h  # straight (0°) along −y_h, 90° along x_h
    s = side.capitalize()
    sh = SS + thorax @ (mirror @ np.array([0, -0.03, 0.18]))
    el = sh - 0.3 * (to_cam @ y_h)
    wr = el + 0.25 * (to_cam @ fore)
    other = SS + thorax @ (mirror @ np.array([0, -0.03, -0.18]))
    joints = {f"Shoulder{s}": sh, f"Elbow{s}": el, f"Wrist{s}": wr, "SpineShoulder": SS,
              "SpineMid": SS - 0.25 * thorax[:, 1], f"Shoulder{'Left' if side == 'right' else 'Right'}": other}
    return joints


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.0, 1.4), st.floats(0.3, 2.3), st.floats(-0.9, 0.9), st.sampled_from(["right", "left"]))
def test_round_trip_through_joint_positions(pe, se, ar, side):
    q = np.array([pe, se, ar])
    got = skeleton_to_model_q(_skeleton(q, side), side)
    assert got is not None
    assert model_q_to_humerus_rotation(got) == pytest.approx(model_q_to_humerus_rotation(q), abs=1e-9)


def test_leaning_trunk_is_taken_out():
    q = np.array([0.3, 1.2, 0.2])
    c, s = np.cos(0.3), np.sin(0.3)
    lean = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # bent forward/backward 17°
    assert skeleton_to_model_q(_skeleton(q, lean=lean)) == pytest.approx(skeleton_to_model_q(_skeleton(q)), abs=1e-9)
    assert thorax_axes(_skeleton(q)) == pytest.approx(THORAX)


def test_straight_elbow_keeps_the_last_seen_axial_rotation():
    tracker = SkeletonModelAngles("right")
    bent = tracker(_skeleton(np.array([0.2, 1.0, 0.5])))
    assert bent.axial_observed and bent.q[2] == pytest.approx(0.5, abs=1e-9)
    true_q = np.array([0.2, 1.1, -0.4])
    straight = tracker(_skeleton(true_q, elbow_flex_deg=5.0))
    assert not straight.axial_observed
    # the humerus long axis is exact; its twist is carried over from the bent-elbow frame
    got, want = model_q_to_humerus_rotation(straight.q), model_q_to_humerus_rotation(true_q)
    assert got[:, 1] == pytest.approx(want[:, 1], abs=1e-9)
    assert straight.q[2] == pytest.approx(0.5, abs=0.1)


def test_missing_joints_give_none():
    joints = _skeleton(np.array([0.2, 1.0, 0.5]))
    del joints["WristRight"]
    assert skeleton_to_model_q(joints) is None
    joints = _skeleton(np.array([0.2, 1.0, 0.5]))
    joints["ElbowRight"] = np.array([np.nan, 0, 0])
    assert skeleton_to_model_q(joints) is None
