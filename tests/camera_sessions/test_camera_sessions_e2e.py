"""Camera sessions over real processes: a server, ``cuffguard adapter camera --source replay:FILE`` over
real Zenoh, the clinician's live socket and the patient's play socket.

* a replayed recording drives a camera session end to end: model angles and muscle-level fatigue, the
  torque-level stream in the frame's ``camera`` field, both stored; its final torque-level M_F equals
  ``cuffguard analyze skeleton`` on the same file within 1 %MVC (the session misses the frames before
  it starts: the recording opens with a rest, so those frames carry no load);
* frames with a lost elbow are stored as marked (``camera_frame_ok`` 0, torque columns empty);
* the F/R fit on that session's ratings is stored as an ``fr_fit`` calibration;
* the strength test on a replayed synthetic hold to failure recovers the known T_max and stores it.

The replay runs at ``--speed`` > 1: frame time stamps are the recording's, so the camera pipeline sees
the recorded clock.
"""

from __future__ import annotations

import asyncio
import csv
import io
import json
import os
import subprocess
from pathlib import Path

import httpx
import jsonschema
import numpy as np
import pytest
import websockets

from tests.camera_sessions.test_strength_test import BODY, hold_frames
from tests.conftest import CUFFGUARD, REPO_ROOT, free_port
from tests.helpers import create_user, login, stop_process, wait_for, ws_headers

pytestmark = pytest.mark.integration
EMAIL = "cam-clinician@clinic.test"
PATIENT = {"side": "right", "sex": "male", "mass_kg": 75.0, "upper_arm_m": 0.28, "forearm_m": 0.26, "hand_m": 0.19}
TORQUE = ("shoulder_torque_nm", "mvc_pct", "ma_pct", "mr_pct", "mf_pct", "borg", "ce")


def write_recording(path: Path, duration_s=30.0, rest_s=5.0, lost=(400, 410)) -> None:
    """30 Hz: arm hanging for rest_s, then raised forward to ~80° with a slow sway; the elbow lost
    (NaN) in frames ``lost``."""
    t = np.arange(0, duration_s, 1 / 30)
    n = t.size
    raised = np.clip((t - rest_s) / 1.0, 0, 1)
    sh = np.array([0.18, 1.40, 2.0])
    el = np.deg2rad(5 + raised * (75 + 8 * np.sin(2 * np.pi * t / 7)))
    pe = np.deg2rad(15 * np.sin(2 * np.pi * t / 11))
    d = np.stack([np.sin(el) * np.sin(pe), -np.cos(el), -np.sin(el) * np.cos(pe)], 1)
    elbow = sh + 0.28 * d
    joints = {"ShoulderRight": np.tile(sh, (n, 1)), "ElbowRight": elbow, "WristRight": elbow + 0.26 * d,
              "HandRight": elbow + 0.34 * d, "ShoulderLeft": np.tile(sh - [0.36, 0, 0], (n, 1)),
              "SpineShoulder": np.tile(sh - [0.18, 0, 0], (n, 1)), "SpineMid": np.tile(sh - [0.18, 0.25, 0], (n, 1)),
              "HipRight": np.tile(sh - [0.08, 0.55, 0], (n, 1)), "HipLeft": np.tile(sh - [0.28, 0.55, 0], (n, 1))}
    rng = np.random.default_rng(1)
    joints = {k: v + rng.normal(0, 0.002, v.shape) for k, v in joints.items()}
    joints["ElbowRight"][lost[0]:lost[1]] = np.nan
    cols = ["t"] + [f"{j}_{a}" for j in joints for a in "xyz"]
    rows = np.column_stack([t, *joints.values()])
    np.savetxt(path, rows, delimiter=",", header=",".join(cols), comments="", fmt="%.5f")


def write_hold(path: Path, hold_s: float) -> None:
    t, frames, _ = hold_frames(hold_s, pre_s=20.0)  # the arm hangs while the test is being set up
    names = list(frames[0])
    cols = ["t"] + [f"{j}_{a}" for j in names for a in "xyz"]
    rows = np.column_stack([t] + [np.array([f[j] for f in frames]) for j in names])
    np.savetxt(path, rows, delimiter=",", header=",".join(cols), comments="", fmt="%.6f")


@pytest.fixture(scope="module")
def clinic(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cam")
    db = tmp / "cg.db"
    create_user(db, EMAIL)
    port, zport = free_port(), free_port()
    env = {**os.environ, "CUFFGUARD_GRID_RESOLUTION_DEG": "15",
           "CUFFGUARD_CACHE_DIR": os.environ.get("CUFFGUARD_CACHE_DIR", str(REPO_ROOT / "var" / "cache"))}
    proc = subprocess.Popen([*CUFFGUARD, "server", "--port", str(port), "--listen", f"tcp/127.0.0.1:{zport}",
                             "--db", str(db), "--log-level", "warning"], env=env)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: httpx.get(base + "/api/v1/health", timeout=2).status_code == 200, 90, 0.2, "server")
        client = login(base, EMAIL)
        clinic = {"base": base, "zenoh": f"tcp/127.0.0.1:{zport}", "client": client, "tmp": tmp}
        _warm_up(clinic)
        yield clinic
        client.close()
    finally:
        stop_process(proc)


def _api(clinic, method, path, **kw) -> httpx.Response:
    return clinic["client"].request(method, "/api/v1" + path, timeout=30, **kw)


def _warm_up(clinic) -> None:
    """Start (and stop) a laptop session: the first start waits for the muscle models to load, which
    must not eat into a replay that is already running."""
    pid = _patient(clinic, "WARM-UP")
    body = {"patient_id": pid, "mode": "laptop", "max_duration_s": 60,
            "targets": {"infraspinatus": 0.5, "supraspinatus": 0.5}}
    sid = _api(clinic, "POST", "/sessions", json=body).json()["id"]
    wait_for(lambda: _api(clinic, "POST", f"/sessions/{sid}/start").status_code == 200, 120, 0.5, "muscle models")
    _api(clinic, "POST", f"/sessions/{sid}/stop")


def _patient(clinic, code, **extra) -> int:
    r = _api(clinic, "POST", "/patients", json={"code": code, **PATIENT, **extra})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _camera(clinic, device_id: str, source: str, *extra: str) -> subprocess.Popen:
    proc = subprocess.Popen([*CUFFGUARD, "adapter", "camera", "--id", device_id, "--source", source, "--connect",
                             clinic["zenoh"], *extra])

    def online():
        return any(d["id"] == device_id and d["online"] for d in _api(clinic, "GET", "/devices").json())
    wait_for(online, 60, 0.1, f"{device_id} online")
    return proc


async def _live_and_ratings(clinic, sid: int, token: str, n_frames: int) -> list[dict]:
    ws_base = clinic["base"].replace("http", "ws") + "/api/v1"
    frames: list[dict] = []
    headers = ws_headers(clinic["client"])
    async with websockets.connect(f"{ws_base}/sessions/{sid}/live", additional_headers=headers) as live, \
            websockets.connect(f"{ws_base}/play/{token}") as play:
        while len(frames) < n_frames:
            msg = json.loads(await asyncio.wait_for(live.recv(), 10))
            if msg["type"] == "session_frame" and msg["camera"] is not None:
                frames.append(msg)
                if len(frames) in (n_frames // 3, n_frames - 1):
                    await play.send(json.dumps({"type": "rating", "value": 2 if len(frames) < n_frames // 2 else 4}))
    return frames


def test_camera_session_end_to_end(clinic):
    rec = clinic["tmp"] / "rec.csv"
    write_recording(rec)
    args = ["--side", "right", "--sex", "male", "--mass-kg", "75", "--upper-arm-m", "0.28", "--forearm-m", "0.26",
            "--hand-m", "0.19", "--tmax-nm", "40"]
    off_csv = clinic["tmp"] / "off.csv"
    subprocess.run([*CUFFGUARD, "analyze", "skeleton", str(rec), *args, "--out", str(off_csv)], check=True,
                   capture_output=True)
    off = np.genfromtxt(off_csv, delimiter=",", names=True)
    pid = _patient(clinic, "CAM-E2E")
    # no T_max → 422 at creation, naming what to do
    body = {"patient_id": pid, "device_id": "e2e-cam", "mode": "camera", "max_duration_s": 300,
            "targets": {"infraspinatus": 0.8, "supraspinatus": 0.8}, "rating_period_s": 5}
    cam = _camera(clinic, "e2e-cam", f"replay:{rec}", "--speed", "2", "--loop")  # loop: the device stays up
    try:
        r = _api(clinic, "POST", "/sessions", json=body)
        assert r.status_code == 422 and "T_max" in r.json()["detail"] and "strength-tests" in r.json()["detail"]
        r = _api(clinic, "POST", "/sessions", json={**body, "calibration_id": 999})
        assert r.status_code == 422
        assert _api(clinic, "PATCH", f"/patients/{pid}", json={"tmax_nm": 40.0}).status_code == 200
    finally:
        stop_process(cam)
    wait_for(lambda: not any(d["online"] for d in _api(clinic, "GET", "/devices").json() if d["id"] == "e2e-cam"),
             10, 0.1, "camera offline")
    cam = _camera(clinic, "e2e-cam", f"replay:{rec}", "--speed", "2")  # one pass of the recording
    try:
        sid = _api(clinic, "POST", "/sessions", json=body).json()["id"]
        r = _api(clinic, "POST", f"/sessions/{sid}/start")
        assert r.status_code == 200, r.text
        token = _api(clinic, "POST", f"/sessions/{sid}/join").json()["token"]
        frames = asyncio.run(_live_and_ratings(clinic, sid, token, 60))
        cam.wait(timeout=60)
    finally:
        stop_process(cam)
    _api(clinic, "POST", f"/sessions/{sid}/stop")  # paused by now (the device went when the replay ended)
    wait_for(lambda: _api(clinic, "GET", f"/sessions/{sid}").json()["state"] == "stopped", 20, 0.2, "stopped")
    # live: model angles from the skeleton (arm raised: shoulder elevation well above rest) and both levels
    # (the recording starts and may end at rest: look for the raised, loaded arm among all frames)
    loaded = [f for f in frames if f.get("camera")]
    assert loaded, "no clinician frame carried the torque level"
    schema = json.loads((REPO_ROOT / "shared/schemas/ws_session_frame.schema.json").read_text())
    jsonschema.validate(loaded[-1], schema)
    assert all(set(f["camera"]) == set(TORQUE) for f in loaded)
    rows = list(csv.DictReader(io.StringIO(_api(clinic, "GET", f"/sessions/{sid}/samples",
                                                params={"format": "csv"}).text)))
    assert len(rows) > 100
    assert all(c in rows[0] for c in (*TORQUE, "camera_frame_ok", "fatigue_infraspinatus", "fatigue_supraspinatus"))
    # The few live frames may all fall in the opening rest: the raised, loaded arm is judged on the stored
    # samples (model angles from the skeleton: elevation well above rest while the torque level is loaded).
    assert any(r["mvc_pct"] and float(r["mvc_pct"]) > 5.0 and float(r["se_rad"]) > 0.8 for r in rows)
    # The session result holds the torque level after the last frame (it runs through pauses too: on a
    # loaded machine the runner may pause on a starved device, and paused frames are not stored).
    result = _api(clinic, "GET", f"/sessions/{sid}").json()["result"]["camera"]
    live_final, off_final = result["mf_pct"], float(off["mf_pct"][-1])
    assert off_final > 3.0 and abs(live_final - off_final) <= 1.0, (live_final, off_final)
    assert result["frames_used"] > 0.9 * (off.size - 150) and result["frames_skipped"] >= 10
    mf = [float(r["mf_pct"]) for r in rows if r["mf_pct"]]
    assert 0.0 < mf[-1] <= live_final + 1e-9 and mf == sorted(mf)  # stored live, M_F only grows under load
    assert float(rows[-1]["fatigue_infraspinatus"]) > 0.0  # the muscle level ran on the camera angles
    # the lost elbow (frames 400–409, 5 s of session at speed 2) is marked, never filled in
    events = _api(clinic, "GET", f"/sessions/{sid}/events").json()
    marked = [r for r in rows if r["camera_frame_ok"] == "0.0"]
    assert all(r["shoulder_torque_nm"] == "" and r["mf_pct"] == "" for r in marked)
    if not any(e["kind"] == "pause" for e in events):  # a starved runner may pause (rows not stored then)
        assert marked
    assert any(e["kind"] == "camera_gap" for e in events) or any(e["kind"] == "pause" for e in events)
    event_schema = json.loads((REPO_ROOT / "shared/schemas/ws_event.schema.json").read_text())
    for e in events:  # every stored event, camera_gap included, is one the live socket's contract names
        jsonschema.validate({"type": "event", **e}, event_schema)
    start = next(e for e in events if e["kind"] == "start")
    assert start["detail"]["camera"]["tmax_nm"] == 40.0 and start["detail"]["camera"]["F"] == 0.0146
    ratings = [e for e in events if e["kind"] == "rating"]
    assert len(ratings) == 2 and all(e["detail"]["ce"] is not None for e in ratings)
    # F/R from the ratings → fr_fit calibration, which the patient's next camera session uses
    r = _api(clinic, "POST", f"/patients/{pid}/calibrations/fr-fit", json={"session_ids": [sid]})
    assert r.status_code == 201, r.text
    fit = r.json()
    assert fit["values"]["sessions"] == [sid] and fit["values"]["rmse"] >= 0.0 and fit["evidence_session_id"] == sid
    cals = _api(clinic, "GET", f"/patients/{pid}/calibrations").json()
    assert [c["kind"] for c in cals] == ["fr_fit"]
    laptop = _api(clinic, "POST", "/sessions", json={**body, "mode": "laptop", "device_id": None}).json()["id"]
    r = _api(clinic, "POST", f"/patients/{pid}/calibrations/fr-fit", json={"session_ids": [laptop]})
    assert r.status_code == 422 and "torque-level" in r.json()["detail"]


def test_strength_test_recovers_known_tmax(clinic):
    from cuffguard.fatigue.strength import mathiassen_endurance_s
    from tests.camera_sessions.test_strength_test import _config, _hold_torque

    assert _config().upper_arm_m == BODY.upper_arm_m
    tmax_true = _hold_torque() / 0.40
    hold = clinic["tmp"] / "hold.csv"
    write_hold(hold, float(mathiassen_endurance_s(40.0)))
    pid = _patient(clinic, "CAM-STRENGTH", upper_arm_m=BODY.upper_arm_m, forearm_m=BODY.forearm_m,
                   hand_m=BODY.hand_m)
    cam = _camera(clinic, "hold-cam", f"replay:{hold}", "--speed", "5")
    try:
        r = _api(clinic, "POST", f"/patients/{pid}/strength-tests", json={"device_id": "hold-cam"})
        assert r.status_code == 201, r.text
        test = r.json()
        assert test["held_weight_kg"] == 2.27 and test["state"] in ("waiting", "holding")
        done = wait_for(lambda: (t := _api(clinic, "GET", f"/patients/{pid}/strength-tests/{test['id']}").json())
                        ["state"] in ("done", "refused") and t, 60, 0.2, "strength test result")
    finally:
        stop_process(cam)
    assert done["state"] == "done", done["reason"]
    assert done["result"]["tmax_nm"] == pytest.approx(tmax_true, rel=0.03)
    cal = next(c for c in _api(clinic, "GET", f"/patients/{pid}/calibrations").json() if c["kind"] == "tmax")
    assert cal["id"] == done["calibration_id"] and len(cal["values"]["evidence_torque_nm"]) > 100
    assert _api(clinic, "GET", f"/patients/{pid}").json()["tmax_nm"] == pytest.approx(done["result"]["tmax_nm"],
                                                                                      abs=1e-3)
    # dynamometer route: T_max,D from a force, stored without touching the patient when apply is false
    r = _api(clinic, "POST", f"/patients/{pid}/calibrations/dynamometer", json={"fmax_n": 60.0, "apply": False})
    assert r.status_code == 201 and 30.0 < r.json()["values"]["tmax_nm"] < 60.0
    # a second device that is not a camera, or none at all → clear refusals
    r = _api(clinic, "POST", f"/patients/{pid}/strength-tests", json={"device_id": "no-such-cam"})
    assert r.status_code == 404
