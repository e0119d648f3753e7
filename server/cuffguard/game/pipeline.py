"""The session pipeline step, shared by live sessions and simulated campaigns (pure: no I/O, threads, clocks).

One session = one :class:`Pipeline`. Its three stages run at their own rates, driven by the caller:

1. :meth:`Pipeline.observe` — one device sample: shoulder angles q [rad], velocities qd [rad/s] and
   the external wrench on the arm → muscle forces (the :data:`MuscleModel`, e.g. the RMR solver) →
   Peternel's Eq. 1 per bundle over the sample interval (exact for a force held over it, see
   :func:`cuffguard.fatigue.peternel.step`). Live: at the device's rate; a campaign: every fatigue
   sample time (thesis Table II: 1/3 s). A failed solver frame is counted (``solver_failures``) and
   integrates nothing: it is never turned into numbers.
2. :meth:`Pipeline.balance` — the balancer (thesis Eq. 2–3 or the predictive one) on the current
   fatigue, when the fatigue changed and ``balancer_period_s`` has passed (default 0.1 s: ≥ 10 Hz);
   the baseline version gets its difference background instead. Each update bumps ``board_seq``.
3. :meth:`Pipeline.tick` — one game frame of ``dt_s`` (≥ 30 Hz live) with the player at pose q:
   score, enemy, bonus, end of game (:mod:`cuffguard.game.rules`); returns the frame's game events.

Where q comes from is the caller's business: a robot's or camera's angles, or in laptop mode the
player's dot (:func:`cuffguard.game.laptop.step_dot`), whose pose then drives the muscle model as in
the thesis's laptop version (Engbers 2025, App. G).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuffguard.control.balancer import BalancerConfig, BalancerOutput, ThesisBalancer
from cuffguard.control.fatigue_grid import StaticForceGrid, group_levels, rate_grids
from cuffguard.control.predictive_balancer import PredictiveBalancer
from cuffguard.control.predictive_config import PredictiveConfig
from cuffguard.fatigue.peternel import PeternelParams, step
from cuffguard.game.baseline import baseline_background
from cuffguard.game.board import Board
from cuffguard.game.overshoot import group_overshoots, signed_overshoot
from cuffguard.game.rules import GameConfig, GameState, new_game, step_game

BALANCERS = ("thesis", "predictive")
Array = NDArray[np.float64]


@dataclass(frozen=True)
class MuscleSample:
    """Forces [N] (and activations [-], if the model has them) of the grid's bundles, in its order."""

    forces_n: Array
    activations: Array | None = None
    ok: bool = True


#: (q [rad], qd [rad/s], wrench on the arm (force N, torque N·m) or None, dt [s]) → bundle forces.
MuscleModel = Callable[[Array, Array, "Array | None", float], MuscleSample]


def forces_only(true_forces: Callable[[Array, Array], ArrayLike]) -> MuscleModel:
    """Wrap a ``(q, qd) → forces`` function (a campaign's truth) as a :data:`MuscleModel`."""
    def model(q: Array, qd: Array, wrench: Array | None, dt_s: float) -> MuscleSample:
        return MuscleSample(np.asarray(true_forces(q, qd), dtype=float))
    return model


@dataclass(frozen=True)
class PipelineConfig:
    """``game`` carries version, safety margin and time limit; ``balancer_period_s`` the balancer's
    minimum period [s] (it also waits for new fatigue)."""

    balancer: str = "predictive"
    game: GameConfig = field(default_factory=GameConfig)
    balancer_period_s: float = 0.1
    thesis_config: BalancerConfig = field(default_factory=BalancerConfig)
    predictive_config: PredictiveConfig = field(default_factory=PredictiveConfig)

    def __post_init__(self) -> None:
        if self.balancer not in BALANCERS:
            raise ValueError(f"balancer must be one of {BALANCERS}, got {self.balancer!r}")
        if not 0 < self.balancer_period_s <= 1.0:
            raise ValueError(f"balancer_period_s must lie in (0, 1] s, got {self.balancer_period_s}")

    @property
    def version(self) -> str:
        return self.game.version


@dataclass(frozen=True)
class Tick:
    """What one game frame did: ``events`` are (kind, detail) pairs, e.g. ("bonus", {"score": …})."""

    events: tuple[tuple[str, dict], ...]
    ended: bool
    reason: str | None


class Pipeline:
    """Fatigue state, balancer and game of one session."""

    def __init__(self, grid: StaticForceGrid, params: PeternelParams, targets: Mapping[str, float],
                 muscles: MuscleModel, config: PipelineConfig, rng: np.random.Generator,
                 start_pose_rad: ArrayLike = (0.0, 0.35, 0.0)) -> None:
        self.grid, self.params, self.config, self.muscles, self.rng = grid, params, config, muscles, rng
        self.board = Board(grid.axes)
        self.groups = grid.group_names
        self.targets = {g: float(targets[g]) for g in self.groups}
        if config.version == "controller":
            self.balancer: ThesisBalancer | PredictiveBalancer | None = (
                PredictiveBalancer(grid, params, self.targets, config.predictive_config)
                if config.balancer == "predictive"
                else ThesisBalancer(grid, params, self.targets, config.thesis_config))
        else:
            self.balancer = None
        self.v = np.zeros(len(grid.names))
        self.activations: Array | None = None
        self.q = grid.axes.clip(np.asarray(start_pose_rad, dtype=float))
        self.levels = group_levels(grid, self.v)
        self.solver_failures = 0
        self.samples = 0
        self.held_samples = 0
        self._forces: Array | None = None  # the last good muscle forces [N], held by :meth:`hold`
        self.out = self._background(self.q, 0.0)
        self.board_seq = 0
        self._fresh = False
        self._last_balance_t = 0.0
        self.state: GameState = new_game(self.board, self.targets, self.levels)

    # -- stage 1: muscles + fatigue --------------------------------------------------------------
    def observe(self, q: ArrayLike, qd: ArrayLike, dt_s: float, wrench: ArrayLike | None = None) -> bool:
        """One device sample held over ``dt_s`` [s]; False (and counted) when the muscle model failed."""
        if not dt_s >= 0:
            raise ValueError(f"dt_s must be non-negative, got {dt_s}")
        q = np.asarray(q, dtype=float)
        w = None if wrench is None else np.asarray(wrench, dtype=float)
        sample = self.muscles(q, np.asarray(qd, dtype=float), w, dt_s)
        self.samples += 1
        forces = np.asarray(sample.forces_n, dtype=float)
        if not sample.ok or forces.shape != self.v.shape or not np.all(np.isfinite(forces)):
            self.solver_failures += 1
            return False
        self.v = step(self.v, forces, dt_s, self.params)
        self._forces = forces
        self.activations = None if sample.activations is None else np.asarray(sample.activations, dtype=float)
        self.levels = group_levels(self.grid, self.v)
        self._fresh = True
        return True

    def hold(self, dt_s: float) -> None:
        """One device sample that is not solved: the last good forces held over ``dt_s`` [s].

        A live runner that fell behind (a starved thread with a backlog of samples) solves only the
        newest samples and holds the forces over the older ones, so fatigue still integrates all of
        the session's time and the runner catches up; counted in ``held_samples``."""
        if not dt_s >= 0:
            raise ValueError(f"dt_s must be non-negative, got {dt_s}")
        self.held_samples += 1
        if self._forces is None:  # nothing solved yet: nothing to hold
            return
        self.v = step(self.v, self._forces, dt_s, self.params)
        self.levels = group_levels(self.grid, self.v)
        self._fresh = True

    # -- stage 2: balancer ---------------------------------------------------------------------------
    def restrict(self, allowed: NDArray[np.bool_]) -> None:
        """Offer only the grid poses where ``allowed`` (shape of the grid's axes) is True from the next
        :meth:`balance` on, which updates the board whatever its period (e.g. the poses the session's
        robot can hold the arm in; the forces stay as they are)."""
        self.grid = self.grid.restricted(allowed)
        if self.balancer is not None:
            self.balancer.grid = self.grid  # rate models depend on the forces only: they stay valid
        self._fresh, self._last_balance_t = True, -np.inf

    def _background(self, q: Array, t_s: float) -> BalancerOutput:
        if self.balancer is not None:
            return self.balancer.update(self.v, q, t_s)
        return baseline_background(rate_grids(self.grid, self.v, self.params), self.levels, self.targets,
                                   self.grid.valid)

    def balance(self, q: ArrayLike, t_s: float, force: bool = False) -> bool:
        """Update the board if new fatigue arrived and the period has passed (or ``force``); True if updated."""
        if not force and (not self._fresh or t_s - self._last_balance_t < self.config.balancer_period_s - 1e-9):
            return False
        self.out = self._background(np.asarray(q, dtype=float), t_s)
        self._last_balance_t, self._fresh = t_s, False
        self.board_seq += 1
        return True

    # -- stage 3: game ---------------------------------------------------------------------------
    def tick(self, q: ArrayLike, dt_s: float) -> Tick:
        """One game frame with the player at ``q`` [rad] for ``dt_s`` [s]."""
        before = self.state
        if before.ended:
            return Tick((), True, before.reason)
        self.q = self.grid.axes.clip(np.asarray(q, dtype=float))
        self.state = s = step_game(before, self.q, self.out, self.levels, self.targets, dt_s, self.board,
                                   self.config.game, self.rng)
        events: list[tuple[str, dict]] = []
        if s.hits > before.hits:
            events.append(("enemy_hit", {"score": round(s.score, 2)}))
        if s.bonuses > before.bonuses:
            events.append(("bonus", {"score": round(s.score, 2)}))
        return Tick(tuple(events), s.ended, s.reason)

    # -- views -----------------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self.state.t_s

    @property
    def ended(self) -> bool:
        return self.state.ended

    @property
    def layer(self) -> int:
        return self.board.layer_of(float(self.q[2]))

    def bonus_xy(self, layer: int | None = None) -> Array | None:
        """Board position of the active bonus, if any (only on ``layer`` when given: it is seen only there)."""
        b = self.state.bonus
        if not b.active or (layer is not None and b.layer != layer):
            return None
        return self.board.position_of_cell(b.row, b.col)

    def result(self, end_reason: str | None = None) -> dict:
        """Overshoot per group and the thesis's signed overshoot (Engbers 2025 §III-C), score, duration."""
        s = self.state
        overshoot = group_overshoots(s.max_levels, self.targets)
        try:
            thesis = signed_overshoot(s.max_levels, self.targets)
        except ValueError:  # not the thesis's two groups
            thesis = max(overshoot.values())
        return {"overshoot": overshoot, "thesis_overshoot": thesis, "final_fatigue": dict(self.levels),
                "max_fatigue": dict(s.max_levels), "duration_s": s.t_s, "score": s.score,
                "end_reason": end_reason or s.reason or "stopped", "hits": s.hits, "bonuses": s.bonuses,
                "bad_fraction": s.bad_s / max(s.t_s, 1e-9), "solver_failures": self.solver_failures,
                "held_samples": self.held_samples}
