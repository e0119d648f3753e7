"""Camera-mode sessions: one skeleton frame → the muscle model's shoulder angles **and** Jang's
torque-level stream, side by side.

For a session on a ``skeleton`` device the runner hands every frame to :meth:`CameraStage.angles_of`:

* joints below ``min_confidence`` (default 0.5) or non-finite are dropped
  (:func:`cuffguard.biomech.camera_stream.frame_joints`); nothing is filled in;
* :class:`~cuffguard.biomech.skeleton_model_angles.SkeletonModelAngles` gives (plane_elv,
  shoulder_elv, axial_rot) [rad] in the muscle model's coordinates (the one conversion the robot path
  uses, ``biomech/model_angles.py``) → the runner's muscle stage (RMR + Peternel, no external force)
  and the game, exactly as a robot's angles; an unusable frame gives None and is not observed;
* :class:`~cuffguard.biomech.camera_stream.CameraStream` (Jang et al. CHI 2017, the defaults of
  ``cuffguard analyze skeleton``) gives shoulder torque, %MVC, M_A/M_R/M_F, Borg estimate and CE,
  with the patient's segment lengths, sex, mass and T_max and the F/R in force
  (:func:`resolve_calibration`). Over a recording it equals the offline analysis of the frames it saw.

Per game frame the runner stores :data:`COLUMNS` (names of ``analyze skeleton``'s CSV; ``ce`` is CE
[%]) from the newest frame: when that frame was unusable (dropped, low confidence, collapsed), they are
NaN and ``camera_frame_ok`` is 0 — marked, never carried over. ``camera_frames_skipped`` counts them.
The clinician frame's ``camera`` field carries the same values (null when the newest frame was unusable).

Frame times are the capture times (``t_ns``) relative to the first frame the session saw. The
per-frame TCM integration is the reference's explicit Euler step, stable for frame gaps up to
2/L_D = 0.2 s; a longer tracking gap is recorded as a ``camera_gap`` event (see docs/camera-sessions.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cuffguard.biomech.camera_pipeline import CameraConfig
from cuffguard.biomech.camera_stream import CameraSample, CameraStream, frame_joints
from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.biomech.skeleton_model_angles import SkeletonModelAngles
from cuffguard.bus import codec
from cuffguard.bus.messages import Message, Skeleton
from cuffguard.fatigue.tcm import TCMParams
from cuffguard.session.device_setup import angles_of
from cuffguard.store.calibrations import CalibrationRepository
from cuffguard.store.db import Database

#: Torque-level columns a camera session adds to its samples (names of ``analyze skeleton``'s CSV).
TORQUE_COLUMNS = ("shoulder_torque_nm", "mvc_pct", "ma_pct", "mr_pct", "mf_pct", "borg", "ce")
COLUMNS = (*TORQUE_COLUMNS, "camera_frame_ok", "camera_frames_skipped")
#: Jang et al. 2017, all subjects (the reference computation's F and R) when no F/R fit exists.
DEFAULT_F, DEFAULT_R = 0.0146, 0.0022
#: Above this frame gap the per-frame Euler step of the TCM (L_D = 10) is no longer stable [s].
EULER_GAP_S = 0.2
NO_TMAX = ("this patient has no T_max: run a strength test (POST /api/v1/patients/{id}/strength-tests), "
           "enter a dynamometer result, or set tmax_nm on the patient; a camera session's %MVC needs it")


@dataclass(frozen=True)
class CameraCalibration:
    """What the torque level runs with, and where each value came from (stored in the start event)."""

    tmax_nm: float
    F: float
    R: float
    tmax_source: str  # "patient" | "calibration <id>"
    fr_source: str  # "calibration <id>" | "default (Jang 2017)"
    fr_calibration_id: int | None

    def to_json(self) -> dict:
        return {"tmax_nm": self.tmax_nm, "F": self.F, "R": self.R, "tmax_source": self.tmax_source,
                "fr_source": self.fr_source, "fr_calibration_id": self.fr_calibration_id}


def resolve_calibration(db: Database, patient, calibration_id: int | None = None) -> CameraCalibration:
    """T_max: the patient's ``tmax_nm``, else the newest ``tmax`` calibration; F/R: the ``fr_fit``
    calibration ``calibration_id`` (must be this patient's), else the newest, else Jang's defaults.
    ValueError with the reason when there is no T_max or the calibration id does not fit."""
    repo = CalibrationRepository(db)
    tmax, tmax_source = getattr(patient, "tmax_nm", None), "patient"
    if tmax is None:
        cal = repo.latest(patient.id, "tmax")
        if cal is not None and isinstance(cal.values.get("tmax_nm"), int | float):
            tmax, tmax_source = float(cal.values["tmax_nm"]), f"calibration {cal.id}"
    if tmax is None:
        raise ValueError(NO_TMAX.replace("{id}", str(patient.id)))
    if calibration_id is not None:
        fr = next((c for c in repo.list(patient.id) if c.id == calibration_id), None)
        if fr is None or fr.kind != "fr_fit":
            raise ValueError(f"calibration {calibration_id} is not an F/R fit of patient {patient.id}")
    else:
        fr = repo.latest(patient.id, "fr_fit")
    if fr is None:
        return CameraCalibration(float(tmax), DEFAULT_F, DEFAULT_R, tmax_source, "default (Jang 2017)", None)
    return CameraCalibration(float(tmax), float(fr.values["F"]), float(fr.values["R"]), tmax_source,
                             f"calibration {fr.id}", fr.id)


def camera_config(patient, tmax_nm: float, F: float = DEFAULT_F, R: float = DEFAULT_R,
                  held_kg: float = 0.0) -> CameraConfig:
    """The patient's camera pipeline: ``analyze skeleton``'s defaults with their body and rates."""
    return CameraConfig(side=patient.side, sex=patient.sex, mass_kg=float(patient.mass_kg), tmax_nm=float(tmax_nm),
                        upper_arm_m=float(patient.upper_arm_m), forearm_m=float(patient.forearm_m),
                        hand_m=float(patient.hand_m), held_kg=float(held_kg), tcm=TCMParams(F=F, R=R))


def skeleton_joints(msg: Skeleton, min_confidence: float = 0.5) -> dict[str, NDArray[np.float64]]:
    """Joint name → position [m] of a ``skeleton`` message, confident and finite joints only."""
    return frame_joints(list(msg.joints), codec.array(msg, "positions"), codec.array(msg, "confidence"),
                        min_confidence)


class CameraStage:
    """The per-session camera state (module docstring); loop thread only."""

    columns = COLUMNS

    def __init__(self, config: CameraConfig, calibration: CameraCalibration | None = None,
                 min_confidence: float = 0.5) -> None:
        if not 0.0 <= min_confidence <= 1.0:
            raise ValueError(f"min_confidence must lie in [0, 1], got {min_confidence!r}")
        self.config, self.min_confidence = config, min_confidence
        self.calibration = calibration
        self.stream = CameraStream(config)
        self.angles = SkeletonModelAngles(config.side)
        self.latest: CameraSample | None = None
        self.frame_ok: bool | None = None
        self.skipped = 0
        self.gaps: list[tuple[float, float]] = []  # (t_s, gap_s) of gaps > EULER_GAP_S
        self._t0_ns: int | None = None
        self._last_t: float | None = None

    def angles_of(self, msg: Message, setup: BraceGeometry | None = None) -> NDArray[np.float64] | None:
        """Model angles of a skeleton frame (None when unusable); other messages as ``device_setup``."""
        if not isinstance(msg, Skeleton):
            return angles_of(msg, setup)
        if self._t0_ns is None:
            self._t0_ns = int(msg.t_ns)
        t = (int(msg.t_ns) - self._t0_ns) * 1e-9
        if self._last_t is not None and t <= self._last_t:
            return None  # a repeated or out-of-order frame: the newest one already counted
        joints = skeleton_joints(msg, self.min_confidence)
        sample = self.stream.step(joints, t)
        if sample is not None:
            if self.latest is not None and t - self.latest.t_s > EULER_GAP_S:
                self.gaps.append((t, t - self.latest.t_s))
            self.latest = sample
        else:
            self.skipped += 1
        self._last_t = t
        self.frame_ok = sample is not None
        found = self.angles(joints)
        return None if found is None else found.q

    def values(self) -> NDArray[np.float64]:
        """One row of :data:`COLUMNS` from the newest frame (NaN when it was unusable or none came)."""
        ok = self.frame_ok
        torque = [math.nan] * len(TORQUE_COLUMNS)
        if ok and self.latest is not None:
            torque = list(self.latest.camera_fields().values())
        return np.array([*torque, math.nan if ok is None else float(ok), float(self.skipped)])

    def fields(self) -> dict[str, float] | None:
        """The session frame's ``camera`` object, or None when the newest frame was unusable."""
        if not self.frame_ok or self.latest is None:
            return None
        return {k: float(v) for k, v in self.latest.camera_fields().items()}

    def summary(self) -> dict:
        """The torque level at the end of a session (the newest usable frame's values, frame counts,
        the calibration used): it kept running through pauses, when no samples were stored."""
        out: dict = {"frames_used": self.stream.frames_used, "frames_skipped": self.skipped,
                     "camera_t_s": None if self.latest is None else round(self.latest.t_s, 4)}
        if self.latest is not None:
            out.update({k: float(v) for k, v in self.latest.camera_fields().items()})
        if self.calibration is not None:
            out["calibration"] = self.calibration.to_json()
        return out

    def take_gaps(self) -> list[tuple[float, float]]:
        gaps, self.gaps = self.gaps, []
        return gaps


def camera_stage_for(db: Database, mode: str, device_kind: str | None, patient, config: dict) -> CameraStage | None:
    """The stage of a camera session on a skeleton device (None otherwise); ValueError without T_max."""
    if mode != "camera" or device_kind != "skeleton" or patient is None:
        return None
    cal = resolve_calibration(db, patient, config.get("calibration_id"))
    return CameraStage(camera_config(patient, cal.tmax_nm, cal.F, cal.R), cal)
