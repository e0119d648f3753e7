"""Arm inverse dynamics on pinocchio against OpenSim reference values stored in the table."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.biomech.shoulder_dynamics import ShoulderArm


@pytest.fixture(scope="module")
def arm(table) -> ShoulderArm:
    return ShoulderArm(table)


def test_kinematics_match_opensim(arm, table) -> None:
    for q, r in zip(table.check_q, table.check_humerus_rotation, strict=True):
        assert np.allclose(arm.humerus_rotation(q), r, atol=1e-9)


def test_gravity_torques_match_opensim_inverse_dynamics(arm, table) -> None:
    for q, tau in zip(table.check_q, table.check_gravity_torque_nm, strict=True):
        assert np.allclose(arm.torques(q), tau, atol=1e-6, rtol=1e-6)


def test_reaction_at_rest_carries_the_weight(arm, table) -> None:
    f = arm.reaction_force([0.2, 0.5, 0.1])
    assert np.allclose(f, -arm.mass_kg * table.joint.gravity_m_s2, atol=1e-9)
    assert arm.mass_kg == pytest.approx(table.segments.masses_kg.sum())


@given(q=st.tuples(st.floats(-1.3, 1.3), st.floats(0.1, 2.4), st.floats(-1.3, 1.5)),
       f=st.tuples(*[st.floats(-50, 50)] * 3))
@settings(max_examples=30, deadline=None)
def test_brace_force_enters_as_jacobian_transpose(arm, q, f) -> None:
    # Virtual work: an external force f at the elbow changes the needed torques by −J(q)ᵀ f.
    q, f = np.array(q), np.array(f)
    elbow = arm.elbow_humerus_m

    def pos(x):
        return arm.humerus_rotation(x) @ elbow

    h = 1e-6
    jac = np.stack([(pos(q + h * e) - pos(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    got = arm.torques(q, wrench_brace=np.r_[f, 0, 0, 0]) - arm.torques(q)
    assert np.allclose(got, -jac.T @ f, atol=1e-6)
    reaction = arm.reaction_force(q, wrench_brace=np.r_[f, 0, 0, 0]) - arm.reaction_force(q)
    assert np.allclose(reaction, -f, atol=1e-9)


def test_brace_mass_and_bad_input(table) -> None:
    heavy = ShoulderArm(table, brace_mass_kg=1.0)
    assert heavy.mass_kg == pytest.approx(table.segments.masses_kg.sum() + 1.0)
    with pytest.raises(ValueError):
        ShoulderArm(table, brace_mass_kg=-1)
    with pytest.raises(ValueError):
        heavy.torques([0, 0])
    with pytest.raises(ValueError):
        heavy.torques([0, 0, 0], wrench_brace=[1, 2, 3])


def test_vectorised_static_loads_match_rnea(arm) -> None:
    rng = np.random.default_rng(5)
    poses = rng.uniform([-1.4, 0.0, -1.4], [1.4, 2.5, 1.6], (25, 3))
    tau, f0 = arm.static_loads(poses)
    for q, t, f in zip(poses, tau, f0, strict=True):
        want_t, want_f = arm.torques_and_reaction(q)
        assert np.allclose(t, want_t, atol=1e-9) and np.allclose(f, want_f, atol=1e-9)


VEC = st.tuples(*[st.floats(-1.0, 1.0)] * 3)


@given(q=st.tuples(st.floats(-3.0, 3.0), st.floats(-1.0, 3.0), st.floats(-3.0, 3.0)), qd=VEC, qdd=VEC,
       w=st.tuples(*[st.floats(-40, 40)] * 6), brace=st.booleans())
@settings(max_examples=40, deadline=None)
def test_closed_form_dynamics_equal_pinocchio(table, q, qd, qdd, w, brace) -> None:
    """The 1 kHz step's plain-float Newton–Euler equals pinocchio's RNEA + brace wrench, with speeds
    (up to 6 rad/s) and accelerations (up to 60 rad/s²) that exercise the gyroscopic and Coriolis terms."""
    arm = ShoulderArm(table, brace_mass_kg=1.2 if brace else 0.0,
                      brace_com_humerus_m=[0.01, -0.25, 0.02] if brace else None)
    qd, qdd = 6.0 * np.array(qd), 60.0 * np.array(qdd)
    for wrench in (None, np.array(w)):
        want_t, want_f = arm.torques_and_reaction(q, qd, qdd, wrench)
        got_t, got_f = arm.fast_torques_and_reaction(q, qd, qdd, wrench)
        np.testing.assert_allclose(got_t, want_t, atol=1e-9)
        np.testing.assert_allclose(got_f, want_f, atol=1e-9)
    np.testing.assert_allclose(arm.fast_torques_and_reaction(q)[0], arm.torques(q), atol=1e-12)


def test_closed_form_dynamics_reject_bad_input(arm) -> None:
    for bad in ([0, 0], [0, np.nan, 0], [[0], [0], [0]], "abc"):
        with pytest.raises(ValueError):
            arm.loads(bad)
    with pytest.raises(ValueError):
        arm.loads([0, 0, 0], qd=[0, np.inf, 0])
    for bad_w in ([1, 2, 3], [0, 0, 0, 0, 0, np.nan], "abcdef"):
        with pytest.raises(ValueError):
            arm.loads([0, 0, 0], wrench_brace=bad_w)
