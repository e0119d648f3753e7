"""Property tests: the patient validation models and the login rate limiter."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pydantic import ValidationError

from cuffguard.api.routes.patients import MASS_KG, SEGMENT_M, TMAX_NM, PatientIn, PatientPatch, ShareIn
from cuffguard.api.security import LoginRateLimiter

FLOAT_FIELDS = {"mass_kg": MASS_KG, "upper_arm_m": SEGMENT_M, "forearm_m": SEGMENT_M, "hand_m": SEGMENT_M,
                "tmax_nm": TMAX_NM}


def _in(lo_hi: tuple[float, float]) -> st.SearchStrategy[float]:
    return st.floats(min_value=lo_hi[0], max_value=lo_hi[1], allow_nan=False)


valid_patients = st.fixed_dictionaries(
    {"code": st.from_regex(r"\A[A-Za-z0-9][A-Za-z0-9._-]{0,20}\Z"), "side": st.sampled_from(["left", "right"]),
     "sex": st.sampled_from(["male", "female"]), **{k: _in(v) for k, v in FLOAT_FIELDS.items()}},
    optional={"display_name": st.none() | st.text(max_size=50), "notes": st.text(max_size=100)})


def _out_of(lo_hi: tuple[float, float]) -> st.SearchStrategy[float]:
    lo, hi = lo_hi
    return (st.floats(max_value=lo, exclude_max=True) | st.floats(min_value=hi, exclude_min=True)
            | st.sampled_from([math.nan, math.inf, -math.inf]))


@given(valid_patients)
def test_every_in_range_patient_is_accepted_unchanged(body: dict) -> None:
    model = PatientIn.model_validate(body)
    assert {k: getattr(model, k) for k in body} == body


@given(valid_patients, st.sampled_from(sorted(FLOAT_FIELDS)), st.data())
def test_an_out_of_range_value_is_refused_naming_its_field(body: dict, name: str, data) -> None:
    bad = data.draw(_out_of(FLOAT_FIELDS[name]))
    with pytest.raises(ValidationError) as info:
        PatientIn.model_validate({**body, name: bad})
    assert [e["loc"][0] for e in info.value.errors()] == [name]


@given(valid_patients, st.sampled_from(["code", "side", "sex", "mass_kg"]))
def test_a_missing_required_field_is_named(body: dict, name: str) -> None:
    body = {k: v for k, v in body.items() if k != name}
    with pytest.raises(ValidationError) as info:
        PatientIn.model_validate(body)
    assert info.value.errors()[0]["loc"] == (name,)


bad_codes = st.one_of(
    st.tuples(st.text(max_size=10), st.sampled_from([" ", "/", "ä", "\n", "'", ";"]), st.text(max_size=10))
    .map("".join),
    st.sampled_from(["-", "_", "."]).flatmap(lambda c: st.from_regex(r"\A[A-Za-z0-9]{0,8}\Z").map(c.__add__)),
    st.just(""), st.just("P" * 65), st.just("P-1\n"))


@given(bad_codes)
def test_codes_with_spaces_or_odd_characters_are_refused(code: str) -> None:
    with pytest.raises(ValidationError) as info:
        PatientIn.model_validate({"code": code, "side": "left", "sex": "male", "mass_kg": 70.0,
                                  "upper_arm_m": 0.3, "forearm_m": 0.25, "hand_m": 0.19})
    assert info.value.errors()[0]["loc"] == ("code",)


@given(st.sampled_from(["code", "side", "sex", "mass_kg", "upper_arm_m", "forearm_m", "hand_m", "notes"]))
def test_patch_refuses_null_for_required_fields_but_allows_clearing_optional_ones(name: str) -> None:
    with pytest.raises(ValidationError) as info:
        PatientPatch.model_validate({name: None})
    assert info.value.errors()[0]["loc"] == (name,)
    assert PatientPatch.model_validate({"tmax_nm": None, "display_name": None}).changes() == {
        "tmax_nm": None, "display_name": None}


def test_patch_needs_a_field_and_refuses_unknown_ones_and_strings_for_numbers() -> None:
    for body in ({}, {"weight": 70}, {"mass_kg": "70"}, {"mass_kg": True}):
        with pytest.raises(ValidationError):
            PatientPatch.model_validate(body)


def test_share_takes_exactly_one_of_user_id_or_email() -> None:
    assert ShareIn.model_validate({"user_id": 3}).user_id == 3
    assert ShareIn.model_validate({"email": "b@clinic.test"}).email == "b@clinic.test"
    for body in ({}, {"user_id": 3, "email": "b@clinic.test"}):
        with pytest.raises(ValidationError):
            ShareIn.model_validate(body)


@given(st.lists(st.floats(min_value=0.0, max_value=300.0), max_size=30), st.floats(min_value=0.0, max_value=400.0))
# Asked at the instant of the fifth failure: t + 60 − t rounds to just above 60 for this t.
@example([245.23115873574645] * 5, 245.23115873574645)
def test_rate_limiter_blocks_exactly_when_the_window_holds_the_limit(failures: list[float], now: float) -> None:
    failures = sorted(failures)
    limiter = LoginRateLimiter(limit=5, window_s=60.0)
    for t in failures:
        limiter.failed(["email:x", "client:y"], now=t)
    recent = [t for t in failures if now - 60.0 < t <= now]
    past = [t for t in failures if t <= now]
    retry = limiter.retry_after(["email:x"], now=now)
    if len(past) == len(failures):  # the question is asked after every failure (as the server does)
        assert (retry is not None) == (len(recent) >= 5)
        if retry is not None:
            assert 1 <= retry <= 60
            assert limiter.retry_after(["email:x"], now=now + retry) is None, "Retry-After is enough"
    assert limiter.retry_after(["email:other"], now=now) is None
