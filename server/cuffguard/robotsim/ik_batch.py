"""Batched inverse kinematics of the iiwa's brace frame, many targets × many seeds at once (pure numpy).

Used by :mod:`cuffguard.robotsim.reach` to decide reachability without an IK that gives up early:
each target gets ``n_seeds`` starts (a fixed spread over the elbow's swivel and the arm's
configuration branches, plus seeded random ones), every start runs damped least-squares steps

    Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e  +  (I − J⁺J) · k (q_mid − q)                       (rad)

with e = (position error [m], orientation error log(R_t R_eᵀ) [rad]) in the base frame and J the
base-frame geometric Jacobian of the brace frame [m/rad, 1]; the null-space term uses the 7th DOF
to move joints towards mid-range, and q is clamped ``limit_margin`` inside the joint limits so a
converged solution already has that margin. Kinematics: the modified D-H rows and tool offsets of
:mod:`cuffguard.robotsim.iiwa` (the same numbers pinocchio uses; reach.py re-checks every answer with
pinocchio). Units: m, rad.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cuffguard.robotsim import iiwa

_LAMBDA2 = 1e-4


def _placements() -> NDArray[np.float64]:
    out = np.zeros((iiwa.N_JOINTS, 4, 4))
    for i, (alpha, a, d) in enumerate(iiwa.MDH):
        c, s = np.cos(alpha), np.sin(alpha)
        rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        out[i, :3, :3] = rot
        out[i, :3, 3] = rot @ np.array([a, 0.0, d])
        out[i, 3, 3] = 1.0
    return out


_PLACEMENTS = _placements()


def brace_in_link7(tool: iiwa.Tool) -> NDArray[np.float64]:
    """4×4 pose of the brace frame in joint 7's frame [m]."""
    t = np.eye(4)
    pose = tool.brace_in_flange()
    t[:3, :3] = pose.rotation
    t[:3, 3] = pose.translation + np.array([0.0, 0.0, iiwa.FLANGE_D_M])
    return t


def forward(q: NDArray, tip: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """(N, 7) joints → brace rotation (N, 3, 3), position (N, 3), joint axes z_i (N, 7, 3), origins (N, 7, 3)."""
    n = q.shape[0]
    t = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    axes, origins = np.empty((n, iiwa.N_JOINTS, 3)), np.empty((n, iiwa.N_JOINTS, 3))
    c, s = np.cos(q), np.sin(q)
    for i in range(iiwa.N_JOINTS):
        t = t @ _PLACEMENTS[i]
        axes[:, i], origins[:, i] = t[:, :3, 2], t[:, :3, 3]
        rz = np.zeros((n, 4, 4))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1] = c[:, i], -s[:, i], s[:, i], c[:, i]
        rz[:, 2, 2] = rz[:, 3, 3] = 1.0
        t = t @ rz
    t = t @ tip
    return t[:, :3, :3], t[:, :3, 3], axes, origins


def _log_rot(r: NDArray) -> NDArray:
    """Rotation vectors (N, 3) of rotation matrices (N, 3, 3) [rad]."""
    cos = np.clip((np.trace(r, axis1=1, axis2=2) - 1.0) * 0.5, -1.0, 1.0)
    angle = np.arccos(cos)
    w = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], axis=1)
    sin = np.sin(angle)
    small = sin < 1e-6
    scale = np.where(small, 0.5, angle / (2.0 * np.where(small, 1.0, sin)))
    out = w * scale[:, None]
    near_pi = small & (cos < 0.0)
    if np.any(near_pi):  # angle ≈ π: axis from the diagonal
        d = np.sqrt(np.clip((np.diagonal(r[near_pi], axis1=1, axis2=2) + 1.0) * 0.5, 0.0, None))
        sign = np.sign(np.where(np.abs(w[near_pi]) > 1e-12, w[near_pi], 1.0))
        out[near_pi] = np.pi * d * sign
    return out


def seeds(n_seeds: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """(n_seeds, 7) start configurations: swivel/branch spread first, then uniform random within limits."""
    fixed = []
    for q1 in (0.0, 1.2, -1.2, 2.4, -2.4):
        for q2, q4 in ((0.7, -1.3), (-0.7, 1.3)):
            for q3 in (0.0,):
                fixed.append([q1, q2, q3, q4, 0.0, 0.8 * np.sign(q2), 0.0])
    fixed_arr = np.array(fixed)[:n_seeds]
    extra = max(0, n_seeds - len(fixed_arr))
    lim = iiwa.Q_LIMIT * 0.8
    return np.vstack([fixed_arr, rng.uniform(-lim, lim, size=(extra, iiwa.N_JOINTS))])


def solve(rot_t: NDArray, pos_t: NDArray, tool: iiwa.Tool, n_seeds: int = 16, iters: int = 80,
          limit_margin: float = np.radians(5.5), seed: int = 0,
          extra_starts: NDArray | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """IK of every target (M, 3, 3)/(M, 3) from every start.

    Returns q (M, S, 7), position error (M, S) [m] and orientation error (M, S) [rad], S = number of starts.
    """
    rot_t, pos_t = np.asarray(rot_t, float), np.asarray(pos_t, float)
    m = pos_t.shape[0]
    starts = seeds(n_seeds, np.random.default_rng(seed))
    if extra_starts is not None:
        starts = np.vstack([np.asarray(extra_starts, float).reshape(-1, iiwa.N_JOINTS), starts])
    s = starts.shape[0]
    hi = iiwa.Q_LIMIT - limit_margin
    q = np.clip(np.tile(starts, (m, 1)), -hi, hi)
    rt, pt = np.repeat(rot_t, s, axis=0), np.repeat(pos_t, s, axis=0)
    tip = brace_in_link7(tool)
    eye6, eye7 = np.eye(6), np.eye(iiwa.N_JOINTS)
    for _ in range(iters):
        r, p, z, o = forward(q, tip)
        err = np.concatenate([pt - p, _log_rot(rt @ np.transpose(r, (0, 2, 1)))], axis=1)
        jac = np.concatenate([np.cross(z, p[:, None, :] - o), z], axis=2).transpose(0, 2, 1)  # (N, 6, 7)
        jt = jac.transpose(0, 2, 1)
        a = jac @ jt + _LAMBDA2 * eye6
        step = (jt @ np.linalg.solve(a, err[..., None]))[..., 0]
        null = eye7 - jt @ np.linalg.solve(a, jac)
        posture = -0.3 * q / iiwa.Q_LIMIT
        q = np.clip(q + step + 0.1 * (null @ posture[..., None])[..., 0], -hi, hi)
    r, p, _, _ = forward(q, tip)
    pos_err = np.linalg.norm(pt - p, axis=1)
    rot_err = np.linalg.norm(_log_rot(rt @ np.transpose(r, (0, 2, 1))), axis=1)
    return q.reshape(m, s, iiwa.N_JOINTS), pos_err.reshape(m, s), rot_err.reshape(m, s)


__all__ = ["brace_in_link7", "forward", "seeds", "solve"]
