"""On-disk cache of a robot set-up's reach over the pose grid (edge: file I/O).

A robot session offers only the grid poses its robot can hold the arm in
(:func:`cuffguard.robotsim.reach_grid.reach_grid`, ≈ 10–20 s for the 5° grid), so the map is stored
as ``.npz`` beside the force grid (``$CUFFGUARD_CACHE_DIR`` or ``var/cache``). The file name is a
SHA-256 of everything the map depends on: the set-up's fields (exact float bytes), the grid axes, the
refinement stride, the force margin and a format version, so a moved patient or a longer upper arm
never reuses another set-up's map.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pathlib

import numpy as np

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.robotsim.reach import FORCE_MARGIN_N
from cuffguard.robotsim.reach_grid import DEFAULT_STRIDE, ReachGrid, reach_grid
from cuffguard.session.device_setup import SETUP_FIELDS
from cuffguard.session.grid_cache import cache_dir, save_npz

#: /1: reach.reachability's criterion (IK, 5° joint margin, body and arm collision, 100 N) refined from
#: a lattice; bump when that criterion or the iiwa model changes.
FORMAT = "cuffguard-robot-reach/1"

log = logging.getLogger(__name__)


def reach_key(geometry: BraceGeometry, axes: GridAxes, stride: int = DEFAULT_STRIDE,
              force_margin_n: float = FORCE_MARGIN_N) -> str:
    """Hex SHA-256 of the format, set-up fields, axes, stride and force margin."""
    h = hashlib.sha256()
    h.update(FORMAT.encode())
    for name in SETUP_FIELDS:
        h.update(name.encode())
        h.update(np.ascontiguousarray(getattr(geometry, name), dtype="<f8").tobytes())
    for a in (axes.plane_elv, axes.shoulder_elv, axes.axial_rot):
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    h.update(json.dumps({"stride": int(stride), "force_margin_n": float(force_margin_n)}).encode())
    return h.hexdigest()


def _load(path: pathlib.Path, key: str, shape: tuple[int, int, int]) -> ReachGrid | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            reachable = np.asarray(data["reachable"])
            if meta.get("format") != FORMAT or meta.get("key") != key or reachable.shape != shape:
                return None
            return ReachGrid(reachable.astype(bool), int(meta["evaluated"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _save(path: pathlib.Path, grid: ReachGrid, key: str) -> None:
    save_npz(path, reachable=grid.reachable,
             meta=np.array(json.dumps({"format": FORMAT, "key": key, "evaluated": grid.evaluated})))


def _path(key: str, directory: str | os.PathLike | None) -> pathlib.Path:
    return (pathlib.Path(directory) if directory is not None else cache_dir()) / f"robot-reach-{key[:24]}.npz"


def cached_reach(geometry: BraceGeometry, axes: GridAxes, directory: str | os.PathLike | None = None,
                 stride: int = DEFAULT_STRIDE) -> tuple[ReachGrid | None, str]:
    """The set-up's stored reach over ``axes`` (None when it is not stored) and its key."""
    key = reach_key(geometry, axes, stride)
    path = _path(key, directory)
    return (_load(path, key, axes.shape) if path.exists() else None), key


def load_or_build_reach(geometry: BraceGeometry, axes: GridAxes, directory: str | os.PathLike | None = None,
                        stride: int = DEFAULT_STRIDE) -> tuple[ReachGrid, str]:
    """The set-up's reach over ``axes``, from the cache or computed now (then stored); returns (map, key).
    ValueError if the set-up is not one the iiwa model can describe."""
    cached, key = cached_reach(geometry, axes, directory, stride)
    if cached is not None:
        return cached, key
    grid = reach_grid(axes, geometry, stride)
    path = _path(key, directory)
    try:
        _save(path, grid, key)
    except OSError as exc:  # a read-only cache costs the next session the computation, nothing else
        log.warning("could not store the robot's reach in %s: %s", path, exc)
    return grid, key


__all__ = ["FORMAT", "cached_reach", "load_or_build_reach", "reach_key"]
