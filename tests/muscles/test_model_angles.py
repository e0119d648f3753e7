"""Thorax-relative humerus orientation ↔ shoulder-model coordinates (biomech/model_angles.py)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.biomech import robot_angles as ra
from cuffguard.biomech.model_angles import (
    REFERENCE_FRAME,
    ModelFrame,
    humerus_rotation_to_model_q,
    model_q_to_humerus_rotation,
)

#: Within the model's coordinate ranges (plane_elv −1.5…π, shoulder_elv up to 2.53, axial_rot ±π/2).
MODEL_Q = st.tuples(st.floats(-1.5, np.pi - 0.01), st.floats(0.02, 2.53), st.floats(-np.pi / 2, np.pi / 2))


def test_reference_constants_are_the_tables(table) -> None:
    frame = ModelFrame.from_table(table)
    np.testing.assert_allclose(REFERENCE_FRAME.parent_rotation, frame.parent_rotation, atol=1e-15)
    np.testing.assert_allclose(REFERENCE_FRAME.axes, frame.axes, atol=1e-15)


def test_forward_matches_opensim_rotations_stored_in_the_table(table) -> None:
    # check_humerus_rotation: OpenSim's humerus orientation in ground at check_q, sampled at build time.
    for q, r in zip(table.check_q, table.check_humerus_rotation, strict=True):
        np.testing.assert_allclose(model_q_to_humerus_rotation(q), r, atol=1e-9)


@given(q=MODEL_Q)
@settings(max_examples=200, deadline=None)
def test_round_trip_from_model_coordinates(q) -> None:
    back = humerus_rotation_to_model_q(model_q_to_humerus_rotation(q))
    np.testing.assert_allclose(back, q, atol=1e-9)


@given(a=st.tuples(st.floats(-1.5, 1.5), st.floats(0.05, 2.5), st.floats(-1.5, 1.5)))
@settings(max_examples=200, deadline=None)
def test_round_trip_from_a_rotation(a) -> None:
    r = ra.humerus_rotation(a)  # any thorax-relative orientation
    back = model_q_to_humerus_rotation(humerus_rotation_to_model_q(r))
    a1, a2, a3 = REFERENCE_FRAME.axes
    v = REFERENCE_FRAME.parent_rotation.T @ r @ a3
    if (a1 @ v) ** 2 + (a2 @ a3) ** 2 <= 1.0 - 1e-9:  # reachable by the joint's axes: exact
        np.testing.assert_allclose(back, r, atol=1e-7)
    else:  # the axial axis within 4.9° of the plane-of-elevation axis: the nearest reachable orientation
        angle = np.degrees(np.arccos(np.clip((np.trace(back.T @ r) - 1) / 2, -1, 1)))
        assert angle < 10.0


def test_issue_example_thorax_pose() -> None:
    # Issue 12: thorax pose (0°, 120°, 30°) is model pose ≈ (11°, 122°, 46°).
    q = np.degrees(humerus_rotation_to_model_q(ra.humerus_rotation(np.radians([0.0, 120.0, 30.0]))))
    np.testing.assert_allclose(q, [11.0, 122.0, 46.5], atol=1.0)

def test_model_zero_is_not_the_hanging_arm(table) -> None:
    # At q = 0 the humerus (GH centre → elbow centre) is ≈ 18° off vertical (issue 12).
    elbow = model_q_to_humerus_rotation(np.zeros(3)) @ table.joint.elbow_center_humerus_m
    assert 15.0 < np.degrees(np.arccos(-elbow[1] / np.linalg.norm(elbow))) < 21.0


def test_robot_path_uses_model_coordinates() -> None:
    geom = ra.BraceGeometry()
    q = np.radians([30.0, 70.0, 20.0])
    np.testing.assert_allclose(ra.flange_to_angles(ra.angles_to_flange(q, geom), geom), q, atol=1e-9)
    thorax = ra.model_q_to_thorax_angles(q)
    np.testing.assert_allclose(ra.thorax_angles_to_model_q(thorax), q, atol=1e-9)
    np.testing.assert_allclose(ra.flange_to_thorax_angles(ra.angles_to_flange(q, geom), geom), thorax, atol=1e-9)


@pytest.mark.parametrize("bad", [np.eye(2), np.full((3, 3), np.nan), np.diag([1.0, 1.0, -1.0]), 2 * np.eye(3)])
def test_bad_rotations_rejected(bad) -> None:
    with pytest.raises(ValueError):
        humerus_rotation_to_model_q(bad)
    with pytest.raises(ValueError):
        model_q_to_humerus_rotation([0.0, 1.0])


@pytest.mark.opensim
@pytest.mark.skipif(importlib.util.find_spec("opensim") is None, reason="opensim is not installed (optional extra)")
def test_forward_kinematics_matches_opensim() -> None:
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.modeltools.osim_sampler import OsimShoulder

    path = reference_model_path()
    if path is None:
        pytest.skip("reference model not found: set CUFFGUARD_REFERENCE_DIR or provide ../shared/reference/")
    osim = OsimShoulder(path)
    thorax = osim.model.getBodySet().get("thorax")
    rng = np.random.default_rng(5)
    for q in np.radians([-80, 0, -80]) + rng.random((10, 3)) * np.radians([160, 144, 170]):
        osim.set_pose(q)
        hum = osim.model.getBodySet().get("humerus")
        t = hum.findTransformBetween(osim.state, thorax)  # humerus frame -> thorax frame
        m = t.R().asMat33()
        r_th = np.array([[m.get(i, j) for j in range(3)] for i in range(3)])
        np.testing.assert_allclose(model_q_to_humerus_rotation(q), r_th, atol=1e-9)
        np.testing.assert_allclose(humerus_rotation_to_model_q(r_th), q, atol=1e-9)
