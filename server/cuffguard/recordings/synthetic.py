"""Synthetic Kinect-style recordings for tests and benchmarks (no real data needed).

The arm moves through joint-angle profiles of Jang's ``arm4`` model, turned into positions with
its forward kinematics and placed in a Kinect v2 camera frame: x to the subject's right, y up,
z away from the camera; the subject stands ``distance_m`` in front of it, facing it. The trunk is
upright, so body frame 0 is x0 = −y (down), y0 = −z (forward), z0 = +x (right).

Protocols (Jang 2017 "Exp. 2" and "Exp. 1"):

* :func:`pointing_protocol` — blocks of ``block_s`` s of pointing (the hand hops between targets
  on a circle at shoulder or waist height, about one target per ``hop_s`` s) each followed by a
  rest (arm hanging) from ``rests_s``, e.g. Jang's group 1 order 20/5/15/10 s.
* :func:`isometric_hold` — the straight arm held horizontal in front (strength test).
* :func:`rom_sweep_angles` — a slow range-of-motion sweep: forward flexion 10→150→10°, abduction
  10→120→10°, then humeral rotation −40→60→−40° with the upper arm at 45° flexion and the elbow at
  90°; 30 s per movement, repeating.

:func:`protocol_angles` gives any of them by name ("pointing", "hold", "sweep") for any times, so a
live source can generate them frame by frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cuffguard.biomech.arm4 import forward_points
from cuffguard.fatigue.borg import borg_from_mf
from cuffguard.fatigue.tcm import TCMParams, simulate
from cuffguard.recordings.skeleton_io import SkeletonRecording


@dataclass(frozen=True)
class Body:
    """Subject geometry [m] for synthetic recordings."""

    upper_arm_m: float = 0.33
    forearm_m: float = 0.26
    hand_m: float = 0.19
    shoulder_half_width_m: float = 0.18
    spine_shoulder_height_m: float = 1.45
    distance_m: float = 2.5


@dataclass(frozen=True)
class Synthetic:
    """A generated recording with its ground-truth joint angles q (n, 4) [rad]."""

    recording: SkeletonRecording
    q: NDArray[np.float64]
    body: Body


def _smoothstep(x: NDArray[np.float64]) -> NDArray[np.float64]:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def recording_from_angles(t: NDArray[np.float64], q: NDArray[np.float64], body: Body = Body(),
                          side: str = "right", noise_m: float = 0.0, seed: int = 0) -> Synthetic:
    """Kinect-named joint positions for joint angles q (n, 4) of the ``side`` arm."""
    n = t.size
    sign = 1.0 if side == "right" else -1.0
    z = body.distance_m
    ss = np.array([0.0, body.spine_shoulder_height_m, z])
    offsets = {  # from SpineShoulder [m]
        "SpineShoulder": (0.0, 0.0, 0.0),
        "SpineMid": (0.0, -0.25, 0.0),
        "SpineBase": (0.0, -0.50, 0.0),
        "Neck": (0.0, 0.08, 0.0),
        "Head": (0.0, 0.25, 0.0),
        "ShoulderRight": (body.shoulder_half_width_m, -0.03, 0.0),
        "ShoulderLeft": (-body.shoulder_half_width_m, -0.03, 0.0),
    }
    joints = {k: np.tile(ss + np.asarray(v), (n, 1)) for k, v in offsets.items()}
    # Base frame → camera frame: x0 (down) = −y, y0 (forward) = −z, z0 (right) = +x; the left
    # arm is the mirror image (z0 → −x).
    rot = np.array([[0.0, 0.0, sign], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    elbow, wrist = forward_points(q, body.upper_arm_m, body.forearm_m)
    fore_dir = (wrist - elbow) / body.forearm_m
    hand_tip = wrist + body.hand_m * fore_dir
    hand = wrist + 0.5 * body.hand_m * fore_dir
    s = "Right" if side == "right" else "Left"
    shoulder = joints[f"Shoulder{s}"]
    for name, p in ((f"Elbow{s}", elbow), (f"Wrist{s}", wrist), (f"Hand{s}", hand), (f"HandTip{s}", hand_tip)):
        joints[name] = shoulder + p @ rot.T
    if noise_m > 0.0:
        rng = np.random.default_rng(seed)
        joints = {k: v + rng.normal(0.0, noise_m, v.shape) for k, v in joints.items()}
    return Synthetic(SkeletonRecording(t=t, joints=joints), q, body)


def pointing_angles(
    t: NDArray[np.float64],
    rests_s: Sequence[float] = (20.0, 5.0, 15.0, 10.0),
    block_s: float = 60.0,
    zone: str = "high",
    hop_s: float = 0.8,
    ramp_s: float = 1.0,
) -> NDArray[np.float64]:
    """Joint angles (n, 4) [rad] of Jang's pointing blocks and rests, repeating the block pattern."""
    if zone not in ("high", "low"):
        raise ValueError(f"zone must be 'high' (shoulder level) or 'low' (waist level), got {zone!r}")
    period = np.cumsum([block_s + r for r in rests_s])
    cycle = period[-1]
    tc = np.mod(t, cycle)
    idx = np.searchsorted(period, tc, side="right")
    start = np.where(idx > 0, period[np.maximum(idx - 1, 0)], 0.0)
    local = tc - start
    rest_len = np.asarray(rests_s)[np.minimum(idx, len(rests_s) - 1)]
    # 1 while pointing, 0 at rest, smooth ramps in between.
    up = _smoothstep(local / ramp_s) * (1.0 - _smoothstep((local - block_s) / ramp_s))
    up = np.where(local > block_s + rest_len - 1e-9, 0.0, up)
    flex = np.deg2rad(80.0 if zone == "high" else 40.0)
    # Target hopping: the hand traces a 30 cm circle (≈ ±10° of shoulder motion) one hop at a time.
    phase = 2.0 * np.pi * np.floor(t / hop_s) * 5.0 / 12.0 + np.pi * _smoothstep(np.mod(t, hop_s) / hop_s)
    q1 = np.deg2rad(5.0) + up * (flex - np.deg2rad(5.0) + np.deg2rad(10.0) * np.sin(phase))
    q2 = -np.deg2rad(5.0) + up * np.deg2rad(8.0) * np.cos(phase)
    q3 = np.deg2rad(10.0) * up
    q4 = np.deg2rad(-80.0) + up * np.deg2rad(30.0)  # 10° elbow flexion at rest, 40° pointing
    return np.column_stack([q1, q2, q3, q4])


def pointing_protocol(duration_s: float = 300.0, rate_hz: float = 50.0, zone: str = "high",
                      rests_s: Sequence[float] = (20.0, 5.0, 15.0, 10.0), body: Body = Body(),
                      side: str = "right", noise_m: float = 0.0, seed: int = 0) -> Synthetic:
    """A Jang-style pointing session of ``duration_s`` seconds sampled at ``rate_hz``."""
    if duration_s <= 0 or rate_hz <= 0:
        raise ValueError("duration_s and rate_hz must be positive")
    t = np.arange(round(duration_s * rate_hz)) / rate_hz
    return recording_from_angles(t, pointing_angles(t, rests_s, zone=zone), body, side, noise_m, seed)


def isometric_hold(duration_s: float = 180.0, rate_hz: float = 50.0, body: Body = Body(),
                   side: str = "right", elbow_flexion_deg: float = 5.0, noise_m: float = 0.0,
                   seed: int = 0) -> Synthetic:
    """The strength test: the (nearly) straight arm horizontal in front for ``duration_s``."""
    t = np.arange(round(duration_s * rate_hz)) / rate_hz
    q = np.tile([np.pi / 2, 0.0, 0.0, np.deg2rad(elbow_flexion_deg) - np.pi / 2], (t.size, 1))
    return recording_from_angles(t, q, body, side, noise_m, seed)


def synthetic_ratings(t: NDArray[np.float64], mvc_pct: NDArray[np.float64], params: TCMParams,
                      every_s: float = 20.0, noise_sd: float = 0.0, seed: int = 0,
                      round_to: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Borg ratings φ(M_F) every ``every_s`` seconds from a known TCM, with Gaussian noise and
    optional rounding (0.5 for CR10 half points), clipped to [0, 10]."""
    mf = simulate(t, mvc_pct, params)[:, 2]
    rt = np.arange(t[0] + every_s, t[-1] + 1e-9, every_s)
    b = borg_from_mf(np.interp(rt, t, mf)) + np.random.default_rng(seed).normal(0.0, noise_sd, rt.size)
    if round_to > 0:
        b = np.round(b / round_to) * round_to
    return rt, np.clip(b, 0.0, 10.0)


def rom_sweep_angles(t: NDArray[np.float64], movement_s: float = 30.0) -> NDArray[np.float64]:
    """Joint angles (n, 4) [rad] of the slow range-of-motion sweep (module docstring)."""
    t = np.asarray(t, dtype=float)
    phase = np.mod(t, 3.0 * movement_s)
    which = np.floor(phase / movement_s)
    s = 0.5 * (1.0 - np.cos(2.0 * np.pi * np.mod(phase, movement_s) / movement_s))  # 0 → 1 → 0
    deg = np.deg2rad
    q1 = np.where(which == 0, deg(10.0) + s * deg(140.0), np.where(which == 1, 0.0, deg(45.0)))
    q2 = np.where(which == 1, -(deg(10.0) + s * deg(110.0)), 0.0)
    q3 = np.where(which == 2, deg(-40.0) + s * deg(100.0), 0.0)
    q4 = np.where(which == 2, 0.0, deg(20.0) - np.pi / 2)
    return np.column_stack([q1, q2, q3, q4])


PROTOCOLS = ("pointing", "hold", "sweep")


def protocol_angles(name: str, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Joint angles (n, 4) [rad] of a named protocol at times ``t`` [s]: "pointing" (Jang's blocks
    and rests, shoulder height), "hold" (straight arm horizontal, 5° elbow flexion), "sweep"."""
    t = np.asarray(t, dtype=float)
    if name == "pointing":
        return pointing_angles(t)
    if name == "hold":
        return np.tile([np.pi / 2, 0.0, 0.0, np.deg2rad(5.0) - np.pi / 2], (t.size, 1))
    if name == "sweep":
        return rom_sweep_angles(t)
    raise ValueError(f"unknown protocol {name!r}; known: {', '.join(PROTOCOLS)}")
