"""The live sessions' muscle model feeds fatigue the active fibre force, not passive tension."""

from __future__ import annotations

import numpy as np

from cuffguard.modeltools.defaults import load_default_solver
from cuffguard.session.models import SolverMuscles

BUNDLES = ("Infraspinatus_I", "Infraspinatus_S", "Supraspinatus_P", "Supraspinatus_A")


def test_solver_muscles_give_the_protected_bundles_active_force() -> None:
    solver, reference = load_default_solver(), load_default_solver()
    muscles = SolverMuscles(solver, BUNDLES)
    cols = [reference.names.index(b) for b in BUNDLES]
    q, qd = np.radians([-40.0, 140.0, 60.0]), np.zeros(3)
    sample = muscles(q, qd, None, 0.0)
    r = reference.solve(q, qd=qd)
    assert sample.ok and r.ok
    assert np.allclose(sample.forces_n, r.active_forces_n[cols], atol=1e-6)
    assert np.allclose(sample.activations, r.activations[cols], atol=1e-9)
    # at this pose passive tension is real and would otherwise be counted as fatiguing effort
    assert np.any(r.forces_n[cols] - r.active_forces_n[cols] > 10.0)


def test_a_sessions_first_frame_is_solved_however_short_it_is() -> None:
    # A live session's first game frame lasts a fraction of a millisecond. Bounded by activation
    # dynamics from no previous frame, the arm could not be held at the laptop start pose: every laptop
    # session could begin with one failed solver frame.
    muscles = SolverMuscles(load_default_solver(), BUNDLES)
    q, qd = np.array([0.0, 0.35, 0.0]), np.array([0.0, 0.0, 0.8])
    first = muscles(q, qd, None, 2e-4)
    assert first.ok and np.all(np.isfinite(first.forces_n))
    reference = load_default_solver()
    cols = [reference.names.index(b) for b in BUNDLES]
    static = reference.solve(q, qd=qd)
    assert np.allclose(first.activations, static.activations[cols], atol=1e-6)
    # later frames are bounded by the previous one again: a sudden jump cannot be followed at once
    jump = muscles(np.array([0.4, 1.3, 0.0]), qd, None, 2e-4)
    free = reference.solve(np.array([0.4, 1.3, 0.0]), qd=qd)
    assert not jump.ok or not np.allclose(jump.activations, free.activations[cols], atol=1e-3)
