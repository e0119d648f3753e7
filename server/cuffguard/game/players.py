"""Simulated players for campaigns (no source equation; a behavioural model, parameters stated here).

Both players act like a person with a mouse: they re-plan every ``decision_s``, see the board and the
fatigue plot as they were ``reaction_s`` ago (the campaign hands them the delayed view), aim with
Gaussian motor noise ``aim_noise_rad`` and drive the laptop dot, whose speed limit lives in
:mod:`cuffguard.game.laptop`. Layer keys are pressed at most every ``key_interval_s``.

* :class:`ControllerPlayer` (version zero, Fig. 21): stays in purple cells, prefers lighter ones, goes
  for bonus points, keeps away from the enemy, and heads for the nearest purple cell when it finds
  itself in black.
* :class:`BaselinePlayer` (version one): reads the fatigue plot (every ``plot_glance_s``, with reading
  noise), finds the lagging group (least progress toward its target) and moves to where it fatigues
  more: darker areas for the infraspinatus, lighter for the supraspinatus, as the participants were told.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cuffguard.control.balancer import BalancerOutput
from cuffguard.game.board import Board
from cuffguard.game.bonus import Bonus


@dataclass(frozen=True)
class PlayerConfig:
    reaction_s: float = 0.35
    decision_s: float = 0.25
    aim_noise_rad: float = 0.02
    key_interval_s: float = 0.1
    enemy_fear_rad: float = 0.35
    bonus_greed: float = 0.6
    plot_glance_s: float = 1.5
    plot_noise: float = 0.004
    shade_tolerance: float = 0.15

    def __post_init__(self) -> None:
        if min(self.reaction_s, self.aim_noise_rad) < 0 or not self.decision_s > 0:
            raise ValueError(f"invalid PlayerConfig {self}")


@dataclass
class Intent:
    """What the hand does until the next decision: mouse target (pe, se) [rad] and wanted layer."""

    mouse_xy: NDArray[np.float64]
    layer: int


class _Player:
    def __init__(self, board: Board, config: PlayerConfig, rng: np.random.Generator) -> None:
        self.board, self.cfg, self.rng = board, config, rng
        self.cells = board.cell_positions()
        self.goal: tuple[int, int, int] | None = None
        self.layer_goal: int | None = None
        self.last_key_t = -np.inf  # time of the last layer key press [s]
        self.next_decision_t = 0.0
        self.chasing_bonus: tuple[int, int, int] | None = None
        self.considered_bonus: tuple[int, int, int] | None = None
        self.intent: Intent | None = None

    def _wants(self, key: tuple[int, int, int], greed: float) -> bool:
        """Decide once per bonus whether to go for it (a person does not re-toss every glance)."""
        if key != self.considered_bonus:
            self.considered_bonus = key
            if self.rng.random() < greed:
                self.chasing_bonus = key
        return key == self.chasing_bonus

    def _enemy_term(self, enemy_xy: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.linalg.norm(self.cells - enemy_xy, axis=-1)
        return np.minimum(d, self.cfg.enemy_fear_rad) / self.cfg.enemy_fear_rad

    def _press(self, t: float, layer: int, want: int) -> int:
        """Hold the arrow key toward ``want``: one layer per ``key_interval_s`` (key repeat) this decision."""
        if want == layer:
            return layer
        presses = max(1, int(self.cfg.decision_s / self.cfg.key_interval_s))
        self.last_key_t = t
        return layer + int(np.clip(want - layer, -presses, presses))

    def _aim(self, row: int, col: int) -> NDArray[np.float64]:
        xy = self.board.position_of_cell(row, col)
        return self.board.clip_xy(xy + self.rng.normal(0.0, self.cfg.aim_noise_rad, 2))

    def _pick(self, score: NDArray[np.float64], ok: NDArray[np.bool_]) -> tuple[int, int] | None:
        """A cell among the best few by ``score`` (random among them, so the player keeps moving)."""
        flat = np.flatnonzero(ok)
        if flat.size == 0:
            return None
        vals = score.ravel()[flat]
        top = flat[np.argsort(vals)[-min(5, flat.size):]]
        r, c = np.unravel_index(int(top[self.rng.integers(top.size)]), ok.shape)
        return int(r), int(c)


class ControllerPlayer(_Player):
    """Plays the fatigue-adaptive version: purple cells, lighter preferred, bonus, enemy avoidance."""

    def act(self, t: float, q: NDArray[np.float64], seen: BalancerOutput, enemy_xy: NDArray[np.float64],
            bonus: Bonus) -> Intent:
        layer = self.intent.layer if self.intent is not None else self.board.index_of(q)[0]
        if self.intent is not None and t < self.next_decision_t:
            return self.intent
        self.next_decision_t = t + self.cfg.decision_s
        allowed = seen.allowed
        here_bad = not allowed[self.board.index_of(q)]
        target_layer = layer
        if bonus.active and allowed[bonus.layer, bonus.row, bonus.col] and not here_bad:
            key = (bonus.layer, bonus.row, bonus.col)
            if self._wants(key, self.cfg.bonus_greed):
                self.goal = key
        elif self.goal is not None and self.goal == self.chasing_bonus:
            self.goal = None
        if not allowed[layer].any():
            # Nothing purple here: rotate toward the nearest layer that has purple cells.
            have = np.flatnonzero(allowed.any(axis=(1, 2)))
            if have.size:
                target_layer = int(have[np.abs(have - layer).argmin()])
                self.goal = None
        goal = self.goal
        goal_ok = goal is not None and bool(allowed[goal])
        reached = goal is not None and goal_ok and np.hypot(*(self.board.position_of_cell(*goal[1:]) - q[:2])) < 0.05
        enemy_close = np.hypot(*(enemy_xy - q[:2])) < self.cfg.enemy_fear_rad
        keep_chasing = goal_ok and self.goal == self.chasing_bonus and not enemy_close
        if (not goal_ok or reached or here_bad or enemy_close) and not keep_chasing:
            k = target_layer
            if allowed[k].any():
                dist = np.linalg.norm(self.cells - q[:2], axis=-1)
                # In black: nearest purple first. Otherwise wander toward light cells away from the enemy.
                score = (-4.0 * dist if here_bad else 0.6 * seen.intensity[k] - 0.8 * dist
                         ) + 0.8 * self._enemy_term(enemy_xy)
                cell = self._pick(score, allowed[k])
                self.goal = None if cell is None else (k, *cell)
        if self.goal is not None:
            target_layer = self.goal[0]
            mouse = self._aim(self.goal[1], self.goal[2])
        else:
            mouse = q[:2].copy()
        self.intent = Intent(mouse, self._press(t, layer, target_layer))
        return self.intent


class BaselinePlayer(_Player):
    """Plays the baseline version from the (delayed, noisy) fatigue plot and the difference background."""

    def __init__(self, board: Board, config: PlayerConfig, rng: np.random.Generator) -> None:
        super().__init__(board, config, rng)
        self.next_glance_t = 0.0
        self.want_light: bool | None = None

    def _read_plot(self, levels: Mapping[str, float], targets: Mapping[str, float]) -> None:
        seen = {g: levels[g] + self.rng.normal(0.0, self.cfg.plot_noise) for g in levels}
        progress = {g: seen[g] / targets[g] for g in targets}
        lagging = min(progress, key=progress.get)  # type: ignore[arg-type]
        self.want_light = lagging == "supraspinatus"

    def act(self, t: float, q: NDArray[np.float64], seen: BalancerOutput, enemy_xy: NDArray[np.float64],
            bonus: Bonus, levels: Mapping[str, float], targets: Mapping[str, float]) -> Intent:
        layer = self.intent.layer if self.intent is not None else self.board.index_of(q)[0]
        if self.intent is not None and t < self.next_decision_t:
            return self.intent
        self.next_decision_t = t + self.cfg.decision_s
        if t >= self.next_glance_t or self.want_light is None:
            self._read_plot(levels, targets)
            self.next_glance_t = t + self.cfg.plot_glance_s
            self.goal = None
        pref = seen.intensity if self.want_light else 1.0 - seen.intensity
        if bonus.active and self._wants((bonus.layer, bonus.row, bonus.col), 0.5 * self.cfg.bonus_greed) \
                and self.goal != self.chasing_bonus:
            self.goal = self.chasing_bonus
        enemy_close = np.hypot(*(enemy_xy - q[:2])) < self.cfg.enemy_fear_rad
        reached = self.goal is not None and np.hypot(*(self.board.position_of_cell(*self.goal[1:]) - q[:2])) < 0.05
        if self.goal is None or reached or enemy_close:
            # Scroll to the layer with the strongest wanted shade, as the participants were told.
            best = np.where(seen.allowed, pref, -np.inf).max(axis=(1, 2))
            k = int(np.argmax(best - 0.01 * np.abs(np.arange(pref.shape[0]) - layer)))
            dist = np.linalg.norm(self.cells - q[:2], axis=-1)
            # Among the cells of about the wanted shade, the nearest ones away from the enemy.
            ok = seen.allowed[k] & (pref[k] >= best[k] - self.cfg.shade_tolerance)
            score = -dist + 0.5 * self._enemy_term(enemy_xy)
            cell = self._pick(score, ok)
            self.goal = None if cell is None else (k, *cell)
        target_layer = self.goal[0] if self.goal is not None else layer
        mouse = self._aim(self.goal[1], self.goal[2]) if self.goal is not None else q[:2].copy()
        self.intent = Intent(mouse, self._press(t, layer, target_layer))
        return self.intent
