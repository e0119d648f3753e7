"""On-disk cache of the static force grid (edge: file I/O, progress bar).

The grid (thesis App. A: static pose, zero velocity, no external force; the active fibre forces that
drive the fatigue model) costs one RMR solve per pose,
about a minute for the default 5° grid, so it is built once and stored as ``.npz`` under
``$CUFFGUARD_CACHE_DIR`` or ``var/cache/`` in the working directory. The file name is a SHA-256 of
everything the forces depend on: the geometry table's content hash, the grid axes, the solver options,
the protected groups and a format version, so a changed table or setting never reuses a stale grid.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from cuffguard.control.fatigue_grid import GridAxes, StaticForceGrid, build_static_grid

if TYPE_CHECKING:
    from cuffguard.muscles.table import GeometryTable

#: /2: the grid holds the active (contractile) fibre forces, the fatigue model's input; /1 held the
#: total force incl. passive tension, which "fatigued" stretched but inactive muscles.
FORMAT = "cuffguard-static-force-grid/2"


def cache_dir() -> pathlib.Path:
    """``$CUFFGUARD_CACHE_DIR`` if set, else ``var/cache`` under the current working directory."""
    env = os.environ.get("CUFFGUARD_CACHE_DIR")
    return pathlib.Path(env) if env else pathlib.Path.cwd() / "var" / "cache"


def grid_key(table_hash: str, axes: GridAxes, groups: Mapping[str, tuple[str, ...]], solver_options: str) -> str:
    """Hex SHA-256 of the table hash, axes (exact float bytes), groups and solver options."""
    h = hashlib.sha256()
    h.update(FORMAT.encode())
    h.update(table_hash.encode())
    for a in (axes.plane_elv, axes.shoulder_elv, axes.axial_rot):
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    h.update(json.dumps({g: list(b) for g, b in groups.items()}, sort_keys=True).encode())
    h.update(solver_options.encode())
    return h.hexdigest()


def save_npz(path: pathlib.Path, **arrays: np.ndarray) -> None:
    """Write a compressed ``.npz`` cache file atomically: readers (parallel workers, other servers) see
    the old file or the whole new one, never half of it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]  # numpy's stub types allow_pickle among **kwds
    os.replace(tmp, path)


def _save(path: pathlib.Path, grid: StaticForceGrid, key: str) -> None:
    forces = np.where(grid.solved[..., None], grid.forces_n, np.nan)
    save_npz(path, plane_elv=grid.axes.plane_elv, shoulder_elv=grid.axes.shoulder_elv,
             axial_rot=grid.axes.axial_rot, forces_n=forces,
             meta=np.array(json.dumps({"format": FORMAT, "key": key, "names": list(grid.names),
                                       "groups": {g: list(b) for g, b in grid.groups.items()}})))


def _load(path: pathlib.Path, key: str) -> StaticForceGrid | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("format") != FORMAT or meta.get("key") != key:
                return None
            axes = GridAxes(data["plane_elv"], data["shoulder_elv"], data["axial_rot"])
            groups = {g: tuple(b) for g, b in meta["groups"].items()}
            return StaticForceGrid(axes, tuple(meta["names"]), data["forces_n"], groups)
    except (OSError, ValueError, KeyError):
        return None


def _locate(axes: GridAxes | None, table_path: str | os.PathLike | None, solver_options: object | None,
            groups: Mapping[str, tuple[str, ...]] | None, directory: str | os.PathLike | None,
            force: str, table: GeometryTable | None = None,
            ) -> tuple[GridAxes, dict[str, tuple[str, ...]], object, str, pathlib.Path]:
    """(axes, groups, options, key, cache path) of the grid these arguments describe; ``table`` the
    geometry table when the caller has it loaded (loading and hashing it takes ≈ 0.25 s)."""
    if force not in ("active", "total"):
        raise ValueError(f"force must be 'active' or 'total', got {force!r}")
    from cuffguard.modeltools.table_io import load_table
    from cuffguard.muscles.groups import PROTECTED_GROUPS
    from cuffguard.muscles.rmr import RMROptions

    axes = axes or GridAxes.thesis()
    groups = dict(groups or PROTECTED_GROUPS)
    options = solver_options or RMROptions()
    table = table if table is not None else load_table(table_path)
    # The active grid keeps its key (existing caches stay valid); the total one gets its own.
    key = grid_key(table.content_hash, axes, groups, repr(options) + ("" if force == "active" else "|total"))
    path = pathlib.Path(directory) if directory is not None else cache_dir()
    return axes, groups, options, key, path / f"force-grid-{key[:24]}.npz"


def cached_grid(axes: GridAxes | None = None, directory: str | os.PathLike | None = None,
                table: GeometryTable | None = None) -> tuple[StaticForceGrid | None, str]:
    """The default table's active-force grid over ``axes`` from the cache (None when it is not stored)
    and its key; ``table``: the default table, if the caller has loaded it."""
    *_, key, path = _locate(axes, None, None, None, directory, "active", table)
    return (_load(path, key) if path.exists() else None), key


def load_or_build_grid(axes: GridAxes | None = None, table_path: str | os.PathLike | None = None,
                       solver_options: object | None = None, groups: Mapping[str, tuple[str, ...]] | None = None,
                       directory: str | os.PathLike | None = None,
                       progress: bool = True, force: str = "active") -> tuple[StaticForceGrid, str]:
    """The static force grid for the (default) table, from the cache or built now; returns (grid, key).

    ``force``: "active" (g·a, what drives fatigue; docs/validation.md "Which force drives fatigue") or
    "total" (active + passive fibre force, the solver's muscle force as the thesis's Eq. 1 took it;
    for the thesis-literal comparison runs of ``simulate --fatigue-force total``).
    """
    from cuffguard.modeltools.defaults import load_default_solver
    from cuffguard.muscles.rmr import static_forces

    axes, groups, options, key, path = _locate(axes, table_path, solver_options, groups, directory, force)
    cached = _load(path, key) if path.exists() else None
    if cached is not None:
        return cached, key
    solver = load_default_solver(options, table_path)  # type: ignore[arg-type]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=axes.size, desc="static force grid", unit="pose", file=sys.stderr)
    try:
        grid = build_static_grid(axes, lambda poses: static_forces(solver, poses, active_only=force == "active"),
                                 solver.geometry.names, groups, progress=bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    _save(path, grid, key)
    return grid, key
