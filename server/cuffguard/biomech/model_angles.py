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
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _angle_about(axis: Array, a: Array, b: Array) -> float:
    """Angle [rad] of the rotation about ``axis`` taking the direction of a into that of b."""
    pa, pb = a - (a @ axis) * axis, b - (b @ axis) * axis
    return math.atan2(float(axis @ np.cross(pa, pb)), float(pa @ pb))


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
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise ValueError(f"rotation must be a finite 3×3 matrix, got shape {m.shape}")
    if not np.allclose(m @ m.T, np.eye(3), atol=1e-6) or np.linalg.det(m) < 0:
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


def _branch(r_p: Array, a1: Array, a2: Array, a3: Array, sign: float) -> Array:
    v = r_p @ a3
    alpha, beta = float(a1 @ v), float(a2 @ a3)
    g2 = 1.0 - alpha * alpha - beta * beta  # < 0: unreachable exactly; γ = 0 is the nearest reachable
    z = alpha * a1 + beta * a2 + sign * math.sqrt(max(g2, 0.0)) * np.cross(a1, a2)
    se = _angle_about(a2, a3, z)
    pe = _angle_about(a1, z, v) if np.linalg.norm(z - (z @ a1) * a1) > 1e-9 else 0.0
    rest = (_axis_rotation(a1, pe) @ _axis_rotation(a2, se)).T @ r_p
    # rest is a rotation about a3: its angle from the skew part along a3 and the trace.
    skew = np.array([rest[2, 1] - rest[1, 2], rest[0, 2] - rest[2, 0], rest[1, 0] - rest[0, 1]])
    ar = math.atan2(0.5 * float(skew @ a3), 0.5 * (float(np.trace(rest)) - 1.0))
    return np.array([pe, se, ar])


def humerus_rotation_to_model_q(r_thorax_humerus: ArrayLike, frame: ModelFrame = REFERENCE_FRAME) -> Array:
    """Model coordinates (plane_elv, shoulder_elv, axial_rot) [rad] of a thorax-relative humerus orientation.

    Exact inverse of :func:`model_q_to_humerus_rotation` on its branch shoulder_elv ∈ [0, π]
    (module docstring); ValueError for a matrix that is not a rotation. Since a₂·a₃ ≠ 0, the joint
    cannot point its axial axis within asin(|a₂·a₃|) (4.9° for the reference model) of the
    plane-of-elevation axis a₁; such orientations map to the nearest reachable one (γ = 0).
    """
    r_p = frame.parent_rotation.T @ _rotation(r_thorax_humerus)
    a1, a2, a3 = frame.axes
    candidates = [_branch(r_p, a1, a2, a3, s) for s in (1.0, -1.0)]
    candidates.sort(key=lambda c: (c[1] < 0.0, abs(c[0])))
    return candidates[0]


__all__ = ["REFERENCE_FRAME", "ModelFrame", "humerus_rotation_to_model_q", "model_q_to_humerus_rotation"]
