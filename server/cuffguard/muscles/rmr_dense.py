"""The real-time RMR frame as a small dense QP on DAQP (a dual active-set solver).

Same problem as :mod:`cuffguard.muscles.rmr` (formulation and sources there), variables
x = (a, r) — n activations and 3 reserves [N·m] — in DAQP's form (Arnström, Bemporad & Axehill
2022, IEEE TAC 67(8):4362, https://darnstrom.github.io/daqp):

    minimise ½·xᵀHx,   H = diag(2·w, 2·w_r)
    subject to lo ≤ a ≤ hi (simple bounds; r free),
               Σ_i R_ij·g_i·a_i + r_j = τ_j − Σ_i R_ij·p_i          (equalities, j = 1..3)
               Σ_i (n_k·d_i)·g_i·a_i ≥ n_k·(F_0 − Σ_i d_i·p_i)     (pyramid faces, k = 1..m)

Why an active-set solver for the 1 kHz loop: the problem is tiny (n + 3 = 25 variables, 3 + m
rows) and changes little from one millisecond to the next, so the optimal active set of the last
frame is almost always the next one's: DAQP then needs 1–2 iterations, and its answer is the exact
KKT point (no ADMM tolerance, no polishing factorisation, no step-size adaptation). osqp, by
contrast, refactorises its KKT matrix whenever the constraint matrix changes, i.e. every frame.

Per frame the constraint rows are written in place: with the interpolated geometry V = [R | d]
(n, 6) and T = blockdiag(I₃, N) (3 + m, 6; N the pyramid's inward normals), the rows are
(T·Vᵀ)·diag(g) and the right-hand side is T·(z − Vᵀ·p) with z = (τ, F_0). (In the code V carries
the interpolated length as a leading column, which T's zero first column ignores: the
interpolation's contiguous rows go in as they come.) The working set is kept
between frames (warm start); :meth:`DenseRMRQP.cold` forgets it.
"""

from __future__ import annotations

import time

import daqp
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: DAQP's infinity (bounds at or beyond it are treated as absent).
INF = 1e30
#: DAQP's ``sense`` flag for an equality (immutable active) constraint.
EQUALITY = 5
#: DAQP's exit flags (daqp.h), as status text.
STATUS = {2: "solved (soft)", 1: "solved", -1: "primal infeasible", -2: "cycling", -3: "unbounded",
          -4: "iteration limit reached", -5: "non-convex", -6: "overdetermined initial working set",
          -7: "run time limit reached"}


class DenseRMRQP:
    """One DAQP workspace for n muscles and the cone normals ``normals`` (m, 3; m may be 0)."""

    def __init__(self, weights: Array, reserve_weight: float, normals: Array,
                 time_limit_s: float | None = None) -> None:
        n, m = len(weights), len(normals)
        self.n, self.m = n, m
        # T acts on the interpolated rows [length | moment arms | directions] (n, 7): column 0 is zero.
        self._t = np.zeros((3 + m, 7))
        self._t[:3, 1:4] = np.eye(3)
        self._t[3:, 4:] = normals
        self._h = np.diag(np.concatenate([2.0 * np.asarray(weights, float), np.full(3, 2.0 * reserve_weight)]))
        self._a = np.zeros((3 + m, n + 3))
        self._a[:3, n:] = np.eye(3)
        self._a_mus = self._a[:, :n]  # the part rewritten every frame
        rows = n + 3 + 3 + m  # n + 3 simple bounds, then the 3 + m rows of A
        self._lo = np.full(rows, -INF)
        self._hi = np.full(rows, INF)
        self._sense = np.zeros(rows, dtype=np.int32)
        self._sense[n + 3: n + 6] = EQUALITY
        self._model = daqp.Model()
        self._lo[:n], self._hi[:n] = 0.0, 1.0
        flag = self._model.setup(self._h, np.zeros(n + 3), self._a, self._hi, self._lo, self._sense)
        status = flag[0] if isinstance(flag, tuple) else flag
        if status < 0:
            raise RuntimeError(f"DAQP setup failed: {STATUS.get(int(status), status)}")
        # DAQP's own time limit needs a profiling build (this wheel ignores it), so the limit is
        # checked here: a solve that took longer is reported as failed, not returned.
        self._time_limit_s = time_limit_s
        self._cold = True

    def cold(self) -> None:
        """Start the next solve from an empty working set (only the equalities active)."""
        self._cold = True

    @property
    def bounds(self) -> tuple[Array, Array]:
        """Writable views of the activation bounds (n,) of the next solve (fill before :meth:`load`)."""
        return self._lo[: self.n], self._hi[: self.n]

    def load(self, rows: Array, gain: Array, passive: Array, z: Array) -> None:
        """Write one frame: ``rows`` (n, 7) = [length | moment arms (3) | pull directions (3)]
        (:meth:`MuscleGeometry.packed`), gains and passive forces (n,) [N], z = (0, τ [N·m], F_0 [N])
        (7,); the bounds via :attr:`bounds`."""
        np.multiply(self._t @ rows.T, gain, out=self._a_mus)
        b = self._t @ (z - passive @ rows)
        n = self.n
        self._lo[n + 3:] = b
        self._hi[n + 3: n + 6] = b[:3]

    def solve(self) -> tuple[Array | None, str, int]:
        """Solve the loaded frame: x = (a, r) or None, status text, active-set iterations."""
        t0 = time.perf_counter() if self._time_limit_s is not None else 0.0
        if self._cold:
            self._model.update(A=self._a, bupper=self._hi, blower=self._lo, sense=self._sense)
            self._cold = False
        else:
            self._model.update(A=self._a, bupper=self._hi, blower=self._lo)
        x, _, flag, info = self._model.solve()
        iterations = int(info["iterations"])
        if self._time_limit_s is not None and flag >= 1 and time.perf_counter() - t0 > self._time_limit_s:
            flag = -7  # late: reported like DAQP's own time limit
        if flag < 1:
            if flag != -7:  # a late solve's working set is still optimal, a failed one is no warm start
                self._cold = True
            return None, STATUS.get(int(flag), f"daqp exit flag {flag}"), iterations
        return np.asarray(x), "solved", iterations


__all__ = ["STATUS", "DenseRMRQP"]
