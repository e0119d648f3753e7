"""Compare CuffGuard's RMR solver with the lab's peer solver at random static poses (edge tool).

Settings of issue 12 on both sides: zero speed and acceleration, no external force, glenohumeral
stability on, activation dynamics off, activation weights 1, reserve weight 10 per (N·m)² on the
three coordinate actuators. Poses are uniform over the thesis range of motion
(:data:`~cuffguard.modeltools.osim_sampler.THESIS_RANGE_DEG`). Metrics over all poses × muscles:
mean absolute activation difference, Pearson r, the worst absolute difference of any
rotator-cuff bundle, and the ratio of the peer's median solve time to ours.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

#: Rotator-cuff bundles of the reference model (Seth et al. 2019 naming).
CUFF_BUNDLES: tuple[str, ...] = ("Infraspinatus_I", "Infraspinatus_S", "TeresMinor", "Subscapularis_S",
                                 "Subscapularis_M", "Subscapularis_I", "Supraspinatus_P", "Supraspinatus_A")
PEER_RESERVE_WEIGHT = 10.0


def random_poses(count: int, seed: int) -> np.ndarray:
    """``count`` poses [rad] uniform over the thesis range of motion."""
    from cuffguard.modeltools.osim_sampler import THESIS_RANGE_DEG

    if count < 1:
        raise ValueError("need at least one pose")
    lo, hi = np.radians(np.array(THESIS_RANGE_DEG, dtype=float).T)
    return lo + (hi - lo) * np.random.default_rng(seed).random((count, 3))


def solve_ours(poses: ArrayLike, **options) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Our activations (N, n) at static poses, seconds per solve (N,), muscle names."""
    from cuffguard.modeltools.defaults import load_default_solver
    from cuffguard.muscles.rmr import RMROptions

    solver = load_default_solver(RMROptions(**{"reserve_weight": PEER_RESERVE_WEIGHT, **options}))
    acts, secs = [], []
    for q in np.asarray(poses, dtype=float):
        t0 = time.perf_counter()
        r = solver.solve(q)
        secs.append(time.perf_counter() - t0)
        acts.append(r.activations)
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


def compare_with_peer(count: int = 40, seed: int = 2026, **options) -> dict:
    """Run both solvers at ``count`` random poses; the report of :func:`metrics` plus timing."""
    from cuffguard.modeltools.peer import run_peer

    poses = random_poses(count, seed)
    peer = run_peer(poses, reserve_weight=PEER_RESERVE_WEIGHT)
    ours, secs, names = solve_ours(poses, **options)
    if list(peer["muscles"]) != names:
        raise RuntimeError("the peer's muscles differ from the table's")
    peer_acts = np.where(peer["success"][:, None], peer["activations"], np.nan)
    report = metrics(ours, peer_acts, names)
    report.update({
        "poses": count, "seed": seed, "peer_failed": int(np.sum(~peer["success"])),
        "peer_solve_ms_median": float(np.median(peer["seconds"]) * 1e3),
        "ours_solve_us_median": float(np.median(secs) * 1e6),
        "speed_ratio": float(np.median(peer["seconds"]) / np.median(secs)),
        "worst_poses_deg": [np.degrees(poses[i]).round(1).tolist()
                            for i in np.argsort(-np.nan_to_num(np.abs(ours - peer_acts).mean(axis=1)))[:5]],
    })
    return report


__all__ = ["CUFF_BUNDLES", "compare_with_peer", "metrics", "random_poses", "solve_ours"]
