"""Muscle geometry evaluated by OpenSim at the exact pose: the peer-matching geometry (edge).

:class:`~cuffguard.muscles.geometry.MuscleGeometry` interpolates a 5° table, which smooths each
wrapping seam of the reference model (a wrap surface engaging, or the path jumping to the other
side of a wrap object: up to ~30 mm of moment arm within a degree) over one grid cell. The peer
solver evaluates OpenSim's path at the pose itself and so sees the seam as the discontinuity it is.
:class:`OsimGeometry` offers the same interface as ``MuscleGeometry`` (so an
:class:`~cuffguard.muscles.rmr.RMRSolver` takes either) with OpenSim's own lengths, moment arms and
pull directions at every call: the lengths and directions the table is sampled from, and the moment
arms of OpenSim's own force application (:class:`~cuffguard.modeltools.osim_path_forces.PathForces`,
identical to ``computeMomentArm`` and ≈ 5× cheaper). It costs ≈ 2–4 ms per pose, so it serves
comparisons (``cuffguard muscles compare-peer --geometry opensim``), never the 1 kHz path. With
``where="rough"`` (``--geometry hybrid``) OpenSim computes, at each pose, only the muscles whose
table cell is not smooth for them (:func:`rough_muscles`: a second difference of the muscle's
length, moment arms or pull direction above :data:`ROUGH_LIMITS` at a corner node, i.e. a
trilinear error bound of ≈ 1/8 of it; ≈ 20 % of muscle–cell pairs), and the table answers for the
rest (docs/validation.md). Needs the optional ``opensim`` extra and the reference model.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.modeltools.osim_path_forces import PathForces
from cuffguard.modeltools.osim_sampler import OsimShoulder
from cuffguard.muscles.geometry import GeometrySample, MuscleGeometry
from cuffguard.muscles.table import GeometryTable

#: Largest second difference along any axis at a cell's corner nodes for which the table answers
#: for a muscle in ``where="rough"``: length [m], moment arm [m], pull direction [-]. Trilinear
#: interpolation errs by ≈ 1/8 of it (≤ 0.06 mm, ≤ 0.0013); the looser (1 mm, 1 mm, 0.02) missed the
#: peer by 0.18 at a pose where the cone is active and muscles saturate (docs/validation.md).
ROUGH_LIMITS: tuple[float, float, float] = (5e-4, 5e-4, 0.01)
WHERE = ("everywhere", "rough")

#: Nudges tried [rad] when OpenSim's wrapping fails at a pose (as the table builder does).
NUDGE_RAD = 1e-3
NUDGE_TRIES = 5


def _node_second_difference(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """(grid..., n) largest |second difference| along any axis (and component) per node and muscle;
    0 on the faces where an axis has no neighbour on both sides."""
    arr = values.reshape(*values.shape[:4], -1)
    node = np.zeros(arr.shape[:4])
    for d in range(3):
        inner = [slice(None)] * 3
        inner[d] = slice(1, -1)
        node[tuple(inner)] = np.maximum(node[tuple(inner)], np.abs(np.diff(arr, n=2, axis=d)).max(axis=-1))
    return node


def rough_muscles(table: GeometryTable, limits: tuple[float, float, float] = ROUGH_LIMITS) -> NDArray[np.bool_]:
    """(cells per axis..., n): where a muscle's length, moment arms or pull direction has a second
    difference above ``limits`` (m, m, -) at any of the cell's 8 corner nodes, so that the table's
    interpolation may be off by more than ≈ 1/8 of it (a wrapping seam, or strong curvature)."""
    n = len(table.names)
    fields = (np.asarray(table.lengths).reshape(*table.grid_shape, n, 1), np.asarray(table.moment_arms),
              np.asarray(table.directions))
    node = np.zeros((*table.grid_shape, n), dtype=bool)
    for values, limit in zip(fields, limits, strict=True):
        node |= _node_second_difference(values) > limit
    shape = node.shape
    cells = np.zeros((shape[0] - 1, shape[1] - 1, shape[2] - 1, n), dtype=bool)
    for a in (0, 1):
        for b in (0, 1):
            for c in (0, 1):
                cells |= node[a:shape[0] - 1 + a, b:shape[1] - 1 + b, c:shape[2] - 1 + c]
    return cells


class OsimGeometry:
    """OpenSim's geometry at the exact pose, with the interface of :class:`MuscleGeometry`.

    ``table`` supplies everything that is not geometry (muscle parameters, force–length curves,
    glenoid, the pose box that :meth:`clamp` uses); its muscles must be the model's, in its order.
    Where OpenSim's wrapping fails at a pose (a length metres off,
    :data:`~cuffguard.modeltools.osim_sampler.WRAP_FAILURE_M`) the pose is nudged by up to
    :data:`NUDGE_RAD` as in the table's build; if it keeps failing, the table's interpolated value
    is used and :attr:`fallbacks` counts it. ``where``: "everywhere" (OpenSim for every muscle at every
    pose) or "rough" (OpenSim for the muscles :func:`rough_muscles` flags in the pose's cell, the
    table for the rest). :attr:`exact_calls` counts the poses OpenSim was asked at,
    :attr:`exact_muscles` the muscles it computed in all.
    """

    def __init__(self, table: GeometryTable, osim_path: str | os.PathLike, where: str = "everywhere") -> None:
        if where not in WHERE:  # before the model loads (seconds)
            raise ValueError(f"where must be one of {WHERE}, got {where!r}")
        self.table = table
        self.where = where
        self._rough: NDArray[np.bool_] | None = None
        self._interp = MuscleGeometry(table)
        self._osim = OsimShoulder(osim_path)
        self._forces = PathForces(self._osim)
        if tuple(self._osim.names) != tuple(table.names):
            raise ValueError("the model's muscles differ from the table's (names or order)")
        self.names: tuple[str, ...] = table.names
        self.f_max_n: NDArray[np.float64] = self._interp.f_max_n
        self._median = np.median(np.asarray(table.lengths).reshape(-1, len(self.names)), axis=0)
        self._rng = np.random.default_rng(1)
        self._all = np.arange(len(self.names))
        # OpenSim's rows (n, 7) at the last pose asked and which of them it computed: switching
        # ``where`` to "everywhere" at the same pose (a re-solve) computes only the others.
        self._last_q: tuple[float, ...] | None = None
        self._last_rows = np.zeros((len(self.names), 7))
        self._last_known = np.zeros(len(self.names), dtype=bool)
        self.fallbacks = 0
        self.exact_calls = 0
        self.exact_muscles = 0
        self.set_where(where)

    def set_where(self, where: str) -> None:
        """Switch between "everywhere" and "rough" (see the class docstring)."""
        if where not in WHERE:
            raise ValueError(f"where must be one of {WHERE}, got {where!r}")
        if where == "rough" and self._rough is None:
            self._rough = rough_muscles(self.table)
        self.where = where

    def _exact_muscles(self, qc: NDArray[np.float64]) -> NDArray[np.intp]:
        """Indices of the muscles OpenSim computes at the clamped pose ``qc``."""
        if self.where == "everywhere" or self._rough is None:
            return self._all
        return np.flatnonzero(self._rough[self._interp.cell_of(qc.tolist())])

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper pose limits [rad] (the table's box, as :class:`MuscleGeometry`)."""
        return self._interp.bounds

    def clamp(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        """``q`` clipped to the table's box [rad] and whether clipping changed it."""
        return self._interp.clamp(q)

    def clamp_fast(self, q: Any) -> tuple[list[float], bool]:
        """:meth:`clamp` on plain floats (the interface of :meth:`MuscleGeometry.clamp_fast`)."""
        return self._interp.clamp_fast(q)

    def _exact(self, qc: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        key = tuple(qc.tolist())
        if key != self._last_q:
            self._last_q, self._last_known[:] = key, False
        which = self._exact_muscles(qc)
        missing = which[~self._last_known[which]]
        if len(missing):
            geo = self._opensim(qc, missing)
            if geo is not None:
                self._last_rows[missing] = np.hstack([geo[0][:, None], geo[1], geo[2]])
                self._last_known[missing] = True
        done = which[self._last_known[which]]
        rows = self._last_rows[done]
        if len(done) == len(self._all):  # OpenSim answered for every muscle: no table needed
            return rows[:, 0].copy(), rows[:, 1:4].copy(), rows[:, 4:7].copy()
        lengths, arms, dirs = self._table(qc)
        lengths[done], arms[done], dirs[done] = rows[:, 0], rows[:, 1:4], rows[:, 4:7]
        return lengths, arms, dirs

    def _table(self, qc: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        g = self._interp.evaluate(qc)
        return g.lengths_m, g.moment_arms_m, g.directions

    def _opensim(self, qc: NDArray[np.float64], which: NDArray[np.intp]) -> tuple | None:
        """OpenSim's geometry of the muscles ``which`` at ``qc`` (nudged where its wrapping fails), or
        None (counted in :attr:`fallbacks`) when it keeps failing."""
        self.exact_calls += 1
        self.exact_muscles += len(which)
        geo = self._osim.valid_geometry(qc, self._median[which], self._rng, NUDGE_RAD, NUDGE_TRIES,
                                        evaluate=lambda q: self._forces.geometry(q, which))
        if geo is None:
            self.fallbacks += 1
        return geo

    def evaluate(self, q: ArrayLike) -> GeometrySample:
        """OpenSim's lengths [m], moment arms [m] and pull directions at pose ``q`` [rad] (clamped)."""
        qc, clamped = self.clamp(q)
        lengths, arms, dirs = self._exact(qc)
        return GeometrySample(lengths_m=lengths, moment_arms_m=arms, directions=dirs, clamped=clamped)

    def evaluate_many(self, poses: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Lengths (N, n), moment arms (N, n, 3), directions (N, n, 3) at poses (N, 3) [rad], one
        :meth:`evaluate` each (OpenSim has no batch evaluation)."""
        poses = np.atleast_2d(np.asarray(poses, dtype=float))
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError("poses must be an (N, 3) array of finite angles in rad")
        samples = [self.evaluate(q) for q in poses]
        return (np.array([g.lengths_m for g in samples]), np.array([g.moment_arms_m for g in samples]),
                np.array([g.directions for g in samples]))

    def packed(self, qc: list[float]) -> NDArray[np.float64]:
        """(n, 7) rows [length, moment arms (3), direction (3)] at a clamped pose (plain floats)."""
        lengths, arms, dirs = self._exact(np.asarray(qc, dtype=float))
        return np.hstack([lengths[:, None], arms, dirs])


__all__ = ["ROUGH_LIMITS", "OsimGeometry", "rough_muscles"]
