"""The RMR frame with the exact circular glenoid cone, by tangent cutting planes on DAQP.

Same problem as :mod:`cuffguard.muscles.rmr_circular` (the peer's cone c = (angle/θ)² − 1 ≤ 0,
Belli et al. 2023): the joint reaction F_GH = Σ d_i·(g_i·a_i + p_i) − F_0 [N] within the half-angle
θ of the cone axis e. The circular cone is the intersection of its tangent half-spaces: along the
generator at azimuth φ (u, w ⟂ e) the tangent plane's inward normal is

    n(φ) = sin θ · e − cos θ · (cos φ · u + sin φ · w),     n(φ)·F ≥ 0.

Kelley's cutting-plane method (Kelley 1960, J. SIAM 8:703) on these: solve the QP (DAQP, exact
active set, :mod:`cuffguard.muscles.rmr_dense`) with an outer pyramid of such planes, and while the
solution's F_GH lies outside the circle by more than ``tol_rad``, add the tangent plane at its
azimuth and solve again. The polyhedra shrink towards the circular cone from outside, so the
objective never decreases and every intermediate solution is at least as good as the exact one;
the returned one lies outside the circle by at most ``tol_rad``. Near the rim the excess of a
vertex between two cuts Δφ apart is ≈ tan θ·Δφ²/8, and a cut at its azimuth halves Δφ: a handful of
solves of a 25-variable QP, far cheaper than the interior-point second-order-cone solve
(docs/validation.md). Units: N, N·m, rad.
"""

from __future__ import annotations

import math

import daqp
import numpy as np
from numpy.typing import NDArray

from cuffguard.muscles.cone import cone_basis

Array = NDArray[np.float64]

#: Tangent planes of the first solve (an outer octagonal pyramid).
START_CUTS = 8
#: Largest angle [rad] by which the returned F_GH may lie outside the circular cone. At 1e-7 the
#: activations agree with Clarabel's interior-point solution to ≤ 0.005 (at 1e-5: 0.03 — near the
#: rim the optimum is that sensitive to the cone; docs/validation.md).
TOL_RAD = 1e-7
MAX_CUTS = 48
_INF = 1e30
_EQUALITY = 5


def tangent_normals(axis: Array, u: Array, w: Array, half_angle_rad: float, azimuths_rad: Array) -> Array:
    """Inward normals (k, 3) of the circular cone's tangent planes along the generators at ``azimuths_rad``."""
    phi = np.asarray(azimuths_rad, dtype=float)[:, None]
    return math.sin(half_angle_rad) * axis[None] - math.cos(half_angle_rad) * (np.cos(phi) * u + np.sin(phi) * w)


def solve_circular_cuts(arms: Array, dirs: Array, gain: Array, fp: Array, tau: Array, f0: Array, lo: Array,
                        hi: Array, weights: Array, reserve_weight: float, axis: Array, half_angle_rad: float,
                        tol_rad: float = TOL_RAD) -> tuple[Array | None, str, int]:
    """Activations (n,) of one frame or None, status text, and the number of QP solves."""
    n = len(gain)
    h = np.diag(np.concatenate([2.0 * np.asarray(weights, float), np.full(3, 2.0 * reserve_weight)]))
    f = np.zeros(n + 3)
    m = np.zeros((3, n + 3))
    m[:, :n] = dirs.T * gain  # F_GH = m·x + c
    c = dirs.T @ fp - f0
    u, w = cone_basis(axis)
    # Rows: 3 torque equalities, then up to MAX_CUTS tangent planes; bounds: n + 3 simple, then rows.
    a = np.zeros((3 + MAX_CUTS, n + 3))
    a[:3, :n] = arms.T * gain
    a[:3, n:] = np.eye(3)
    upper = np.full(n + 6 + MAX_CUTS, _INF)
    lower = np.full(n + 6 + MAX_CUTS, -_INF)
    upper[:n], lower[:n] = hi, lo
    upper[n + 3: n + 6] = lower[n + 3: n + 6] = tau - arms.T @ fp
    sense = np.zeros(n + 6 + MAX_CUTS, dtype=np.int32)
    sense[n + 3: n + 6] = _EQUALITY
    normals = tangent_normals(axis, u, w, half_angle_rad, 2.0 * np.pi * np.arange(START_CUTS) / START_CUTS)
    k = START_CUTS
    a[3:3 + k] = normals @ m
    lower[n + 6: n + 6 + k] = -(normals @ c)
    for solves in range(1, MAX_CUTS - START_CUTS + 2):
        x, _, flag, _ = daqp.solve(h, f, a[:3 + k], upper[:n + 6 + k], lower[:n + 6 + k], sense[:n + 6 + k])
        if flag < 1:
            return None, f"daqp exit flag {flag}", solves
        x = np.asarray(x)
        fx, fy, fz = (m @ x + c).tolist()
        along = fx * axis[0] + fy * axis[1] + fz * axis[2]
        cu, cw = fx * u[0] + fy * u[1] + fz * u[2], fx * w[0] + fy * w[1] + fz * w[2]
        if math.atan2(math.hypot(cu, cw), along) <= half_angle_rad + tol_rad:
            return x[:n], "solved", solves
        if k == MAX_CUTS:
            break
        cut = tangent_normals(axis, u, w, half_angle_rad, np.array([math.atan2(cw, cu)]))[0]
        a[3 + k] = cut @ m
        lower[n + 6 + k] = -(cut @ c)
        k += 1
    return None, f"no convergence within {MAX_CUTS} cuts", MAX_CUTS - START_CUTS + 1


__all__ = ["MAX_CUTS", "TOL_RAD", "solve_circular_cuts", "tangent_normals"]
