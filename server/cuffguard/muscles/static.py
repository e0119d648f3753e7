"""Static RMR solutions over many poses at once (the fatigue balancer's grid input).

Solves the problem of :class:`cuffguard.muscles.rmr.RMRSolver` (see there for the formulation and
its sources) at static poses, with the pose-dependent inputs vectorised over all poses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.muscles.force_length import active_gain, passive_force

if TYPE_CHECKING:
    from cuffguard.muscles.rmr import RMRSolver

Array = NDArray[np.float64]


def static_forces(solver: RMRSolver, poses: ArrayLike, accurate: bool = False, active_only: bool = False) -> Array:
    """Muscle forces [N] (N, n) at static poses (N, 3) [rad]: zero velocity, no external wrench, no
    activation-dynamics bounds; rows of frames that failed to solve are NaN. ``active_only``: the
    contractile force g·a alone (what drives fatigue, see :class:`~cuffguard.muscles.rmr.RMRResult`),
    else the total g·a + p.

    Same problem as :meth:`RMRSolver.solve` per pose, with geometry, force gains and gravity loads
    computed for all poses at once and the poses visited in a serpentine order, so that each warm
    start comes from a neighbour. ``accurate=True`` solves with objective scale 1 (reference
    accuracy, slower) instead of the solver's real-time setting. Poses that fail are solved again
    with the other setting (on the 5° reference grid no pose fails both); see
    docs/validation.md for speed and accuracy of both.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
        raise ValueError(f"poses must be a finite (N, 3) array, got shape {poses.shape}")
    lengths, arms, dirs = solver.geometry.evaluate_many(poses)
    lo_b, hi_b = solver.geometry.bounds
    taus, f0s = solver.arm.static_loads(np.minimum(np.maximum(poses, lo_b), hi_b))
    fmax, lts, lopt, pen = solver._params
    gains = active_gain(lengths, fmax, lts, lopt, pen, solver.curves)
    fps = (passive_force(lengths, fmax, lts, lopt, pen, solver.curves) if solver.options.passive
           else np.zeros_like(gains))
    lo, hi = np.full(solver.n, solver.options.min_activation), np.ones(solver.n)
    out = np.full((len(poses), solver.n), np.nan)
    realtime = solver.options.objective_scale
    order = _serpentine(poses)
    try:
        for scale in ((1.0, realtime) if accurate else (realtime, 1.0)):
            solver.reset()
            solver.set_objective_scale(scale)
            for i in order:
                if not np.isnan(out[i, 0]):
                    continue
                solver._fill(arms[i], dirs[i], gains[i], fps[i], taus[i], f0s[i], lo, hi)
                solver._solver.update(Ax=solver._data, l=solver._l, u=solver._u)
                a = solver._solve_raw()
                if a is not None:
                    out[i] = gains[i] * np.minimum(np.maximum(a, lo), hi) + (0.0 if active_only else fps[i])
            order = order[np.isnan(out[order, 0])]
    finally:
        solver.set_objective_scale(realtime)
        solver.reset()
    return out


def _serpentine(poses: Array) -> NDArray[np.intp]:
    """Visiting order: sort by plane_elv, then shoulder_elv and axial_rot alternating direction."""
    if len(poses) < 3:
        return np.arange(len(poses))
    _, i0 = np.unique(poses[:, 0], return_inverse=True)
    _, i1 = np.unique(poses[:, 1], return_inverse=True)
    k1 = np.where(i0 % 2 == 1, -i1, i1)
    k2 = np.where((i0 + i1) % 2 == 1, -poses[:, 2], poses[:, 2])
    return np.lexsort((k2, k1, i0))
