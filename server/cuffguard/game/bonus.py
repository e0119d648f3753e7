"""Bonus points (Engbers 2025 §II-C, Fig. 5, Fig. 21).

A green dot spawns on a random *allowed* cell, possibly in another layer (so it lures the player into
another axial rotation), is visible and collectable only from its layer, and vanishes as soon as the
cell under it turns bad ("ensuring that fatigue is being managed correctly"). After collection or
vanishing a new one spawns ``respawn_s`` later. Randomness comes from the caller's generator only.

Where it may spawn (``BonusConfig.spawn_within``): ``"anywhere"`` is the thesis's rule, any allowed
cell of any layer. The thesis names its cost: "occasionally, a bonus point is spawned in a risky area,
and some participants wanted to get the bonus point rather than minimize the overshoot" (§IV). The
default, ``"reachable"``, spawns only on allowed cells connected to the player's own cell through
allowed cells (26-connected: layer and plane change together, as the player's trips do), and waits
while the player is off the allowed area. Simulated campaigns (issue 12, docs/validation.md): in the
0.80:0.15 case, chasing a bonus across poses the board did not offer gave the supraspinatus up to
+0.02 of its overshoot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cuffguard.control.regions import reachable_from
from cuffguard.game.board import Board

#: Where a bonus may spawn (module docstring).
SPAWN_WITHIN = ("reachable", "anywhere")


@dataclass(frozen=True)
class BonusConfig:
    points: float = 100.0
    radius_rad: float = 0.10
    respawn_s: float = 3.0
    spawn_within: str = "reachable"

    def __post_init__(self) -> None:
        if self.spawn_within not in SPAWN_WITHIN:
            raise ValueError(f"BonusConfig.spawn_within must be one of {SPAWN_WITHIN}, got {self.spawn_within!r}")


@dataclass(frozen=True)
class Bonus:
    """``layer``/``row``/``col`` locate the active bonus; ``wait_s`` counts down to the next spawn."""

    active: bool = False
    layer: int = -1
    row: int = -1
    col: int = -1
    wait_s: float = 0.0


def spawn(allowed: NDArray[np.bool_], rng: np.random.Generator,
          start: tuple[int, int, int] | None = None) -> Bonus:
    """A bonus on a uniformly drawn allowed cell — with ``start`` (the player's cell) one connected to it
    through allowed cells (module docstring); inactive if there is none."""
    if start is not None:
        reach = reachable_from(allowed, start)
        if reach is None:  # the player stands in black: nothing is reachable over allowed cells
            return Bonus(active=False, wait_s=0.0)
        allowed = reach
    cells = np.flatnonzero(allowed)
    if cells.size == 0:
        return Bonus(active=False, wait_s=0.0)
    k, r, c = np.unravel_index(int(cells[rng.integers(cells.size)]), allowed.shape)
    return Bonus(active=True, layer=int(k), row=int(r), col=int(c))


def step_bonus(bonus: Bonus, allowed: NDArray[np.bool_], board: Board, player_layer: int,
               player_xy: NDArray[np.float64], dt_s: float, cfg: BonusConfig,
               rng: np.random.Generator) -> tuple[Bonus, str | None]:
    """Advance the bonus; the event is ``"collected"``, ``"vanished"``, ``"spawned"`` or None."""
    if not bonus.active:
        wait = bonus.wait_s - dt_s
        if wait > 0:
            return Bonus(active=False, wait_s=wait), None
        start = (player_layer, *board.cell_of(player_xy)) if cfg.spawn_within == "reachable" else None
        new = spawn(allowed, rng, start)
        return new, ("spawned" if new.active else None)
    if not allowed[bonus.layer, bonus.row, bonus.col]:
        return Bonus(active=False, wait_s=cfg.respawn_s), "vanished"
    if player_layer == bonus.layer:
        d = board.position_of_cell(bonus.row, bonus.col) - np.asarray(player_xy, dtype=float)
        if float(np.hypot(*d)) <= cfg.radius_rad:
            return Bonus(active=False, wait_s=cfg.respawn_s), "collected"
    return bonus, None
