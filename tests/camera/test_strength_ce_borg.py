"""T_max (strength.py), Consumed Endurance (consumed_endurance.py) and the Borg maps (borg.py)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cuffguard.biomech.segments import arm_params
from cuffguard.fatigue.borg import borg_from_ce, borg_from_mf, mf_from_borg
from cuffguard.fatigue.consumed_endurance import consumed_endurance, rohmert_endurance_s
from cuffguard.fatigue.strength import (
    MATHIASSEN_A_MIN,
    hold_mean_torque,
    mathiassen_endurance_s,
    tmax_direct,
    tmax_from_hold,
)


@given(st.floats(1.0, 100.0), st.floats(2.0, 60.0))
def test_tmax_round_trip_through_mathiassen(tmax, mvc):
    t_avg = tmax * mvc / 100.0
    et_s = float(mathiassen_endurance_s(mvc))
    assert tmax_from_hold(t_avg, et_s) == pytest.approx(tmax, rel=1e-9)


def test_endurance_time_is_in_minutes():
    # Mathiassen: 40.609 min at 0 %MVC, so a 5-minute hold at T_avg = 10 N·m means ≈ 21.6 %MVC.
    assert float(mathiassen_endurance_s(0.0)) == pytest.approx(40.609 * 60)
    tmax = tmax_from_hold(10.0, 300.0)
    assert 100 * 10.0 / tmax == pytest.approx(math.log(40.609 / 5.0) / 0.097, rel=1e-9)


@pytest.mark.parametrize("tavg,et", [(10.0, MATHIASSEN_A_MIN * 60), (10.0, 0.0), (0.0, 100.0), (10.0, math.inf)])
def test_tmax_from_hold_rejects_impossible_input(tavg, et):
    with pytest.raises(ValueError):
        tmax_from_hold(tavg, et)


def test_tmax_direct_closed_form():
    p = arm_params("female", 60.0, 0.30, 0.24, 0.17)
    ua, la, hd = p.upper_arm, p.forearm, p.hand
    m = ua.mass_kg + la.mass_kg + hd.mass_kg
    c = (ua.mass_kg * ua.com_from_proximal_m + la.mass_kg * (0.30 + la.com_from_proximal_m)
         + hd.mass_kg * (0.54 + hd.com_from_proximal_m)) / m
    assert tmax_direct(80.0, p) == pytest.approx(m * 9.81 * c + 80.0 * 0.54)
    with pytest.raises(ValueError):
        tmax_direct(-1.0, p)


def test_hold_mean_torque():
    t = np.linspace(0, 10, 101)
    assert hold_mean_torque(t, 2 * t) == pytest.approx(10.0)
    assert hold_mean_torque(t, 2 * t, 0.0, 5.0) == pytest.approx(5.0)


def test_direct_tmax_ignores_a_held_weight():
    bare = arm_params("male", 75.0, 0.3, 0.25, 0.19)
    held = arm_params("male", 75.0, 0.3, 0.25, 0.19, held_kg=2.27)
    assert tmax_direct(50.0, held) == pytest.approx(tmax_direct(50.0, bare), rel=1e-12)


def test_no_population_tmax_default():
    import cuffguard.fatigue.strength as strength

    # The only population figures at hand were measured with the arm hanging: none is offered.
    assert not hasattr(strength, "population_tmax") and not hasattr(strength, "POPULATION_TMAX_NM")


@given(st.floats(0.0, 15.0))
def test_ce_is_zero_at_or_below_15_percent(mvc):
    t = np.linspace(0, 100, 11)
    assert np.all(consumed_endurance(t, np.full(11, mvc)) == 0.0)
    assert np.all(np.isinf(rohmert_endurance_s(mvc)))


def test_ce_value_above_threshold_and_modes():
    t = np.linspace(0, 60, 61)
    ce = consumed_endurance(t, np.full(61, 30.0))
    et = 1236.5 / 15.0**0.618 - 72.5
    assert ce[-1] == pytest.approx(100 * 60 / et)
    assert ce[0] == 0.0
    mvc = np.where(t < 30, 40.0, 0.0)
    inst = consumed_endurance(t, mvc)
    mean = consumed_endurance(t, mvc, "running_mean")
    assert inst[-1] == 0.0 and mean[-1] > 0.0  # rest zeroes the instantaneous CE only
    assert np.isfinite(consumed_endurance(t, np.full(61, 150.0))).all()  # clipped to 100 %MVC
    with pytest.raises(ValueError):
        consumed_endurance(t, mvc, "bogus")


def test_borg_maps():
    assert borg_from_mf(100.0) == pytest.approx(8.75)
    assert mf_from_borg(borg_from_mf(37.0)) == pytest.approx(37.0)
    assert borg_from_ce(50.0) == pytest.approx(5.0)
