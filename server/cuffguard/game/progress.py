"""Progress watch: tell the clinician when a session stops getting anywhere (pure).

No source equation: a product rule. A game ends when both protected groups reach their targets, and
the predictive balancer never offers poses where both rest (rule 1), so in a session that goes well
some group still below its target keeps gaining fatigue. When none has gained ``min_rise`` [-] within
``window_s`` of session time, something is wrong that the balancer cannot see: the patient stopped
playing, stays off the board, or cannot get to it (the simulated robot at the edge of its reach held
two sessions for 60 and 286 s with flat fatigue; docs/kuka-sim.md, "The board and the robot's reach").
A rise is measured from the lowest level since the last progress, so recovery (fatigue falling while
a group rests) does not hide the next gain. Session time only advances while the game runs, so a pause
neither raises nor clears the alert.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

#: A stalled session's event and the one that follows once a group gains again.
NO_PROGRESS, PROGRESS = "no_progress", "progress"


@dataclass(frozen=True)
class ProgressConfig:
    """``window_s`` [s] of session time without a gain of ``min_rise`` [-] (fatigue units) raises the alert."""

    window_s: float = 30.0
    min_rise: float = 0.005

    def __post_init__(self) -> None:
        if not (self.window_s > 0 and self.min_rise > 0):
            raise ValueError(f"window_s and min_rise must be positive, got {self}")


@dataclass
class ProgressWatch:
    """Feed it every game frame's levels; it answers with the events to record (see the module docstring)."""

    config: ProgressConfig = field(default_factory=ProgressConfig)
    stalled: bool = False
    _since_t: float | None = None
    _low: dict[str, float] = field(default_factory=dict)

    def update(self, t_s: float, levels: Mapping[str, float],
               targets: Mapping[str, float]) -> list[tuple[str, dict]]:
        """Events (kind, detail) at session time ``t_s`` [s] for the groups' ``levels`` and ``targets`` [-]."""
        needing = [g for g in targets if levels[g] < targets[g]]
        if self._since_t is None:
            self._mark(t_s, levels)
            return []
        for g in levels:
            self._low[g] = min(self._low.get(g, levels[g]), levels[g])
        gained = [g for g in needing if levels[g] - self._low[g] >= self.config.min_rise]
        if gained:
            out = [(PROGRESS, {"groups": gained, "stalled_s": round(t_s - self._since_t, 2)})] if self.stalled else []
            self.stalled = False
            self._mark(t_s, levels)
            return out
        if needing and not self.stalled and t_s - self._since_t >= self.config.window_s:
            self.stalled = True
            return [(NO_PROGRESS, {"since_t_s": round(self._since_t, 2), "window_s": self.config.window_s,
                                   "levels": {g: round(float(levels[g]), 4) for g in needing}})]
        return []

    def _mark(self, t_s: float, levels: Mapping[str, float]) -> None:
        self._since_t = t_s
        self._low = {g: float(v) for g, v in levels.items()}


__all__ = ["NO_PROGRESS", "PROGRESS", "ProgressConfig", "ProgressWatch"]
