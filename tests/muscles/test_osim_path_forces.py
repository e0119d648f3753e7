"""OpenSim's moment arms from its own force application, without computeMomentArm."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cuffguard.modeltools.peer import missing_reason

REASON = missing_reason()
needs_opensim = pytest.mark.skipif(REASON is not None, reason=REASON or "")

unit = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1)


@given(unit, st.floats(-np.pi, np.pi))
@settings(max_examples=100, deadline=None)
def test_axis_rotation_is_the_rotation_about_the_axis(axis, angle) -> None:
    from cuffguard.modeltools.osim_path_forces import _axis_rotation

    a = np.asarray(axis) / np.linalg.norm(axis)
    expected = Rotation.from_rotvec(angle * a).as_matrix()
    np.testing.assert_allclose(_axis_rotation(a, angle), expected, atol=1e-12)


@given(st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6))
@settings(max_examples=50, deadline=None)
def test_row_cross_product(values) -> None:
    from cuffguard.modeltools.osim_path_forces import _cross

    a, b = np.asarray(values[:3])[None], np.asarray(values[3:])[None]
    np.testing.assert_allclose(_cross(a, b), np.cross(a, b), atol=1e-12)


@pytest.fixture(scope="module")
def shoulder_and_forces():
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.modeltools.osim_path_forces import PathForces
    from cuffguard.modeltools.osim_sampler import OsimShoulder

    shoulder = OsimShoulder(reference_model_path())
    return shoulder, PathForces(shoulder)


@needs_opensim
@pytest.mark.opensim
def test_moment_arms_equal_opensims_compute_moment_arm(shoulder_and_forces) -> None:
    # Random poses over the thesis range plus two where −dL/dq and the path's geometric moment arm
    # differ from computeMomentArm by up to 21 mm (doubly wrapped subscapularis, moving latissimus
    # points): the force-application sum must reproduce OpenSim at every one of them.
    from cuffguard.modeltools.peer_compare import random_poses

    shoulder, forces = shoulder_and_forces
    poses = np.vstack([random_poses(30, 11), np.radians([[-25.8, 45.8, -60.8], [-47.1, 79.4, -35.3]])])
    for q in poses:
        lengths, arms, dirs = forces.geometry(q)
        ref_lengths, ref_arms, ref_dirs = shoulder.geometry(q)
        np.testing.assert_array_equal(lengths, ref_lengths)
        np.testing.assert_allclose(dirs, ref_dirs, atol=1e-14)
        np.testing.assert_allclose(arms, ref_arms, atol=1e-12, err_msg=f"pose {np.degrees(q).round(1)} deg")


@needs_opensim
@pytest.mark.opensim
def test_the_latissimus_moving_points_add_their_own_work(shoulder_and_forces) -> None:
    # Without the moving-point term the latissimus bundles' shoulder_elv moment arms would be off by
    # up to 2.8 mm; check that the term is there and is what closes the gap.
    shoulder, forces = shoulder_and_forces
    q = np.radians([-25.8, 45.8, -60.8])
    names = list(shoulder.names)
    lat = [names.index(n) for n in names if n.startswith("LatissimusDorsi")]
    saved = forces._moving
    try:
        forces._moving = [{} for _ in saved]
        _, without, _ = forces.geometry(q)
    finally:
        forces._moving = saved
    _, with_term, _ = forces.geometry(q)
    _, reference, _ = shoulder.geometry(q)
    assert np.abs(without[lat, 1] - reference[lat, 1]).max() > 1e-4
    np.testing.assert_allclose(with_term[lat], reference[lat], atol=1e-12)
