"""The enemy (Engbers 2025 §II-C): a red dot that chases the player on the board, always visible.

It moves straight at the player's board position at ``speed`` [rad/s]; a hit (distance ≤ ``radius``)
costs points and stuns it for ``cooldown_s`` so one contact counts once. It lives on the board plane
(every layer), so rotating the arm does not escape it, only moving does.

It holds still while the player's layer offers fewer than ``calm_below_cells`` allowed cells
(:func:`cuffguard.game.rules.step_game` decides; 0 is the thesis's enemy, which always chases). The
thesis's enemy "encourages the player to move their arm"; when the fatigue balancer has narrowed the
board to a small region near the end of a game, a chase drives the player out of it across poses
nobody checked. Simulated campaigns (issue 12, docs/validation.md): with a 40-cell threshold the RMS
overshoot over 640 games (16 seeds) fell from 0.0055 to 0.0050, most in 0.20:0.45 and 0.80:0.15.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class EnemyConfig:
    speed_rad_s: float = 0.20
    radius_rad: float = 0.08
    cooldown_s: float = 2.0
    penalty: float = 50.0
    calm_below_cells: int = 40

    def __post_init__(self) -> None:
        if self.calm_below_cells < 0:
            raise ValueError(f"EnemyConfig.calm_below_cells must be >= 0, got {self.calm_below_cells!r}")


@dataclass(frozen=True)
class Enemy:
    xy: NDArray[np.float64]
    stunned_s: float = 0.0


def step_enemy(enemy: Enemy, player_xy: NDArray[np.float64], dt_s: float, cfg: EnemyConfig) -> tuple[Enemy, bool]:
    """Advance the chase by ``dt_s``; returns the new enemy and whether it hit the player."""
    if dt_s < 0:
        raise ValueError(f"dt_s must be non-negative, got {dt_s}")
    if enemy.stunned_s > 0:
        return replace(enemy, stunned_s=max(0.0, enemy.stunned_s - dt_s)), False
    d = np.asarray(player_xy, dtype=float) - enemy.xy
    dist = float(np.hypot(*d))
    move = min(dist, cfg.speed_rad_s * dt_s)
    xy = enemy.xy + (d / dist * move if dist > 0 else 0.0)
    if dist - move <= cfg.radius_rad:
        return Enemy(xy=xy, stunned_s=cfg.cooldown_s), True
    return Enemy(xy=xy), False
