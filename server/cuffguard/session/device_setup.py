"""A device's set-up and what its messages mean for the shoulder: angles and the wrench on the arm.

The bus carries what a device measures (a robot's flange pose and F/T wrench, a tracker's angles);
turning that into shoulder angles needs the set-up: where the patient's shoulder sits in the robot
base and where the brace sits on the flange (:class:`~cuffguard.biomech.robot_angles.BraceGeometry`).
It is per device and per session (a clinician places the patient), stored with the session as JSON;
:func:`robot_setup` fills the fields left out from the lab defaults and the patient's upper-arm length.
"""

from __future__ import annotations

import functools
import json
import logging
import time
from collections.abc import Mapping
from dataclasses import fields

import numpy as np
from numpy.typing import NDArray

from cuffguard.biomech.robot_angles import BraceGeometry, arm_wrench_from_sensor, flange_to_angles
from cuffguard.bus import codec
from cuffguard.bus.messages import Message, RobotState, ShoulderAngles, Skeleton
from cuffguard.session.device_hub import DeviceState

log = logging.getLogger(__name__)

SETUP_FIELDS = tuple(f.name for f in fields(BraceGeometry) if not f.name.startswith("_"))
_DEFAULT = BraceGeometry()


def robot_setup(overrides: Mapping[str, object] | None = None, humerus_m: float | None = None) -> BraceGeometry:
    """The brace geometry from JSON-like ``overrides`` (unknown keys → ValueError) over the lab defaults."""
    values = dict(overrides or {})
    unknown = sorted(set(values) - set(SETUP_FIELDS))
    if unknown:
        raise ValueError(f"unknown robot set-up fields {unknown}; known: {list(SETUP_FIELDS)}")
    if humerus_m is not None and "humerus_m" not in values:
        values["humerus_m"] = float(humerus_m)
    out: dict[str, object] = {}
    for name, value in values.items():
        expected = np.shape(getattr(_DEFAULT, name))
        if isinstance(value, list | tuple):
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"robot set-up {name} must be numbers") from None
            if arr.shape != expected:
                raise ValueError(f"robot set-up {name} must have shape {list(expected)}, got {list(arr.shape)}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"robot set-up {name} must be finite numbers")
            out[name] = tuple(map(tuple, arr)) if arr.ndim == 2 else tuple(float(x) for x in arr)
        else:
            if expected != ():
                raise ValueError(f"robot set-up {name} must have shape {list(expected)}, got a number")
            try:
                out[name] = number = float(value)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise ValueError(f"robot set-up {name} must be a number") from None
            if not np.isfinite(number):
                raise ValueError(f"robot set-up {name} must be finite")
    try:
        return BraceGeometry(**out)  # type: ignore[arg-type]
    except TypeError as exc:
        raise ValueError(f"bad robot set-up: {exc}") from None


#: Where a robot session's set-up came from: the key its start event carries (``robot_setup_source``)
#: and the text it shows the clinician (``robot_setup``).
SETUP_SOURCES = {"session": "set by the session", "robot": "reported by the robot",
                 "lab_defaults": "lab defaults (the robot reported none)"}


def setup_source(session_overrides: dict | None, reported: dict) -> str:
    """The :data:`SETUP_SOURCES` key for a session's set-up: its own overrides win over the robot's
    report, which wins over the lab defaults (as :class:`~cuffguard.session.manager.SessionManager` merges
    them; partial overrides still name the session)."""
    if session_overrides:
        return "session"
    return "robot" if reported else "lab_defaults"


def reported_setup(state: DeviceState | None) -> dict:
    """The set-up a device reported in its ``info`` (``DeviceInfo.setup``), or {} when it gave none.

    Only the known brace fields are taken; a malformed report is ignored (logged), never guessed at."""
    text = "" if state is None else state.setup
    if not text:
        return {}
    try:
        values = json.loads(text)
        if not isinstance(values, dict):
            raise ValueError("not a JSON object")
        robot_setup(values)  # validates names and numbers
    except ValueError as exc:
        log.warning("ignoring the set-up device %s reported: %s", state.id if state else "?", exc)
        return {}
    return values


@functools.lru_cache(maxsize=32)
def _geometry_of_report(text: str) -> BraceGeometry:
    return robot_setup(json.loads(text))


def device_geometry(state: DeviceState | None) -> BraceGeometry:
    """The brace geometry a device's frames are read with when no session says otherwise: its reported
    set-up over the lab defaults (one geometry per distinct report, kept: the live preview calls this
    for every frame)."""
    values = reported_setup(state)
    return _geometry_of_report(json.dumps(values, sort_keys=True)) if values else _DEFAULT


def setup_json(geom: BraceGeometry) -> dict:
    """JSON-ready fields of a brace geometry (SI units)."""
    out = {}
    for name in SETUP_FIELDS:
        value = getattr(geom, name)
        out[name] = np.asarray(value, dtype=float).tolist() if isinstance(value, tuple) else float(value)
    return out


def angles_of(msg: Message, setup: BraceGeometry | None = None) -> NDArray[np.float64] | None:
    """Shoulder angles (pe, se, ar) [rad] a message gives, or None (e.g. a raw skeleton)."""
    if isinstance(msg, ShoulderAngles):
        return np.array(codec.array(msg, "angles"), dtype=float)
    if isinstance(msg, RobotState):
        return flange_to_angles(codec.array(msg, "flange_pose"), setup or BraceGeometry())
    return None


def arm_wrench_of(msg: Message, setup: BraceGeometry | None = None) -> NDArray[np.float64] | None:
    """External wrench on the arm at the elbow, P axes (force N, torque N·m), for robot states; else None."""
    if isinstance(msg, RobotState):
        return arm_wrench_from_sensor(codec.array(msg, "wrench"), codec.array(msg, "flange_pose"),
                                      setup or BraceGeometry())
    return None


def device_state_payload(state: DeviceState | None, setup: BraceGeometry | None = None) -> dict | None:
    """The ``device_state`` WebSocket payload (``shared/schemas/ws_device_state``) of a hub snapshot."""
    if state is None:
        return None
    msg = None if state.latest is None else state.latest.msg
    angles = None
    # A robot's flange poses mean nothing until its info says where it stands: no angles rather than wrong ones.
    if msg is not None and not (isinstance(msg, RobotState) and setup is None and not state.info_seen):
        try:
            a = angles_of(msg, setup or device_geometry(state))
            if a is None and isinstance(msg, Skeleton):  # camera devices: a stateless preview (issue 15)
                from cuffguard.session.skeleton_preview import skeleton_preview_angles
                a = skeleton_preview_angles(msg)
            angles = None if a is None else [float(x) for x in a]
        except ValueError:  # a pose the set-up cannot convert: show none rather than a wrong one
            angles = None
    return {
        "type": "device_state",
        "device_id": state.id,
        "kind": state.kind,
        "online": state.online,
        "seq": -1 if msg is None else msg.seq,
        "t_ns": 0 if msg is None else msg.t_ns,
        "server_t_ns": time.time_ns(),
        "angles_rad": angles,
        "wrench": codec.array(msg, "wrench").tolist() if isinstance(msg, RobotState) else None,
        "robot_mode": msg.mode if isinstance(msg, RobotState) else None,
    }
