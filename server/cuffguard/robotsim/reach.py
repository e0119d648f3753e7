"""Which thesis range-of-motion poses the simulated iiwa can hold, for a patient placement (pure).

Test poses: the thesis's range of motion (Engbers 2025, Table II: plane of elevation −80…80°,
shoulder elevation 0…144°, axial rotation −80…90°, model coordinates) sampled 5 × 5 × 5 = 125 times,
corners included. A pose is *reachable* when inverse kinematics puts the brace frame on the elbow at
that pose (position error ≤ 2 mm, orientation ≤ 1°, checked with pinocchio), every joint stays ≥ 5°
inside its limit, and the robot can hold the arm there against the patient: the gravity torques of
robot and tool plus Jᵀ·F for a force of ``force_margin_n`` (default 100 N, about the virtual
patient's strongest pull, 35 N·m at a 0.28 m upper arm, with margin) along ±x, ±y, ±z of the base
stay within the iiwa's joint torque limits, and (``body=True``) neither the base column nor the arm's
links pass through the patient's trunk or head (boxes, :data:`BODY_BOXES_P`). The IK is the iiwa's closed form
(:mod:`cuffguard.robotsim.ik_srs`): every configuration branch over a grid of elbow swivel angles
(the 7th DOF; default 5° steps), so a pose is not called unreachable because a local solver gave
up; of the candidates inside the limit margin the ``max_checks`` with the widest margin are checked
for the load, and the one with the smallest worst torque ratio is kept. Units: m, rad, N.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cuffguard.robotsim import iiwa, ik_batch, ik_srs

THESIS_ROM_DEG = ((-80.0, 80.0), (0.0, 144.0), (-80.0, 90.0))
POS_TOL_M = 2e-3
ROT_TOL_RAD = np.radians(1.0)
LIMIT_MARGIN_RAD = np.radians(5.0)
FORCE_MARGIN_N = 100.0
N_SWIVEL = 72
MAX_CHECKS = 12


def thesis_test_poses(per_axis: int = 5) -> NDArray[np.float64]:
    """(per_axis³, 3) model coordinates [rad] spanning the thesis range of motion."""
    axes = [np.radians(np.linspace(lo, hi, per_axis)) for lo, hi in THESIS_ROM_DEG]
    return np.array(list(itertools.product(*axes)))


@dataclass(frozen=True)
class ReachReport:
    reachable: NDArray[np.bool_]  # (N,)
    reason: tuple[str, ...]  # "" when reachable, else why not ("ik", "collision" or "torque")
    joints: NDArray[np.float64]  # (N, 7) the holding solution (NaN where none)
    torque_ratio: NDArray[np.float64]  # (N,) worst |τ| / τ_limit of that solution (NaN where none)

    @property
    def fraction(self) -> float:
        return float(np.mean(self.reachable))


def _load_ratio(robot: iiwa.IiwaModel, q: NDArray, force_n: float) -> float:
    """Worst |gravity + Jᵀ·F| / τ_limit over F = ±force_n along the base axes."""
    g = pin.computeGeneralizedGravity(robot.model, robot.data, q)
    pin.computeJointJacobians(robot.model, robot.data, q)
    jac = pin.getFrameJacobian(robot.model, robot.data, robot.brace, pin.LOCAL_WORLD_ALIGNED)[:3]
    loads = np.abs(g[None] + (np.vstack([np.eye(3), -np.eye(3)]) * force_n) @ jac)
    return float(np.max(loads / iiwa.TAU_LIMIT))


#: The patient's body as boxes in P [m] (right arm; x anterior, y up, z right-lateral; GH at 0):
#: trunk from 5 cm medial of GH to the other shoulder, and the head. Assumed adult proportions.
BODY_BOXES_P = (((-0.12, 0.12), (-0.60, 0.05), (-0.42, -0.05)), ((-0.12, 0.12), (0.05, 0.35), (-0.30, -0.12)))
LINK_RADIUS_M = 0.07  # iiwa link radius + clearance


def collides(q: NDArray, shoulder_rot: NDArray, shoulder_pos: NDArray) -> NDArray[np.bool_]:
    """(K, 7) joints → whether the base column or the upper/lower arm links come within
    ``LINK_RADIUS_M`` of the patient's body boxes (points every 5 cm along base→S→E→W)."""
    _, _, _, origins = ik_batch.forward(q, np.eye(4))
    chain = np.concatenate([np.zeros((len(q), 1, 3)), origins[:, [1, 3, 5]]], axis=1)  # base, S, E, W
    s = np.linspace(0.0, 1.0, 9)[None, None, :, None]
    pts = (chain[:, :-1, None] * (1 - s) + chain[:, 1:, None] * s).reshape(len(q), -1, 3)
    pts_p = (pts - shoulder_pos) @ shoulder_rot  # into P
    hit = np.zeros(len(q), dtype=bool)
    for box in BODY_BOXES_P:
        lo, hi = np.array(box).T
        gap = np.maximum(np.maximum(lo - pts_p, pts_p - hi), 0.0)
        hit |= np.any(np.linalg.norm(gap, axis=2) < LINK_RADIUS_M, axis=1)
    return hit


def brace_targets(shoulder_rot: ArrayLike, shoulder_pos: ArrayLike, humerus_m: float,
                  poses: ArrayLike) -> tuple[NDArray, NDArray]:
    """Brace rotations (N, 3, 3) and positions (N, 3) in the base for model-coordinate poses (N, 3) [rad]."""
    from cuffguard.biomech import robot_angles as ra

    r_bp, p_bp = np.asarray(shoulder_rot, dtype=float), np.asarray(shoulder_pos, dtype=float)
    rots, pos = [], []
    for q_model in np.asarray(poses, dtype=float):
        r_ph = ra.model_q_to_humerus_rotation(q_model)
        rots.append(r_bp @ r_ph)
        pos.append(p_bp + r_bp @ (r_ph @ np.array([0.0, -humerus_m, 0.0])))
    return np.array(rots), np.array(pos)


def reachability(shoulder_rot: ArrayLike, shoulder_pos: ArrayLike, humerus_m: float, poses: ArrayLike,
                 tool: iiwa.Tool | None = None, force_margin_n: float = FORCE_MARGIN_N,
                 gravity_base: ArrayLike = (0.0, 0.0, -9.81), n_swivel: int = N_SWIVEL,
                 max_checks: int = MAX_CHECKS, body: bool = True) -> ReachReport:
    """Reachability of model-coordinate ``poses`` (N, 3) [rad] for the patient's shoulder frame P at
    (``shoulder_rot``, ``shoulder_pos``) in the robot base (see the module docstring)."""
    tool = tool or iiwa.Tool()
    robot = iiwa.build(tool, np.asarray(gravity_base, dtype=float))
    rots, pos = brace_targets(shoulder_rot, shoulder_pos, humerus_m, poses)
    r_bp, p_bp = np.asarray(shoulder_rot, dtype=float), np.asarray(shoulder_pos, dtype=float)
    cand = ik_srs.brace_ik(rots, pos, tool, n_swivel)
    margin = np.nan_to_num(np.min(iiwa.Q_LIMIT - np.abs(cand), axis=2), nan=-np.inf)  # (N, C)
    n = len(pos)
    ok, why = np.zeros(n, dtype=bool), []
    joints, ratio = np.full((n, iiwa.N_JOINTS), np.nan), np.full(n, np.nan)
    for i in range(n):
        target = pin.SE3(rots[i], pos[i])
        best, best_ratio = None, np.inf
        inside = cand[i, margin[i] >= LIMIT_MARGIN_RAD]
        if body and len(inside):
            clear = ~collides(inside, r_bp, p_bp)
            if not clear.any():
                why.append("collision")
                continue
            inside = inside[clear]
        order = np.argsort(-np.min(iiwa.Q_LIMIT - np.abs(inside), axis=1))
        for q in inside[order[:max_checks]]:
            err = pin.log6(iiwa.frame_pose(robot, q, robot.brace).actInv(target)).vector
            if (np.linalg.norm(err[:3]) > POS_TOL_M or np.linalg.norm(err[3:]) > ROT_TOL_RAD
                    or iiwa.limit_margin(q)[0] < LIMIT_MARGIN_RAD):
                continue
            r = _load_ratio(robot, q, force_margin_n)
            if r < best_ratio:
                best, best_ratio = q, r
        if best is None:
            why.append("ik")
            continue
        joints[i], ratio[i] = best, best_ratio
        ok[i] = best_ratio <= 1.0
        why.append("" if ok[i] else "torque")
    return ReachReport(ok, tuple(why), joints, ratio)


__all__ = ["FORCE_MARGIN_N", "ReachReport", "brace_targets", "reachability", "thesis_test_poses"]
