"""Consumed Endurance (Hincapié-Ramos, Guo, Moghadasian & Irani, CHI 2014), Jang 2017's baseline.

CE = 100 · (interaction time) / ET(%MVC) [%], with Rohmert's (1960) endurance curve in the form
the CE paper uses:

    ET(f) = 1236.5 / (f − 15)^0.618 − 72.5   [s]   for f > 15 %MVC,   ET = ∞ (CE = 0) otherwise.

Choices, documented because the sources leave them open:

* Interaction time is the time since the start of the recording, rests included — Jang 2017:
  "The total interaction time for CE included both active and rest periods."
* ``mode="instantaneous"`` (default) evaluates ET at each sample's %MVC, which reproduces Jang's
  observation that "CE estimates drop suddenly close to zero during rest periods";
  ``mode="running_mean"`` uses the time-weighted mean %MVC since the start instead (CE's
  "average strength over the interaction").
* Per rating period (:func:`ce_per_period`): Jang 2017 compared CE with the ratings by "averaged
  CE values of each period in between Borg ratings" — the mean of the per-frame CE over the frames
  after one rating up to and including the next (the first period starts at the first frame).
* The curve crosses ET = 0 near 114 %MVC; %MVC is clipped to 100 before evaluating it, so CE
  stays finite.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Below this %MVC Rohmert's curve gives unlimited endurance (CE = 0).
CE_THRESHOLD_PCT = 15.0


def rohmert_endurance_s(mvc_pct: ArrayLike) -> NDArray[np.float64]:
    """Endurance time [s] at a relative load [%MVC]; ``inf`` at or below 15 %MVC."""
    f = np.minimum(np.asarray(mvc_pct, dtype=float), 100.0)
    if np.any(~np.isfinite(f)) or np.any(f < 0.0):
        raise ValueError("%MVC must be finite and ≥ 0")
    with np.errstate(divide="ignore", invalid="ignore"):
        et = 1236.5 / np.power(f - CE_THRESHOLD_PCT, 0.618) - 72.5
    return np.where(f > CE_THRESHOLD_PCT, et, np.inf)


def consumed_endurance(
    t: ArrayLike, mvc_pct: ArrayLike, mode: Literal["instantaneous", "running_mean"] = "instantaneous"
) -> NDArray[np.float64]:
    """CE [%] per sample from time stamps [s] and %MVC (see module docstring for ``mode``)."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(mvc_pct, dtype=float)
    if t.ndim != 1 or f.shape != t.shape:
        raise ValueError(f"t and mvc_pct must be 1-D and equally long, got {t.shape} and {f.shape}")
    if t.size == 0:
        return np.zeros(0)
    elapsed = t - t[0]
    if mode == "running_mean":
        dt = np.diff(t, prepend=t[0])
        weight = np.cumsum(dt)
        acc = np.cumsum(f * dt)
        f = np.where(weight > 0.0, acc / np.where(weight > 0.0, weight, 1.0), f)
    elif mode != "instantaneous":
        raise ValueError(f"mode must be 'instantaneous' or 'running_mean', got {mode!r}")
    return 100.0 * elapsed / rohmert_endurance_s(f)


class StreamingCE:
    """Per-frame CE for a live stream; :meth:`step` equals :func:`consumed_endurance` frame by frame."""

    def __init__(self, mode: Literal["instantaneous", "running_mean"] = "instantaneous") -> None:
        if mode not in ("instantaneous", "running_mean"):
            raise ValueError(f"mode must be 'instantaneous' or 'running_mean', got {mode!r}")
        self.mode = mode
        self._t0: float | None = None
        self._t_prev = 0.0
        self._acc = 0.0
        self._weight = 0.0

    def step(self, t: float, mvc_pct: float) -> float:
        f = float(mvc_pct)
        if self._t0 is None:
            self._t0 = self._t_prev = float(t)
        if self.mode == "running_mean":
            dt = float(t) - self._t_prev
            self._acc += f * dt
            self._weight += dt
            if self._weight > 0.0:
                f = self._acc / self._weight
        self._t_prev = float(t)
        f = min(f, 100.0)
        if not f > CE_THRESHOLD_PCT:
            return 0.0
        return 100.0 * (float(t) - self._t0) / (1236.5 / (f - CE_THRESHOLD_PCT) ** 0.618 - 72.5)


def ce_per_period(t: ArrayLike, ce_pct: ArrayLike, period_ends_s: ArrayLike) -> NDArray[np.float64]:
    """Mean per-frame CE [%] of each period between ratings (module docstring).

    ``period_ends_s`` are the rating times [s], increasing; period i holds the frames with
    t in (end_{i−1}, end_i] (the first from the first frame on). A period without frames is NaN.
    """
    t = np.asarray(t, dtype=float)
    ce = np.asarray(ce_pct, dtype=float)
    ends = np.asarray(period_ends_s, dtype=float)
    if t.ndim != 1 or ce.shape != t.shape:
        raise ValueError(f"t and ce_pct must be 1-D and equally long, got {t.shape} and {ce.shape}")
    if ends.ndim != 1 or np.any(~np.isfinite(ends)) or np.any(np.diff(ends) <= 0.0):
        raise ValueError("rating times must be finite and strictly increasing")
    out = np.full(ends.size, np.nan)
    lo = -np.inf
    for i, hi in enumerate(ends.tolist()):
        sel = (t > lo) & (t <= hi)
        if sel.any():
            out[i] = float(ce[sel].mean())
        lo = hi
    return out
