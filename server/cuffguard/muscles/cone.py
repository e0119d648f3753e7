"""Glenohumeral stability cone and its polyhedral (pyramid) approximation.

Following the RMR solver of Belli et al. 2023 (PLOS ONE 18(11): e0295003, thesis ref. [21]): the
joint reaction force with which the humeral head presses on the glenoid must point into the
glenoid, i.e. lie within the cone with apex at the humeral head centre H, axis towards the glenoid
centre G and half-angle reaching the glenoid rim (by default the angle between G − H and E − H,
E the model's Glenoid_Edge marker). A circular cone is not linear in the force; the inscribed
pyramid with ``faces`` planes through H is (n_k · F ≥ 0), which keeps the RMR problem a QP and is
conservative (every force the pyramid admits the circular cone admits too).

``placement="mid"`` scales the pyramid so that its vertices lie outside and its faces' midlines
inside the circular cone by the same relative amount, (1 − cos(π/faces))/(1 + cos(π/faces)) of
tan(half-angle) (16 faces: ±0.97 %, ±0.18° at 19°): no bias on average, at the price of admitting
forces up to that much outside the circle between the faces. Measured against the circular cone
(the peer solver's c = (angle/max angle)² − 1 ≤ 0, solved exactly as a second-order cone) in
docs/validation.md. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class StabilityCone:
    """Cone axis (unit, ground), half-angle [rad] and the inward face normals (faces, 3)."""

    axis: Array
    half_angle_rad: float
    normals: Array
    #: Largest angle [rad] by which a force the pyramid admits can lie outside the circular cone
    #: (at a vertex; 0 for the inscribed pyramid).
    outside_rad: float = 0.0
    _axis_f: tuple[float, ...] = field(init=False, repr=False, compare=False, default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "_axis_f", tuple(float(v) for v in self.axis))

    def angle_to_axis(self, force: ArrayLike) -> float:
        """Angle [rad] between ``force`` and the cone axis (nan for a zero force)."""
        x, y, z = np.asarray(force, dtype=float).tolist()
        return self._angle_of(x, y, z)

    def _angle_of(self, x: float, y: float, z: float) -> float:
        norm = math.sqrt(x * x + y * y + z * z)
        if norm == 0.0 or not math.isfinite(norm):
            return float("nan")
        ax, ay, az = self._axis_f
        return math.acos(min(1.0, max(-1.0, (x * ax + y * ay + z * az) / norm)))

    def margin_rad(self, force: ArrayLike) -> float:
        """Half-angle minus the force's angle to the axis: positive inside the cone."""
        return self.half_angle_rad - self.angle_to_axis(force)

    def margin_of(self, x: float, y: float, z: float) -> float:
        """:meth:`margin_rad` of the force (x, y, z) given as plain floats (the per-frame path)."""
        return self.half_angle_rad - self._angle_of(x, y, z)


def cone_basis(axis: Array) -> tuple[Array, Array]:
    """Unit vectors u, w with (u, w, axis) orthonormal for a unit ``axis``: the azimuth reference of
    the pyramid's faces and of the circular cone's solvers (:mod:`~cuffguard.muscles.rmr_circular`,
    :mod:`~cuffguard.muscles.rmr_cuts`)."""
    # Plain floats: the circular solvers call this every frame, and np.cross costs ~10× more at this size.
    ax, ay, az = (float(v) for v in axis)
    ux, uy, uz = (0.0, az, -ay) if abs(ax) < 0.9 else (-az, 0.0, ax)  # axis × e_x, or axis × e_y
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / norm, uy / norm, uz / norm
    return np.array([ux, uy, uz]), np.array([ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux])


def stability_cone(head_center: ArrayLike, glenoid_center: ArrayLike, glenoid_edge: ArrayLike,
                   faces: int = 8, half_angle_rad: float | None = None, placement: str = "inscribed",
                   ) -> StabilityCone:
    """Build the cone from the three points [m, ground] (or an explicit half-angle); ``placement``
    "inscribed" (vertices on the circle) or "mid" (see the module docstring)."""
    if int(faces) != faces or faces < 3:
        raise ValueError(f"cone needs at least 3 faces, got {faces}")
    h, g, e = (np.asarray(x, dtype=float) for x in (head_center, glenoid_center, glenoid_edge))
    axis = g - h
    if np.linalg.norm(axis) == 0.0:
        raise ValueError("glenoid centre coincides with the humeral head centre")
    axis = axis / np.linalg.norm(axis)
    if half_angle_rad is None:
        rim = e - h
        half_angle_rad = float(np.arccos(np.clip(rim @ axis / np.linalg.norm(rim), -1.0, 1.0)))
    if not 0.0 < half_angle_rad < np.pi / 2:
        raise ValueError(f"cone half-angle must lie in (0, pi/2), got {half_angle_rad}")
    if placement not in ("inscribed", "mid"):
        raise ValueError(f"placement must be 'inscribed' or 'mid', got {placement!r}")
    u, w = cone_basis(axis)
    phi = 2.0 * np.pi * np.arange(faces) / faces
    tan_v = math.tan(half_angle_rad)
    if placement == "mid":
        tan_v *= 2.0 / (1.0 + math.cos(math.pi / faces))
    edges = axis[None] + tan_v * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w)
    normals = np.cross(edges, np.roll(edges, -1, axis=0))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals *= np.sign(normals @ axis)[:, None]  # inward: the axis itself must satisfy n·F ≥ 0
    outside = math.atan(tan_v) - float(half_angle_rad)
    return StabilityCone(axis=axis, half_angle_rad=float(half_angle_rad), normals=normals, outside_rad=outside)
