"""Patient placement and robot mount → the set-up the simulator takes, and the search that chose the default.

Room frame: z up. The patient sits upright; facing the robot, the shoulder frame P (x anterior,
y up, z right-lateral) has the axes ``FACING_ROT`` in the room (P's x = −x, y = z, z = y), turned by
``patient_yaw`` about the vertical. The robot base B is mounted with roll/pitch ``mount_rpy``
(R_room←B = R_z(yaw)·R_y(pitch)·R_x(roll), as ``cuffguard adapter kuka-sim --mount-rpy-deg``), so

    R_BP = R_room←Bᵀ · R_z(patient_yaw) · FACING_ROT,   g_B = R_room←Bᵀ · (0, 0, −9.81) m/s²

and the GH centre is given directly in B [m]. :func:`search` scores a placement by the fraction of
thesis range-of-motion poses :func:`cuffguard.robotsim.reach.reachability` calls reachable (a
coarse 3 × 3 × 3 grid, 20° swivel steps, while searching), minus a penalty when the GH centre or the torso comes
within 0.3 m of the robot's base column, using scipy's differential evolution (seeded). With
``--mount`` the search also varies how the brace sits on the flange (:func:`tool_of`: approach
direction around the elbow, roll about the flange axis, bracket shift); :func:`polish` (compass search)
and :func:`refine` (local differential evolution) work on all 125 poses, :func:`verify` applies the full
criterion and counts the wandering bot's box too.
Commands (docs/kuka-sim.md, "Workspace and placement"): ``nice -n 10 python -m cuffguard.robotsim.placement
--mount --seed 0 --maxiter 40``, then ``--polish=X --sweeps 6`` and ``--verify=X`` (X comma-separated).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from cuffguard.robotsim import iiwa

FACING_ROT = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
GRAVITY_ROOM = np.array([0.0, 0.0, -9.81])
#: Search box: GH x, y, z in B [m], patient yaw, mount roll, mount pitch [deg].
BOUNDS = ((-0.9, 0.9), (-0.9, 0.9), (-0.5, 1.1), (-180.0, 180.0), (-180.0, 180.0), (-90.0, 90.0))
#: Brace mount box: approach azimuth, elevation, roll about the flange axis [deg], bracket shift x, y [m].
MOUNT_BOUNDS = ((-180.0, 180.0), (-90.0, 90.0), (-180.0, 180.0), (-0.14, 0.14), (-0.14, 0.14))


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


def tool_of(mount: NDArray, base: iiwa.Tool | None = None) -> iiwa.Tool:
    """``base`` (default: the default tool) with the brace mount (azimuth, elevation, roll [deg], shift x, y [m];
    :func:`cuffguard.robotsim.iiwa.brace_mount_rotation`)."""
    from dataclasses import replace

    from cuffguard.robotsim import iiwa  # lazily: pinocchio is heavy and config imports this module

    rot = iiwa.brace_mount_rotation(*np.radians(mount[:3]))
    return replace(base or iiwa.Tool(), brace_rot=tuple(tuple(float(v) for v in row) for row in rot),
                   brace_shift_m=(float(mount[3]), float(mount[4])))


def score(x: NDArray, poses: NDArray, humerus_m: float, n_swivel: int = 24, max_checks: int = 3) -> float:
    """−(reachable fraction + 0.01·(1 − mean load ratio)) + clearance penalty (lower is better).
    ``x``: placement (GH x, y, z [m], patient yaw, mount roll, pitch [deg]) and, if 11 long, the brace
    mount (azimuth, elevation, roll [deg], shift x, y [m]; :func:`tool_of`)."""
    from cuffguard.robotsim.reach import reachability

    r_bp, p_bp, g_b = setup(tuple(x[:3]), *np.radians(x[3:6]))
    pen = clearance_penalty(r_bp, p_bp)
    tool = tool_of(x[6:11]) if len(x) >= 11 else None
    rep = reachability(r_bp, p_bp, humerus_m, poses, tool=tool, gravity_base=g_b, n_swivel=n_swivel,
                       max_checks=max_checks)
    margin = 1.0 - float(np.nanmean(rep.torque_ratio)) if np.any(rep.reachable) else 0.0
    return -(rep.fraction + 0.01 * margin) + pen


def _report(x: NDArray, value: float) -> None:
    """Progress on stderr (the CLI's log; the search functions return their result)."""
    print(json.dumps({"x": np.round(x, 3).tolist(), "score": float(value)}), file=sys.stderr, flush=True)


def _progress(intermediate_result) -> None:
    _report(intermediate_result.x, intermediate_result.fun)


def search(seed: int = 0, maxiter: int = 10, popsize: int = 8, per_axis: int = 3, mount: bool = False,
           narrow: dict[int, tuple[float, float]] | None = None) -> dict:
    """Coarse global search: differential evolution over the placement (and, with ``mount``, the brace
    mount) on a ``per_axis``³ sub-grid of the thesis poses, 18 swivel steps; ``narrow`` replaces the
    bounds of some coordinates (index → (lo, hi)), e.g. to search one family of mounts."""
    from scipy.optimize import differential_evolution

    from cuffguard.robotsim.patient import PatientParams
    from cuffguard.robotsim.reach import thesis_test_poses

    poses, humerus = thesis_test_poses(per_axis), PatientParams().upper_arm_m
    bounds = list(BOUNDS + (MOUNT_BOUNDS if mount else ()))
    for k, lo_hi in (narrow or {}).items():
        bounds[k] = lo_hi
    res = differential_evolution(score, bounds, args=(poses, humerus, 18, 2), seed=seed, maxiter=maxiter,
                                 popsize=popsize, polish=False, tol=1e-3, init="sobol", callback=_progress)
    return {"x": [round(float(v), 4) for v in res.x], "score": float(res.fun), "evaluations": int(res.nfev)}


def refine(x0: NDArray, seed: int = 0, maxiter: int = 8, popsize: int = 5, step: tuple = (0.15, 30.0, 0.05)) -> dict:
    """Local differential evolution on all 125 thesis poses (18 swivel steps) within ±``step`` (m, deg,
    bracket m) of ``x0``, clipped to the search box."""
    from scipy.optimize import differential_evolution

    from cuffguard.robotsim.patient import PatientParams
    from cuffguard.robotsim.reach import thesis_test_poses

    x0 = np.asarray(x0, dtype=float)
    full = BOUNDS + MOUNT_BOUNDS
    widths = [step[0]] * 3 + [step[1]] * 6 + [step[2]] * 2
    bounds = [(max(lo, v - w), min(hi, v + w)) for v, w, (lo, hi) in zip(x0, widths, full[:len(x0)], strict=False)]
    res = differential_evolution(score, bounds, args=(thesis_test_poses(), PatientParams().upper_arm_m, 18, 2),
                                 seed=seed, maxiter=maxiter, popsize=popsize, polish=False, tol=1e-4,
                                 init="sobol", x0=x0, callback=_progress)
    return {"x": [round(float(v), 4) for v in res.x], "score": float(res.fun), "evaluations": int(res.nfev)}


def polish(x0: NDArray, sweeps: int = 4, step: tuple = (0.05, 10.0, 0.03)) -> dict:
    """Compass search on all 125 thesis poses (18 swivel steps): try ±step along each coordinate, keep what
    scores better, halve the steps after a sweep without a gain. Deterministic; the objective counts poses,
    so it is flat almost everywhere and a local random search rarely finds the next step up."""
    from cuffguard.robotsim.patient import PatientParams
    from cuffguard.robotsim.reach import thesis_test_poses

    poses, humerus = thesis_test_poses(), PatientParams().upper_arm_m
    x = np.asarray(x0, dtype=float).copy()
    full = np.array((BOUNDS + MOUNT_BOUNDS)[:len(x)])
    steps = np.array(([step[0]] * 3 + [step[1]] * 6 + [step[2]] * 2)[:len(x)])
    best, evaluations = score(x, poses, humerus, 18, 2), 1
    for _ in range(sweeps):
        gained = False
        for k in range(len(x)):
            for sign in (1.0, -1.0):
                trial = x.copy()
                trial[k] = np.clip(trial[k] + sign * steps[k], *full[k])
                value = score(trial, poses, humerus, 18, 2)
                evaluations += 1
                if value < best - 1e-9:
                    x, best, gained = trial, value, True
                    _report(x, best)
                    break
        if not gained:
            steps = steps / 2.0
    return {"x": [round(float(v), 4) for v in x], "score": float(best), "evaluations": evaluations}


def verify(x: NDArray) -> dict:
    """The full criterion (:func:`cuffguard.robotsim.reach.reachability` defaults) on the 125 thesis poses
    and on the wandering bot's box (4 × 4 × 3 poses, model coordinates) for placement(+mount) ``x``."""
    from collections import Counter

    from cuffguard.biomech.robot_angles import thorax_angles_to_model_q
    from cuffguard.robotsim.patient import PatientParams
    from cuffguard.robotsim.reach import bot_box_poses, reachability, thesis_test_poses

    x = np.asarray(x, dtype=float)
    r_bp, p_bp, g_b = setup(tuple(x[:3]), *np.radians(x[3:6]))
    tool = tool_of(x[6:11]) if len(x) >= 11 else None
    out = {}
    box = bot_box_poses()
    # The bot's intents are model coordinates; the earlier count (docs/kuka-sim.md) read its box as thorax angles.
    for name, poses in (("thesis", thesis_test_poses()), ("bot_box", box),
                        ("bot_box_as_thorax", np.array([thorax_angles_to_model_q(p) for p in box]))):
        rep = reachability(r_bp, p_bp, PatientParams().upper_arm_m, poses, tool=tool, gravity_base=g_b)
        out[name] = {"reachable": int(rep.reachable.sum()), "poses": len(poses),
                     "fraction": round(rep.fraction, 4), "why": dict(Counter(r for r in rep.reason if r))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--maxiter", type=int, default=10)
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--mount", action="store_true", help="search the brace mount on the flange too")
    ap.add_argument("--refine", type=str, default="", help="comma-separated x to refine on the 125 poses instead")
    ap.add_argument("--verify", type=str, default="", help="comma-separated x to check with the full criterion")
    ap.add_argument("--polish", type=str, default="", help="comma-separated x to compass-search on the 125 poses")
    ap.add_argument("--sweeps", type=int, default=4)
    ap.add_argument("--narrow", action="append", default=[], metavar="K=LO:HI",
                    help="search coordinate K (0-based) only within LO…HI (repeatable)")
    args = ap.parse_args()
    if args.polish:
        print(json.dumps(polish(np.array([float(v) for v in args.polish.split(",")]), args.sweeps)))
    elif args.verify:
        print(json.dumps(verify(np.array([float(v) for v in args.verify.split(",")]))))
    elif args.refine:
        print(json.dumps(refine(np.array([float(v) for v in args.refine.split(",")]), args.seed, args.maxiter,
                                args.popsize)))
    else:
        narrow = {int(k): (float(v.split(":")[0]), float(v.split(":")[1]))
                  for k, v in (item.split("=") for item in args.narrow)}
        print(json.dumps(search(args.seed, args.maxiter, args.popsize, mount=args.mount, narrow=narrow)))


if __name__ == "__main__":
    main()
