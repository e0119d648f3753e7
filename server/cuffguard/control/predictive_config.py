"""Settings of the predictive balancer (:mod:`cuffguard.control.predictive`, whose module docstring
numbers the rules these switch)."""

from __future__ import annotations

from dataclasses import dataclass

#: ``PredictiveConfig.finish_last`` value that lets the balancer choose the group (see there).
AUTO = "auto"


@dataclass(frozen=True)
class PredictiveConfig:
    """``tolerance`` relative ratio band, ``guard_s`` [s], ``margin`` tolerated overshoot [-],
    ``gain_smoothing`` weight of a new gain sample, ``gain_limits`` clip of the correction,
    ``robustness`` relative force error the guard and the rest test must survive (forces × (1 + it)),
    ``min_cells`` smallest region worth offering (else widen), ``exit_guard`` the ratio band's speed
    limit near the targets (item 1), ``ratio_min_cells`` the same for the ratio band (raising it to
    40 trades rare small ratio regions for fewer long trips; campaigns were mixed, so it stays equal),
    ``switch_hysteresis`` [-] and ``switch_hysteresis_rel`` [-] see
    :func:`cuffguard.control.predictive.predictive_balance`; ``nearest_region`` and ``safe_reach`` are
    item 5; ``priced_trips`` and ``waypoints`` item 6 (``trip_speed_rad_s`` in the board plane and
    ``trip_rotation_rad_s`` in axial rotation: how fast the player is assumed to travel, the laptop
    dot's limits; ``trip_path`` "line" or "worst", :class:`cuffguard.control.trips.TripModel`);
    ``finish_last`` item 7: None (off), a group name, or ``"auto"`` (the group that
    loads fastest where it loads), with ``finish_last_within`` [-] the need below which it applies;
    ``pre_position`` [-] (0: off) and ``pre_cells`` [grid steps] item 8: from which need on the group that
    needs less finishes next to where it will rest, and how near; ``finish_guard_s`` [s] item 9: within how
    long the last group may not gain more than its need + margin once the other is done (at least one
    fatigue sample); ``sequential`` item 10: with unequal targets the larger one is caught up first
    whatever the needs, and ``handover_cells`` [grid steps] (0: off) how near the next board its last
    approach stays once it is within ``pre_position`` of its target, when its target is at least
    ``handover_ratio`` times the other's; ``finish_in_place`` item 11: once one group is done, the
    player's own region stays when finishing there is predicted cheaper than the trip the finish guard
    would send them on; ``price_finish_trip`` item 12: once one group is done, the other's trip gain is
    priced against its need + margin as well; ``price_catch_up_rest`` item 13: on a catch-up board by need
    (equal targets), the resting group's trip gain is priced against the rest margin, not its need + margin;
    ``switch_cost_s`` [s] item 14 (0: off): a region the previous board did not overlap also costs each group
    its pessimistic rate at the player's pose over this long, the simulated player's reaction and decision
    time (:class:`cuffguard.game.players.PlayerConfig`)."""

    tolerance: float = 0.15
    guard_s: float = 3.0
    margin: float = 0.002
    widen_factor: float = 1.5
    max_widen: int = 10
    gain_smoothing: float = 0.2
    gain_limits: tuple[float, float] = (0.5, 2.0)
    robustness: float = 0.25
    min_cells: int = 12
    ratio_min_cells: int = 12
    switch_hysteresis: float = 0.02
    switch_hysteresis_rel: float = 0.5
    correct_rates: bool = False
    largest_region: bool = True
    exit_guard: bool = True
    nearest_region: bool = True
    safe_reach: bool = True
    priced_trips: bool = True
    waypoints: bool = True
    finish_last: str | None = AUTO
    finish_last_within: float = 0.02
    trip_speed_rad_s: float = 0.6
    trip_rotation_rad_s: float = 0.8
    trip_path: str = "worst"
    pre_position: float = 0.04
    pre_cells: int = 3
    finish_guard_s: float = 1.0
    sequential: bool = True
    handover_cells: int = 3
    handover_ratio: float = 3.0
    finish_in_place: bool = True
    price_finish_trip: bool = True
    price_catch_up_rest: bool = True
    switch_cost_s: float = 0.6

    def __post_init__(self) -> None:
        if not (self.tolerance > 0 and self.guard_s >= 0 and self.margin > 0 and self.widen_factor > 1
                and 0 < self.gain_smoothing <= 1 and self.robustness >= 0 and self.min_cells >= 1
                and 0 < self.gain_limits[0] <= 1 <= self.gain_limits[1] and self.finish_last_within >= 0
                and self.trip_speed_rad_s > 0 and self.trip_rotation_rad_s > 0
                and self.trip_path in ("line", "worst")
                and self.pre_position >= 0 and self.pre_cells >= 1 and self.finish_guard_s >= 0
                and self.handover_cells >= 0 and self.handover_ratio >= 1 and self.switch_cost_s >= 0):
            raise ValueError(f"invalid PredictiveConfig {self}")

    def by_target(self, target_a: float, target_b: float) -> bool:
        """Whether two groups with these targets [-] are caught up in rule 10's sequential order (the larger
        target first: ``sequential`` on and the targets unequal) rather than by need."""
        return self.sequential and target_a != target_b


__all__ = ["AUTO", "PredictiveConfig"]
