"""Glenohumeral inverse dynamics of the arm on pinocchio (pure; built from a geometry table).

The arm is one rigid body — humerus, ulna, radius and hand (the reference model welds elbow and
wrist) plus an optional brace point mass — on a three-rotation chain reproducing the reference
model's GlenoHumeral CustomJoint: R = R_parent · R(a0, plane_elv) · R(a1, shoulder_elv) ·
R(a2, axial_rot), body-fixed axes a_i from the model, joint centre = humeral head centre. Since
OpenSim's CustomJoint has qdot = u, pinocchio's joint torques are the generalized forces of the
three OpenSim coordinates (checked against OpenSim's InverseDynamicsSolver in tests/muscles).

Units: q [rad], qd [rad/s], qdd [rad/s²], torques [N·m], forces [N]; vectors in the model's
ground frame (y up, gravity from the model). The external wrench ``(fx, fy, fz, tx, ty, tz)`` is
what the robot applies to the arm at the elbow brace (ground frame; moment about the elbow centre).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cuffguard.muscles.table import GeometryTable

Array = NDArray[np.float64]


def _vec3(x: ArrayLike | None, name: str) -> Array:
    if x is None:
        return np.zeros(3)
    v = np.asarray(x, dtype=float)
    if v.shape != (3,) or not math.isfinite(float(v @ v)):  # one scalar check: this runs at 1 kHz
        raise ValueError(f"{name} must be 3 finite numbers, got {x!r}")
    return v


def _cross(a: Array, b: Array) -> Array:
    """3-vector cross product (np.cross costs tens of µs on 3-vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _floats3(x: Any, name: str) -> tuple[float, float, float]:
    """Three finite numbers as plain floats (the closed-form path's input check)."""
    try:
        a, b, c = x.tolist() if isinstance(x, np.ndarray) else x
        ok = math.isfinite(a * a + b * b + c * c)  # one check: inf and nan propagate
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be 3 finite numbers, got {x!r}")
    return float(a), float(b), float(c)


def _floats6(x: Any) -> tuple[float, float, float, float, float, float]:
    try:
        a, b, c, d, e, f = x.tolist() if isinstance(x, np.ndarray) else x
        ok = math.isfinite(a * a + b * b + c * c + d * d + e * e + f * f)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"wrench_brace must be 6 finite numbers (fx, fy, fz, tx, ty, tz), got {x!r}")
    return float(a), float(b), float(c), float(d), float(e), float(f)


# Plain-float 3-vectors and row-major 3×3 matrices as flat tuples, unrolled: at this size the
# interpreter's cost is per name lookup and call, so locals beat both numpy and nested lists.
V3 = tuple[float, float, float]
M3 = tuple[float, float, float, float, float, float, float, float, float]


def _rot(k: tuple[M3, M3, M3], angle: float) -> M3:
    """B·R(a, θ) = B + sin θ·B·K + (1 − cos θ)·B·K² (Rodrigues), from (B, B·K, B·K²) of the unit axis."""
    s, c = math.sin(angle), 1.0 - math.cos(angle)
    (b0, b1, b2, b3, b4, b5, b6, b7, b8), (k0, k1, k2, k3, k4, k5, k6, k7, k8), \
        (q0, q1, q2, q3, q4, q5, q6, q7, q8) = k
    return (b0 + s * k0 + c * q0, b1 + s * k1 + c * q1, b2 + s * k2 + c * q2,
            b3 + s * k3 + c * q3, b4 + s * k4 + c * q4, b5 + s * k5 + c * q5,
            b6 + s * k6 + c * q6, b7 + s * k7 + c * q7, b8 + s * k8 + c * q8)


def _mm(a: M3, b: M3) -> M3:
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
            a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
            a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8)


def _mv(a: M3, v: V3) -> V3:
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    x, y, z = v
    return (a0 * x + a1 * y + a2 * z, a3 * x + a4 * y + a5 * z, a6 * x + a7 * y + a8 * z)


def _mv2(a: M3, u: V3, v: V3) -> tuple[V3, V3]:
    """(a·u, a·v) with one unpacking of a."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    x, y, z = u
    p, q, r = v
    return ((a0 * x + a1 * y + a2 * z, a3 * x + a4 * y + a5 * z, a6 * x + a7 * y + a8 * z),
            (a0 * p + a1 * q + a2 * r, a3 * p + a4 * q + a5 * r, a6 * p + a7 * q + a8 * r))


def _mtv3(a: M3, u: V3, v: V3, w: V3) -> tuple[V3, V3, V3]:
    """(aᵀ·u, aᵀ·v, aᵀ·w) with one unpacking of a."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    x, y, z = u
    p, q, r = v
    f, g, h = w
    return ((a0 * x + a3 * y + a6 * z, a1 * x + a4 * y + a7 * z, a2 * x + a5 * y + a8 * z),
            (a0 * p + a3 * q + a6 * r, a1 * p + a4 * q + a7 * r, a2 * p + a5 * q + a8 * r),
            (a0 * f + a3 * g + a6 * h, a1 * f + a4 * g + a7 * h, a2 * f + a5 * g + a8 * h))


def _xp(a: V3, b: V3) -> V3:
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def _rodrigues(axis: Array, angles: Array) -> Array:
    """Rotation matrices (N, 3, 3) about a unit ``axis`` by ``angles`` (N,) [rad]."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


class ShoulderArm:
    """Pinocchio model of humerus + forearm + hand (+ brace) about the glenohumeral joint."""

    def __init__(self, table: GeometryTable, brace_mass_kg: float = 0.0,
                 brace_com_humerus_m: ArrayLike | None = None) -> None:
        if not (np.isfinite(brace_mass_kg) and brace_mass_kg >= 0.0):
            raise ValueError(f"brace_mass_kg must be >= 0, got {brace_mass_kg}")
        seg, joint = table.segments, table.joint
        self.elbow_humerus_m = np.asarray(joint.elbow_center_humerus_m, dtype=float)
        model = pin.Model()
        model.gravity = pin.Motion(np.asarray(joint.gravity_m_s2, float), np.zeros(3))
        placement = pin.SE3(np.asarray(joint.parent_rotation, float), np.asarray(joint.parent_origin_m, float))
        parent = 0
        for k in range(3):
            axis = np.asarray(joint.axes[k], dtype=float)
            parent = model.addJoint(parent, pin.JointModelRevoluteUnaligned(axis), placement, f"gh_{k}")
            placement = pin.SE3.Identity()
        inertia = pin.Inertia.Zero()
        for m, c, i in zip(seg.masses_kg, seg.coms_humerus_m, seg.inertias_humerus_kgm2, strict=True):
            inertia += pin.Inertia(float(m), np.asarray(c, float), np.asarray(i, float))
        if brace_mass_kg > 0.0:
            com = self.elbow_humerus_m if brace_com_humerus_m is None else _vec3(brace_com_humerus_m, "brace_com")
            inertia += pin.Inertia(float(brace_mass_kg), com, np.zeros((3, 3)))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        self.model = model
        self.data = model.createData()
        self.mass_kg = float(inertia.mass)
        self._axes = [np.asarray(ax, dtype=float) / np.linalg.norm(ax) for ax in joint.axes]
        self._parent_rotation = np.asarray(joint.parent_rotation, dtype=float)
        self._gravity = np.asarray(joint.gravity_m_s2, dtype=float)
        self._com_humerus = np.array(inertia.lever)
        self._zero = np.zeros(3)
        self._init_closed_form(np.array(inertia.inertia))

    def torques_and_reaction(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
                             wrench_brace: ArrayLike | None = None) -> tuple[Array, Array]:
        """Both results of one RNEA pass (see :meth:`torques` and :meth:`reaction_force`)."""
        q = _vec3(q, "q")
        v = self._zero if qd is None else _vec3(qd, "qd")
        a = self._zero if qdd is None else _vec3(qdd, "qdd")
        tau = np.array(pin.rnea(self.model, self.data, q, v, a))
        # rnea fills liMi but not oMi; joint 1 hangs off the universe, so liMi[1] is its pose.
        r1 = self.data.liMi[1].rotation
        reaction = r1 @ self.data.f[1].linear
        if wrench_brace is None:
            return tau, reaction
        w = np.asarray(wrench_brace, dtype=float)
        if w.shape != (6,) or not math.isfinite(float(w @ w)):
            raise ValueError(f"wrench_brace must be 6 finite numbers (fx, fy, fz, tx, ty, tz), got {wrench_brace!r}")
        # All three axes pass through the joint centre: an external wrench adds −ω_kᵀ·M_c to joint k
        # (ω_k its axis in ground, M_c the wrench's moment about the centre) — the −Jᵀw of RNEA.
        r2 = r1 @ self.data.liMi[2].rotation
        r3 = r2 @ self.data.liMi[3].rotation
        moment = w[3:] + _cross(r3 @ self.elbow_humerus_m, w[:3])
        axes_world = np.stack([r1 @ self._axes[0], r2 @ self._axes[1], r3 @ self._axes[2]])
        return tau - axes_world @ moment, reaction - w[:3]

    def _init_closed_form(self, inertia_com: Array) -> None:
        """Plain-float constants of :meth:`fast_torques_and_reaction` (flat tuples, see ``_mm``)."""
        c = self._com_humerus
        # Inertia about the joint centre, humerus frame (parallel-axis theorem): I_O = I_c + m(|c|²E − c cᵀ).
        i_o = inertia_com + self.mass_kg * (float(c @ c) * np.eye(3) - np.outer(c, c))

        def flat(x: ArrayLike) -> tuple:
            return tuple(float(v) for v in np.asarray(x, dtype=float).ravel())

        self._cf_io = flat(i_o)
        self._cf_axes = [flat(a) for a in self._axes]
        ks = []
        for j, a in enumerate(self._axes):
            k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
            b = self._parent_rotation if j == 0 else np.eye(3)  # joint 1's rotation comes after R_p
            ks.append((flat(b), flat(b @ k), flat(b @ k @ k)))
        self._cf_k = ks
        self._cf_c, self._cf_g, self._cf_e = flat(c), flat(self._gravity), flat(self.elbow_humerus_m)
        self._cf_w1 = flat(self._parent_rotation @ self._axes[0])
        self._cf_mc = flat(self.mass_kg * c)

    def fast_torques_and_reaction(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
                                  wrench_brace: ArrayLike | None = None) -> tuple[Array, Array]:
        """:meth:`torques_and_reaction` in closed form on plain floats (the same numbers to rounding,
        checked against pinocchio in tests/muscles/test_shoulder_dynamics.py); see :meth:`loads`."""
        z = self.loads(q, qd, qdd, wrench_brace)
        return np.array(z[:3]), np.array(z[3:])

    def loads(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
              wrench_brace: ArrayLike | None = None) -> list[float]:
        """[τ (3) N·m, F_0 (3) N] as plain floats: the 1 kHz step's inverse dynamics.

        One rigid body on three revolute axes through the joint centre O (Newton–Euler about a fixed
        point, e.g. Featherstone 2008, Rigid Body Dynamics Algorithms, ch. 2): with world axes ω_k
        (ω_1 = R_p·a_1, ω_2 = R_1·a_2, ω_3 = R_2·a_3; R_k the rotation after joint k), angular
        velocity Ω = Σ ω_k·q̇_k and acceleration Ω̇ = Σ ω_k·q̈_k + (ω_1q̇_1) × (ω_2q̇_2) + (ω_1q̇_1 + ω_2q̇_2) × (ω_3q̇_3),
        the moment about O the joints must supply is M = I_O·Ω̇ + Ω × I_O·Ω − r_c × m·g − M_ext and
        τ_k = ω_k·M; the joint force F_0 = m·(Ω̇ × r_c + Ω × (Ω × r_c)) − m·g − F_ext (evaluated in the
        humerus frame, where I_O and r_c are constant). M_ext = t + r_e × f for the brace wrench
        (f, t) at the elbow centre r_e.
        """
        q0, q1, q2 = _floats3(q, "q")
        v0, v1, v2 = (0.0, 0.0, 0.0) if qd is None else _floats3(qd, "qd")
        u0, u1, u2 = (0.0, 0.0, 0.0) if qdd is None else _floats3(qdd, "qdd")
        k = self._cf_k
        r1 = _rot(k[0], q0)  # R_p·R(a_1, q_1)
        r2 = _mm(r1, _rot(k[1], q1))
        r3 = _mm(r2, _rot(k[2], q2))
        w1, w2, w3 = self._cf_w1, _mv(r1, self._cf_axes[1]), _mv(r2, self._cf_axes[2])
        # Ω and Ω̇ (world); the joint force's Ω̇ × r_c + Ω × (Ω × r_c) and I_O·… are formed in the
        # humerus frame, where r_c and I_O are constant.
        p1 = (w1[0] * v0, w1[1] * v0, w1[2] * v0)
        p12 = (p1[0] + w2[0] * v1, p1[1] + w2[1] * v1, p1[2] + w2[2] * v1)
        p3 = (w3[0] * v2, w3[1] * v2, w3[2] * v2)
        om = (p12[0] + p3[0], p12[1] + p3[1], p12[2] + p3[2])
        b12, b3 = _xp(p1, (w2[0] * v1, w2[1] * v1, w2[2] * v1)), _xp(p12, p3)
        al = (w1[0] * u0 + w2[0] * u1 + w3[0] * u2 + b12[0] + b3[0],
              w1[1] * u0 + w2[1] * u1 + w3[1] * u2 + b12[1] + b3[1],
              w1[2] * u0 + w2[2] * u1 + w3[2] * u2 + b12[2] + b3[2])
        ob, ab, gb = _mtv3(r3, om, al, self._cf_g)
        c, m = self._cf_c, self.mass_kg
        iw, ia = _mv2(self._cf_io, ob, ab)
        gyro, grav = _xp(ob, iw), _xp(self._cf_mc, gb)  # r_c × m·g = (m·r_c) × g
        acc, cen = _xp(ab, c), _xp(ob, _xp(ob, c))
        mw, fw = _mv2(r3, (ia[0] + gyro[0] - grav[0], ia[1] + gyro[1] - grav[1], ia[2] + gyro[2] - grav[2]),
                      (m * (acc[0] + cen[0] - gb[0]), m * (acc[1] + cen[1] - gb[1]), m * (acc[2] + cen[2] - gb[2])))
        if wrench_brace is not None:
            fx, fy, fz, tx, ty, tz = _floats6(wrench_brace)
            mc = _xp(_mv(r3, self._cf_e), (fx, fy, fz))
            mw = (mw[0] - tx - mc[0], mw[1] - ty - mc[1], mw[2] - tz - mc[2])
            fw = (fw[0] - fx, fw[1] - fy, fw[2] - fz)
        return [w[0] * mw[0] + w[1] * mw[1] + w[2] * mw[2] for w in (w1, w2, w3)] + list(fw)

    def torques(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
                wrench_brace: ArrayLike | None = None) -> Array:
        """Generalized forces [N·m] about (plane_elv, shoulder_elv, axial_rot) the muscles must supply."""
        return self.torques_and_reaction(q, qd, qdd, wrench_brace)[0]

    def reaction_force(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
                       wrench_brace: ArrayLike | None = None) -> Array:
        """Force [N, ground] the scapula must apply to the arm at the joint if no muscle pulled.

        Newton for the arm: F_0 = m·a_com − m·g − F_ext. With muscle pulls Σ d_i·F_i the glenoid
        carries F_0 − Σ d_i·F_i, i.e. the muscles must balance F_0 (see :mod:`cuffguard.muscles.rmr`).
        """
        return self.torques_and_reaction(q, qd, qdd, wrench_brace)[1]

    def static_loads(self, poses: ArrayLike) -> tuple[Array, Array]:
        """Torques (N, 3) [N·m] and joint loads F_0 (N, 3) [N] at static poses (N, 3) [rad], vectorised.

        At rest only gravity acts: τ_k = −ω_k·(r_c × m·g) with ω_k the world axis of joint k and
        r_c the arm's centre of mass from the joint centre; F_0 = −m·g (same as :meth:`torques`).
        """
        q = np.asarray(poses, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3:
            raise ValueError(f"poses must have shape (N, 3), got {q.shape}")
        rot = np.broadcast_to(self._parent_rotation, (len(q), 3, 3))
        omegas = []
        for k in range(3):
            omegas.append(rot @ self._axes[k])
            rot = rot @ _rodrigues(self._axes[k], q[:, k])
        weight = self.mass_kg * self._gravity
        r_c = rot @ self._com_humerus
        moment = np.cross(r_c, weight)
        tau = -np.stack([np.einsum("ij,ij->i", w, moment) for w in omegas], axis=1)
        return tau, np.broadcast_to(-weight, q.shape).copy()

    def humerus_rotation(self, q: ArrayLike) -> Array:
        """Humerus orientation in ground at pose ``q`` [rad]."""
        pin.forwardKinematics(self.model, self.data, _vec3(q, "q"))
        return np.array(self.data.oMi[3].rotation)
