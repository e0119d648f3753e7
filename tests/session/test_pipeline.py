"""The pure pipeline step: muscle stage, balancer rate, game frames, failed solver frames."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.session.conftest import make_pipeline

POSE = np.array([0.4, 1.2, 0.5])  # arm raised toward the scapular plane: both groups load


def test_observe_integrates_fatigue_and_counts_failed_frames(grid, params) -> None:
    pipe = make_pipeline(grid, params, fail_every=3)
    for _ in range(9):
        pipe.observe(POSE, np.zeros(3), 0.01)
    assert pipe.samples == 9 and pipe.solver_failures == 3
    good = make_pipeline(grid, params)
    for _ in range(6):
        good.observe(POSE, np.zeros(3), 0.01)
    # The failed frames integrated nothing: the same fatigue as six good frames, never NaN.
    np.testing.assert_allclose(pipe.v, good.v)
    assert np.all(np.isfinite(pipe.v)) and np.all(pipe.v > 0)


def test_held_samples_integrate_the_last_forces_without_solving(grid, params) -> None:
    held = make_pipeline(grid, params)
    held.hold(0.01)  # nothing solved yet: nothing to hold, but counted
    assert held.held_samples == 1 and np.all(held.v == 0)
    solved = make_pipeline(grid, params)
    held.observe(POSE, np.zeros(3), 0.01)
    solved.observe(POSE, np.zeros(3), 0.01)
    for _ in range(4):  # a constant pose: holding its forces is what solving it again gives
        held.hold(0.01)
        solved.observe(POSE, np.zeros(3), 0.01)
    np.testing.assert_allclose(held.v, solved.v, rtol=1e-9, atol=1e-12)
    assert held.samples == 1 and solved.samples == 5 and held.result()["held_samples"] == 5
    assert np.all(held.v > 0)


def test_balancer_runs_only_on_new_fatigue_and_at_most_at_its_rate(grid, params) -> None:
    pipe = make_pipeline(grid, params)
    assert not pipe.balance(POSE, 0.5)  # no new fatigue yet
    pipe.observe(POSE, np.zeros(3), 0.01)
    assert pipe.balance(POSE, 0.5) and pipe.board_seq == 1
    pipe.observe(POSE, np.zeros(3), 0.01)
    assert not pipe.balance(POSE, 0.55)  # within 0.1 s of the last update
    assert pipe.balance(POSE, 0.61) and pipe.board_seq == 2


def test_a_game_runs_to_completion_and_reports_the_thesis_overshoot(grid, params) -> None:
    pipe = make_pipeline(grid, params, targets=0.01)
    dt = 1 / 30
    while not pipe.ended:
        pipe.observe(POSE, np.zeros(3), dt)
        pipe.balance(POSE, pipe.t_s)
        pipe.tick(POSE, dt)
        assert pipe.t_s < 120
    r = pipe.result()
    assert r["end_reason"] in ("completed", "safety_stop")
    assert set(r["overshoot"]) == {"infraspinatus", "supraspinatus"}
    assert r["thesis_overshoot"] in (r["overshoot"]["infraspinatus"], -r["overshoot"]["supraspinatus"])
    assert min(r["max_fatigue"].values()) >= 0.01 or r["end_reason"] == "safety_stop"


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.5, 2.5), st.floats(0.0, 2.5), st.floats(-1.4, 1.5), st.floats(0.0, 0.2)),
                min_size=1, max_size=30))
def test_fatigue_stays_a_fraction_for_any_path(grid, params, path) -> None:
    pipe = make_pipeline(grid, params)
    for pe, se, ar, dt in path:
        pipe.observe(np.array([pe, se, ar]), np.zeros(3), dt)
        pipe.tick(np.array([pe, se, ar]), max(dt, 1e-3))
        assert np.all((pipe.v >= 0) & (pipe.v <= 1))
        assert all(0 <= x <= 1 for x in pipe.levels.values())
