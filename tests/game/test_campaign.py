"""Simulated games: determinism with a seed, a short game reaches both targets, both versions run."""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.game.campaign import CampaignConfig, run_campaign
from cuffguard.game.rules import GameConfig
from tests.game.conftest import standin_forces

SHORT = {"infraspinatus": 0.08, "supraspinatus": 0.08}


def _truth(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    # The stand-in field, 20 % stronger while moving: the balancer's static grid is not the truth.
    return standin_forces(q[None])[0, :4] * (1.0 + 0.2 * float(np.linalg.norm(qd)))


def _cfg(**kw) -> CampaignConfig:
    return CampaignConfig(game=GameConfig(max_duration_s=300.0), **kw)


@pytest.mark.parametrize("balancer", ["thesis", "predictive"])
def test_short_controller_game_reaches_both_targets(coarse_grid, params, balancer: str) -> None:
    r = run_campaign(3, SHORT, coarse_grid, params, _truth, _cfg(balancer=balancer))
    assert r.reason == "completed"
    assert all(o >= 0 for o in r.group_overshoot.values())
    assert abs(r.overshoot) < 0.05 and 0 < r.duration_s < 300


def test_same_seed_same_game_other_seed_other_game(coarse_grid, params) -> None:
    a = run_campaign(7, SHORT, coarse_grid, params, _truth, _cfg(record=True))
    b = run_campaign(7, SHORT, coarse_grid, params, _truth, _cfg(record=True))
    c = run_campaign(8, SHORT, coarse_grid, params, _truth, _cfg(record=True))
    assert a.overshoot == b.overshoot and a.duration_s == b.duration_s and a.score == b.score
    assert np.array_equal(a.trace, b.trace)
    assert (a.duration_s, a.score) != (c.duration_s, c.score)


def test_baseline_version_plays_to_the_end(coarse_grid, params) -> None:
    r = run_campaign(1, SHORT, coarse_grid, params, _truth, _cfg(version="baseline"))
    assert r.reason in ("completed", "safety_stop") and r.balancer == "none"
    assert r.bad_fraction == 0.0  # no black areas in the baseline


def test_bad_campaign_config_raises() -> None:
    with pytest.raises(ValueError, match="balancer"):
        CampaignConfig(balancer="pid")


def test_a_pipeline_subclass_sees_every_balancer_update_and_changes_nothing(coarse_grid, params) -> None:
    from cuffguard.game.pipeline import Pipeline

    seen: list[float] = []

    class Counting(Pipeline):  # what `bench balancer --games` does to time the updates
        def balance(self, q, t_s: float, force: bool = False) -> bool:
            updated = super().balance(q, t_s, force)
            if updated:
                seen.append(t_s)
            return updated

    plain = run_campaign(7, SHORT, coarse_grid, params, _truth, _cfg())
    counted = run_campaign(7, SHORT, coarse_grid, params, _truth, _cfg(), pipeline=Counting)
    assert (counted.overshoot, counted.duration_s, counted.score) == (plain.overshoot, plain.duration_s, plain.score)
    # One update per fatigue sample (1/3 s) over the whole game.
    assert len(seen) == pytest.approx(plain.duration_s * 3, abs=2)
    assert seen == sorted(seen)
