"""The board search's shortcut: a candidate it skips before ``finish`` could never have been played."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cuffguard.control.balancer import BalancerConfig, finish
from cuffguard.control.board_search import _labelled, _may_play, playable
from cuffguard.control.predictive_config import PredictiveConfig

SHAPE = (3, 6, 7)


@settings(max_examples=300, deadline=None)
@given(arrays(np.bool_, SHAPE), st.integers(1, 14), st.booleans(), st.booleans(),
       st.tuples(st.integers(0, SHAPE[0] - 1), st.integers(0, SHAPE[1] - 1), st.integers(0, SHAPE[2] - 1)),
       st.booleans())
def test_a_skipped_candidate_would_not_have_been_playable(mask, min_cells, nearest, largest, anchor, anchored) -> None:
    cfg = PredictiveConfig(min_cells=min_cells)
    base = BalancerConfig(largest_region=largest)
    labels = _labelled(mask, None, largest)
    values = np.random.default_rng(0).random(SHAPE)
    out = finish(mask, values, base, anchor if anchored else None, min_cells, nearest, labels, mode="rest_other",
                 needs="a", ratio=1.0, threshold=0.0, widened=0, levels={}, game_over=False)
    for need in (min_cells, min_cells + 3):  # the rest board's bound and a larger one (the ratio band's)
        if not _may_play(mask, labels, need):
            assert not playable(out, cfg, need)
    # and it is not a blanket refusal: a board with a big enough region is tried
    if largest and min_cells <= mask.sum(axis=(1, 2)).max(initial=0) and playable(out, cfg, min_cells):
        assert _may_play(mask, labels, min_cells)
