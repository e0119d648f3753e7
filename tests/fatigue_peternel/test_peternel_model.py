"""Peternel fatigue model (thesis Eq. 1, Table II) and muscle-group fatigue."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.fatigue.muscle_groups import group_fatigue, thesis_params
from cuffguard.fatigue.peternel import PeternelParams, capacity, rate, step, time_to_reach
from cuffguard.muscles.groups import PROTECTED_GROUPS

P = PeternelParams.from_max_force([1000.0, 550.0], slowdown=1.0)


def test_capacity_is_ten_seconds_to_0993() -> None:
    c = capacity(1000.0)
    assert c == pytest.approx(-1000.0 * 10.0 / math.log(1 - 0.993))
    # Holding F_max for 10 s with k = 1 from rest reaches V = 0.993 (Appendix C's definition).
    p = PeternelParams.from_max_force([1000.0], slowdown=1.0)
    assert step(0.0, 1000.0, 10.0, p)[0] == pytest.approx(0.993)


@given(v0=st.floats(0, 1), f=st.floats(0, 1000), t=st.floats(0, 500))
@settings(max_examples=60, deadline=None)
def test_step_matches_closed_form_at_constant_force(v0: float, f: float, t: float) -> None:
    p = PeternelParams.from_max_force([1000.0], slowdown=0.1)
    got = step(v0, f, t, p)[0]
    c = p.capacity_ns[0]
    loading = f >= p.threshold_n[0]
    want = 1 - (1 - v0) * math.exp(-0.1 * f * t / c) if loading else v0 * math.exp(-0.1 * 0.5 * t / c)
    assert got == pytest.approx(want, abs=1e-12)
    assert 0.0 <= got <= 1.0


@given(v0=st.floats(0, 0.99), f=st.floats(0, 1500), dt=st.floats(1e-3, 5))
@settings(max_examples=60, deadline=None)
def test_two_half_steps_equal_one_step_and_rate_is_the_derivative(v0: float, f: float, dt: float) -> None:
    p = PeternelParams.from_max_force([1000.0])
    one = step(v0, f, dt, p)
    two = step(step(v0, f, dt / 2, p), f, dt / 2, p)
    assert one == pytest.approx(two, abs=1e-12)
    h = 1e-4
    numeric = (step(v0, f, h, p) - v0) / h
    assert numeric == pytest.approx(rate(v0, f, p), rel=1e-3, abs=1e-9)


def test_time_to_reach_inverts_step() -> None:
    t = time_to_reach(0.1, 0.5, 400.0, P)[0]
    assert step(0.1, 400.0, t, P)[0] == pytest.approx(0.5)
    assert time_to_reach(0.1, 0.5, 10.0, P)[0] == math.inf  # below threshold: recovers, never loads


def test_negative_dt_rejected() -> None:
    with pytest.raises(ValueError):
        step(0.0, 100.0, -1.0, P)


def test_thesis_params_match_table_ii() -> None:
    p = thesis_params()
    names = [b for g in PROTECTED_GROUPS.values() for b in g]
    # The bundles Table II names keep its values; the others their own model F_max (issue 12).
    f = np.array([{"Infraspinatus_S": 1000.0, "Supraspinatus_A": 550.0, "Infraspinatus_I": 1037.4,
                   "Supraspinatus_P": 326.2}[n] for n in names])
    assert np.allclose(p.capacity_ns, -f * 10 / math.log(1 - 0.993))
    assert np.allclose(p.threshold_n, 0.1 * f)
    assert (p.recovery_n, p.slowdown, p.sample_time_s) == (0.5, 0.1, pytest.approx(1 / 3))
    with pytest.raises(ValueError, match="TeresMinor"):
        thesis_params(names=["TeresMinor"])
    assert thesis_params(names=["TeresMinor"], f_max_n={"TeresMinor": 200.0}).threshold_n[0] == 20.0


def test_model_f_max_constants_are_the_tables() -> None:
    from cuffguard.fatigue.muscle_groups import MODEL_F_MAX_N
    from cuffguard.modeltools.table_io import load_table

    t = load_table()
    for name, f in MODEL_F_MAX_N.items():
        assert t.f_max_n[t.names.index(name)] == pytest.approx(f, abs=0.05)


def test_group_fatigue_is_most_fatigued_bundle() -> None:
    names = ["Infraspinatus_I", "Other", "Infraspinatus_S", "Supraspinatus_P", "Supraspinatus_A"]
    v = np.array([0.2, 0.9, 0.4, 0.1, 0.05])
    assert group_fatigue(v, names) == {"infraspinatus": 0.4, "supraspinatus": 0.1}
    assert group_fatigue(v, names, reduce="mean")["infraspinatus"] == pytest.approx(0.3)
    with pytest.raises(ValueError):
        group_fatigue(v, [*names[:4], "x"])
    with pytest.raises(ValueError):
        group_fatigue(v, names, reduce="median")
