"""Pure geometry of the 3D view: where every primitive goes, in the patient's shoulder frame P.

Frames and conventions: P is the thorax frame translated to the glenohumeral (GH) centre — x anterior,
y up, z to the right (lateral for a right arm), the axes of the shoulder model's ground/thorax. Session
poses are the model's coordinates q = (plane_elv, shoulder_elv, axial_rot) [rad]; the humerus
orientation is R_PH = :func:`cuffguard.biomech.model_angles.model_q_to_humerus_rotation` (q) (the one
conversion, also used by ``robot_angles.angles_to_flange``); the elbow centre is GH + R_PH·(0, −L_ua, 0)
and, with the elbow flexed 90° in the brace, the forearm and hand point along H's x axis. A left arm
(non-robot sessions) is drawn mirrored in the sagittal plane (z → −z). For robot sessions the robot base
B is placed by the set-up's R_BP, p_BP (P in B), and the iiwa's joint frames come from its published
modified D-H kinematics (:mod:`cuffguard.robotsim.iiwa`). viser's world is z-up: the scene root rotates
P (y-up) into it with world = (x_P, −z_P, y_P). Units: metres, radians, newtons.

Thorax proportions are for display only (not anthropometry): height 1.6·L_ua, width 1.3·L_ua,
depth 0.7·L_ua, its top at the shoulder.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech import robot_angles as ra
from cuffguard.biomech.model_angles import REFERENCE_FRAME, model_q_to_humerus_rotation
from cuffguard.robotsim import iiwa, ik_srs

Array = NDArray[np.float64]

#: Rotation P → viser world (z up): world = (x_P, −z_P, y_P).
R_WORLD_P = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
_MIRROR = np.diag([1.0, 1.0, -1.0])
#: Colours (RGB 0..255): allowed cells purple (thesis game: purple = good), bad cells near black.
ALLOWED_LOW, ALLOWED_HIGH, BAD = np.array([205, 180, 245]), np.array([110, 30, 170]), np.array([45, 45, 50])
#: Radial spacing between drawn grid layers [m] (display only).
LAYER_STEP_M = 0.025
#: IK start for posing the robot from stored shoulder angles (elbow-up, away from the limits) [rad].
_IK_START = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])
#: Length of a drawn muscle line of action from the humeral head [m] (display only).
MUSCLE_LINE_M = 0.12


_DEFAULT_BRACE = ra.BraceGeometry()


@dataclass(frozen=True)
class RobotSetup:
    """Where the robot stands relative to the patient — P in B (rotation, GH position [m]) — and the
    brace/elbow frame E in the flange frame (the fields of :class:`~cuffguard.biomech.robot_angles.BraceGeometry`)."""

    shoulder_rot: tuple = ra.DEFAULT_SHOULDER_ROT
    shoulder_pos: tuple = ra.DEFAULT_SHOULDER_POS
    brace_in_flange_rot: tuple = _DEFAULT_BRACE.brace_in_flange_rot
    brace_in_flange_pos: tuple = _DEFAULT_BRACE.brace_in_flange_pos

    def __post_init__(self) -> None:
        for name in ("shoulder_rot", "brace_in_flange_rot"):
            r = np.asarray(getattr(self, name), dtype=float)
            if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
                raise ValueError(f"RobotSetup.{name} must be a rotation matrix, got {getattr(self, name)!r}")
        for name in ("shoulder_pos", "brace_in_flange_pos"):
            p = np.asarray(getattr(self, name), dtype=float)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise ValueError(f"RobotSetup.{name} must be 3 finite numbers [m], got {getattr(self, name)!r}")

    def brace_geometry(self, humerus_m: float) -> ra.BraceGeometry:
        return ra.BraceGeometry(shoulder_rot=self.shoulder_rot, shoulder_pos=self.shoulder_pos, humerus_m=humerus_m,
                                brace_in_flange_rot=self.brace_in_flange_rot,
                                brace_in_flange_pos=self.brace_in_flange_pos)


@dataclass(frozen=True)
class SceneGeometry:
    """Segment lengths [m] and side of the patient, and the robot set-up for robot sessions."""

    upper_arm_m: float = 0.2817
    forearm_m: float = 0.27
    hand_m: float = 0.19
    side: str = "right"
    robot: RobotSetup | None = None

    def __post_init__(self) -> None:
        for name in ("upper_arm_m", "forearm_m", "hand_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and 0.02 <= v <= 1.0):
                raise ValueError(f"SceneGeometry.{name} must be in [0.02, 1] m, got {v!r}")
        if self.side not in ("right", "left"):
            raise ValueError(f"SceneGeometry.side must be 'right' or 'left', got {self.side!r}")

    @property
    def mirrored(self) -> bool:
        return self.side == "left" and self.robot is None


@dataclass(frozen=True)
class ArmPose:
    """The posed arm in P: humerus orientation and the points GH, elbow, wrist, hand tip [m]."""

    rotation: Array
    shoulder: Array
    elbow: Array
    wrist: Array
    hand: Array


def arm_pose(pose_rad: ArrayLike, geom: SceneGeometry) -> ArmPose:
    """Forward kinematics of the drawn arm at model coordinates (plane_elv, shoulder_elv, axial_rot) [rad]."""
    r = model_q_to_humerus_rotation(pose_rad)
    elbow = r @ np.array([0.0, -geom.upper_arm_m, 0.0])
    wrist = elbow + r @ np.array([geom.forearm_m, 0.0, 0.0])
    hand = wrist + r @ np.array([geom.hand_m, 0.0, 0.0])
    if geom.mirrored:
        r = _MIRROR @ r @ _MIRROR
        elbow, wrist, hand = _MIRROR @ elbow, _MIRROR @ wrist, _MIRROR @ hand
    return ArmPose(r, np.zeros(3), elbow, wrist, hand)


def arm_local_points(geom: SceneGeometry) -> ArmPose:
    """The arm's points in the humerus frame H (rotation = identity): GH at the origin, the elbow at
    (0, −L_ua, 0), wrist and hand tip along x. ``arm_pose(q).rotation @ local == arm_pose(q)`` points (the
    mirrored left arm included: its rotation is mirrored, its local points are not)."""
    elbow = np.array([0.0, -geom.upper_arm_m, 0.0])
    wrist = elbow + np.array([geom.forearm_m, 0.0, 0.0])
    return ArmPose(np.eye(3), np.zeros(3), elbow, wrist, wrist + np.array([geom.hand_m, 0.0, 0.0]))


def thorax_box(geom: SceneGeometry) -> tuple[Array, Array]:
    """(dimensions (x, y, z) [m], centre in P) of the thorax box, medial to and below the shoulder."""
    lua = geom.upper_arm_m
    dims = np.array([0.7 * lua, 1.6 * lua, 1.3 * lua])
    medial = -1.0 if not geom.mirrored else 1.0
    centre = np.array([-0.1 * lua, -0.5 * dims[1] + 0.05 * lua, medial * (0.5 * dims[2] + 0.12 * lua)])
    return dims, centre


def quat_z_to(direction: ArrayLike) -> Array:
    """Unit quaternion (w, x, y, z) rotating +z onto ``direction`` (shortest arc)."""
    d = np.asarray(direction, dtype=float)
    n = float(np.linalg.norm(d))
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"direction must be a non-zero finite 3-vector, got {direction!r}")
    d = d / n
    side = float(d[0] * d[0] + d[1] * d[1])
    # 1 + z·d, without the cancellation near −z: 1 + d_z = (d_x² + d_y²) / (1 − d_z) on the unit sphere.
    w = 1.0 + d[2] if d[2] >= 0.0 else side / (1.0 - d[2])
    if side == 0.0 and d[2] < 0.0:  # exactly antiparallel: any half turn, about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([w, -d[1], d[0], 0.0])  # (1 + z·d, z × d)
    return q / np.linalg.norm(q)


def segment(a: ArrayLike, b: ArrayLike) -> tuple[Array, Array, float]:
    """(wxyz, centre, length) that place a z-axis cylinder centred at the origin between points a and b."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b - a))
    wxyz = quat_z_to(b - a) if length > 1e-9 else np.array([1.0, 0.0, 0.0, 0.0])
    return wxyz, 0.5 * (a + b), length


#: Links drawn between RobotKinematics.points: base→shoulder (J1/J2), →elbow (J3/J4), →wrist (J5–J7),
#: →flange, →brace (F/T sensor + brace).
ROBOT_LINKS: tuple[tuple[int, int], ...] = ((0, 1), (1, 3), (3, 5), (5, 8), (8, 9))


class RobotKinematics:
    """Joint origins, flange and brace of the iiwa in P for a set-up (pinocchio FK of the D-H model)."""

    def __init__(self, setup: RobotSetup) -> None:
        self.setup = setup
        self._robot = iiwa.build(None)  # kinematics only
        self._brace = pin.SE3(np.asarray(setup.brace_in_flange_rot, dtype=float),
                              np.asarray(setup.brace_in_flange_pos, dtype=float))
        r_bp = np.asarray(setup.shoulder_rot, dtype=float)
        self._r_pb = r_bp.T
        self._p_pb = -r_bp.T @ np.asarray(setup.shoulder_pos, dtype=float)

    def base_pose(self) -> tuple[Array, Array]:
        """Rotation R_PB and position of the robot base in P."""
        return self._r_pb, self._p_pb

    def points(self, joints_rad: ArrayLike) -> Array:
        """(10, 3) positions in P: base, joints 1–7 origins (at their D-H frames), flange, brace (elbow).

        Joint pairs 1/2, 3/4 and 5/6/7 share their D-H origins; :data:`ROBOT_LINKS` lists the
        point pairs drawn as links."""
        q = np.asarray(joints_rad, dtype=float)
        if q.shape != (iiwa.N_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joints_rad must be {iiwa.N_JOINTS} finite numbers, got {joints_rad!r}")
        model, data = self._robot.model, self._robot.data
        pin.framesForwardKinematics(model, data, q)
        pts = [np.zeros(3)] + [np.array(data.oMi[j].translation) for j in range(1, model.njoints)]
        flange = data.oMf[self._robot.flange]
        pts += [np.array(flange.translation), np.array((flange * self._brace).translation)]
        return np.stack(pts) @ self._r_pb.T + self._p_pb

    def joints_for_pose(self, pose_rad: ArrayLike, humerus_m: float, q0: ArrayLike | None = None) -> Array:
        """Joint angles that put the brace at shoulder angles ``pose_rad`` (for stored samples without joints)."""
        target7 = ra.angles_to_flange(pose_rad, self.setup.brace_geometry(humerus_m))
        p, (w, x, y, z) = target7[:3], target7[3:]
        target = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), p)
        start = _IK_START if q0 is None else np.asarray(q0, dtype=float)
        q, err = iiwa.solve_ik(self._robot, target, start, frame=self._robot.flange, iters=100)
        if err > 1e-3:  # a start the local IK cannot get from (mounts unlike the lab's): the closed form
            near = self._closed_form_start(target, None if q0 is None else start)
            if near is not None:
                q2, err2 = iiwa.solve_ik(self._robot, target, near, frame=self._robot.flange, iters=100)
                q = q2 if err2 < err else q
        return q

    @staticmethod
    def _closed_form_start(flange: pin.SE3, q0: Array | None) -> Array | None:
        """Of the closed-form solutions (:mod:`ik_srs`) for a flange pose inside the joint limits, the one
        nearest ``q0`` (or, without one, nearest mid-range); None if there is none."""
        cand = ik_srs.tip_ik(np.asarray(flange.rotation)[None], np.asarray(flange.translation)[None],
                             ik_srs.FLANGE_IN_7, 72)[0]
        inside = ik_srs.inside_limits(cand)
        if not inside.any():
            return None
        ref = np.zeros(iiwa.N_JOINTS) if q0 is None else q0
        cost = np.sum(((cand[inside] - ref) / iiwa.Q_LIMIT) ** 2, axis=1)
        return cand[inside][int(np.argmin(cost))]


def layer_radius(layer: int, highlight: int, geom: SceneGeometry) -> float:
    """Radius [m] at which grid layer ``layer`` is drawn: the highlighted one at the elbow (L_ua)."""
    return geom.upper_arm_m + LAYER_STEP_M * (layer - highlight)


def cell_colours(allowed: ArrayLike, intensity: ArrayLike, dim: float = 0.0) -> NDArray[np.uint8]:
    """RGB per cell: allowed → lavender…purple by intensity (0..1), bad → near black; ``dim`` ∈ [0, 1]
    blends towards mid grey (for layers other than the highlighted one)."""
    a = np.asarray(allowed, dtype=bool).ravel()
    t = np.clip(np.asarray(intensity, dtype=float).ravel(), 0.0, 1.0)[:, None]
    rgb = np.where(a[:, None], ALLOWED_LOW + t * (ALLOWED_HIGH - ALLOWED_LOW), BAD)
    rgb = (1.0 - dim) * rgb + dim * np.array([150.0, 150.0, 155.0])
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def _rotate_about(axis: Array, angles: Array, v: Array) -> Array:
    """Rodrigues: vectors v (N, 3) rotated about a unit ``axis`` by ``angles`` (N,) [rad]."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return v * c + np.cross(axis, v) * s + np.outer(v @ axis, axis) * (1.0 - c)


def humerus_directions(plane_elv: ArrayLike, shoulder_elv: ArrayLike, axial_rot: float) -> Array:
    """Unit vectors GH → elbow in P, R_PH(q)·(0, −1, 0), for poses (pe_i, se_i, axial_rot) — vectorised
    :func:`~cuffguard.biomech.model_angles.model_q_to_humerus_rotation`."""
    pe, se = np.asarray(plane_elv, dtype=float).ravel(), np.asarray(shoulder_elv, dtype=float).ravel()
    a1, a2, a3 = (np.asarray(a, dtype=float) for a in REFERENCE_FRAME.axes)
    v = np.tile(_rotate_about(a3, np.array([float(axial_rot)]), np.array([[0.0, -1.0, 0.0]])), (len(pe), 1))
    v = _rotate_about(a1, pe, _rotate_about(a2, se, v))
    return v @ np.asarray(REFERENCE_FRAME.parent_rotation, dtype=float).T


def board_points(board: Mapping, radius_m: float, geom: SceneGeometry, layer: int | None = None) -> Array:
    """(n_se·n_pe, 3) points in P of a board slice: where the elbow is at each cell's pose, scaled to
    ``radius_m`` from GH (the cell's axial rotation is that of ``layer``, default ``board["layer"]``).

    Row-major like ``board["allowed"]`` (rows = shoulder elevation, columns = plane of elevation).
    """
    pe = np.asarray(board["plane_elv_rad"], dtype=float)
    se = np.asarray(board["shoulder_elv_rad"], dtype=float)
    ar_axis = board.get("axial_rot_rad") or [0.0]
    k = int(board.get("layer") or 0) if layer is None else layer
    ar = float(ar_axis[min(max(k, 0), len(ar_axis) - 1)])
    pe_g, se_g = np.meshgrid(pe, se, indexing="xy")
    pts = radius_m * humerus_directions(pe_g, se_g, ar)
    return pts @ _MIRROR if geom.mirrored else pts


def check_board(board: Mapping) -> None:
    """ValueError unless ``board`` has consistent axes and (n_se, n_pe) allowed/intensity arrays."""
    try:
        n_pe, n_se = len(board["plane_elv_rad"]), len(board["shoulder_elv_rad"])
        shapes = {np.shape(board["allowed"]), np.shape(board["intensity"])}
    except (KeyError, TypeError) as exc:
        raise ValueError(f"board message lacks a field: {exc}") from exc
    if shapes != {(n_se, n_pe)}:
        raise ValueError(f"board arrays must be (n_se={n_se}, n_pe={n_pe}), got {sorted(shapes)}")


def grid_cloud(boards: Mapping[int, Mapping], highlight: int, geom: SceneGeometry,
               show_all: bool = True) -> tuple[Array, NDArray[np.uint8]]:
    """Point cloud of the known board slices (layer → board): the highlighted layer in full colour at
    the elbow radius, the others dimmed on shells LAYER_STEP_M apart (only when ``show_all``)."""
    pts, cols = [], []
    for layer, board in sorted(boards.items()):
        if layer != highlight and not show_all:
            continue
        pts.append(board_points(board, layer_radius(layer, highlight, geom), geom))
        cols.append(cell_colours(board["allowed"], board["intensity"], dim=0.0 if layer == highlight else 0.6))
    if not pts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint8)
    return np.concatenate(pts), np.concatenate(cols)


def fatigue_colour(value: float, target: float | None = None) -> tuple[int, int, int]:
    """Green (fresh) → amber (at half the target) → red (at or past the target, default target 1)."""
    t = 1.0 if not target or target <= 0 else float(target)
    x = float(np.clip(value / t, 0.0, 1.0)) if np.isfinite(value) else 1.0
    green, amber, red = np.array([40, 170, 80]), np.array([235, 170, 30]), np.array([210, 40, 40])
    rgb = green + 2 * x * (amber - green) if x < 0.5 else amber + (2 * x - 1) * (red - amber)
    return tuple(round(float(c)) for c in rgb)  # type: ignore[return-value]


def force_arrow(elbow: ArrayLike, force_n: ArrayLike | None, m_per_n: float = 0.004) -> Array | None:
    """(1, 2, 3) arrow from the elbow along the force on the arm [N] (P axes), or None if absent/tiny."""
    if force_n is None:
        return None
    f = np.asarray(force_n, dtype=float)
    if f.shape != (3,) or not np.all(np.isfinite(f)) or float(np.linalg.norm(f)) < 0.5:
        return None
    e = np.asarray(elbow, dtype=float)
    return np.stack([e, e + m_per_n * f])[None]


def to_world(points: ArrayLike) -> Array:
    """Points (…, 3) in P → viser world (for tests and bounds; the scene root applies it itself)."""
    return np.asarray(points, dtype=float) @ R_WORLD_P.T


class Trail:
    """The recent path of the elbow: a ring of at most ``n`` points [m, P] → line segments."""

    def __init__(self, n: int = 300) -> None:
        if n < 2:
            raise ValueError("a trail needs at least 2 points")
        self._pts = np.zeros((n, 3))
        self._count = 0
        self._head = 0

    def clear(self) -> None:
        self._count = self._head = 0

    def push(self, point: ArrayLike, min_step_m: float = 0.002) -> bool:
        """Append a point unless it is within ``min_step_m`` of the last one; True if appended."""
        p = np.asarray(point, dtype=float)
        if self._count and float(np.linalg.norm(p - self._pts[(self._head - 1) % len(self._pts)])) < min_step_m:
            return False
        self._pts[self._head] = p
        self._head = (self._head + 1) % len(self._pts)
        self._count = min(self._count + 1, len(self._pts))
        return True

    def extend(self, points: Sequence[ArrayLike]) -> None:
        for p in points:
            self.push(p)

    def points(self) -> Array:
        n = len(self._pts)
        idx = (self._head - self._count + np.arange(self._count)) % n
        return self._pts[idx]

    def padded_segments(self) -> Array:
        """(n − 1, 2, 3) segments, always the same count (so colours are sent once): the unfilled part
        of the ring collapses onto the oldest point (zero-length segments draw nothing)."""
        p = self.points()
        n = len(self._pts)
        if not len(p):
            return np.zeros((n - 1, 2, 3))
        full = np.concatenate([np.repeat(p[:1], n - len(p), axis=0), p])
        return np.stack([full[:-1], full[1:]], axis=1)

    def segments(self) -> Array:
        """(k − 1, 2, 3) consecutive segments, oldest first."""
        p = self.points()
        if len(p) < 2:
            return np.zeros((0, 2, 3))
        return np.stack([p[:-1], p[1:]], axis=1)


def muscle_segments(directions: Mapping[str, ArrayLike], fatigue: Mapping[str, float],
                    target: float | None = None, length_m: float = MUSCLE_LINE_M) -> tuple[Array, NDArray[np.uint8]]:
    """Line of action per bundle from the humeral head (GH) along its pull on the arm (P axes), coloured
    by the bundle's fatigue (:func:`fatigue_colour`). The table has no attachment points, so the lines
    show directions, not paths. Returns ((k, 2, 3) segments [m], (k, 2, 3) colours)."""
    segs, cols = [], []
    for name, d in directions.items():
        v = np.asarray(d, dtype=float)
        n = float(np.linalg.norm(v))
        if v.shape != (3,) or not np.isfinite(n) or n < 1e-9:
            continue
        segs.append(np.stack([np.zeros(3), length_m * v / n]))
        c = fatigue_colour(float(fatigue.get(name, 0.0)), target)
        cols.append(np.array([c, c], dtype=np.uint8))
    if not segs:
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3), dtype=np.uint8)
    return np.stack(segs), np.stack(cols)


def unit_cylinder(segments: int = 20) -> tuple[Array, NDArray[np.int32]]:
    """Mesh of a closed cylinder of radius 1 and height 1 along z, centred at the origin (vertices, faces)."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1)
    bottom = np.column_stack([ring, np.full(segments, -0.5)])
    top = np.column_stack([ring, np.full(segments, 0.5)])
    verts = np.concatenate([bottom, top, [[0.0, 0.0, -0.5], [0.0, 0.0, 0.5]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    cb, ct = 2 * segments, 2 * segments + 1
    sides = np.concatenate([np.stack([i, j, segments + j], 1), np.stack([i, segments + j, segments + i], 1)])
    caps = np.concatenate([np.stack([np.full(segments, cb), j, i], 1), np.stack([np.full(segments, ct), segments + i,
                                                                               segments + j], 1)])
    return verts, np.concatenate([sides, caps]).astype(np.int32)


def place_segments(pairs: Sequence[tuple[ArrayLike, ArrayLike]]) -> tuple[Array, Array]:
    """(wxyz (N, 4), centres (N, 3)) that put unit z-cylinders between each pair of points."""
    q, c = zip(*[segment(a, b)[:2] for a, b in pairs], strict=True)
    return np.stack(q), np.stack(c)


class ProtectedLines:
    """Lines of action of the protected bundles at model coordinates q: the table's ``directions`` (net
    pull on the arm per newton, ground = thorax axes = P), interpolated by
    :class:`~cuffguard.muscles.geometry.MuscleGeometry`."""

    def __init__(self, table: object, groups: Mapping[str, Sequence[str]] | None = None) -> None:
        from cuffguard.muscles.geometry import MuscleGeometry
        from cuffguard.muscles.groups import PROTECTED_GROUPS, group_indices

        self._geometry = MuscleGeometry(table)  # type: ignore[arg-type]
        chosen = {g: tuple(b) for g, b in (groups or PROTECTED_GROUPS).items()}
        index = group_indices(self._geometry.names, chosen)
        self._bundles = [(self._geometry.names[i], i) for members in index.values() for i in members]

    def __call__(self, q: ArrayLike) -> dict[str, Array]:
        d = self._geometry.evaluate(q).directions
        return {name: d[i] for name, i in self._bundles}
