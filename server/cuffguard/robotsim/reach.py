"""Which thesis range-of-motion poses the simulated iiwa can hold, for a patient placement (pure).

Test poses: the thesis's range of motion (Engbers 2025, Table II: plane of elevation −80…80°,
shoulder elevation 0…144°, axial rotation −80…90°, model coordinates) sampled 5 × 5 × 5 = 125 times,
corners included. A pose is *reachable* when damped least-squares IK puts the brace frame on the
elbow at that pose (position error ≤ 2 mm, orientation ≤ 1°), every joint stays ≥ 5° inside its
limit, and the robot can hold the arm there against the patient: the gravity torques of robot and
tool plus Jᵀ·F for a force of ``force_margin_n`` (default 100 N, about the virtual patient's
strongest pull, 35 N·m at a 0.28 m upper arm, with margin) along ±x, ±y, ±z of the base stay
within the iiwa's joint torque limits. Units: m, rad, N.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech import robot_angles as ra
from cuffguard.robotsim import iiwa

THESIS_ROM_DEG = ((-80.0, 80.0), (0.0, 144.0), (-80.0, 90.0))
POS_TOL_M = 2e-3
ROT_TOL_RAD = np.radians(1.0)
LIMIT_MARGIN_RAD = np.radians(5.0)
FORCE_MARGIN_N = 100.0
_STARTS = (np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]), np.array([0.0, 1.0, 0.0, -1.6, 0.0, 0.4, 0.0]),
           np.array([0.8, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]), np.array([-0.8, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]))


def thesis_test_poses(per_axis: int = 5) -> NDArray[np.float64]:
    """(per_axis³, 3) model coordinates [rad] spanning the thesis range of motion."""
    axes = [np.radians(np.linspace(lo, hi, per_axis)) for lo, hi in THESIS_ROM_DEG]
    return np.array(list(itertools.product(*axes)))


@dataclass(frozen=True)
class ReachReport:
    reachable: NDArray[np.bool_]  # (N,)
    reason: tuple[str, ...]  # "" when reachable, else why not

    @property
    def fraction(self) -> float:
        return float(np.mean(self.reachable))


def _holds(robot: iiwa.IiwaModel, q: NDArray, force_n: float) -> bool:
    g = pin.computeGeneralizedGravity(robot.model, robot.data, q)
    pin.computeJointJacobians(robot.model, robot.data, q)
    jac = pin.getFrameJacobian(robot.model, robot.data, robot.brace, pin.LOCAL_WORLD_ALIGNED)[:3]
    loads = np.abs(g[None] + (np.vstack([np.eye(3), -np.eye(3)]) * force_n) @ jac)
    return bool(np.all(loads <= iiwa.TAU_LIMIT))


def reachability(shoulder_rot: ArrayLike, shoulder_pos: ArrayLike, humerus_m: float, poses: ArrayLike,
                 tool: iiwa.Tool | None = None, force_margin_n: float = FORCE_MARGIN_N,
                 gravity_base: ArrayLike = (0.0, 0.0, -9.81)) -> ReachReport:
    """Reachability of model-coordinate ``poses`` (N, 3) [rad] for the patient's shoulder frame P at
    (``shoulder_rot``, ``shoulder_pos``) in the robot base (see the module docstring)."""
    robot = iiwa.build(tool or iiwa.Tool(), np.asarray(gravity_base, dtype=float))
    r_bp, p_bp = np.asarray(shoulder_rot, dtype=float), np.asarray(shoulder_pos, dtype=float)
    ok, why = [], []
    q_prev = _STARTS[0]
    for q_model in np.asarray(poses, dtype=float):
        r_ph = ra.model_q_to_humerus_rotation(q_model)
        target = pin.SE3(r_bp @ r_ph, p_bp + r_bp @ (r_ph @ np.array([0.0, -humerus_m, 0.0])))
        best = None
        for start in (q_prev, *_STARTS):
            q, _ = iiwa.solve_ik(robot, target, start, iters=150)
            err = pin.log6(iiwa.frame_pose(robot, q, robot.brace).actInv(target)).vector
            good = np.linalg.norm(err[:3]) <= POS_TOL_M and np.linalg.norm(err[3:]) <= ROT_TOL_RAD
            if good and iiwa.limit_margin(q)[0] >= LIMIT_MARGIN_RAD:
                best = q
                break
        if best is None:
            ok.append(False)
            why.append("ik")
            continue
        q_prev = best
        holds = _holds(robot, best, force_margin_n)
        ok.append(holds)
        why.append("" if holds else "torque")
    return ReachReport(np.array(ok, dtype=bool), tuple(why))


__all__ = ["FORCE_MARGIN_N", "ReachReport", "reachability", "thesis_test_poses"]
