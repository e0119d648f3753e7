"""The access matrix over a real server process and a real sqlite file: anonymous, clinician A,
clinician B and an admin (made with ``cuffguard users create``) against own, shared and foreign
patients, with forged, logged-out and CSRF-less requests. Every refused attempt must read nothing
and leave an audit row."""

from __future__ import annotations

import asyncio
import secrets
import sqlite3
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass

import httpx
import pytest
import websockets

from cuffguard.api.security import NOT_SIGNED_IN
from tests.conftest import CUFFGUARD
from tests.helpers import TEST_PASSWORD, login, start_server, stop_process

pytestmark = pytest.mark.integration

A, B, ADMIN = "a@clinic.test", "b@clinic.test", "root@clinic.test"
API = "/api/v1"


def patient(code: str, **over) -> dict:
    return {"code": code, "side": "right", "sex": "male", "mass_kg": 71.1, "upper_arm_m": 0.275,
            "forearm_m": 0.26, "hand_m": 0.21, **over}


@dataclass
class Clinic:
    base: str
    db_path: str
    a: httpx.Client
    b: httpx.Client
    admin: httpx.Client
    ids: dict[str, int]
    pa1: int  # A's own
    pa2: int  # A's, shared with B
    pb: int  # B's own

    def audit_after(self, last_id: int) -> list[dict]:
        with sqlite3.connect(self.db_path) as conn:
            conn.row_factory = sqlite3.Row
            return [dict(r) for r in conn.execute("SELECT * FROM audit_log WHERE id > ? ORDER BY id", (last_id,))]

    def last_audit_id(self) -> int:
        with sqlite3.connect(self.db_path) as conn:
            return conn.execute("SELECT COALESCE(MAX(id), 0) FROM audit_log").fetchone()[0]

    def anonymous(self, address: str = "127.0.0.1", **kw) -> httpx.Client:
        return httpx.Client(base_url=self.base, timeout=60, transport=httpx.HTTPTransport(local_address=address),
                            **kw)


def _create_users_cli(db: str, accounts: list[tuple[str, str]]) -> None:
    """``cuffguard users create`` for each (email, role), all at once (they share the fresh file)."""
    procs = [subprocess.Popen([*CUFFGUARD, "users", "create", email, "--role", role, "--password-stdin",
                               "--db", db], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for email, role in accounts]
    for proc in procs:
        out, err = proc.communicate(TEST_PASSWORD + "\n", timeout=120)
        assert proc.returncode == 0 and "created" in out, err


@pytest.fixture(scope="module")
def clinic(tmp_path_factory) -> Iterator[Clinic]:
    db = str(tmp_path_factory.mktemp("clinic") / "clinic.db")
    _create_users_cli(db, [(A, "clinician"), (B, "clinician"), (ADMIN, "admin")])
    proc, base = start_server(db)
    clients = [login(base, email) for email in (A, B, ADMIN)]
    try:
        a, b, admin = clients
        ids = {email: c.get(API + "/auth/me").json()["user"]["id"] for email, c in zip((A, B, ADMIN), clients,
                                                                                       strict=True)}
        pa1 = a.post(API + "/patients", json=patient("A-1")).json()["id"]
        pa2 = a.post(API + "/patients", json=patient("A-2", sex="female")).json()["id"]
        pb = b.post(API + "/patients", json=patient("B-1", side="left")).json()["id"]
        assert a.post(f"{API}/patients/{pa2}/clinicians", json={"email": B}).status_code == 200
        yield Clinic(base, db, a, b, admin, ids, pa1, pa2, pb)
    finally:
        for c in clients:
            c.close()
        stop_process(proc)


def _routes(pid: int) -> list[tuple[str, str, dict | None]]:
    return [("GET", "/devices", None), ("GET", "/auth/me", None), ("POST", "/auth/logout", None),
            ("GET", "/users", None), ("POST", "/users", {"email": "x@y.z", "password": "p" * 12}),
            ("POST", "/users/1/disable", None), ("GET", "/audit", None), ("GET", "/patients", None),
            ("POST", "/patients", patient("ANON")), ("GET", f"/patients/{pid}", None),
            ("PATCH", f"/patients/{pid}", {"mass_kg": 80.0}), ("POST", f"/patients/{pid}/archive", None),
            ("GET", f"/patients/{pid}/calibrations", None), ("GET", f"/patients/{pid}/clinicians", None),
            ("POST", f"/patients/{pid}/clinicians", {"email": B})]


def _assert_no_patient_data(r: httpx.Response) -> None:
    assert "A-1" not in r.text and "mass_kg" not in r.text, r.text


def test_anonymous_gets_401_everywhere_but_health_and_each_attempt_is_audited(clinic: Clinic) -> None:
    anon = clinic.anonymous()
    assert anon.get(API + "/health").status_code == 200
    for method, path, body in _routes(clinic.pa1):
        before = clinic.last_audit_id()
        r = anon.request(method, API + path, json=body)
        assert r.status_code == 401, (method, path, r.status_code)
        assert r.json() == {"detail": NOT_SIGNED_IN}
        _assert_no_patient_data(r)
        rows = clinic.audit_after(before)
        assert len(rows) == 1 and rows[0]["user_id"] is None and rows[0]["allowed"] == 0, (path, rows)
        assert rows[0]["patient_id"] == (clinic.pa1 if path.startswith(f"/patients/{clinic.pa1}") else None)
    assert clinic.a.get(f"{API}/patients/{clinic.pa1}").json()["mass_kg"] == 71.1, "nothing was changed"


async def _ws_close_code(url: str, headers: dict | None = None) -> int:
    """The close code the server ends the stream with (frames before it are skipped)."""
    async with websockets.connect(url, additional_headers=headers) as ws:
        try:
            while True:
                await asyncio.wait_for(ws.recv(), timeout=10)
        except websockets.ConnectionClosed as closed:
            return closed.rcvd.code if closed.rcvd else -1


def test_device_websocket_without_a_session_closes_4401(clinic: Clinic) -> None:
    url = clinic.base.replace("http", "ws") + API + "/devices/sim-1/live"
    before = clinic.last_audit_id()
    assert asyncio.run(_ws_close_code(url)) == 4401
    assert asyncio.run(_ws_close_code(url, {"Cookie": "cg_session=" + secrets.token_urlsafe(32)})) == 4401
    assert [r["allowed"] for r in clinic.audit_after(before)] == [0, 0]
    # signed in: the device is unknown here, so the stream answers 4404 — past the auth check
    headers = {"Cookie": f"cg_session={clinic.a.cookies['cg_session']}"}
    assert asyncio.run(_ws_close_code(url, headers)) == 4404


def test_forged_cookies_read_nothing_and_are_audited(clinic: Clinic) -> None:
    with sqlite3.connect(clinic.db_path) as conn:
        stored_hash = conn.execute("SELECT id_hash FROM auth_sessions LIMIT 1").fetchone()[0]
    forged = [secrets.token_urlsafe(32), stored_hash, "x" * 300, clinic.a.cookies["cg_session"][:-2] + "AA"]
    for cookie in forged:
        for path in (f"/patients/{clinic.pa1}", "/patients", f"/patients/{clinic.pa1}/calibrations"):
            before = clinic.last_audit_id()
            r = clinic.anonymous(cookies={"cg_session": cookie}).get(API + path)
            assert r.status_code == 401
            _assert_no_patient_data(r)
            rows = clinic.audit_after(before)
            assert [(x["user_id"], x["allowed"], x["action"]) for x in rows] == [(None, 0, "auth.denied")]


def test_each_clinician_lists_only_their_patients_and_admins_none(clinic: Clinic) -> None:
    def listed(c: httpx.Client) -> set[int]:
        return {p["id"] for p in c.get(API + "/patients").json()}

    assert listed(clinic.a) == {clinic.pa1, clinic.pa2}
    assert listed(clinic.b) == {clinic.pa2, clinic.pb}
    assert listed(clinic.admin) == set()


@pytest.mark.parametrize("who, pid_name, allowed", [
    ("a", "pa1", True), ("a", "pa2", True), ("a", "pb", False), ("a", "missing", False),
    ("b", "pa1", False), ("b", "pa2", True), ("b", "pb", True),
    ("admin", "pa1", False), ("admin", "pa2", False), ("admin", "pb", False), ("admin", "missing", False),
])
def test_open_own_shared_and_foreign_patients(clinic: Clinic, who: str, pid_name: str, allowed: bool) -> None:
    client: httpx.Client = getattr(clinic, who)
    pid = 999_999 if pid_name == "missing" else getattr(clinic, pid_name)
    user_id = clinic.ids[{"a": A, "b": B, "admin": ADMIN}[who]]
    attempts = [("GET", f"/patients/{pid}", None, "patient.read"),
                ("GET", f"/patients/{pid}/calibrations", None, "calibration.list"),
                ("GET", f"/patients/{pid}/clinicians", None, "patient.clinicians")]
    if not allowed:  # writes to a foreign patient: refused the same way, nothing changes
        attempts += [("PATCH", f"/patients/{pid}", {"notes": "overwritten"}, "patient.update"),
                     ("POST", f"/patients/{pid}/archive", None, "patient.archive")]
    for method, path, body, action in attempts:
        before = clinic.last_audit_id()
        r = client.request(method, API + path, json=body)
        rows = clinic.audit_after(before)
        assert [(x["user_id"], x["patient_id"], x["action"], x["allowed"]) for x in rows] == [
            (user_id, pid, action, int(allowed))], (path, rows)
        if allowed:
            assert r.status_code == 200, (path, r.text)
        else:
            assert r.status_code == 404 and r.json() == {"detail": "patient not found"}, (path, r.text)
            _assert_no_patient_data(r)
    if not allowed and pid_name != "missing":
        owner = clinic.b if pid_name == "pb" else clinic.a
        p = owner.get(f"{API}/patients/{pid}").json()
        assert p["notes"] == "" and p["archived"] is False


def test_writes_sharing_and_archive(clinic: Clinic) -> None:
    a, b = clinic.a, clinic.b
    r = b.patch(f"{API}/patients/{clinic.pa2}", json={"tmax_nm": 42.0, "display_name": "Pat"})
    assert r.status_code == 200 and r.json()["tmax_nm"] == 42.0, "a shared clinician may edit"
    assert b.patch(f"{API}/patients/{clinic.pa2}", json={"tmax_nm": None}).json()["tmax_nm"] is None
    before = clinic.last_audit_id()
    r = b.post(f"{API}/patients/{clinic.pa2}/clinicians", json={"email": ADMIN})
    assert r.status_code == 403, "only the owner (or an admin) shares"
    assert [x["allowed"] for x in clinic.audit_after(before) if x["action"] == "patient.share"] == [1, 0]
    p3 = a.post(API + "/patients", json=patient("A-3")).json()["id"]
    assert a.post(f"{API}/patients/{p3}/archive").json()["archived"] is True
    assert p3 not in {p["id"] for p in a.get(API + "/patients").json()}
    assert p3 in {p["id"] for p in a.get(API + "/patients?include_archived=true").json()}
    assert a.post(API + "/patients", json=patient("A-1")).status_code == 409, "codes are unique"
    assert a.patch(f"{API}/patients/{p3}", json={"code": "B-1"}).status_code == 409
    # an admin shares a patient they cannot read; the clinician then can
    pb2 = b.post(API + "/patients", json=patient("B-2")).json()["id"]
    assert a.get(f"{API}/patients/{pb2}").status_code == 404
    r = clinic.admin.post(f"{API}/patients/{pb2}/clinicians", json={"user_id": clinic.ids[A]})
    assert r.status_code == 200 and {c["email"] for c in r.json()} == {A, B}
    assert a.get(f"{API}/patients/{pb2}").status_code == 200
    assert clinic.admin.get(f"{API}/patients/{pb2}").status_code == 404, "sharing is not reading"
    assert clinic.admin.post(f"{API}/patients/999999/clinicians", json={"user_id": 1}).status_code == 404
    assert b.post(f"{API}/patients/{pb2}/clinicians", json={"email": "nobody@clinic.test"}).status_code == 404
    assert b.post(f"{API}/patients/{pb2}/clinicians", json={}).status_code == 422
    assert clinic.admin.post(API + "/patients", json=patient("ADM-1")).status_code == 403


def _count_patients(db_path: str) -> int:
    with sqlite3.connect(db_path) as conn:
        return conn.execute("SELECT COUNT(*) FROM patients").fetchone()[0]


@pytest.mark.parametrize("field, value", [("mass_kg", 900), ("mass_kg", 19.9), ("upper_arm_m", 0.01),
                                          ("forearm_m", 27.0), ("hand_m", -0.2), ("tmax_nm", 1000.0),
                                          ("side", "up"), ("sex", "x"), ("code", "has space"),
                                          ("mass_kg", "71"), ("weight_lb", 150)])
def test_out_of_range_input_is_422_naming_the_field_and_nothing_is_stored(clinic: Clinic, field: str,
                                                                         value: object) -> None:
    before = _count_patients(clinic.db_path)
    r = clinic.a.post(API + "/patients", json={**patient(f"BAD-{secrets.token_hex(3)}"), field: value})
    assert r.status_code == 422, r.text
    assert field in [e["loc"][-1] for e in r.json()["detail"]]
    r = clinic.a.patch(f"{API}/patients/{clinic.pa1}", json={field: value})
    assert r.status_code == 422 and field in r.text
    assert _count_patients(clinic.db_path) == before
    assert clinic.a.get(f"{API}/patients/{clinic.pa1}").json()["mass_kg"] == 71.1


def test_csrf_token_is_required_for_unsafe_methods(clinic: Clinic) -> None:
    cookie = {"cg_session": clinic.a.cookies["cg_session"]}
    no_token = clinic.anonymous(cookies=cookie)
    wrong = clinic.anonymous(cookies=cookie, headers={"X-CSRF-Token": clinic.b.headers["X-CSRF-Token"]})
    before_n, before = _count_patients(clinic.db_path), clinic.last_audit_id()
    for c in (no_token, wrong):
        assert c.get(API + "/patients").status_code == 200, "safe methods need no token"
        assert c.post(API + "/patients", json=patient("CSRF-1")).status_code == 403
        assert c.patch(f"{API}/patients/{clinic.pa1}", json={"notes": "csrf"}).status_code == 403
        assert c.post(API + "/auth/logout").status_code == 403
    assert _count_patients(clinic.db_path) == before_n
    denied = [x for x in clinic.audit_after(before) if x["action"] == "csrf.denied"]
    assert len(denied) == 6 and {x["user_id"] for x in denied} == {clinic.ids[A]}
    assert clinic.a.get(API + "/auth/me").status_code == 200, "the session survived"


def test_login_answers_cookie_flags_and_same_401_for_unknown_email(clinic: Clinic) -> None:
    anon = clinic.anonymous(address="127.0.0.9")
    r = anon.post(API + "/auth/login", json={"email": A, "password": TEST_PASSWORD})
    body = r.json()
    assert set(body) == {"user", "csrf_token"} and set(body["user"]) == {"id", "email", "display_name", "role"}
    cookie = r.headers["set-cookie"].lower()
    assert "cg_session=" in cookie and "httponly" in cookie and "samesite=strict" in cookie and "path=/" in cookie
    assert "secure" not in cookie, "plain http: no Secure flag"
    r = clinic.anonymous().post(API + "/auth/login", json={"email": A, "password": TEST_PASSWORD},
                                headers={"X-Forwarded-Proto": "https"})  # a TLS proxy on 127.0.0.1 (trusted)
    assert "secure" in r.headers["set-cookie"].lower()
    wrong = anon.post(API + "/auth/login", json={"email": A, "password": "wrong-password-123"})
    unknown = anon.post(API + "/auth/login", json={"email": "nobody@clinic.test", "password": "wrong-password-123"})
    assert wrong.status_code == unknown.status_code == 401 and wrong.json() == unknown.json()
    assert "set-cookie" not in wrong.headers
    assert anon.post(API + "/auth/login", json={"email": A}).status_code == 422


def test_logout_ends_the_session(clinic: Clinic) -> None:
    c = login(clinic.base, B)
    cookie = c.cookies["cg_session"]
    assert c.get(API + "/auth/me").json()["user"]["email"] == B
    r = c.post(API + "/auth/logout")
    assert r.status_code == 204 and "max-age=0" in r.headers["set-cookie"].lower()
    before = clinic.last_audit_id()
    stale = clinic.anonymous(cookies={"cg_session": cookie})
    assert stale.get(API + "/auth/me").status_code == 401
    assert stale.get(f"{API}/patients/{clinic.pb}").status_code == 401
    assert [(x["action"], x["patient_id"]) for x in clinic.audit_after(before)] == [
        ("auth.denied", None), ("auth.denied", clinic.pb)]
    assert clinic.b.get(API + "/auth/me").status_code == 200, "other sessions of the user go on"


def test_admin_manages_users_and_reads_the_audit(clinic: Clinic) -> None:
    admin, a = clinic.admin, clinic.a
    assert a.get(API + "/users").status_code == 403 and a.get(API + "/audit").status_code == 403
    assert a.post(API + "/users", json={"email": "c@clinic.test", "password": TEST_PASSWORD}).status_code == 403
    assert {u["email"] for u in admin.get(API + "/users").json()} >= {A, B, ADMIN}
    r = admin.post(API + "/users", json={"email": "c@clinic.test", "password": "short"})
    assert r.status_code == 422 and "password" in r.text and "12" in r.text
    r = admin.post(API + "/users", json={"email": "c@clinic.test", "password": TEST_PASSWORD, "display_name": "C"})
    assert r.status_code == 201 and r.json()["role"] == "clinician" and "password" not in r.text
    cid = r.json()["id"]
    assert admin.post(API + "/users", json={"email": "C@clinic.test", "password": TEST_PASSWORD}).status_code == 409
    c = login(clinic.base, "c@clinic.test")
    assert admin.post(f"{API}/users/{cid}/disable").json()["disabled"] is True
    assert c.get(API + "/auth/me").status_code == 401, "disabling ends the sessions"
    r = clinic.anonymous(address="127.0.0.8").post(API + "/auth/login",
                                                   json={"email": "c@clinic.test", "password": TEST_PASSWORD})
    assert r.status_code == 401 and r.json() == {"detail": "wrong email or password"}
    assert admin.post(f"{API}/users/{clinic.ids[ADMIN]}/disable").status_code == 409
    assert admin.post(f"{API}/users/999999/disable").status_code == 404
    # the audit: B's denied read of A's patient, found by user and patient; time filters work
    assert clinic.b.get(f"{API}/patients/{clinic.pa1}").status_code == 404
    rows = admin.get(API + "/audit", params={"user_id": clinic.ids[B], "patient_id": clinic.pa1}).json()
    assert rows and rows[0]["allowed"] is False and rows[0]["action"] == "patient.read"
    assert all(x["user_id"] == clinic.ids[B] and x["patient_id"] == clinic.pa1 for x in rows)
    newest = rows[0]["t"]
    assert admin.get(API + "/audit", params={"since": newest + 3600}).json() == []
    assert len(admin.get(API + "/audit", params={"until": newest, "limit": 5}).json()) == 5
    assert admin.get(API + "/audit", params={"limit": 0}).status_code == 422


#: The only /api/v1 routes open without a session (the patient's game page uses its own link token).
PUBLIC = ("/api/v1/health", "/api/v1/auth/login", "/api/v1/play/")


def test_every_api_route_in_the_schema_needs_a_session(clinic: Clinic) -> None:
    """Whatever routes exist (this helper's or others'), anonymous calls under /api/v1 answer 401."""
    anon = clinic.anonymous()
    paths = anon.get("/openapi.json").json()["paths"]
    checked = 0
    for path, ops in paths.items():
        if not path.startswith("/api/v1/") or path.startswith(PUBLIC) or path in PUBLIC:
            continue
        concrete = "/".join("1" if part.startswith("{") else part for part in path.split("/"))
        for method in ops:
            if method.upper() not in ("GET", "POST", "PUT", "PATCH", "DELETE"):
                continue
            r = anon.request(method.upper(), concrete, json={})
            assert r.status_code == 401, (method, path, r.status_code, r.text[:200])
            checked += 1
    assert checked >= 15


@pytest.mark.parametrize("path", ["/patients/{big}", "/patients/{big}/calibrations", "/sessions/{big}",
                                  "/sessions/{big}/events"])
def test_ids_past_the_64_bit_range_are_404_not_500(clinic: Clinic, path: str) -> None:
    r = clinic.a.get(API + path.format(big=2**70))
    assert r.status_code == 404, r.text
    r = clinic.a.post(API + f"/patients/{clinic.pa1}/calibrations/fr-fit", json={"session_ids": [2**70]})
    assert r.status_code == 422 and "session_ids" in r.text
