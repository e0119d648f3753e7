"""Closed-form inverse kinematics of the iiwa (a spherical-shoulder/revolute-elbow/spherical-wrist arm),
all branches over a grid of swivel angles, vectorised (pure numpy).

With the modified D-H rows of :mod:`cuffguard.robotsim.iiwa` the rotation chain is
R_7 = R_z(q1)·R_y(q2)·R_z(q3)·R_{−y}(q4)·R_z(q5)·R_y(q6)·R_z(q7), the shoulder centre S = (0, 0, d_bs),
the elbow E = S + d_se·R_z(q1)R_y(q2)·ẑ and the wrist centre W = E + d_ew·R_z(q1)R_y(q2)R_z(q3)R_{−y}(q4)·ẑ
(joints 5–7 intersect at W). For a brace target the wrist centre is W = p − R_7·ẑ·(flange + tool
offset). Then |SW|² = d_se² + d_ew² + 2·d_se·d_ew·cos q4; the elbow lies on the circle of points
d_se from S and d_ew from W, at swivel angle ψ; the upper-arm direction gives q1, q2 (two
branches), the forearm direction q3, and R_47 = R_z(q5)R_y(q6)R_z(q7) (ZYZ Euler, two branches)
q5…q7. Every candidate is re-checked with forward kinematics by the caller. Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from cuffguard.robotsim import iiwa

D_BS, D_SE, D_EW = iiwa.MDH[0][2], iiwa.MDH[2][2], iiwa.MDH[4][2]
#: The flange in link 7's frame (4×4): FLANGE_D_M along its z axis.
FLANGE_IN_7 = np.eye(4)
FLANGE_IN_7[2, 3] = iiwa.FLANGE_D_M


def _rz(a: NDArray) -> NDArray:
    c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _ry(a: NDArray) -> NDArray:
    c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _wrap(a: NDArray) -> NDArray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def solve(rot_7: NDArray, wrist: NDArray, n_swivel: int = 36) -> NDArray:
    """Joint candidates (M, 8·n_swivel, 7) for link-7 rotations (M, 3, 3) and wrist centres (M, 3) [m];
    NaN rows where the wrist centre is out of the arm's reach."""
    rot_7, wrist = np.asarray(rot_7, float), np.asarray(wrist, float)
    sw = wrist - np.array([0.0, 0.0, D_BS])
    d = np.linalg.norm(sw, axis=1)
    cos4 = (d * d - D_SE ** 2 - D_EW ** 2) / (2.0 * D_SE * D_EW)
    n = sw / np.maximum(d, 1e-12)[:, None]
    ref = np.where(np.abs(n[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    along = (D_SE ** 2 - D_EW ** 2 + d * d) / (2.0 * np.maximum(d, 1e-12))
    rho = np.sqrt(np.clip(D_SE ** 2 - along ** 2, 0.0, None))
    psi = np.linspace(-np.pi, np.pi, n_swivel, endpoint=False)
    circle = np.cos(psi)[None, :, None] * e1[:, None] + np.sin(psi)[None, :, None] * e2[:, None]
    elbow = np.array([0.0, 0.0, D_BS]) + (along[:, None] * n)[:, None, :] + rho[:, None, None] * circle
    u = (elbow - np.array([0.0, 0.0, D_BS])) / D_SE  # (M, P, 3)
    v = (wrist[:, None, :] - elbow) / D_EW
    out = []
    for s2 in (1.0, -1.0):
        q2 = s2 * np.arccos(np.clip(u[..., 2], -1.0, 1.0))
        q1 = np.arctan2(s2 * u[..., 1], s2 * u[..., 0])
        r02 = _rz(q1) @ _ry(q2)
        vp = np.einsum("mpji,mpj->mpi", r02, v)
        for s4 in (1.0, -1.0):
            q4 = s4 * np.arccos(np.clip(cos4, -1.0, 1.0))[:, None] * np.ones_like(q1)
            sin4 = np.sin(q4)
            q3 = np.arctan2(-vp[..., 1] / np.where(np.abs(sin4) < 1e-9, 1e-9, sin4),
                            -vp[..., 0] / np.where(np.abs(sin4) < 1e-9, 1e-9, sin4))
            r04 = r02 @ _rz(q3) @ _ry(-q4)
            r47 = np.einsum("mpji,mjk->mpik", r04, rot_7)
            for s6 in (1.0, -1.0):
                q6 = s6 * np.arccos(np.clip(r47[..., 2, 2], -1.0, 1.0))
                q5 = np.arctan2(s6 * r47[..., 1, 2], s6 * r47[..., 0, 2])
                q7 = np.arctan2(s6 * r47[..., 2, 1], -s6 * r47[..., 2, 0])
                out.append(np.stack([q1, q2, q3, q4, q5, q6, q7], -1))
    q = _wrap(np.concatenate(out, axis=1))
    bad = (cos4 < -1.0) | (cos4 > 1.0)
    q[bad] = np.nan
    return q


def tip_ik(rot_t: NDArray, pos_t: NDArray, tip: NDArray, n_swivel: int = 36) -> NDArray:
    """Joint candidates (M, 8·n_swivel, 7) putting a frame fixed in link 7 (``tip``: its 4×4 pose there,
    e.g. :data:`FLANGE_IN_7` or the brace) at rotations (M, 3, 3), positions (M, 3)."""
    rot_7 = np.asarray(rot_t, float) @ tip[:3, :3].T
    wrist = np.asarray(pos_t, float) - rot_7 @ tip[:3, 3]
    return solve(rot_7, wrist, n_swivel)


def brace_ik(rot_t: NDArray, pos_t: NDArray, tool: iiwa.Tool, n_swivel: int = 36) -> NDArray:
    """Joint candidates (M, 8·n_swivel, 7) putting the brace frame at rotations (M, 3, 3), positions (M, 3)."""
    from cuffguard.robotsim.ik_batch import brace_in_link7

    return tip_ik(rot_t, pos_t, brace_in_link7(tool), n_swivel)


def inside_limits(cand: NDArray, margin_rad: float = math.radians(1.0)) -> NDArray[np.bool_]:
    """Which candidates (..., 7) keep every joint ``margin_rad`` inside its limit (NaN rows: none)."""
    return np.all(np.abs(cand) < iiwa.Q_LIMIT - margin_rad, axis=-1)


__all__ = ["FLANGE_IN_7", "brace_ik", "inside_limits", "solve", "tip_ik"]
