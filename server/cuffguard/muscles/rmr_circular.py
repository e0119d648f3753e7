"""The RMR problem with the exact circular glenoid cone, as a second-order cone program (Clarabel).

Same problem as :mod:`cuffguard.muscles.rmr` (see there), with the stability constraint the peer
solver uses — the joint reaction F_GH within the half-angle θ of the cone axis e, i.e.
c = (angle/θ)² − 1 ≤ 0 (Belli et al. 2023) — written as the second-order cone
‖(u·F, w·F)‖ ≤ tan θ · (e·F) (u, w ⟂ e), which is the same set. Clarabel (Goulart & Chen 2024,
interior point, https://clarabel.org) solves it to 1e-8; it is the peer-matching mode
``RMROptions(cone="circular")``: exact but ≈ 10× slower than the osqp pyramid (docs/validation.md).

Variables x = (a, r): activations and reserves [N·m]. Clarabel's form: min ½xᵀPx s.t. A·x + s = b,
s in the product of the zero cone (torque balance, 3 rows), the non-negative cone (activation
bounds, 2n rows) and one 3-dimensional second-order cone.
"""

from __future__ import annotations

import math

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from cuffguard.muscles.cone import cone_basis

Array = NDArray[np.float64]

#: Clarabel statuses that carry a solution, and the status reported for each. "AlmostSolved" met
#: Clarabel's reduced tolerances (≈ 5e-5 instead of 1e-8): it occurs at a few poses of exact
#: (OpenSim) geometry where the cone constraint is nearly degenerate; its activations match the
#: peer's there (docs/validation.md), so it is a solution, reported as such.
ACCEPTED = {"Solved": "solved", "AlmostSolved": "solved (reduced accuracy)"}


def solve_circular(arms: Array, dirs: Array, gain: Array, fp: Array, tau: Array, f0: Array, lo: Array, hi: Array,
                   weights: Array, reserve_weight: float, axis: Array, half_angle_rad: float,
                   ) -> tuple[Array | None, str]:
    """Activations (n,) of one frame, or None, and Clarabel's status text."""
    n = len(gain)
    p = sp.diags(np.concatenate([2.0 * weights, np.full(3, 2.0 * reserve_weight)])).tocsc()
    a_eq = np.hstack([arms.T * gain[None], np.eye(3)])
    b_eq = tau - arms.T @ fp
    m = np.hstack([dirs.T * gain[None], np.zeros((3, 3))])  # F = m·x + c
    c = dirs.T @ fp - f0
    u, w = cone_basis(axis)
    t = math.tan(half_angle_rad)
    g = np.vstack([t * (axis @ m), u @ m, w @ m])
    h = np.array([t * (axis @ c), u @ c, w @ c])
    eye = np.eye(n, n + 3)
    a = np.vstack([a_eq, -eye, eye, -g])
    b = np.concatenate([b_eq, -lo, hi, h])
    cones = [clarabel.ZeroConeT(3), clarabel.NonnegativeConeT(2 * n), clarabel.SecondOrderConeT(3)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    sol = clarabel.DefaultSolver(p, np.zeros(n + 3), sp.csc_matrix(a), b, cones, settings).solve()
    status = str(sol.status)
    if status not in ACCEPTED:
        return None, status
    return np.asarray(sol.x[:n], dtype=float), ACCEPTED[status]


__all__ = ["solve_circular"]
