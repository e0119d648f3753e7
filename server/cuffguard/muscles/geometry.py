"""Runtime muscle geometry: multilinear interpolation of a :class:`GeometryTable` (pure numpy).

Why multilinear: the reference model's moment arms jump where a wrapping surface engages or lets
go (up to ~28 mm within a degree, see ECOSYSTEM-NOTES). Trilinear interpolation is a convex
combination of the 8 surrounding samples, so it reproduces every sampled pose exactly and can never
ring or overshoot the neighbouring samples' range across such a seam (cubic splines do). Poses
outside the table are clamped to its box and flagged (``clamped=True``). Units: q [rad], lengths
and moment arms [m], directions dimensionless (net pull on the arm per newton, ground frame).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.muscles.table import GeometryTable


@dataclass(frozen=True)
class GeometrySample:
    """Interpolated geometry at one pose."""

    lengths_m: NDArray[np.float64]  # (n,)
    moment_arms_m: NDArray[np.float64]  # (n, 3)
    directions: NDArray[np.float64]  # (n, 3)
    clamped: bool


class GeometrySource(Protocol):
    """What the RMR solver asks of a muscle geometry: :class:`MuscleGeometry` (the table, in
    sessions) or OpenSim's at the exact pose (``cuffguard.modeltools.osim_geometry.OsimGeometry``,
    the peer comparison). Units as :class:`GeometrySample`; poses [rad]."""

    table: GeometryTable
    names: tuple[str, ...]
    f_max_n: NDArray[np.float64]

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

    def clamp(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]: ...

    def clamp_fast(self, q: Any) -> tuple[list[float], bool]: ...

    def packed(self, qc: list[float]) -> NDArray[np.float64]: ...

    def evaluate(self, q: ArrayLike) -> GeometrySample: ...

    def evaluate_many(self, poses: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                       NDArray[np.float64]]: ...


class MuscleGeometry:
    """Interpolates lengths, moment arms and force directions anywhere in the table's box."""

    def __init__(self, table: GeometryTable) -> None:
        self.table = table
        self.names: tuple[str, ...] = table.names
        self.f_max_n: NDArray[np.float64] = np.asarray(table.f_max_n, dtype=float)
        self._axes = tuple(np.asarray(a, dtype=float) for a in table.axes)
        self._lo = table.lower
        self._hi = table.upper
        n = len(self.names)
        shape = table.grid_shape
        # One contiguous row of 7n values per grid pose: gathering 8 rows is the whole lookup.
        packed = np.concatenate(
            [np.asarray(table.lengths).reshape(*shape, n, 1),
             np.asarray(table.moment_arms), np.asarray(table.directions)], axis=-1)
        self._packed = np.ascontiguousarray(packed.reshape(-1, n * 7))
        self._strides = np.array([shape[1] * shape[2], shape[2], 1])
        self._corner_offsets = np.array(
            [(i * self._strides[0] + j * self._strides[1] + k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        self._corner_bits = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=bool)
        self._n = n
        # Plain floats for the per-call cell search (numpy scalar calls dominate at this size).
        self._lo_f = [float(a[0]) for a in self._axes]
        self._hi_f = [float(a[-1]) for a in self._axes]
        self._axes_l = [a.tolist() for a in self._axes]
        self._strides_l = [int(x) for x in self._strides]
        self._last_cell = [len(a) - 2 for a in self._axes_l]  # highest cell index per axis

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper pose limits [rad] of the table."""
        return self._lo.copy(), self._hi.copy()

    def clamp(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        """``q`` clipped to the table's box [rad] and whether clipping changed it."""
        q = np.asarray(q, dtype=float)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be 3 finite angles in rad, got {q!r}")
        qc = np.minimum(np.maximum(q, self._lo), self._hi)
        return qc, bool(np.any(qc != q))

    def cell_of(self, qc: list[float]) -> tuple[int, int, int]:
        """Indices of the table cell (grid shape − 1 per axis) holding a clamped pose [rad]."""
        i, j, k = (min(max(bisect_right(axis, x) - 1, 0), len(axis) - 2)
                   for axis, x in zip(self._axes_l, qc, strict=True))
        return i, j, k

    def _cell(self, qc: list[float]) -> tuple[int, list[float]]:
        idx = self.cell_of(qc)
        frac = [(qc[d] - self._axes_l[d][i]) / (self._axes_l[d][i + 1] - self._axes_l[d][i]) for d, i in enumerate(idx)]
        return sum(i * st for i, st in zip(idx, self._strides_l, strict=True)), frac

    def evaluate(self, q: ArrayLike) -> GeometrySample:
        """Geometry at pose ``q`` = (plane_elv, shoulder_elv, axial_rot) [rad]."""
        qc, clamped = self.clamp(q)
        base, (fx, fy, fz) = self._cell(qc.tolist())
        gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
        w = np.array([gx * gy * gz, gx * gy * fz, gx * fy * gz, gx * fy * fz,
                      fx * gy * gz, fx * gy * fz, fx * fy * gz, fx * fy * fz])
        row = w @ self._packed[base + self._corner_offsets]
        vals = row.reshape(self._n, 7)
        return GeometrySample(
            lengths_m=vals[:, 0].copy(), moment_arms_m=vals[:, 1:4].copy(),
            directions=vals[:, 4:7].copy(), clamped=clamped)

    def clamp_fast(self, q: Any) -> tuple[list[float], bool]:
        """:meth:`clamp` on plain floats (the 1 kHz step; numpy calls on 3-vectors cost µs each)."""
        try:
            x0, x1, x2 = map(float, q.tolist() if isinstance(q, np.ndarray) else q)
        except (TypeError, ValueError):
            raise ValueError(f"q must be 3 finite angles in rad, got {q!r}") from None
        if not (math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)):
            raise ValueError(f"q must be 3 finite angles in rad, got {q!r}")
        lo, hi = self._lo_f, self._hi_f
        qc = [min(max(x0, lo[0]), hi[0]), min(max(x1, lo[1]), hi[1]), min(max(x2, lo[2]), hi[2])]
        return qc, qc != [x0, x1, x2]

    def packed(self, qc: list[float]) -> NDArray[np.float64]:
        """Interpolated (n, 7) rows [length, moment arms (3), direction (3)] at a clamped pose given
        as plain floats (:meth:`clamp_fast`); the same convex combination as :meth:`evaluate`."""
        (a0, a1, a2), (x, y, z), (n0, n1, n2) = self._axes_l, qc, self._last_cell
        # _cell unrolled (the same cells and fractions; the loop costs more than the arithmetic).
        i = min(max(bisect_right(a0, x) - 1, 0), n0)
        j = min(max(bisect_right(a1, y) - 1, 0), n1)
        k = min(max(bisect_right(a2, z) - 1, 0), n2)
        fx = (x - a0[i]) / (a0[i + 1] - a0[i])
        fy = (y - a1[j]) / (a1[j + 1] - a1[j])
        fz = (z - a2[k]) / (a2[k + 1] - a2[k])
        base = i * self._strides_l[0] + j * self._strides_l[1] + k
        gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
        w = np.array([gx * gy * gz, gx * gy * fz, gx * fy * gz, gx * fy * fz,
                      fx * gy * gz, fx * gy * fz, fx * fy * gz, fx * fy * fz])
        # take + dot: fancy indexing and the @ operator cost several times more at this size.
        return w.dot(self._packed.take(self._corner_offsets + base, axis=0)).reshape(self._n, 7)

    def evaluate_many(self, poses: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Vectorised lengths (N, n), moment arms (N, n, 3), directions (N, n, 3) at poses (N, 3)."""
        poses = np.atleast_2d(np.asarray(poses, dtype=float))
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError("poses must be an (N, 3) array of finite angles in rad")
        qc = np.clip(poses, self._lo, self._hi)
        base = np.zeros(len(qc), dtype=np.int64)
        frac = np.empty_like(qc)
        for d, axis in enumerate(self._axes):
            i = np.clip(np.searchsorted(axis, qc[:, d], side="right") - 1, 0, len(axis) - 2)
            frac[:, d] = (qc[:, d] - axis[i]) / (axis[i + 1] - axis[i])
            base += i * self._strides[d]
        w = np.prod(np.where(self._corner_bits[None], frac[:, None, :], 1.0 - frac[:, None, :]), axis=2)
        rows = np.einsum("pc,pcv->pv", w, self._packed[base[:, None] + self._corner_offsets[None]])
        vals = rows.reshape(len(qc), self._n, 7)
        return vals[..., 0], vals[..., 1:4], vals[..., 4:7]
