"""``cuffguard bench muscles``: one full muscle-level step over a moving trajectory.

A step = geometry interpolation + the arm's inverse dynamics (with a brace wrench) + RMR with the
stability cone and activation-dynamics bounds + Peternel fatigue update of every muscle. ``--qp``
chooses the QP solver of the step (default: the real-time DAQP path; "osqp": the ADMM reference
path with pinocchio and the unfused inputs, for before/after comparisons). When
OpenSim and the reference model are available, OpenSim's own length + moment-arm evaluation is
timed in the same run for the ratio.

Repeats: this virtual machine's speed changes by ~1.7× from one second to the next, for CPU time as
well as wall time (docs/benchmarks.md, "Muscle level"), so one run measures the machine's state as
much as the code. The trajectory is timed ``--repeats`` times (solver reset, same warm-up each) and
the headline ``step_*`` figures are those of the repeat with the lowest median — timeit's convention
(higher figures come from other load, not from the code) — with every repeat's median and the
figures over all repeats' steps (``*_all``) reported beside them.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # imported lazily at run time: `cuffguard bench --help` must not load the model
    from cuffguard.fatigue.peternel import PeternelParams
    from cuffguard.muscles.rmr import RMRSolver

NAME = "muscles"
HELP = "muscle-level step (geometry + inverse dynamics + RMR + fatigue) per sample"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=3000, help="timed steps at 1 kHz per repeat (default 3000)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="timed runs of the trajectory; the one with the lowest median is the headline (default 5)")
    parser.add_argument("--opensim-poses", type=int, default=200, help="poses timed in OpenSim (0: skip)")
    parser.add_argument("--no-stability", action="store_true", help="switch the glenohumeral stability cone off")
    parser.add_argument("--qp", choices=("daqp", "osqp"), default="daqp",
                        help="QP solver of the step (default daqp, the real-time path; osqp: the reference path)")


def trajectory(steps: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth reaching-like motion over a rehabilitation workspace: q, qd, qdd [rad, rad/s, rad/s²].

    plane_elv −20…60°, shoulder_elv 15…115°, axial_rot −40…50°, incommensurate periods 3–5 s.
    """
    t = np.arange(steps) * dt
    centre = np.radians([20.0, 65.0, 5.0])
    amp = np.radians([40.0, 50.0, 45.0])
    omega = 2 * np.pi * np.array([0.21, 0.33, 0.27])
    q = centre + amp * np.sin(omega * t[:, None])
    qd = amp * omega * np.cos(omega * t[:, None])
    qdd = -amp * omega**2 * np.sin(omega * t[:, None])
    return q, qd, qdd


def _timed(solver: RMRSolver, params: PeternelParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
           wrench: np.ndarray, warm: int) -> dict:
    """One timed run of the trajectory from a reset solver: per-step wall and CPU time [µs] after
    ``warm`` steps, QP iterations, failed steps and the largest reserve [N·m]."""
    from cuffguard.fatigue.peternel import step

    solver.reset()
    dt = 1e-3
    v = np.zeros(solver.n)
    times, cpu, iters, failed, reserve_max = [], [], [], 0, 0.0
    for k in range(len(q)):
        c0, t0 = time.thread_time_ns(), time.perf_counter()
        r = solver.solve(q[k], qd[k], qdd[k], wrench[k], dt_s=dt)
        if r.ok:
            v = step(v, r.active_forces_n, dt, params)
        t1, c1 = time.perf_counter(), time.thread_time_ns()
        if k >= warm:
            times.append(t1 - t0)
            cpu.append((c1 - c0) * 1e-3)
            iters.append(r.iterations)
            failed += not r.ok
            if r.ok:
                reserve_max = max(reserve_max, float(np.max(np.abs(r.reserves_nm))))
    return {"us": np.array(times) * 1e6, "cpu": np.array(cpu), "iters": np.array(iters), "failed": failed,
            "reserve_max": reserve_max}


def run(args: argparse.Namespace) -> dict:
    from cuffguard.biomech.shoulder_dynamics import ShoulderArm
    from cuffguard.fatigue.peternel import PeternelParams
    from cuffguard.modeltools.table_io import load_table
    from cuffguard.muscles.geometry import MuscleGeometry
    from cuffguard.muscles.rmr import RMROptions, RMRSolver

    if args.steps < 10:
        raise ValueError("--steps must be at least 10")
    repeats = getattr(args, "repeats", 5)
    if repeats < 1:
        raise ValueError("--repeats must be at least 1")
    table = load_table()
    qp = getattr(args, "qp", "daqp")
    solver = RMRSolver(MuscleGeometry(table), ShoulderArm(table), RMROptions(stability=not args.no_stability), qp=qp)
    params = PeternelParams.from_max_force(solver.geometry.f_max_n)
    warm = 200
    q, qd, qdd = trajectory(args.steps + warm, 1e-3)
    t = np.arange(len(q)) * 1e-3
    wrench = np.stack([5 * np.sin(t), -10 + 3 * np.cos(0.5 * t), 2 * np.sin(0.7 * t), 0 * t, 0 * t, 0 * t], axis=1)
    runs = [_timed(solver, params, q, qd, qdd, wrench, warm) for _ in range(repeats)]
    best = min(runs, key=lambda r: float(np.median(r["us"])))
    us_all, cpu_all = np.concatenate([r["us"] for r in runs]), np.concatenate([r["cpu"] for r in runs])
    iters = np.concatenate([r["iters"] for r in runs])
    out = {
        # The repeat with the lowest median (module docstring): the code's cost when the machine is not slowed.
        "step_us_median": round(float(np.median(best["us"])), 1),
        "step_us_p99": round(float(np.percentile(best["us"], 99)), 1),
        # This thread's CPU time per step: what the step costs when it has a core (robust to other jobs).
        "step_cpu_us_median": round(float(np.median(best["cpu"])), 1),
        "step_cpu_us_p99": round(float(np.percentile(best["cpu"], 99)), 1),
        "step_us_median_repeats": [round(float(np.median(r["us"])), 1) for r in runs],
        "step_us_median_all": round(float(np.median(us_all)), 1),
        "step_us_p99_all": round(float(np.percentile(us_all, 99)), 1),
        "step_cpu_us_median_all": round(float(np.median(cpu_all)), 1),
        "steps": args.steps,
        "repeats": repeats,
        "qp_solver": qp,
        # DAQP: active-set changes; osqp: ADMM iterations (not comparable between the two).
        "qp_iterations_median": float(np.median(iters)),
        "qp_iterations_p99": float(np.percentile(iters, 99)),
        "load_avg_1min": round(os.getloadavg()[0], 2),
        # Over every repeat: a step that failed in any run is reported.
        "failed_steps": sum(r["failed"] for r in runs),
        "max_reserve_nm": round(max(r["reserve_max"] for r in runs), 4),
        "stability": solver.options.stability,
        "cone": solver.options.cone,
        "cone_faces": solver.options.cone_faces,
        "passive": solver.options.passive,
    }
    out.update(_opensim_times(q, args.opensim_poses, out["step_us_median"]))
    return out


def _opensim_times(q: np.ndarray, poses: int, step_us: float) -> dict:
    """OpenSim's geometry per pose two ways, median [µs] over ``poses`` poses of ``q``, and its ratio to
    the step; empty when ``poses`` is 0 or OpenSim or the reference model is missing."""
    from cuffguard.modeltools.defaults import reference_model_path

    model = reference_model_path()
    if poses <= 0 or model is None:
        return {}
    try:
        from cuffguard.modeltools.osim_path_forces import PathForces
        from cuffguard.modeltools.osim_sampler import OsimShoulder

        osim = OsimShoulder(model)
    except (ImportError, RuntimeError):
        return {}
    forces = PathForces(osim)
    out: dict = {}
    # With computeMomentArm (3 × n solves, the table's builder) and from the path's force
    # application (PathForces, the peer-matching mode's).
    for key, evaluate in (("opensim_geometry_us_median", osim.geometry),
                          ("opensim_path_forces_us_median", forces.geometry)):
        ot = []
        for k in range(poses):
            t0 = time.perf_counter()
            evaluate(q[k * 7 % len(q)])
            ot.append(time.perf_counter() - t0)
        out[key] = round(float(np.median(ot)) * 1e6, 1)
    out["opensim_over_step_ratio"] = round(out["opensim_geometry_us_median"] / step_us, 1)
    return out
