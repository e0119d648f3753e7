"""Rapid muscle redundancy (RMR) solver on osqp, after Belli et al. 2023 (thesis ref. [21]).

Per frame, with geometry interpolated at pose q and the arm's inverse dynamics (pinocchio):

    minimise   Σ_i w_i·a_i² + w_r·Σ_j r_j²                 (a: activations, r: reserves [N·m])
    subject to Σ_i R_ij·(g_i·a_i + p_i) + r_j = τ_j         (torque balance, j = 3 coordinates)
               a_lo ≤ a ≤ a_hi                              (activation dynamics, below)
               n_k·(Σ_i d_i·(g_i·a_i + p_i) − F_0) ≥ 0       (stability pyramid, k = faces)

R: moment arms [m]; g_i: force per unit activation [N] (rigid tendon, see
:mod:`cuffguard.muscles.force_length`; the model's Millard 2012 curves); p_i: passive fibre force
[N] (on by default, as the peer solver); τ: torques from
inverse dynamics [N·m]; d_i: net pull direction of muscle i on the arm; F_0: force the joint would
carry without muscles (:meth:`ShoulderArm.reaction_force`). The humeral head presses on the glenoid
with F_GH = Σ d_i·F_i − F_0 [N, ground] — reported as ``reaction_force_n`` — and the stability
constraint keeps F_GH in a pyramid approximating the circular glenoid cone (default: 12 faces
straddling the circle by ±1.7 % in tan, :mod:`cuffguard.muscles.cone`).

Activation dynamics (first-order, time constants τ_act = 10 ms, τ_deact = 40 ms as in the
reference model's Millard muscles): the exact response over dt to full excitation and to none,
    a_hi = a_prev + (1 − a_prev)·(1 − exp(−dt/τ_act)),   a_lo = a_prev·exp(−dt/τ_deact),
bounds what the next frame can reach; ``dt_s=None`` (static pose, first frame) drops them. After a
failed frame the bounds widen by the time elapsed since the last solved one.

The peer (BATON's RMR solver, the thesis's solver family; compared in docs/validation.md) solves
the same problem with SLSQP: activations and reserve controls, objective Σ a² + 10·Σ r² (reserve
actuators of optimal force 1 N·m), muscle force (f_L·f_V·F_max·cos α)·a + f_PE·F_max·cos α with
rigid tendons, the induced coordinate accelerations equal to the wanted ones within a relative
tolerance (0.1 %, retried at 0.5 %), and OpenSim's glenohumeral joint reaction inside the circular
cone c = (angle/max angle)² − 1 ≤ 0. At the solution the accelerations are the wanted ones, so its
constraint is our torque balance (τ from inverse dynamics) and its joint reaction is our F_GH
(checked against OpenSim's joint reaction with the accelerations held at zero).

Differences from the peer, documented: d_i is the unit pull of the muscle's path where it leaves
the arm (from the OpenSim path incl. wrap points, tabulated), not recomputed from path points per
frame; the cone is a ``faces``-sided pyramid (``cone="circular"``: the exact circle, by cutting
planes, :mod:`cuffguard.muscles.rmr_cuts`); force–velocity is neglected (f_V = 1 at the static
poses compared); reserves are unbounded with weight w_r (default 10 per (N·m)², as the peer);
the reported reserves are τ − Σ R·F, i.e. they also absorb osqp's primal residual, so the torque
balance holds exactly. ``objective_scale`` (default 0.03) trades a little optimality (worst grid
pose 1.4 % of F_max from the unscaled solution) for far fewer ADMM iterations near the cone's edge.

Implementation (``RMRSolver(..., qp="daqp")``, the default for :meth:`RMRSolver.solve`): the frame
is a 25-variable dense QP solved exactly by DAQP's dual active-set method, warm-started from the
previous frame's working set (:mod:`cuffguard.muscles.rmr_dense`); the inputs are computed with
as few numpy calls as possible — one gather for the interpolation, one for both force–length
curves (:class:`~cuffguard.muscles.force_length.RigidTendonForces`), the arm's closed-form
inverse dynamics on plain floats (:meth:`ShoulderArm.loads`, equal to pinocchio's to rounding) —
because at this size each call costs about what its arithmetic does. The osqp problem below
serves :func:`static_forces` and ``qp="osqp"`` (the reference path; docs/benchmarks.md compares).

osqp: one problem set up once (with a representative frame, since osqp's Ruiz
scaling is fixed at setup); per frame only the constraint matrix's CSC data array (fixed dense
sparsity pattern) and the bounds are updated in place and the solve is warm-started from the
previous solution. Frames osqp does not solve are retried once cold, then reported with their
status and NaN results, never numbers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech.shoulder_dynamics import ShoulderArm
from cuffguard.muscles.cone import stability_cone
from cuffguard.muscles.force_length import RigidTendonForces, TabulatedCurves, active_gain, passive_force
from cuffguard.muscles.geometry import GeometrySource
from cuffguard.muscles.rmr_circular import solve_circular
from cuffguard.muscles.rmr_cuts import solve_circular_cuts
from cuffguard.muscles.rmr_dense import STATUS, DenseRMRQP
from cuffguard.muscles.rmr_types import RMROptions, RMRResult

Array = NDArray[np.float64]

#: ``RMROptions()``: the defaults (a frozen, shareable value).
DEFAULT_OPTIONS = RMROptions()

#: osqp's initial ADMM step size (its default), restored on every cold start.
RHO0 = 0.1


class RMRSolver:
    """Warm-started RMR QP for one geometry + arm; keeps the previous activations for the bounds.

    ``qp`` chooses the solver of :meth:`solve` for the pyramid cones: "daqp" (default; the exact
    dense active-set solution, :mod:`cuffguard.muscles.rmr_dense`) or "osqp" (the ADMM problem
    below, with the osqp settings of :class:`RMROptions`). :func:`static_forces` always uses osqp.
    """

    def __init__(self, geometry: GeometrySource, arm: ShoulderArm, options: RMROptions = DEFAULT_OPTIONS,
                 qp: str = "daqp") -> None:
        if qp not in ("daqp", "osqp"):
            raise ValueError(f"qp must be 'daqp' or 'osqp', got {qp!r}")
        self.geometry, self.arm, self.options = geometry, arm, options
        t = geometry.table
        self.names = geometry.names
        n = self.n = len(self.names)
        self._params = (t.f_max_n, t.tendon_slack_length_m, t.optimal_fiber_length_m, t.pennation_rad)
        self.curves = (TabulatedCurves.from_table(t.curve_norm_length, t.active_force_length, t.passive_force_length)
                       if options.force_length == "model" else None)
        gl = t.glenoid
        self.cone = stability_cone(t.joint.parent_origin_m, gl.center_m, gl.edge_m,
                                   options.cone_faces, options.cone_half_angle_rad,
                                   placement="inscribed" if options.cone == "circular" else options.cone)
        self._exact = options.stability and options.cone == "circular"
        m = self.m = options.cone_faces if options.stability and not self._exact else 0
        w = np.ones(n) if options.muscle_weights is None else np.asarray(options.muscle_weights, float)
        if w.shape != (n,) or np.any(w <= 0):
            raise ValueError(f"muscle_weights must be {n} positive numbers")
        self._w = w
        lengths = np.asarray(t.lengths).reshape(-1, n)
        self._forces = RigidTendonForces(*self._params, self.curves, (lengths.min(axis=0), lengths.max(axis=0)))
        self._no_passive = np.zeros(n)
        self._span, self._decay = -1.0, (0.0, 1.0)
        self._dense = (None if self._exact or qp == "osqp" else
                       DenseRMRQP(w, options.reserve_weight, self.cone.normals if m else np.zeros((0, 3)),
                                  options.time_limit_s))
        self._p_diag = np.concatenate([2.0 * w, np.full(3, 2.0 * options.reserve_weight)])
        p = sp.diags(options.objective_scale * self._p_diag).tocsc()
        # Fixed pattern: muscle column j has rows 0-2 (torque), 3+j (bound), cone rows; reserve
        # column k has rows k and 3+n+k. Data is rewritten in place every frame.
        rows_mus = np.concatenate([np.arange(3)[None].repeat(n, 0), 3 + np.arange(n)[:, None],
                                   6 + n + np.arange(m)[None].repeat(n, 0)], axis=1)
        rows_res = np.array([[k, 3 + n + k] for k in range(3)])
        indices = np.concatenate([rows_mus.ravel(), rows_res.ravel()]).astype(np.int32)
        indptr = np.concatenate([np.arange(n + 1) * (4 + m), n * (4 + m) + 2 * np.arange(1, 4)]).astype(np.int32)
        self._data = np.zeros(len(indices))
        self._mus = self._data[: n * (4 + m)].reshape(n, 4 + m)
        self._mus[:, 3] = 1.0
        self._data[n * (4 + m):] = 1.0
        self._rows = 6 + n + m
        self._l = np.zeros(self._rows)
        self._u = np.zeros(self._rows)
        self._l[3 + n: 6 + n], self._u[3 + n: 6 + n] = -np.inf, np.inf
        self._u[6 + n:] = np.inf
        self._a_prev = np.full(n, options.min_activation)
        self._since_ok_s = 0.0
        # osqp computes its Ruiz equilibration once, at setup, and reuses it after every update:
        # set up with a representative frame (the table's centre pose), not with placeholders.
        self._load(0.5 * (t.lower + t.upper), None, None, None, None)
        data = np.where(self._data == 0.0, 1e-12, self._data)  # explicit entries keep the pattern
        a_mat = sp.csc_matrix((data, indices, indptr), shape=(self._rows, n + 3))
        limit = {} if options.time_limit_s is None else {"time_limit": options.time_limit_s}
        if options.adaptive_rho_interval:
            limit["adaptive_rho_interval"] = int(options.adaptive_rho_interval)
        self._solver = osqp.OSQP()
        self._solver.setup(p, np.zeros(n + 3), a_mat, self._l, self._u, verbose=False, warm_starting=True,
                           eps_abs=options.eps_abs, eps_rel=options.eps_rel, max_iter=options.max_iter,
                           polishing=options.polish, rho=RHO0, **limit)
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame (next solve starts cold; dt bounds use a = min_activation)."""
        self._a_prev = np.full(self.n, self.options.min_activation)
        self._since_ok_s = 0.0
        self._cold_start()
        if self._dense is not None:
            self._dense.cold()

    def _cold_start(self) -> None:
        # osqp keeps its adapted step size ρ between solves; restore the initial one as well so a
        # cold start does not depend on the frames solved before.
        self._solver.update_settings(rho=RHO0)
        self._solver.warm_start(x=np.zeros(self.n + 3), y=np.zeros(self._rows))

    def set_objective_scale(self, scale: float) -> None:
        """Change :attr:`RMROptions.objective_scale` in place (1.0: reference accuracy, slower)."""
        if not scale > 0:
            raise ValueError(f"objective scale must be positive, got {scale}")
        self._solver.update(Px=scale * self._p_diag)

    def _bounds(self, dt_s: float | None) -> tuple[Array, Array]:
        """Activation bounds (lo, hi) of the next frame as new arrays (:meth:`_bounds_into`)."""
        lo, hi = np.empty(self.n), np.empty(self.n)
        self._bounds_into(dt_s, lo, hi)
        return lo, hi

    def solve(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
              wrench_brace: ArrayLike | None = None, dt_s: float | None = None) -> RMRResult:
        """Muscle activations and forces for one frame (see the module docstring)."""
        if self._dense is None:
            geo, tau, f0, gain, fp, lo, hi, clamped = self._load(q, qd, qdd, wrench_brace, dt_s)
            if not self._exact:  # the circular cone is solved from the loaded frame, not by osqp
                self._solver.update(Ax=self._data, l=self._l, u=self._u)
            return self._solve_loaded(geo, tau, f0, gain, fp, lo, hi, clamped, dt_s)
        return self._solve_dense(q, qd, qdd, wrench_brace, dt_s)

    def _solve_dense(self, q: ArrayLike, qd: ArrayLike | None, qdd: ArrayLike | None,
                     wrench_brace: ArrayLike | None, dt_s: float | None) -> RMRResult:
        """The real-time path: the inputs of :meth:`_load`, each computed once with as few numpy
        calls as possible (at n = 22 every call costs about as much as the arithmetic it does)."""
        dense = self._dense
        assert dense is not None
        qc, clamped = self.geometry.clamp_fast(q)
        rows = self.geometry.packed(qc)
        loads = self.arm.loads(qc, qd, qdd, wrench_brace)  # [τ (3), F_0 (3)] as floats
        z = np.array([0.0, *loads])  # (0, τ, F_0): see DenseRMRQP.load
        gain, fp = self._forces(rows[:, 0])
        if not self.options.passive:
            fp = self._no_passive
        lo, hi = dense.bounds
        self._bounds_into(dt_s, lo, hi)
        dense.load(rows, gain, fp, z)
        x, status, iterations = dense.solve()
        if x is None and self.options.retry_cold and status != STATUS[-7]:  # a late frame stays late
            dense.cold()
            x, status, more = dense.solve()
            iterations += more
        return self._finish(None if x is None else x[: self.n], status, iterations, rows, gain, fp, loads[:3],
                            loads[3:], lo, hi, clamped, dt_s)

    def _bounds_into(self, dt_s: float | None, lo: Array, hi: Array) -> None:
        """:meth:`_bounds` written into ``lo``/``hi`` in place."""
        o = self.options
        if dt_s is None:
            lo[:], hi[:] = o.min_activation, 1.0
            return
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s must be positive seconds or None, got {dt_s}")
        span = dt_s + self._since_ok_s
        if span != self._span:  # the exponentials only change with the time step
            self._span, self._decay = span, (1.0 - math.exp(-span / o.tau_act_s), math.exp(-span / o.tau_deact_s))
        rise, decay = self._decay
        a = self._a_prev
        np.multiply(a, 1.0 - rise, out=hi)
        hi += rise  # a + (1 − a)·rise
        np.multiply(a, decay, out=lo)
        if o.min_activation > 0.0:
            np.maximum(lo, o.min_activation, out=lo)
        # No max(hi, lo) needed: a lies in [min_activation, 1] (clipped into the last bounds), so
        # lo ≤ a ≤ hi already.

    def _load(self, q: ArrayLike, qd: ArrayLike | None, qdd: ArrayLike | None, wrench_brace: ArrayLike | None,
              dt_s: float | None) -> tuple:
        """Write one frame's matrix data and bounds in place (no solve)."""
        n = self.n
        qc, clamped = self.geometry.clamp(q)
        geo = self.geometry.evaluate(qc)
        tau, f0 = self.arm.torques_and_reaction(qc, qd, qdd, wrench_brace)
        fmax, lts, lopt, pen = self._params
        gain = active_gain(geo.lengths_m, fmax, lts, lopt, pen, self.curves)
        fp = passive_force(geo.lengths_m, fmax, lts, lopt, pen, self.curves) if self.options.passive else np.zeros(n)
        lo, hi = self._bounds(dt_s)
        self._fill(geo.moment_arms_m, geo.directions, gain, fp, tau, f0, lo, hi)
        return geo, tau, f0, gain, fp, lo, hi, clamped

    def _fill(self, arms: Array, dirs: Array, gain: Array, fp: Array, tau: Array, f0: Array,
              lo: Array, hi: Array) -> None:
        n = self.n
        self._last = (arms, dirs, gain, fp, tau, f0, lo, hi)
        self._mus[:, :3] = arms * gain[:, None]
        self._l[:3] = self._u[:3] = tau - arms.T @ fp
        self._l[3:3 + n], self._u[3:3 + n] = lo, hi
        if self.m:
            self._frame = (dirs, gain, fp, f0)
            self._cone_rows()

    def _cone_rows(self) -> None:
        dirs, gain, fp, f0 = self._frame
        normals = self.cone.normals
        self._mus[:, 4:] = (dirs @ normals.T) * gain[:, None]
        self._l[6 + self.n:] = normals @ (f0 - dirs.T @ fp)

    def _attempt(self) -> tuple[Any, bool, int]:  # osqp ships no types: its result object
        """Solve the loaded problem (warm, then once cold if that fails): result, ok, iterations."""
        res = self._solver.solve(raise_error=False)
        ok = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
        iterations = int(res.info.iter)
        if not ok and self.options.retry_cold:
            self._cold_start()
            res = self._solver.solve(raise_error=False)
            ok = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
            iterations += int(res.info.iter)
            if not ok and res.info.status_val == osqp.SolverStatus.OSQP_MAX_ITER_REACHED:
                # Rare slow ADMM convergence (high elevation, saturated muscles): once more, 4× longer.
                self._cold_start()
                self._solver.update_settings(max_iter=4 * self.options.max_iter)
                res = self._solver.solve(raise_error=False)
                self._solver.update_settings(max_iter=self.options.max_iter)
                ok = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
                iterations += int(res.info.iter)
        return res, ok, iterations

    def _solve_exact(self) -> tuple[Array | None, str, int]:
        """The loaded frame with the circular cone (``RMROptions.circular_solver``): activations or
        None, status, iterations (QP solves of the cutting planes; 0 for Clarabel)."""
        arms, dirs, gain, fp, tau, f0, lo, hi = self._last
        args = (arms, dirs, gain, fp, tau, f0, lo, hi, self._w, self.options.reserve_weight,
                self.cone.axis, self.cone.half_angle_rad)
        if self.options.circular_solver == "cuts":
            return solve_circular_cuts(*args)
        return (*solve_circular(*args), 0)

    def _solve_raw(self) -> Array | None:
        """Activations of the loaded problem, or None if it was not solved."""
        if self._exact:
            return self._solve_exact()[0]
        res, ok, _ = self._attempt()
        return res.x[: self.n] if ok else None

    def _solve_loaded(self, geo, tau, f0, gain, fp, lo, hi, clamped, dt_s) -> RMRResult:
        if self._exact:
            x, status, iterations = self._solve_exact()
        else:
            res, ok, iterations = self._attempt()
            x, status = (res.x[: self.n] if ok else None), str(res.info.status)
        rows = np.hstack([geo.lengths_m[:, None], geo.moment_arms_m, geo.directions])
        return self._finish(x, status, iterations, rows, gain, fp, tau.tolist(), f0.tolist(), lo, hi, clamped, dt_s)

    def _finish(self, x: Array | None, status: str, iterations: int, rows: Array, gain: Array, fp: Array,
                tau: list[float], f0: list[float], lo: Array, hi: Array, clamped: bool,
                dt_s: float | None) -> RMRResult:
        """The frame's result from the solver's activations ``x`` (None: not solved); ``rows`` (n, 7)
        as :meth:`MuscleGeometry.packed` (length, moment arms, pull directions); τ [N·m] and F_0 [N]
        as plain floats (the 3-vector arithmetic below costs less on floats than in numpy calls)."""
        n = self.n
        if x is None:
            self._since_ok_s += dt_s or 0.0
            nan_n, nan3 = np.full(n, np.nan), np.full(3, np.nan)
            return RMRResult(nan_n, nan_n.copy(), nan3, nan3.copy(), float("nan"), status, False, np.array(tau),
                             clamped, iterations, nan_n.copy())
        a = np.minimum(np.maximum(x, lo), hi)
        active = gain * a
        forces = active + fp
        _, m0, m1, m2, d0, d1, d2 = (forces @ rows).tolist()  # (Σ l·F (unused), Σ R·F, Σ d·F)
        fx, fy, fz = d0 - f0[0], d1 - f0[1], d2 - f0[2]
        # The reserves close the torque balance exactly: they absorb the solver's primal residual
        # (within its tolerance) on top of the reserve torque it chose, so Σ R·F + r = τ holds to rounding.
        reserves = np.array([tau[0] - m0, tau[1] - m1, tau[2] - m2])
        self._a_prev, self._since_ok_s = a, 0.0
        return RMRResult(a, forces, reserves, np.array([fx, fy, fz]), self.cone.margin_of(fx, fy, fz), status,
                         True, np.array(tau), clamped, iterations, active)


# static_forces lives in its own module (one concept per file); re-exported here as the contract names it.
from cuffguard.muscles.static import static_forces  # noqa: E402

__all__ = ["RMROptions", "RMRResult", "RMRSolver", "static_forces"]
