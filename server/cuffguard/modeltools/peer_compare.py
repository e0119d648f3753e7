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
#: or OpenSim only in the table's seam cells ("hybrid", :class:`OsimGeometry` ``where="seams"``).
GEOMETRIES: tuple[str, ...] = ("table", "opensim", "hybrid")


def _solver(geometry: str, options: dict) -> RMRSolver:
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
        return RMRSolver(MuscleGeometry(table), ShoulderArm(table), opts)
    from cuffguard.modeltools.osim_geometry import OsimGeometry

    model = reference_model_path()
    if model is None:
        raise RuntimeError("geometry 'opensim' needs the reference model (../shared/reference)")
    where = "everywhere" if geometry == "opensim" else "seams"
    # OsimGeometry has MuscleGeometry's interface (duck-typed), not its class.
    return RMRSolver(OsimGeometry(table, model, where), ShoulderArm(table), opts)  # type: ignore[arg-type]


def solve_ours(poses: ArrayLike, geometry: str = "table", stats: dict | None = None,
               **options) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Our activations (N, n) at static poses, seconds per solve (N,), muscle names.

    ``geometry``: "table" (the interpolated table, as in sessions), "opensim" (OpenSim's path at
    the exact pose, :class:`~cuffguard.modeltools.osim_geometry.OsimGeometry`; the solve time then
    includes OpenSim's ≈ 15 ms geometry evaluation) or "hybrid" (OpenSim only in the table's seam
    cells, the table elsewhere). ``stats``, when given, receives how often OpenSim was asked
    (``geometry_exact_calls``) and how often its wrapping failed so that the table answered instead
    (``geometry_fallbacks``).
    """
    solver = _solver(geometry, options)
    acts, secs = [], []
    for q in np.asarray(poses, dtype=float):
        t0 = time.perf_counter()
        r = solver.solve(q)
        secs.append(time.perf_counter() - t0)
        acts.append(r.activations)
    if stats is not None and geometry != "table":
        stats["geometry_exact_calls"] = solver.geometry.exact_calls  # type: ignore[attr-defined]
        stats["geometry_fallbacks"] = solver.geometry.fallbacks  # type: ignore[attr-defined]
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


def peer_results(poses: np.ndarray, cache: pathlib.Path | None = None) -> dict:
    """The peer's results at ``poses``, from ``cache`` (a JSON file) when it holds exactly these poses."""
    from cuffguard.modeltools.peer import run_peer

    if cache is not None and cache.is_file():
        data = json.loads(cache.read_text())
        if np.array_equal(np.asarray(data["poses"]), poses):
            out = {k: np.asarray(v) for k, v in data.items() if k not in ("muscles", "poses")}
            out["success"] = out["success"].astype(bool)
            return {**out, "muscles": data["muscles"]}
    peer = run_peer(poses, reserve_weight=PEER_RESERVE_WEIGHT)
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        plain = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in peer.items()}
        cache.write_text(json.dumps({**plain, "poses": poses.tolist()}))
    return peer


def compare_with_peer(count: int = 40, seed: int = 2026, cache_dir: str | os.PathLike | None = None,
                      geometry: str = "table", **options) -> dict:
    """Run both solvers at ``count`` random poses; the report of :func:`metrics` plus timing.

    With ``cache_dir`` the peer's results are kept there (``peer-<seed>-<count>.json``) and reused,
    so other settings of ours can be compared without re-running the peer (≈ 1 s per pose).
    """
    poses = random_poses(count, seed)
    cache = pathlib.Path(cache_dir) / f"peer-{seed}-{count}.json" if cache_dir is not None else None
    peer = peer_results(poses, cache)
    stats: dict = {}
    ours, secs, names = solve_ours(poses, geometry, stats, **options)
    if list(peer["muscles"]) != names:
        raise RuntimeError("the peer's muscles differ from the table's")
    peer_acts = np.where(peer["success"][:, None], peer["activations"], np.nan)
    report = metrics(ours, peer_acts, names)
    report.update({
        **stats, "poses": count, "seed": seed, "geometry": geometry, "peer_failed": int(np.sum(~peer["success"])),
        "peer_solve_ms_median": float(np.median(peer["seconds"]) * 1e3),
        "ours_solve_us_median": float(np.median(secs) * 1e6),
        "speed_ratio": float(np.median(peer["seconds"]) / np.median(secs)),
        "worst_poses_deg": [np.degrees(poses[i]).round(1).tolist()
                            for i in np.argsort(-np.nan_to_num(np.abs(ours - peer_acts).mean(axis=1)))[:5]],
    })
    report["targets_met"] = targets_met(report)
    return report


__all__ = ["CUFF_BUNDLES", "GEOMETRIES", "TARGETS", "compare_with_peer", "metrics", "random_poses", "solve_ours",
           "targets_met"]
