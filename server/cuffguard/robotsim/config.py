"""Configuration of a simulated set-up: robot tool, patient, placement, coupling, gains, watchdog.

All SI units (m, kg, s, N, N·m, rad). :func:`brace_geometry` derives the
:class:`~cuffguard.biomech.robot_angles.BraceGeometry` the server needs to convert this set-up's
robot states into shoulder angles and arm wrenches.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cuffguard.biomech import robot_angles as ra
from cuffguard.robotsim import iiwa
from cuffguard.robotsim.impedance import NullSpaceGains, check_gains
from cuffguard.robotsim.patient import PatientParams


@dataclass(frozen=True)
class Placement:
    """Where the patient sits relative to the robot: GH centre in the base [m], the patient's turn about
    the vertical from facing the robot [deg], and the robot base's mount roll, pitch, yaw in the room
    [deg] (:mod:`cuffguard.robotsim.placement`; the patient is upright in the room)."""

    shoulder_pos: tuple
    patient_yaw_deg: float = 0.0
    mount_rpy_deg: tuple = (0.0, 0.0, 0.0)
    #: How the brace sits on the flange: approach azimuth, elevation, roll [deg] and bracket shift x, y [m]
    #: (:func:`cuffguard.robotsim.iiwa.brace_mount_rotation`); zeros = the lateral mount.
    brace_mount: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R_BP, p_BP [m], gravity in the base [m/s²])."""
        from cuffguard.robotsim.placement import setup

        roll, pitch, yaw = np.radians(self.mount_rpy_deg)
        r_bp, p_bp, g_b = setup(self.shoulder_pos, np.radians(self.patient_yaw_deg) - yaw, roll, pitch)
        return r_bp, p_bp, g_b

    def tool(self, base: iiwa.Tool | None = None) -> iiwa.Tool:
        """``base`` (default: the default tool) with this placement's brace mount."""
        from cuffguard.robotsim.placement import tool_of

        return tool_of(np.asarray(self.brace_mount, dtype=float), base)


#: The searched placement (``python -m cuffguard.robotsim.placement --seed 1 --maxiter 8``, then a local
#: differential evolution over the 125 test poses ±0.15 m / ±30° around it; docs/kuka-sim.md): robot
#: hung from above, base 0.38 m in front of, 0.35 m above and 0.74 m to the right of the GH centre,
#: its z axis tilted 42° from straight down; the patient turned −89.4° about the vertical.
SEARCHED_POS = (-0.68, -0.007, 0.603)
SEARCHED_YAW = -89.409
SEARCHED_RPY = (138.781, 8.385, 0.0)
#: The best placement + brace mount found (docs/kuka-sim.md, "Workspace and placement"): differential evolution over
#: placement and mount (``python -m cuffguard.robotsim.placement --mount --seed 0 --maxiter 40``), then a
#: compass search on the 125 poses (``--polish``). The brace is held by a 13 cm bracket from a flange beside
#: the distal upper arm (flange 8 cm up the humerus and 13 cm lateral of the elbow centre, pointing down
#: and in); the robot hangs from above and behind (base 0.44 m behind, 0.74 m above, 0.25 m lateral of
#: the GH centre, its z axis 117° from straight up). 102 of 125 (0.816), 47 of the bot's 48.
MOUNT_SEARCHED_POS = (0.0511, -0.5184, 0.7343)
MOUNT_SEARCHED_YAW = 98.0205
MOUNT_SEARCHED_RPY = (118.2687, -19.19, 0.0)
MOUNT_SEARCHED_BRACE = (-26.1557, 63.2412, 145.248, 0.0822, 0.1032)
#: Named placements. ``facing``: patient facing an upright robot, GH 0.7 m in front, 0.55 m to the
#: robot's right, 0.35 m above the mounting plane, brace on the lateral mount (49 of the 125 thesis
#: range-of-motion poses, 44 of the wandering bot's 48 box poses); it is the lab set-up that
#: :class:`~cuffguard.biomech.robot_angles.BraceGeometry`'s defaults describe (:data:`LAB_PLACEMENT`),
#: the fallback for a robot that does not report its set-up. ``searched`` was chosen by differential
#: evolution over GH position, patient yaw and mount roll/pitch for the fraction of the 125 poses the
#: robot reaches with a 100 N margin (:mod:`cuffguard.robotsim.reach`): 80 of 125 (0.64), but only
#: 36 of the bot's 48. ``mount_searched`` (above) reaches the most, 102 of 125 and 47 of 48, so it
#: is the simulator's default (:data:`DEFAULT_PLACEMENT`); the simulated robot reports it to the
#: server in its ``info`` (``DeviceInfo.setup``), which the server uses over the lab defaults.
PLACEMENTS: dict[str, Placement] = {
    "searched": Placement(shoulder_pos=SEARCHED_POS, patient_yaw_deg=SEARCHED_YAW, mount_rpy_deg=SEARCHED_RPY),
    "facing": Placement(shoulder_pos=(0.70, -0.55, 0.35)),
    "mount_searched": Placement(shoulder_pos=MOUNT_SEARCHED_POS, patient_yaw_deg=MOUNT_SEARCHED_YAW,
                                mount_rpy_deg=MOUNT_SEARCHED_RPY, brace_mount=MOUNT_SEARCHED_BRACE),
}
DEFAULT_PLACEMENT = "mount_searched"
LAB_PLACEMENT = "facing"


def _default_arrays() -> tuple[tuple, tuple, tuple]:
    """(R_BP, p_BP [m], gravity in B [m/s²]) of :data:`DEFAULT_PLACEMENT`, as the tuples SimConfig holds."""
    r, p, g = PLACEMENTS[DEFAULT_PLACEMENT].arrays()
    return tuple(map(tuple, r)), tuple(p), tuple(g)


_DEFAULT_ROT, _DEFAULT_POS, _DEFAULT_GRAVITY = _default_arrays()


@dataclass(frozen=True)
class Coupling:
    """Brace padding/soft tissue between robot brace and patient elbow (N/m, N·s/m, N·m/rad, N·m·s/rad)."""

    k_lin: float = 4000.0
    d_lin: float = 60.0
    k_rot: float = 40.0
    d_rot: float = 0.8


@dataclass(frozen=True)
class SimConfig:
    dt: float = 1e-3
    seed: int = 0
    #: The set-up: tool (with its brace mount) and P in B, by default :data:`DEFAULT_PLACEMENT`'s.
    tool: iiwa.Tool = field(default_factory=lambda: PLACEMENTS[DEFAULT_PLACEMENT].tool())
    shoulder_pos: tuple = _DEFAULT_POS
    shoulder_rot: tuple = _DEFAULT_ROT
    gravity_base: tuple = _DEFAULT_GRAVITY
    patient: PatientParams | None = field(default_factory=PatientParams)
    coupling: Coupling = field(default_factory=Coupling)
    stiffness: tuple = (300.0, 300.0, 300.0, 10.0, 10.0, 10.0)
    damping: tuple = (40.0, 40.0, 40.0, 1.5, 1.5, 1.5)
    hold_gains: tuple = (1500.0, 1500.0, 1500.0, 60.0, 60.0, 60.0)
    compliant_gains: tuple = (100.0, 100.0, 100.0, 4.0, 4.0, 4.0)
    deadband_rad: float = np.radians(3.0)
    heartbeat_timeout_s: float = 0.2
    require_heartbeat: bool = False
    start_angles: tuple = (np.radians(30.0), np.radians(45.0), np.radians(10.0))
    nullspace: NullSpaceGains = field(default_factory=NullSpaceGains)
    geometry: ra.BraceGeometry = field(init=False, repr=False, compare=False, default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if not 0 < self.dt <= 0.01:
            raise ValueError(f"dt must be in (0, 0.01] s, got {self.dt}")
        check_gains(self.stiffness, self.damping)
        if self.heartbeat_timeout_s <= 0:
            raise ValueError("heartbeat_timeout_s must be positive")
        object.__setattr__(self, "geometry", brace_geometry(self))


def brace_geometry(cfg: SimConfig) -> ra.BraceGeometry:
    """The :class:`~cuffguard.biomech.robot_angles.BraceGeometry` the server needs for this set-up."""
    t = cfg.tool
    humerus = cfg.patient.upper_arm_m if cfg.patient is not None else PatientParams().upper_arm_m
    return ra.BraceGeometry(
        shoulder_rot=cfg.shoulder_rot, shoulder_pos=cfg.shoulder_pos, humerus_m=humerus,
        brace_in_flange_rot=tuple(map(tuple, t.brace_in_flange().rotation)),
        brace_in_flange_pos=tuple(t.brace_in_flange().translation),
        sensor_in_flange_pos=tuple(t.sensor_in_flange().translation),
        brace_mass_kg=t.brace_mass_kg, brace_com_in_sensor=tuple(t.brace_com_in_sensor),
        gravity_base=cfg.gravity_base,
    )


def tool_from_geometry(geometry: ra.BraceGeometry) -> iiwa.Tool:
    """The iiwa :class:`~cuffguard.robotsim.iiwa.Tool` a reported set-up describes (the inverse of
    :func:`brace_geometry` for the frames; the sensor's mass is not reported and keeps its default).

    The brace frame on the flange fixes the brace rotation, bracket shift and sensor face → elbow centre
    offset; the brace's centre of mass (half its plate thickness above the sensor) splits that offset
    into plate and elbow half-width. ValueError if the geometry has no such tool (brace below the
    sensor face, bracket shift beyond :data:`~cuffguard.robotsim.iiwa.MAX_SHIFT_M`)."""
    p_fe = np.asarray(geometry.brace_in_flange_pos, dtype=float)
    sensor = float(np.asarray(geometry.sensor_in_flange_pos, dtype=float)[2])
    offset = float(p_fe[2]) - sensor
    if not offset >= 0.0 or not sensor >= 0.0:
        raise ValueError(f"the brace sits {offset:.4f} m from the sensor face and the sensor {sensor:.4f} m from "
                         "the flange along its axis: no iiwa tool has that")
    plate = min(max(2.0 * float(np.asarray(geometry.brace_com_in_sensor, dtype=float)[2]), 0.0), offset)
    return iiwa.Tool(sensor_thickness_m=sensor, brace_mass_kg=float(geometry.brace_mass_kg), brace_thickness_m=plate,
                     elbow_half_width_m=offset - plate, brace_rot=tuple(map(tuple, geometry.brace_in_flange_rot)),
                     brace_shift_m=(float(p_fe[0]), float(p_fe[1])))
