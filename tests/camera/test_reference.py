"""The default camera path pins the behaviour of Jang et al.'s reference implementation (CHI 2017 code
release), checked from first principles: hand-computed static torques with the fingertip hand
parameters, the causal 11-sample filter on q̇/q̈ only, per-frame Euler TCM, the left arm."""

import math

import numpy as np
import pytest

from cuffguard.biomech.arm4 import build_arm4
from cuffguard.biomech.camera_pipeline import CameraConfig, run, shoulder_torque_series
from cuffguard.biomech.skeleton_angles import arm_angles
from cuffguard.fatigue.tcm import EulerTCM, TCMParams, simulate_per_frame
from cuffguard.recordings.synthetic import Body, recording_from_angles

G_REF = 9.80655
L_UA, L_LA, L_H = 0.30, 0.25, 0.19
#: De Leva 1996 (Table 4) written out by hand: mass fraction, CoM fraction from the proximal end;
#: the hand to the fingertip (dactylion) as the reference implementation uses it.
HAND_BY_HAND = {
    "male": {"ua": (0.0271, 0.5772), "la": (0.0162, 0.4574), "h": (0.0061, 0.3624)},
    "female": {"ua": (0.0255, 0.5754), "la": (0.0138, 0.4559), "h": (0.0056, 0.3427)},
}
SS = np.array([0.0, 1.45, 2.5])  # SpineShoulder; the subject faces the camera: forward is −z


def _static(side: str, elbow_dir, hand_dir, n: int = 30) -> tuple[np.ndarray, dict]:
    """A still pose: the upper arm along ``elbow_dir``, the forearm (to the Hand) along ``hand_dir``."""
    s = "Right" if side == "right" else "Left"
    sh = SS + np.array([0.18 if side == "right" else -0.18, -0.03, 0.0])
    el = sh + L_UA * np.asarray(elbow_dir, float)
    hand = el + (L_LA + 0.5 * L_H) * np.asarray(hand_dir, float)
    pts = {"SpineShoulder": SS, f"Shoulder{s}": sh, f"Elbow{s}": el, f"Hand{s}": hand}
    t = np.arange(n) / 30.0
    return t, {k: np.tile(v, (n, 1)) for k, v in pts.items()}


def _cfg(side="right", sex="male", mass=75.0, held=0.0):
    return CameraConfig(side=side, sex=sex, mass_kg=mass, tmax_nm=50.0, upper_arm_m=L_UA, forearm_m=L_LA,
                        hand_m=L_H, held_kg=held)


CASES = [("male", 75.0, 0.0), ("female", 62.0, 0.0), ("male", 75.0, 2.27), ("female", 62.0, 1.36)]


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("sex,mass,held", CASES)
def test_straight_arm_forward_horizontal(side, sex, mass, held):
    f = HAND_BY_HAND[sex]
    m_ua, m_la, m_h = (mass * f[k][0] for k in ("ua", "la", "h"))
    moment = (m_ua * f["ua"][1] * L_UA + m_la * (L_UA + f["la"][1] * L_LA)
              + (m_h + held) * (L_UA + L_LA + f["h"][1] * L_H))
    t, joints = _static(side, (0, 0, -1), (0, 0, -1))
    res = run(t, joints, _cfg(side, sex, mass, held))
    assert res.torque.shoulder_torque_nm == pytest.approx(np.full(t.size, G_REF * moment), rel=1e-9)


def test_hand_computed_numbers_male_with_the_test_weight():
    # 75 kg, 0.30/0.25/0.19 m, 2.27 kg: 9.80655·(2.0325·0.17316 + 1.215·0.41435 + 2.7275·0.618856)
    # = 9.80655·(0.351948 + 0.503435 + 1.687930)
    t, joints = _static("right", (0, 0, -1), (0, 0, -1))
    torque = run(t, joints, _cfg(held=2.27)).torque.shoulder_torque_nm
    assert torque[0] == pytest.approx(24.9411, abs=1e-4)
    # De Leva's knuckle (MET3) hand CoM at 79 % of the same length would read 2.17 N·m (8.7 %) more
    met3 = run(t, joints, CameraConfig(tmax_nm=50.0, upper_arm_m=L_UA, forearm_m=L_LA, hand_m=L_H, held_kg=2.27,
                                       hand_to="met3")).torque.shoulder_torque_nm
    assert met3[0] - torque[0] == pytest.approx(9.80655 * 2.7275 * 0.19 * (0.79 - 0.3624), rel=1e-9)


@pytest.mark.parametrize("sex,mass,held", CASES)
def test_upper_arm_forward_forearm_up(sex, mass, held):
    # Forearm and hand straight above the elbow: their weight acts at the elbow, whatever the hand CoM.
    f = HAND_BY_HAND[sex]
    m_ua, m_la, m_h = (mass * f[k][0] for k in ("ua", "la", "h"))
    expected = G_REF * (m_ua * f["ua"][1] * L_UA + (m_la + m_h + held) * L_UA)
    t, joints = _static("right", (0, 0, -1), (0, 1, 0))
    res = run(t, joints, _cfg("right", sex, mass, held))
    assert res.torque.shoulder_torque_nm == pytest.approx(np.full(t.size, expected), rel=1e-9)


def test_hanging_arm_and_rested_states():
    t, joints = _static("left", (0, -1, 0), (0, -1, 0))
    res = run(t, joints, _cfg("left"))
    assert np.abs(res.torque.shoulder_torque_nm).max() < 1e-9
    assert np.allclose(res.mr_pct, 100.0) and np.allclose(res.mf_pct, 0.0)


def _swing(side="right", n=60, dt=1 / 30):
    """q1 = 0.3 + ½·α·t² (constant angular acceleration from rest), elbow bent 30°."""
    t = np.arange(n) * dt
    q = np.column_stack([0.3 + 0.5 * 2.0 * t**2, np.full(n, -0.1), np.full(n, 0.2), np.full(n, -math.pi / 2 + 0.5)])
    return t, recording_from_angles(t, q, Body(L_UA, L_LA, L_H), side=side)


def _raw_differences(t, q):
    v = np.zeros_like(q)
    v[1:] = (q[1:] - q[:-1]) / np.diff(t)[:, None]
    a = np.zeros_like(q)
    a[2:] = (v[2:] - v[1:-1]) / np.diff(t)[1:, None]
    return v, a


def test_causal_filter_on_derivatives_lags_five_frames_and_angles_are_raw():
    t, syn = _swing()
    tr = shoulder_torque_series(t, syn.recording.joints, _cfg())
    assert np.allclose(tr.q, syn.q, atol=1e-12)  # raw angles: the pose of the frame itself
    v, a = _raw_differences(t, syn.q)
    for k in range(t.size):  # causal 11-sample mean, sum / (k + 1) while it fills
        lo = max(0, k - 10)
        assert tr.qd[k] == pytest.approx(v[lo:k + 1].mean(axis=0), abs=1e-9)
        assert tr.qdd[k] == pytest.approx(a[lo:k + 1].mean(axis=0), abs=1e-9)
    # on a constant-acceleration swing the filtered velocity is the raw one 5 frames earlier
    assert np.allclose(tr.qd[12:, 0], v[7:-5, 0], rtol=1e-9)
    assert np.allclose(tr.qdd[13:, 0], 2.0, rtol=1e-6)
    # gravity from the current pose, inertia from the filtered derivatives; T itself unfiltered
    arm = build_arm4(tr.arm)
    for k in (3, 20, 59):
        tau = arm.rnea(syn.q[k], tr.qd[k], tr.qdd[k], [G_REF, 0.0, 0.0])
        assert tr.tau[k] == pytest.approx(tau, abs=1e-9)
        assert tr.shoulder_torque_nm[k] == pytest.approx(np.linalg.norm(tau[:3]), rel=1e-12)


def test_left_swing_mirrors_the_right():
    t, right = _swing("right")
    _, left = _swing("left")
    tr_r = shoulder_torque_series(t, right.recording.joints, _cfg("right"))
    tr_l = shoulder_torque_series(t, left.recording.joints, _cfg("left"))
    assert np.allclose(tr_l.q, tr_r.q, atol=1e-12)
    assert np.allclose(tr_l.shoulder_torque_nm, tr_r.shoulder_torque_nm, atol=1e-9)


def test_ik_angles_independently():
    # The frame-0 vectors of the swing give back its angles through the closed-form inverse.
    _, syn = _swing(n=5)
    j = syn.recording.joints
    x0, y0, z0 = np.array([0, -1.0, 0]), np.array([0, 0, -1.0]), np.array([1.0, 0, 0])
    basis = np.stack([x0, y0, z0])
    u = (j["ElbowRight"] - j["ShoulderRight"]) @ basis.T
    f = (j["HandRight"] - j["ElbowRight"]) @ basis.T
    assert np.allclose(arm_angles(u, f), syn.q, atol=1e-12)


P = TCMParams()  # Jang: F = 0.0146, R = 0.0022, L_D = L_R = 10


def test_euler_tcm_by_hand_on_irregular_steps():
    t = [0.0, 0.033, 0.083, 0.103, 0.183]
    tl = [20.0, 20.0, 20.0, 20.0, 0.0]
    out = simulate_per_frame(t, tl, P)
    assert out[0] == pytest.approx([0, 100, 0]) and out[1] == pytest.approx([0, 100, 0])  # from the 3rd frame
    # frame 2, dt = 0.05: C = L_D·(TL − M_A) = 200 → M_A = 10, M_R = 90
    assert out[2] == pytest.approx([10.0, 90.0, 0.0], abs=1e-12)
    # frame 3, dt = 0.02: C = 10·(20 − 10) = 100
    ma3 = 10 + 0.02 * (100 - 0.0146 * 10)
    mr3 = 90 + 0.02 * (-100)
    mf3 = 0.02 * (0.0146 * 10)
    assert out[3] == pytest.approx([ma3, mr3, mf3], abs=1e-12)
    # frame 4, dt = 0.08, rest: M_A ≥ TL → C = L_R·(0 − M_A)
    c = 10 * (0 - ma3)
    expected = [ma3 + 0.08 * (c - 0.0146 * ma3), mr3 + 0.08 * (-c + 0.0022 * mf3),
                mf3 + 0.08 * (0.0146 * ma3 - 0.0022 * mf3)]
    assert out[4] == pytest.approx(expected, abs=1e-12)
    assert out.sum(axis=1) == pytest.approx(np.full(5, 100.0), abs=1e-9)


def test_euler_tcm_saturated_branch_and_streaming_equality():
    # M_R ≤ TL − M_A: C = L_D·M_R, exactly as printed.
    model = EulerTCM(P)
    model.ma, model.mr, model.mf = 10.0, 5.0, 85.0
    model.frames, model._t_prev = 2, 0.0
    assert model.step(0.01, 50.0) == pytest.approx((10 + 0.01 * (10 * 5 - 0.0146 * 10), 5 + 0.01 * (-50 + 0.0022 * 85),
                                                    85 + 0.01 * (0.0146 * 10 - 0.0022 * 85)))
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.005, 0.09, 300))
    tl = rng.uniform(0, 60, 300)
    stream = EulerTCM(P)
    assert np.array([stream.step(a, b) for a, b in zip(t, tl, strict=True)]) == pytest.approx(
        simulate_per_frame(t, tl, P), abs=0.0)
    with pytest.raises(ValueError, match="increasing"):
        stream.step(t[-1], 10.0)
