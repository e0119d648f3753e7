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
