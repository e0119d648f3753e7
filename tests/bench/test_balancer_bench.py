"""`cuffguard bench balancer`: the whole-game timing (the stand-in force field of the game tests)."""

from __future__ import annotations

import numpy as np

from cuffguard.bench.balancer import _time_games
from cuffguard.control.fatigue_grid import GridAxes, build_static_grid
from tests.game.conftest import GROUPS, NAMES, standin_forces, thesis_like_params


def test_bench_balancer_times_every_update_of_whole_games() -> None:
    grid = build_static_grid(GridAxes.thesis(np.deg2rad(10.0)), standin_forces, NAMES, GROUPS)
    ms, completed, boards = _time_games(grid, thesis_like_params(), 2)
    assert len(ms) > 10 and all(t > 0 for t in ms)
    assert completed == 2  # 0.20:0.20 and 0.45:0.20 on the stand-in field end within the 900 s
    # The games depend on their seeds only, so the board hash repeats; one game fewer is another hash.
    assert _time_games(grid, thesis_like_params(), 2)[2] == boards
    assert _time_games(grid, thesis_like_params(), 1)[2] != boards
