"""Trip pricing: the fatigue a straight trip to a pose costs, affordable regions, safe waypoints."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.control.predictive_config import PredictiveConfig
from cuffguard.control.trips import TripModel, affordable, trip_gains, waypoints

STEP = np.radians(5.0)
MODEL = TripModel((STEP, STEP, STEP), speed_rad_s=0.6, rotation_rad_s=0.8, samples=12)


def test_durations_follow_the_slower_axis() -> None:
    # 12 columns in the plane at 0.6 rad/s, or 12 layers at 0.8 rad/s: the plane is slower.
    cells = np.array([[0, 0, 12], [12, 0, 0], [12, 0, 12]])
    d = MODEL.durations_s((0, 0, 0), cells)
    assert d == pytest.approx([12 * STEP / 0.6, 12 * STEP / 0.8, 12 * STEP / 0.6])


def test_trip_gain_is_rate_times_time_on_a_uniform_grid_and_counts_only_the_cells_crossed() -> None:
    rate = np.full((1, 1, 25), 0.01)
    far = np.array([[0, 0, 24]])
    assert trip_gains([rate], (0, 0, 0), far, MODEL)[0, 0] == pytest.approx(0.01 * 24 * STEP / 0.6)
    # A hot column half-way: a trip across it pays for it, a trip that stops short does not.
    hot = np.zeros((1, 1, 25))
    hot[0, 0, 12] = 1.0
    gains = trip_gains([hot], (0, 0, 0), np.array([[0, 0, 24], [0, 0, 6]]), MODEL)[0]
    assert gains[0] > 0 and gains[1] == 0.0
    assert trip_gains([hot], (0, 0, 3), np.array([[0, 0, 3]]), MODEL)[0, 0] == 0.0  # staying costs nothing


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 9), st.integers(0, 9), st.integers(0, 9), st.floats(0.0, 0.05))
def test_trip_gain_never_exceeds_the_hottest_rate_times_the_duration(k: int, r: int, c: int, hot: float) -> None:
    rng = np.random.default_rng(k * 100 + r * 10 + c)
    rate = rng.uniform(0.0, hot, (10, 10, 10)) if hot > 0 else np.zeros((10, 10, 10))
    cells = np.argwhere(np.ones((10, 10, 10), dtype=bool))
    g = trip_gains([rate], (k, r, c), cells, MODEL)[0]
    assert np.all(g >= 0) and np.all(g <= rate.max() * MODEL.durations_s((k, r, c), cells) + 1e-15)


def _two_regions() -> tuple[np.ndarray, np.ndarray]:
    """One layer, 3 × 21: regions at columns 0–3 (behind a hot wall at 5–7) and 17–20 (clear way)."""
    mask = np.zeros((1, 3, 21), dtype=bool)
    mask[0, :, 0:4] = True
    mask[0, :, 17:21] = True
    rest = np.zeros(mask.shape)
    rest[0, :, 5:8] = 0.05  # what the resting group gains per second there
    return mask, rest


def test_affordable_keeps_the_region_behind_a_clear_way_even_when_it_is_farther() -> None:
    mask, rest = _two_regions()
    start = (0, 1, 9)  # 6 columns from the near region (across the wall), 8 from the far one
    kept, price = affordable(mask, [np.zeros(mask.shape), rest], [np.inf, 0.002], start, MODEL, 0.001, 12)
    assert kept[0, :, 17:21].all() and not kept[0, :, 0:4].any() and price == 0.0


def test_affordable_changes_nothing_when_no_trip_could_exceed_an_allowance() -> None:
    mask, rest = _two_regions()
    kept, price = affordable(mask, [np.zeros(mask.shape), rest], [np.inf, 1.0], (0, 1, 9), MODEL, 0.001, 12)
    assert kept is mask and price == 0.0


def test_affordable_keeps_the_cheapest_when_every_trip_is_dear_and_skips_small_regions() -> None:
    mask, rest = _two_regions()
    rest[0, :, 10:16] = 0.05  # now the way to the far region is hot too, and longer
    kept, price = affordable(mask, [np.zeros(mask.shape), rest], [np.inf, 0.0], (0, 1, 9), MODEL, 1e-6, 12)
    assert kept[0, :, 0:4].all() and not kept[0, :, 17:].any() and price > 0
    small = mask.copy()
    small[0, :, 0:4] = False
    small[0, 0, 0] = True  # a one-cell needle is not offered, however cheap
    kept, _ = affordable(small, [np.zeros(mask.shape), rest], [np.inf, 0.0], (0, 1, 9), MODEL, 1e-6, 12)
    assert not kept[0, 0, 0] and kept[0, :, 17:].all()


def test_waypoints_are_the_safe_cells_connected_to_the_target() -> None:
    target = np.zeros((2, 3, 10), dtype=bool)
    target[1, :, 8:] = True
    safe = np.zeros_like(target)
    safe[0, :, 0:3] = True  # an island that does not touch the target
    safe[1, :, 4:8] = True  # a corridor that does
    w = waypoints(target, safe)
    assert w[1, :, 4:8].all() and not w[0].any()


def test_for_axes_uses_the_grid_steps() -> None:
    axes = GridAxes.thesis(np.radians(5.0))
    m = TripModel.for_axes(axes, 0.6, 0.8)
    steps = [np.diff(a).mean() for a in (axes.axial_rot, axes.shoulder_elv, axes.plane_elv)]
    assert m.steps_rad == pytest.approx(steps)
    assert (m.speed_rad_s, m.rotation_rad_s) == (0.6, 0.8)
    with pytest.raises(ValueError):
        TripModel((STEP, STEP, 0.0))


def test_trips_are_priced_at_the_laptop_dots_speed_limits_by_default() -> None:
    # The config's trip speeds are copies of the game's dot limits (control must not import game).
    from cuffguard.game.laptop import LaptopConfig

    cfg, dot = PredictiveConfig(), LaptopConfig()
    assert (cfg.trip_speed_rad_s, cfg.trip_rotation_rad_s) == (dot.speed_rad_s, dot.rotation_rad_s)


def test_the_worst_path_prices_a_trip_dear_when_the_player_turns_first() -> None:
    # 4 layers and 20 columns: the layer change ends after 4·5°/0.8 s, the plane move after 20·5°/0.6 s.
    # Hot cells lie in the target layer near the start column: the straight line reaches that layer only
    # at the end, far from them; a player who turns first (each axis at its own pace) crosses them.
    worst = TripModel((STEP, STEP, STEP), speed_rad_s=0.6, rotation_rad_s=0.8, samples=12, path="worst")
    hot = np.zeros((5, 1, 21))
    hot[4, 0, 2:6] = 0.05
    target = np.array([[4, 0, 20]])
    line = trip_gains([hot], (0, 0, 0), target, MODEL)[0, 0]
    both = trip_gains([hot], (0, 0, 0), target, worst)[0, 0]
    assert line == 0.0 and both > 0.0
    # never cheaper than the straight line, and the same on a uniform grid
    rng = np.random.default_rng(3)
    rates = rng.random((5, 4, 21)) * 0.02
    cells = np.argwhere(np.ones((5, 4, 21), dtype=bool))
    start = (2, 1, 10)
    assert np.all(trip_gains([rates], start, cells, worst) >= trip_gains([rates], start, cells, MODEL) - 1e-15)
    flat = np.full((5, 4, 21), 0.01)
    np.testing.assert_allclose(trip_gains([flat], (0, 0, 0), cells, worst), trip_gains([flat], (0, 0, 0), cells, MODEL))
