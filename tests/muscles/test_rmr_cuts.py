"""The circular glenoid cone by tangent cutting planes (DAQP) against Clarabel's second-order cone."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.muscles.cone import cone_basis
from cuffguard.muscles.rmr_circular import solve_circular
from cuffguard.muscles.rmr_cuts import TOL_RAD, solve_circular_cuts, tangent_normals

POSE = st.tuples(st.floats(-1.3, 1.3), st.floats(0.05, 2.45), st.floats(-1.3, 1.5))


@pytest.fixture(scope="module")
def circular(solver_factory):
    return solver_factory(cone="circular")


def _frame(solver, q):
    solver._load(np.asarray(q, dtype=float), None, None, None, None)
    arms, dirs, gain, fp, tau, f0, lo, hi = solver._last
    return (arms, dirs, gain, fp, tau, f0, lo, hi, solver._w, solver.options.reserve_weight,
            solver.cone.axis, solver.cone.half_angle_rad)


def _cost_and_angle(frame, x):
    arms, dirs, gain, fp, tau, f0, *_ = frame
    forces = gain * x + fp
    reserves = tau - arms.T @ forces
    reaction = dirs.T @ forces - f0
    axis = frame[10]
    angle = math.acos(float(np.clip(reaction @ axis / np.linalg.norm(reaction), -1.0, 1.0)))
    return float(np.sum(x**2) + frame[9] * np.sum(reserves**2)), angle


def test_tangent_planes_touch_the_cone_along_their_generator() -> None:
    axis = np.array([0.3, -0.2, 0.9])
    axis /= np.linalg.norm(axis)
    u, w = cone_basis(axis)
    np.testing.assert_allclose([u @ u, w @ w, u @ w, u @ axis, w @ axis], [1, 1, 0, 0, 0], atol=1e-12)
    theta = math.radians(19.0)
    phi = np.linspace(0.0, 2 * math.pi, 13)
    normals = tangent_normals(axis, u, w, theta, phi)
    generators = math.cos(theta) * axis + math.sin(theta) * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w)
    np.testing.assert_allclose(np.sum(normals * generators, axis=1), 0.0, atol=1e-12)  # plane holds its generator
    assert np.all(normals @ axis > 0)  # inward: the axis is inside every half-space
    # Every other generator of the cone lies inside the tangent half-space (the cone is convex).
    assert np.all(normals @ generators.T >= -1e-12)


@given(q=POSE)
@settings(max_examples=40, deadline=None)
def test_cuts_reach_the_second_order_cone_optimum(circular, q) -> None:
    frame = _frame(circular, q)
    exact, _ = solve_circular(*frame)
    cuts, status_cuts, solves = solve_circular_cuts(*frame)
    if exact is None:  # both must then fail, or the cuts find what Clarabel could not certify
        assert cuts is None or _cost_and_angle(frame, cuts)[1] <= frame[11] + TOL_RAD
        return
    assert cuts is not None, status_cuts
    cost_exact, _ = _cost_and_angle(frame, exact)
    cost_cuts, angle_cuts = _cost_and_angle(frame, cuts)
    # Outer approximations: never costlier than the exact optimum, never further out than TOL_RAD,
    # and only as much cheaper as lying 1e-7 rad outside the cone can buy.
    assert cost_exact * (1 - 1e-4) - 1e-9 <= cost_cuts <= cost_exact * (1 + 1e-6) + 1e-9
    assert angle_cuts <= frame[11] + TOL_RAD + 1e-9
    assert 1 <= solves <= 41


def test_cuts_give_clarabels_activations_at_random_poses(circular) -> None:
    # Activations, not just cost: at flat optima (muscles saturated, reserves carrying hundreds of
    # N·m²) equal costs allow different activations — 1 pose in 3000 differs by 0.011 — so this is
    # checked over a fixed sample, as docs/validation.md reports it (300 poses: worst 0.0048).
    from cuffguard.modeltools.peer_compare import random_poses

    worst = 0.0
    for q in random_poses(60, seed=11):
        frame = _frame(circular, q)
        exact, _ = solve_circular(*frame)
        cuts, status, _ = solve_circular_cuts(*frame)
        if exact is None:
            continue
        assert cuts is not None, status
        worst = max(worst, float(np.max(np.abs(cuts - exact))))
    assert worst < 0.01


def test_the_circular_mode_uses_the_cuts_and_keeps_clarabel_selectable(solver_factory) -> None:
    q = np.radians([-30.0, 110.0, 20.0])
    by_cuts = solver_factory(cone="circular").solve(q)
    by_clarabel = solver_factory(cone="circular", circular_solver="clarabel").solve(q)
    assert by_cuts.ok and by_clarabel.ok
    assert by_cuts.iterations >= 1 and by_clarabel.iterations == 0  # QP solves of the cuts
    np.testing.assert_allclose(by_cuts.activations, by_clarabel.activations, atol=0.01)
    assert by_cuts.cone_margin_rad >= -TOL_RAD - 1e-9
    with pytest.raises(ValueError, match="circular_solver"):
        solver_factory(cone="circular", circular_solver="sdp")
