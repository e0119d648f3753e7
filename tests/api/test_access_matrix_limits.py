"""Session expiry and the login rate limit, on a server of their own (a tiny idle timeout set through
``CUFFGUARD_SESSION_IDLE_S``; the rate limit counts per client address, so its attempts come from
distinct loopback addresses 127.0.0.x)."""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Iterator

import httpx
import pytest

from tests.helpers import TEST_PASSWORD, create_user, start_server, stop_process

pytestmark = pytest.mark.integration

IDLE_S = 4.0
API = "/api/v1"


@pytest.fixture(scope="module")
def srv(tmp_path_factory) -> Iterator[tuple[str, str]]:
    db = str(tmp_path_factory.mktemp("limits") / "limits.db")
    for email in ("x@clinic.test", "y@clinic.test", "z@clinic.test"):
        create_user(db, email)
    proc, base = start_server(db, {"CUFFGUARD_SESSION_IDLE_S": str(IDLE_S)})
    try:
        yield base, db
    finally:
        stop_process(proc)


def _from(base: str, address: str) -> httpx.Client:
    return httpx.Client(base_url=base + API, timeout=60, transport=httpx.HTTPTransport(local_address=address))


def _audit(db: str, action: str) -> list[tuple]:
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT user_id, allowed, detail FROM audit_log WHERE action = ? ORDER BY id",
                            (action,)).fetchall()


def test_an_idle_session_expires(srv) -> None:
    base, db = srv
    c = _from(base, "127.0.0.1")
    r = c.post("/auth/login", json={"email": "z@clinic.test", "password": TEST_PASSWORD})
    assert r.status_code == 200 and c.get("/auth/me").status_code == 200
    time.sleep(IDLE_S + 1.0)  # the behaviour under test is the passing of time itself
    before = len(_audit(db, "auth.denied"))
    r = c.get("/patients")
    assert r.status_code == 401
    denied = _audit(db, "auth.denied")[before:]
    assert len(denied) == 1 and denied[0][:2] == (None, 0) and "expired" in denied[0][2]
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM auth_sessions").fetchone()[0] == 0, "the record is gone"


def test_more_than_five_failures_per_email_or_per_address_get_429(srv) -> None:
    base, db = srv
    bad = {"email": "x@clinic.test", "password": "not-the-password"}
    c2 = _from(base, "127.0.0.2")
    assert [c2.post("/auth/login", json=bad).status_code for _ in range(5)] == [401] * 5
    # the same email from another address: limited per email, even with the right password
    r = _from(base, "127.0.0.3").post("/auth/login", json={**bad, "password": TEST_PASSWORD})
    assert r.status_code == 429 and 1 <= int(r.headers["Retry-After"]) <= 60
    assert "set-cookie" not in r.headers
    # one address trying many emails: limited per address, for every email
    c4 = _from(base, "127.0.0.4")
    codes = [c4.post("/auth/login", json={"email": f"n{i}@clinic.test", "password": "guess-guess-1"}).status_code
             for i in range(5)]
    assert codes == [401] * 5
    r = c4.post("/auth/login", json={"email": "y@clinic.test", "password": TEST_PASSWORD})
    assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1
    # another address and another email are not affected
    assert _from(base, "127.0.0.5").post("/auth/login", json={"email": "y@clinic.test",
                                                               "password": TEST_PASSWORD}).status_code == 200
    limited = _audit(db, "auth.rate_limited")
    assert len(limited) == 2 and all(row[1] == 0 for row in limited)
    assert len(_audit(db, "auth.login_failed")) == 10
