"""Smoothing and differentiation of sampled signals (pure numpy), and the filter modes of the camera
path.

Filter modes (:class:`FilterConfig`; ``camera_pipeline`` and ``camera_stream`` apply them):

* ``"reference"`` (default) — as Jang et al.'s reference implementation (CHI 2017 code release):
  **raw** (unfiltered) joint angles; q̇ and q̈ by backward differences over each frame's own dt
  (:func:`backward_difference`); a **causal 11-sample moving average** on q̇ and on q̈ only,
  averaging the k + 1 samples available while the window fills (sum / (k + 1)); the torque is
  **not** filtered. The inertial terms therefore lag (11 − 1)/2 = 5 frames and the gravity terms do
  not. Jang's F = 0.0146, R = 0.0022 were fitted to torques computed this way.
* ``"smoothed"`` — for noisy trackers, live or offline: the reference chain, but the joint angles
  (and the trunk joints of the body frame) first pass a causal moving average of
  ``angle_window`` samples. Cuts the noise that differentiation amplifies (5 mm joint noise: see
  docs/validation.md) at the cost of an (angle_window − 1)/2-frame lag of the whole torque.
* ``"zero_phase"`` — offline only: centred ``angle_window``-sample moving averages on the angles and
  trunk joints, second-order central differences (:func:`time_derivative`), the same centred
  average on the torque (the paper's "moving-average filter (15th order) … to smooth the
  joint-torque trajectories", read as a 15-sample window). No lag; needs the future, so it cannot
  run live; it changes torques against the reference, so Jang's F and R do not strictly apply.

Derivatives use the actual time stamps, so irregular steps (dropped frames) are handled.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FilterMode = Literal["reference", "smoothed", "zero_phase"]
FILTER_MODES: tuple[str, ...] = ("reference", "smoothed", "zero_phase")
#: Causal moving-average window on q̇ and q̈ of the reference implementation [samples].
REFERENCE_DERIVATIVE_WINDOW = 11


@dataclass(frozen=True)
class FilterConfig:
    """Filter mode (module docstring) and its windows [samples] (1 = off).

    ``angle_window`` is used by "smoothed" and "zero_phase", ``torque_window`` by "zero_phase",
    ``derivative_window`` (the causal average on q̇ and q̈) by "reference" and "smoothed".
    """

    mode: FilterMode = "reference"
    angle_window: int = 15
    torque_window: int = 15
    derivative_window: int = REFERENCE_DERIVATIVE_WINDOW

    def __post_init__(self) -> None:
        if self.mode not in FILTER_MODES:
            raise ValueError(f"filter mode must be one of {', '.join(FILTER_MODES)}, got {self.mode!r}")
        for name in ("angle_window", "torque_window", "derivative_window"):
            w = getattr(self, name)
            if not isinstance(w, (int, np.integer)) or isinstance(w, bool) or w < 1:
                raise ValueError(f"{name} must be an integer ≥ 1 (1 = no filtering), got {w!r}")

    @property
    def causal(self) -> bool:
        """Whether every step uses only the current and past frames (so it can run live)."""
        return self.mode != "zero_phase"


def moving_average(x: ArrayLike, window: int, causal: bool = False) -> NDArray[np.float64]:
    """Moving average along axis 0 with a window of ``window`` samples, same length as ``x``.

    Centred windows span ``(window − 1)//2`` samples before and ``window//2`` after; near the
    ends only the available samples are averaged. Causal windows end at the current sample and
    average the k + 1 samples available while they fill. NaN is not allowed (drop bad frames first).
    """
    a = np.asarray(x, dtype=float)
    if not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window must be an integer ≥ 1, got {window!r}")
    if a.shape[0] == 0 or window == 1:
        return a.copy()
    if not np.all(np.isfinite(a)):
        raise ValueError("moving_average needs finite input; drop NaN frames first")
    n = a.shape[0]
    csum = np.concatenate([np.zeros((1, *a.shape[1:])), np.cumsum(a, axis=0)], axis=0)
    idx = np.arange(n)
    if causal:
        lo, hi = np.maximum(idx - window + 1, 0), idx + 1
    else:
        lo = np.maximum(idx - (window - 1) // 2, 0)
        hi = np.minimum(idx + window // 2 + 1, n)
    count = (hi - lo).reshape((n,) + (1,) * (a.ndim - 1))
    return (csum[hi] - csum[lo]) / count


class CausalMovingAverage:
    """Streaming form of ``moving_average(x, window, causal=True)``: one sample in, its average out.

    Sums the window directly (no running sum that could drift), so a stream of any length gives the
    offline values to rounding.
    """

    def __init__(self, window: int) -> None:
        if not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"window must be an integer ≥ 1, got {window!r}")
        self._buf: deque[NDArray[np.float64]] = deque(maxlen=int(window))

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        a = np.array(x, dtype=float)
        if not np.all(np.isfinite(a)):
            raise ValueError("CausalMovingAverage needs finite input")
        self._buf.append(a)
        return np.sum(np.stack(tuple(self._buf)), axis=0) / len(self._buf)


def time_derivative(t: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    """dx/dt along axis 0 on (possibly irregular) time stamps ``t`` [s]: central differences inside,
    one-sided at the ends (:func:`numpy.gradient`)."""
    t, a = _check_t(t, x)
    if t.shape[0] < 2:
        return np.zeros_like(a)
    return np.gradient(a, t, axis=0, edge_order=1)


def backward_difference(t: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    """(x_k − x_{k−1}) / (t_k − t_{k−1}) along axis 0, each frame over its own dt; 0 at k = 0 (no
    earlier frame), as the reference implementation differentiates."""
    t, a = _check_t(t, x)
    out = np.zeros_like(a)
    if t.shape[0] >= 2:
        dt = np.diff(t).reshape((-1,) + (1,) * (a.ndim - 1))
        out[1:] = (a[1:] - a[:-1]) / dt
    return out


def _check_t(t: ArrayLike, x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    t = np.asarray(t, dtype=float)
    a = np.asarray(x, dtype=float)
    if t.ndim != 1 or a.shape[0] != t.shape[0]:
        raise ValueError(f"t must be 1-D with one entry per sample; got t {t.shape}, x {a.shape}")
    if t.shape[0] > 1 and np.any(np.diff(t) <= 0.0):
        raise ValueError("time stamps must be strictly increasing")
    return t, a
