"""The sign-in page's native form post (``POST /login``) on a real server: redirects, cookies, refusals."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from urllib.parse import parse_qs, urlsplit

import httpx
import pytest

from cuffguard.api.routes.login_form import safe_next
from tests.helpers import TEST_PASSWORD, create_user, start_server, stop_process

pytestmark = pytest.mark.integration

FORM = {"Content-Type": "application/x-www-form-urlencoded"}


@pytest.fixture(scope="module")
def srv(tmp_path_factory) -> Iterator[tuple[str, str]]:
    db = str(tmp_path_factory.mktemp("form") / "form.db")
    for email in ("f@clinic.test", "g@clinic.test"):
        create_user(db, email)
    proc, base = start_server(db)
    try:
        yield base, db
    finally:
        stop_process(proc)


def _client(base: str, address: str = "127.0.0.1") -> httpx.Client:
    return httpx.Client(base_url=base, timeout=60, follow_redirects=False,
                        transport=httpx.HTTPTransport(local_address=address))


def _sessions(db: str) -> int:
    with sqlite3.connect(db) as conn:
        return int(conn.execute("SELECT COUNT(*) FROM auth_sessions").fetchone()[0])


def test_a_form_sign_in_redirects_to_next_and_the_app_gets_its_token(srv) -> None:
    base, _ = srv
    c = _client(base)
    origin = {"Origin": base, **FORM}
    r = c.post("/login", content="email=F%40clinic.test&password=" + TEST_PASSWORD + "&next=%2Fsessions%2F7",
               headers=origin)
    assert r.status_code == 303 and r.headers["location"] == "/sessions/7"
    assert {"cg_session", "cg_signed_in"} <= set(c.cookies.keys())
    me = c.get("/api/v1/auth/me")
    assert me.status_code == 200 and me.json()["user"]["email"] == "f@clinic.test" and me.json()["csrf_token"]


def test_wrong_password_goes_back_to_the_form_with_the_reason_and_no_cookie(srv) -> None:
    base, db = srv
    before = _sessions(db)
    c = _client(base, "127.0.0.6")
    r = c.post("/login", data={"email": "g@clinic.test", "password": "not-it-at-all", "next": "/devices"})
    assert r.status_code == 303
    loc = urlsplit(r.headers["location"])
    assert loc.path == "/login" and parse_qs(loc.query) == {"error": ["credentials"], "next": ["/devices"]}
    assert "cg_session" not in c.cookies and _sessions(db) == before


def test_another_sites_form_is_refused_and_signs_nobody_in(srv) -> None:
    base, db = srv
    before = _sessions(db)
    r = _client(base).post("/login", data={"email": "g@clinic.test", "password": TEST_PASSWORD},
                           headers={"Origin": "https://evil.example"})
    assert r.status_code == 403 and "set-cookie" not in r.headers and _sessions(db) == before


@pytest.mark.parametrize(("headers", "body", "status"), [
    ({"Content-Type": "application/json"}, b'{"email": "g@clinic.test"}', 415),
    (FORM, b"email=" + b"a" * 5000, 413),
    (FORM, b"\xff\xfe=\xff", 400),
])
def test_malformed_forms_get_a_clear_error(srv, headers, body, status) -> None:
    base, db = srv
    before = _sessions(db)
    r = _client(base).post("/login", content=body, headers=headers)
    assert r.status_code == status and r.json()["detail"] and _sessions(db) == before


def test_a_missing_field_goes_back_to_the_form(srv) -> None:
    r = _client(srv[0]).post("/login", data={"email": "g@clinic.test"})
    assert r.status_code == 303 and parse_qs(urlsplit(r.headers["location"]).query)["error"] == ["missing"]


def test_the_form_shares_the_json_sign_ins_rate_limit(srv) -> None:
    base, _ = srv
    c = _client(base, "127.0.0.7")
    for _ in range(5):
        c.post("/login", data={"email": "g@clinic.test", "password": "wrong-wrong-1"})
    r = c.post("/login", data={"email": "g@clinic.test", "password": TEST_PASSWORD})
    assert parse_qs(urlsplit(r.headers["location"]).query)["error"] == ["rate"] and "cg_session" not in c.cookies


@pytest.mark.parametrize(("raw", "expected"), [
    ("/patients/3", "/patients/3"), ("//evil.example/x", "/patients"), ("https://evil.example", "/patients"),
    ("/\\evil.example", "/patients"), ("/login?next=/x", "/patients"), ("", "/patients"), (None, "/patients"),
])
def test_next_is_a_same_site_path(raw, expected) -> None:
    assert safe_next(raw) == expected
