"""Rigid-tendon muscle force per unit activation and passive fibre force (what the RMR solver uses).

With a rigid tendon the fibre length follows from the musculotendon length l_mt, tendon slack
length l_ts, optimal fibre length l_o and pennation at optimum α_o under the constant-thickness
assumption (OpenSim's fixed-width pennation model): l_f·sin α = l_o·sin α_o and
l_f·cos α = l_mt − l_ts. Along the tendon, per unit activation and at zero fibre velocity
(force–velocity multiplier 1), the muscle pulls with F_max · f_L(l̃) · cos α; passively with
F_max · f_PE(l̃) · cos α (l̃ = l_f/l_o). Units: m, N, rad.

Curves (``curves`` argument):

- :class:`TabulatedCurves` — the model's own curves, sampled from OpenSim when the geometry table
  was built: for the reference model Millard et al. 2012 (J Biomech Eng 135:021005), i.e.
  OpenSim's ``ActiveForceLengthCurve`` (here with minimum value 0, so a fibre outside
  l̃ ∈ [0.4441, 1.8123] pulls with no active force) and ``FiberForceLengthCurve`` (defaults: zero
  at l̃ = 1, 1 at l̃ = 1.7, linear beyond). Sampled every 0.002 in l̃ and interpolated linearly
  (the curves are C², so the interpolation error is < 1e-5 of F_max; checked against OpenSim in
  tests/muscles/test_rmr_peer.py); passive force is extrapolated linearly past the last sample.
- ``None`` — Thelen 2003 (J Biomech Eng 125:70): Gaussian active curve exp(−(l̃ − 1)²/γ), γ = 0.45,
  floored at ``FL_FLOOR``; passive (exp(k_PE(l̃ − 1)/ε₀) − 1)/(exp(k_PE) − 1), k_PE = 4, ε₀ = 0.6,
  zero for l̃ ≤ 1. The fallback for tables without sampled curves.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

GAMMA = 0.45
K_PE = 4.0
EPS0 = 0.6
#: Floor of the Thelen active curve: keeps every muscle able to pull a little at extreme lengths
#: (documented approximation; the model's tabulated curves have no floor).
FL_FLOOR = 0.05


@dataclass(frozen=True)
class TabulatedCurves:
    """Per-muscle curves sampled on a uniform normalised-length axis ``x0 + dx·k`` (k < samples)."""

    x0: float
    dx: float
    active: Array  # (n, k) active force–length multiplier
    passive: Array  # (n, k) passive force–length multiplier
    # Derived in __post_init__ (flattened curves, row offsets, slope past the last sample).
    _flat_a: Array = field(init=False, repr=False, compare=False)
    _flat_p: Array = field(init=False, repr=False, compare=False)
    _row: NDArray[np.int64] = field(init=False, repr=False, compare=False)
    _slope_end: Array = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.active.shape != self.passive.shape or self.active.ndim != 2 or self.active.shape[1] < 2:
            raise ValueError("curves need matching (n, k >= 2) active and passive samples")
        if not self.dx > 0:
            raise ValueError("curve sample step must be positive")
        n, k = self.active.shape
        object.__setattr__(self, "_flat_a", np.ascontiguousarray(self.active).ravel())
        object.__setattr__(self, "_flat_p", np.ascontiguousarray(self.passive).ravel())
        object.__setattr__(self, "_row", np.arange(n) * k)
        object.__setattr__(self, "_slope_end", (self.passive[:, -1] - self.passive[:, -2]) / self.dx)

    @classmethod
    def from_table(cls, axis: ArrayLike, active: ArrayLike, passive: ArrayLike) -> TabulatedCurves | None:
        """From a table's ``curve_norm_length`` (k,) and curve arrays (n, k); None when absent."""
        x = np.asarray(axis, dtype=float)
        if x.size < 2:
            return None
        dx = float(x[1] - x[0])
        if not np.allclose(np.diff(x), dx, rtol=1e-9, atol=1e-12):
            raise ValueError("curve_norm_length must be uniformly spaced")
        return cls(float(x[0]), dx, np.asarray(active, dtype=float), np.asarray(passive, dtype=float))

    def _lookup(self, flat: Array, lt: Array) -> tuple[Array, Array, NDArray[np.int64]]:
        k = self.active.shape[1]
        u = (lt - self.x0) / self.dx
        i = np.clip(np.floor(u).astype(np.int64), 0, k - 2)
        f = np.clip(u - i, 0.0, 1.0)
        idx = self._row + i
        return flat[idx] * (1.0 - f) + flat[idx + 1] * f, u, i

    def active_multiplier(self, lt: Array) -> Array:
        return self._lookup(self._flat_a, lt)[0]

    def passive_multiplier(self, lt: Array) -> Array:
        val, u, _ = self._lookup(self._flat_p, lt)
        k = self.active.shape[1]
        beyond = u > k - 1
        if np.any(beyond):
            val = np.where(beyond, self.passive[:, -1] + self._slope_end * (u - (k - 1)) * self.dx, val)
        return val


def fibre_state(l_mt: ArrayLike, l_ts: ArrayLike, l_opt: ArrayLike, alpha_opt: ArrayLike,
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normalised fibre length l̃ and cos(pennation) for rigid tendons."""
    along = np.maximum(np.asarray(l_mt, float) - np.asarray(l_ts, float), 1e-4)
    across = np.asarray(l_opt, float) * np.sin(np.asarray(alpha_opt, float))
    l_f = np.hypot(along, across)
    return l_f / np.asarray(l_opt, float), along / l_f


def active_gain(l_mt: ArrayLike, f_max: ArrayLike, l_ts: ArrayLike, l_opt: ArrayLike,
                alpha_opt: ArrayLike, curves: TabulatedCurves | None = None) -> NDArray[np.float64]:
    """Tendon force [N] per unit activation: F_max · f_L(l̃) · cos α (shape of ``l_mt``)."""
    lt, cos_a = fibre_state(l_mt, l_ts, l_opt, alpha_opt)
    fl = np.maximum(np.exp(-((lt - 1.0) ** 2) / GAMMA), FL_FLOOR) if curves is None else curves.active_multiplier(lt)
    return np.asarray(f_max, float) * fl * cos_a


def passive_force(l_mt: ArrayLike, f_max: ArrayLike, l_ts: ArrayLike, l_opt: ArrayLike,
                  alpha_opt: ArrayLike, curves: TabulatedCurves | None = None) -> NDArray[np.float64]:
    """Passive tendon force [N] (shape of ``l_mt``)."""
    lt, cos_a = fibre_state(l_mt, l_ts, l_opt, alpha_opt)
    if curves is None:
        fp = (np.exp(K_PE * (np.maximum(lt, 1.0) - 1.0) / EPS0) - 1.0) / (np.exp(K_PE) - 1.0)
    else:
        fp = curves.passive_multiplier(lt)
    return np.asarray(f_max, float) * fp * cos_a


class RigidTendonForces:
    """:func:`active_gain` and :func:`passive_force` of one frame's n muscles in one pass.

    Same equations and the same numbers (to rounding) as those two functions with the same curves;
    what differs is the cost, which is what the 1 kHz step pays for (at n = 22 each numpy call
    costs about as much as its arithmetic): the per-muscle constants are folded once, and both
    curves are read with one gather from an interleaved table of (active, passive, slope to the next
    sample of each) — the linear interpolation of :meth:`TabulatedCurves._lookup`. When
    ``l_mt_range`` (per-muscle lowest and highest musculotendon length the caller will pass, e.g.
    the geometry table's extremes: its interpolation is a convex combination of samples) keeps
    every fibre inside the sampled curves, the clipping of the general path is provably a no-op and
    is skipped; otherwise (and for the Thelen curves) the general functions themselves are called.
    """

    def __init__(self, f_max: ArrayLike, l_ts: ArrayLike, l_opt: ArrayLike, alpha_opt: ArrayLike,
                 curves: TabulatedCurves | None, l_mt_range: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        f_max, l_ts, l_opt, alpha = (np.asarray(x, float) for x in (f_max, l_ts, l_opt, alpha_opt))
        self._fl = (f_max, l_ts, l_opt, alpha)
        self.curves = curves
        self._l_ts = l_ts
        self._across = l_opt * np.sin(alpha)
        self._inside = False
        if curves is None:
            return
        n, k = curves.active.shape
        # u = l_f/(l_opt·dx) − x0/dx is the fractional sample index of l̃ = l_f/l_opt.
        self._u_scale, self._u_off = 1.0 / (l_opt * curves.dx), curves.x0 / curves.dx
        pairs = np.empty((n, k, 4))
        for j, c in enumerate((curves.active, curves.passive)):
            pairs[:, :, j] = c
            pairs[:, :-1, 2 + j] = np.diff(c, axis=1)
            pairs[:, -1, 2 + j] = c[:, -1] - c[:, -2]
        # The fast path reads F_max·(curve) directly and finds muscle j's samples at row offset
        # j·k folded into the index: g = u + j·k has u's fractional part.
        self._pairs_n = (pairs * f_max[:, None, None]).reshape(n * k, 4)
        self._g_off = np.arange(n) * k - self._u_off
        if l_mt_range is not None:
            u = [self._index(np.asarray(x, float))[2] for x in l_mt_range]
            along = np.asarray(l_mt_range[0], float) - l_ts
            self._inside = bool(np.all(along >= 1e-4) and np.all(u[0] >= 0.0) and np.all(u[1] < k - 1))

    def _index(self, l_mt: Array) -> tuple[Array, Array, Array]:
        """l_f·cos α, l_f and the fractional curve-sample index u (fibre_state, rigid tendon)."""
        along = np.maximum(l_mt - self._l_ts, 1e-4)
        l_f = np.hypot(along, self._across)
        return along, l_f, l_f * self._u_scale - self._u_off

    def __call__(self, l_mt: Array) -> tuple[Array, Array]:
        """Active gain F_max·f_L·cos α [N] and passive force F_max·f_PE·cos α [N], shapes (n,)."""
        if not self._inside:  # fibres may leave the sampled curves: the general path, with its clipping
            return active_gain(l_mt, *self._fl, self.curves), passive_force(l_mt, *self._fl, self.curves)
        along = l_mt - self._l_ts  # no clipping needed (see the class docstring)
        l_f = np.hypot(along, self._across)
        g = l_f * self._u_scale + self._g_off
        i = g.astype(np.int64)  # g ≥ 0: truncation is floor
        s = self._pairs_n.take(i, axis=0)  # take: several times cheaper than fancy indexing here
        d, cos_a = g - i, along / l_f
        # 1-D operations: small strided 2-D broadcasts cost several times more in numpy.
        return (s[:, 0] + s[:, 2] * d) * cos_a, (s[:, 1] + s[:, 3] * d) * cos_a
