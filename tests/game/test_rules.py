"""Game rules on scripted inputs: score, enemy, bonus, end conditions, laptop dot."""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.control.balancer import BalancerOutput
from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.game.board import Board
from cuffguard.game.bonus import Bonus, BonusConfig, spawn, step_bonus
from cuffguard.game.enemy import Enemy, EnemyConfig, step_enemy
from cuffguard.game.laptop import LaptopConfig, change_layer, step_dot
from cuffguard.game.rules import GameConfig, end_reason, new_game, step_game

AXES = GridAxes(np.linspace(-1.0, 1.0, 11), np.linspace(0.0, 2.0, 11), np.linspace(-1.0, 1.0, 3))
BOARD = Board(AXES)
TARGETS = {"infraspinatus": 0.2, "supraspinatus": 0.3}
LOW = {"infraspinatus": 0.05, "supraspinatus": 0.05}


def _out(allowed: np.ndarray) -> BalancerOutput:
    return BalancerOutput(allowed, allowed.astype(float), "ratio", "supraspinatus", 1.0, 0.1, 0, dict(LOW), False)


def _all(value: bool) -> np.ndarray:
    return np.full(AXES.shape, value)


def _quiet_config() -> GameConfig:
    # Enemy far too slow to matter and no bonus within the test's horizon.
    return GameConfig(enemy=EnemyConfig(speed_rad_s=0.0), bonus=BonusConfig(respawn_s=1e9))


def test_score_rises_in_allowed_and_falls_in_bad_areas() -> None:
    rng = np.random.default_rng(0)
    cfg = _quiet_config()
    s = new_game(BOARD, TARGETS, LOW)
    s = s.__class__(**{**s.__dict__, "bonus": Bonus(active=False, wait_s=1e9)})
    q = np.array([0.0, 1.0, 0.0])
    for _ in range(10):
        s = step_game(s, q, _out(_all(True)), LOW, TARGETS, 0.1, BOARD, cfg, rng)
    assert s.score == pytest.approx(10.0)
    for _ in range(5):
        s = step_game(s, q, _out(_all(False)), LOW, TARGETS, 0.1, BOARD, cfg, rng)
    assert s.score == pytest.approx(5.0) and s.bad_s == pytest.approx(0.5)


def test_enemy_chases_at_its_speed_and_hits_once_per_cooldown() -> None:
    cfg = EnemyConfig(speed_rad_s=1.0, radius_rad=0.1, cooldown_s=1.0)
    e = Enemy(xy=np.array([1.0, 0.0]))
    e, hit = step_enemy(e, np.array([0.0, 0.0]), 0.5, cfg)
    assert e.xy == pytest.approx([0.5, 0.0]) and not hit
    e, hit = step_enemy(e, np.array([0.0, 0.0]), 0.45, cfg)
    assert hit and e.stunned_s == 1.0
    e2, hit2 = step_enemy(e, np.array([0.0, 0.0]), 0.5, cfg)
    assert not hit2 and e2.xy == pytest.approx(e.xy) and e2.stunned_s == pytest.approx(0.5)


def test_enemy_hit_costs_points_in_game() -> None:
    rng = np.random.default_rng(0)
    cfg = GameConfig(enemy=EnemyConfig(speed_rad_s=100.0, penalty=50.0), bonus=BonusConfig(respawn_s=1e9))
    s = new_game(BOARD, TARGETS, LOW)
    s = step_game(s, np.array([0.0, 1.0, 0.0]), _out(_all(True)), LOW, TARGETS, 0.1, BOARD, cfg, rng)
    assert s.hits == 1 and s.score == pytest.approx(1.0 - 50.0)


def test_enemy_holds_still_while_the_players_layer_offers_only_a_small_region() -> None:
    rng = np.random.default_rng(0)
    q = np.array([0.0, 1.0, 0.0])  # layer 1 of 3
    small = _all(False)
    small[1, 4:7, 4:9] = True  # 15 cells in the player's layer
    small[0] = True  # plenty elsewhere: only the player's layer counts
    s = new_game(BOARD, TARGETS, LOW)
    start = s.enemy.xy.copy()
    calm = GameConfig(enemy=EnemyConfig(calm_below_cells=16), bonus=BonusConfig(respawn_s=1e9))
    held = step_game(s, q, _out(small), LOW, TARGETS, 0.5, BOARD, calm, rng)
    assert np.array_equal(held.enemy.xy, start)
    chasing = GameConfig(enemy=EnemyConfig(calm_below_cells=15), bonus=BonusConfig(respawn_s=1e9))
    moved = step_game(s, q, _out(small), LOW, TARGETS, 0.5, BOARD, chasing, rng)
    assert np.linalg.norm(moved.enemy.xy - start) == pytest.approx(0.5 * EnemyConfig().speed_rad_s)
    thesis = GameConfig(enemy=EnemyConfig(calm_below_cells=0), bonus=BonusConfig(respawn_s=1e9))
    assert not np.array_equal(step_game(s, q, _out(_all(False)), LOW, TARGETS, 0.5, BOARD, thesis, rng).enemy.xy,
                              start)  # the thesis's enemy chases even over an empty board
    assert EnemyConfig().calm_below_cells == 40
    with pytest.raises(ValueError, match="calm_below_cells"):
        EnemyConfig(calm_below_cells=-1)


def test_bonus_spawns_only_on_allowed_cells_possibly_in_another_layer() -> None:
    allowed = _all(False)
    allowed[2, 3, 4] = True
    for seed in range(5):
        b = spawn(allowed, np.random.default_rng(seed))
        assert (b.layer, b.row, b.col) == (2, 3, 4)
    assert not spawn(_all(False), np.random.default_rng(0)).active


def test_bonus_spawns_only_where_the_player_can_get_over_allowed_cells() -> None:
    allowed = _all(False)
    allowed[0, 1:3, 1:3] = True  # the player's region (layer 0)
    allowed[1, 2, 2] = True  # one layer on, touching it: reachable without leaving the allowed area
    allowed[2, 8:10, 8:10] = True  # far off in layer 2: allowed, but only across bad cells
    reachable = {(0, r, c) for r in (1, 2) for c in (1, 2)} | {(1, 2, 2)}
    far = {(2, r, c) for r in (8, 9) for c in (8, 9)}

    def spawned(cfg: BonusConfig, row: int, col: int) -> set[tuple[int, int, int]]:
        out = set()
        for seed in range(60):
            b, event = step_bonus(Bonus(), allowed, BOARD, 0, BOARD.position_of_cell(row, col), 0.1, cfg,
                                  np.random.default_rng(seed))
            if b.active:
                assert event == "spawned"
                out.add((b.layer, b.row, b.col))
        return out

    assert spawned(BonusConfig(), 1, 1) == reachable
    assert spawned(BonusConfig(), 5, 5) == set()  # the player is off the allowed area: it waits
    waiting, event = step_bonus(Bonus(), allowed, BOARD, 0, BOARD.position_of_cell(5, 5), 0.1, BonusConfig(),
                                np.random.default_rng(0))
    assert event is None and not waiting.active and waiting.wait_s == 0.0  # and spawns once they are back
    assert spawned(BonusConfig(spawn_within="anywhere"), 5, 5) == reachable | far  # the thesis's rule
    with pytest.raises(ValueError, match="spawn_within"):
        BonusConfig(spawn_within="nearby")


def test_bonus_vanishes_when_its_area_turns_bad_and_is_collected_in_its_layer_only() -> None:
    cfg = BonusConfig(points=100.0, radius_rad=0.1, respawn_s=2.0)
    rng = np.random.default_rng(0)
    b = Bonus(active=True, layer=2, row=5, col=5)
    xy = BOARD.position_of_cell(5, 5)
    same, event = step_bonus(b, _all(True), BOARD, 1, xy, 0.1, cfg, rng)
    assert same == b and event is None  # other layer: not collectable
    gone, event = step_bonus(b, _all(True), BOARD, 2, xy, 0.1, cfg, rng)
    assert event == "collected" and not gone.active and gone.wait_s == 2.0
    bad = _all(True)
    bad[2, 5, 5] = False
    vanished, event = step_bonus(b, bad, BOARD, 0, xy, 0.1, cfg, rng)
    assert event == "vanished" and not vanished.active


def test_end_conditions() -> None:
    cfg = GameConfig(safety_margin=0.05, max_duration_s=100.0)
    assert end_reason({"infraspinatus": 0.2, "supraspinatus": 0.29}, TARGETS, 1.0, cfg) is None
    assert end_reason({"infraspinatus": 0.2, "supraspinatus": 0.3}, TARGETS, 1.0, cfg) == "completed"
    assert end_reason({"infraspinatus": 0.26, "supraspinatus": 0.1}, TARGETS, 1.0, cfg) == "safety_stop"
    assert end_reason(LOW, TARGETS, 100.0, cfg) == "timeout"
    with pytest.raises(ValueError, match="version"):
        GameConfig(version="v2")


def test_game_stops_when_both_cross_and_tracks_max_fatigue() -> None:
    rng = np.random.default_rng(0)
    s = new_game(BOARD, TARGETS, LOW)
    q = np.array([0.0, 1.0, 0.0])
    s = step_game(s, q, _out(_all(True)), {"infraspinatus": 0.21, "supraspinatus": 0.2}, TARGETS, 0.1, BOARD,
                  _quiet_config(), rng)
    assert not s.ended
    s = step_game(s, q, _out(_all(True)), {"infraspinatus": 0.21, "supraspinatus": 0.31}, TARGETS, 0.1, BOARD,
                  _quiet_config(), rng)
    assert s.ended and s.reason == "completed" and s.max_levels["infraspinatus"] == pytest.approx(0.21)
    assert step_game(s, q, _out(_all(True)), LOW, TARGETS, 0.1, BOARD, _quiet_config(), rng) is s


def test_laptop_dot_lags_behind_the_mouse_with_a_speed_limit() -> None:
    cfg = LaptopConfig(speed_rad_s=0.5, rotation_rad_s=1.0)
    q = np.array([0.0, 1.0, 0.0])
    q = step_dot(q, [1.0, 1.0], 2, BOARD, 0.2, cfg)
    assert q[:2] == pytest.approx([0.1, 1.0]) and q[2] == pytest.approx(0.2)
    q = step_dot(q, [0.12, 1.0], 2, BOARD, 0.2, cfg)
    assert q[:2] == pytest.approx([0.12, 1.0])  # close enough: reaches the mouse
    assert change_layer(0, "down", 3) == 0 and change_layer(1, "up", 3) == 2
    with pytest.raises(ValueError):
        change_layer(1, "left", 3)
