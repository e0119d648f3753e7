"""The access matrix extended to live sessions: a clinician of another patient reads nothing of a session
— not the session, its samples (JSON, CSV), events, join link, controls, live socket or 3D view — and a
join token opens its own session's game only. Every foreign attempt answers 404 / closes 4404."""

from __future__ import annotations

import json

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from cuffguard.bench._stack import PASSWORD, Stack
from tests.reliability.test_kill9 import FAST

pytestmark = [pytest.mark.integration, pytest.mark.reliability]
OTHER = "other@clinic.test"


def _other_clinician(db_path) -> None:
    from cuffguard.store.db import Database
    from cuffguard.store.users import UserRepository

    db = Database(db_path)
    try:
        UserRepository(db).create(OTHER, PASSWORD, role="clinician", display_name="Other")
    finally:
        db.close()


def _ws_close_code(url: str, cookie: str | None) -> int | None:
    headers = {"Cookie": cookie} if cookie else {}
    try:
        with connect(url, additional_headers=headers, open_timeout=10) as ws:
            while True:
                msg = json.loads(ws.recv(timeout=10))
                assert msg.get("type") in ("error",), f"a foreign socket got data: {msg.get('type')}"
    except ConnectionClosed as closed:
        return closed.rcvd.code if closed.rcvd else None


def test_a_foreign_clinician_reads_nothing_of_a_session(tmp_path) -> None:
    stack = Stack(tmp_path)
    try:
        stack.start_server(env=FAST)
        _other_clinician(stack.db_path)
        sid, token = stack.create_session(None, "laptop", max_duration_s=120.0)
        stack.start_session(sid)
        other = httpx.Client(base_url=stack.base_url + "/api/v1", timeout=20)
        r = other.post("/auth/login", json={"email": OTHER, "password": PASSWORD})
        r.raise_for_status()
        other.headers["X-CSRF-Token"] = r.json()["csrf_token"]
        pid = stack.patient_id
        reads = [("GET", f"/sessions/{sid}"), ("GET", f"/sessions/{sid}/samples?format=json"),
                 ("GET", f"/sessions/{sid}/samples?format=csv"), ("GET", f"/sessions/{sid}/events"),
                 ("POST", f"/sessions/{sid}/join"), ("POST", f"/sessions/{sid}/pause"),
                 ("POST", f"/sessions/{sid}/stop"), ("GET", f"/sessions?patient_id={pid}"),
                 ("GET", f"/patients/{pid}")]
        foreign = {f"{m} {p}": other.request(m, p).status_code for m, p in reads}
        assert set(foreign.values()) == {404}, foreign
        assert sid not in [s["id"] for s in other.get("/sessions").json()]
        viz = other.get(stack.base_url + f"/viz/{sid}/")
        assert viz.status_code in (404, 503), viz.status_code
        cookie_other = "; ".join(f"{k}={v}" for k, v in other.cookies.items())
        ws = stack.base_url.replace("http://", "ws://")
        assert _ws_close_code(f"{ws}/api/v1/sessions/{sid}/live", cookie_other) == 4404
        assert _ws_close_code(f"{ws}/api/v1/sessions/{sid}/live", None) == 4401
        assert _ws_close_code(f"{ws}/api/v1/play/{token[:-2]}xx", None) in (4401, 4404)
        # the owner still sees everything, and the session ran on untouched by the attempts
        assert stack.api("GET", f"/sessions/{sid}")["state"] == "running"
        with connect(f"{ws}/api/v1/play/{token}", open_timeout=10) as play:
            kinds = {json.loads(play.recv(timeout=10))["type"] for _ in range(3)}
        assert kinds <= {"board", "play_frame"} and "play_frame" in kinds
        other.close()
    finally:
        stack.close()
