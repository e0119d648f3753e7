"""Optional: our RMR solver against the lab's peer solver (BATON, ../shared/reference) at static poses.

Runs the peer in a child process (``cuffguard.modeltools.peer``) with the settings of issue 12 and
prints the figures; the full measurement (more poses) is ``cuffguard muscles compare-peer`` and
docs/validation.md. Also checks the tabulated Millard curves and rigid-tendon force gains against
OpenSim's own muscle objects.
"""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.modeltools.peer import missing_reason

pytestmark = pytest.mark.opensim

REASON = missing_reason()
if REASON:
    pytest.skip(REASON, allow_module_level=True)


@pytest.fixture(scope="module")
def osim_model():
    import opensim

    from cuffguard.modeltools.defaults import reference_model_path

    opensim.Logger.setLevelString("error")
    model = opensim.Model(reference_model_path())
    muscles = [opensim.Millard2012EquilibriumMuscle.safeDownCast(model.getMuscles().get(i))
               for i in range(model.getMuscles().getSize())]
    for m in muscles:
        m.set_ignore_tendon_compliance(True)
        m.set_ignore_activation_dynamics(True)
    state = model.initSystem()
    return model, state, muscles


def test_tabulated_curves_match_opensim(table, osim_model) -> None:
    from cuffguard.muscles.force_length import TabulatedCurves

    _, _, muscles = osim_model
    curves = TabulatedCurves.from_table(table.curve_norm_length, table.active_force_length, table.passive_force_length)
    x = np.random.default_rng(3).uniform(0.3, 2.2, 200)
    for i in (0, 11, 17):
        fa, fp = muscles[i].getActiveForceLengthCurve(), muscles[i].getFiberForceLengthCurve()
        lt = np.tile(x[:, None], (1, len(table.names)))
        ours_a, ours_p = curves.active_multiplier(lt)[:, i], curves.passive_multiplier(lt)[:, i]
        np.testing.assert_allclose(ours_a, [fa.calcValue(float(v)) for v in x], atol=2e-4)
        np.testing.assert_allclose(ours_p, [fp.calcValue(float(v)) for v in x], atol=2e-4)


def test_force_gains_match_opensim_at_random_poses(table, solver_factory, osim_model) -> None:
    from cuffguard.modeltools.peer_compare import random_poses
    from cuffguard.muscles.force_length import active_gain, passive_force
    from cuffguard.muscles.table import COORDINATES

    model, state, muscles = osim_model
    coords = [model.getCoordinateSet().get(c) for c in COORDINATES]
    solver = solver_factory()
    fmax, lts, lopt, pen = solver._params
    worst_a = worst_p = 0.0
    for q in random_poses(15, seed=11):
        for c, v in zip(coords, q, strict=True):
            c.setValue(state, float(v), False)
        model.realizeVelocity(state)
        cos_a = np.array([m.getCosPennationAngle(state) for m in muscles])
        osim_a = np.array([m.getActiveForceLengthMultiplier(state) for m in muscles]) * fmax * cos_a
        osim_p = np.array([m.getPassiveForceMultiplier(state) for m in muscles]) * fmax * cos_a
        length = np.array([m.getLength(state) for m in muscles])  # same length: tests the fibre model + curves
        worst_a = max(worst_a, float(np.max(np.abs(active_gain(length, fmax, lts, lopt, pen, solver.curves) - osim_a))))
        ours_p = passive_force(length, fmax, lts, lopt, pen, solver.curves)
        worst_p = max(worst_p, float(np.max(np.abs(ours_p - osim_p))))
    print(f"\nworst active gain difference {worst_a:.3f} N, passive {worst_p:.3f} N")
    assert worst_a < 1.0 and worst_p < 1.0


def test_activations_match_the_peer_solver() -> None:
    from cuffguard.modeltools.peer_compare import compare_with_peer

    rep = compare_with_peer(count=6, seed=99)
    print(f"\n{rep['poses_compared']} poses: MAE {rep['mae']:.4f}, r {rep['pearson_r']:.3f}, worst cuff "
          f"{rep['cuff_worst']:.3f}, speed ratio {rep['speed_ratio']:.0f}x; worst poses {rep['worst_poses_deg']}")
    assert rep["poses_compared"] >= 5
    # A handful of poses; the published figures (docs/validation.md) come from compare-peer at 200 poses.
    assert rep["mae"] < 0.03
    assert rep["pearson_r"] > 0.85
