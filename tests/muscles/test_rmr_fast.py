"""The real-time path (DAQP dense QP + fused inputs) against the plain reference formulation.

Reference: the same RMR problem assembled as before (``qp="osqp"``: geometry via ``evaluate``,
``active_gain``/``passive_force``, pinocchio inverse dynamics) solved with tight osqp tolerances and
an unscaled objective, i.e. to ~1e-8 of the optimum. Speed is the benchmark's job, not asserted here.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.bench.muscles import trajectory
from cuffguard.muscles.force_length import RigidTendonForces, active_gain, passive_force
from cuffguard.muscles.rmr import RMROptions, RMRSolver

TIGHT = {"objective_scale": 1.0, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000}


@pytest.fixture(scope="module")
def parts(solver_factory):
    fast = solver_factory()
    ref = RMRSolver(fast.geometry, fast.arm, RMROptions(**TIGHT), qp="osqp")
    return fast, ref


def test_fast_path_matches_reference_at_random_static_poses(parts) -> None:
    fast, ref = parts
    rng = np.random.default_rng(2026)
    poses = np.radians([-80, 0, -80]) + rng.random((40, 3)) * np.radians([160, 144, 170])
    for q in poses:
        fast.reset()
        ref.reset()
        a, b = fast.solve(q), ref.solve(q)
        assert a.ok and b.ok, (q, a.status, b.status)
        assert a.status == "solved"
        assert np.max(np.abs(a.activations - b.activations)) < 1e-4, q
        np.testing.assert_allclose(a.reaction_force_n, b.reaction_force_n, atol=0.05)
        np.testing.assert_allclose(a.reserves_nm, b.reserves_nm, atol=1e-3)
        assert a.cone_margin_rad == pytest.approx(b.cone_margin_rad, abs=1e-4)


def test_fast_path_matches_reference_along_a_moving_trajectory(parts) -> None:
    # Activation-dynamics bounds (dt = 1 ms), velocities, accelerations and a brace force: the
    # frames the 1 kHz loop sees. Each solver carries its own previous activations.
    fast, ref = parts
    fast.reset()
    ref.reset()
    q, qd, qdd = trajectory(300, 1e-3)
    worst = 0.0
    for k in range(0, 300, 2):  # every 2 ms: the bounds bind at the steps between
        w = [3.0, -9.0, 1.5, 0.0, 0.0, 0.0]
        a = fast.solve(q[k], qd[k], qdd[k], w, dt_s=2e-3)
        b = ref.solve(q[k], qd[k], qdd[k], w, dt_s=2e-3)
        assert a.ok and b.ok
        np.testing.assert_allclose(a.torques_nm, b.torques_nm, atol=1e-9)  # closed form = pinocchio
        worst = max(worst, float(np.max(np.abs(a.activations - b.activations))))
    assert worst < 1e-3


def test_stability_off_and_cold_retry_paths(solver_factory) -> None:
    free_fast = solver_factory(stability=False)
    free_ref = RMRSolver(free_fast.geometry, free_fast.arm, RMROptions(stability=False, **TIGHT), qp="osqp")
    for q in np.radians([[0, 30, 0], [40, 100, 20], [-50, 60, -40]]):
        a, b = free_fast.solve(q), free_ref.solve(q)
        assert a.ok and b.ok
        assert np.max(np.abs(a.activations - b.activations)) < 1e-4
    with pytest.raises(ValueError):
        RMRSolver(free_fast.geometry, free_fast.arm, qp="cvx")


def test_a_failed_frame_does_not_poison_the_next(solver_factory) -> None:
    solver = solver_factory()
    good = solver.solve([0.2, 0.9, 0.1])
    bad = solver.solve([0.2, 0.9, 0.1], wrench_brace=[0, 20000, 0, 0, 0, 0], dt_s=1e-3)
    assert not bad.ok and bad.status != "solved" and np.all(np.isnan(bad.forces_n))
    again = solver.solve([0.2, 0.9, 0.1], dt_s=1e-3)
    assert again.ok
    np.testing.assert_allclose(again.activations, good.activations, atol=1e-6)


@given(scale=st.floats(0.3, 2.5), seed=st.integers(0, 10_000))
@settings(max_examples=25, deadline=None)
def test_fused_forces_equal_the_plain_functions(table, scale, seed) -> None:
    """Both code paths of RigidTendonForces (range known → no clipping; unknown → clipped) equal
    active_gain/passive_force, including fibres outside the sampled curves (passive extrapolated)."""
    from cuffguard.muscles.force_length import TabulatedCurves

    curves = TabulatedCurves.from_table(table.curve_norm_length, table.active_force_length, table.passive_force_length)
    params = (table.f_max_n, table.tendon_slack_length_m, table.optimal_fiber_length_m, table.pennation_rad)
    lengths = np.asarray(table.lengths).reshape(-1, len(table.names))
    lo, hi = lengths.min(axis=0), lengths.max(axis=0)
    rng = np.random.default_rng(seed)
    inside = lo + rng.random(len(lo)) * (hi - lo)
    anywhere = params[1] + params[2] * scale * rng.random(len(lo)) * 1.5  # fibres from ~0 to > 3 l_opt
    for rng_arg, l_mt in (((lo, hi), inside), (None, anywhere), (None, inside)):
        f = RigidTendonForces(*params, curves, rng_arg)
        gain, fp = f(l_mt)
        np.testing.assert_allclose(gain, active_gain(l_mt, *params, curves), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(fp, passive_force(l_mt, *params, curves), rtol=1e-9, atol=1e-9)
    thelen = RigidTendonForces(*params, None, (lo, hi))
    np.testing.assert_allclose(thelen(inside)[0], active_gain(inside, *params, None), rtol=1e-12)


def test_range_outside_the_curves_falls_back_to_clipping(table) -> None:
    from cuffguard.muscles.force_length import TabulatedCurves

    curves = TabulatedCurves.from_table(table.curve_norm_length, table.active_force_length, table.passive_force_length)
    params = (table.f_max_n, table.tendon_slack_length_m, table.optimal_fiber_length_m, table.pennation_rad)
    far = params[1] + 5.0 * params[2]  # l̃ ≈ 5: beyond the last sample (3.0)
    f = RigidTendonForces(*params, curves, (params[1], far))
    assert not f._inside
    np.testing.assert_allclose(f(far)[1], passive_force(far, *params, curves), rtol=1e-9)


@given(q=st.tuples(st.floats(-3.0, 3.0), st.floats(-1.0, 3.5), st.floats(-3.0, 3.0)))
@settings(max_examples=40, deadline=None)
def test_fast_clamp_and_interpolation_equal_the_plain_ones(parts, q) -> None:
    geo = parts[0].geometry
    qc, clamped = geo.clamp_fast(np.array(q))
    ref_q, ref_clamped = geo.clamp(q)
    assert clamped == ref_clamped
    np.testing.assert_array_equal(qc, ref_q)
    rows, sample = geo.packed(qc), geo.evaluate(q)
    np.testing.assert_allclose(rows[:, 0], sample.lengths_m, atol=1e-15)
    np.testing.assert_allclose(rows[:, 1:4], sample.moment_arms_m, atol=1e-15)
    np.testing.assert_allclose(rows[:, 4:], sample.directions, atol=1e-15)


@pytest.mark.parametrize("bad", [[0.0, 1.0], [0.0, np.nan, 0.0], [np.inf, -np.inf, 0.0], [[0.0], [1.0], [2.0]], "abc"])
def test_fast_clamp_rejects_bad_poses(parts, bad) -> None:
    with pytest.raises(ValueError):
        parts[0].geometry.clamp_fast(np.array(bad) if not isinstance(bad, str) else bad)


def test_time_limit_reports_late_frames(solver_factory) -> None:
    # 1 ns: every solve is late, so every frame must come back failed, with no numbers.
    late = solver_factory(time_limit_s=1e-9).solve([0.2, 0.9, 0.1], dt_s=1e-3)
    assert not late.ok and late.status == "run time limit reached" and np.all(np.isnan(late.activations))
    assert solver_factory(time_limit_s=1.0).solve([0.2, 0.9, 0.1], dt_s=1e-3).ok
