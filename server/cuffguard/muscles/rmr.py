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
frame; the cone is a ``faces``-sided pyramid; force–velocity is neglected (f_V = 1 at the static
poses compared); reserves are unbounded with weight w_r (default 10 per (N·m)², as the peer);
the reported reserves are τ − Σ R·F, i.e. they also absorb osqp's primal residual, so the torque
balance holds exactly. ``objective_scale`` (default 0.03) trades a little optimality (worst grid
pose 1.4 % of F_max from the unscaled solution) for far fewer ADMM iterations near the cone's edge.

Implementation: one osqp problem set up once (with a representative frame, since osqp's Ruiz
scaling is fixed at setup); per frame only the constraint matrix's CSC data array (fixed dense
sparsity pattern) and the bounds are updated in place and the solve is warm-started from the
previous solution. Frames osqp does not solve are retried once cold, then reported with their
status and NaN results, never numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from cuffguard.biomech.shoulder_dynamics import ShoulderArm
from cuffguard.muscles.cone import stability_cone
from cuffguard.muscles.force_length import TabulatedCurves, active_gain, passive_force
from cuffguard.muscles.geometry import MuscleGeometry
from cuffguard.muscles.rmr_circular import solve_circular

Array = NDArray[np.float64]

#: osqp's initial ADMM step size (its default), restored on every cold start.
RHO0 = 0.1


@dataclass(frozen=True)
class RMROptions:
    """Solver settings (SI units). ``muscle_weights`` None means w_i = 1 for every muscle."""

    stability: bool = True
    #: Pyramid approximating the circular glenoid cone (the peer solver's c = (angle/max)² − 1 ≤ 0):
    #: "mid": vertices just outside and faces just inside the circle, by ±(1 − cos(π/f))/(1 + cos(π/f))
    #: in tan (12 faces: ±1.7 %, unbiased on average); "inscribed": all inside the circle
    #: (conservative, biased by up to 1 − cos(π/faces); the previous default, 8 faces); "circular":
    #: the exact circular cone as a second-order cone with Clarabel (:mod:`cuffguard.muscles.rmr_circular`;
    #: the peer-matching mode, ≈ 10× slower, no warm start; ``cone_faces`` unused).
    cone: str = "mid"
    cone_faces: int = 12
    cone_half_angle_rad: float | None = None  # None: from the Glenoid_Edge marker
    reserve_weight: float = 10.0  # per (N·m)², as the peer solver's reserve actuators (weight 10)
    tau_act_s: float = 0.010
    tau_deact_s: float = 0.040
    min_activation: float = 0.0
    passive: bool = True
    #: "model": the table's sampled force–length curves (Millard 2012 for the reference model),
    #: Thelen 2003 when the table has none; "thelen": always Thelen (see force_length).
    force_length: str = "model"
    muscle_weights: tuple[float, ...] | None = None
    # ADMM tolerances + polishing (polishing solves the active set's KKT system exactly); 1e-5
    # together with objective_scale keeps warm and cold solves within 2e-3·F_max of each other.
    eps_abs: float = 1e-5
    eps_rel: float = 1e-5
    max_iter: int = 10000
    polish: bool = True
    #: A frame osqp does not solve from the warm start is retried once from a cold start (the
    #: previous frame's duals can mislead ADMM after a wrapping seam or near saturation).
    retry_cold: bool = True
    #: The objective is handed to osqp multiplied by this factor (same minimiser). osqp's dual
    #: tolerance does not scale with it, so 0.03 stops ADMM earlier where the optimum is flat (near
    #: the cone's edge): with eps 1e-5, p99 iterations 1450 on the benchmark trajectory (objective
    #: unscaled, eps 1e-4: 3300); over the 5° grid forces stay within 1e-8·F_max of the unscaled
    #: solution at 99 % of poses (worst 1.4 %). 1.0: see ``static_forces(accurate=True)``.
    objective_scale: float = 0.03
    #: Real-time cap on osqp's run time per attempt [s] (None: only max_iter limits it); a frame
    #: that hits it is reported (status "run time limit reached"), not returned.
    time_limit_s: float | None = None
    #: osqp's ADMM step-size adaptation every this many iterations (0: osqp's default, which adapts
    #: after a fraction of the setup *time*, so results and iteration counts depend on the machine's
    #: load). 50: reproducible, and what the default amounted to on this problem (docs/benchmarks.md).
    adaptive_rho_interval: int = 50

    def __post_init__(self) -> None:
        if self.cone not in ("mid", "inscribed", "circular"):
            raise ValueError(f"cone must be 'mid', 'inscribed' or 'circular', got {self.cone!r}")
        if self.force_length not in ("model", "thelen"):
            raise ValueError(f"force_length must be 'model' or 'thelen', got {self.force_length!r}")
        if self.tau_act_s <= 0 or self.tau_deact_s <= 0:
            raise ValueError("activation time constants must be positive")
        if not 0.0 <= self.min_activation < 1.0:
            raise ValueError("min_activation must lie in [0, 1)")
        if self.reserve_weight <= 0:
            raise ValueError("reserve_weight must be positive")
        if not self.objective_scale > 0:
            raise ValueError("objective_scale must be positive")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise ValueError("time_limit_s must be positive seconds or None")


@dataclass(frozen=True)
class RMRResult:
    """One frame. ``cone_margin_rad`` > 0: F_GH inside the glenoid cone by that angle.

    ``forces_n`` is each muscle's total fibre force along its tendon (active g·a plus passive p [N]),
    the force the equilibrium and the joint reaction see; ``active_forces_n`` (g·a [N]) is the
    contractile part alone, the one that recruits motor units and so drives fatigue.
    """

    activations: Array
    forces_n: Array
    reserves_nm: Array
    reaction_force_n: Array
    cone_margin_rad: float
    status: str
    ok: bool
    torques_nm: Array
    clamped: bool
    iterations: int
    active_forces_n: Array


class RMRSolver:
    """Warm-started RMR QP for one geometry + arm; keeps the previous activations for the bounds."""

    def __init__(self, geometry: MuscleGeometry, arm: ShoulderArm, options: RMROptions = RMROptions()) -> None:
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
        lo_abs, o = self.options.min_activation, self.options
        if dt_s is None:
            return np.full(self.n, lo_abs), np.ones(self.n)
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s must be positive seconds or None, got {dt_s}")
        span = dt_s + self._since_ok_s
        a = self._a_prev
        hi = a + (1.0 - a) * (1.0 - math.exp(-span / o.tau_act_s))
        lo = np.maximum(a * math.exp(-span / o.tau_deact_s), lo_abs)
        return lo, np.maximum(hi, lo)

    def solve(self, q: ArrayLike, qd: ArrayLike | None = None, qdd: ArrayLike | None = None,
              wrench_brace: ArrayLike | None = None, dt_s: float | None = None) -> RMRResult:
        """Muscle activations and forces for one frame (see the module docstring)."""
        geo, tau, f0, gain, fp, lo, hi, clamped = self._load(q, qd, qdd, wrench_brace, dt_s)
        self._solver.update(Ax=self._data, l=self._l, u=self._u)
        return self._solve_loaded(geo, tau, f0, gain, fp, lo, hi, clamped, dt_s)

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

    def _solve_exact(self) -> tuple[Array | None, str]:
        """The loaded frame with the circular cone (Clarabel): activations or None, status."""
        arms, dirs, gain, fp, tau, f0, lo, hi = self._last
        return solve_circular(arms, dirs, gain, fp, tau, f0, lo, hi, self._w, self.options.reserve_weight,
                              self.cone.axis, self.cone.half_angle_rad)

    def _solve_raw(self) -> Array | None:
        """Activations of the loaded problem, or None if it was not solved."""
        if self._exact:
            return self._solve_exact()[0]
        res, ok, _ = self._attempt()
        return res.x[: self.n] if ok else None

    def _solve_loaded(self, geo, tau, f0, gain, fp, lo, hi, clamped, dt_s) -> RMRResult:
        n = self.n
        if self._exact:
            x, status = self._solve_exact()
            ok, iterations = x is not None, 0
        else:
            res, ok, iterations = self._attempt()
            x, status = res.x[:n], str(res.info.status)
        if not ok:
            self._since_ok_s += dt_s or 0.0
            nan_n, nan3 = np.full(n, np.nan), np.full(3, np.nan)
            return RMRResult(nan_n, nan_n.copy(), nan3, nan3.copy(), float("nan"), status, False, tau,
                             clamped, iterations, nan_n.copy())
        assert x is not None  # ok implies a solution
        a = np.minimum(np.maximum(x, lo), hi)
        active = gain * a
        forces = active + fp
        reaction = geo.directions.T @ forces - f0
        # The reserves close the torque balance exactly: they absorb osqp's primal residual (within
        # its tolerance) on top of the reserve torque it chose, so Σ R·F + r = τ holds to rounding.
        reserves = tau - geo.moment_arms_m.T @ forces
        self._a_prev, self._since_ok_s = a, 0.0
        return RMRResult(a, forces, reserves, reaction, self.cone.margin_rad(reaction), status, True,
                         tau, clamped, iterations, active)


# static_forces lives in its own module (one concept per file); re-exported here as the contract names it.
from cuffguard.muscles.static import static_forces  # noqa: E402

__all__ = ["RMROptions", "RMRResult", "RMRSolver", "static_forces"]
