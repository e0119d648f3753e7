"""Jang et al. (CHI 2017) camera path, pure: tracked joint positions → shoulder torque, %MVC,
TCM states, estimated Borg rating and Consumed Endurance.

The default configuration reproduces Jang et al.'s reference implementation (CHI 2017 code
release), to which their published F = 0.0146, R = 0.0022 were fitted:

1. Segment lengths: given, or the recording's own mean distances Shoulder–Elbow, Elbow–Wrist and
   Wrist–HandTip (without a HandTip, twice Wrist–Hand: the Kinect v2 Hand joint sits mid-hand).
2. De Leva body-segment parameters with the hand measured to the fingertip, a held weight added to
   the hand's mass, forearm + hand as link 4 (``segments``); the Table 3 arm (``arm4``).
3. Body frame from SpineShoulder and the side's Shoulder with x0 straight down and gravity
   9.80655 m/s² along it (``frame_mode="reference"``); joint angles from the Shoulder, Elbow and
   Hand joints (``forearm_end="hand"``), continuous and held through the singular postures within
   ``singular_deg`` (``skeleton_angles``).
4. Raw angles; q̇, q̈ by backward differences over each frame's own dt, a causal 11-sample moving
   average on q̇ and q̈ only (``filters``, mode "reference"); RNEA joint torques and
   T = |τ_0..2| (``arm4``), not filtered.
5. TL = %MVC = 100·T/T_max → TCM by one Euler step per frame from the third frame on
   (``fatigue.tcm.simulate_per_frame``), Borg = 0.0875·M_F (``fatigue.borg``), CE
   (``fatigue.consumed_endurance``).

Named options change single steps (docs/validation.md lists what each changes): ``filters`` mode
"smoothed" (causal average on the angles too, for noisy trackers) or "zero_phase" (offline centred
averages, the earlier CuffGuard default); ``frame_mode`` "trunk"/"gravity"; ``forearm_end="wrist"``;
``hand_to="met3"``; ``tcm_integrator="substeps"``. ``camera_stream.CameraStream`` runs the causal
modes one frame at a time with the same results.

Units: positions m, time s, torque N·m, all percentages in %.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from cuffguard.biomech.arm4 import build_arm4, shoulder_torque
from cuffguard.biomech.filters import FilterConfig, backward_difference, moving_average, time_derivative
from cuffguard.biomech.segments import ArmParams, HandTo, arm_params
from cuffguard.biomech.skeleton_angles import (
    GRAVITY_Y_DOWN_REFERENCE,
    FrameMode,
    Side,
    angles_from_joints,
    body_frames,
    reference_frames,
)
from cuffguard.fatigue.borg import borg_from_mf
from cuffguard.fatigue.consumed_endurance import consumed_endurance
from cuffguard.fatigue.tcm import TCMParams, simulate, simulate_per_frame

TRUNK_JOINTS = ("SpineShoulder", "SpineMid", "ShoulderLeft", "ShoulderRight")
ForearmEnd = Literal["hand", "wrist"]
TCMIntegrator = Literal["per_frame", "substeps"]


def _check_side(side: str) -> str:
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    return side.capitalize()


def arm_joint_names(side: Side, forearm_end: ForearmEnd = "hand") -> tuple[str, str, str]:
    """Kinect v2 names of the shoulder, elbow and forearm end (Hand or Wrist) of ``side``."""
    s = _check_side(side)
    if forearm_end not in ("hand", "wrist"):
        raise ValueError(f"forearm_end must be 'hand' or 'wrist', got {forearm_end!r}")
    return f"Shoulder{s}", f"Elbow{s}", f"{forearm_end.capitalize()}{s}"


def frame_joint_names(side: Side, frame_mode: FrameMode = "reference") -> tuple[str, ...]:
    """Joints the body frame is built from: SpineShoulder and the side's Shoulder (reference), or
    the trunk axis and the shoulder line (trunk, gravity)."""
    s = _check_side(side)
    if frame_mode == "reference":
        return ("SpineShoulder", f"Shoulder{s}")
    if frame_mode in ("trunk", "gravity"):
        return TRUNK_JOINTS
    raise ValueError(f"frame_mode must be 'reference', 'trunk' or 'gravity', got {frame_mode!r}")


def required_joints(side: Side, joints: Mapping[str, object] | None = None, frame_mode: FrameMode = "reference",
                    forearm_end: ForearmEnd = "hand") -> list[str]:
    """Joints the pipeline needs: arm joints, then the body-frame joints. A missing forearm end
    (Hand) is replaced by the other one (Wrist) of the same side, and vice versa."""
    sh, el, end = arm_joint_names(side, forearm_end)
    if joints is not None and end not in joints:
        other = arm_joint_names(side, "wrist" if forearm_end == "hand" else "hand")[2]
        if other in joints:
            end = other
    return list(dict.fromkeys([sh, el, end, *frame_joint_names(side, frame_mode)]))


#: Shortest segment [m] taken as tracked; Kinect puts untracked joints on top of each other.
MIN_SEGMENT_M = 0.01


@dataclass(frozen=True)
class CameraConfig:
    """Person and model settings; ``None`` lengths come from the recording, ``None`` T_max is an error
    here (the edge decides, see ``commands/analyze.py``). Defaults: the reference computation."""

    side: Side = "right"
    sex: Literal["male", "female"] = "male"
    mass_kg: float = 75.0
    tmax_nm: float | None = None
    upper_arm_m: float | None = None
    forearm_m: float | None = None
    hand_m: float | None = None
    held_kg: float = 0.0
    tcm: TCMParams = field(default_factory=TCMParams)
    filters: FilterConfig = field(default_factory=FilterConfig)
    frame_mode: FrameMode = "reference"
    gravity: tuple[float, float, float] = GRAVITY_Y_DOWN_REFERENCE
    forearm_end: ForearmEnd = "hand"
    hand_to: HandTo = "fingertip"
    ce_mode: Literal["instantaneous", "running_mean"] = "instantaneous"
    tcm_integrator: TCMIntegrator = "per_frame"
    tcm_max_step_s: float = 0.01
    singular_deg: float = 10.0

    def __post_init__(self) -> None:
        frame_joint_names(self.side, self.frame_mode)
        arm_joint_names(self.side, self.forearm_end)
        if self.tcm_integrator not in ("per_frame", "substeps"):
            raise ValueError(f"tcm_integrator must be 'per_frame' or 'substeps', got {self.tcm_integrator!r}")

    def joint_names(self, joints: Mapping[str, object] | None = None) -> list[str]:
        return required_joints(self.side, joints, self.frame_mode, self.forearm_end)


def check_joints(config: CameraConfig | Side, joints: Mapping[str, object]) -> list[str]:
    """The names ``config`` resolves to; ValueError naming any that are missing (``config`` may be
    just a side, with the default modes)."""
    cfg = config if isinstance(config, CameraConfig) else CameraConfig(side=config)
    names = cfg.joint_names(joints)
    missing = [n for n in names if n not in joints]
    if missing:
        raise ValueError(f"missing required joints for the {cfg.side} arm: {', '.join(missing)}")
    return names


def usable_frames(config: CameraConfig, joints: Mapping[str, NDArray[np.float64]]) -> NDArray[np.bool_]:
    """Frames the model can use: finite required joints, upper arm and forearm longer than 1 cm and a
    well-defined body frame (a lateral line with > 1 cm perpendicular to the down axis). Unusable
    frames are dropped by the edge and counted as skipped, so one bad frame does not stop an
    analysis."""
    names = check_joints(config, joints)
    arrays = [np.asarray(joints[n], dtype=float) for n in names]
    sh, el, end = arrays[:3]
    ok = np.ones(sh.shape[0], dtype=bool)
    for a in arrays:
        ok &= np.all(np.isfinite(a), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        for a, b in ((sh, el), (el, end)):
            ok &= np.linalg.norm(b - a, axis=1) > MIN_SEGMENT_M
        if config.frame_mode == "reference":
            ss = np.asarray(joints["SpineShoulder"], dtype=float)
            down = np.broadcast_to(np.asarray(config.gravity, float) / np.linalg.norm(config.gravity), ss.shape)
            lat = sh - ss
        else:
            ss, sm, sl, sr = (np.asarray(joints[n], dtype=float) for n in TRUNK_JOINTS)
            ok &= np.linalg.norm(sm - ss, axis=1) > MIN_SEGMENT_M
            down = (sm - ss) / np.linalg.norm(sm - ss, axis=1, keepdims=True)
            lat = sr - sl
        perp = lat - np.sum(lat * down, axis=1, keepdims=True) * down
        ok &= np.linalg.norm(perp, axis=1) > MIN_SEGMENT_M
    return ok


@dataclass(frozen=True)
class TorqueResult:
    """Shoulder torque T [N·m], joint torques τ (n, 4), angles q, q̇, q̈ (n, 4) as used, and the arm."""

    t: NDArray[np.float64]
    shoulder_torque_nm: NDArray[np.float64]
    tau: NDArray[np.float64]
    q: NDArray[np.float64]
    arm: ArmParams
    qd: NDArray[np.float64] | None = None
    qdd: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class CameraResult:
    """All output columns of ``cuffguard analyze skeleton`` plus the torque details."""

    torque: TorqueResult
    tmax_nm: float
    mvc_pct: NDArray[np.float64]
    ma_pct: NDArray[np.float64]
    mr_pct: NDArray[np.float64]
    mf_pct: NDArray[np.float64]
    borg: NDArray[np.float64]
    ce_pct: NDArray[np.float64]


def _mean_distance(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    d = np.linalg.norm(np.asarray(b, float) - np.asarray(a, float), axis=1)
    if not np.any(np.isfinite(d)):
        raise ValueError("cannot measure a segment: no frame has both of its joints")
    return float(np.nanmean(d))  # optional hand joints may be NaN in some frames


def segment_lengths(side: Side, joints: Mapping[str, NDArray[np.float64]]) -> tuple[float, float, float]:
    """Mean upper-arm, forearm and hand lengths [m] of a recording (see module docstring)."""
    s = _check_side(side)
    sh, el, wr, hd, tip = (f"{j}{s}" for j in ("Shoulder", "Elbow", "Wrist", "Hand", "HandTip"))
    for name in (sh, el):
        if name not in joints:
            raise ValueError(f"cannot measure the arm: no {name}")
    if wr not in joints and hd not in joints:
        raise ValueError(f"cannot measure the forearm: no {wr} or {hd}")
    upper = _mean_distance(joints[sh], joints[el])
    if wr not in joints:  # the Hand stands in for the Wrist; the hand cannot be measured
        raise ValueError(f"cannot measure the hand: give its length (no {wr} before {hd})")
    fore = _mean_distance(joints[el], joints[wr])
    if tip in joints:
        hand = _mean_distance(joints[wr], joints[tip])
    elif hd in joints:
        hand = 2.0 * _mean_distance(joints[wr], joints[hd])
    else:
        raise ValueError(f"cannot measure the hand: give its length (no {hd}/{tip} beyond the wrist)")
    return upper, fore, hand


def person_arm(config: CameraConfig, joints: Mapping[str, NDArray[np.float64]] | None = None) -> ArmParams:
    """De Leva arm parameters from the config, filling missing lengths from the recording."""
    upper, fore, hand = config.upper_arm_m, config.forearm_m, config.hand_m
    if upper is None or fore is None or hand is None:
        if joints is None:
            raise ValueError("segment lengths are required (no recording to measure them from)")
        m_upper, m_fore, m_hand = segment_lengths(config.side, joints)
        upper = m_upper if upper is None else upper
        fore = m_fore if fore is None else fore
        hand = m_hand if hand is None else hand
    return arm_params(config.sex, config.mass_kg, upper, fore, hand, held_kg=config.held_kg,
                      hand_to=config.hand_to)


def frames_for(config: CameraConfig, frame_joints: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Body frames (n, 3, 3) from the (possibly smoothed) frame joints, in ``frame_joint_names`` order."""
    if config.frame_mode == "reference":
        ss, sh = frame_joints
        return reference_frames(ss, sh, config.side, config.gravity)
    ss, sm, sl, sr = frame_joints
    return body_frames(ss, sm, sl, sr, mode=config.frame_mode, gravity=config.gravity)


def reference_derivatives(t: NDArray[np.float64], q: NDArray[np.float64],
                          window: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """q̇, q̈ (n, 4): backward differences over each frame's dt (q̇_0 = 0; q̈ needs three frames, so
    q̈_0 = q̈_1 = 0), each then through the causal ``window``-sample moving average."""
    v = backward_difference(t, q)
    a = backward_difference(t, v)
    a[:2] = 0.0
    return moving_average(v, window, causal=True), moving_average(a, window, causal=True)


def _validated(t: NDArray[np.float64], names: list[str],
               joints: Mapping[str, NDArray[np.float64]]) -> list[NDArray[np.float64]]:
    arrays = [np.asarray(joints[n], dtype=float) for n in names]
    for n, a in zip(names, arrays, strict=True):
        if a.shape != (t.size, 3):
            raise ValueError(f"joint {n} must be ({t.size}, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"joint {n} has non-finite positions; drop those frames first")
    if t.size < 3:
        raise ValueError(f"need at least 3 frames, got {t.size}")
    return arrays


def shoulder_torque_series(
    t: NDArray[np.float64], joints: Mapping[str, NDArray[np.float64]], config: CameraConfig
) -> TorqueResult:
    """Steps 1–4 of the module docstring in the configured filter mode."""
    t = np.asarray(t, dtype=float)
    names = check_joints(config, joints)
    arrays = _validated(t, names, joints)
    arm = person_arm(config, joints)
    model = build_arm4(arm)
    sh, el, end = arrays[:3]
    frame_joints = [np.asarray(joints[n], dtype=float) for n in frame_joint_names(config.side, config.frame_mode)]
    f = config.filters
    if f.mode != "reference":  # the trunk moves slowly: keep tracker jitter out of the body frame
        frame_joints = [moving_average(x, f.angle_window, f.causal) for x in frame_joints]
    frames = frames_for(config, frame_joints)
    q, g = angles_from_joints(sh, el, end, frames, config.side, config.gravity, config.singular_deg)
    if f.mode == "zero_phase":
        q = moving_average(q, f.angle_window, causal=False)
        v = time_derivative(t, q)
        a = time_derivative(t, v)
    else:
        if f.mode == "smoothed":
            q = moving_average(q, f.angle_window, causal=True)
        v, a = reference_derivatives(t, q, f.derivative_window)
    tau = model.torques(q, v, a, g)
    torque = shoulder_torque(tau)
    if f.mode == "zero_phase":
        torque = moving_average(torque, f.torque_window, causal=False)
    return TorqueResult(t=t, shoulder_torque_nm=torque, tau=tau, q=q, arm=arm, qd=v, qdd=a)


def check_tmax(tmax: float | None) -> float:
    if tmax is None or not np.isfinite(tmax) or tmax <= 0.0:
        raise ValueError(f"T_max must be a positive torque in N·m, got {tmax!r}")
    return float(tmax)


def fatigue_from_torque(t: NDArray[np.float64], torque: TorqueResult, config: CameraConfig) -> CameraResult:
    """Step 5: %MVC, TCM states, Borg estimate and CE from a torque series."""
    tmax = check_tmax(config.tmax_nm)
    mvc = 100.0 * np.abs(torque.shoulder_torque_nm) / tmax
    if config.tcm_integrator == "per_frame":
        states = simulate_per_frame(t, mvc, config.tcm)
    else:
        states = simulate(t, mvc, config.tcm, max_step_s=config.tcm_max_step_s)
    return CameraResult(
        torque=torque,
        tmax_nm=tmax,
        mvc_pct=mvc,
        ma_pct=states[:, 0],
        mr_pct=states[:, 1],
        mf_pct=states[:, 2],
        borg=borg_from_mf(states[:, 2]),
        ce_pct=consumed_endurance(t, mvc, config.ce_mode),
    )


def run(t: NDArray[np.float64], joints: Mapping[str, NDArray[np.float64]], config: CameraConfig) -> CameraResult:
    """The whole camera path for one recording."""
    return fatigue_from_torque(np.asarray(t, dtype=float), shoulder_torque_series(t, joints, config), config)
