"""Predictive balancer: predicted overshoot, guard, rest modes, rate correction."""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.control.predictive import PredictiveConfig, predicted_overshoot, predictive_balance

CFG = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1)
TARGETS = {"infraspinatus": 0.2, "supraspinatus": 0.2}


def _one_layer(*rows: list[float]) -> np.ndarray:
    return np.array(rows, dtype=float)[None]


def _each_loads_one(rate: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Two poses: pose 0 loads only the infraspinatus, pose 1 only the supraspinatus, at ``rate`` [1/s]."""
    rates = {"infraspinatus": _one_layer([rate, 0.0]), "supraspinatus": _one_layer([0.0, rate])}
    return rates, np.ones((1, 1, 2), dtype=bool)


def _end_game(g_i: np.ndarray, g_s: np.ndarray, supra_level: float, anchor: tuple[int, int, int], min_cells: int,
              **config: object):
    """One balance with the infraspinatus done (rates ``g_i``, ``g_s`` [1/s] on one layer), 5° trips from
    ``anchor``, no robustness, safe trips or waypoints (the end-game rule tests' set-up)."""
    return _priced(g_i, g_s, (0.2, supra_level), anchor, min_cells, **config)


def _priced(g_i: np.ndarray, g_s: np.ndarray, levels: tuple[float, float], anchor: tuple[int, int, int],
            min_cells: int = 12, targets: dict[str, float] = TARGETS, previous: np.ndarray | None = None,
            **config: object):
    """One balance at fatigue ``levels`` (infraspinatus, supraspinatus) on one layer of rates ``g_i``,
    ``g_s`` [1/s], with 5° trips from ``anchor``, no robustness, safe trips or waypoints."""
    from cuffguard.control.trips import TripModel

    step5 = np.radians(5.0)
    cfg = PredictiveConfig(min_cells=min_cells, ratio_min_cells=min_cells, robustness=0.0, safe_reach=False,
                           waypoints=False, **config)  # type: ignore[arg-type]
    return predictive_balance({"infraspinatus": g_i, "supraspinatus": g_s},
                              {"infraspinatus": levels[0], "supraspinatus": levels[1]}, targets,
                              np.ones(g_s.shape, dtype=bool), cfg, anchor=anchor,
                              trips=TripModel((step5, step5, step5)), sample_time_s=1 / 3, previous=previous)


def test_predicted_overshoot_by_hand() -> None:
    g_n = np.array([0.02, 0.01, 0.01, -0.001])
    g_m = np.array([0.01, 0.01, 0.004, 0.01])
    o = predicted_overshoot(g_n, g_m, z_n=0.1, z_m=0.05, sample_time_s=0.0)
    # pose 0: T_n = 5, T_m = 5 → 0. pose 1: T_n = 10, T_m = 5 → m overshoots 0.01·5 = 0.05.
    # pose 2: T_n = 10, T_m = 12.5 → n first, overshoots 0.01·2.5 = 0.025. pose 3: n never arrives.
    assert o == pytest.approx([0.0, 0.05, 0.025, np.inf])
    assert predicted_overshoot(g_n[:1], g_m[:1], 0.1, 0.05, 1.0)[0] == pytest.approx(0.02)


def test_ratio_mode_allows_only_poses_that_bring_both_in_together() -> None:
    g_i = _one_layer([0.010, 0.010, 0.010])
    g_s = _one_layer([0.010, 0.012, 0.020])
    valid = np.ones(g_i.shape, dtype=bool)
    out = predictive_balance({"infraspinatus": g_i, "supraspinatus": g_s},
                             {"infraspinatus": 0.1, "supraspinatus": 0.1}, TARGETS, valid, CFG, sample_time_s=0.0)
    # z = 0.1 each; bound = max(0.002, 0.15·0.1) = 0.015; overshoots 0, 0.0167, 0.05 → only the first.
    assert out.mode == "ratio" and out.allowed[0, 0].tolist() == [True, False, False]


def test_exit_guard_keeps_the_final_approach_off_hot_poses() -> None:
    # Both need 0.01 and both poses bring them in together, but at the second one the first group to
    # arrive would gain 0.03 while the player leaves (3 s guard): only the slow pose stays allowed.
    g = _one_layer([0.001, 0.01])
    levels = {"infraspinatus": 0.19, "supraspinatus": 0.19}
    valid = np.ones(g.shape, dtype=bool)
    out = predictive_balance({"infraspinatus": g, "supraspinatus": g}, levels, TARGETS, valid, CFG, sample_time_s=0.0)
    assert out.mode == "ratio" and out.allowed[0, 0].tolist() == [True, False]
    loose = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, exit_guard=False)
    out = predictive_balance({"infraspinatus": g, "supraspinatus": g}, levels, TARGETS, valid, loose, sample_time_s=0.0)
    assert out.allowed[0, 0].tolist() == [True, True]


def test_one_group_done_rests_it_robustly() -> None:
    g_i = _one_layer([0.01, 0.01, 0.01])
    g_s = _one_layer([-0.0001, 0.0001, 0.005])
    pess = {"infraspinatus": g_i, "supraspinatus": _one_layer([-0.0001, 0.004, 0.007])}
    out = predictive_balance({"infraspinatus": g_i, "supraspinatus": g_s},
                             {"infraspinatus": 0.1, "supraspinatus": 0.2}, TARGETS, np.ones(g_i.shape, dtype=bool),
                             CFG, guard_rates=pess)
    # Only the first pose still rests when forces are 25 % higher (pessimistic rates).
    assert out.mode == "rest_other" and out.allowed[0, 0].tolist() == [True, False, False]


def test_guard_slows_the_leader_near_target() -> None:
    # z_i = 0.005 left: a pose where the infraspinatus gains 0.01/s would overshoot in the 3 s guard.
    g_i = _one_layer([0.01, -0.0001, 0.0005])
    g_s = _one_layer([0.02, 0.02, 0.02])
    out = predictive_balance({"infraspinatus": g_i, "supraspinatus": g_s},
                             {"infraspinatus": 0.195, "supraspinatus": 0.05}, TARGETS,
                             np.ones(g_i.shape, dtype=bool), CFG)
    assert out.mode == "catch_up" and out.needs == "supraspinatus"
    assert out.allowed[0, 0].tolist() == [False, True, True]


def test_both_done_is_game_over_and_bad_config_raises() -> None:
    g = _one_layer([0.01])
    out = predictive_balance({"infraspinatus": g, "supraspinatus": g}, {"infraspinatus": 0.2, "supraspinatus": 0.25},
                             TARGETS, np.ones(g.shape, dtype=bool), CFG)
    assert out.game_over and not out.allowed.any()
    with pytest.raises(ValueError):
        PredictiveConfig(tolerance=0.0)
    with pytest.raises(ValueError, match="invalid PredictiveConfig"):
        PredictiveConfig(switch_cost_s=-0.1)  # a reaction time cannot be negative


def test_switch_hysteresis_shrinks_with_the_needs() -> None:
    # The infraspinatus was being caught up; now the supraspinatus needs 0.004 more. An absolute 0.02
    # hysteresis would keep loading the infraspinatus to its target with the other far behind.
    g = _one_layer([0.01, 0.002])
    levels = {"infraspinatus": 0.19, "supraspinatus": 0.186}
    valid = np.ones(g.shape, dtype=bool)
    rates = {"infraspinatus": g, "supraspinatus": g[:, :, ::-1].copy()}
    kept = predictive_balance(rates, levels, TARGETS, valid, PredictiveConfig(largest_region=False, min_cells=1,
                              ratio_min_cells=1, switch_hysteresis_rel=1.0), previous_needs="infraspinatus")
    assert kept.needs == "infraspinatus"
    switched = predictive_balance(rates, levels, TARGETS, valid, PredictiveConfig(largest_region=False, min_cells=1,
                                  ratio_min_cells=1, switch_hysteresis_rel=0.25), previous_needs="infraspinatus")
    assert switched.needs == "supraspinatus"


def test_safe_reach_offers_only_regions_the_player_can_reach_without_crossing_hot_poses() -> None:
    # One layer, five poses in a row; the player stands at pose 0, which loads the infraspinatus slowly.
    # The supraspinatus is 0.001 short of its target and rests at poses 0, 3 and 4, but poses 1–2 load
    # it fast: pose 4 (the fast infraspinatus pose) lies behind them, so it is not offered.
    g_i = _one_layer([0.002, 0.0, 0.0, 0.0, 0.01])
    g_s = _one_layer([0.0, 0.02, 0.02, 0.0, 0.0])
    levels = {"infraspinatus": 0.1, "supraspinatus": 0.199}
    valid = np.ones(g_i.shape, dtype=bool)
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    free = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, safe_reach=False)
    out = predictive_balance(rates, levels, TARGETS, valid, free, anchor=(0, 0, 0))
    assert out.mode == "catch_up" and out.allowed[0, 0].tolist() == [True, False, False, False, True]
    safe = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1)  # safe_reach on by default
    out = predictive_balance(rates, levels, TARGETS, valid, safe, anchor=(0, 0, 0))
    assert out.mode == "catch_up" and out.allowed[0, 0].tolist() == [True, False, False, False, False]
    # From a hot pose nothing is restricted: the player has to leave anyway.
    out = predictive_balance(rates, levels, TARGETS, valid, safe, anchor=(0, 0, 1))
    assert out.allowed[0, 0].tolist() == [True, False, False, False, True]


def test_fastest_loading_group_is_the_one_with_the_higher_mean_loading_rate() -> None:
    from cuffguard.control.predictive import fastest_loading

    valid = np.ones((1, 1, 4), dtype=bool)
    rates = {"infraspinatus": _one_layer([0.01, 0.01, 0.01, 0.0]), "supraspinatus": _one_layer([0.03, 0.0, -0.01, 0.0])}
    assert fastest_loading(rates, valid) == "supraspinatus"  # 0.03 where it loads, against 0.01
    valid[0, 0, 0] = False  # without its one loading pose it never loads
    assert fastest_loading(rates, valid) == "infraspinatus"


def test_finish_last_makes_the_other_group_finish_first_near_the_end() -> None:
    # Pose 0 loads only the infraspinatus, pose 1 only the supraspinatus. Both are nearly done and the
    # supraspinatus (smaller target) needs more: by need it is caught up first; with finish_last it
    # rests while the infraspinatus, whose target is larger, finishes first.
    rates, valid = _each_loads_one(0.002)
    targets = {"infraspinatus": 0.45, "supraspinatus": 0.20}
    levels = {"infraspinatus": 0.445, "supraspinatus": 0.19}
    # Rule 7 on its own: rule 10 (sequential) would put the larger target first at every need.
    plain = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, finish_last=None, sequential=False)
    out = predictive_balance(rates, levels, targets, valid, plain, sample_time_s=0.0)
    assert out.needs == "supraspinatus" and out.allowed[0, 0].tolist() == [False, True]
    out = predictive_balance(rates, levels, targets, valid, plain, sample_time_s=0.0, last="supraspinatus")
    assert out.needs == "infraspinatus" and out.allowed[0, 0].tolist() == [True, False]
    # Far from the end, or when its target is not the smaller one, the rule does not apply.
    early = {"infraspinatus": 0.40, "supraspinatus": 0.10}  # needs 0.05 and 0.10
    assert predictive_balance(rates, early, targets, valid, plain, sample_time_s=0.0, last="supraspinatus").needs \
        == "supraspinatus"
    even = {"infraspinatus": 0.20, "supraspinatus": 0.20}
    out = predictive_balance(rates, {"infraspinatus": 0.195, "supraspinatus": 0.19}, even, valid, plain,
                             sample_time_s=0.0, last="supraspinatus")
    assert out.needs == "supraspinatus"


def test_priced_trips_offer_the_region_behind_a_clear_way() -> None:
    from cuffguard.control.trips import TripModel

    # One layer, 3 × 21 poses. The infraspinatus is done and must rest; the supraspinatus loads in two
    # regions: columns 0–3, behind a wall (5–7) that loads the infraspinatus, and 17–20 with a clear way.
    g_s = np.zeros((1, 3, 21))
    g_s[0, :, 0:4] = g_s[0, :, 17:21] = 0.01
    g_i = np.full((1, 3, 21), -0.001)
    g_i[0, :, 5:8] = 0.05
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    levels = {"infraspinatus": 0.2, "supraspinatus": 0.1}
    valid = np.ones(g_s.shape, dtype=bool)
    cfg = PredictiveConfig(min_cells=12, ratio_min_cells=12, robustness=0.0, safe_reach=False, waypoints=False)
    step5 = np.radians(5.0)
    trips = TripModel((step5, step5, step5))
    anchor = (0, 1, 9)
    priced = predictive_balance(rates, levels, TARGETS, valid, cfg, anchor=anchor, trips=trips)
    assert priced.mode == "rest_other" and priced.allowed[0, :, 17:].all() and not priced.allowed[0, :, :4].any()
    plain = predictive_balance(rates, levels, TARGETS, valid, cfg, anchor=anchor)  # no trip model: nearest
    assert plain.allowed[0, :, :4].all() and not plain.allowed[0, :, 17:].any()


def test_pre_positioning_keeps_the_final_approach_next_to_a_rest_region() -> None:
    # One layer, 3 × 12 poses. Columns 0–9 load both groups at the ratio of their needs (the ratio
    # band); columns 10–11 rest the infraspinatus while the supraspinatus still loads. The
    # infraspinatus is 0.01 short, the supraspinatus 0.1: once it is done it must rest while the other
    # catches up, so its last approach is offered only within two cells of its rest region.
    g_i = np.full((1, 3, 12), 0.001)
    g_s = np.full((1, 3, 12), 0.01)
    g_i[0, :, 10:] = -0.001
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    levels = {"infraspinatus": 0.19, "supraspinatus": 0.1}
    valid = np.ones(g_i.shape, dtype=bool)
    plain = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, pre_position=0.0)
    out = predictive_balance(rates, levels, TARGETS, valid, plain, sample_time_s=0.0)
    assert out.mode == "ratio" and out.allowed[0, 0].tolist() == [True] * 10 + [False] * 2
    pre = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, pre_position=0.02, pre_cells=2)
    out = predictive_balance(rates, levels, TARGETS, valid, pre, sample_time_s=0.0)
    assert out.mode == "ratio" and out.allowed[0].tolist() == [[False] * 8 + [True] * 2 + [False] * 2] * 3
    # Further from its target (0.03 > 0.02) the whole band is offered again.
    early = {"infraspinatus": 0.17, "supraspinatus": 0.0}  # needs 0.03 and 0.2: the same ratio
    g_s_early = np.where(g_i > 0, 0.001 * 0.2 / 0.03, 0.01)
    out = predictive_balance({"infraspinatus": g_i, "supraspinatus": g_s_early}, early, TARGETS, valid, pre,
                             sample_time_s=0.0)
    assert out.mode == "ratio" and out.allowed[0, 0].tolist() == [True] * 10 + [False] * 2
    # Nothing next to a rest region to keep (fewer than min_cells there): the band is not restricted.
    few = PredictiveConfig(largest_region=False, min_cells=7, ratio_min_cells=1, pre_position=0.02, pre_cells=2)
    out = predictive_balance(rates, levels, TARGETS, valid, few, sample_time_s=0.0)
    assert out.allowed[0, 0, :10].all()


def test_finish_guard_keeps_the_last_group_off_fast_poses_as_it_crosses() -> None:
    # The supraspinatus is done and rests (all poses); the infraspinatus needs 0.004. Its crossing ends
    # the game, but only at the next fatigue sample after the player has reacted: at 0.02/s it would
    # gain 0.02 in the 1 s finish guard (overshoot up to 0.016), at 0.002/s 0.002.
    g_i = _one_layer([0.02, 0.002, 0.02])
    g_s = _one_layer([-0.001, -0.001, -0.001])
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    levels = {"infraspinatus": 0.196, "supraspinatus": 0.2}
    valid = np.ones(g_i.shape, dtype=bool)
    one_sample = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, finish_guard_s=0.0)
    out = predictive_balance(rates, levels, TARGETS, valid, one_sample, sample_time_s=0.1)
    assert out.mode == "rest_other" and out.allowed[0, 0].tolist() == [True, True, True]
    guarded = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, finish_guard_s=1.0)
    out = predictive_balance(rates, levels, TARGETS, valid, guarded, sample_time_s=0.1)
    assert out.mode == "rest_other" and out.allowed[0, 0].tolist() == [False, True, False]
    assert PredictiveConfig().finish_guard_s == 1.0
    with pytest.raises(ValueError):
        PredictiveConfig(finish_guard_s=-1.0)


def test_sequential_finish_catches_up_the_larger_target_first_whatever_the_needs() -> None:
    # Pose 0 loads only the infraspinatus, pose 1 only the supraspinatus. Targets 0.80:0.15; the
    # infraspinatus needs 0.05, the supraspinatus 0.12. By need the supraspinatus would be caught up
    # now (and the infraspinatus again later: a trip between the two regions each time the needs
    # cross); rule 10 keeps catching up the infraspinatus until it is done, then the other.
    rates, valid = _each_loads_one(0.004)
    targets = {"infraspinatus": 0.80, "supraspinatus": 0.15}
    levels = {"infraspinatus": 0.75, "supraspinatus": 0.03}
    by_need = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, sequential=False)
    out = predictive_balance(rates, levels, targets, valid, by_need, sample_time_s=0.0)
    assert out.needs == "supraspinatus" and out.allowed[0, 0].tolist() == [False, True]
    seq = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, handover_cells=1)
    assert seq.sequential
    out = predictive_balance(rates, levels, targets, valid, seq, sample_time_s=0.0)
    assert out.needs == "infraspinatus" and out.mode == "catch_up" and out.allowed[0, 0].tolist() == [True, False]
    done = {"infraspinatus": 0.80, "supraspinatus": 0.03}
    out = predictive_balance(rates, done, targets, valid, seq, sample_time_s=0.0)
    assert out.needs == "supraspinatus" and out.mode == "rest_other" and out.allowed[0, 0].tolist() == [False, True]
    # The larger target is the supraspinatus's: it goes first. Equal targets keep the order by need.
    swapped = {"infraspinatus": 0.15, "supraspinatus": 0.80}
    out = predictive_balance(rates, {"infraspinatus": 0.03, "supraspinatus": 0.75}, swapped, valid, seq,
                             sample_time_s=0.0)
    assert out.needs == "supraspinatus"
    even = {"infraspinatus": 0.2, "supraspinatus": 0.2}
    out = predictive_balance(rates, {"infraspinatus": 0.15, "supraspinatus": 0.1}, even, valid, seq,
                             sample_time_s=0.0)
    assert out.needs == "supraspinatus"


def test_handover_keeps_the_first_groups_last_approach_next_to_the_next_board() -> None:
    # One layer, 3 × 12 poses. Columns 0–9 load only the infraspinatus; columns 10–11 load only the
    # supraspinatus (the infraspinatus rests there). Targets 0.80:0.15 (ratio ≥ 3): once the
    # infraspinatus is within pre_position of its target while the supraspinatus needs more, its
    # catch-up board keeps only the poses within handover_cells of columns 10–11, so the trip after
    # it is done is short.
    g_i = np.full((1, 3, 12), 0.004)
    g_s = np.zeros((1, 3, 12))
    g_i[0, :, 10:], g_s[0, :, 10:] = -0.001, 0.004
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    targets = {"infraspinatus": 0.80, "supraspinatus": 0.15}
    valid = np.ones(g_i.shape, dtype=bool)
    cfg = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, pre_position=0.04, handover_cells=2,
                           guard_s=0.0, finish_guard_s=0.0)
    near = {"infraspinatus": 0.77, "supraspinatus": 0.0}
    out = predictive_balance(rates, near, targets, valid, cfg, sample_time_s=0.0)
    assert out.mode == "catch_up" and out.allowed[0].tolist() == [[False] * 8 + [True] * 2 + [False] * 2] * 3
    # Further from its target, with handover off, or with a target ratio below handover_ratio (0.45:0.20
    # campaigns overshot more with it), the whole catch-up region is offered.
    whole = [[True] * 10 + [False] * 2] * 3
    far = {"infraspinatus": 0.70, "supraspinatus": 0.0}
    assert predictive_balance(rates, far, targets, valid, cfg, sample_time_s=0.0).allowed[0].tolist() == whole
    off = PredictiveConfig(largest_region=False, min_cells=1, ratio_min_cells=1, pre_position=0.04, handover_cells=0,
                           guard_s=0.0, finish_guard_s=0.0)
    assert predictive_balance(rates, near, targets, valid, off, sample_time_s=0.0).allowed[0].tolist() == whole
    mild = {"infraspinatus": 0.45, "supraspinatus": 0.20}
    out = predictive_balance(rates, {"infraspinatus": 0.42, "supraspinatus": 0.0}, mild, valid, cfg, sample_time_s=0.0)
    assert out.allowed[0].tolist() == whole
    with pytest.raises(ValueError):
        PredictiveConfig(handover_cells=-1)


def test_the_region_the_player_stands_in_stays_whole_under_the_safe_trips() -> None:
    # The supraspinatus is done and rests in layer 0's poses 0–2 and all of layer 1; the infraspinatus
    # needs 0.02. Layer 0's pose 1 loads it at 0.01/s: fine for the finish guard (1 s), but faster than
    # its need over guard_s (3 s), so safe trips may not cross it. The player stands at (0, 0, 0), in the
    # rest region 0–2: that region needs no trip and stays whole, rather than vanishing from under them.
    g_i = np.array([[[0.002, 0.01, 0.002, 0.0, 0.0]], [[0.002] * 5]])
    g_s = np.array([[[0.0, 0.0, 0.0, 0.02, 0.02]], [[0.0] * 5]])
    rates = {"infraspinatus": g_i, "supraspinatus": g_s}
    levels = {"infraspinatus": 0.18, "supraspinatus": 0.205}
    valid = np.ones(g_i.shape, dtype=bool)
    cfg = PredictiveConfig(min_cells=2, ratio_min_cells=2)
    out = predictive_balance(rates, levels, TARGETS, valid, cfg, anchor=(0, 0, 0))
    assert out.mode == "rest_other"
    assert out.allowed[0, 0].tolist() == [True, True, True, False, False]
    assert out.allowed[1, 0].all()
    # From layer 1 the safe trips still apply: the way into that region crosses pose 1, so only its
    # single cells 0 and 2 are reachable (fewer than min_cells) and layer 0 offers nothing.
    out = predictive_balance(rates, levels, TARGETS, valid, cfg, anchor=(1, 0, 0))
    assert not out.allowed[0].any() and out.allowed[1, 0].all()


def test_finish_in_place_keeps_the_players_region_when_the_trip_would_cost_the_done_group_more() -> None:
    # One layer, 3 × 13 poses. The infraspinatus is done and rests at columns 0–3 and 9–12; columns 4–8
    # load it at 0.05/s (a wall). The supraspinatus needs 0.003: at columns 0–3, where the player stands,
    # it loads at 0.01/s (0.0033 per 1/3 s sample, within need + margin; 0.01 over the 1 s finish guard,
    # 0.005 too much), at columns 9–12 at 0.002/s (within the finish guard).
    g_s = np.full((1, 3, 13), 0.002)
    g_s[0, :, 0:4] = 0.01
    g_i = np.full((1, 3, 13), -0.001)
    g_i[0, :, 4:9] = 0.05
    anchor = (0, 1, 1)
    # Without rule 11 the finish guard sends the player over the wall (≈ 0.4 s at 0.05/s: 0.02 for the
    # done infraspinatus) to columns 9–12.
    off = _end_game(g_i, g_s, 0.197, anchor, 6, finish_in_place=False)
    assert off.mode == "rest_other" and not off.allowed[0, :, :4].any() and off.allowed[0, :, 9:].all()
    # Finishing in place costs the supraspinatus at most 0.01 − 0.003 − 0.002 = 0.005 over its target,
    # less than the trip's price for the infraspinatus: the player's region stays.
    on = _end_game(g_i, g_s, 0.197, anchor, 6)
    assert on.mode == "rest_other" and on.allowed[0, :, :4].all()
    # With the wall gone the trip is free, and the finish guard's region wins again.
    g_i[0, :, 4:9] = -0.001
    clear = _end_game(g_i, g_s, 0.197, anchor, 6)
    assert not clear.allowed[0, :, :4].any() and clear.allowed[0, :, 9:].all()


def test_the_last_groups_trip_is_priced_once_the_other_is_done() -> None:
    # One layer, 3 × 21 poses. The infraspinatus is done and rests everywhere. The supraspinatus needs
    # 0.004 and loads slowly (0.002/s, within the finish guard) at columns 0–3 and 17–20; columns 5–7 load
    # it at 0.05/s, and the player stands at column 9, where it does not load. Columns 0–3 are nearer,
    # but the way there crosses the fast band: ≈ 0.4 s at 0.05/s, 0.02, which would end the game 0.016
    # over its target on the way.
    g_s = np.zeros((1, 3, 21))
    g_s[0, :, 0:4] = g_s[0, :, 17:21] = 0.002
    g_s[0, :, 5:8] = 0.05
    g_i = np.full((1, 3, 21), -0.001)
    unpriced = _end_game(g_i, g_s, 0.196, (0, 1, 9), 12, price_finish_trip=False)
    assert unpriced.mode == "rest_other" and unpriced.allowed[0, :, :4].all() and not unpriced.allowed[0, :, 17:].any()
    priced = _end_game(g_i, g_s, 0.196, (0, 1, 9), 12)
    assert priced.mode == "rest_other" and priced.allowed[0, :, 17:].all() and not priced.allowed[0, :, :4].any()


def test_a_catch_up_trip_by_need_is_priced_against_the_resting_groups_rest_margin() -> None:
    # One layer, 3 × 21 poses, equal targets. The infraspinatus needs 0.03 and rests everywhere but at
    # columns 5–7, which load it at 0.02/s; the supraspinatus needs 0.05 and loads at columns 0–3 and
    # 17–20. The player stands at column 9. Columns 0–3 are nearer, but the way there crosses the band:
    # ≈ 0.4 s at 0.02/s, 0.009 for the group that should rest — within its need, so the trip used to look
    # free, yet it widens the gap the supraspinatus has to close by as much.
    g_s = np.zeros((1, 3, 21))
    g_s[0, :, 0:4] = g_s[0, :, 17:21] = 0.01
    g_i = np.full((1, 3, 21), -0.001)
    g_i[0, :, 5:8] = 0.02
    levels = (0.17, 0.15)
    old = _priced(g_i, g_s, levels, (0, 1, 9), price_catch_up_rest=False)
    assert old.mode == "catch_up" and old.needs == "supraspinatus"
    assert old.allowed[0, :, :4].all() and not old.allowed[0, :, 17:].any()
    new = _priced(g_i, g_s, levels, (0, 1, 9))
    assert new.mode == "catch_up" and new.allowed[0, :, 17:].all() and not new.allowed[0, :, :4].any()
    # With unequal targets the order is sequential (rule 10) and the resting group may still gain its need.
    unequal = _priced(g_i, g_s, levels, (0, 1, 9), targets={"infraspinatus": 0.2, "supraspinatus": 0.25})
    assert unequal.mode == "catch_up" and unequal.allowed[0, :, :4].all()


def test_a_board_change_is_priced_with_the_players_reaction_on_their_course() -> None:
    # One layer, 3 × 21 poses. The infraspinatus is done; the player stands at column 10, inside a band
    # (columns 6–12) that loads it at 0.01/s. The supraspinatus, 0.004 from its target, loads slowly at
    # columns 0–3 and 17–20. The way to 17–20 crosses less of the band (≈ 0.003 against ≈ 0.006).
    g_s = np.zeros((1, 3, 21))
    g_s[0, :, 0:4] = g_s[0, :, 17:21] = 0.002
    g_i = np.full((1, 3, 21), -0.001)
    g_i[0, :, 6:13] = 0.01
    left = np.zeros(g_s.shape, dtype=bool)
    left[0, :, :4] = True
    fresh = _end_game(g_i, g_s, 0.196, (0, 1, 10), 12)
    assert fresh.mode == "rest_other" and fresh.allowed[0, :, 17:].all() and not fresh.allowed[0, :, :4].any()
    # The player was heading for columns 0–3: turning round costs them a reaction time at 0.01/s first,
    # which makes the other way the dearer one.
    kept = _priced(g_i, g_s, (0.2, 0.196), (0, 1, 10), previous=left)
    assert kept.allowed[0, :, :4].all() and not kept.allowed[0, :, 17:].any()
    unpriced = _priced(g_i, g_s, (0.2, 0.196), (0, 1, 10), previous=left, switch_cost_s=0.0)
    assert unpriced.allowed[0, :, 17:].all() and not unpriced.allowed[0, :, :4].any()
