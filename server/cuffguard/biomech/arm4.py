"""Jang et al. (CHI 2017) 4-DOF arm — 3 shoulder + 1 elbow revolute joints — on pinocchio.

Frames follow the paper's Appendix and Table 3 (standard Denavit-Hartenberg, Craig 2005):
``{i-1}T_i = Rot_z(θ_i)·Trans_z(d_i)·Trans_x(a_i)·Rot_x(α_i)`` with

====  ============  =======  ===========  ==========
link  θ_i           α_i      d_i          a_i
====  ============  =======  ===========  ==========
1     q1            −π/2     0            0
2     q2 − π/2      +π/2     0            0
3     q3 + π/2      +π/2     −L_UA        0
4     q4            0        0            L_LA
====  ============  =======  ===========  ==========

Table 3 lists θ_i, α_i and the link inertias; the paper does not print d_i and a_i. They follow
from its other statements: J0–J2 share the shoulder centre, J3 sits at the elbow, frame 4 at the
wrist, S3 = [0, d_UA, 0] with d_UA = L_UA(1 − L̄_UA) > 0 measured from the elbow (so the shoulder
lies at +L_UA·y3 and d3 = −L_UA), and S4 = [d4, 0, 0] with the forearm CoM at −L_LA(1 − L̄_LA)
from the wrist (so the forearm lies along +x4 and a4 = L_LA).

Base frame 0: the paper sets 0v̇0 = [−9.81, 0, 0] m/s², i.e. gravity along +x0 — x0 points down.
With the D-H rows above, q = 0 puts the upper arm along +x0 (hanging) and the forearm along +y0,
the elbow axis along z0; so y0 is forward and z0 = x0 × y0 points to the right (lateral for a right
arm). q1 is flexion (+ forward) about z0, q2 ab/adduction (− abducts), q3 humeral rotation and
q4 + π/2 the anatomical elbow flexion (q4 = −π/2 is a straight elbow). Gravity is given per frame
in base-frame coordinates, so a trunk that leans is handled (see ``skeleton_angles``).

Shoulder torque (Appendix, last equation): T = sqrt(τ0² + τ1² + τ2²), τ_i = the torque of the
RNEA about the shoulder axis z_i (the printed sqrt(τ0 + τ1 + τ2) squares inside τ_i). Units: q
[rad], q̇ [rad/s], q̈ [rad/s²], τ and T [N·m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech.segments import ArmParams, inertia_matrix

#: (θ offset, α) of D-H rows 1–4, Jang 2017 Table 3.
DH_OFFSETS_ALPHAS: tuple[tuple[float, float], ...] = (
    (0.0, -math.pi / 2),
    (-math.pi / 2, math.pi / 2),
    (math.pi / 2, math.pi / 2),
    (0.0, 0.0),
)

#: The paper's gravity [m/s²] (Appendix: 0v̇0 = [−9.81, 0, 0]).
G = 9.81
#: Gravity [m/s²] of Jang et al.'s reference implementation (CHI 2017 code release): the base
#: acceleration 9.80655 m/s² along the frame-0 axis pointing down (sic; standard gravity is 9.80665).
G_REFERENCE = 9.80655


def _dh_fixed(d: float, a: float, alpha: float) -> pin.SE3:
    """The joint-independent part Trans_z(d)·Trans_x(a)·Rot_x(α) of a D-H row."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return pin.SE3(rot, np.array([a, 0.0, d]))


def _rot_z(angle: float) -> pin.SE3:
    c, s = math.cos(angle), math.sin(angle)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.zeros(3))


@dataclass(frozen=True)
class Arm4:
    """A built 4-DOF arm: pinocchio model and data plus the parameters it was built from."""

    params: ArmParams
    model: pin.Model
    data: pin.Data

    def rnea(self, q: ArrayLike, v: ArrayLike, a: ArrayLike, gravity: ArrayLike) -> NDArray[np.float64]:
        """Joint torques τ (4,) [N·m] for one state; ``gravity`` (3,) [m/s²] in base frame 0."""
        self.model.gravity.linear = np.asarray(gravity, dtype=float)
        return np.array(pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(v, float),
                                 np.asarray(a, float)))

    def torques(self, q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64],
                gravity: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint torques (n, 4) [N·m] for n states; ``gravity`` is (3,) or (n, 3) in frame 0."""
        q, v, a = (np.ascontiguousarray(x, dtype=float) for x in (q, v, a))
        if q.ndim != 2 or q.shape[1] != 4 or v.shape != q.shape or a.shape != q.shape:
            raise ValueError(f"q, v, a must all be (n, 4); got {q.shape}, {v.shape}, {a.shape}")
        g = np.broadcast_to(np.asarray(gravity, dtype=float), (q.shape[0], 3))
        out = np.empty_like(q)
        model, data, rnea = self.model, self.data, pin.rnea
        grav = model.gravity  # a reference into the model: setting it changes the model
        for k in range(q.shape[0]):  # ~1 µs per RNEA; the Python loop dominates
            grav.linear = g[k]
            out[k] = rnea(model, data, q[k], v[k], a[k])
        return out


def shoulder_torque(tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """Jang 2017 Appendix: T = sqrt(τ0² + τ1² + τ2²) from joint torques (…, 4) [N·m]."""
    tau = np.asarray(tau, dtype=float)
    return np.sqrt(np.sum(tau[..., :3] ** 2, axis=-1))


def build_arm4(params: ArmParams) -> Arm4:
    """Build the Table 3 arm programmatically: four RZ joints, links 3 and 4 carry the inertia."""
    model = pin.Model()
    model.name = "jang2017_arm4"
    fixed = [
        _dh_fixed(0.0, 0.0, DH_OFFSETS_ALPHAS[0][1]),
        _dh_fixed(0.0, 0.0, DH_OFFSETS_ALPHAS[1][1]),
        _dh_fixed(-params.upper_arm_m, 0.0, DH_OFFSETS_ALPHAS[2][1]),
        _dh_fixed(0.0, params.forearm_m, DH_OFFSETS_ALPHAS[3][1]),
    ]
    parent = 0
    placement = pin.SE3.Identity()
    joint_ids = []
    for i, (offset, _alpha) in enumerate(DH_OFFSETS_ALPHAS):
        # Rot_z(q + offset) = Rot_z(offset)·Rot_z(q): the offset rides in the joint placement.
        jid = model.addJoint(parent, pin.JointModelRZ(), placement * _rot_z(offset), f"J{i}")
        joint_ids.append(jid)
        parent = jid
        placement = fixed[i]
    link3 = pin.Inertia(params.link3_mass, np.array(params.link3_com), inertia_matrix(params.link3_inertia))
    link4 = pin.Inertia(params.link4_mass, np.array(params.link4_com), inertia_matrix(params.link4_inertia))
    model.appendBodyToJoint(joint_ids[2], link3, fixed[2])
    model.appendBodyToJoint(joint_ids[3], link4, fixed[3])
    model.addFrame(pin.Frame("elbow", joint_ids[2], 0, fixed[2], pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("wrist", joint_ids[3], 0, fixed[3], pin.FrameType.OP_FRAME))
    return Arm4(params=params, model=model, data=model.createData())


def forward_points(
    q: ArrayLike, upper_arm_m: float, forearm_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Elbow and wrist positions (n, 3) [m] in base frame 0 for joint angles q (n, 4) [rad].

    Closed form of the D-H chain above; the inverse is :func:`skeleton_angles.arm_angles`.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    c3, s3 = np.cos(q[:, 2]), np.sin(q[:, 2])
    c4, s4 = np.cos(q[:, 3]), np.sin(q[:, 3])
    x2 = np.stack([s2 * c1, s2 * s1, c2], axis=1)
    y2 = np.stack([-s1, c1, np.zeros_like(c1)], axis=1)
    z2 = np.stack([-c2 * c1, -c2 * s1, s2], axis=1)
    elbow = -upper_arm_m * z2
    fore = (-c4 * s3)[:, None] * x2 + (c4 * c3)[:, None] * y2 + s4[:, None] * z2
    return elbow, elbow + forearm_m * fore
