"""Three-compartment muscle fatigue model (Xia & Frey-Law 2008), as Jang et al. (CHI 2017) use it.

Jang 2017, section "Three-Compartment Fatigue Model" (states in % of MVC, t in s):

    dM_R/dt = −C(t) + R·M_F
    dM_A/dt =  C(t) − F·M_A
    dM_F/dt =  F·M_A − R·M_F

    C(t) = L_D·(TL − M_A)   if M_A < TL and M_R > TL − M_A
           L_D·M_R          if M_A < TL and M_R ≤ TL − M_A
           L_R·(TL − M_A)   if M_A ≥ TL

TL = 100·T/T_max is the target load [%MVC]; F and R [1/s] are the fatigue and recovery rates;
L_D = L_R = 10 [1/s] (Frey-Law et al. 2012 sensitivity analysis). Optional: Looft et al. 2018's
rest multiplier r, R → r·R while TL ≤ ``rest_threshold_pct`` (r = 1, the default, is the
original model).

Integration. The right-hand side sums to zero, so M_A + M_R + M_F = 100 is invariant; we carry
M_A and M_F and set M_R = 100 − M_A − M_F. Each sample interval [t_{k−1}, t_k] is cut into equal
forward-Euler sub-steps h ≤ ``max_step_s`` with TL held at TL_k. If h·L_D ≤ 1, h·(L_R + F) ≤ 1
and h·r·R ≤ 1 every state stays in [0, 100] and M_A never overshoots TL (each update is a convex
combination), whatever the (irregular) sample spacing; ``max_step_s`` is lowered to meet these
bounds. Row 0 of the output is the initial state (default fully rested: M_R = 100).

Per-frame Euler (:func:`simulate_per_frame`, :class:`EulerTCM`; the default of the camera path):
as Jang et al.'s reference implementation (CHI 2017 code release): states M_A = 0, M_R = 100,
M_F = 0 at the first two frames; from the third frame on one explicit Euler step per frame,
x_k = x_{k−1} + dt_k·ẋ(x_{k−1}, TL_k) with dt_k = t_k − t_{k−1} that frame's own step, C(t) exactly as
printed above, all three states carried, in %, F and R per second. No sub-steps: a step with
dt·L_D > 1 (a gap of more than 0.1 s) can overshoot, as it does in the reference.

Reference parameters: Jang 2017 fit F = 0.0146, R = 0.0022 (all subjects); Frey-Law et al. 2012
shoulder F = 0.0182, R = 0.00168.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Jang 2017 ("Effect of Interaction Conditions"), fitted to all 24 subjects.
JANG_F, JANG_R = 0.0146, 0.0022
#: Frey-Law, Looft & Heitsman 2012, shoulder.
FREY_LAW_SHOULDER_F, FREY_LAW_SHOULDER_R = 0.0182, 0.00168


@dataclass(frozen=True)
class TCMParams:
    """Rates of the three-compartment model [1/s]; ``r`` is Looft's rest multiplier (1 = off)."""

    F: float = JANG_F
    R: float = JANG_R
    LD: float = 10.0
    LR: float = 10.0
    r: float = 1.0
    rest_threshold_pct: float = 0.0

    def __post_init__(self) -> None:
        for name in ("F", "R", "LD", "LR", "r"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"TCM parameter {name} must be a positive finite number, got {v!r}")
        if not math.isfinite(self.rest_threshold_pct) or self.rest_threshold_pct < 0.0:
            raise ValueError(f"rest_threshold_pct must be ≥ 0, got {self.rest_threshold_pct!r}")

    def stable_step(self) -> float:
        """Largest Euler sub-step [s] that keeps the states in [0, 100] (see module docstring)."""
        return 1.0 / max(self.LD, self.LR + self.F, self.r * self.R, self.R)


@dataclass(frozen=True)
class TCMState:
    """Compartment sizes [% MVC]; they sum to 100."""

    ma: float = 0.0
    mr: float = 100.0
    mf: float = 0.0

    def __post_init__(self) -> None:
        vals = (self.ma, self.mr, self.mf)
        if any(not math.isfinite(v) or v < 0.0 or v > 100.0 for v in vals) or abs(sum(vals) - 100.0) > 1e-6:
            raise ValueError(f"TCM states must lie in [0, 100] and sum to 100, got {vals}")


def _check_series(t: ArrayLike, tl: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    t = np.asarray(t, dtype=float)
    tl = np.asarray(tl, dtype=float)
    if t.ndim != 1 or tl.shape != t.shape:
        raise ValueError(f"t and target load must be 1-D and equally long, got {t.shape} and {tl.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(tl))):
        raise ValueError("t and target load must be finite")
    if t.size > 1 and np.any(np.diff(t) <= 0.0):
        raise ValueError("time stamps must be strictly increasing")
    if np.any(tl < 0.0):
        raise ValueError("target load (%MVC) must be ≥ 0")
    return t, tl


def simulate(
    t: ArrayLike,
    target_load_pct: ArrayLike,
    params: TCMParams = TCMParams(),
    initial: TCMState = TCMState(),
    max_step_s: float = 0.01,
) -> NDArray[np.float64]:
    """States (n, 3) = (M_A, M_R, M_F) [%] at the sample times ``t`` [s] for TL [%MVC]."""
    t, tl = _check_series(t, target_load_pct)
    if not max_step_s > 0.0:
        raise ValueError(f"max_step_s must be positive, got {max_step_s!r}")
    h_max = min(max_step_s, params.stable_step())
    F, R, LD, LR = params.F, params.R, params.LD, params.LR
    R_rest, thr = params.r * params.R, params.rest_threshold_pct
    ma, mf = initial.ma, initial.mf
    out = np.empty((t.size, 3))
    if t.size == 0:
        return out
    out[0] = (ma, 100.0 - ma - mf, mf)
    tt, ll = t.tolist(), tl.tolist()  # plain floats: this loop is the sequential hot spot
    for k in range(1, len(tt)):
        dt = tt[k] - tt[k - 1]
        n_sub = int(dt / h_max) + 1 if dt > h_max else 1
        h = dt / n_sub
        TL = ll[k]
        rr = R_rest if thr >= TL else R
        for _ in range(n_sub):
            mr = 100.0 - ma - mf
            c = (LD * (TL - ma) if mr > TL - ma else LD * mr) if ma < TL else LR * (TL - ma)
            fa = F * ma
            ma, mf = ma + h * (c - fa), mf + h * (fa - rr * mf)
        out[k, 0] = ma
        out[k, 1] = 100.0 - ma - mf
        out[k, 2] = mf
    return out


def simulate_batch(
    t: ArrayLike,
    target_load_pct: ArrayLike,
    F: ArrayLike,
    R: ArrayLike,
    LD: float = 10.0,
    LR: float = 10.0,
    max_step_s: float = 0.5,
) -> NDArray[np.float64]:
    """M_F (n, k) [%] for k parameter pairs (F[j], R[j]) at once, for fitting.

    Piecewise-exponential steps (not Euler) so that steps of ~0.5 s stay accurate and stable: over
    a step the regime of C(t) found at its start is kept, M_F is frozen for the M_A update, which
    then relaxes exactly towards its regime's equilibrium (L_D·TL/(L_D+F), L_D·(100−M_F)/(L_D+F)
    or L_R·TL/(L_R+F)); M_F is then advanced exactly with the step's mean M_A. M_A is clipped to
    100 − M_F. Against :func:`simulate` this differs by < 0.01 % M_F on Jang-like loads at 0.5 s.
    """
    t, tl = _check_series(t, target_load_pct)
    Fv = np.atleast_1d(np.asarray(F, dtype=float))
    Rv = np.atleast_1d(np.asarray(R, dtype=float))
    if Fv.shape != Rv.shape or Fv.ndim != 1 or np.any(Fv <= 0) or np.any(Rv <= 0):
        raise ValueError("F and R must be 1-D positive arrays of equal length")
    if not max_step_s > 0.0:
        raise ValueError(f"max_step_s must be positive, got {max_step_s!r}")
    h_max = min(max_step_s, 0.5 / float(Fv.max()))  # keeps F·h ≤ 0.5, so M_F cannot overshoot
    kd, kr = LD + Fv, LR + Fv
    ma = np.zeros_like(Fv)
    mf = np.zeros_like(Fv)
    out = np.empty((t.size, Fv.size))
    if t.size == 0:
        return out
    out[0] = mf
    for k in range(1, t.size):
        dt = t[k] - t[k - 1]
        n_sub = int(dt / h_max) + 1 if dt > h_max else 1
        h = dt / n_sub
        TL = tl[k]
        e_r = np.exp(-Rv * h)
        for _ in range(n_sub):
            develop = ma < TL
            saturated = 100.0 - ma - mf <= TL - ma
            target = np.where(develop, np.where(saturated, LD * (100.0 - mf) / kd, LD * TL / kd), LR * TL / kr)
            rate = np.where(develop, kd, kr)
            decay = np.exp(-rate * h)
            mean_ma = target + (ma - target) * (1.0 - decay) / (rate * h)
            mf = mf * e_r + (Fv * mean_ma / Rv) * (1.0 - e_r)
            ma = np.clip(target + (ma - target) * decay, 0.0, 100.0 - mf)
        out[k] = mf
    return out


def endurance_time(
    target_load_pct: float, params: TCMParams = TCMParams(), max_time_s: float = 3600.0, step_s: float = 0.01
) -> float:
    """Time [s] until a constant load can no longer be held: M_A + M_R = 100 − M_F falls to TL.

    This is Frey-Law et al. 2012's endurance criterion (residual capacity equals the target).
    Returns ``inf`` when it is not reached within ``max_time_s``.
    """
    if not 0.0 < target_load_pct <= 100.0:
        raise ValueError(f"target load must lie in (0, 100] %MVC, got {target_load_pct!r}")
    h = min(step_s, params.stable_step())
    F, R, LD, LR, TL = params.F, params.R, params.LD, params.LR, float(target_load_pct)
    ma = mf = 0.0
    t = 0.0
    while t < max_time_s:
        mr = 100.0 - ma - mf
        c = (LD * (TL - ma) if mr > TL - ma else LD * mr) if ma < TL else LR * (TL - ma)
        fa = F * ma
        ma, mf = ma + h * (c - fa), mf + h * (fa - R * mf)
        t += h
        if 100.0 - mf <= TL:
            return t
    return math.inf


class EulerTCM:
    """One explicit Euler step per frame (module docstring), streaming: :meth:`step` takes a frame's
    time [s] and target load [%MVC] and returns (M_A, M_R, M_F) [%] at that frame."""

    def __init__(self, params: TCMParams = TCMParams(), initial: TCMState = TCMState()) -> None:
        self.params = params
        self.ma, self.mr, self.mf = initial.ma, initial.mr, initial.mf
        self.frames = 0
        self._t_prev: float | None = None

    def step(self, t: float, target_load_pct: float) -> tuple[float, float, float]:
        t, TL = float(t), float(target_load_pct)
        if not (math.isfinite(t) and math.isfinite(TL)) or TL < 0.0:
            raise ValueError(f"need a finite time and a target load ≥ 0 %MVC, got t={t!r}, TL={TL!r}")
        if self._t_prev is not None and t <= self._t_prev:
            raise ValueError(f"time stamps must be strictly increasing: {t} s after {self._t_prev} s")
        if self.frames >= 2:
            p = self.params
            dt = t - self._t_prev  # type: ignore[operator]
            ma, mr, mf = self.ma, self.mr, self.mf
            c = (p.LD * (TL - ma) if mr > TL - ma else p.LD * mr) if ma < TL else p.LR * (TL - ma)
            rr = p.r * p.R if p.rest_threshold_pct >= TL else p.R
            self.ma = ma + dt * (c - p.F * ma)
            self.mr = mr + dt * (-c + rr * mf)
            self.mf = mf + dt * (p.F * ma - rr * mf)
        self.frames += 1
        self._t_prev = t
        return self.ma, self.mr, self.mf


def simulate_per_frame(
    t: ArrayLike, target_load_pct: ArrayLike, params: TCMParams = TCMParams(), initial: TCMState = TCMState()
) -> NDArray[np.float64]:
    """States (n, 3) = (M_A, M_R, M_F) [%] by one Euler step per frame from the third frame on."""
    t, tl = _check_series(t, target_load_pct)
    model = EulerTCM(params, initial)
    out = np.empty((t.size, 3))
    for k, (tk, lk) in enumerate(zip(t.tolist(), tl.tolist(), strict=True)):
        out[k] = model.step(tk, lk)
    return out
