"""The strength-test state machine (session/strength_test.py) on synthetic holds with a known T_max."""

import re

import numpy as np
import pytest

from cuffguard.biomech.camera_pipeline import CameraConfig
from cuffguard.fatigue.strength import mathiassen_endurance_s
from cuffguard.recordings.synthetic import Body, recording_from_angles
from cuffguard.session.strength_test import StrengthTest

BODY = Body()
RATE = 30.0


def _config(held=2.27):
    return CameraConfig(side="right", sex="male", mass_kg=75.0, tmax_nm=100.0, upper_arm_m=BODY.upper_arm_m,
                        forearm_m=BODY.forearm_m, hand_m=BODY.hand_m, held_kg=held)


def hold_frames(hold_s, pre_s=2.0, post_s=3.0, elevation_deg=90.0, noise_m=0.002, seed=0, sag_to_deg=None):
    """Arm hanging for pre_s, raised over 1 s, held at elevation_deg for hold_s (sagging to sag_to_deg
    over 1 s after 2 s of it, if given), dropped over 0.5 s."""
    t = np.arange(0.0, pre_s + 1.0 + hold_s + 0.5 + post_s, 1.0 / RATE)
    up = np.deg2rad(elevation_deg)
    if sag_to_deg is not None:
        up = up + np.deg2rad(sag_to_deg - elevation_deg) * np.clip(t - (pre_s + 3.0), 0, 1)
    raise_ = np.clip((t - pre_s) / 1.0, 0, 1)
    drop = np.clip((t - (pre_s + 1.0 + hold_s)) / 0.5, 0, 1)
    q0 = up * raise_ * (1 - drop)
    q = np.column_stack([q0, np.zeros_like(t), np.zeros_like(t), np.full_like(t, np.deg2rad(5.0) - np.pi / 2)])
    rec = recording_from_angles(t, q, BODY, "right", noise_m, seed).recording
    return t, [{k: v[i] for k, v in rec.joints.items()} for i in range(t.size)], pre_s + 1.0


def _run(test, t, frames):
    for ti, f in zip(t, frames, strict=True):
        test.step(f, float(ti))
    return test


def _hold_torque():
    """Shoulder torque of the static horizontal posture with the weight (noise-free frames) [N·m]."""
    t, frames, _ = hold_frames(20.0, noise_m=0.0)
    return float(np.median(_run(StrengthTest(_config()), t, frames).result["evidence_torque_nm"]))


def test_recovers_known_tmax():
    t_avg = _hold_torque()
    tmax_true = t_avg / 0.40  # the hold is at 40 %MVC for this person
    et = float(mathiassen_endurance_s(40.0))  # Mathiassen: ≈ 50 s
    t, frames, _ = hold_frames(et)
    test = _run(StrengthTest(_config()), t, frames)
    assert test.phase == "done", test.reason
    r = test.result
    assert r["endurance_s"] == pytest.approx(et, abs=0.5)
    # 2 mm joint noise biases |τ| up by ~1.5 %; the raise/drop edges inside the ±15° band pull it down
    assert r["tmax_nm"] == pytest.approx(tmax_true, rel=0.03)
    assert abs(r["mean_deviation_deg"]) < 3.0 and r["end"] == "the arm dropped"
    assert len(r["evidence_t_s"]) == len(r["evidence_torque_nm"]) > 100


def test_refuses_short_hold_and_says_how_long():
    t, frames, _ = hold_frames(4.0)
    test = _run(StrengthTest(_config()), t, frames)
    assert test.phase == "refused" and "hold too short: 4." in test.reason and "10 s" in test.reason


def test_refuses_arm_not_horizontal_with_degrees():
    t, frames, _ = hold_frames(20.0, elevation_deg=60.0)  # ~28° below (5° elbow flexion): never starts
    test = _run(StrengthTest(_config()), t[:-150], frames[:-150])
    assert test.phase == "waiting"
    assert test.stop() == "refused"
    assert re.search(r"arm not horizontal: it came at best 2[5-9]° below horizontal", test.reason), test.reason
    # starts horizontal, then sags 25° low (inside the 30° drop limit): the mean is beyond ±15°
    t, frames, _ = hold_frames(30.0, sag_to_deg=65.0)
    test = _run(StrengthTest(_config()), t, frames)
    assert test.phase == "refused", test.result
    assert re.search(r"arm not horizontal: on average 2\d\.\d° below horizontal during the hold", test.reason)


def test_refuses_tracking_lost_and_marks_frames():
    t, frames, start = hold_frames(30.0)
    test = StrengthTest(_config())
    for ti, f in zip(t, frames, strict=True):
        if start + 10.0 < ti < start + 11.5:
            f = {k: v for k, v in f.items() if k != "ElbowRight"}  # the tracker lost the elbow
        test.step(f, float(ti))
        if test.phase == "refused":
            break
    assert test.phase == "refused" and "tracking lost for 1." in test.reason
    assert test.skipped > 25 and test.result is None


def test_clinician_stop_ends_hold_now():
    t, frames, start = hold_frames(40.0)
    test = StrengthTest(_config())
    for ti, f in zip(t, frames, strict=True):
        if ti > start + 25.0:
            break
        test.step(f, float(ti))
    assert test.phase == "holding" and test.stop() == "done"
    r = test.result  # the hold starts when the rising arm enters the ±15° band, ~0.2 s early
    assert r["endurance_s"] == pytest.approx(25.0, abs=0.4) and r["end"] == "stopped by the clinician"
