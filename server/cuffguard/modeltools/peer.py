"""Run the lab's peer RMR solver (BATON, ``../shared/reference/baton-rmr-solver/``) at static poses.

Edge tool for the comparison in docs/validation.md: nothing of the peer is part of the repository.
The peer's folder is put on ``sys.path`` of a *child* Python process (its modules import each other
by bare name), which loads the reference model with OpenSim, solves each pose with the settings of
issue 12 (zero speed and acceleration, no external force, glenohumeral stability on, activation
dynamics off, activation weights 1 and reserve weight 10 on the three coordinate actuators; by
default each pose from the peer's own first guess, see :func:`run_peer`) and
prints one JSON document: activations (N, n), reserve generalized forces (N, 3) [N·m], per-pose
success flags, the peer's own GH angle [deg], and seconds per solve. Poses in and out in radians.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
from numpy.typing import ArrayLike

PEER_DIR_NAME = "baton-rmr-solver"


def peer_dir() -> pathlib.Path | None:
    """``$CUFFGUARD_REFERENCE_DIR/baton-rmr-solver`` or ``../shared/reference/baton-rmr-solver``; None if absent."""
    here = pathlib.Path(__file__).resolve()
    candidates = []
    if os.environ.get("CUFFGUARD_REFERENCE_DIR"):
        candidates.append(pathlib.Path(os.environ["CUFFGUARD_REFERENCE_DIR"]) / PEER_DIR_NAME)
    candidates.append(here.parents[3] / ".." / "shared" / "reference" / PEER_DIR_NAME)
    for c in candidates:
        if (c / "RMRsolver.py").is_file():
            return c.resolve()
    return None


def missing_reason() -> str | None:
    """Why the peer cannot run here (None when it can)."""
    import importlib.util

    from cuffguard.modeltools.defaults import reference_model_path

    if importlib.util.find_spec("opensim") is None:
        return "opensim is not installed (optional extra: pip install opensim)"
    if peer_dir() is None:
        return "peer solver not found: set CUFFGUARD_REFERENCE_DIR or provide ../shared/reference/baton-rmr-solver"
    if reference_model_path() is None:
        return "reference model not found: set CUFFGUARD_REFERENCE_DIR or provide ../shared/reference/"
    return None


# The child's program: calls into the peer's public class as its README shows; for independent poses
# it also resets the class's initial guess (its x0 attribute, which each solve overwrites).
_CHILD = r"""
import json, sys, time
import numpy as np
import opensim
opensim.Logger.setLevelString("error")
cfg = json.loads(sys.stdin.read())
sys.path.insert(0, cfg["peer_dir"])
import RMRsolver as peer_solver
import utilsObjectives as peer_objectives
model = opensim.Model(cfg["model"])
solver = peer_solver.RMRsolver(model, constrainActDyn=False, constrainGHjoint=True,
                               actuatorReserveBounds=[-1e6, 1e6])
n_act = len(solver.actuatorNames)
n_mus = solver.muscleNum
weights = np.concatenate((np.ones(n_mus), cfg["reserve_weight"] * np.ones(n_act - n_mus)))
solver.setObjective(peer_objectives.ActSquared(weights))
names = list(solver.coordinateFreeNames)
first_guess = np.array(solver.x0, dtype=float)
order = [names.index(c) for c in cfg["coordinates"]]
acts, res, ok, gh, secs = [], [], [], [], []
for q in cfg["poses"]:
    pos = np.zeros(len(names))
    for k, i in enumerate(order):
        pos[i] = q[k]
    if cfg["independent"]:
        solver.x0 = first_guess.copy()
    t0 = time.perf_counter()
    x, _, info = solver.solve(0.0, pos, np.zeros(len(names)), np.zeros(len(names)))
    secs.append(time.perf_counter() - t0)
    acts.append(list(map(float, x[:n_mus])))
    r = np.zeros(3)
    for k, c in enumerate(cfg["coordinates"]):
        nm = c + "_actuator"
        if nm in solver.actuatorNames:
            r[k] = x[solver.actuatorNames.index(nm)]
    res.append(list(map(float, r)))
    ok.append(bool(info["success"]))
    gh.append([float(info["GHjointAngle"]), float(info["GHjointMaxAngle"])])
print(json.dumps({"muscles": list(solver.muscleNames), "activations": acts, "reserves_nm": res,
                  "success": ok, "gh_angle_deg": gh, "seconds": secs}))
"""


def run_peer(poses: ArrayLike, reserve_weight: float = 10.0, timeout_s: float = 3600.0,
             independent: bool = True) -> dict:
    """Solve ``poses`` (N, 3) [rad] with the peer in a child process; RuntimeError if it cannot run.

    The peer starts each solve from the previous one's answer (its time-series warm start). For
    ``independent`` static poses every solve starts from the peer's own first guess instead, as its
    first frame does: from an unrelated pose's answer its SLSQP can stop at a point several times
    costlier that it reports as success (docs/validation.md).
    """
    from cuffguard.modeltools.defaults import reference_model_path
    from cuffguard.muscles.table import COORDINATES

    reason = missing_reason()
    if reason:
        raise RuntimeError(reason)
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
        raise ValueError(f"poses must be a finite (N, 3) array in rad, got shape {poses.shape}")
    cfg = {"peer_dir": str(peer_dir()), "model": reference_model_path(), "coordinates": list(COORDINATES),
           "poses": poses.tolist(), "reserve_weight": float(reserve_weight), "independent": bool(independent)}
    proc = subprocess.run([sys.executable, "-c", _CHILD], input=json.dumps(cfg), capture_output=True,
                          text=True, timeout=timeout_s, cwd=str(peer_dir()), check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"peer solver failed (exit {proc.returncode}): {proc.stderr.strip()[-2000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("activations", "reserves_nm", "gh_angle_deg", "seconds"):
        out[key] = np.asarray(out[key], dtype=float)
    out["success"] = np.asarray(out["success"], dtype=bool)
    return out


__all__ = ["missing_reason", "peer_dir", "run_peer"]
