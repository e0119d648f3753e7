"""Message types of the bus, one msgspec Struct each (the schemas live in ``shared/schemas/``).

Every message carries ``v`` (schema version), ``seq`` (per-publisher sequence number, starting at 0)
and ``t_ns`` (the sender's wall clock, ns since the Unix epoch). Numeric arrays travel as raw
little-endian buffers (``bytes``); :data:`ARRAYS` gives each one's dtype and shape, where a shape entry
may name an integer-valued field (``"joints"`` → ``len(msg.joints)``). Angles are radians, lengths
metres, forces newtons, torques newton-metres (``shared/units.md``).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import msgspec

SCHEMA_VERSION = 1

ArraySpec = tuple[str, tuple[int | str, ...], bool]  # dtype, shape, must be finite


class Message(msgspec.Struct, tag_field="type", kw_only=True, forbid_unknown_fields=True):
    v: int
    seq: int
    t_ns: int

    ARRAYS: ClassVar[dict[str, ArraySpec]] = {}


class ShoulderAngles(Message, tag="angles"):
    """Measured shoulder angles (plane of elevation, elevation, axial rotation) [rad]."""

    angles: bytes
    source: str = ""

    ARRAYS: ClassVar[dict[str, ArraySpec]] = {"angles": ("<f8", (3,), True)}


class PoseIntent(Message, tag="input"):
    """A wished-for shoulder pose [rad] from a browser, a bot or a script (drives a virtual patient)."""

    angles: bytes
    source: str = ""

    ARRAYS: ClassVar[dict[str, ArraySpec]] = {"angles": ("<f8", (3,), True)}


class Skeleton(Message, tag="skeleton"):
    """Tracked joint positions [m] in the tracker frame (y up); NaN rows mark joints not tracked."""

    joints: list[str]
    positions: bytes
    confidence: bytes

    ARRAYS: ClassVar[dict[str, ArraySpec]] = {
        "positions": ("<f8", ("joints", 3), False),
        "confidence": ("<f4", ("joints",), False),
    }


RobotMode = Literal["impedance", "hold", "compliant", "compliant_hold"]


class RobotState(Message, tag="robot_state"):
    """State of a robot arm holding the patient's elbow brace.

    ``q``/``qd``/``tau`` [rad, rad/s, N·m] per joint; ``flange_pose`` = position [m] + unit quaternion
    (w, x, y, z) of the flange in the robot base; ``wrench`` = force [N] and torque [N·m] measured in the
    F/T sensor frame; ``limit_margin_rad`` = smallest distance of any joint to its limit and
    ``limit_joint`` that joint (0-based, −1 unknown); ``rom_margin_rad`` = signed distance of the shoulder
    angles to the commanded range of motion (negative = outside, None = no ROM set); ``stiffness``/
    ``damping`` = the impedance in effect (N/m ×3, N·m/rad ×3; N·s/m ×3, N·m·s/rad ×3).
    """

    q: bytes
    qd: bytes
    tau: bytes
    flange_pose: bytes
    wrench: bytes
    mode: RobotMode
    heartbeat_ok: bool
    unreachable: bool = False
    limit_margin_rad: float = 0.0
    sim_time_s: float = 0.0
    note: str = ""
    limit_joint: int = -1
    rom_margin_rad: float | None = None
    stiffness: bytes | None = None
    damping: bytes | None = None

    ARRAYS: ClassVar[dict[str, ArraySpec]] = {
        "q": ("<f8", (7,), True),
        "qd": ("<f8", (7,), True),
        "tau": ("<f8", (7,), True),
        "flange_pose": ("<f8", (7,), True),
        "wrench": ("<f8", (6,), True),
        "stiffness": ("<f8", (6,), True),
        "damping": ("<f8", (6,), True),
    }


RobotCommand = Literal["heartbeat", "set_impedance", "hold", "compliant", "compliant_hold", "resume", "set_rom"]


class RobotCmd(Message, tag="robot_cmd"):
    """A command to a robot.

    ``compliant_hold`` holds the brace compliantly now (what the watchdog does when heartbeats stop; the
    server sends it when a session pauses or ends); ``set_impedance`` uses ``stiffness`` (N/m ×3,
    N·m/rad ×3) and ``damping`` (N·s/m ×3, N·m·s/rad ×3); ``set_rom`` uses ``rom`` = [[lo, hi] × (pe, se,
    ar)] [rad]."""

    command: RobotCommand
    stiffness: bytes | None = None
    damping: bytes | None = None
    rom: bytes | None = None

    ARRAYS: ClassVar[dict[str, ArraySpec]] = {
        "stiffness": ("<f8", (6,), True),
        "damping": ("<f8", (6,), True),
        "rom": ("<f8", (3, 2), True),
    }


DeviceKind = Literal["angles", "skeleton", "robot"]


class DeviceInfo(Message, tag="device_info"):
    """What an adapter says about itself when the server asks ``cuffguard/device/<id>/info``."""

    device_id: str
    kind: DeviceKind
    adapter: str
    rate_hz: float
    #: The device's set-up as a JSON object text ("" = none): for robots the brace geometry fields of
    #: :class:`cuffguard.biomech.robot_angles.BraceGeometry` (SI units) that place the patient's
    #: shoulder in the robot base; the server uses them unless a session gives its own ``robot_setup``.
    setup: str = ""


#: key name (see :mod:`cuffguard.bus.keys`) -> message type travelling on it.
BY_KEY: dict[str, type[Message]] = {
    "angles": ShoulderAngles,
    "input": PoseIntent,
    "skeleton": Skeleton,
    "robot_state": RobotState,
    "robot_cmd": RobotCmd,
    "info": DeviceInfo,
}

ALL_TYPES: tuple[type[Message], ...] = (ShoulderAngles, PoseIntent, Skeleton, RobotState, RobotCmd, DeviceInfo)
