"""Robot flange pose → shoulder angles, and F/T-sensor wrench → external wrench on the patient's arm.

Convention (the same lab's robot code; Engbers 2025, Sec. II-D; Seth et al. 2019 shoulder model):
the humerus frame H relative to the patient's shoulder frame P is

    R_PH = R_y(pe) · R_x(−se) · R_y(ar)                                   (angles in rad)

with pe = plane of elevation, se = shoulder elevation, ar = axial rotation. P is the thorax/ground
frame of the OpenSim shoulder model translated to the glenohumeral (GH) centre: x anterior, y up,
z to the right (lateral for the right arm). H has y along the humerus from the elbow up to the
shoulder and x along the forearm (elbow flexed 90°), so the elbow centre is at GH + R_PH·(0, −L, 0)
and, at pe = se = ar = 0, the arm hangs with the forearm pointing forward. pe = 0 elevates in the
frontal plane (abduction), pe = π/2 in the sagittal plane (flexion).

Extraction: the humerus direction d = (E − GH)/|E − GH| = (sin se·sin pe, −cos se, sin se·cos pe)
gives se = acos(−d_y) and pe = atan2(d_x, d_z); ar comes from the brace orientation,
R_y(ar) = R_x(−se)ᵀ·R_y(pe)ᵀ·R_PH. At se = 0 (arm hanging) pe is undefined: we return pe = 0 and the
whole twist in ar (the rotation itself is still exact).

These (pe, se, ar) are *thorax* Euler angles, not the shoulder model's coordinates: the model's
glenohumeral coordinates are relative to its ``scapula_offset`` frame with their own axes
(:mod:`cuffguard.biomech.model_angles`, the one conversion). :func:`flange_to_angles` and
:func:`angles_to_flange` therefore speak **model coordinates** (what the muscle level, the fatigue
grid and the game use); :func:`humerus_rotation`, :func:`angles_from_rotation` and
:func:`angles_from_direction_and_rotation` keep the thorax Euler angles (the virtual patient's joints),
and :func:`thorax_angles_to_model_q` / :func:`model_q_to_thorax_angles` convert between the two.

Geometry (:class:`BraceGeometry`): the shoulder frame P in the robot base B (rotation R_BP, GH
position p_BP [m]), the brace/elbow frame E in the flange frame F (T_FE), and the F/T sensor frame
in F. The elbow frame E has the axes of H at the elbow centre.

Wrench: the sensor reports the wrench the tool side (brace) exerts on it, in the sensor frame, with
torque about the sensor origin. Statically that is the patient's wrench on the brace plus the
brace's weight. The external wrench on the patient's arm — what the muscle solver takes as
``wrench_brace`` — is minus the patient's wrench on the brace: force [N] and torque [N·m] **about
the elbow centre E**, expressed in the axes of P (the OpenSim thorax/ground axes; P's origin is at
GH, but the torque is about E). Brace inertial forces are neglected (static load compensation,
like a robot's "load data").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech.model_angles import humerus_rotation_to_model_q, model_q_to_humerus_rotation

_SE_SINGULAR = 1e-9
#: The lab's default set-up, for a robot that does not report its own: patient facing an upright robot
#: (P's x = −x_B, y = z_B, z = y_B), right GH centre 0.7 m in front of the robot base, 0.55 m to the
#: robot's right (−y_B) and 0.35 m above its mounting plane, brace on the lateral mount
#: (= ``robotsim.config.PLACEMENTS[LAB_PLACEMENT]``; tests/kuka_sim check they agree).
DEFAULT_SHOULDER_ROT = ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
DEFAULT_SHOULDER_POS = (0.70, -0.55, 0.35)
DEFAULT_GRAVITY_BASE = (0.0, 0.0, -9.81)


def rot_x(a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def humerus_rotation(angles: ArrayLike) -> NDArray[np.float64]:
    """R_PH = R_y(pe)·R_x(−se)·R_y(ar) for ``angles`` = (pe, se, ar) [rad]."""
    pe, se, ar = _angles(angles)
    return rot_y(pe) @ rot_x(-se) @ rot_y(ar)


def angles_from_direction_and_rotation(direction: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
    """(pe, se, ar) [rad] from the humerus direction GH → elbow (in P) and the humerus orientation R_PH.

    Row 0 of R_x(−se)ᵀ·R_y(pe)ᵀ is (cos pe, 0, −sin pe), so R_y(ar)'s first row — (cos ar, 0, sin ar) —
    is cos pe·R[0, :] − sin pe·R[2, :]; plain floats keep this cheap enough for a 1 kHz loop.
    """
    d = np.asarray(direction, dtype=float)
    if d.shape != (3,):
        raise ValueError(f"direction must be a 3-vector, got {direction!r}")
    dx, dy, dz = d.tolist()
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"direction must be a non-zero finite 3-vector, got {direction!r}")
    se = math.acos(min(1.0, max(-1.0, -dy / n)))
    pe = math.atan2(dx, dz) if math.sin(se) > _SE_SINGULAR else 0.0
    r = np.asarray(rotation, dtype=float)
    c, s = math.cos(pe), math.sin(pe)
    ar = math.atan2(c * r[0, 2] - s * r[2, 2], c * r[0, 0] - s * r[2, 0])
    return np.array([pe, se, ar])


def angles_from_rotation(rotation: ArrayLike) -> NDArray[np.float64]:
    """(pe, se, ar) [rad] from R_PH alone (the humerus direction is −y of H)."""
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3):
        raise ValueError(f"rotation must be 3×3, got shape {r.shape}")
    return angles_from_direction_and_rotation(-r[:, 1], r)


@dataclass(frozen=True)
class BraceGeometry:
    """Where the patient and the brace are, in robot terms (SI units).

    ``shoulder_rot``/``shoulder_pos``: P in the robot base B; ``humerus_m``: GH → elbow centre;
    ``brace_in_flange_rot``/``_pos``: elbow frame E in the flange F; ``sensor_in_flange_pos``: sensor
    origin in F (axes parallel to F); ``brace_mass_kg`` and ``brace_com_in_sensor``: the uncompensated
    brace load; ``gravity_base``: gravity in B [m/s²].
    """

    shoulder_rot: tuple = DEFAULT_SHOULDER_ROT
    shoulder_pos: tuple = DEFAULT_SHOULDER_POS
    humerus_m: float = 0.2817
    brace_in_flange_rot: tuple = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
    brace_in_flange_pos: tuple = (0.0, 0.0, 0.1083)
    sensor_in_flange_pos: tuple = (0.0, 0.0, 0.0333)
    brace_mass_kg: float = 0.6
    brace_com_in_sensor: tuple = (0.0, 0.0, 0.015)
    gravity_base: tuple = DEFAULT_GRAVITY_BASE
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        r = np.asarray(self.shoulder_rot, dtype=float)
        for name, rot in (("shoulder_rot", r), ("brace_in_flange_rot", np.asarray(self.brace_in_flange_rot))):
            if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
                raise ValueError(f"BraceGeometry.{name} must be a 3×3 rotation matrix, got {rot.tolist()}")
        if not self.humerus_m > 0.0:
            raise ValueError(f"humerus_m must be positive, got {self.humerus_m}")
        if not self.brace_mass_kg >= 0.0:
            raise ValueError(f"brace_mass_kg must be >= 0, got {self.brace_mass_kg}")

    def arrays(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """(R_BP, p_BP, R_FE, p_FE) as numpy arrays."""
        if not self._cache:
            self._cache["a"] = (np.asarray(self.shoulder_rot, dtype=float), np.asarray(self.shoulder_pos, dtype=float),
                                np.asarray(self.brace_in_flange_rot, dtype=float),
                                np.asarray(self.brace_in_flange_pos, dtype=float))
        return self._cache["a"]


def _angles(angles: ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(angles, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"shoulder angles must be 3 finite numbers [rad], got {angles!r}")
    return float(a[0]), float(a[1]), float(a[2])


def _pose(pose7: ArrayLike) -> tuple[NDArray, NDArray]:
    """Position and rotation matrix from (x, y, z, qw, qx, qy, qz)."""
    p = np.asarray(pose7, dtype=float)
    if p.shape != (7,) or not np.all(np.isfinite(p)):
        raise ValueError(f"pose must be 7 finite numbers (position, quaternion w x y z), got {pose7!r}")
    w, x, y, z = p[3:] / np.linalg.norm(p[3:])
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return p[:3], rot


def quaternion_wxyz(rot: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method), w ≥ 0."""
    m = np.asarray(rot, dtype=float)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.empty(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def elbow_pose_in_shoulder(flange_pose: ArrayLike, geom: BraceGeometry) -> tuple[NDArray, NDArray]:
    """Elbow centre position [m] and humerus orientation R_PH, both in P, from the flange pose in B."""
    p_bf, r_bf = _pose(flange_pose)
    r_bp, p_bp, r_fe, p_fe = geom.arrays()
    p_be = p_bf + r_bf @ p_fe
    return r_bp.T @ (p_be - p_bp), r_bp.T @ r_bf @ r_fe


def thorax_angles_to_model_q(angles: ArrayLike) -> NDArray[np.float64]:
    """Model coordinates (plane_elv, shoulder_elv, axial_rot) [rad] of thorax Euler angles (pe, se, ar)."""
    return humerus_rotation_to_model_q(humerus_rotation(angles))


def model_q_to_thorax_angles(q: ArrayLike) -> NDArray[np.float64]:
    """Thorax Euler angles (pe, se, ar) [rad] of model coordinates."""
    return angles_from_rotation(model_q_to_humerus_rotation(q))


def flange_to_thorax_angles(flange_pose: ArrayLike, geom: BraceGeometry) -> NDArray[np.float64]:
    """Thorax Euler angles (pe, se, ar) [rad] from the flange pose (position [m] + quaternion w x y z) in B."""
    elbow, r_ph = elbow_pose_in_shoulder(flange_pose, geom)
    return angles_from_direction_and_rotation(elbow, r_ph)


def flange_to_angles(flange_pose: ArrayLike, geom: BraceGeometry) -> NDArray[np.float64]:
    """Model coordinates (plane_elv, shoulder_elv, axial_rot) [rad] from the flange pose in B.

    From the brace orientation alone (R_PH is the thorax-relative humerus orientation), via
    :func:`cuffguard.biomech.model_angles.humerus_rotation_to_model_q`.
    """
    _, r_ph = elbow_pose_in_shoulder(flange_pose, geom)
    u, _, vt = np.linalg.svd(r_ph)  # re-orthonormalise (quaternion rounding)
    return humerus_rotation_to_model_q(u @ vt)


def angles_to_flange(angles: ArrayLike, geom: BraceGeometry) -> NDArray[np.float64]:
    """The flange pose (position [m] + quaternion w x y z) in B that puts the brace at model coordinates ``angles``."""
    r_ph = model_q_to_humerus_rotation(angles)
    r_bp, p_bp, r_fe, p_fe = geom.arrays()
    r_be = r_bp @ r_ph
    p_be = p_bp + r_bp @ (r_ph @ np.array([0.0, -geom.humerus_m, 0.0]))
    r_bf = r_be @ r_fe.T
    p_bf = p_be - r_bf @ p_fe
    return np.concatenate([p_bf, quaternion_wxyz(r_bf)])


def arm_wrench_from_sensor(wrench_sensor: ArrayLike, flange_pose: ArrayLike,
                           geom: BraceGeometry) -> NDArray[np.float64]:
    """External wrench on the patient's arm at the elbow centre E, in P axes: (force [N], torque [N·m]).

    ``wrench_sensor`` = (force, torque about the sensor origin) in the sensor frame, as published in
    ``RobotState.wrench``. The brace's weight is removed (static), then the sign is flipped
    (action = −reaction) and the torque is moved from the sensor origin to E.
    """
    w = np.asarray(wrench_sensor, dtype=float)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ValueError(f"wrench must be 6 finite numbers (force N, torque N·m), got {wrench_sensor!r}")
    _, r_bf = _pose(flange_pose)
    r_bp, _, _, p_fe = geom.arrays()
    p_fs = np.asarray(geom.sensor_in_flange_pos, dtype=float)
    g_s = r_bf.T @ np.asarray(geom.gravity_base, dtype=float)  # sensor axes = flange axes
    weight = geom.brace_mass_kg * g_s
    com = np.asarray(geom.brace_com_in_sensor, dtype=float)
    f_on_brace = w[:3] - weight                     # patient → brace, sensor axes
    t_on_brace_s = w[3:] - np.cross(com, weight)    # about the sensor origin
    e_in_s = p_fe - p_fs
    t_on_brace_e = t_on_brace_s - np.cross(e_in_s, f_on_brace)
    r_ps = r_bp.T @ r_bf
    return np.concatenate([-(r_ps @ f_on_brace), -(r_ps @ t_on_brace_e)])
