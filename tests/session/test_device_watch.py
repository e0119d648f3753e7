"""The device-loss rule itself (pure): lost at once, back after BACK_S of regular samples."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.session.device_watch import BACK_S, LOST_S, DeviceWatch


def _lose(w: DeviceWatch, now: float = 10.0, alive: bool = True) -> None:
    assert w.update(alive, LOST_S + 0.01, now) == "lost" and not w.online


def test_fresh_samples_keep_it_online() -> None:
    w = DeviceWatch()
    assert w.update(True, 0.0, 1.0) is None and w.update(True, LOST_S, 2.0) is None and w.online
    assert not w.needs_grace(True, 0.01) and w.needs_grace(True, LOST_S + 0.01)
    assert not w.needs_grace(False, 0.01), "a vanished token needs no grace"


def test_back_only_after_back_s_of_regular_samples() -> None:
    w = DeviceWatch()
    _lose(w)
    assert w.update(True, 0.01, 10.5) is None
    assert w.update(True, LOST_S + 0.1, 10.9) is None  # a gap restarts the count
    assert w.update(True, 0.01, 11.0) is None
    assert w.update(True, 0.01, 11.0 + BACK_S - 0.01) is None
    assert w.update(True, 0.01, 11.0 + BACK_S) == "back" and w.online


@given(st.lists(st.tuples(st.booleans(), st.floats(0.0, 3.0), st.floats(0.0, 0.5)), max_size=60))
@settings(max_examples=200, deadline=None)
def test_changes_alternate_and_back_needs_back_s_of_fresh_samples(steps) -> None:
    w, now, last, fresh_since = DeviceWatch(), 0.0, "back", None
    for alive, age, dt in steps:
        now += dt
        fresh = alive and age <= LOST_S
        fresh_since = (fresh_since if fresh_since is not None else now) if fresh else None
        change = w.update(alive, age, now)
        if change is not None:
            assert change != last, "lost and back alternate"
            last = change
        if change == "lost":
            assert not fresh
        if change == "back":
            assert fresh_since is not None and now - fresh_since >= BACK_S
        assert w.online == (last == "back")
