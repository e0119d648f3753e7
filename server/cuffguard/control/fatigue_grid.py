"""The fatigue grid of Engbers 2025 (thesis §II-B3, Fig. 4, App. A, Table II).

A 3-D grid over the range of motion (plane of elevation, shoulder elevation, axial rotation) holds the
static force [N] of every protected muscle bundle at each pose: static pose, zero velocity, no external
force, as the thesis built its grid (App. A). At run time the grid is *rescaled by the current fatigue*:
each pose gets the rate [1/s] at which each protected group's fatigue would change if the player held
that pose now (Peternel's Eq. 1 via :mod:`cuffguard.fatigue.peternel`, recovery where the force is under
the threshold). Group fatigue is the maximum over the group's bundles (the ``reduce="max"`` of
``fatigue.muscle_groups``), so a group's rate is taken as the change of that maximum over one fatigue
sample time, which stays exact when a second bundle overtakes the first within the step.

Arrays are laid out ``(n_ar, n_se, n_pe)``: layer (axial rotation) first, then image rows (elevation,
the game's y) and columns (plane of elevation, the game's x). Angles are radians.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.fatigue.peternel import PeternelParams, step

#: Thesis Table II range-of-motion limits [rad]: pe −80…80°, se 0…144°, ar −80…90°.
THESIS_LIMITS_RAD: tuple[tuple[float, float], ...] = (
    (np.deg2rad(-80.0), np.deg2rad(80.0)),
    (np.deg2rad(0.0), np.deg2rad(144.0)),
    (np.deg2rad(-80.0), np.deg2rad(90.0)),
)

ForceFunction = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def _axis(lo: float, hi: float, resolution: float) -> NDArray[np.float64]:
    # Both limits are grid points; the step is the largest one ≤ ``resolution`` that fits evenly.
    n = int(np.ceil((hi - lo) / resolution - 1e-9)) + 1
    return np.linspace(lo, hi, max(n, 2))


@dataclass(frozen=True)
class GridAxes:
    """Grid coordinates [rad] of plane of elevation, shoulder elevation and axial rotation."""

    plane_elv: NDArray[np.float64]
    shoulder_elv: NDArray[np.float64]
    axial_rot: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("plane_elv", "shoulder_elv", "axial_rot"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim != 1 or a.size < 2 or np.any(np.diff(a) <= 0) or not np.all(np.isfinite(a)):
                raise ValueError(f"GridAxes.{name} must be a strictly increasing 1-D array of ≥ 2 angles")
            object.__setattr__(self, name, a)

    @classmethod
    def thesis(cls, resolution_rad: float = np.deg2rad(5.0)) -> GridAxes:
        """Thesis Table II limits sampled at most every ``resolution_rad`` (default 5°, smooth enough to
        play); 144° of elevation at 5° gives 30 points 4.97° apart."""
        if not resolution_rad > 0.0:
            raise ValueError(f"resolution_rad must be positive, got {resolution_rad}")
        return cls(*(_axis(lo, hi, resolution_rad) for lo, hi in THESIS_LIMITS_RAD))

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_ar, n_se, n_pe)``: layers, rows, columns."""
        return (self.axial_rot.size, self.shoulder_elv.size, self.plane_elv.size)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def poses(self) -> NDArray[np.float64]:
        """All grid poses as ``(N, 3)`` rows ``(pe, se, ar)`` in the C order of :attr:`shape`."""
        ar, se, pe = np.meshgrid(self.axial_rot, self.shoulder_elv, self.plane_elv, indexing="ij")
        return np.stack([pe.ravel(), se.ravel(), ar.ravel()], axis=1)

    def nearest_index(self, q: ArrayLike) -> tuple[int, int, int]:
        """Index ``(k_ar, k_se, k_pe)`` of the grid point nearest to pose ``q = (pe, se, ar)``."""
        q = np.asarray(q, dtype=float)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise ValueError(f"pose must be 3 finite angles (pe, se, ar) in rad, got {q!r}")
        return (
            int(np.abs(self.axial_rot - q[2]).argmin()),
            int(np.abs(self.shoulder_elv - q[1]).argmin()),
            int(np.abs(self.plane_elv - q[0]).argmin()),
        )

    def clip(self, q: ArrayLike) -> NDArray[np.float64]:
        """Pose ``q`` clipped into the grid's range of motion."""
        q = np.asarray(q, dtype=float)
        lo = np.array([self.plane_elv[0], self.shoulder_elv[0], self.axial_rot[0]])
        hi = np.array([self.plane_elv[-1], self.shoulder_elv[-1], self.axial_rot[-1]])
        return np.clip(q, lo, hi)

    def lower(self) -> NDArray[np.float64]:
        return np.array([self.plane_elv[0], self.shoulder_elv[0], self.axial_rot[0]])

    def upper(self) -> NDArray[np.float64]:
        return np.array([self.plane_elv[-1], self.shoulder_elv[-1], self.axial_rot[-1]])


@dataclass(frozen=True)
class StaticForceGrid:
    """Static forces [N] of the protected bundles, ``forces_n[k_ar, k_se, k_pe, j]`` for bundle ``names[j]``.

    ``groups`` maps a protected group to its bundle names (all in ``names``). ``allowed`` (shape
    :attr:`GridAxes.shape`, default all) limits the valid poses further, e.g. to those a robot set-up
    can reach; the forces there stay, so a trip priced across such a pose still costs what it costs.
    """

    axes: GridAxes
    names: tuple[str, ...]
    forces_n: NDArray[np.float64]
    groups: Mapping[str, tuple[str, ...]]
    allowed: NDArray[np.bool_] | None = field(default=None, repr=False)
    members: dict[str, NDArray[np.intp]] = field(init=False, repr=False)
    solved: NDArray[np.bool_] = field(init=False, repr=False)
    valid: NDArray[np.bool_] = field(init=False, repr=False)
    bundle_major: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        f = np.asarray(self.forces_n, dtype=float)
        if f.shape != (*self.axes.shape, len(self.names)):
            raise ValueError(f"forces_n must have shape {(*self.axes.shape, len(self.names))}, got {f.shape}")
        if len(self.groups) != 2:
            raise ValueError(f"the balancer protects exactly two groups, got {list(self.groups)}")
        members: dict[str, NDArray[np.intp]] = {}
        for group, bundles in self.groups.items():
            missing = [b for b in bundles if b not in self.names]
            if missing or not bundles:
                raise ValueError(f"group {group!r} names bundles not in the grid: {missing or '(none)'}")
            members[group] = np.array([self.names.index(b) for b in bundles], dtype=np.intp)
        # Failed solves arrive as NaN: such poses are marked invalid (the balancer never allows them)
        # and carry zero force so the rate arithmetic stays finite.
        solved = np.all(np.isfinite(f), axis=-1)
        valid = solved if self.allowed is None else solved & _checked_allowed(self.allowed, self.axes.shape)
        object.__setattr__(self, "solved", solved)
        object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "forces_n", np.where(np.isfinite(f), f, 0.0))
        # (n_bundles, n_ar, n_se, n_pe) contiguous copy: the hot loop reads one bundle at a time.
        object.__setattr__(self, "bundle_major", np.ascontiguousarray(np.moveaxis(self.forces_n, -1, 0)))
        object.__setattr__(self, "groups", dict(self.groups))
        object.__setattr__(self, "members", members)

    @property
    def group_names(self) -> tuple[str, ...]:
        return tuple(self.groups)

    def restricted(self, allowed: NDArray[np.bool_]) -> StaticForceGrid:
        """The same grid with the poses where ``allowed`` (shape :attr:`GridAxes.shape`) is False marked
        invalid too, e.g. those a robot set-up cannot reach: the balancer never offers an invalid pose."""
        forces = np.where(self.solved[..., None], self.forces_n, np.nan)  # failed solves stay failed
        allowed = _checked_allowed(allowed, self.axes.shape)
        if self.allowed is not None:
            allowed = allowed & self.allowed
        return StaticForceGrid(self.axes, self.names, forces, self.groups, allowed=allowed)


def _checked_allowed(allowed: ArrayLike, shape: tuple[int, int, int]) -> NDArray[np.bool_]:
    a = np.asarray(allowed)
    if a.shape != shape or a.dtype != bool:
        raise ValueError(f"allowed must be a boolean array of shape {shape}, got {a.dtype} {a.shape}")
    return a


def build_static_grid(
    axes: GridAxes,
    forces: ForceFunction,
    all_names: tuple[str, ...] | list[str],
    groups: Mapping[str, tuple[str, ...]],
    *,
    chunk: int = 256,
    progress: Callable[[int], None] | None = None,
) -> StaticForceGrid:
    """Evaluate ``forces(poses (N, 3) rad) -> (N, n_muscles) N`` over the grid and keep the protected bundles.

    ``all_names`` names the force function's columns. ``progress(k)`` is called with the number of poses
    just finished, so an edge caller can drive a progress bar while the core stays free of I/O.
    """
    all_names = tuple(all_names)
    keep_names = tuple(b for bundles in groups.values() for b in bundles)
    missing = [b for b in keep_names if b not in all_names]
    if missing:
        raise ValueError(f"force function does not provide bundles {missing}")
    cols = [all_names.index(b) for b in keep_names]
    poses = axes.poses()
    out = np.empty((poses.shape[0], len(cols)))
    for start in range(0, poses.shape[0], chunk):
        block = poses[start : start + chunk]
        f = np.asarray(forces(block), dtype=float)
        if f.shape != (block.shape[0], len(all_names)):
            raise ValueError(f"force function returned shape {f.shape}, expected {(block.shape[0], len(all_names))}")
        out[start : start + chunk] = f[:, cols]
        if progress is not None:
            progress(block.shape[0])
    return StaticForceGrid(axes, keep_names, out.reshape(*axes.shape, len(cols)), groups)


def group_reduce(v: NDArray[np.float64], members: NDArray[np.intp]) -> NDArray[np.float64]:
    """Group fatigue = maximum over the group's bundles (last axis), as ``group_fatigue(reduce="max")``."""
    return np.max(v[..., members], axis=-1)


def group_levels(grid: StaticForceGrid, v_bundles: ArrayLike) -> dict[str, float]:
    """Current fatigue [-] of each protected group from the per-bundle fatigue in ``grid.names`` order."""
    v = np.asarray(v_bundles, dtype=float)
    if v.shape != (len(grid.names),):
        raise ValueError(f"v_bundles must have shape ({len(grid.names)},), got {v.shape}")
    return {g: float(group_reduce(v, m)) for g, m in grid.members.items()}


def rate_grids(
    grid: StaticForceGrid, v_bundles: ArrayLike, params: PeternelParams, horizon_s: float | None = None,
    force_scale: ArrayLike | None = None,
) -> dict[str, NDArray[np.float64]]:
    """Per group, the fatigue rate [1/s] each pose would cause now (the grid rescaled by current fatigue).

    ``params`` are the Peternel parameters of the bundles in ``grid.names`` order; the rate is the change
    of the group maximum over ``horizon_s`` (default: the fatigue sample time) divided by it.
    ``force_scale`` (per bundle, default 1) multiplies the grid forces first, e.g. a learned correction.
    """
    v = np.asarray(v_bundles, dtype=float)
    if v.shape != (len(grid.names),) or np.any((v < 0) | (v > 1)):
        raise ValueError(f"v_bundles must be {len(grid.names)} fatigue levels in [0, 1], got {v!r}")
    h = params.sample_time_s if horizon_s is None else float(horizon_s)
    if not h > 0.0:
        raise ValueError(f"horizon_s must be positive, got {h}")
    forces = grid.forces_n
    if force_scale is not None:
        scale = np.asarray(force_scale, dtype=float)
        if scale.shape != (len(grid.names),) or np.any(~(scale > 0)):
            raise ValueError(f"force_scale must be {len(grid.names)} positive factors, got {scale!r}")
        forces = forces * scale
    v_next = step(v, forces, h, params)
    return {g: (group_reduce(v_next, m) - group_reduce(v, m)) / h for g, m in grid.members.items()}


def forces_at(grid: StaticForceGrid, q: ArrayLike) -> NDArray[np.float64]:
    """Static bundle forces [N] at an arbitrary pose by trilinear interpolation of the grid.

    Used only where the real solver is unavailable; it makes the "true" forces nearly what the balancer
    believes, so callers must say so.
    """
    q = grid.axes.clip(np.asarray(q, dtype=float))
    idx, wts = [], []
    for axis, value in zip((grid.axes.axial_rot, grid.axes.shoulder_elv, grid.axes.plane_elv),
                           (q[2], q[1], q[0]), strict=True):
        k = int(np.clip(np.searchsorted(axis, value) - 1, 0, axis.size - 2))
        idx.append(k)
        wts.append((value - axis[k]) / (axis[k + 1] - axis[k]))
    cube = grid.forces_n[idx[0] : idx[0] + 2, idx[1] : idx[1] + 2, idx[2] : idx[2] + 2]
    wa, ws, wp = wts
    c = cube[0] * (1 - wa) + cube[1] * wa
    c = c[0] * (1 - ws) + c[1] * ws
    return c[0] * (1 - wp) + c[1] * wp


class RateModel:
    """Fast :func:`rate_grids` for a fixed grid, horizon and force scale (what the 30 Hz loop calls).

    Eq. 1 integrated exactly over h with a constant force is affine in V:
    V' = L·(1 − D) + V·D, with L = 1 where the force is at/above the threshold (D = exp(−k·h·f/C))
    and L = 0 below it (D = exp(−k·h·R/C)). L and D depend only on the static grid, so they are
    precomputed per bundle (bundle-major, contiguous) and a rescale is one multiply-add per bundle.
    """

    def __init__(self, grid: StaticForceGrid, params: PeternelParams, horizon_s: float | None = None,
                 force_scale: ArrayLike | None = None) -> None:
        h = params.sample_time_s if horizon_s is None else float(horizon_s)
        if not h > 0.0:
            raise ValueError(f"horizon_s must be positive, got {h}")
        n = len(grid.names)
        scale = np.ones(n) if force_scale is None else np.asarray(force_scale, dtype=float)
        if scale.shape != (n,) or np.any(~(scale > 0)):
            raise ValueError(f"force_scale must be {n} positive factors, got {scale!r}")
        self.grid, self.horizon_s, self.force_scale = grid, h, scale
        cap = np.broadcast_to(np.asarray(params.capacity_ns, dtype=float), (n,)).reshape(n, 1, 1, 1)
        thr = np.broadcast_to(np.asarray(params.threshold_n, dtype=float), (n,)).reshape(n, 1, 1, 1)
        k = params.slowdown * h / cap
        f = grid.bundle_major * scale.reshape(n, 1, 1, 1)
        loading = f >= thr
        np.maximum(f, 0.0, out=f)
        f *= -k
        decay = np.exp(f, out=f)
        rest = np.exp(-k * params.recovery_n) * np.ones_like(decay)
        np.copyto(decay, rest, where=~loading)
        self._d = decay
        self._c = np.where(loading, 1.0 - decay, 0.0)

    def rates(self, v_bundles: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Per group, the fatigue rate [1/s] of every pose at the current per-bundle fatigue."""
        v = np.asarray(v_bundles, dtype=float)
        if v.shape != (len(self.grid.names),) or np.any((v < 0) | (v > 1)):
            raise ValueError(f"v_bundles must be {len(self.grid.names)} fatigue levels in [0, 1], got {v!r}")
        out = {}
        buf = np.empty(self._d.shape[1:])
        for g, idx in self.grid.members.items():
            best = np.multiply(self._d[idx[0]], v[idx[0]])
            best += self._c[idx[0]]
            for j in idx[1:]:
                np.multiply(self._d[j], v[j], out=buf)
                buf += self._c[j]
                np.maximum(best, buf, out=best)
            best -= float(v[idx].max())
            best /= self.horizon_s
            out[g] = best
        return out
