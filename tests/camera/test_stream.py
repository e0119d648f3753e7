"""The live camera path (camera_stream.py) gives the offline pipeline's numbers frame for frame."""

import numpy as np
import pytest

from cuffguard.biomech.camera_pipeline import CameraConfig, run, usable_frames
from cuffguard.biomech.camera_stream import CameraStream, frame_joints
from cuffguard.biomech.filters import FilterConfig
from cuffguard.fatigue.consumed_endurance import ce_per_period
from cuffguard.recordings.synthetic import pointing_protocol

COLUMNS = ("shoulder_torque_nm", "mvc_pct", "ma_pct", "mr_pct", "mf_pct", "borg", "ce_pct")


def _recording(side="right"):
    """40 s of pointing at ~30 Hz with jittered, irregular steps, 3 mm noise, a NaN and a collapsed frame."""
    syn = pointing_protocol(40.0, 30.0, side=side, noise_m=0.003, seed=3)
    rng = np.random.default_rng(8)
    t = syn.recording.t + rng.uniform(-0.005, 0.005, syn.recording.t.size)
    t[200:] += 0.2  # a 200 ms gap (dropped frames)
    joints = {k: v.copy() for k, v in syn.recording.joints.items()}
    s = side.capitalize()
    joints[f"Elbow{s}"][50] = np.nan
    joints[f"Hand{s}"][90] = joints[f"Elbow{s}"][90]
    return t, joints


def _offline(t, joints, cfg):
    good = usable_frames(cfg, joints)
    return good, run(t[good], {k: v[good] for k, v in joints.items()}, cfg)


@pytest.mark.parametrize("side,mode,frame", [("right", "reference", "reference"), ("left", "reference", "reference"),
                                             ("right", "smoothed", "reference"), ("left", "smoothed", "trunk")])
def test_stream_equals_offline(side, mode, frame):
    cfg = CameraConfig(side=side, tmax_nm=45.0, upper_arm_m=0.33, forearm_m=0.26, hand_m=0.19,
                       filters=FilterConfig(mode=mode), frame_mode=frame)
    t, joints = _recording(side)
    good, off = _offline(t, joints, cfg)
    assert (~good).sum() == 2
    stream = CameraStream(cfg)
    samples = [stream.step({k: v[i] for k, v in joints.items()}, t[i]) for i in range(t.size)]
    assert [s is None for s in samples] == list(~good)
    got = {c: np.array([getattr(s, c) for s in samples if s is not None]) for c in COLUMNS}
    want = {"shoulder_torque_nm": off.torque.shoulder_torque_nm, "mvc_pct": off.mvc_pct, "ma_pct": off.ma_pct,
            "mr_pct": off.mr_pct, "mf_pct": off.mf_pct, "borg": off.borg, "ce_pct": off.ce_pct}
    for c in COLUMNS:
        assert got[c] == pytest.approx(want[c], rel=1e-9, abs=1e-9), c
    assert off.mf_pct[-1] > 1.0  # a non-trivial fatigue trajectory was compared
    assert stream.frames_used == good.sum() and stream.frames_skipped == 2


def test_rating_period_ce_and_session_fields():
    cfg = CameraConfig(tmax_nm=30.0, upper_arm_m=0.33, forearm_m=0.26, hand_m=0.19)
    syn = pointing_protocol(60.0, 30.0)
    t, joints = syn.recording.t, syn.recording.joints
    stream = CameraStream(cfg)
    ratings = [20.0, 40.0]
    periods, sample = [], None
    for i in range(t.size):
        sample = stream.step({k: v[i] for k, v in joints.items()}, t[i])
        if ratings and (i + 1 == t.size or t[i + 1] > ratings[0]):  # the last frame up to a rating
            periods.append(stream.rating_period_ce())
            ratings.pop(0)
    periods.append(stream.rating_period_ce())  # the end of the recording closes the last period
    off = run(t, joints, cfg)
    assert periods == pytest.approx(ce_per_period(t, off.ce_pct, [20.0, 40.0, t[-1]]), rel=1e-12)
    assert max(periods) > 0.0
    assert stream.rating_period_ce() is None
    assert set(sample.camera_fields()) == {"shoulder_torque_nm", "mvc_pct", "ma_pct", "mr_pct", "mf_pct", "borg", "ce"}


def test_stream_refuses_what_it_cannot_do_live():
    lengths = dict(upper_arm_m=0.33, forearm_m=0.26, hand_m=0.19)
    with pytest.raises(ValueError, match="zero_phase"):
        CameraStream(CameraConfig(tmax_nm=40.0, filters=FilterConfig(mode="zero_phase"), **lengths))
    with pytest.raises(ValueError, match="lengths"):
        CameraStream(CameraConfig(tmax_nm=40.0))
    with pytest.raises(ValueError, match="T_max"):
        CameraStream(CameraConfig(**lengths))
    stream = CameraStream(CameraConfig(tmax_nm=40.0, **lengths))
    frame = {k: v[0] for k, v in pointing_protocol(1.0, 30.0).recording.joints.items()}
    assert stream.step(frame, 1.0) is not None
    with pytest.raises(ValueError, match="increasing"):
        stream.step(frame, 1.0)
    assert stream.step({"ShoulderRight": [0, 0, 0]}, 2.0) is None  # missing joints: marked, not invented


def test_frame_joints_drops_lost_and_low_confidence_joints():
    names = ["ShoulderRight", "ElbowRight", "HandRight"]
    pos = np.array([[0, 1, 2], [np.nan, 0, 0], [1, 1, 1.0]])
    got = frame_joints(names, pos, np.array([1.0, 1.0, 0.3], np.float32))
    assert list(got) == ["ShoulderRight"] and got["ShoulderRight"].tolist() == [0, 1, 2]
    assert list(frame_joints(names, pos, [1.0, 1.0, 0.3], min_confidence=0.2)) == ["ShoulderRight", "HandRight"]
