"""RMR solver: torque balance, bounds, activation dynamics, stability cone, warm vs cold, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.muscles.force_length import active_gain, passive_force
from cuffguard.muscles.rmr import static_forces

POSE = st.tuples(st.floats(-1.3, 1.3), st.floats(0.05, 2.45), st.floats(-1.3, 1.5))


@pytest.fixture(scope="module")
def solver(solver_factory):
    return solver_factory()


@pytest.fixture(scope="module")
def free(solver_factory):
    return solver_factory(stability=False)


@given(q=POSE, f=st.tuples(*[st.floats(-20, 20)] * 3))
@settings(max_examples=40, deadline=None)
def test_torque_balance_and_bounds(solver, q, f) -> None:
    solver.reset()
    r = solver.solve(q, wrench_brace=[*f, 0, 0, 0])
    if not r.ok:  # infeasible frames must say so and carry no numbers
        assert np.all(np.isnan(r.forces_n)) and r.status != "solved"
        return
    geo = solver.geometry.evaluate(q)
    produced = geo.moment_arms_m.T @ r.forces_n + r.reserves_nm
    assert np.allclose(produced, r.torques_nm, atol=1e-3)
    assert np.all(r.activations >= -1e-9) and np.all(r.activations <= 1 + 1e-9)
    assert np.all(r.forces_n >= -1e-6)
    assert r.cone_margin_rad >= -solver.cone.outside_rad - 1e-3  # F_GH within the (pyramid of the) glenoid cone


def test_activation_dynamics_bounds_hold(solver) -> None:
    solver.reset()
    q0, q1 = np.array([0.0, 0.3, 0.0]), np.array([0.4, 1.6, 0.5])
    dt = 1e-3
    prev = solver.solve(q0).activations
    tau_a, tau_d = solver.options.tau_act_s, solver.options.tau_deact_s
    for k in range(60):
        q = q0 + (q1 - q0) * min(1.0, k / 10)  # a jump far faster than muscles can follow
        r = solver.solve(q, dt_s=dt)
        assert r.ok, r.status
        hi = prev + (1 - prev) * (1 - math.exp(-dt / tau_a))
        lo = prev * math.exp(-dt / tau_d)
        assert np.all(r.activations <= hi + 1e-9) and np.all(r.activations >= lo - 1e-9)
        prev = r.activations
    with pytest.raises(ValueError):
        solver.solve(q0, dt_s=-1.0)


def test_stability_is_active_somewhere_and_holds_when_on(solver, free) -> None:
    rng = np.random.default_rng(3)
    poses = np.radians([-80, 0, -80]) + rng.random((60, 3)) * np.radians([160, 144, 170])
    violated = 0
    for q in poses:
        solver.reset()
        free.reset()
        rf, rs = free.solve(q), solver.solve(q)
        if rf.ok and rf.cone_margin_rad < -1e-3:
            violated += 1
            if rs.ok:
                assert rs.cone_margin_rad >= -solver.cone.outside_rad - 1e-3
                w = solver.options.reserve_weight
                cost_s = np.sum(rs.activations**2) + w * np.sum(rs.reserves_nm**2)
                cost_f = np.sum(rf.activations**2) + w * np.sum(rf.reserves_nm**2)
                assert cost_s >= cost_f * (1 - 1e-3) - 1e-6  # a constraint can only cost effort
    assert violated > 0, "the stability cone never binds: constraint untested"


@given(q=POSE)
@settings(max_examples=15, deadline=None)
def test_warm_and_cold_solves_agree(solver_factory, solver, q) -> None:
    solver.reset()
    solver.solve([0.1, 0.8, 0.2])  # leaves a warm start from elsewhere
    warm = solver.solve(q)
    cold = solver_factory().solve(q)
    assert warm.ok == cold.ok
    if warm.ok:
        scale = solver.geometry.f_max_n
        assert np.allclose(warm.forces_n / scale, cold.forces_n / scale, atol=2e-3)
        assert np.sum(warm.activations**2) == pytest.approx(np.sum(cold.activations**2), rel=1e-2, abs=1e-6)


def test_failures_are_reported_not_returned(solver) -> None:
    solver.reset()
    r = solver.solve([0.0, 0.3, 0.0], wrench_brace=[0, 20000, 0, 0, 0, 0])
    assert not r.ok and r.status != "solved"
    assert np.all(np.isnan(r.activations)) and math.isnan(r.cone_margin_rad)


def test_static_forces_rows(solver) -> None:
    poses = np.radians([[0, 30, 0], [40, 90, 20], [-60, 120, -40]])
    out = static_forces(solver, poses)
    assert out.shape == (3, solver.n)
    assert np.all(np.isfinite(out))
    with pytest.raises(ValueError):
        static_forces(solver, poses[:, :2])


def test_static_forces_match_single_solves(solver) -> None:
    rng = np.random.default_rng(11)
    poses = np.radians([-60, 10, -60]) + rng.random((12, 3)) * np.radians([120, 110, 120])
    out = static_forces(solver, poses)
    for q, row in zip(poses, out, strict=True):
        solver.reset()
        r = solver.solve(q)
        if r.ok and np.all(np.isfinite(row)):
            assert np.allclose(row / solver.geometry.f_max_n, r.forces_n / solver.geometry.f_max_n, atol=2e-3)


def test_accurate_static_forces_match_reference(solver_factory, solver) -> None:
    poses = np.radians([[0, 114, -80], [10, 79, -80], [30, 60, 20]])
    ref = solver_factory(objective_scale=1.0, eps_abs=1e-8, eps_rel=1e-8, max_iter=100000)
    accurate = static_forces(solver, poses, accurate=True)
    fast = static_forces(solver, poses)
    for q, row_a, row_f in zip(poses, accurate, fast, strict=True):
        ref.reset()
        r = ref.solve(q)
        assert r.ok
        f_max = solver.geometry.f_max_n
        assert np.max(np.abs(row_a - r.forces_n) / f_max) < 1e-3
        assert np.max(np.abs(row_f - r.forces_n) / f_max) < 0.05  # real-time setting: ~1 % of F_max


def test_muscles_not_reserves_carry_moderate_loads(solver) -> None:
    # Reserves close the balance exactly, so check that they stay negligible where muscles suffice.
    for pose in ([0, 30, 0], [0, 90, 0], [30, 60, 20], [-40, 45, -30], [45, 100, 10]):
        solver.reset()
        r = solver.solve(np.radians(pose), wrench_brace=[3, -8, 2, 0, 0, 0])
        assert r.ok and np.max(np.abs(r.reserves_nm)) < 0.02, (pose, r.reserves_nm)


def test_circular_cone_mode_is_exact_and_between_the_pyramids(solver_factory) -> None:
    # The circle contains the inscribed pyramid: its optimum can only cost less effort, and it keeps
    # F_GH inside the circular cone itself (the peer solver's constraint), unlike the pyramids.
    circ = solver_factory(cone="circular")
    ins = solver_factory(cone="inscribed", cone_faces=8, objective_scale=1.0, eps_abs=1e-8, eps_rel=1e-8)
    rng = np.random.default_rng(21)
    for q in np.radians([-60, 10, -60]) + rng.random((8, 3)) * np.radians([120, 120, 120]):
        rc, ri = circ.solve(q), ins.solve(q)
        assert rc.ok and rc.status == "solved"
        assert rc.cone_margin_rad >= -1e-6
        geo = circ.geometry.evaluate(q)
        np.testing.assert_allclose(geo.moment_arms_m.T @ rc.forces_n + rc.reserves_nm, rc.torques_nm, atol=1e-6)
        w = circ.options.reserve_weight
        if ri.ok:
            cost_c = np.sum(rc.activations**2) + w * np.sum(rc.reserves_nm**2)
            cost_i = np.sum(ri.activations**2) + w * np.sum(ri.reserves_nm**2)
            assert cost_c <= cost_i * (1 + 1e-4) + 1e-6
    rows = static_forces(circ, np.radians([[0, 30, 0], [40, 90, 20]]))
    assert np.all(np.isfinite(rows))


@given(q=POSE)
@settings(max_examples=25, deadline=None)
def test_active_force_is_the_total_less_passive_tension(solver, q) -> None:
    """What drives fatigue (active g·a) and what the joint sees (g·a + passive) are reported apart."""
    solver.reset()
    r = solver.solve(q)
    if not r.ok:
        assert np.all(np.isnan(r.active_forces_n))
        return
    geo = solver.geometry.evaluate(solver.geometry.clamp(q)[0])
    fmax, lts, lopt, pen = solver._params
    passive = passive_force(geo.lengths_m, fmax, lts, lopt, pen, solver.curves)
    gain = active_gain(geo.lengths_m, fmax, lts, lopt, pen, solver.curves)
    assert np.allclose(r.active_forces_n, gain * r.activations, atol=1e-9)
    assert np.allclose(r.forces_n - r.active_forces_n, passive, atol=1e-9)
    assert np.all(r.active_forces_n >= -1e-9) and np.all(r.active_forces_n <= r.forces_n + 1e-9)


def test_a_stretched_but_idle_muscle_has_no_active_force(solver) -> None:
    # Arm raised high: some muscles are stretched into passive tension while the solver leaves them off.
    poses = np.radians([[-40, 140, 60], [30, 130, -60], [60, 120, 80]])
    total, active = static_forces(solver, poses), static_forces(solver, poses, active_only=True)
    idle_but_taut = (active < 1.0) & (total > 20.0)
    assert idle_but_taut.any(), "expected passive tension in an inactive muscle at these poses"
    assert np.all(active <= total + 1e-6)
