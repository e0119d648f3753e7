"""The simulated patient on a device (robot/camera intents): aiming correction, looking for purple."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.game.remote_player import MAX_CORRECTION_RAD, SWEEP_STALL_S, RemotePlayer

PE = np.radians(np.arange(-80, 81, 10.0))
SE = np.radians(np.arange(0, 145, 10.0))
AR = np.radians(np.arange(-80, 91, 10.0))


def _player() -> RemotePlayer:
    p = RemotePlayer(seed=1)
    p.handle({"type": "board", "plane_elv_rad": PE.tolist(), "shoulder_elv_rad": SE.tolist(),
              "axial_rot_rad": AR.tolist(), "layer": 0, "allowed": np.zeros((SE.size, PE.size), bool).tolist(),
              "intensity": np.zeros((SE.size, PE.size)).tolist()})
    return p


def test_a_dot_that_falls_short_is_aimed_past_then_eased_off() -> None:
    p, aim = _player(), np.radians([20.0, 60.0, 10.0])
    seen = aim - np.radians([8.0, 8.0, 0.0])  # the device stops 8° short in pe and se
    intents = [p._corrected(aim, seen, 0.05 * k) for k in range(60)]
    over = intents[-1] - aim
    assert np.all(over[:2] > np.radians(3.0)) and np.all(over[:2] <= MAX_CORRECTION_RAD + 1e-12)
    assert over[2] == 0.0  # ar is on the wanted layer: nothing to correct
    # On target the correction leaks away instead of staying pushed.
    for k in range(60, 200):
        last = p._corrected(aim, aim, 0.05 * k)
    assert np.all(np.abs(last - aim) < np.radians(0.5))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(-2, 2), st.floats(-1, 3), st.floats(-2, 2)), min_size=1, max_size=40))
def test_the_intent_never_leaves_the_board(seen_path) -> None:
    p, aim = _player(), np.array([PE[-1], SE[-1], AR[0]])  # aiming at a corner
    for k, seen in enumerate(seen_path):
        q = p._corrected(aim.copy(), np.array(seen), 0.1 * k)
        assert PE[0] <= q[0] <= PE[-1] and SE[0] <= q[1] <= SE[-1] and AR[0] <= q[2] <= AR[-1]


def _frame(t: float, layer: int) -> dict:
    return {"type": "play_frame", "state": "running", "mode": "robot", "t_s": t, "layer": layer,
            "player_xy": [0.0, float(SE[3])], "enemy_xy": [float(PE[0]), float(SE[-1])], "bonus_xy": None,
            "rating_due": False, "score": 0.0}


def _intent_ar(p: RemotePlayer, t: float, layer: int) -> float:
    intents = [m for m in p.handle(_frame(t, layer)) if m["type"] == "intent"]
    assert len(intents) == 1
    return float(intents[0]["pose_rad"][2])


def test_looking_for_purple_turns_back_where_the_device_stops_short_of_the_last_layer() -> None:
    # Nothing purple seen yet: the patient turns the arm layer by layer towards the last layer. The
    # robot stops two layers short of it (its workspace edge); a patient who kept pushing there would
    # never see the purple on the other side (robot campaigns: sessions parked at ar = 85° with no
    # fatigue until their timeout).
    p, top = _player(), AR.size - 1
    stuck = top - 2
    t = 0.0
    for layer in range(top - 4, stuck + 1):
        assert p._sweep_from(layer, t, AR.size) == layer + 1
        t += 0.4
    t_stuck = t - 0.4
    while t < t_stuck + SWEEP_STALL_S - 0.05:
        assert p._sweep_from(stuck, t, AR.size) == stuck + 1  # still trying
        t += 0.1
    assert p._sweep_from(stuck, t_stuck + SWEEP_STALL_S, AR.size) == stuck - 1  # turned back
    assert p._sweep_from(stuck - 1, t_stuck + SWEEP_STALL_S + 0.4, AR.size) == stuck - 2
    assert p._sweep_from(0, t + 5.0, AR.size) == 1  # at the first layer it turns round as before
    assert p._sweep_from(top, t + 6.0, AR.size) == top - 1


def test_the_device_intent_heads_back_after_the_sweep_stalls() -> None:
    # Through the play messages: parked on one layer while aiming past it, the intent's axial rotation
    # first points beyond the layer, and after SWEEP_STALL_S below it.
    p, layer = _player(), AR.size - 3
    t, first = 0.0, _intent_ar(p, 0.0, layer)
    assert first > AR[layer]
    while t < SWEEP_STALL_S + 1.0:
        t += 0.1
        last = _intent_ar(p, t, layer)
    assert last < AR[layer]


def _board(layer: int, allowed: np.ndarray, layer_cells: list[int] | None) -> dict:
    msg = {"type": "board", "plane_elv_rad": PE.tolist(), "shoulder_elv_rad": SE.tolist(),
           "axial_rot_rad": AR.tolist(), "layer": layer, "allowed": allowed.astype(int).tolist(),
           "intensity": allowed.astype(float).tolist()}
    if layer_cells is not None:
        msg["layer_cells"] = layer_cells
    return msg


@given(st.integers(0, AR.size - 1), st.integers(0, AR.size - 1))
def test_the_player_turns_towards_the_layer_the_bar_marks_purple(here: int, marked: int) -> None:
    # On a layer without purple, with another layer marked on the layer bar (its map not seen yet): the
    # intent's axial rotation heads for the marked layer, not wherever a blind sweep would go.
    if here == marked:
        return
    empty = np.zeros((SE.size, PE.size), dtype=bool)
    cells = [0] * AR.size
    cells[marked] = 12
    p = RemotePlayer(seed=1)
    p.handle(_board(here, empty, cells))
    ar = _intent_ar(p, 0.0, here)
    assert (ar - AR[here]) * (marked - here) > 0


def test_a_layer_the_bar_shows_empty_is_forgotten_and_without_the_bar_the_player_sweeps() -> None:
    purple = np.zeros((SE.size, PE.size), dtype=bool)
    purple[3:6, 4:8] = True
    empty = np.zeros_like(purple)
    p = RemotePlayer(seed=1)
    p.handle(_board(2, purple, [0, 0, 12] + [0] * (AR.size - 3)))
    assert p.allowed is not None and p.allowed[2].any()
    cells = [0] * AR.size
    cells[12] = 30
    p.handle(_board(8, empty, cells))  # layer 2 has no purple any more: its old map is not trusted
    assert not p.allowed[2].any()
    assert _intent_ar(p, 0.0, 8) > AR[8]  # towards layer 12
    # An older server without the bar: the layer seen with purple is all the player knows about.
    old = RemotePlayer(seed=1)
    old.handle(_board(2, purple, None))
    old.handle(_board(8, empty, None))
    assert old.allowed is not None and old.allowed[2].any() and old.layer_cells is None
    assert _intent_ar(old, 0.0, 8) < AR[8]  # back towards layer 2
