"""``cuffguard muscles build-table|moment-arms|solve``: the muscle level from the command line.

Degrees (and deg/s, deg/s²) at this edge only; everything inside is SI.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

ORDER = 40


#: ``compare-peer --mode``: our geometry and cone for each. Peer-matching is the formulation that
#: matches the peer (issue 12 item 1); real-time is the session solver (docs/validation.md says why
#: it differs: a 1 kHz budget rules out OpenSim and the circular cone per frame).
COMPARE_MODES: dict[str, dict[str, str | None]] = {
    "peer-matching": {"geometry": "hybrid", "cone": "circular"},
    "real-time": {"geometry": "table", "cone": None},
}


def _floats(text: str, count: int, what: str) -> list[float]:
    from cuffguard.cli import UsageError

    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise UsageError(f"{what} needs {count} comma-separated numbers, got {text!r}")
    return values


def add_parser(sub: argparse._SubParsersAction) -> None:
    from cuffguard.modeltools.peer_compare import GEOMETRIES, PEER_STARTS

    parser = sub.add_parser("muscles", help="muscle geometry tables, moment arms and RMR muscle forces",
                            description="Shoulder muscle geometry and the RMR muscle-force solver.")
    cmds = parser.add_subparsers(dest="muscles_command", metavar="ACTION", required=True)

    b = cmds.add_parser("build-table", help="sample an OpenSim model into a geometry table (needs opensim)")
    b.add_argument("--osim", required=True, help="OpenSim model file (.osim)")
    b.add_argument("--out", required=True, help="output table (.npz; a .json sidecar is written next to it)")
    b.add_argument("--step", type=float, default=5.0, help="grid step in degrees (default 5)")
    b.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    b.set_defaults(func=_build)

    g = cmds.add_parser("build-grid", help="build (or find) the balancer's static force grid in the cache, so the "
                        "first session does not wait for it")
    g.add_argument("--resolution-deg", type=float, default=None,
                   help="grid step [deg] (default: $CUFFGUARD_GRID_RESOLUTION_DEG or 5, as the server)")
    g.add_argument("--robot-reach", action="store_true",
                   help="also store the simulated KUKA's default set-up's reach map over that grid (≈ 15 s at 5°), "
                        "so its first robot session's board is limited to the reach from the start")
    g.set_defaults(func=_build_grid)

    c = cmds.add_parser("compare-peer", help="our RMR solver against the lab's peer solver at random static poses "
                        "(needs opensim and ../shared/reference)")
    c.add_argument("--poses", type=int, default=40, help="random poses over the thesis range (default 40)")
    c.add_argument("--seed", type=int, default=2026, help="pose seed (default 2026)")
    c.add_argument("--mode", choices=tuple(COMPARE_MODES), default="peer-matching",
                   help="'peer-matching' (default): the exact circular cone (tangent cutting planes on DAQP) and "
                   "OpenSim's geometry for the muscles whose table cell is rough (--cone circular --geometry "
                   "hybrid); 'real-time': the session solver as it runs at 1 kHz (the 5° table, the solver's "
                   "cone). --cone and --geometry override either")
    c.add_argument("--cone", choices=("mid", "inscribed", "circular"), default=None,
                   help="stability cone of our solver (default: the mode's)")
    c.add_argument("--cone-faces", type=int, default=None, help="faces of the polyhedral cone (default: solver's)")
    c.add_argument("--geometry", choices=GEOMETRIES, default=None,
                   help="our muscle geometry (default: the mode's): 'table', the interpolated 5° table, as in "
                   "sessions; 'opensim', OpenSim's path at the exact pose for every muscle, as the peer sees it "
                   "(≈ 3 ms per pose); 'hybrid', OpenSim only for the muscles whose table cell is rough "
                   "(wrapping seams, strong curvature; ≈ 20 %%), the table for the rest")
    c.add_argument("--peer-start", choices=PEER_STARTS, default="best",
                   help="how the peer starts each pose: 'fresh' from its own first guess, 'warm' from the previous "
                   "pose's answer (a time series), 'best' (default) both, keeping per pose its lower-objective "
                   "answer (its SLSQP sometimes stops early from either start)")
    c.add_argument("--json", action="store_true", help="print the full report as JSON")
    c.add_argument("--no-cache", action="store_true", help="always re-run the peer (default: reuse its results "
                   "for the same poses from the cache directory, $CUFFGUARD_CACHE_DIR or var/cache)")
    c.set_defaults(func=_compare_peer)

    for name, helptext, func in (("moment-arms", "lengths and moment arms at a pose", _moment_arms),
                                 ("solve", "RMR muscle activations and forces at a pose", _solve)):
        p = cmds.add_parser(name, help=helptext, description=helptext)
        p.add_argument("--pe", type=float, required=True, help="plane_elv [deg]")
        p.add_argument("--se", type=float, required=True, help="shoulder_elv [deg]")
        p.add_argument("--ar", type=float, required=True, help="axial_rot [deg]")
        p.add_argument("--table", default=None, help="geometry table (default: the committed one)")
        p.add_argument("--json", action="store_true", help="print JSON")
        p.set_defaults(func=func)
        if name == "solve":
            p.add_argument("--vel", default="0,0,0", help="coordinate speeds [deg/s] pe,se,ar")
            p.add_argument("--acc", default="0,0,0", help="coordinate accelerations [deg/s²] pe,se,ar")
            p.add_argument("--wrench", default=None, help="force on the arm at the elbow brace: fx,fy,fz,tx,ty,tz "
                           "[N, N·m] in the model's ground frame (y up)")
            p.add_argument("--brace-mass", type=float, default=0.0, help="brace mass at the elbow [kg]")
            p.add_argument("--no-stability", action="store_true", help="switch the glenohumeral stability cone off")
            p.add_argument("--cone-faces", type=int, default=8, help="faces of the polyhedral cone (default 8)")


def _pose(args: argparse.Namespace) -> list[float]:
    return [math.radians(args.pe), math.radians(args.se), math.radians(args.ar)]


def _build_grid(args: argparse.Namespace) -> int:
    import os

    import numpy as np

    from cuffguard.control.fatigue_grid import GridAxes
    from cuffguard.session.grid_cache import cache_dir, load_or_build_grid

    step = (args.resolution_deg if args.resolution_deg is not None
            else float(os.environ.get("CUFFGUARD_GRID_RESOLUTION_DEG", "5")))
    if not 0.5 <= step <= 45.0:
        raise ValueError(f"--resolution-deg must lie in [0.5, 45], got {step}")
    axes = GridAxes.thesis(np.deg2rad(step))
    _, key = load_or_build_grid(axes, progress=sys.stderr.isatty())
    print(f"static force grid {key[:16]} ({step:g}°) ready in {cache_dir()}")
    if args.robot_reach:
        from cuffguard.robotsim.config import SimConfig
        from cuffguard.session.reach_cache import load_or_build_reach

        reach, rkey = load_or_build_reach(SimConfig().geometry, axes)
        print(f"robot reach map {rkey[:16]} ({step:g}°, kuka-sim's default set-up: {reach.fraction:.1%} "
              f"reachable) ready in {cache_dir()}")
    return 0


def _build(args: argparse.Namespace) -> int:
    from cuffguard.cli import UsageError
    from cuffguard.modeltools.osim_sampler import build_table
    from cuffguard.modeltools.table_io import write_table

    try:
        table = build_table(args.osim, step_deg=args.step, progress=not args.no_progress)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    digest = write_table(table, args.out)
    out = pathlib.Path(args.out).with_suffix(".npz")
    print(f"wrote {out} and {out.with_suffix('.json')}: {len(table.names)} muscles, grid {table.grid_shape}, "
          f"sha256 {digest[:16]}")
    return 0


def _moment_arms(args: argparse.Namespace) -> int:
    from cuffguard.modeltools.table_io import load_table
    from cuffguard.muscles.geometry import MuscleGeometry
    from cuffguard.muscles.table import COORDINATES

    geo = MuscleGeometry(load_table(args.table))
    s = geo.evaluate(_pose(args))
    muscles = {name: {"length_m": float(s.lengths_m[i]),
                      "moment_arm_m": {c: float(s.moment_arms_m[i, j]) for j, c in enumerate(COORDINATES)}}
               for i, name in enumerate(geo.names)}
    out = {"pose_deg": {"plane_elv": args.pe, "shoulder_elv": args.se, "axial_rot": args.ar},
           "clamped": s.clamped, "muscles": muscles}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{'muscle':28s} {'length mm':>9s} " + " ".join(f"{c + ' mm':>15s}" for c in COORDINATES))
        for i, name in enumerate(geo.names):
            arms = " ".join(f"{1e3 * float(s.moment_arms_m[i, j]):15.2f}" for j in range(len(COORDINATES)))
            print(f"{name:28s} {1e3 * float(s.lengths_m[i]):9.2f} {arms}")
        if s.clamped:
            print("pose outside the table: clamped to its range")
    return 0


def _compare_peer(args: argparse.Namespace) -> int:
    from cuffguard.cli import UsageError
    from cuffguard.modeltools.peer import missing_reason
    from cuffguard.modeltools.peer_compare import RESOLVE_RESERVE_NM, compare_with_peer

    reason = missing_reason()
    if reason:
        raise UsageError(reason)
    if args.poses < 2:
        raise UsageError("--poses must be at least 2")
    mode = COMPARE_MODES[args.mode]
    opts = {} if args.cone_faces is None else {"cone_faces": args.cone_faces}
    cone = args.cone or mode["cone"]
    if cone is not None:
        opts["cone"] = cone
    from cuffguard.session.grid_cache import cache_dir

    rep = compare_with_peer(args.poses, args.seed, None if args.no_cache else cache_dir(),
                            args.geometry or str(mode["geometry"]), args.peer_start, **opts)
    rep["mode"] = args.mode if args.cone is None and args.geometry is None else "custom"
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"mode {rep['mode']}: geometry {rep['geometry']}, cone {cone or 'the solver default'}")
    if rep["peer_start"] == "best":
        print(f"peer: the better of its two starts per pose (they differ by > 1 % in objective at "
              f"{rep['peer_starts_differ']} poses)")
    print(f"{rep['poses_compared']} of {rep['poses']} poses (seed {rep['seed']}; peer failed {rep['peer_failed']}, "
          f"ours failed {rep['poses_failed_ours']})")
    print(f"activation MAE {rep['mae']:.4f}  Pearson r {rep['pearson_r']:.3f}  worst cuff bundle "
          f"{rep['cuff_worst']:.3f}  speed ratio {rep['speed_ratio']:.0f}x "
          f"(peer {rep['peer_solve_ms_median']:.1f} ms, ours {rep['ours_solve_us_median']:.0f} µs per solve)")
    for bundle, err in rep["cuff_worst_by_bundle"].items():
        print(f"  {bundle:18s} worst {err:.3f}")
    if "geometry_exact_calls" in rep:
        print(f"geometry {rep['geometry']}: OpenSim asked at {rep['geometry_exact_calls']} poses for "
              f"{100 * rep['geometry_exact_fraction']:.0f} % of the muscle evaluations, its wrapping failed "
              f"{rep['geometry_fallbacks']} times (the table answered there)"
              + (f"; {rep['exact_resolves']} poses re-solved with OpenSim for every muscle (reserves > "
                 f"{RESOLVE_RESERVE_NM:g} N·m)" if rep["geometry"] == "hybrid" else ""))
    print("worst poses [deg]:", rep["worst_poses_deg"])
    from cuffguard.modeltools.peer_compare import TARGETS

    print("issue 12 targets: " + ", ".join(
        f"{k} {'≤' if upper else '≥'} {bound:g} {'met' if rep['targets_met'][k] else 'NOT met'}"
        for k, (bound, upper) in TARGETS.items()))
    return 0


def _solve(args: argparse.Namespace) -> int:
    from cuffguard.cli import UsageError
    from cuffguard.modeltools.defaults import load_default_solver
    from cuffguard.muscles.rmr import RMROptions

    if args.cone_faces < 3:
        raise UsageError("--cone-faces must be at least 3")
    vel = [math.radians(v) for v in _floats(args.vel, 3, "--vel")]
    acc = [math.radians(v) for v in _floats(args.acc, 3, "--acc")]
    wrench = _floats(args.wrench, 6, "--wrench") if args.wrench else None
    opts = RMROptions(stability=not args.no_stability, cone_faces=args.cone_faces)
    solver = load_default_solver(opts, args.table, brace_mass_kg=args.brace_mass)
    r = solver.solve(_pose(args), vel, acc, wrench)
    angle = solver.cone.angle_to_axis(r.reaction_force_n) if r.ok else float("nan")

    def num(x: float) -> float | None:
        return None if not math.isfinite(x) else float(x)

    out = {
        "status": r.status, "ok": r.ok, "clamped": r.clamped, "stability": opts.stability,
        "torques_nm": dict(zip(("plane_elv", "shoulder_elv", "axial_rot"), map(num, r.torques_nm), strict=True)),
        "activations": {n: num(a) for n, a in zip(solver.names, r.activations, strict=True)},
        "forces_n": {n: num(f) for n, f in zip(solver.names, r.forces_n, strict=True)},
        "active_forces_n": {n: num(f) for n, f in zip(solver.names, r.active_forces_n, strict=True)},
        "reserves_nm": dict(zip(("plane_elv", "shoulder_elv", "axial_rot"), map(num, r.reserves_nm), strict=True)),
        "reaction_force_n": [num(x) for x in r.reaction_force_n],
        "reaction_angle_deg": num(math.degrees(angle)),
        "cone_half_angle_deg": math.degrees(solver.cone.half_angle_rad),
        "cone_margin_deg": num(math.degrees(r.cone_margin_rad)),
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key, value in out.items():
            print(f"{key}: {value}")
    return 0 if r.ok else 1
