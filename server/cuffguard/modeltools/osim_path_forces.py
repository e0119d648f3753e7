"""OpenSim's muscle geometry at a pose without ``computeMomentArm`` (edge; needs the opensim extra).

``GeometryPath.computeMomentArm`` (OpenSim's MomentArmSolver) applies one newton of tension along
the path with ``GeometryPath::addInEquivalentForces`` and maps those body forces to generalized
forces (f = Jᵀ F, plus the work of MovingPathPoints, whose location is a function of a
coordinate). The peer solver's muscle torques come from the same ``addInEquivalentForces`` (OpenSim
applies the muscle forces it overrides), so those moment arms, not −dL/dq, are what it sees.
:class:`PathForces` evaluates that sum directly from the current path (one OpenSim path update per
pose instead of 3 × n moment-arm solves: ≈ 3 ms instead of ≈ 17 ms for the reference model):

- each segment whose end points sit on different bodies pulls each end towards the other with unit
  force, along the segment's direction in ground (``getLocationInGround``);
- OpenSim applies that force at ``X_GF · getLocation`` (the point's location mapped by its parent
  frame's transform). For a PathWrapPoint that is not the point ``getLocationInGround`` reports (in
  the reference model up to ≈ 17 mm apart on the subscapularis wraps), so a moment arm built from
  ground locations alone misses ``computeMomentArm`` by up to 21 mm; ours follow OpenSim;
- for the glenohumeral coordinate j the generalized force of a force f at point p of an arm body is
  ((p − c) × f) · ω_j with c the joint centre and ω_j the arm's angular velocity per unit q̇_j: the
  joint is three sequential body-fixed rotations, ω_0 = R_p a_0, ω_1 = R_p R_0 a_1,
  ω_2 = R_p R_0 R_1 a_2 (R_p the parent frame's rotation in ground, a_j the joint's unit axes,
  R_j = rotation about a_j by q_j);
- a MovingPathPoint at a segment's end adds (dp/dq)ᵀ f to its coordinate (OpenSim's own term).

Valid for models where nothing else couples to the glenohumeral coordinates (scapula and clavicle
locked, as in the reference model; checked at construction); ``tests/muscles/test_osim_path_forces.py``
checks it against ``computeMomentArm``.
Units: q [rad], lengths and moment arms [m], directions [-] (as :meth:`OsimShoulder.geometry`).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence

import numpy as np

from cuffguard.modeltools.osim_sampler import ARM_SEGMENTS, OsimShoulder, _rot, _vec, osim_custom_axes
from cuffguard.muscles.table import COORDINATES


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a × b of two (m, 3) arrays (np.cross's axis handling costs more than the sum)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit ``axis`` by ``angle`` [rad] (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _moving_points(path, osim) -> dict[str, int]:
    """A path's MovingPathPoints: name -> column of the glenohumeral coordinate their location follows."""
    pps = path.getPathPointSet()
    moving = {}
    for k in range(pps.getSize()):
        mp = osim.MovingPathPoint.safeDownCast(pps.get(k))
        if mp is None:
            continue
        coords = {mp.getXCoordinate().getName(), mp.getYCoordinate().getName(), mp.getZCoordinate().getName()}
        if len(coords) != 1 or not coords <= set(COORDINATES):
            raise ValueError(f"{mp.getName()}: moving path points must follow one glenohumeral coordinate")
        if mp.getParentFrame().getName() in ARM_SEGMENTS:
            raise ValueError(f"{mp.getName()}: moving path points on the arm are not supported")
        moving[mp.getName()] = COORDINATES.index(coords.pop())
    return moving


class PathForces:
    """Lengths, moment arms and arm pull directions of every muscle of an :class:`OsimShoulder`."""

    def __init__(self, shoulder: OsimShoulder) -> None:
        self.shoulder = shoulder
        osim = shoulder.osim
        cs = shoulder.model.getCoordinateSet()
        free = [cs.get(k).getName() for k in range(cs.getSize()) if not cs.get(k).getLocked(shoulder.state)]
        if sorted(free) != sorted(COORDINATES):
            raise ValueError(f"needs every coordinate but {COORDINATES} locked; free: {free}")
        shoulder.set_pose([0.0, 0.0, 0.0])
        parent = shoulder.joint.getParentFrame().getTransformInGround(shoulder.state)
        self._centre = _vec(parent.p())
        self._parent_rot = _rot(parent.R())
        self._axes = osim_custom_axes(shoulder.joint, osim)
        self._moving = [_moving_points(path, osim) for path in shoulder.paths]
        self._moving_cast = osim.MovingPathPoint.safeDownCast
        bodies = shoulder.model.getBodySet()
        self._humerus = bodies.get("humerus")
        state = shoulder.state
        # Arm bodies ride rigidly on the humerus (elbow locked): their frames in the humerus frame.
        in_humerus = [bodies.get(name).findTransformBetween(state, self._humerus) for name in ARM_SEGMENTS]
        self._arm_index = {name: k for k, name in enumerate(ARM_SEGMENTS)}
        self._hb_rot = np.array([_rot(x.R()) for x in in_humerus])
        self._hb_origin = np.array([_vec(x.p()) for x in in_humerus])
        # The other bodies do not move with the glenohumeral coordinates (scapula locked).
        self._fixed_rot = {bodies.get(k).getName(): _rot(bodies.get(k).getTransformInGround(state).R())
                           for k in range(bodies.getSize()) if bodies.get(k).getName() not in ARM_SEGMENTS}
        self._sim = importlib.import_module("opensim._simulation")
        self._name_of = importlib.import_module("opensim._common").OpenSimObject_getName
        self._to_numpy = importlib.import_module("opensim._simbody").Vec3__to_numpy

    def _omegas(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """ω_j [rad/s per rad/s] of the arm in ground, rows j (see the module docstring)."""
        a = self._axes
        r0 = _axis_rotation(a[0], float(q[0]))
        r01 = r0 @ _axis_rotation(a[1], float(q[1]))
        return np.stack([a[0], r0 @ a[1], r01 @ a[2]]) @ self._parent_rot.T

    def geometry(self, q: Sequence[float] | np.ndarray, muscles: Sequence[int] | np.ndarray | None = None,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lengths (m,) [m], moment arms (m, 3) [m] and arm pull directions (m, 3) at pose ``q`` [rad]
        of ``muscles`` (indices; default all n). OpenSim computes only the paths asked for."""
        sh = self.shoulder
        sh.set_pose(q)
        s = sh.state
        which = range(len(sh.paths)) if muscles is None else [int(i) for i in muscles]
        n = len(which)
        lengths, segments, moving = self._segments(s, which)
        extra = np.zeros((n, 3))
        if not segments:
            return lengths, extra, np.zeros((n, 3))
        # One-hot (n, segments): sums per muscle as one product (np.add.at costs more at this size).
        owner = np.arange(n)[:, None] == np.array([g[0] for g in segments])[None, :]
        start = np.array([g[1] for g in segments])
        u = np.array([g[2] for g in segments]) - start
        u /= np.sqrt(np.einsum("ij,ij->i", u, u))[:, None]
        # Arm side: +1 where the segment leaves the arm, -1 where it arrives on it, 0 if neither.
        side = np.array([g[3] for g in segments], dtype=float)
        dirs = owner @ (side[:, None] * u)
        x = self._humerus.getTransformInGround(s)
        rot, origin = _rot(x.R()), _vec(x.p())
        # Every arm body's frame in ground, stacked: rotation (b, 3, 3) and origin (b, 3).
        rot_gb = rot @ self._hb_rot
        origin_gb = origin + self._hb_origin @ rot.T
        lever = np.zeros_like(u)  # Σ sign · (applied point − joint centre) over a segment's arm-side ends
        for ends, sign in ((4, 1.0), (5, -1.0)):
            rows = [k for k, g in enumerate(segments) if g[ends] is not None]
            if rows:
                body = [self._arm_index[segments[k][ends][0]] for k in rows]
                loc = np.array([segments[k][ends][1] for k in rows])
                applied = origin_gb[body] + np.einsum("mij,mj->mi", rot_gb[body], loc)
                lever[rows] += sign * (applied - self._centre)
        torque = owner @ _cross(lever, u)
        for k, col, dpdq in moving:
            extra[segments[k][0], col] += dpdq @ u[k]
        return lengths, torque @ self._omegas(q).T + extra, dirs

    def _segments(self, s, which: Sequence[int]) -> tuple[np.ndarray, list, list]:
        """Lengths (m,) of the muscles ``which``, every segment between two bodies of their paths as
        (row in ``which``, start in ground, end in ground,
        arm side (+1 leaves the arm, −1 arrives, 0 neither), arm start (body, local location) or None,
        arm end or None), and the moving-point terms (segment, coordinate column, signed dp/dq)."""
        # SWIG's flat functions: the Python wrapper methods cost as much as the calls (~100 per pose).
        sim, to_np = self._sim, self._to_numpy
        path_length, current, get, size = (sim.GeometryPath_getLength, sim.GeometryPath_getCurrentPath,
                                           sim.ArrayPathPoint_get, sim.ArrayPathPoint_getSize)
        body_of, in_ground, local = (sim.AbstractPathPoint_getBodyName, sim.Point_getLocationInGround,
                                     sim.AbstractPathPoint_getLocation)
        arm = self._arm_index
        lengths = np.empty(len(which))
        segments: list = []
        moving: list = []
        paths = self.shoulder.paths
        for row, i in enumerate(which):
            path = paths[i]
            lengths[row] = path_length(path, s)
            pts = current(path, s)
            points = [get(pts, k) for k in range(size(pts))]
            names = [body_of(p) for p in points]
            for k in range(len(points) - 1):
                na, nb = names[k], names[k + 1]
                if na == nb:
                    continue
                a_arm, b_arm = na in arm, nb in arm
                segments.append((row, to_np(in_ground(points[k], s), 3), to_np(in_ground(points[k + 1], s), 3),
                                 (1 if a_arm else -1) if a_arm != b_arm else 0,
                                 (na, to_np(local(points[k], s), 3)) if a_arm else None,
                                 (nb, to_np(local(points[k + 1], s), 3)) if b_arm else None))
                if self._moving[i]:
                    moving.extend(self._moving_terms(i, len(segments) - 1, points[k], points[k + 1], na, nb, s))
        return lengths, segments, moving

    def _moving_terms(self, i: int, seg: int, pa, pb, na: str, nb: str, s) -> list:
        """(segment, column, dp/dq in ground, signed for the segment's end) of its MovingPathPoints."""
        out = []
        for point, body, sign in ((pa, na, 1.0), (pb, nb, -1.0)):
            col = self._moving[i].get(self._name_of(point))
            if col is not None:  # on a body that does not move with the arm: its cached rotation
                dpdq = self._fixed_rot[body] @ _vec(self._moving_cast(point).getdPointdQ(s))
                out.append((seg, col, sign * dpdq))
        return out


__all__ = ["PathForces"]
