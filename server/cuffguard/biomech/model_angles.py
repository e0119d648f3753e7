"""The one conversion between a thorax-relative humerus orientation and the shoulder model's coordinates.

Robot flange poses and camera skeletons give the humerus orientation relative to the thorax,
R_TH (thorax axes x anterior, y up, z right-lateral; humerus axes y along the humerus from the elbow
up to the humeral head, x anterior at rest, as the OpenSim humerus body frame). The muscle level
works in the coordinates of the reference model's GlenoHumeral CustomJoint (Seth et al. 2019
thoracoscapular model as scaled by BATON, ``right_arm_GH_full_scaled_preservingMass_muscles.osim``):

    R_TH = R_TS · R(a₁, plane_elv) · R(a₂, shoulder_elv) · R(a₃, axial_rot)        (angles in rad)

with R_TS the orientation of the joint's parent frame ``scapula_offset`` in the thorax (the
scapula is locked; its orientation follows from the locked scapulothoracic and sternoclavicular
coordinates; ground = thorax since ``ground_thorax`` is an identity weld), and body-fixed axes
a₁ = (0, 1, 0), a₂ = (−1, 0, 0), a₃ = (−0.0846, 0.9947, −0.0584) (normalised) from the model's
SpatialTransform. The child frame ``humerus_offset`` is the humerus body frame. The constants below
are those facts as the project's geometry table stores them (the test checks that they agree);
:meth:`ModelFrame.from_table` takes them from another table.

Inverse (two-axes-then-twist, Paden–Kahan subproblem 2): R(a₃) leaves a₃ fixed, so
v = R_TSᵀ·R_TH·a₃ = R_y(pe)·R(a₂, se)·a₃. The intermediate vector z = R(a₂, se)·a₃ = R(a₁, −pe)·v
keeps a₁·z = a₁·v and a₂·z = a₂·a₃, and |z| = 1, so z = α a₁ + β a₂ ± γ (a₁ × a₂) (a₁ ⟂ a₂);
pe and se are the rotations taking z to v about a₁ and a₃ to z about a₂, and ar the remaining
rotation about a₃. Of the two branches the one with shoulder_elv ≥ 0 is returned (the other
reaches the same orientation with negative elevation). Where z ∥ a₁ the arm lies along the
plane-of-elevation axis: pe is set to 0 and the twist goes to ar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: R_TS of the reference model (scapula_offset in the thorax), from the committed geometry table.
REFERENCE_PARENT_ROTATION = (
    (0.9762735048415656, -0.2164230711745886, -0.00714828704826648),
    (0.21354467035301936, 0.9677121307725007, -0.13391006578882206),
    (0.03589871179005949, 0.12920637065990717, 0.9909677069777344),
)
#: Body-fixed rotation axes of plane_elv, shoulder_elv, axial_rot (unit rows).
REFERENCE_AXES = (
    (0.0, 1.0, 0.0),
    (-1.0, 0.0, 0.0),
    (-0.08460017723755696, 0.9947020839030487, -0.05840012234838448),
)


def _axis_rotation(axis: Array, angle: float) -> Array:
    """Rotation matrix about a unit ``axis`` by ``angle`` [rad] (Rodrigues)."""
    x, y, z = (float(a) for a in axis)
    return np.array(_rot((x, y, z), angle), dtype=float)


# The inverse runs once per device sample (200 Hz per robot session): on 3-vectors, plain float
# arithmetic is about 20× faster than numpy's per-call overhead, so the helpers below use tuples.
Vec = tuple[float, float, float]


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rot(a: Vec, angle: float) -> tuple[Vec, Vec, Vec]:
    """Rodrigues as R = cos·I + sin·[a]× + (1 − cos)·a·aᵀ, rows as tuples."""
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    x, y, z = a
    return ((c + t * x * x, t * x * y - s * z, t * x * z + s * y),
            (t * x * y + s * z, c + t * y * y, t * y * z - s * x),
            (t * x * z - s * y, t * y * z + s * x, c + t * z * z))


def _angle_about(axis: Vec, a: Vec, b: Vec) -> float:
    """Angle [rad] of the rotation about ``axis`` taking the direction of a into that of b."""
    da, db = _dot(a, axis), _dot(b, axis)
    pa = (a[0] - da * axis[0], a[1] - da * axis[1], a[2] - da * axis[2])
    pb = (b[0] - db * axis[0], b[1] - db * axis[1], b[2] - db * axis[2])
    return math.atan2(_dot(axis, _cross(pa, pb)), _dot(pa, pb))


@dataclass(frozen=True)
class ModelFrame:
    """The joint's parent orientation in the thorax and its three body-fixed axes."""

    parent_rotation: Array
    axes: Array

    def __post_init__(self) -> None:
        r, ax = np.asarray(self.parent_rotation, float), np.asarray(self.axes, float)
        if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise ValueError("parent_rotation must be a 3×3 rotation matrix")
        if ax.shape != (3, 3) or not np.all(np.isfinite(ax)) or np.any(np.linalg.norm(ax, axis=1) == 0):
            raise ValueError("axes must be three non-zero 3-vectors")
        ax = ax / np.linalg.norm(ax, axis=1, keepdims=True)
        if abs(float(ax[0] @ ax[1])) > 1e-9:
            raise ValueError("the first two joint axes must be perpendicular")
        object.__setattr__(self, "parent_rotation", r)
        object.__setattr__(self, "axes", ax)

    @classmethod
    def from_table(cls, table) -> ModelFrame:
        """From a :class:`cuffguard.muscles.table.GeometryTable` (its ``joint``)."""
        return cls(np.asarray(table.joint.parent_rotation, float), np.asarray(table.joint.axes, float))


REFERENCE_FRAME = ModelFrame(np.array(REFERENCE_PARENT_ROTATION), np.array(REFERENCE_AXES))


def _rotation(r: ArrayLike) -> Array:
    m = np.asarray(r, dtype=float)
    if m.shape != (3, 3) or not np.isfinite(m).all():
        raise ValueError(f"rotation must be a finite 3×3 matrix, got shape {m.shape}")
    if float(np.abs(m @ m.T - np.eye(3)).max()) > 1e-6 or np.linalg.det(m) < 0:
        raise ValueError("rotation must be orthonormal with determinant +1")
    return m


def model_q_to_humerus_rotation(q: ArrayLike, frame: ModelFrame = REFERENCE_FRAME) -> Array:
    """Thorax-relative humerus orientation R_TH at model coordinates q = (plane_elv, shoulder_elv, axial_rot) [rad]."""
    v = np.asarray(q, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"q must be 3 finite angles [rad], got {q!r}")
    a1, a2, a3 = frame.axes
    return (frame.parent_rotation @ _axis_rotation(a1, float(v[0])) @ _axis_rotation(a2, float(v[1]))
            @ _axis_rotation(a3, float(v[2])))


def _branch(r_p: tuple[Vec, Vec, Vec], a1: Vec, a2: Vec, a3: Vec, sign: float) -> tuple[float, float, float]:
    v: Vec = (_dot(r_p[0], a3), _dot(r_p[1], a3), _dot(r_p[2], a3))
    alpha, beta = _dot(a1, v), _dot(a2, a3)
    g = sign * math.sqrt(max(1.0 - alpha * alpha - beta * beta, 0.0))  # 1 − α² − β² < 0: γ = 0 is the nearest
    n = _cross(a1, a2)
    z: Vec = (alpha * a1[0] + beta * a2[0] + g * n[0], alpha * a1[1] + beta * a2[1] + g * n[1],
              alpha * a1[2] + beta * a2[2] + g * n[2])
    se = _angle_about(a2, a3, z)
    za = _dot(z, a1)
    off_axis = math.sqrt(sum((z[i] - za * a1[i]) ** 2 for i in range(3)))
    pe = _angle_about(a1, z, v) if off_axis > 1e-9 else 0.0
    # rest = (R(a₁, pe)·R(a₂, se))ᵀ·R_p is a rotation about a₃: its angle from the skew part along a₃
    # and the trace.
    r1, r2 = _rot(a1, pe), _rot(a2, se)
    m = [[sum(r1[i][k] * r2[k][j] for k in range(3)) for j in range(3)] for i in range(3)]  # R(a₁)·R(a₂)
    rest = [[sum(m[k][i] * r_p[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    skew: Vec = (rest[2][1] - rest[1][2], rest[0][2] - rest[2][0], rest[1][0] - rest[0][1])
    ar = math.atan2(0.5 * _dot(skew, a3), 0.5 * (rest[0][0] + rest[1][1] + rest[2][2] - 1.0))
    return pe, se, ar


def humerus_rotation_to_model_q(r_thorax_humerus: ArrayLike, frame: ModelFrame = REFERENCE_FRAME) -> Array:
    """Model coordinates (plane_elv, shoulder_elv, axial_rot) [rad] of a thorax-relative humerus orientation.

    Exact inverse of :func:`model_q_to_humerus_rotation` on its branch shoulder_elv ∈ [0, π]
    (module docstring); ValueError for a matrix that is not a rotation. Since a₂·a₃ ≠ 0, the joint
    cannot point its axial axis within asin(|a₂·a₃|) (4.9° for the reference model) of the
    plane-of-elevation axis a₁; such orientations map to the nearest reachable one (γ = 0).
    """
    rows = (frame.parent_rotation.T @ _rotation(r_thorax_humerus)).tolist()
    r_p = (tuple(rows[0]), tuple(rows[1]), tuple(rows[2]))
    a1, a2, a3 = (tuple(a) for a in frame.axes.tolist())
    candidates = [_branch(r_p, a1, a2, a3, s) for s in (1.0, -1.0)]
    candidates.sort(key=lambda c: (c[1] < 0.0, abs(c[0])))
    return np.array(candidates[0])


__all__ = ["REFERENCE_FRAME", "ModelFrame", "humerus_rotation_to_model_q", "model_q_to_humerus_rotation"]
