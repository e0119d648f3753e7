"""Thesis balancer (Eq. 2–3) on hand-computed grids, and its edge cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.control.balancer import BalancerConfig, needed_fatigue, normalise, thesis_balance

NO_REGION = BalancerConfig(threshold=0.1, largest_region=False)


def _grid(values: list[list[float]]) -> np.ndarray:
    return np.array(values, dtype=float)[None]  # one layer


def test_needed_fatigue_is_target_minus_current() -> None:
    assert needed_fatigue({"i": 0.1, "s": 0.3}, {"i": 0.2, "s": 0.45}) == pytest.approx({"i": 0.1, "s": 0.15})


def test_thesis_example_ratio_and_mask() -> None:
    # Thesis §II-B3 example: y_i = 0.1 → x_i = 0.2 (z_i = 0.1), z_s = 0.15, so n = s, r = 1.5.
    g_i = _grid([[1.0, 1.0, 1.0, 2.0]])
    g_s = _grid([[1.5, 1.58, 1.7, 3.0]])
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    valid = np.ones(g_i.shape, dtype=bool)
    # rate scale = median positive G_n = median(1.5, 1.58, 1.7, 3.0) = 1.64, thr = 0.1·1.64 = 0.164
    out = thesis_balance(rates, {"infraspinatus": 0.1, "supraspinatus": 0.3},
                         {"infraspinatus": 0.2, "supraspinatus": 0.45}, valid, NO_REGION)
    assert out.needs == "supraspinatus" and out.ratio == pytest.approx(1.5)
    assert out.threshold == pytest.approx(0.164)
    # |G_s − 1.5·G_i| = 0, 0.08, 0.2, 0 → allowed, allowed, not, allowed
    assert out.allowed[0, 0].tolist() == [True, True, False, True]
    # diff = G_n − G_m = 0.5, 0.58, -, 1.0 → intensity (diff − 0.5)/0.5
    assert out.intensity[0, 0] == pytest.approx([0.0, 0.16, 0.0, 1.0])
    assert out.mode == "ratio" and out.widened == 0 and not out.game_over


def test_band_edges_are_inclusive_and_m_is_the_group_needing_less() -> None:
    g_i = _grid([[2.0, 2.25, 1.75, 2.0, 2.5]])
    g_s = _grid([[1.0, 1.0, 1.0, 1.0, 1.0]])
    valid = np.ones(g_i.shape, dtype=bool)
    cfg = BalancerConfig(threshold=0.125, largest_region=False)  # scale = median G_n = 2 → thr = 0.25
    out = thesis_balance({"infraspinatus": g_i, "supraspinatus": g_s}, {"infraspinatus": 0.0, "supraspinatus": 0.0},
                         {"infraspinatus": 0.4, "supraspinatus": 0.2}, valid, cfg)
    assert out.needs == "infraspinatus" and out.ratio == pytest.approx(2.0)
    assert out.allowed[0, 0].tolist() == [True, True, True, True, False]


def test_invalid_poses_are_never_allowed() -> None:
    g = _grid([[1.0, 1.0]])
    valid = np.array([[[True, False]]])
    out = thesis_balance({"infraspinatus": g, "supraspinatus": g}, {"infraspinatus": 0.0, "supraspinatus": 0.0},
                         {"infraspinatus": 0.2, "supraspinatus": 0.2}, valid, NO_REGION)
    assert out.allowed[0, 0].tolist() == [True, False]


def test_one_group_at_target_steers_to_rest_for_it() -> None:
    g_i = _grid([[0.5, 0.5, 0.5]])
    g_s = _grid([[-0.001, 0.2, 0.005]])   # supraspinatus rests, loads, barely moves
    valid = np.ones(g_i.shape, dtype=bool)
    cfg = BalancerConfig(rest_tolerance=0.02, largest_region=False)  # 0.02·0.5 = 0.01
    out = thesis_balance({"infraspinatus": g_i, "supraspinatus": g_s}, {"infraspinatus": 0.1, "supraspinatus": 0.21},
                         {"infraspinatus": 0.2, "supraspinatus": 0.2}, valid, cfg)
    assert out.mode == "rest_other" and out.needs == "infraspinatus" and out.ratio == np.inf
    assert out.allowed[0, 0].tolist() == [True, False, True]


def test_no_pose_within_threshold_widens_and_reports() -> None:
    g_i = _grid([[1.0, 1.0]])
    g_s = _grid([[1.3, 1.6]])             # r = 1 → residuals 0.3, 0.6; scale = median(1.0,1.0) = 1
    valid = np.ones(g_i.shape, dtype=bool)
    cfg = BalancerConfig(threshold=0.1, widen_factor=2.0, max_widen=5, largest_region=False)
    out = thesis_balance({"infraspinatus": g_i, "supraspinatus": g_s}, {"infraspinatus": 0.0, "supraspinatus": 0.0},
                         {"infraspinatus": 0.2, "supraspinatus": 0.2}, valid, cfg)
    # n = infraspinatus (tie → first), thr 0.1 → 0.2 → 0.4: the first pose fits after two widenings
    assert out.widened == 2 and out.threshold == pytest.approx(0.4)
    assert out.allowed[0, 0].tolist() == [True, False]


def test_widening_exhausted_falls_back_to_best_poses() -> None:
    g_i = _grid([[1.0, 1.0, 1.0]])
    g_s = _grid([[9.0, 5.0, 7.0]])
    valid = np.ones(g_i.shape, dtype=bool)
    cfg = BalancerConfig(threshold=0.01, widen_factor=1.1, max_widen=2, largest_region=False)
    out = thesis_balance({"infraspinatus": g_i, "supraspinatus": g_s}, {"infraspinatus": 0.0, "supraspinatus": 0.0},
                         {"infraspinatus": 0.2, "supraspinatus": 0.2}, valid, cfg)
    assert out.mode == "ratio_fallback" and out.widened == 2
    assert out.allowed[0, 0].tolist() == [False, True, False]


def test_both_at_target_is_game_over() -> None:
    g = _grid([[1.0]])
    out = thesis_balance({"infraspinatus": g, "supraspinatus": g}, {"infraspinatus": 0.2, "supraspinatus": 0.3},
                         {"infraspinatus": 0.2, "supraspinatus": 0.2}, np.ones(g.shape, dtype=bool))
    assert out.game_over and out.mode == "over" and not out.allowed.any()


def test_largest_region_applies_per_layer() -> None:
    g_i = np.ones((1, 1, 5))
    g_s = np.array([[[1.0, 1.0, 9.0, 1.0, 9.0]]])
    out = thesis_balance({"infraspinatus": g_i, "supraspinatus": g_s}, {"infraspinatus": 0.0, "supraspinatus": 0.0},
                         {"infraspinatus": 0.2, "supraspinatus": 0.2}, np.ones(g_i.shape, dtype=bool),
                         BalancerConfig(threshold=0.01))
    assert out.allowed[0, 0].tolist() == [True, True, False, False, False]


def test_bad_config_and_targets_raise() -> None:
    with pytest.raises(ValueError):
        BalancerConfig(threshold=0.0)
    with pytest.raises(ValueError, match="targets"):
        needed_fatigue({"i": 0.1}, {"s": 0.2})


def test_scaled_force_grid_is_the_thesis_literal_grid() -> None:
    # Thesis II-A: the grid is the force scaled by the capacity only, independent of current fatigue.
    from cuffguard.control.balancer import ThesisBalancer, scaled_force_grids
    from cuffguard.control.fatigue_grid import GridAxes, build_static_grid
    from cuffguard.fatigue.peternel import PeternelParams

    def forces(poses: np.ndarray) -> np.ndarray:
        pe, se, ar = poses.T
        return np.stack([200 + 300 * se + 10 * pe, 50 + 100 * ar + 40 * se, 30 + 200 * se - 20 * pe], axis=1)

    axes = GridAxes(np.linspace(-1, 1, 5), np.linspace(0, 2, 4), np.linspace(-1, 1.5, 3))
    groups = {"infraspinatus": ("I1", "I2"), "supraspinatus": ("S1",)}
    grid = build_static_grid(axes, forces, ("I1", "I2", "S1"), groups)
    params = PeternelParams.from_max_force([1000.0, 900.0, 550.0])
    g = scaled_force_grids(grid, params)
    for group, idx in grid.members.items():
        cap = np.asarray(params.capacity_ns, dtype=float)[idx]
        want = (params.slowdown * grid.bundle_major[idx] / cap[:, None, None, None]).max(axis=0)
        np.testing.assert_allclose(g[group], want)
    targets = dict.fromkeys(grid.group_names, 0.3)
    b = ThesisBalancer(grid, params, targets, BalancerConfig(grid="scaled_forces"))
    fresh, tired = b.update(np.zeros(len(grid.names))), b.update(np.full(len(grid.names), 0.1))
    assert np.array_equal(fresh.allowed, tired.allowed)  # same need ratio, same board: no fatigue rescaling
    with pytest.raises(ValueError):
        BalancerConfig(grid="forces")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([-np.inf, np.inf, np.nan, -3.0, 0.0, 0.5, 2.0, 7.0]), min_size=1, max_size=12),
       st.integers(0, 2**12 - 1))
def test_intensity_stays_in_unit_range_when_some_values_are_not_finite(values: list[float], keep: int) -> None:
    # A waypoint board offers safe cells outside the ratio band, whose value (from an infinite predicted
    # overshoot) is -inf; the intensity must stay a number there (it was NaN: the player model and the
    # browser read it).
    v = np.array(values)
    allowed = np.array([bool(keep >> i & 1) for i in range(len(v))])
    out = normalise(v, allowed)
    assert np.all(np.isfinite(out)) and np.all((out >= 0) & (out <= 1)) and np.all(out[~allowed] == 0)
    finite = allowed & np.isfinite(v)
    if finite.sum() >= 2 and np.ptp(v[finite]) > 0:
        assert out[finite][np.argmax(v[finite])] == 1.0 and out[finite][np.argmin(v[finite])] == 0.0
    assert np.all(out[allowed & (v == np.inf)] == 1.0) and np.all(out[allowed & (v == -np.inf)] == 0.0)
