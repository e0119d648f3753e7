"""Joint angles of Jang's 4-DOF arm (``arm4``) from tracked joint positions.

Body frame 0 (Jang 2017 Appendix: x0 along gravity, see ``arm4``) is built per frame:

* ``mode="reference"`` (default, :func:`reference_frames`): as Jang et al.'s reference
  implementation (CHI 2017 code release), which reads only Shoulder, Elbow, Hand and
  SpineShoulder: x0 = down (the recording's −up, gravity exactly along +x0), z0 = the line
  SpineShoulder → Shoulder of the analysed side made horizontal and pointing to the subject's right
  (for the left arm: Shoulder → SpineShoulder), y0 = z0 × x0 (forward).
* ``mode="trunk"``: x0 = unit(SpineMid − SpineShoulder) (down the trunk), z0 = the
  shoulder line ShoulderLeft → ShoulderRight made orthogonal to x0 (to the right), y0 = z0 × x0
  (forward). Gravity g = (0, −9.81, 0) m/s² of the recording frame (y up, the Kinect v2 camera
  space) is expressed in this frame per sample, so a leaning trunk changes the gravity direction
  the arm model sees rather than being ignored.
* ``mode="gravity"``: x0 = the gravity direction itself, z0 the shoulder line made horizontal —
  the paper's fixed 0v̇0 = [−9.81, 0, 0]; identical to "trunk" for an upright subject.

A left arm is mirrored onto a right arm (the lateral z0 coordinate of arm vectors and gravity is
negated), so one model serves both sides; the torque norm is mirror invariant.

Inverse kinematics (closed form of ``arm4.forward_points``): with u the unit upper-arm vector
(shoulder → elbow) and f the unit forearm vector (elbow → wrist) in frame 0,
u = (c1c2, s1c2, −s2) → q1 = atan2(u_y, u_x), q2 = atan2(−u_z, hypot(u_x, u_y)) ∈ [−π/2, π/2];
f·(−u) = s4 → q4 = atan2(−f·u, |f − (f·u)u|) ∈ [−π/2, π/2]; and in the frame-2 axes
x2 = (s2c1, s2s1, c2), y2 = (−s1, c1, 0): q3 = atan2(−f·x2, f·y2).
Singular postures and continuity (:func:`continuous_arm_angles`). q1 is undefined with the arm
straight out sideways (u = ±z0) and q3 with a straight elbow; near them camera noise swings the
angle by up to π from one frame to the next, and the differentiated angles then put hundreds of
N·m of spurious inertial torque into the RNEA. Two measures keep the series smooth:

* every pose has two angle sets, (q1, q2, q3, q4) and (q1 + π, π − q2, q3 + π, …) for the
  shoulder and (q3 + π, −π − q4) for the elbow; frame by frame we take the one whose q1 and q3
  are nearest the previous frame's, so the series is continuous and needs no unwrapping;
* within ``singular_deg`` of a singular posture (upper arm within that angle of ±z0, elbow
  within that angle of straight) the ill-defined angle is held at its previous value and the
  other one is solved in the plane that fixes: the direction is then represented up to its
  component out of that plane, at most sin(singular_deg) of the segment.

Angles in rad, positions in m.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

Side = Literal["right", "left"]
FrameMode = Literal["reference", "trunk", "gravity"]
GRAVITY_Y_DOWN: tuple[float, float, float] = (0.0, -9.81, 0.0)
#: The reference implementation's gravity (9.80655 m/s², ``arm4.G_REFERENCE``), y up.
GRAVITY_Y_DOWN_REFERENCE: tuple[float, float, float] = (0.0, -9.80655, 0.0)


def _unit(v: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(~np.isfinite(n)) or np.any(n < 1e-9):
        bad = int(np.argmax((~np.isfinite(n[..., 0])) | (n[..., 0] < 1e-9)))
        raise ValueError(f"{what} has zero or non-finite length at sample {bad}")
    return v / n


def unit_rows(v: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    """Rows of ``v`` scaled to unit length; ValueError naming ``what`` for a zero or non-finite row."""
    return _unit(v, what)


def _as_n3(name: str, x: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must be an (n, 3) array of positions, got shape {a.shape}")
    return a


def body_frames(
    spine_shoulder: ArrayLike,
    spine_mid: ArrayLike,
    shoulder_left: ArrayLike,
    shoulder_right: ArrayLike,
    mode: FrameMode = "trunk",
    gravity: ArrayLike = GRAVITY_Y_DOWN,
) -> NDArray[np.float64]:
    """Rotation matrices (n, 3, 3) whose columns are x0 (down), y0 (forward), z0 (right)."""
    ss, sm = _as_n3("spine_shoulder", spine_shoulder), _as_n3("spine_mid", spine_mid)
    sl, sr = _as_n3("shoulder_left", shoulder_left), _as_n3("shoulder_right", shoulder_right)
    if not ss.shape == sm.shape == sl.shape == sr.shape:
        raise ValueError("trunk joint arrays must have the same shape")
    if mode == "trunk":
        x0 = _unit(sm - ss, "SpineShoulder → SpineMid")
    elif mode == "gravity":
        x0 = np.broadcast_to(_unit(np.asarray(gravity, float)[None, :], "gravity"), ss.shape)
    else:
        raise ValueError(f"mode must be 'trunk' or 'gravity', got {mode!r}")
    lat = sr - sl
    z0 = _unit(lat - np.sum(lat * x0, axis=1, keepdims=True) * x0, "shoulder line (⊥ trunk)")
    y0 = np.cross(z0, x0)
    return np.stack([x0, y0, z0], axis=2)


def reference_frames(
    spine_shoulder: ArrayLike, shoulder: ArrayLike, side: Side, gravity: ArrayLike = GRAVITY_Y_DOWN_REFERENCE
) -> NDArray[np.float64]:
    """Rotation matrices (n, 3, 3) of the reference body frame (module docstring): x0 along
    ``gravity`` (down), z0 the horizontal SpineShoulder–Shoulder line towards the right."""
    ss, sh = _as_n3("spine_shoulder", spine_shoulder), _as_n3("shoulder", shoulder)
    if ss.shape != sh.shape:
        raise ValueError("SpineShoulder and Shoulder arrays must have the same shape")
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    x0 = np.broadcast_to(_unit(np.asarray(gravity, float)[None, :], "gravity"), ss.shape)
    lat = sh - ss if side == "right" else ss - sh
    z0 = _unit(lat - np.sum(lat * x0, axis=1, keepdims=True) * x0, "SpineShoulder–Shoulder line (⊥ gravity)")
    y0 = np.cross(z0, x0)
    return np.stack([x0, y0, z0], axis=2)


def to_base(frames: NDArray[np.float64], vectors: NDArray[np.float64], side: Side) -> NDArray[np.float64]:
    """World vectors (n, 3) or (3,) → frame-0 coordinates (n, 3), mirrored for a left arm."""
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    v = np.broadcast_to(np.asarray(vectors, dtype=float), (frames.shape[0], 3))
    out = np.einsum("nji,nj->ni", frames, v)
    if side == "left":
        out[:, 2] = -out[:, 2]
    return out


def arm_angles(u: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
    """Joint angles q (n, 4) [rad] from upper-arm and forearm directions (n, 3) in frame 0."""
    u = _unit(np.asarray(u, dtype=float), "upper arm (shoulder → elbow)")
    f = _unit(np.asarray(f, dtype=float), "forearm (elbow → wrist)")
    q1 = np.arctan2(u[:, 1], u[:, 0])
    q2 = np.arctan2(-u[:, 2], np.hypot(u[:, 0], u[:, 1]))
    fu = np.sum(f * u, axis=1)
    q4 = np.arctan2(-fu, np.linalg.norm(f - fu[:, None] * u, axis=1))
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    f_x2 = s2 * c1 * f[:, 0] + s2 * s1 * f[:, 1] + c2 * f[:, 2]
    f_y2 = -s1 * f[:, 0] + c1 * f[:, 1]
    q3 = np.arctan2(-f_x2, f_y2)
    return np.stack([q1, q2, q3, q4], axis=1)


_PI, _TWO_PI = math.pi, 2.0 * math.pi


def _nearest(angle: float, prev: float | None) -> float:
    """``angle`` or ``angle + π`` (the other branch), shifted by 2πk next to ``prev``."""
    if prev is None:
        return angle
    a = prev + (angle - prev + _PI) % _TWO_PI - _PI
    b = prev + (angle + _PI - prev + _PI) % _TWO_PI - _PI
    return b if abs(b - prev) < abs(a - prev) else a


class ArmAngleTracker:
    """Frame-by-frame joint angles (module docstring: branch continuity, held singular angles and
    unwrapped q2, q4). Causal: each frame's angles depend on it and on the frames before, so the
    offline series (:func:`continuous_arm_angles`) and a live stream give the same numbers."""

    def __init__(self, singular_deg: float = 10.0) -> None:
        if not 0.0 <= singular_deg < 45.0:
            raise ValueError(f"singular_deg must lie in [0, 45), got {singular_deg!r}")
        self.eps = math.sin(math.radians(singular_deg))
        self.prev1: float | None = None
        self.prev3: float | None = None
        self._raw2: float | None = None
        self._raw4 = 0.0
        self._wrap2 = 0.0
        self._wrap4 = 0.0

    def step(self, u: tuple[float, float, float], f: tuple[float, float, float]) -> tuple[float, float, float, float]:
        """Angles (q1, q2, q3, q4) [rad] for unit upper-arm ``u`` and forearm ``f`` in frame 0."""
        (ux, uy, uz), (fx, fy, fz) = u, f
        atan2, cos, sin, hypot = math.atan2, math.cos, math.sin, math.hypot
        prev1, prev3 = self.prev1, self.prev3
        q1 = prev1 if (prev1 is not None and hypot(ux, uy) < self.eps) else _nearest(atan2(uy, ux), prev1)
        c1, s1 = cos(q1), sin(q1)
        q2 = atan2(-uz, ux * c1 + uy * s1)
        c2, s2 = cos(q2), sin(q2)
        f_x2 = s2 * c1 * fx + s2 * s1 * fy + c2 * fz
        f_y2 = -s1 * fx + c1 * fy
        q3 = prev3 if (prev3 is not None and hypot(f_x2, f_y2) < self.eps) else _nearest(atan2(-f_x2, f_y2), prev3)
        q4 = atan2(-(fx * ux + fy * uy + fz * uz), -sin(q3) * f_x2 + cos(q3) * f_y2)
        self.prev1, self.prev3 = q1, q3
        if self._raw2 is not None:  # as numpy.unwrap: jumps of π or more are taken modulo 2π
            d2, d4 = q2 - self._raw2, q4 - self._raw4
            if abs(d2) >= _PI:
                self._wrap2 += ((d2 + _PI) % _TWO_PI - _PI) - d2
            if abs(d4) >= _PI:
                self._wrap4 += ((d4 + _PI) % _TWO_PI - _PI) - d4
        self._raw2, self._raw4 = q2, q4
        return q1, q2 + self._wrap2, q3, q4 + self._wrap4


def continuous_arm_angles(
    u: NDArray[np.float64], f: NDArray[np.float64], singular_deg: float = 10.0
) -> NDArray[np.float64]:
    """Joint angles q (n, 4) [rad] like :func:`arm_angles`, but continuous over the frames and
    held through the singular postures (module docstring; :class:`ArmAngleTracker`)."""
    tracker = ArmAngleTracker(singular_deg)
    u = _unit(np.asarray(u, dtype=float), "upper arm (shoulder → elbow)")
    f = _unit(np.asarray(f, dtype=float), "forearm (elbow → wrist)")
    out = np.empty((u.shape[0], 4))
    for k, (uk, fk) in enumerate(zip(u.tolist(), f.tolist(), strict=True)):
        out[k] = tracker.step(uk, fk)
    return out


def angles_from_joints(
    shoulder: ArrayLike,
    elbow: ArrayLike,
    wrist: ArrayLike,
    frames: NDArray[np.float64],
    side: Side,
    gravity: ArrayLike = GRAVITY_Y_DOWN,
    singular_deg: float = 10.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Continuous joint angles q (n, 4) [rad] and gravity in frame 0 (n, 3) [m/s²]."""
    sh, el, wr = _as_n3("shoulder", shoulder), _as_n3("elbow", elbow), _as_n3("wrist", wrist)
    u = to_base(frames, el - sh, side)
    f = to_base(frames, wr - el, side)
    q = continuous_arm_angles(u, f, singular_deg)
    return q, to_base(frames, np.asarray(gravity, dtype=float), side)
