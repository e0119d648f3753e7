"""Compare CuffGuard's RMR solver with the lab's peer solver at random static poses (edge tool).

Settings of issue 12 on both sides: zero speed and acceleration, no external force, glenohumeral
stability on, activation dynamics off, activation weights 1, reserve weight 10 per (N·m)² on the
three coordinate actuators. Poses are uniform over the thesis range of motion
(:data:`~cuffguard.modeltools.osim_sampler.THESIS_RANGE_DEG`). Metrics over all poses × muscles:
mean absolute activation difference, Pearson r, the worst absolute difference of any
rotator-cuff bundle, and the ratio of the peer's median solve time to ours.
"""

from __future__ import annotations

import json
import os
import pathlib
import time
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from cuffguard.modeltools.osim_geometry import OsimGeometry
    from cuffguard.muscles.rmr import RMRSolver

#: Rotator-cuff bundles of the reference model (Seth et al. 2019 naming).
CUFF_BUNDLES: tuple[str, ...] = ("Infraspinatus_I", "Infraspinatus_S", "TeresMinor", "Subscapularis_S",
                                 "Subscapularis_M", "Subscapularis_I", "Supraspinatus_P", "Supraspinatus_A")
PEER_RESERVE_WEIGHT = 10.0
#: Issue 12's targets for the comparison (metric, bound, whether the bound is an upper one).
TARGETS: dict[str, tuple[float, bool]] = {"mae": (0.02, True), "pearson_r": (0.9, False), "cuff_worst": (0.1, True),
                                          "speed_ratio": (30.0, False)}


def targets_met(report: dict) -> dict[str, bool]:
    """Which of :data:`TARGETS` a :func:`compare_with_peer` report meets."""
    return {k: bool(report[k] <= bound if upper else report[k] >= bound) for k, (bound, upper) in TARGETS.items()}


def random_poses(count: int, seed: int) -> np.ndarray:
    """``count`` poses [rad] uniform over the thesis range of motion."""
    from cuffguard.modeltools.osim_sampler import THESIS_RANGE_DEG

    if count < 1:
        raise ValueError("need at least one pose")
    lo, hi = np.radians(np.array(THESIS_RANGE_DEG, dtype=float).T)
    return lo + (hi - lo) * np.random.default_rng(seed).random((count, 3))


#: Our geometry sources: the interpolated 5° table (the real-time path), OpenSim at the exact pose,
#: or OpenSim only for the muscles whose table cell is rough ("hybrid", :class:`OsimGeometry` ``where="rough"``).
GEOMETRIES: tuple[str, ...] = ("table", "opensim", "hybrid")


def _solver(geometry: str, options: dict) -> tuple[RMRSolver, OsimGeometry | None]:
    """Our solver for a :data:`GEOMETRIES` mode, and its OpenSim geometry (None for the table)."""
    from cuffguard.biomech.shoulder_dynamics import ShoulderArm
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.modeltools.table_io import load_table
    from cuffguard.muscles.geometry import MuscleGeometry
    from cuffguard.muscles.rmr import RMROptions, RMRSolver

    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    opts = RMROptions(**{"reserve_weight": PEER_RESERVE_WEIGHT, **options})
    table = load_table()
    if geometry == "table":
        return RMRSolver(MuscleGeometry(table), ShoulderArm(table), opts), None
    from cuffguard.modeltools.osim_geometry import OsimGeometry

    model = reference_model_path()
    if model is None:
        raise RuntimeError("geometry 'opensim' needs the reference model (../shared/reference)")
    geo = OsimGeometry(table, model, "everywhere" if geometry == "opensim" else "rough")
    return RMRSolver(geo, ShoulderArm(table), opts), geo


#: In the hybrid mode a pose is solved again with OpenSim's geometry for every muscle when the first
#: answer leans on the reserves by more than this [N·m]: muscles saturate there, the optimum is flat,
#: and the table's ≤ 0.06 mm of interpolation error moved cuff activations by up to 0.135 (seed 42).
RESOLVE_RESERVE_NM = 1.0


def solve_ours(poses: ArrayLike, geometry: str = "table", stats: dict | None = None,
               **options) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Our activations (N, n) at static poses, seconds per solve (N,), muscle names.

    ``geometry``: "table" (the interpolated table, as in sessions), "opensim" (OpenSim's path at
    the exact pose, :class:`~cuffguard.modeltools.osim_geometry.OsimGeometry`; the solve time then
    includes OpenSim's ≈ 3 ms geometry evaluation) or "hybrid" (OpenSim only for the muscles whose
    table cell is rough, the table for the rest; a pose whose reserves exceed
    :data:`RESOLVE_RESERVE_NM` is solved again with OpenSim for every muscle, and its time counts
    both solves). ``stats``, when given, receives at how many poses OpenSim was asked
    (``geometry_exact_calls``), its muscle evaluations per pose and muscle
    (``geometry_exact_fraction``), the hybrid re-solves (``exact_resolves``) and how often its
    wrapping failed so that the table answered instead (``geometry_fallbacks``).
    """
    solver, geo = _solver(geometry, options)
    if geo is not None:  # count the poses below, not the solver's own set-up evaluation
        geo.exact_calls = geo.exact_muscles = geo.fallbacks = 0
    acts, secs, resolves = [], [], 0
    for q in np.asarray(poses, dtype=float):
        t0 = time.perf_counter()
        r = solver.solve(q)
        if geo is not None and geometry == "hybrid" and not (
                r.ok and float(np.max(np.abs(r.reserves_nm))) <= RESOLVE_RESERVE_NM):
            # Same pose: OpenSim adds only the muscles the first solve took from the table.
            geo.set_where("everywhere")
            try:
                r = solver.solve(q)
            finally:
                geo.set_where("rough")
            resolves += 1
        secs.append(time.perf_counter() - t0)
        acts.append(r.activations)
    if stats is not None and geo is not None:
        stats["geometry_exact_calls"] = geo.exact_calls
        stats["geometry_fallbacks"] = geo.fallbacks
        stats["geometry_exact_fraction"] = round(geo.exact_muscles / (len(acts) * len(solver.names)), 4)
        stats["exact_resolves"] = resolves
    return np.array(acts), np.array(secs), list(solver.names)


def metrics(ours: np.ndarray, peer: np.ndarray, names: list[str]) -> dict:
    """MAE, Pearson r and worst cuff-bundle error (plus per-bundle worst) of two (N, n) arrays."""
    ok = np.all(np.isfinite(ours), axis=1) & np.all(np.isfinite(peer), axis=1)
    a, b = ours[ok], peer[ok]
    err = np.abs(a - b)
    cuff = {c: float(err[:, names.index(c)].max()) if len(a) else float("nan") for c in CUFF_BUNDLES if c in names}
    return {
        "poses_compared": int(ok.sum()),
        "poses_failed_ours": int(np.sum(~np.all(np.isfinite(ours), axis=1))),
        "mae": float(err.mean()),
        "pearson_r": float(np.corrcoef(a.ravel(), b.ravel())[0, 1]),
        "cuff_worst": max(cuff.values()) if cuff else float("nan"),
        "cuff_worst_by_bundle": cuff,
        "per_muscle_mae": {n: float(err[:, i].mean()) for i, n in enumerate(names)},
        "pose_mae_p95": float(np.percentile(err.mean(axis=1), 95)),
    }


def peer_results(poses: np.ndarray, cache: pathlib.Path | None = None, independent: bool = True) -> dict:
    """The peer's results at ``poses`` (each from its own first guess when ``independent``, see
    :func:`~cuffguard.modeltools.peer.run_peer`), from ``cache`` (a JSON file) when it holds
    exactly these poses solved the same way."""
    from cuffguard.modeltools.peer import run_peer

    if cache is not None and cache.is_file():
        data = json.loads(cache.read_text())
        # Files from before the flag existed were warm-started runs.
        if np.array_equal(np.asarray(data["poses"]), poses) and bool(data.get("independent", False)) == independent:
            out = {k: np.asarray(v) for k, v in data.items() if k not in ("muscles", "poses", "independent")}
            out["success"] = out["success"].astype(bool)
            return {**out, "muscles": data["muscles"]}
    peer = run_peer(poses, reserve_weight=PEER_RESERVE_WEIGHT, independent=independent)
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        plain = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in peer.items()}
        cache.write_text(json.dumps({**plain, "poses": poses.tolist(), "independent": independent}))
    return peer


#: How the peer starts each static pose: "fresh" (from its own first guess, as its first frame),
#: "warm" (from the previous pose's answer, its time-series behaviour) or "best" (both, keeping per
#: pose the answer with the lower objective). From either start its SLSQP sometimes stops, reporting
#: success, at a point 1.2–7× costlier than the other start finds (docs/validation.md).
PEER_STARTS: tuple[str, ...] = ("best", "fresh", "warm")


def peer_objective(peer: dict) -> np.ndarray:
    """The peer's objective Σ a² + w Σ r² per pose (w = :data:`PEER_RESERVE_WEIGHT`; inf where it failed)."""
    cost = np.sum(peer["activations"] ** 2, axis=1) + PEER_RESERVE_WEIGHT * np.sum(peer["reserves_nm"] ** 2, axis=1)
    return np.where(peer["success"], cost, np.inf)


def peer_answers(poses: np.ndarray, seed: int, cache_dir: str | os.PathLike | None, start: str) -> dict:
    """The peer's results at ``poses`` for a :data:`PEER_STARTS` mode, cached per start in ``cache_dir``
    (``peer-<seed>-<count>[-warm].json``). "best" adds ``starts_differ``: the poses where the two
    starts' objectives differ by more than 1 %."""
    if start not in PEER_STARTS:
        raise ValueError(f"peer start must be one of {PEER_STARTS}, got {start!r}")
    runs = {}
    for kind in (("fresh", "warm") if start == "best" else (start,)):
        name = f"peer-{seed}-{len(poses)}{'-warm' if kind == 'warm' else ''}.json"
        cache = pathlib.Path(cache_dir) / name if cache_dir is not None else None
        runs[kind] = peer_results(poses, cache, independent=kind == "fresh")
    if start != "best":
        return runs[start]
    fresh, warm = runs["fresh"], runs["warm"]
    cost_f, cost_w = peer_objective(fresh), peer_objective(warm)
    take_warm = cost_w < cost_f
    best = {k: np.where(take_warm.reshape(-1, *([1] * (np.ndim(fresh[k]) - 1))), warm[k], fresh[k])
            for k in ("activations", "reserves_nm", "success", "gh_angle_deg")}
    both = np.isfinite(cost_f) & np.isfinite(cost_w)
    differ = both & (np.abs(cost_f - cost_w) > 0.01 * np.minimum(cost_f, cost_w))
    # Timing: the fresh run's (one solve of a static pose from scratch).
    return {**best, "seconds": fresh["seconds"], "muscles": fresh["muscles"], "starts_differ": int(differ.sum())}


def compare_with_peer(count: int = 40, seed: int = 2026, cache_dir: str | os.PathLike | None = None,
                      geometry: str = "table", peer_start: str = "best", **options) -> dict:
    """Run both solvers at ``count`` random poses; the report of :func:`metrics` plus timing.

    ``peer_start``: see :data:`PEER_STARTS`. With ``cache_dir`` the peer's results are kept there
    and reused, so other settings of ours can be compared without re-running the peer (≈ 0.15 s
    per pose and start).
    """
    poses = random_poses(count, seed)
    peer = peer_answers(poses, seed, cache_dir, peer_start)
    stats: dict = {}
    ours, secs, names = solve_ours(poses, geometry, stats, **options)
    if list(peer["muscles"]) != names:
        raise RuntimeError("the peer's muscles differ from the table's")
    peer_acts = np.where(peer["success"][:, None], peer["activations"], np.nan)
    report = metrics(ours, peer_acts, names)
    report.update({
        **stats, "poses": count, "seed": seed, "geometry": geometry, "peer_start": peer_start,
        "peer_starts_differ": peer.get("starts_differ"), "peer_failed": int(np.sum(~peer["success"])),
        "peer_solve_ms_median": float(np.median(peer["seconds"]) * 1e3),
        "ours_solve_us_median": float(np.median(secs) * 1e6),
        "speed_ratio": float(np.median(peer["seconds"]) / np.median(secs)),
        "worst_poses_deg": [np.degrees(poses[i]).round(1).tolist()
                            for i in np.argsort(-np.nan_to_num(np.abs(ours - peer_acts).mean(axis=1)))[:5]],
    })
    report["targets_met"] = targets_met(report)
    return report


__all__ = ["CUFF_BUNDLES", "GEOMETRIES", "PEER_STARTS", "RESOLVE_RESERVE_NM", "TARGETS", "compare_with_peer",
           "metrics", "peer_answers", "peer_objective", "random_poses", "solve_ours", "targets_met"]
