"""The simulated patient's aiming correction on a device (robot/camera intents)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.game.remote_player import MAX_CORRECTION_RAD, RemotePlayer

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
