"""The progress watch: an alert when no group below its target gains fatigue for a while, and its end."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.game.progress import NO_PROGRESS, PROGRESS, ProgressConfig, ProgressWatch

TARGETS = {"infraspinatus": 0.2, "supraspinatus": 0.2}
CFG = ProgressConfig(window_s=10.0, min_rise=0.005)


def _run(watch: ProgressWatch, series: list[tuple[float, float, float]]) -> list[tuple[float, str, dict]]:
    out = []
    for t, a, b in series:
        out += [(t, k, d) for k, d in watch.update(t, {"infraspinatus": a, "supraspinatus": b}, TARGETS)]
    return out


def test_flat_fatigue_raises_the_alert_once_after_the_window_and_a_gain_ends_it() -> None:
    flat = [(0.1 * k, 0.05, 0.06) for k in range(200)]  # 20 s, nothing moves
    rising = [(20.0 + 0.1 * k, 0.05 + 0.001 * k, 0.06) for k in range(1, 20)]
    events = _run(ProgressWatch(CFG), flat + rising)
    assert [k for _, k, _ in events] == [NO_PROGRESS, PROGRESS]
    t_alert, _, detail = events[0]
    assert t_alert == pytest.approx(10.0) and detail["since_t_s"] == 0.0 and detail["levels"]["infraspinatus"] == 0.05
    t_back, _, back = events[1]
    assert back["groups"] == ["infraspinatus"] and t_back == pytest.approx(20.5, abs=0.15)


@settings(max_examples=60, deadline=None)
@given(rate=st.floats(0.0006, 0.05), other=st.floats(-0.01, 0.01), seconds=st.floats(5.0, 120.0))
def test_a_group_that_keeps_gaining_never_raises_it(rate, other, seconds) -> None:
    # Gaining more than min_rise per window [1/s] while the other group does anything slow.
    n = int(seconds / 0.1)
    series = [(0.1 * k, min(0.001 + rate * 0.1 * k, 0.19), max(0.1 + other * 0.1 * k, 0.0)) for k in range(n)]
    if rate * 0.1 * n > 0.19:  # it reached the target: the other must be gaining for the session to progress
        return
    assert _run(ProgressWatch(CFG), series) == []


def test_recovery_does_not_hide_the_next_gain() -> None:
    # A group that rested (fatigue falling) and then gains min_rise from its lowest point has progressed,
    # although it is still below where it was: the window starts again there.
    down = [(0.1 * k, 0.10 - 0.0004 * k, 0.05) for k in range(61)]  # 6 s falling to 0.076
    up = [(6.0 + 0.1 * k, 0.076 + 0.001 * k, 0.05) for k in range(1, 8)]  # +0.007 from the low: 0.083
    flat = [(6.7 + 0.1 * k, 0.083, 0.05) for k in range(1, 90)]  # 8.9 s more: within the new window
    assert _run(ProgressWatch(CFG), down + up + flat) == []
    still = [(t, 0.076, b) for t, _, b in flat]
    assert [k for _, k, _ in _run(ProgressWatch(CFG), down + still)] == [NO_PROGRESS]  # no gain: alert


def test_a_group_at_its_target_does_not_count_as_progress() -> None:
    # The supraspinatus past its target keeps gaining (it should not); the infraspinatus needs and is flat.
    series = [(0.1 * k, 0.05, 0.21 + 0.001 * k) for k in range(150)]
    assert [k for _, k, _ in _run(ProgressWatch(CFG), series)] == [NO_PROGRESS]


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError):
        ProgressConfig(window_s=0.0)
    with pytest.raises(ValueError):
        ProgressConfig(min_rise=-1.0)
