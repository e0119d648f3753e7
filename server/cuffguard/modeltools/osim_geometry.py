"""Muscle geometry evaluated by OpenSim at the exact pose: the peer-matching geometry (edge).

:class:`~cuffguard.muscles.geometry.MuscleGeometry` interpolates a 5° table, which smooths each
wrapping seam of the reference model (a wrap surface engaging, or the path jumping to the other
side of a wrap object: up to ~30 mm of moment arm within a degree) over one grid cell. The peer
solver evaluates OpenSim's path at the pose itself and so sees the seam as the discontinuity it is.
:class:`OsimGeometry` offers the same interface as ``MuscleGeometry`` (so an
:class:`~cuffguard.muscles.rmr.RMRSolver` takes either) with OpenSim's own lengths, moment arms and
pull directions (:meth:`OsimShoulder.geometry`, the sampler the table is built from) at every call.
It costs ≈ 15 ms per pose, so it serves comparisons (``cuffguard muscles compare-peer --geometry
opensim``), never the 1 kHz path. With ``where="seams"`` (``--geometry hybrid``) OpenSim is asked
only in the table cells next to a seam (:func:`seam_cells`) and the table answers elsewhere, where
it agrees with OpenSim to hundredths of a millimetre (docs/validation.md): the same answers at most
of the cost of the table. Needs the optional ``opensim`` extra and the reference model.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.modeltools.osim_sampler import OsimShoulder
from cuffguard.muscles.geometry import GeometrySample, MuscleGeometry
from cuffguard.muscles.table import GeometryTable

#: A table node is next to a seam when a moment arm's second difference along an axis exceeds this
#: [m]. Away from seams they stay below ≈ 0.6 mm per 5° step (median); seams give 5–80 mm.
SEAM_SECOND_DIFFERENCE_M = 2e-3
WHERE = ("everywhere", "seams")

#: Nudges tried [rad] when OpenSim's wrapping fails at a pose (as the table builder does).
NUDGE_RAD = 1e-3
NUDGE_TRIES = 5


def seam_cells(table: GeometryTable, threshold_m: float = SEAM_SECOND_DIFFERENCE_M) -> NDArray[np.bool_]:
    """Cells (grid shape − 1 per axis) with a corner node where any muscle's moment arm has a second
    difference above ``threshold_m`` along any axis: where interpolation may smooth a seam."""
    arms = np.asarray(table.moment_arms)
    shape = arms.shape[:3]
    node = np.zeros(shape, dtype=bool)
    for d in range(3):
        second = np.abs(np.diff(arms, n=2, axis=d)).max(axis=(-1, -2))
        inner = [slice(None)] * 3
        inner[d] = slice(1, -1)
        node[tuple(inner)] |= second > threshold_m
    cells = np.zeros(tuple(s - 1 for s in shape), dtype=bool)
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
    is used and :attr:`fallbacks` counts it. ``where``: "everywhere" (OpenSim at every pose) or
    "seams" (OpenSim only inside :func:`seam_cells`; :attr:`exact_calls` counts).
    """

    def __init__(self, table: GeometryTable, osim_path: str | os.PathLike, where: str = "everywhere") -> None:
        if where not in WHERE:
            raise ValueError(f"where must be one of {WHERE}, got {where!r}")
        self.table = table
        self.where = where
        self._seams = seam_cells(table) if where == "seams" else None
        self._interp = MuscleGeometry(table)
        self._osim = OsimShoulder(osim_path)
        if tuple(self._osim.names) != tuple(table.names):
            raise ValueError("the model's muscles differ from the table's (names or order)")
        self.names: tuple[str, ...] = table.names
        self.f_max_n: NDArray[np.float64] = self._interp.f_max_n
        self._median = np.median(np.asarray(table.lengths).reshape(-1, len(self.names)), axis=0)
        self._rng = np.random.default_rng(1)
        self.fallbacks = 0
        self.exact_calls = 0

    def _needs_exact(self, qc: NDArray[np.float64]) -> bool:
        if self._seams is None:
            return True
        return bool(self._seams[self._interp.cell_of(qc.tolist())])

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
        if not self._needs_exact(qc):
            g = self._interp.evaluate(qc)
            return g.lengths_m, g.moment_arms_m, g.directions
        self.exact_calls += 1
        geo = self._osim.valid_geometry(qc, self._median, self._rng, NUDGE_RAD, NUDGE_TRIES)
        if geo is not None:
            return geo
        self.fallbacks += 1
        g = self._interp.evaluate(qc)
        return g.lengths_m, g.moment_arms_m, g.directions

    def evaluate(self, q: ArrayLike) -> GeometrySample:
        """OpenSim's lengths [m], moment arms [m] and pull directions at pose ``q`` [rad] (clamped)."""
        qc, clamped = self.clamp(q)
        lengths, arms, dirs = self._exact(qc)
        return GeometrySample(lengths_m=lengths, moment_arms_m=arms, directions=dirs, clamped=clamped)

    def packed(self, qc: list[float]) -> NDArray[np.float64]:
        """(n, 7) rows [length, moment arms (3), direction (3)] at a clamped pose (plain floats)."""
        lengths, arms, dirs = self._exact(np.asarray(qc, dtype=float))
        return np.hstack([lengths[:, None], arms, dirs])


__all__ = ["OsimGeometry", "seam_cells"]
