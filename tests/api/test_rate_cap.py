"""The live streams' rate cap: at most n sends in any one-second window, and no wait below it."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.api.routes._live import BURST_HEADROOM, MAX_RATE_HZ, RateCap


def test_a_late_frame_does_not_hold_back_the_frames_after_it() -> None:
    """The runner's 30 Hz frames, every 7th one 12 ms late: an even 1/30 s spacing would delay every
    later frame by the lateness for ever; the stream's cap (with its burst headroom) delays none."""
    cap, delays = RateCap(MAX_RATE_HZ * BURST_HEADROOM), []
    for k in range(300):
        t = k / 30.0 + (0.012 if k % 7 == 3 else 0.0)
        wait = cap.wait_s(t)
        delays.append(wait)
        cap.record(t + wait)
    assert max(delays) == 0.0


@given(st.lists(st.floats(0.0, 0.2), min_size=1, max_size=200))
@settings(max_examples=200, deadline=None)
def test_no_one_second_window_holds_more_than_n_sends(gaps) -> None:
    cap, now, sent = RateCap(30), 0.0, []
    for gap in gaps:
        now += gap
        now += cap.wait_s(now)  # the stream sleeps this long, then sends
        cap.record(now)
        sent.append(now)
    for i, t in enumerate(sent):
        assert sum(1 for u in sent[i:] if u < t + 1.0 - 1e-9) <= 30
