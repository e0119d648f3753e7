"""``cuffguard simulate``: simulated patient campaigns (thesis §III, Table I), in parallel across cores.

Each run is :func:`cuffguard.game.campaign.run_campaign` with the true forces from the RMR solver along
the simulated player's path (velocities from the path, activation dynamics between samples) while the
balancer uses the cached static grid. ``--static-truth`` replaces the solver by the interpolated
static grid (faster, but the controller then nearly knows the truth: say so when quoting it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

ORDER = 40
DEFAULT_CASES = "0.20:0.20,0.45:0.20,0.20:0.45,0.80:0.15,0.15:0.80"

_WORKER: dict = {}


def parse_cases(text: str) -> list[tuple[float, float]]:
    """``"0.20:0.20,0.45:0.20"`` → [(0.2, 0.2), (0.45, 0.2)] (infraspinatus:supraspinatus targets)."""
    from cuffguard.cli import UsageError

    cases = []
    for item in text.split(","):
        try:
            i, s = (float(x) for x in item.split(":"))
        except ValueError:
            raise UsageError(f"case {item!r} is not INFRA:SUPRA, e.g. 0.20:0.45") from None
        if not (0 < i < 1 and 0 < s < 1):
            raise UsageError(f"case {item!r}: targets must lie in (0, 1)")
        cases.append((i, s))
    return cases


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulated patient campaigns: overshoot per case (thesis Table I)",
                       description="Play simulated games per fatigue case and report the thesis overshoot.")
    p.add_argument("--cases", default=DEFAULT_CASES, help="comma-separated INFRA:SUPRA targets")
    p.add_argument("--runs", type=int, default=20, help="games per case and version")
    p.add_argument("--version", choices=("controller", "baseline", "both"), default="controller")
    p.add_argument("--balancer", choices=("thesis", "thesis-scaled", "predictive"), default="predictive",
                   help="thesis: Eq. 2-3 on fatigue-rate grids; thesis-scaled: the thesis's literal grid "
                   "(scaled forces F/C, unscaled by current fatigue); both play the thesis's game (a bonus on any "
                   "allowed cell, an enemy that always chases); predictive: ours, with our game rules (default)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--resolution-deg", type=float, default=5.0, help="balancer grid step")
    p.add_argument("--max-duration-s", type=float, default=1800.0, help="timeout per game (simulated s)")
    p.add_argument("--static-truth", action="store_true", help="true forces from the static grid, not the solver")
    p.add_argument("--safety-stop", action="store_true",
                   help="end games at target + margin as live sessions do (default off: the thesis's comparison "
                   "lets every game run to completion, so baseline SDs are not truncated)")
    p.add_argument("--fatigue-force", choices=("active", "total"), default="active",
                   help="force fed to Eq. 1, in the truth and the balancer's grid: active fibre force (default) "
                   "or total (active + passive), the solver's muscle force as the thesis used it")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _init_worker(resolution_deg: float, static_truth: bool, force: str = "active") -> None:
    import numpy as np

    from cuffguard.control.fatigue_grid import GridAxes
    from cuffguard.fatigue.muscle_groups import thesis_params
    from cuffguard.session.grid_cache import load_or_build_grid

    grid, _ = load_or_build_grid(GridAxes.thesis(np.deg2rad(resolution_deg)), progress=False, force=force)
    _WORKER.update(grid=grid, params=thesis_params(names=grid.names), static_truth=static_truth, force=force)
    if not static_truth:
        from cuffguard.modeltools.defaults import load_default_solver
        from cuffguard.modeltools.table_io import load_table

        table = load_table()
        names = load_default_solver().names
        _WORKER.update(table=table, cols=[names.index(b) for b in grid.names])


def _true_forces():
    import numpy as np

    from cuffguard.control.fatigue_grid import forces_at

    grid, params = _WORKER["grid"], _WORKER["params"]
    if _WORKER["static_truth"]:
        return lambda q, qd: forces_at(grid, q), None
    from cuffguard.biomech.shoulder_dynamics import ShoulderArm
    from cuffguard.muscles.geometry import MuscleGeometry
    from cuffguard.muscles.rmr import RMRSolver

    # A fresh solver per game: its warm start carries the previous frame's working set, and a game must
    # depend on its seed only.
    table, cols, total = _WORKER["table"], _WORKER["cols"], _WORKER["force"] == "total"
    solver = RMRSolver(MuscleGeometry(table), ShoulderArm(table))
    stats = {"solves": 0, "failed": 0}

    def forces(q, qd):
        stats["solves"] += 1
        r = solver.solve(q, qd=qd, dt_s=params.sample_time_s)
        if not r.ok or not np.all(np.isfinite(r.active_forces_n)):
            stats["failed"] += 1  # a failed frame falls back to the static grid at that pose
            return forces_at(grid, q)
        # Active force drives fatigue, as in live sessions, unless --fatigue-force total.
        return (r.forces_n if total else r.active_forces_n)[cols]

    return forces, stats


def _one(task: tuple) -> dict:
    from cuffguard.game.bonus import BonusConfig
    from cuffguard.game.campaign import CampaignConfig, run_campaign
    from cuffguard.game.enemy import EnemyConfig
    from cuffguard.game.rules import GameConfig

    case, version, balancer, seed, max_duration, safety_stop = task
    forces, stats = _true_forces()
    # The thesis's balancers play with the thesis's bonus and enemy (a bonus anywhere allowed, an enemy
    # that always chases), so they stay literal.
    thesis = balancer.startswith("thesis")
    game = GameConfig(version=version, max_duration_s=max_duration,
                      bonus=BonusConfig(spawn_within="anywhere") if thesis else BonusConfig(),
                      enemy=EnemyConfig(calm_below_cells=0) if thesis else EnemyConfig(),
                      safety_margin=math.inf if not safety_stop else GameConfig().safety_margin)
    from cuffguard.control.balancer import BalancerConfig

    literal = balancer == "thesis-scaled"
    cfg = CampaignConfig(version=version, balancer="thesis" if literal else balancer, game=game,
                         thesis_config=BalancerConfig(grid="scaled_forces") if literal else BalancerConfig())
    r = run_campaign(seed, {"infraspinatus": case[0], "supraspinatus": case[1]}, _WORKER["grid"],
                     _WORKER["params"], forces, cfg)
    return {"case": case, "version": version, "overshoot": r.overshoot, "duration_s": r.duration_s,
            "reason": r.reason, "failed_solves": 0 if stats is None else stats["failed"]}


def _seed(base: int, case_index: int, run: int) -> int:
    import numpy as np

    return int(np.random.SeedSequence([base, case_index, run]).generate_state(1)[0])


def summarise(rows: list[dict], cases: list[tuple[float, float]], versions: list[str], balancer: str) -> dict:
    """Per case and version: mean/SD of overshoot, median duration; Welch's t-test when both versions."""
    import numpy as np
    from scipy import stats

    out: dict = {"balancer": balancer, "cases": []}
    for case in cases:
        for version in versions:
            sel = [r for r in rows if tuple(r["case"]) == case and r["version"] == version]
            o = np.array([r["overshoot"] for r in sel])
            reasons = {k: sum(r["reason"] == k for r in sel) for k in sorted({r["reason"] for r in sel})}
            # The thesis's overshoot assumes the game completed; a timeout's value measures undershoot.
            done = np.array([r["overshoot"] for r in sel if r["reason"] == "completed"])
            out["cases"].append({
                "infraspinatus": case[0], "supraspinatus": case[1], "version": version, "runs": len(sel),
                "overshoot_mean": float(o.mean()), "overshoot_sd": float(o.std(ddof=1)) if o.size > 1 else 0.0,
                "duration_s_median": float(np.median([r["duration_s"] for r in sel])),
                "end_reasons": reasons, "failed_solves": int(sum(r["failed_solves"] for r in sel)),
                "completed_overshoot_mean": float(done.mean()) if done.size else None,
                "completed_overshoot_sd": float(done.std(ddof=1)) if done.size > 1 else None})
    if set(versions) == {"controller", "baseline"}:
        out["welch"] = []
        for case in cases:
            get = {v: np.array([r["overshoot"] for r in rows if tuple(r["case"]) == case and r["version"] == v])
                   for v in versions}
            c, b = get["controller"], get["baseline"]
            sd_c, sd_b = c.std(ddof=1), b.std(ddof=1)
            t, p = stats.ttest_ind(c, b, equal_var=False)
            pooled = math.sqrt((sd_c**2 + sd_b**2) / 2)
            out["welch"].append({
                "infraspinatus": case[0], "supraspinatus": case[1],
                "sdr": float(sd_b / sd_c) if sd_c > 0 else float("inf"),
                "effect_size": float((b.mean() - c.mean()) / pooled) if pooled > 0 else 0.0,
                "t": float(t), "p_value": float(p)})
    return out


def run(args: argparse.Namespace) -> int:
    from concurrent.futures import ProcessPoolExecutor

    import numpy as np
    from tqdm import tqdm

    from cuffguard.cli import UsageError
    from cuffguard.control.fatigue_grid import GridAxes
    from cuffguard.session.grid_cache import load_or_build_grid

    cases = parse_cases(args.cases)
    if args.runs < 1 or (args.version == "both" and args.runs < 2):
        raise UsageError("--runs must be ≥ 1 (≥ 2 with --version both)")
    if not 0.5 <= args.resolution_deg <= 30:
        raise UsageError("--resolution-deg must lie in [0.5, 30]")
    versions = ["controller", "baseline"] if args.version == "both" else [args.version]
    # Build (or load) the grid once here, with a progress bar, so workers only read the cache.
    load_or_build_grid(GridAxes.thesis(np.deg2rad(args.resolution_deg)), progress=True, force=args.fatigue_force)
    tasks = [(case, v, args.balancer, _seed(args.seed, ci, k), args.max_duration_s, args.safety_stop)
             for ci, case in enumerate(cases) for v in versions for k in range(args.runs)]
    workers = max(1, args.workers or os.cpu_count() or 1)
    rows: list[dict] = []
    bar = tqdm(total=len(tasks), desc="games", unit="game", file=sys.stderr)
    try:
        if workers == 1:
            _init_worker(args.resolution_deg, args.static_truth, args.fatigue_force)
            for t in tasks:
                rows.append(_one(t))
                bar.update()
        else:
            with ProcessPoolExecutor(workers, initializer=_init_worker,
                                     initargs=(args.resolution_deg, args.static_truth, args.fatigue_force)) as pool:
                for r in pool.map(_one, tasks, chunksize=1):
                    rows.append(r)
                    bar.update()
    finally:
        bar.close()
    result = summarise(rows, cases, versions, args.balancer)
    result["truth"] = "static grid (interpolated)" if args.static_truth else "RMR solver along the path"
    result["fatigue_force"] = args.fatigue_force
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for c in result["cases"]:
            print(f"{c['infraspinatus']:.2f}:{c['supraspinatus']:.2f} {c['version']:10s} n={c['runs']:3d} "
                  f"overshoot {c['overshoot_mean']:+.4f} ± {c['overshoot_sd']:.4f}  "
                  f"median {c['duration_s_median']:.0f} s  {c['end_reasons']}")
        for w in result.get("welch", []):
            print(f"{w['infraspinatus']:.2f}:{w['supraspinatus']:.2f} Welch SDR {w['sdr']:.2f} "
                  f"effect {w['effect_size']:+.3f} p {w['p_value']:.3g}")
    return 0
