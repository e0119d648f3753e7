"""Game rules of the fatigue-adaptive cat-and-mouse game (Engbers 2025 §II-C, §III-A, Fig. 5, Fig. 21).

Pure and deterministic given the caller's random generator: one :func:`step_game` per frame.

* Score rises at ``score_rate`` per second while the player's cell is allowed (purple) and falls at
  the same rate in bad (black) cells; an enemy hit costs ``enemy.penalty``; a bonus adds ``bonus.points``.
* The game ends (``"completed"``) when both groups have crossed their targets; a safety stop
  (``"safety_stop"``) ends it when a group passes its target by ``safety_margin``; ``"timeout"`` after
  ``max_duration_s``. In the baseline version every valid pose counts as allowed (no black areas).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from cuffguard.control.balancer import BalancerOutput
from cuffguard.game.board import Board
from cuffguard.game.bonus import Bonus, BonusConfig, step_bonus
from cuffguard.game.enemy import Enemy, EnemyConfig, step_enemy

VERSIONS = ("controller", "baseline")


@dataclass(frozen=True)
class GameConfig:
    version: str = "controller"
    score_rate: float = 10.0
    enemy: EnemyConfig = field(default_factory=EnemyConfig)
    bonus: BonusConfig = field(default_factory=BonusConfig)
    safety_margin: float = 0.05
    max_duration_s: float = 1800.0

    def __post_init__(self) -> None:
        if self.version not in VERSIONS:
            raise ValueError(f"version must be one of {VERSIONS}, got {self.version!r}")
        if not self.safety_margin > 0 or not self.max_duration_s > 0:
            raise ValueError("safety_margin and max_duration_s must be positive")


@dataclass(frozen=True)
class GameState:
    t_s: float
    score: float
    enemy: Enemy
    bonus: Bonus
    max_levels: dict[str, float]
    hits: int = 0
    bonuses: int = 0
    bad_s: float = 0.0
    ended: bool = False
    reason: str | None = None


def new_game(board: Board, targets: Mapping[str, float], levels: Mapping[str, float]) -> GameState:
    """Start state: enemy in the top-right corner of the board, no bonus yet (one spawns on frame 1)."""
    corner = np.array([board.axes.plane_elv[-1], board.axes.shoulder_elv[-1]])
    if set(targets) != set(levels):
        raise ValueError("targets and levels must name the same groups")
    return GameState(t_s=0.0, score=0.0, enemy=Enemy(xy=corner), bonus=Bonus(), max_levels=dict(levels))


def end_reason(levels: Mapping[str, float], targets: Mapping[str, float], t_s: float,
               config: GameConfig) -> str | None:
    """Why the game ends now, or None."""
    if any(levels[g] > targets[g] + config.safety_margin for g in targets):
        return "safety_stop"
    if all(levels[g] >= targets[g] for g in targets):
        return "completed"
    if t_s >= config.max_duration_s:
        return "timeout"
    return None


def step_game(state: GameState, q: ArrayLike, board_out: BalancerOutput, levels: Mapping[str, float],
              targets: Mapping[str, float], dt_s: float, board: Board, config: GameConfig,
              rng: np.random.Generator) -> GameState:
    """Advance one frame of ``dt_s`` with the player at pose ``q`` and the current background."""
    if state.ended:
        return state
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, got {dt_s}")
    q = np.asarray(q, dtype=float)
    layer, row, col = board.index_of(q)
    xy = q[:2]
    good = bool(board_out.allowed[layer, row, col])
    score = state.score + (config.score_rate if good else -config.score_rate) * dt_s
    # The enemy holds still while the player's layer offers only a small region (enemy.py's docstring).
    calm = int(np.count_nonzero(board_out.allowed[layer])) < config.enemy.calm_below_cells
    enemy, hit = step_enemy(state.enemy, xy, 0.0 if calm else dt_s, config.enemy)
    score -= config.enemy.penalty if hit else 0.0
    bonus, event = step_bonus(state.bonus, board_out.allowed, board, layer, xy, dt_s, config.bonus, rng)
    score += config.bonus.points if event == "collected" else 0.0
    max_levels = {g: max(state.max_levels[g], float(levels[g])) for g in state.max_levels}
    t = state.t_s + dt_s
    reason = end_reason(levels, targets, t, config)
    return replace(state, t_s=t, score=score, enemy=enemy, bonus=bonus, max_levels=max_levels,
                   hits=state.hits + int(hit), bonuses=state.bonuses + int(event == "collected"),
                   bad_s=state.bad_s + (0.0 if good else dt_s), ended=reason is not None, reason=reason)
