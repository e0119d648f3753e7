"""The camera stage of a session (session/camera_stage.py): skeleton bus messages → model angles and
Jang's torque level; lost and low-confidence frames marked, never filled in; calibrations resolved."""

import math

import numpy as np
import pytest

from cuffguard.biomech.camera_pipeline import run, usable_frames
from cuffguard.bus import codec
from cuffguard.bus.messages import Skeleton
from cuffguard.recordings.synthetic import pointing_protocol
from cuffguard.session.camera_stage import COLUMNS, TORQUE_COLUMNS, CameraStage, camera_config, resolve_calibration
from cuffguard.store.calibrations import CalibrationRepository
from cuffguard.store.db import Database
from cuffguard.store.patients import PatientRepository


class _Patient:
    id, side, sex, mass_kg, upper_arm_m, forearm_m, hand_m, tmax_nm = 1, "right", "male", 75.0, 0.33, 0.26, 0.19, 40.0


def _messages(t, joints, conf_of=lambda i, name: 1.0):
    names = list(joints)
    for i, ti in enumerate(t):
        pos = np.stack([joints[n][i] for n in names])
        conf = np.array([conf_of(i, n) for n in names], dtype=np.float32)
        yield codec.new(Skeleton, seq=i, t_ns=10**12 + round(ti * 1e9), joints=names, positions=pos,
                        confidence=conf)


def test_stage_equals_offline_and_marks_low_confidence_frames():
    syn = pointing_protocol(30.0, 30.0, noise_m=0.002, seed=2)
    t, joints = syn.recording.t, syn.recording.joints
    low = set(range(100, 106))  # the tracker is unsure of the elbow in these frames
    stage = CameraStage(camera_config(_Patient, 40.0))
    rows, qs = [], []
    for i, msg in enumerate(_messages(t, joints, lambda i, n: 0.3 if i in low and n == "ElbowRight" else 0.9)):
        qs.append(stage.angles_of(msg))
        rows.append(stage.values())
        if i in low:
            assert stage.fields() is None and qs[-1] is None
    rows = np.array(rows)
    ok = rows[:, COLUMNS.index("camera_frame_ok")]
    assert np.all(ok[sorted(low)] == 0) and np.all(np.isnan(rows[sorted(low), :len(TORQUE_COLUMNS)]))
    assert ok.sum() == t.size - len(low) and rows[-1, COLUMNS.index("camera_frames_skipped")] == len(low)
    # offline on the frames the stage could use (times from the first frame, as the stage's clock)
    cfg = camera_config(_Patient, 40.0)
    keep = np.array([i not in low for i in range(t.size)])
    off = run(t[keep] - t[0], {k: v[keep] for k, v in joints.items()}, cfg)
    assert usable_frames(cfg, {k: v[keep] for k, v in joints.items()}).all()
    mf = rows[keep, COLUMNS.index("mf_pct")]
    assert mf == pytest.approx(off.mf_pct, rel=1e-6, abs=1e-6)  # t_ns: ns rounding and off.mf_pct[-1] > 1.0
    # model angles: shoulder elevation follows the pointing arm (raised ⇒ well above rest)
    se = np.array([q[1] for q in qs if q is not None])
    assert se.max() > 1.2 and se.min() < 0.6


def test_repeated_frames_are_ignored_and_other_messages_pass_through():
    syn = pointing_protocol(2.0, 30.0)
    stage = CameraStage(camera_config(_Patient, 40.0))
    msgs = list(_messages(syn.recording.t, syn.recording.joints))
    assert stage.angles_of(msgs[0]) is not None and stage.angles_of(msgs[1]) is not None
    assert stage.angles_of(msgs[1]) is None  # a repeat of the newest frame
    assert stage.stream.frames_used == 2


@pytest.fixture
def db(tmp_path):
    d = Database(tmp_path / "cal.db")
    with d.transaction() as conn:
        conn.execute("INSERT INTO users (email, role, password_hash, created_at) "
                     "VALUES ('c@x.test', 'clinician', 'x', 0)")
        for code in ("P1", "P2"):
            conn.execute("INSERT INTO patients (code, side, sex, mass_kg, upper_arm_m, forearm_m, hand_m, created_at) "
                         "VALUES (?, 'right', 'male', 75, 0.28, 0.26, 0.19, 0)", (code,))
    yield d
    d.close()


def test_resolve_calibration(db):
    patients, cals = PatientRepository(db), CalibrationRepository(db)
    p1 = patients.get(1)
    with pytest.raises(ValueError, match=r"no T_max.*strength-tests"):
        resolve_calibration(db, p1)
    cals.add(1, "tmax", {"tmax_nm": 35.0, "method": "hold"})
    cal = resolve_calibration(db, p1)
    assert (cal.tmax_nm, cal.F, cal.R, cal.fr_calibration_id) == (35.0, 0.0146, 0.0022, None)
    p1 = patients.update(1, {"tmax_nm": 42.0})
    old = cals.add(1, "fr_fit", {"F": 0.01, "R": 0.002, "rmse": 0.5})
    new = cals.add(1, "fr_fit", {"F": 0.02, "R": 0.003, "rmse": 0.4})
    foreign = cals.add(2, "fr_fit", {"F": 0.03, "R": 0.004, "rmse": 0.4})
    cal = resolve_calibration(db, p1)
    assert (cal.tmax_nm, cal.tmax_source, cal.F, cal.fr_calibration_id) == (42.0, "patient", 0.02, new)
    assert resolve_calibration(db, p1, old).F == 0.01  # the clinician picked an older fit
    for bad in (foreign, 1):  # another patient's fit; a tmax calibration
        with pytest.raises(ValueError, match="not an F/R fit of patient 1"):
            resolve_calibration(db, p1, bad)
    assert math.isfinite(cal.R)


def test_device_hub_shows_skeleton_angles():
    from cuffguard.session.device_hub import DeviceState, Received
    from cuffguard.session.device_setup import device_state_payload

    syn = pointing_protocol(1.0, 30.0)
    msg = next(_messages(syn.recording.t, syn.recording.joints))
    payload = device_state_payload(DeviceState("cam", "skeleton", "camera", True, True, Received(msg, 0.0), 0.0))
    assert payload["angles_rad"] is not None and len(payload["angles_rad"]) == 3
    lost = codec.new(Skeleton, seq=1, t_ns=msg.t_ns + 1, joints=list(msg.joints),
                     positions=np.full((len(msg.joints), 3), np.nan), confidence=np.zeros(len(msg.joints), np.float32))
    payload = device_state_payload(DeviceState("cam", "skeleton", "camera", True, True, Received(lost, 0.0), 0.0))
    assert payload["angles_rad"] is None  # a lost frame shows no angles, not the previous ones
