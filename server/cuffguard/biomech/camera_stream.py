"""The camera path one frame at a time, for live sessions (pure: no I/O, no threads).

:class:`CameraStream` takes one skeleton frame (joint name → position [m], capture time [s]) per
call and returns that frame's shoulder torque, %MVC, TCM states, Borg estimate and Consumed
Endurance. Every step is causal and uses only the frames before, so over a recording its output
equals the offline pipeline (``camera_pipeline.run`` with the same :class:`CameraConfig`) frame for
frame, to rounding (``tests/camera/test_stream.py``). The steps and their sources are those of
``camera_pipeline``; the default configuration is Jang et al.'s reference computation.

Differences from the offline call, all forced by running live:

* segment lengths must be given (offline they may be measured over the whole recording);
* the "zero_phase" filter mode needs future frames and is refused;
* an unusable frame (missing or non-finite required joint, collapsed segment, undefined body
  frame) returns ``None`` and leaves the state untouched — offline drops the same frames before the
  analysis, so both see the same sequence. Nothing is invented for it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech.arm4 import build_arm4
from cuffguard.biomech.camera_pipeline import MIN_SEGMENT_M, CameraConfig, check_tmax, frame_joint_names, person_arm
from cuffguard.biomech.skeleton_angles import ArmAngleTracker
from cuffguard.fatigue.borg import borg_from_mf
from cuffguard.fatigue.consumed_endurance import StreamingCE
from cuffguard.fatigue.tcm import EulerTCM, TCMState, simulate


@dataclass(frozen=True)
class CameraSample:
    """One processed frame. Angles q, q̇, q̈ (4,) [rad, rad/s, rad/s²], joint torques τ (4,) [N·m]."""

    t_s: float
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    tau: NDArray[np.float64]
    shoulder_torque_nm: float
    mvc_pct: float
    ma_pct: float
    mr_pct: float
    mf_pct: float
    borg: float
    ce_pct: float

    def camera_fields(self) -> dict[str, float]:
        """The torque-level fields of a live session frame (CONTRACTS: ``camera`` object)."""
        return {"shoulder_torque_nm": self.shoulder_torque_nm, "mvc_pct": self.mvc_pct, "ma_pct": self.ma_pct,
                "mr_pct": self.mr_pct, "mf_pct": self.mf_pct, "borg": self.borg, "ce": self.ce_pct}


Vec = tuple[float, float, float]


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _norm(a: Vec) -> float:
    return math.sqrt(_dot(a, a))


def _scale(a: Vec, k: float) -> Vec:
    return (a[0] * k, a[1] * k, a[2] * k)


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class _Average:
    """Causal moving average of float tuples (``filters.moving_average(causal=True)`` streamed)."""

    def __init__(self, window: int) -> None:
        self._buf: deque[tuple[float, ...]] = deque(maxlen=int(window))

    def __call__(self, x: tuple[float, ...]) -> tuple[float, ...]:
        self._buf.append(x)
        n = len(self._buf)
        return tuple(sum(col) / n for col in zip(*self._buf, strict=True))


class _SubstepTCM:
    """``tcm.simulate`` advanced one frame at a time (the "substeps" integrator)."""

    def __init__(self, config: CameraConfig) -> None:
        self.config = config
        self.state = (0.0, 100.0, 0.0)
        self._prev: tuple[float, float] | None = None

    def step(self, t: float, tl: float) -> tuple[float, float, float]:
        if self._prev is not None:
            ma, _, mf = self.state
            out = simulate([self._prev[0], t], [self._prev[1], tl], self.config.tcm,
                           TCMState(ma, 100.0 - ma - mf, mf), self.config.tcm_max_step_s)
            self.state = tuple(out[1].tolist())
        self._prev = (t, tl)
        return self.state


def frame_joints(names: list[str] | tuple[str, ...], positions: ArrayLike, confidence: ArrayLike,
                 min_confidence: float = 0.5) -> dict[str, NDArray[np.float64]]:
    """Joint name → position (3,) [m] of one skeleton frame (e.g. a ``skeleton`` bus message), keeping
    only joints with finite positions and confidence ≥ ``min_confidence``; a frame missing a required
    joint then makes :meth:`CameraStream.step` return None (a lost frame is not filled in)."""
    pos = np.asarray(positions, dtype=float).reshape(len(names), 3)
    conf = np.asarray(confidence, dtype=float).reshape(len(names))
    return {n: pos[i] for i, n in enumerate(names)
            if conf[i] >= min_confidence and bool(np.all(np.isfinite(pos[i])))}


class CameraStream:
    """Causal camera pipeline (module docstring). ``step(joints, t_s)`` → :class:`CameraSample` or None.

    Per frame it works on plain floats (a few tens of µs) with the same formulas as the vectorised
    offline code (``skeleton_angles.reference_frames``/``body_frames``/``to_base``,
    ``camera_pipeline.usable_frames``/``reference_derivatives``).
    """

    def __init__(self, config: CameraConfig) -> None:
        if config.filters.mode == "zero_phase":
            raise ValueError("the 'zero_phase' filter needs future frames; live analysis uses 'reference' "
                             "(default) or 'smoothed'")
        if None in (config.upper_arm_m, config.forearm_m, config.hand_m):
            raise ValueError("live analysis needs the upper-arm, forearm and hand lengths")
        self.config = config
        self.tmax_nm = check_tmax(config.tmax_nm)
        self.arm = person_arm(config)
        self._model = build_arm4(self.arm)
        self._names = config.joint_names()
        self._frame_names = frame_joint_names(config.side, config.frame_mode)
        g = tuple(float(c) for c in config.gravity)
        g_norm = _norm(g)  # type: ignore[arg-type]
        if not (math.isfinite(g_norm) and g_norm > 0.0):
            raise ValueError(f"gravity must be a non-zero vector, got {config.gravity!r}")
        self._g: Vec = g  # type: ignore[assignment]
        self._down: Vec = _scale(self._g, 1.0 / g_norm)
        f = config.filters
        self._frame_ma = [_Average(f.angle_window) for _ in self._frame_names]
        self._q_ma = _Average(f.angle_window)
        self._v_ma = _Average(f.derivative_window)
        self._a_ma = _Average(f.derivative_window)
        self._tracker = ArmAngleTracker(config.singular_deg)
        self._tcm = EulerTCM(config.tcm) if config.tcm_integrator == "per_frame" else _SubstepTCM(config)
        self._ce = StreamingCE(config.ce_mode)
        self._prev: tuple[float, tuple[float, ...], tuple[float, ...]] | None = None  # t, q, raw q̇
        self.frames_used = 0
        self.frames_skipped = 0
        self._ce_sum = 0.0
        self._ce_n = 0

    def _positions(self, joints: Mapping[str, ArrayLike]) -> dict[str, Vec] | None:
        out: dict[str, Vec] = {}
        for name in dict.fromkeys([*self._names, *self._frame_names]):
            p = joints.get(name)
            if p is None:
                return None
            x, y, z = (float(c) for c in np.asarray(p, dtype=float).reshape(3))
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
                return None
            out[name] = (x, y, z)
        return out

    def _axes(self, fj: list[Vec]) -> tuple[Vec, Vec, Vec] | None:
        """x0, y0, z0 of the body frame, or None when it is undefined (``usable_frames``)."""
        mode = self.config.frame_mode
        if mode == "reference":
            ss, sh = fj
            x0 = self._down
            lat = _sub(sh, ss) if self.config.side == "right" else _sub(ss, sh)
        else:
            ss, sm, sl, sr = fj
            trunk = _sub(sm, ss)
            n_trunk = _norm(trunk)
            if not n_trunk > MIN_SEGMENT_M:
                return None
            x0 = _scale(trunk, 1.0 / n_trunk) if mode == "trunk" else self._down
            lat = _sub(sr, sl)
        perp = _sub(lat, _scale(x0, _dot(lat, x0)))
        n_perp = _norm(perp)
        if not n_perp > MIN_SEGMENT_M:
            return None
        z0 = _scale(perp, 1.0 / n_perp)
        return x0, _cross(z0, x0), z0

    def _to_base(self, axes: tuple[Vec, Vec, Vec], v: Vec) -> Vec:
        x0, y0, z0 = axes
        z = _dot(z0, v)
        return (_dot(x0, v), _dot(y0, v), -z if self.config.side == "left" else z)

    def step(self, joints: Mapping[str, ArrayLike], t_s: float) -> CameraSample | None:
        """Process one frame captured at ``t_s`` [s] (strictly after the previous used frame)."""
        t = float(t_s)
        if not math.isfinite(t) or (self._prev is not None and t <= self._prev[0]):
            raise ValueError(f"frame times must be finite and increasing, got {t_s!r}")
        pos = self._positions(joints)
        if pos is None:
            self.frames_skipped += 1
            return None
        sh, el, end = (pos[n] for n in self._names[:3])
        upper, fore = _sub(el, sh), _sub(end, el)
        n_up, n_fore = _norm(upper), _norm(fore)
        fj = [pos[n] for n in self._frame_names]
        axes = self._axes(fj) if n_up > MIN_SEGMENT_M and n_fore > MIN_SEGMENT_M else None
        if axes is None:  # as usable_frames: judged on the raw joints, before any smoothing
            self.frames_skipped += 1
            return None
        if self.config.filters.mode == "smoothed":
            fj = [ma(x) for ma, x in zip(self._frame_ma, fj, strict=True)]  # type: ignore[misc]
            axes = self._axes(fj)
            if axes is None:  # the smoothed trunk degenerated: offline would refuse the recording
                raise ValueError(f"the smoothed body frame is undefined at t = {t} s")
        u, fv = self._to_base(axes, upper), self._to_base(axes, fore)
        q: tuple[float, ...] = self._tracker.step(_scale(u, 1.0 / _norm(u)), _scale(fv, 1.0 / _norm(fv)))
        if self.config.filters.mode == "smoothed":
            q = self._q_ma(q)
        v_raw, a_raw = self._differences(t, q)
        v, a = self._v_ma(v_raw), self._a_ma(a_raw)
        tau = self._model.rnea(q, v, a, self._to_base(axes, self._g))
        torque = math.sqrt(float(tau[0] ** 2 + tau[1] ** 2 + tau[2] ** 2))
        mvc = 100.0 * torque / self.tmax_nm
        ma_, mr_, mf_ = self._tcm.step(t, mvc)
        ce = self._ce.step(t, mvc)
        self._ce_sum += ce
        self._ce_n += 1
        self.frames_used += 1
        return CameraSample(t, np.array(q), np.array(v), np.array(a), tau, torque, mvc, ma_, mr_, mf_,
                            float(borg_from_mf(mf_)), ce)

    def _differences(self, t: float, q: tuple[float, ...]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Raw backward differences q̇_k, q̈_k (``camera_pipeline.reference_derivatives``)."""
        v: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        a: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        if self._prev is not None:
            t0, q0, v0 = self._prev
            dt = t - t0
            v = tuple((qi - qj) / dt for qi, qj in zip(q, q0, strict=True))
            if self.frames_used >= 2:
                a = tuple((vi - vj) / dt for vi, vj in zip(v, v0, strict=True))
        self._prev = (t, q, v)
        return v, a

    def rating_period_ce(self) -> float | None:
        """Mean per-frame CE [%] since the previous call (call it when a rating arrives: Jang's CE
        per rating period); None when no frame was processed in the period."""
        if self._ce_n == 0:
            return None
        mean = self._ce_sum / self._ce_n
        self._ce_sum, self._ce_n = 0.0, 0
        return mean
