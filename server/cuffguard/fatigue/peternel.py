"""Per-muscle fatigue model of Peternel et al. 2019, as used by Engbers 2025 (thesis Eq. 1, Table II).

    dV/dt = k·(1 − V)·f / C      if f ≥ f_th
    dV/dt = −k·V·R / C           if f < f_th

V is the fatigue in [0, 1] (dimensionless), f the muscle force [N], C the capacity [N·s], R the
recovery rate [N], f_th the recovery threshold [N] and k the slowdown factor (Table II: 0.1 for the
game, 1 for the appendix grids). The capacity follows thesis Appendix C, Eq. 4 with the printed
typos corrected (``ln(0.1 − 0.993)`` → ``ln(1 − 0.993)``): C = −f_ref·T_end / ln(1 − 0.993) with
f_ref = F_max and T_end = 10 s, i.e. ten seconds of a maximal hold drives V to 0.993.

For a force held constant over a step the ODE is linear in V, so :func:`step` integrates it exactly:
V' = 1 − (1 − V)·exp(−k·f·dt/C) when loading, V' = V·exp(−k·R·dt/C) when recovering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Fatigue level reached after T_end seconds at f_ref (thesis Appendix C).
V_END = 0.993


def capacity(f_ref_n: ArrayLike, t_end_s: float = 10.0, v_end: float = V_END) -> NDArray[np.float64]:
    """Capacity C [N·s] from a reference force [N] held for ``t_end_s`` seconds (thesis App. C, Eq. 4)."""
    if not 0.0 < v_end < 1.0:
        raise ValueError(f"v_end must lie in (0, 1), got {v_end}")
    if t_end_s <= 0.0:
        raise ValueError(f"t_end_s must be positive, got {t_end_s}")
    return -np.asarray(f_ref_n, dtype=float) * t_end_s / math.log(1.0 - v_end)


@dataclass(frozen=True)
class PeternelParams:
    """Parameters of thesis Eq. 1 for a set of muscles (arrays broadcast against each other).

    ``capacity_ns`` [N·s], ``threshold_n`` [N], ``recovery_n`` [N] (thesis R = 0.5),
    ``slowdown`` [-] (thesis 0.1 in the game), ``sample_time_s`` [s] (thesis 1/3 s).
    """

    capacity_ns: NDArray[np.float64]
    threshold_n: NDArray[np.float64]
    recovery_n: float = 0.5
    slowdown: float = 0.1
    sample_time_s: float = 1.0 / 3.0
    #: −k/C [1/(N·s)], derived: :func:`step`'s decay exponent per newton and second.
    decay_per_ns: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    #: Whether some threshold is negative, i.e. a loading force can be negative (clipped to 0 in :func:`step`).
    negative_threshold: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "decay_per_ns", -self.slowdown / np.asarray(self.capacity_ns, dtype=float))
        object.__setattr__(self, "negative_threshold", bool(np.any(np.asarray(self.threshold_n) < 0.0)))

    @classmethod
    def from_max_force(
        cls,
        f_max_n: ArrayLike,
        *,
        t_end_s: float = 10.0,
        threshold_fraction: float = 0.1,
        recovery_n: float = 0.5,
        slowdown: float = 0.1,
        sample_time_s: float = 1.0 / 3.0,
    ) -> PeternelParams:
        """Thesis Table II defaults: C from F_max and 10 s, f_th = 0.1·F_max, R = 0.5, k = 0.1."""
        f_max = np.asarray(f_max_n, dtype=float)
        if np.any(~np.isfinite(f_max)) or np.any(f_max <= 0):
            raise ValueError("f_max_n must be finite and positive")
        return cls(
            capacity_ns=capacity(f_max, t_end_s),
            threshold_n=threshold_fraction * f_max,
            recovery_n=recovery_n,
            slowdown=slowdown,
            sample_time_s=sample_time_s,
        )


def rate(v: ArrayLike, force_n: ArrayLike, p: PeternelParams) -> NDArray[np.float64]:
    """dV/dt [1/s] of thesis Eq. 1 (times the slowdown factor) at fatigue ``v`` under ``force_n``."""
    v = np.asarray(v, dtype=float)
    f = np.asarray(force_n, dtype=float)
    loading = f >= p.threshold_n
    return p.slowdown * np.where(loading, (1.0 - v) * f, -v * p.recovery_n) / p.capacity_ns


def step(v: ArrayLike, force_n: ArrayLike, dt_s: float, p: PeternelParams) -> NDArray[np.float64]:
    """Exact solution of thesis Eq. 1 over ``dt_s`` seconds with the force held constant.

    Result stays in [0, 1] for any ``dt_s`` ≥ 0 when ``v`` starts there.
    """
    if not dt_s >= 0.0:
        raise ValueError(f"dt_s must be non-negative, got {dt_s}")
    v = np.asarray(v, dtype=float)
    f = np.asarray(force_n, dtype=float)
    loading = f >= p.threshold_n
    # One exponential per muscle: the decay rate is k·f/C when loading and k·R/C when recovering.
    decay = np.where(loading, f, p.recovery_n)
    if p.negative_threshold:
        np.maximum(decay, 0.0, out=decay)
    decay *= p.decay_per_ns * dt_s
    np.exp(decay, out=decay)
    # Both branches at once, with L = 1 when loading and 0 otherwise: V' = L + (V − L)·decay
    # (1 − (1 − V)·decay and V·decay, the same to rounding). Few numpy calls: this runs per sample.
    out = v - loading
    out *= decay
    out += loading
    return out


def time_to_reach(v0: ArrayLike, v_target: ArrayLike, force_n: ArrayLike, p: PeternelParams) -> NDArray[np.float64]:
    """Seconds a constant force needs to take fatigue from ``v0`` to ``v_target`` (inf if never).

    Inverts :func:`step`: loading gives t = C/(k·f)·ln((1 − v0)/(1 − v_target)).
    """
    v0 = np.asarray(v0, dtype=float)
    vt = np.asarray(v_target, dtype=float)
    f = np.asarray(force_n, dtype=float)
    loading = (f >= p.threshold_n) & (f > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = p.capacity_ns / (p.slowdown * f) * np.log((1.0 - v0) / (1.0 - vt))
    t = np.where(loading & (vt >= v0), t, np.inf)
    return np.where(vt <= v0, 0.0, t)
