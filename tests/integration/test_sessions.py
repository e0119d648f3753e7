"""Live sessions over real processes: server, ``kuka-sim --patient input``, ``patient-bot``, sockets.

Small targets (0.02) keep each session to seconds. The server uses a coarse 15° balancer grid
(``CUFFGUARD_GRID_RESOLUTION_DEG``), built once into the test's cache directory.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import io
import json
import os
import signal
import sqlite3
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import jsonschema
import numpy as np
import pytest
import websockets

from cuffguard.bus import codec
from cuffguard.bus.connection import BusConfig, open_connection
from cuffguard.bus.messages import RobotState
from cuffguard.control.fatigue_grid import GridAxes
from cuffguard.robotsim.config import SimConfig
from cuffguard.session.reach_cache import load_or_build_reach
from tests.conftest import CUFFGUARD, REPO_ROOT, free_port
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.integration
PASSWORD = "correct-horse-battery"
SCHEMAS = {p.name.removesuffix(".schema.json"): json.loads(p.read_text())
           for p in (REPO_ROOT / "shared" / "schemas").glob("ws_*.schema.json")}
SMALL = {"infraspinatus": 0.02, "supraspinatus": 0.02}
LARGE = {"infraspinatus": 0.6, "supraspinatus": 0.6}
#: Below this robot state rate (nominal 200 Hz) the machine is too loaded for robot sessions.
MIN_ROBOT_HZ = 50
#: Scheduling slack [s] a shared, loaded 2-core machine adds to the 250 ms safety figures.
HOLD_SLACK_S = 0.15


@dataclass
class Clinic:
    base: str
    zenoh: str
    db: Path
    env: dict
    proc: subprocess.Popen
    client: httpx.Client

    def api(self, method: str, path: str, **kw) -> httpx.Response:
        return self.client.request(method, "/api/v1" + path, **kw)

    def start_server(self) -> None:
        port = self.base.rsplit(":", 1)[1]
        self.proc = subprocess.Popen([*CUFFGUARD, "server", "--port", port, "--listen", self.zenoh, "--db",
                                      str(self.db), "--log-level", "warning"], env=self.env)
        wait_for(lambda: httpx.get(self.base + "/api/v1/health", timeout=2).status_code == 200, timeout_s=180,
                 interval_s=0.1, what="server health")

    def login(self) -> None:
        self.client.cookies.clear()
        r = self.api("POST", "/auth/login", json={"email": "c@clinic.test", "password": PASSWORD})
        assert r.status_code == 200, r.text
        self.client.headers["X-CSRF-Token"] = r.json()["csrf_token"]

    def patient(self) -> int:
        r = self.api("POST", "/patients", json={"code": f"P-{time.time_ns()}", "side": "right", "sex": "male",
                                                "mass_kg": 75.0, "upper_arm_m": 0.28, "forearm_m": 0.26,
                                                "hand_m": 0.19})
        assert r.status_code == 201, r.text
        return r.json()["id"]

    def session(self, mode: str, device_id: str | None = None, targets: dict = SMALL, **extra) -> int:
        body = {"patient_id": self.patient(), "device_id": device_id, "mode": mode, "targets": targets,
                "version": "controller", "balancer": "predictive", "margin": 0.05, "max_duration_s": 300,
                "rating_period_s": 1, **extra}
        if device_id is not None:  # a restarted server sees the device once its Zenoh link is back
            wait_for(lambda: any(d["id"] == device_id and d["online"] for d in self.api("GET", "/devices").json()),
                     timeout_s=60, interval_s=0.1, what=f"{device_id} online")
        r = self.api("POST", "/sessions", json=body)
        assert r.status_code == 201, r.text
        assert r.json()["state"] == "created"
        return r.json()["id"]

    def bot(self, session_id: int, seed: int = 3) -> subprocess.Popen:
        token = self.api("POST", f"/sessions/{session_id}/join").json()["token"]
        bot = subprocess.Popen([*CUFFGUARD, "patient-bot", "--server", self.base, "--token", token, "--seed",
                                str(seed)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # A loaded machine may take seconds to start a Python process: start the session once it joined.
        line = bot.stderr.readline()
        assert "joined" in line, line
        return bot

    def state(self, session_id: int) -> str:
        return self.api("GET", f"/sessions/{session_id}").json()["state"]

    def cookie(self) -> str:
        return "; ".join(f"{k}={v}" for k, v in self.client.cookies.items())


@pytest.fixture(scope="module")
def clinic(tmp_path_factory) -> Iterator[Clinic]:
    tmp = tmp_path_factory.mktemp("clinic")
    db = tmp / "cg.db"
    env = {**os.environ, "CUFFGUARD_GRID_RESOLUTION_DEG": "15",
           "CUFFGUARD_CACHE_DIR": os.environ.get("CUFFGUARD_CACHE_DIR", str(REPO_ROOT / "var" / "cache"))}
    subprocess.run([*CUFFGUARD, "users", "create", "c@clinic.test", "--role", "clinician", "--password-stdin",
                    "--db", str(db)], input=PASSWORD + "\n", text=True, check=True, env=env, capture_output=True)
    port, zport = free_port(), free_port()
    c = Clinic(f"http://127.0.0.1:{port}", f"tcp/127.0.0.1:{zport}", db, env, None, httpx.Client(  # type: ignore[arg-type]
        base_url=f"http://127.0.0.1:{port}", timeout=60))
    c.start_server()
    c.login()
    try:
        yield c
    finally:
        stop_process(c.proc)


@pytest.fixture(autouse=True)
def _stop_leftover_sessions(clinic) -> Iterator[None]:
    """A test that failed half-way must not leave its session running (and loading the machine) for the next."""
    yield
    try:
        for s in clinic.api("GET", "/sessions").json():
            if s["state"] in ("running", "paused"):
                clinic.api("POST", f"/sessions/{s['id']}/stop")
    except (httpx.HTTPError, ValueError):  # the test left the server down: nothing runs
        pass


@pytest.fixture(scope="module")
def kuka(clinic) -> Iterator[str]:
    device = "it-kuka"
    proc = subprocess.Popen([*CUFFGUARD, "adapter", "kuka-sim", "--id", device, "--patient", "input", "--connect",
                             clinic.zenoh], env=clinic.env)
    try:
        wait_for(lambda: any(d["id"] == device and d["online"] and d["kind"] == "robot"
                             for d in clinic.api("GET", "/devices").json()), timeout_s=60, what="kuka-sim online")
        time.sleep(2.5)  # the rate is measured over the last 2 s
        rate = next(d["rate_hz"] for d in clinic.api("GET", "/devices").json() if d["id"] == device)
        if rate < MIN_ROBOT_HZ:
            # A 1 kHz simulation that cannot keep up trips the 250 ms device-lost rule all the time.
            pytest.skip(f"kuka-sim publishes at {rate:.0f} Hz here (< {MIN_ROBOT_HZ} Hz): machine too loaded")
        yield device
    finally:
        stop_process(proc)


def _ended_or_resumed(clinic: Clinic, session_id: int) -> bool:
    """True once the session ended; a safety pause (a device that stuttered on a loaded machine) is
    resumed the way a clinician would, once the device is back."""
    state = clinic.state(session_id)
    if state == "paused":
        events = clinic.api("GET", f"/sessions/{session_id}/events").json()
        if events[-1]["kind"] == "device_back":
            clinic.api("POST", f"/sessions/{session_id}/resume")
    return state not in ("created", "running", "paused")


def _finish(clinic: Clinic, session_id: int, bot: subprocess.Popen, timeout_s: float = 240) -> dict:
    wait_for(lambda: _ended_or_resumed(clinic, session_id), timeout_s=timeout_s, interval_s=0.5,
             what=f"session {session_id} to end")
    out, err = bot.communicate(timeout=60)
    assert bot.returncode == 0, (out, err[-500:])
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["ended"] and summary["frames"] > 10
    return summary


async def _live(url: str, cookie: str, n: int) -> list[dict]:
    out: list[dict] = []
    async with websockets.connect(url, additional_headers={"Cookie": cookie}) as ws:
        await ws.send("hello?")  # the live stream takes no messages: an error back, counted
        while len(out) < n:
            out.append(json.loads(await asyncio.wait_for(ws.recv(), timeout=20)))
    return out


def _check_stored(clinic: Clinic, session_id: int) -> dict:
    s = clinic.api("GET", f"/sessions/{session_id}").json()
    assert s["state"] == "completed", s
    res = s["result"]
    for key in ("overshoot", "thesis_overshoot", "final_fatigue", "duration_s", "score", "end_reason"):
        assert key in res
    assert set(res["overshoot"]) == set(SMALL) and min(res["final_fatigue"].values()) >= 0.02
    rows = list(csv.reader(io.StringIO(clinic.api("GET", f"/sessions/{session_id}/samples",
                                                  params={"format": "csv"}).text)))
    header = rows[0]
    for col in ("t_s", "pe_rad", "se_rad", "ar_rad", "fx_n", "fatigue_infraspinatus", "activation_Supraspinatus_A",
                "player_x_rad", "enemy_y_rad", "layer", "score"):
        assert col in header
    assert len(rows) - 1 >= 20 * res["duration_s"], "≥ 20 samples per second of session"
    page = clinic.api("GET", f"/sessions/{session_id}/samples", params={"format": "json", "limit": 5}).json()
    assert page["columns"] == header and len(page["rows"]) == 5 and page["next_offset"] == 5
    kinds = [e["kind"] for e in clinic.api("GET", f"/sessions/{session_id}/events").json()]
    assert kinds[0] == "start" and kinds[-1] == "end" and "rating" in kinds
    return s


def _validate(messages: list[dict]) -> set[str]:
    names = {"session_frame": "ws_session_frame", "board": "ws_board", "event": "ws_event", "error": "ws_error"}
    for m in messages:
        jsonschema.validate(m, SCHEMAS[names[m["type"]]])
    return {m["type"] for m in messages}


def test_laptop_session_from_post_to_completed(clinic) -> None:
    sid = clinic.session("laptop")
    bot = clinic.bot(sid)
    assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
    url = clinic.base.replace("http", "ws") + f"/api/v1/sessions/{sid}/live"
    messages = asyncio.run(_live(url, clinic.cookie(), 60))
    assert {"session_frame", "board", "error"} <= _validate(messages)
    _finish(clinic, sid, bot)
    s = _check_stored(clinic, sid)
    assert s["bad_inputs"] >= 1 and s["result"]["bad_inputs"] >= 1


def test_robot_session_with_the_virtual_patient(clinic, kuka) -> None:
    # This checks the flow (robot → server → bot → completed, stored); how well the balancer keeps the
    # overshoot down is measured by `simulate` and the acceptance check. Targets this small are reached in
    # seconds, faster than an arm moves across the board, so the safety margin is widened here.
    # kuka-sim's set-up's reach map, stored before the session: the server's copy then loads at once.
    reach, _ = load_or_build_reach(SimConfig().geometry, GridAxes.thesis(np.deg2rad(15.0)),
                                   directory=clinic.env["CUFFGUARD_CACHE_DIR"])
    sid = clinic.session("robot", kuka, margin=0.5)
    bot = clinic.bot(sid, seed=5)
    assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
    url = clinic.base.replace("http", "ws") + f"/api/v1/sessions/{sid}/live"
    messages = asyncio.run(_live(url, clinic.cookie(), 40))
    frames = [m for m in messages if m["type"] == "session_frame"]
    assert any(f["force_n"] is not None and f["joints_rad"] is not None for f in frames)
    # The board offers only poses the robot can hold the arm in, from the first board on.
    boards = [m for m in messages if m["type"] == "board"]
    assert boards and not reach.reachable.all()
    for b in boards:
        assert not np.any(np.array(b["allowed"], dtype=bool) & ~reach.reachable[b["layer"]]), b["layer"]
    assert all(f["sample_t_ns"] is None or f["sample_t_ns"] <= f["server_t_ns"] for f in frames)
    summary = _finish(clinic, sid, bot)
    assert summary["mode"] == "robot" and summary["inputs"] > 0
    _check_stored(clinic, sid)
    # kuka-sim reports its set-up; the device list and the session's start event say so.
    assert next(d for d in clinic.api("GET", "/devices").json() if d["id"] == kuka)["setup"] == "reported"
    start = next(e for e in clinic.api("GET", f"/sessions/{sid}/events").json() if e["kind"] == "start")
    assert start["detail"]["robot_setup"] == "reported by the robot"
    assert start["detail"]["robot_setup_source"] == "robot"
    assert start["detail"]["robot_reach"]["reachable_fraction"] == round(reach.fraction, 4)
    assert start["detail"]["robot_reach"]["map"] and "error" not in start["detail"]["robot_reach"]


def _robot_modes(zenoh: str, device: str, seconds: float) -> list[tuple[int, str]]:
    """(t_ns, mode) of the robot's states over ``seconds``, read straight off the bus."""
    from cuffguard.bus import keys

    seen: list[tuple[int, str]] = []
    with open_connection(BusConfig(connect=(zenoh,))) as bus:
        sub = bus.declare_subscriber(keys.key("robot_state", device),
                                     lambda s: seen.append(_mode(s.payload.to_bytes())))
        try:
            time.sleep(seconds)
        finally:
            sub.undeclare()
    return seen


@contextlib.contextmanager
def _watching_robot_modes(zenoh: str, device: str) -> Iterator[list[tuple[int, str]]]:
    """(t_ns, mode) of the robot's states, collected while the block runs: subscribed before it
    starts, so the first state after an action is seen however long the connection took to open."""
    from cuffguard.bus import keys

    seen: list[tuple[int, str]] = []
    with open_connection(BusConfig(connect=(zenoh,))) as bus:
        sub = bus.declare_subscriber(keys.key("robot_state", device),
                                     lambda s: seen.append(_mode(s.payload.to_bytes())))
        wait_for(lambda: seen, what="robot states on the bus")
        try:
            yield seen
        finally:
            sub.undeclare()


def _mode(payload: bytes) -> tuple[int, str]:
    msg = codec.decode(payload, RobotState)
    return msg.t_ns, msg.mode


def _event_wall_t(db: Path, session_id: int, kind: str) -> float:
    with sqlite3.connect(db) as conn:
        row = conn.execute("SELECT wall_t FROM session_events WHERE session_id = ? AND kind = ? ORDER BY id DESC",
                           (session_id, kind)).fetchone()
    return row[0]


#: Refusals a clinician answers by pressing Resume again: on a loaded machine the held robot's samples
#: can arrive late (the server refuses to resume a device it cannot see), or the loop answers late.
TRANSIENT_RESUME_REFUSALS = ("the device is offline", "the session did not answer in time")


def _resume_when_ready(clinic, sid: int) -> dict:
    """Resume, pressed again while the refusal is a transient one (for up to 30 s); any other refusal fails
    at once, with the server's reason."""
    deadline = time.monotonic() + 30.0
    while True:
        r = clinic.api("POST", f"/sessions/{sid}/resume")
        if r.status_code == 200:
            return r.json()
        if r.status_code != 409 or r.json().get("detail") not in TRANSIENT_RESUME_REFUSALS:
            raise AssertionError(f"resume refused: {r.status_code} {r.text}")
        if time.monotonic() > deadline:
            raise AssertionError(f"resume still refused after 30 s: {r.text}")
        time.sleep(0.1)


def test_pause_holds_the_robot_compliantly_and_resume_continues(clinic, kuka) -> None:
    sid = clinic.session("robot", kuka, targets=LARGE)
    assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
    wait_for(lambda: clinic.api("GET", f"/sessions/{sid}/events").json()[-1]["t_s"] >= 0, what="running")
    with _watching_robot_modes(clinic.zenoh, kuka) as modes:
        assert clinic.api("POST", f"/sessions/{sid}/pause").json()["state"] == "paused"
        wait_for(lambda: any(m == "compliant_hold" for _, m in modes), timeout_s=5, what="compliant hold")
    paused_at = _event_wall_t(clinic.db, sid, "pause")
    hold = [t for t, m in modes if m == "compliant_hold"]
    assert hold, "no heartbeats while paused → the robot's watchdog holds compliantly"
    # The robot's 200 ms watchdog plus its own state period; a loaded machine adds its scheduling delay
    # (measured 0.29 s at load average 20 on 2 cores), so the bound here leaves room for that.
    assert hold[0] * 1e-9 - paused_at <= 0.25 + HOLD_SLACK_S, "compliant hold soon after the pause"
    assert _resume_when_ready(clinic, sid)["state"] == "running"
    # Generous, as test_partition's: the session's first frames wait on its grid on a loaded machine.
    wait_for(lambda: _robot_modes(clinic.zenoh, kuka, 0.3)[-1][1] == "impedance", timeout_s=60, what="impedance")
    assert clinic.api("POST", f"/sessions/{sid}/stop").json()["state"] == "stopped"
    assert clinic.api("POST", f"/sessions/{sid}/resume").status_code == 409


def test_a_robot_that_reports_no_set_up_runs_on_the_lab_defaults_and_says_so(clinic) -> None:
    device = "it-kuka-mute"
    proc = subprocess.Popen([*CUFFGUARD, "adapter", "kuka-sim", "--id", device, "--patient", "input",
                             "--no-report-setup", "--connect", clinic.zenoh], env=clinic.env)
    try:
        wait_for(lambda: any(d["id"] == device and d["online"] and d["setup"] == "none"
                             for d in clinic.api("GET", "/devices").json()), timeout_s=60,
                 what="the mute kuka online, its info without a set-up")
        sid = clinic.session("robot", device, targets=LARGE)
        assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
        events = wait_for(lambda: clinic.api("GET", f"/sessions/{sid}/events").json(), timeout_s=10,
                          what="the start event")
        start = next(e for e in events if e["kind"] == "start")
        assert start["detail"]["robot_setup"] == "lab defaults (the robot reported none)"
        assert start["detail"]["robot_setup_source"] == "lab_defaults"
        clinic.api("POST", f"/sessions/{sid}/stop")
    finally:
        stop_process(proc)


def test_adapter_killed_pauses_the_session(clinic) -> None:
    device = "it-kuka-doomed"
    proc = subprocess.Popen([*CUFFGUARD, "adapter", "kuka-sim", "--id", device, "--patient", "input", "--connect",
                             clinic.zenoh], env=clinic.env)
    try:
        wait_for(lambda: any(d["id"] == device and d["online"] for d in clinic.api("GET", "/devices").json()),
                 timeout_s=60, what="doomed kuka online")
        sid = clinic.session("robot", device, targets=LARGE)
        assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
        wait_for(lambda: clinic.api("GET", f"/sessions/{sid}/samples", params={"limit": 1}).json()["rows"],
                 timeout_s=20, what="samples")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    wait_for(lambda: clinic.state(sid) == "paused", timeout_s=5, interval_s=0.02, what="paused")
    events = clinic.api("GET", f"/sessions/{sid}/events").json()  # stored with the state change
    lost = next(e for e in events if e["kind"] == "device_lost")
    # Lost = token gone or 250 ms without a sample; noticed at the next wake-up of the runner.
    assert lost["detail"]["since_last_sample_ms"] <= 250 + 1000 * HOLD_SLACK_S, lost
    assert any(e["kind"] == "pause" and e["detail"]["by"] == "safety" for e in events)
    assert clinic.api("POST", f"/sessions/{sid}/resume").status_code == 409  # the device is gone
    clinic.api("POST", f"/sessions/{sid}/stop")


def test_patient_token_opens_only_its_own_game(clinic) -> None:
    mine, other = clinic.session("laptop", targets=LARGE), clinic.session("laptop", targets=LARGE)
    token = clinic.api("POST", f"/sessions/{mine}/join").json()["token"]
    anon = httpx.Client(base_url=clinic.base, timeout=10, cookies={"cg_session": token},
                        headers={"Authorization": f"Bearer {token}"})
    for path in (f"/api/v1/sessions/{other}", f"/api/v1/sessions/{mine}", "/api/v1/sessions",
                 f"/api/v1/sessions/{mine}/samples", "/api/v1/patients", "/api/v1/devices"):
        assert anon.get(path).status_code == 401, path
    assert anon.post(f"/api/v1/sessions/{other}/join").status_code == 401

    async def probe() -> tuple[int | None, int | None, list[dict]]:
        ws_base = clinic.base.replace("http", "ws") + "/api/v1"
        codes = []
        for url, headers in ((f"{ws_base}/sessions/{other}/live", {"Cookie": f"cg_session={token}"}),
                             (f"{ws_base}/play/{token[:-2]}xx", {})):
            async with websockets.connect(url, additional_headers=headers) as ws:
                try:
                    while True:
                        await asyncio.wait_for(ws.recv(), 10)
                except websockets.ConnectionClosed as closed:
                    codes.append(closed.rcvd.code if closed.rcvd else None)
        got = []
        async with websockets.connect(f"{ws_base}/play/{token}") as ws:
            for bad in ("nonsense", '{"type": "pointer", "xy": [1, 2, 3]}', '{"type": "rating", "value": 99}',
                        '{"type": "intent", "pose_rad": [0, 1, 0]}'):
                await ws.send(bad)
            while len([m for m in got if m["type"] == "error"]) < 4:
                got.append(json.loads(await asyncio.wait_for(ws.recv(), 20)))
        return codes[0], codes[1], got

    clinic.api("POST", f"/sessions/{mine}/start")
    live_code, play_code, got = asyncio.run(probe())
    assert live_code == 4401 and play_code == 4404
    assert all(set(m) == set(SCHEMAS["ws_error"]["required"]) for m in got if m["type"] == "error")
    for m in got:  # the patient sees the game only
        if m["type"] == "play_frame":
            jsonschema.validate(m, SCHEMAS["ws_play_frame"])
            assert "fatigue" not in m and "targets" not in m
    wait_for(lambda: clinic.api("GET", f"/sessions/{mine}").json()["state"] == "running", what="still running")
    clinic.api("POST", f"/sessions/{mine}/pause")
    assert clinic.api("GET", f"/sessions/{mine}").json()["bad_inputs"] >= 4
    clinic.api("POST", f"/sessions/{mine}/stop")


def test_bad_session_requests_store_nothing(clinic) -> None:
    before = len(clinic.api("GET", "/sessions").json())
    pid = clinic.patient()
    base = {"patient_id": pid, "device_id": None, "mode": "laptop", "targets": SMALL}
    for body, code in (({**base, "targets": {"infraspinatus": 1.5, "supraspinatus": 0.1}}, 422),
                       ({**base, "targets": {"infraspinatus": 0.1, "deltoid": 0.1}}, 422),
                       ({**base, "targets": {"infraspinatus": 0.1}}, 422),
                       ({**base, "margin": -1}, 422), ({**base, "mode": "robot", "device_id": "nobody"}, 404),
                       ({**base, "patient_id": 999999}, 404), ({**base, "version": "v2"}, 422)):
        r = clinic.api("POST", "/sessions", json=body)
        assert r.status_code == code, (body, r.text)
    assert len(clinic.api("GET", "/sessions").json()) == before


def test_server_killed_mid_session_shows_interrupted_and_keeps_its_samples(clinic) -> None:
    sid = clinic.session("laptop", targets=LARGE)
    assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
    wait_for(lambda: clinic.api("GET", f"/sessions/{sid}/samples", params={"limit": 1, "offset": 60}).json()["rows"],
             timeout_s=30, what="two seconds of samples")
    clinic.proc.send_signal(signal.SIGKILL)
    killed = time.time()
    clinic.proc.wait()
    with sqlite3.connect(clinic.db) as conn:
        last = conn.execute("SELECT MAX(wall_t) FROM session_samples WHERE session_id = ?", (sid,)).fetchone()[0]
    assert killed - last <= 1.0, f"lost {killed - last:.2f} s of samples"
    clinic.start_server()
    clinic.login()
    s = clinic.api("GET", f"/sessions/{sid}").json()
    assert s["state"] == "interrupted"
    assert clinic.api("GET", f"/sessions/{sid}/events").json()[-1]["kind"] == "interrupted"


def test_robot_watchdog_holds_when_the_server_dies(clinic, kuka) -> None:
    sid = clinic.session("robot", kuka, targets=LARGE)
    assert clinic.api("POST", f"/sessions/{sid}/start").status_code == 200
    # Generous, as test_partition's: the session's first frames wait on its grid on a loaded machine.
    wait_for(lambda: _robot_modes(clinic.zenoh, kuka, 0.3)[-1][1] == "impedance", timeout_s=60, what="impedance")
    clinic.proc.send_signal(signal.SIGKILL)
    clinic.proc.wait()
    clinic.start_server()
    clinic.login()
    # No heartbeats from the dead server: the robot's own watchdog held it; it reconnects holding compliantly.
    wait_for(lambda: (_robot_modes(clinic.zenoh, kuka, 0.3) or [(0, "")])[-1][1] == "compliant_hold",
             timeout_s=30, what="robot in compliant hold")
    assert clinic.state(sid) == "interrupted"
