"""Patient placement and robot mount → the set-up the simulator takes, and the search that chose the default.

Room frame: z up. The patient sits upright; facing the robot, the shoulder frame P (x anterior,
y up, z right-lateral) has the axes ``FACING_ROT`` in the room (P's x = −x, y = z, z = y), turned by
``patient_yaw`` about the vertical. The robot base B is mounted with roll/pitch ``mount_rpy``
(R_room←B = R_z(yaw)·R_y(pitch)·R_x(roll), as ``cuffguard adapter kuka-sim --mount-rpy-deg``), so

    R_BP = R_room←Bᵀ · R_z(patient_yaw) · FACING_ROT,   g_B = R_room←Bᵀ · (0, 0, −9.81) m/s²

and the GH centre is given directly in B [m]. :func:`search` scores a placement by the fraction of
thesis range-of-motion poses :func:`cuffguard.robotsim.reach.reachability` calls reachable (a
coarse 3 × 3 × 3 grid, 20° swivel steps, while searching), minus a penalty when the GH centre or the torso comes
within 0.3 m of the robot's base column, using scipy's differential evolution (seeded).
Command: ``nice -n 10 python -m cuffguard.robotsim.placement --seed 0``.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from numpy.typing import NDArray

FACING_ROT = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
GRAVITY_ROOM = np.array([0.0, 0.0, -9.81])
#: Search box: GH x, y, z in B [m], patient yaw, mount roll, mount pitch [deg].
BOUNDS = ((-0.9, 0.9), (-0.9, 0.9), (-0.5, 1.1), (-180.0, 180.0), (-180.0, 180.0), (-90.0, 90.0))


def _rz(a: float) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mount_rotation(roll: float, pitch: float, yaw: float = 0.0) -> NDArray:
    """R_room←B for roll, pitch, yaw [rad] (z-y-x order)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return _rz(yaw) @ ry @ rx


def setup(shoulder_pos: tuple, patient_yaw: float, mount_roll: float,
          mount_pitch: float) -> tuple[NDArray, NDArray, NDArray]:
    """(R_BP, p_BP [m], g_B [m/s²]) of a placement; angles in rad."""
    r_room_b = mount_rotation(mount_roll, mount_pitch)
    r_bp = r_room_b.T @ _rz(patient_yaw) @ FACING_ROT
    return r_bp, np.asarray(shoulder_pos, dtype=float), r_room_b.T @ GRAVITY_ROOM


def _column_distance(p: NDArray) -> float:
    """Distance [m] of a point in B from the robot's base column (segment z = 0 … 0.34 m)."""
    return float(np.linalg.norm(p - np.array([0.0, 0.0, np.clip(p[2], 0.0, 0.34)])))


def clearance_penalty(r_bp: NDArray, p_bp: NDArray) -> float:
    torso = p_bp + r_bp @ np.array([0.0, -0.25, -0.18])  # chest centre: below and medial of GH
    short = max(0.0, 0.3 - _column_distance(p_bp)) + max(0.0, 0.3 - _column_distance(torso))
    return 5.0 * short


def score(x: NDArray, poses: NDArray, humerus_m: float, n_swivel: int = 24, max_checks: int = 3) -> float:
    """−(reachable fraction + 0.01·(1 − mean load ratio)) + clearance penalty (lower is better)."""
    from cuffguard.robotsim.reach import reachability

    r_bp, p_bp, g_b = setup(tuple(x[:3]), *np.radians(x[3:6]))
    pen = clearance_penalty(r_bp, p_bp)
    rep = reachability(r_bp, p_bp, humerus_m, poses, gravity_base=g_b, n_swivel=n_swivel, max_checks=max_checks)
    margin = 1.0 - float(np.nanmean(rep.torque_ratio)) if np.any(rep.reachable) else 0.0
    return -(rep.fraction + 0.01 * margin) + pen


def search(seed: int = 0, maxiter: int = 10, popsize: int = 8, per_axis: int = 3) -> dict:
    from scipy.optimize import differential_evolution

    from cuffguard.robotsim.patient import PatientParams
    from cuffguard.robotsim.reach import thesis_test_poses

    poses, humerus = thesis_test_poses(per_axis), PatientParams().upper_arm_m
    def progress(intermediate_result) -> None:
        print(json.dumps({"x": np.round(intermediate_result.x, 3).tolist(), "score": float(intermediate_result.fun)}),
              file=sys.stderr, flush=True)

    res = differential_evolution(score, BOUNDS, args=(poses, humerus, 18, 2), seed=seed, maxiter=maxiter,
                                 popsize=popsize, polish=False, tol=1e-3, init="sobol", callback=progress)
    return {"x": [round(float(v), 4) for v in res.x], "score": float(res.fun), "evaluations": int(res.nfev)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--maxiter", type=int, default=10)
    ap.add_argument("--popsize", type=int, default=8)
    args = ap.parse_args()
    print(json.dumps(search(args.seed, args.maxiter, args.popsize)))


if __name__ == "__main__":
    main()
