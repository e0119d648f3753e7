"""The RMR solver's settings and per-frame result (the public contract of :mod:`cuffguard.muscles.rmr`,
which re-exports both; the formulation and its sources are documented there)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RMROptions:
    """Solver settings (SI units). ``muscle_weights`` None means w_i = 1 for every muscle."""

    stability: bool = True
    #: Pyramid approximating the circular glenoid cone (the peer solver's c = (angle/max)² − 1 ≤ 0):
    #: "mid": vertices just outside and faces just inside the circle, by ±(1 − cos(π/f))/(1 + cos(π/f))
    #: in tan (12 faces: ±1.7 %, unbiased on average); "inscribed": all inside the circle
    #: (conservative, biased by up to 1 − cos(π/faces); the previous default, 8 faces); "circular":
    #: the exact circular cone (the peer-matching mode; ``cone_faces`` unused), solved as
    #: ``circular_solver`` says.
    cone: str = "mid"
    #: How ``cone="circular"`` is solved: "cuts" (default): tangent cutting planes on DAQP to 1e-7
    #: rad (:mod:`cuffguard.muscles.rmr_cuts`, ≈ 0.6 ms per static pose); "clarabel": as a
    #: second-order cone by Clarabel's interior point (:mod:`cuffguard.muscles.rmr_circular`,
    #: ≈ 3 ms; the reference the cuts are tested against).
    circular_solver: str = "cuts"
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
    #: Real-time cap on the QP's run time per attempt [s] (None: none); a frame that hits it is
    #: reported (status "run time limit reached"), not returned. osqp stops at it; the DAQP path
    #: finishes its (few-microsecond) solve and rejects it if it took longer.
    time_limit_s: float | None = None
    #: osqp's ADMM step-size adaptation every this many iterations (0: osqp's default, which adapts
    #: after a fraction of the setup *time*, so results and iteration counts depend on the machine's
    #: load). 50: reproducible, and what the default amounted to on this problem (docs/benchmarks.md).
    adaptive_rho_interval: int = 50

    def __post_init__(self) -> None:
        if self.cone not in ("mid", "inscribed", "circular"):
            raise ValueError(f"cone must be 'mid', 'inscribed' or 'circular', got {self.cone!r}")
        if self.circular_solver not in ("cuts", "clarabel"):
            raise ValueError(f"circular_solver must be 'cuts' or 'clarabel', got {self.circular_solver!r}")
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
