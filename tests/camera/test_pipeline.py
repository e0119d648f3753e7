"""The whole camera path (camera_pipeline.py) on synthetic Kinect-style recordings."""

import numpy as np
import pytest

from cuffguard.biomech.camera_pipeline import CameraConfig, check_joints, run, segment_lengths
from cuffguard.biomech.filters import FilterConfig
from cuffguard.biomech.segments import arm_params
from cuffguard.fatigue.strength import mathiassen_endurance_s, tmax_from_hold
from cuffguard.recordings.synthetic import Body, isometric_hold, pointing_protocol


def _closed_form_straight_arm(p, g=9.80655):
    return g * p.total_mass_kg * p.straight_arm_com_m()


@pytest.mark.parametrize("side", ["right", "left"])
def test_static_hold_torque_matches_closed_form(side):
    body = Body(upper_arm_m=0.31, forearm_m=0.25, hand_m=0.18)
    syn = isometric_hold(20.0, 50.0, body, side=side, elbow_flexion_deg=0.0)
    cfg = CameraConfig(side=side, sex="female", mass_kg=62.0, tmax_nm=40.0, held_kg=1.36)
    res = run(syn.recording.t, syn.recording.joints, cfg)
    p = arm_params("female", 62.0, 0.31, 0.25, 0.18, held_kg=1.36)
    assert np.allclose(res.torque.shoulder_torque_nm, _closed_form_straight_arm(p), rtol=1e-6)
    assert np.allclose(res.mvc_pct, 100 * res.torque.shoulder_torque_nm / 40.0)
    assert np.allclose(res.borg, 0.0875 * res.mf_pct)
    assert np.allclose(res.ma_pct + res.mr_pct + res.mf_pct, 100.0)


def test_segment_lengths_come_from_the_recording():
    syn = pointing_protocol(20.0, 50.0, body=Body(upper_arm_m=0.34, forearm_m=0.27, hand_m=0.2))
    assert segment_lengths("right", syn.recording.joints) == pytest.approx((0.34, 0.27, 0.2))


def test_heading_and_side_do_not_change_torque():
    syn = pointing_protocol(30.0, 50.0)
    cfg = CameraConfig(tmax_nm=60.0)
    base = run(syn.recording.t, syn.recording.joints, cfg)
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # subject turned about the vertical
    turned = {k: v @ rot.T for k, v in syn.recording.joints.items()}
    assert np.allclose(run(syn.recording.t, turned, cfg).torque.shoulder_torque_nm,
                       base.torque.shoulder_torque_nm, atol=1e-9)
    left = pointing_protocol(30.0, 50.0, side="left")
    res_left = run(left.recording.t, left.recording.joints, CameraConfig(side="left", tmax_nm=60.0))
    assert np.allclose(res_left.torque.shoulder_torque_nm, base.torque.shoulder_torque_nm, atol=1e-9)


def _lengths(**kw):
    return CameraConfig(tmax_nm=60.0, upper_arm_m=0.33, forearm_m=0.26, hand_m=0.19, **kw)


def test_noise_raw_reference_angles_versus_the_smoothing_options():
    # The reference computation differentiates raw angles: 5 mm joint noise biases T upwards. The
    # named options smooth the angles first (docs/validation.md has the figures).
    clean = pointing_protocol(60.0, 50.0)
    noisy = pointing_protocol(60.0, 50.0, noise_m=0.005, seed=4)
    err, bias = {}, {}
    for mode in ("reference", "smoothed", "zero_phase"):
        cfg = _lengths(filters=FilterConfig(mode=mode))
        ref = run(clean.recording.t, clean.recording.joints, cfg).torque.shoulder_torque_nm
        got = run(noisy.recording.t, noisy.recording.joints, cfg).torque.shoulder_torque_nm
        err[mode], bias[mode] = np.sqrt(np.mean((got - ref) ** 2)), got.mean() - ref.mean()
    assert bias["reference"] > 1.0  # N·m on a mean of about 12.6 N·m
    assert err["smoothed"] < 0.1 * err["reference"] and err["zero_phase"] < 0.1 * err["reference"]
    assert err["zero_phase"] < 0.5 and abs(bias["smoothed"]) < 0.2


@pytest.mark.parametrize("flex_deg", [0.0, 5.0])
def test_noisy_straight_arm_hold_with_smoothed_angles_stays_near_the_static_torque(flex_deg):
    # The elbow singularity: without the held q3 this case read 45 N·m mean / 219 N·m peaks.
    cfg = _lengths(held_kg=2.27, filters=FilterConfig(mode="smoothed"))
    clean = isometric_hold(30.0, 50.0, elbow_flexion_deg=flex_deg)
    noisy = isometric_hold(30.0, 50.0, elbow_flexion_deg=flex_deg, noise_m=0.005, seed=1)
    ref = run(clean.recording.t, clean.recording.joints, cfg).torque.shoulder_torque_nm
    got = run(noisy.recording.t, noisy.recording.joints, cfg).torque.shoulder_torque_nm
    assert np.sqrt(np.mean((got - ref) ** 2)) < 2.0
    assert got.max() < 1.3 * ref.max()


def test_strength_round_trip_from_a_synthetic_hold():
    # A hold at a known %MVC of a known T_max lasts Mathiassen's ET; Eq. 1 must give T_max back.
    body = Body()
    cfg = CameraConfig(held_kg=2.27, tmax_nm=1.0)
    p = arm_params("male", 75.0, body.upper_arm_m, body.forearm_m, body.hand_m, held_kg=2.27)
    true_tmax = 120.0
    t_hold = _closed_form_straight_arm(p)
    et = float(mathiassen_endurance_s(100 * t_hold / true_tmax))
    syn = isometric_hold(30.0, 50.0, body, elbow_flexion_deg=0.0)
    t_avg = run(syn.recording.t, syn.recording.joints, cfg).torque.shoulder_torque_nm.mean()
    assert tmax_from_hold(t_avg, et) == pytest.approx(true_tmax, rel=1e-6)


def test_missing_joint_and_bad_tmax():
    syn = pointing_protocol(2.0, 50.0)
    joints = dict(syn.recording.joints)
    del joints["SpineShoulder"], joints["WristRight"], joints["HandRight"]
    with pytest.raises(ValueError, match=r"SpineShoulder, HandRight|HandRight, SpineShoulder"):
        check_joints("right", joints)
    del joints["SpineMid"]
    with pytest.raises(ValueError, match="SpineMid"):
        check_joints(CameraConfig(frame_mode="trunk"), joints)
    with pytest.raises(ValueError, match="T_max"):
        run(syn.recording.t, syn.recording.joints, CameraConfig(tmax_nm=None))
