"""KUKA LBR iiwa 7 R800 on pinocchio, built programmatically, with an F/T sensor and an elbow brace.

Kinematics: modified (Craig) Denavit-Hartenberg parameters of the LBR iiwa 7 R800
(a_{i-1} = 0 for all joints; alpha_{i-1} = 0, −π/2, π/2, π/2, −π/2, −π/2, π/2;
d_1 = 0.340 m, d_3 = 0.400 m, d_5 = 0.400 m, d_7 = 0; flange 0.126 m beyond joint 7), the link
lengths of KUKA's "LBR iiwa" product brochure / specification (d_bs = 340, d_se = 400, d_ew = 400,
d_wf = 126 mm). At q = 0 the arm stands straight up; joint axes are z, +y, z, −y, z, +y, z of the base.

Dynamics: link masses [kg], centres of mass [m] in the base frame S at q = 0 and principal moments of
inertia [kg·m²] along the axes of S, from the LBR iiwa 7 table of Exp[licit] (Lachner, Nah & Hogan,
"Exp[licit]: a robot modeling software based on exponential maps", 2022; documentation page
"Kuka LBR iiwa7"). Caveat found when importing them: several of those principal moments violate the
triangle inequality (e.g. link 1: 0.24 > 0.024 + 0.0128), so they are not a physical mass
distribution; they are positive, so the mass matrix stays positive definite and link 1's odd x/y
moments never act (link 1 only turns about z). We use them as published.

Limits, LBR iiwa 7 R800 datasheet (KUKA, "LBR iiwa" specification): range ±170, ±120, ±170, ±120,
±170, ±120, ±175°; speed 98, 98, 100, 130, 140, 180, 180 °/s; max. torque 176, 176, 110, 110, 110,
40, 40 N·m.

Tool at the flange (assumptions, all configurable): an F/T sensor with the ATI Gamma's datasheet
mass 0.255 kg and height 33.3 mm (the thesis does not name its sensor), then the elbow brace. The
brace frame E sits at the elbow centre, ``brace_offset_m`` beyond the sensor face, with the axes of
the patient's humerus frame: x along the forearm, y up the humerus towards the shoulder, z lateral.
How the brace is mounted on the flange is ``Tool.brace_rot`` (R_flange→E) and ``Tool.brace_shift_m``
(the elbow centre's offset from the flange axis, a bracket), built with :func:`brace_mount_rotation`;
the default (:data:`MOUNT`) is ``LATERAL_MOUNT``, the flange approaching from the humerus's lateral
side (R_x(π)). Other mounts were searched (:mod:`cuffguard.robotsim.placement`, docs/kuka-sim.md).

Joint armature (reflected rotor inertia) is a modelling assumption (not published by KUKA), needed
for a well-conditioned 1 kHz integration of the light distal joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

N_JOINTS = 7

#: Modified D-H rows (alpha_{i-1} [rad], a_{i-1} [m], d_i [m]) of the LBR iiwa 7 R800.
MDH: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.340),
    (-np.pi / 2, 0.0, 0.0),
    (np.pi / 2, 0.0, 0.400),
    (np.pi / 2, 0.0, 0.0),
    (-np.pi / 2, 0.0, 0.400),
    (-np.pi / 2, 0.0, 0.0),
    (np.pi / 2, 0.0, 0.0),
)
FLANGE_D_M = 0.126

#: Exp[licit] LBR iiwa7 table: mass [kg], CoM in S at q = 0 [m], principal moments along S [kg·m²].
LINK_MASS = (2.7426, 4.9464, 2.5451, 4.6376, 1.7140, 2.4272, 0.4219)
LINK_COM_S = (
    (0.0, -0.0187, 0.2541),
    (-0.0002, 0.0140, 0.4225),
    (-0.0002, 0.0195, 0.6509),
    (-0.0002, -0.0091, 0.8260),
    (0.0, -0.0135, 1.0185),
    (-0.0003, -0.0196, 1.1571),
    (0.0, 0.0001, 1.2306),
)
LINK_INERTIA_S = (
    (0.2400, 0.0240, 0.0128),
    (0.0468, 0.0282, 0.0101),
    (0.0200, 0.0200, 0.0600),
    (0.0400, 0.0270, 0.0100),
    (0.0190, 0.0160, 0.0120),
    (0.0070, 0.0060, 0.0050),
    (0.0003, 0.0003, 0.0005),
)

Q_LIMIT = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0])
QD_LIMIT = np.radians([98.0, 98.0, 100.0, 130.0, 140.0, 180.0, 180.0])
TAU_LIMIT = np.array([176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0])
#: Assumed reflected rotor inertia per joint [kg·m²] (see module docstring).
ARMATURE = np.array([0.4, 0.4, 0.2, 0.2, 0.1, 0.05, 0.05])
#: Assumed viscous joint friction [N·m·s/rad] (the iiwa's real friction is not published).
JOINT_FRICTION = 0.5


def brace_mount_rotation(azimuth: float, elevation: float, roll: float) -> NDArray[np.float64]:
    """R_FE (the elbow frame E's axes in the flange frame) of a flange that sits in the direction
    u = (cos el·sin az, sin el, cos el·cos az) from the elbow centre (E axes: x along the forearm, y up
    the humerus, z lateral) with its z axis pointing back along −u, turned by ``roll`` about that axis
    [rad]. (0, 0, 0) is the lateral mount R_x(π); elevation −π/2 puts the flange below the elbow on the
    humerus's long axis, where the humerus's axial rotation is joint 7's."""
    ca, sa, ce, se, cr, sr = (np.cos(azimuth), np.sin(azimuth), np.cos(elevation), np.sin(elevation),
                              np.cos(roll), np.sin(roll))
    ry = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ce, se], [0.0, -se, ce]])  # R_x(−elevation)
    rz = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
    return (ry @ rx @ np.diag([1.0, -1.0, -1.0]) @ rz).T


def _rotation_tuple(r: NDArray) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in r)


#: R_flange→E of a flange approaching the elbow from the humerus's lateral side (E's z = −flange z).
LATERAL_MOUNT = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
#: The default brace mount: approach azimuth, elevation, roll [deg] and bracket shift x, y [m].
MOUNT = (0.0, 0.0, 0.0, 0.0, 0.0)
MOUNT_ROT = _rotation_tuple(brace_mount_rotation(*np.radians(MOUNT[:3])))
MOUNT_SHIFT_M = (MOUNT[3], MOUNT[4])
MAX_SHIFT_M = 0.2  # a longer bracket would be a different tool


def _check_rotation(name: str, value: object) -> None:
    try:
        r = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"Tool.{name} must be a 3×3 rotation matrix, got {value!r}") from None
    if (r.shape != (3, 3) or not np.all(np.isfinite(r)) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6)
            or np.linalg.det(r) < 0):
        raise ValueError(f"Tool.{name} must be a 3×3 rotation matrix, got {value!r}")


@dataclass(frozen=True)
class Tool:
    """What hangs on the flange: F/T sensor, then the elbow brace (SI units)."""

    sensor_mass_kg: float = field(default=0.255, metadata={"help": "F/T sensor mass [kg]"})
    sensor_thickness_m: float = field(default=0.0333, metadata={"help": "F/T sensor height [m]"})
    brace_mass_kg: float = field(default=0.6, metadata={"help": "elbow brace mass [kg]"})
    brace_thickness_m: float = field(default=0.03, metadata={"help": "brace plate + padding [m]"})
    elbow_half_width_m: float = field(default=0.045, metadata={"help": "skin to elbow centre [m]"})
    brace_rot: tuple = field(default=MOUNT_ROT, metadata={"help": "brace/elbow frame E's axes in the flange frame"})
    brace_shift_m: tuple = field(default=MOUNT_SHIFT_M, metadata={
        "help": "elbow centre's offset from the flange axis, flange x, y [m] (a bracket)"})

    def __post_init__(self) -> None:
        for name in ("sensor_mass_kg", "sensor_thickness_m", "brace_mass_kg", "brace_thickness_m",
                     "elbow_half_width_m"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"Tool.{name} must be finite and >= 0, got {value!r}")
        _check_rotation("brace_rot", self.brace_rot)
        shift = np.asarray(self.brace_shift_m, dtype=float)
        if shift.shape != (2,) or not np.all(np.isfinite(shift)) or np.linalg.norm(shift) > MAX_SHIFT_M:
            raise ValueError(f"Tool.brace_shift_m must be 2 finite numbers within {MAX_SHIFT_M} m, "
                             f"got {self.brace_shift_m!r}")

    @property
    def brace_offset_m(self) -> float:
        """Sensor face → elbow centre along the flange z axis [m]."""
        return self.brace_thickness_m + self.elbow_half_width_m

    @property
    def brace_com_in_sensor(self) -> NDArray[np.float64]:
        """Brace CoM in the sensor frame [m]: assumed in the middle of the plate, half way along a bracket."""
        sx, sy = self.brace_shift_m
        return np.array([0.5 * sx, 0.5 * sy, 0.5 * self.brace_thickness_m])

    def sensor_in_flange(self) -> pin.SE3:
        return pin.SE3(np.eye(3), np.array([0.0, 0.0, self.sensor_thickness_m]))

    def brace_in_flange(self) -> pin.SE3:
        """Brace frame E (humerus axes at the elbow centre) in the flange frame."""
        sx, sy = self.brace_shift_m
        return pin.SE3(np.asarray(self.brace_rot, dtype=float),
                       np.array([sx, sy, self.sensor_thickness_m + self.brace_offset_m]))


@dataclass
class IiwaModel:
    """A pinocchio model of the arm (+ tool if built with one) and the frame ids the simulator uses."""

    model: pin.Model
    data: pin.Data
    flange: int
    sensor: int
    brace: int
    with_tool: bool


def _joint_placements() -> list[pin.SE3]:
    out = []
    for alpha, a, d in MDH:
        rot = pin.utils.rotate("x", alpha)
        out.append(pin.SE3(rot, rot @ np.array([a, 0.0, 0.0]) + rot @ np.array([0.0, 0.0, d])))
    return out


def _zero_config_frames() -> list[pin.SE3]:
    """Pose of each joint frame in S at q = 0."""
    frames, pose = [], pin.SE3.Identity()
    for placement in _joint_placements():
        pose = pose * placement
        frames.append(pose)
    return frames


def build(tool: Tool | None = Tool(), gravity_base: NDArray | None = None) -> IiwaModel:
    """The iiwa 7 R800 model; ``tool=None`` leaves sensor and brace massless (what the controller
    knows: only the robot itself is gravity compensated). ``gravity_base`` [m/s²] is gravity in the
    robot base frame (default: base upright, (0, 0, −9.81))."""
    model = pin.Model()
    model.name = "lbr_iiwa7_r800"
    parent = 0
    for i, (placement, pose0) in enumerate(zip(_joint_placements(), _zero_config_frames(), strict=True)):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"A{i + 1}",
                                np.array([TAU_LIMIT[i]]), np.array([QD_LIMIT[i]]),
                                np.array([-Q_LIMIT[i]]), np.array([Q_LIMIT[i]]))
        rot_t = pose0.rotation.T
        com = rot_t @ (np.asarray(LINK_COM_S[i]) - pose0.translation)
        inertia = rot_t @ np.diag(LINK_INERTIA_S[i]) @ pose0.rotation
        model.appendBodyToJoint(parent, pin.Inertia(LINK_MASS[i], com, inertia), pin.SE3.Identity())
    model.armature = ARMATURE.copy()
    tool_geom = tool if tool is not None else Tool()
    flange_in_7 = pin.SE3(np.eye(3), np.array([0.0, 0.0, FLANGE_D_M]))
    sensor_in_7 = flange_in_7 * tool_geom.sensor_in_flange()
    brace_in_7 = flange_in_7 * tool_geom.brace_in_flange()
    if tool is not None:
        # Sensor: a thin cylinder-ish mass centred in its height; brace: point-like plate mass.
        sensor_com = flange_in_7.translation + np.array([0.0, 0.0, 0.5 * tool.sensor_thickness_m])
        model.appendBodyToJoint(parent, pin.Inertia(tool.sensor_mass_kg, sensor_com, np.eye(3) * 1e-4),
                                pin.SE3.Identity())
        brace_com = sensor_in_7.translation + tool.brace_com_in_sensor
        model.appendBodyToJoint(parent, pin.Inertia(tool.brace_mass_kg, brace_com, np.eye(3) * 2e-3),
                                pin.SE3.Identity())
    ids = []
    for name, placement in (("flange", flange_in_7), ("ft_sensor", sensor_in_7), ("brace", brace_in_7)):
        ids.append(model.addFrame(pin.Frame(name, parent, placement, pin.FrameType.OP_FRAME)))
    if gravity_base is not None:
        g = np.asarray(gravity_base, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity_base must be 3 finite numbers, got {gravity_base!r}")
        model.gravity = pin.Motion(g, np.zeros(3))
    return IiwaModel(model, model.createData(), ids[0], ids[1], ids[2], tool is not None)


def limit_margin(q: NDArray) -> tuple[float, int]:
    """Smallest distance of any joint to its position limit [rad] and that joint's index (0-based)."""
    margins = Q_LIMIT - np.abs(q)
    j = int(np.argmin(margins))
    return float(margins[j]), j


def frame_pose(robot: IiwaModel, q: NDArray, frame: int) -> pin.SE3:
    pin.framesForwardKinematics(robot.model, robot.data, q)
    return robot.data.oMf[frame].copy()


def solve_ik(robot: IiwaModel, target: pin.SE3, q0: NDArray, frame: int | None = None,
             iters: int = 300, posture_gain: float = 0.05) -> tuple[NDArray, float]:
    """Damped least-squares IK of ``frame`` (default: brace) to ``target``, joints kept in limits and
    the redundancy used to keep joints 5 and 7 near 0. Returns (q, final pose error norm)."""
    frame = robot.brace if frame is None else frame
    q = np.clip(np.asarray(q0, dtype=float).copy(), -Q_LIMIT * 0.98, Q_LIMIT * 0.98)
    err_norm = np.inf
    for _ in range(iters):
        pin.framesForwardKinematics(robot.model, robot.data, q)
        err = pin.log6(robot.data.oMf[frame].actInv(target)).vector
        err_norm = float(np.linalg.norm(err))
        if err_norm < 1e-6:
            break
        jac = pin.computeFrameJacobian(robot.model, robot.data, q, frame, pin.LOCAL)
        jjt = jac @ jac.T + 1e-4 * np.eye(6)
        step = jac.T @ np.linalg.solve(jjt, err)
        null = np.eye(N_JOINTS) - jac.T @ np.linalg.solve(jjt, jac)
        posture = -0.2 * q / Q_LIMIT   # all joints gently towards mid-range ...
        posture[[4, 6]] = -q[[4, 6]]    # ... joints 5 and 7 firmly (thesis V-B: they hit their limits)
        q = np.clip(q + step + posture_gain * null @ posture, -Q_LIMIT * 0.98, Q_LIMIT * 0.98)
    return q, err_norm
