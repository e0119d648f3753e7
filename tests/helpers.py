"""Polling with a deadline (instead of sleep-and-hope) and process helpers for tests."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def wait_for(condition: Callable[[], T], timeout_s: float = 10.0, interval_s: float = 0.02,
             what: str = "condition") -> T:
    """Return the first truthy value of ``condition()``; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    last_error: Exception | None = None
    while time.monotonic() < deadline:
        try:
            value = condition()
            if value:
                return value
        except Exception as exc:  # the thing polled may not be up yet
            last_error = exc
        time.sleep(interval_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}" +
                         (f" (last error: {last_error})" if last_error else ""))


def stop_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


TEST_PASSWORD = "correct-horse-battery-staple"


def create_user(db_path, email: str, role: str = "clinician", password: str = TEST_PASSWORD,
                name: str = "") -> int:
    """Create an account directly in the sqlite file (the server may be running on it); its id."""
    from cuffguard.store.db import Database
    from cuffguard.store.users import UserRepository

    db = Database(db_path)
    try:
        repo = UserRepository(db)
        existing = repo.by_email(email)
        return existing.id if existing else repo.create(email, password, role=role, display_name=name).id
    finally:
        db.close()


def login(base_url: str, email: str, password: str = TEST_PASSWORD, timeout_s: float = 60.0):
    """An ``httpx.Client`` signed in as ``email`` (session cookie set, ``X-CSRF-Token`` header sent).

    ``base_url`` is the server root (``http://127.0.0.1:PORT``); the client's ``.cookies`` also serve
    for WebSockets via :func:`ws_headers`."""
    import httpx

    client = httpx.Client(base_url=base_url, timeout=timeout_s)
    r = client.post("/api/v1/auth/login", json={"email": email, "password": password})
    if r.status_code != 200:
        client.close()
        raise AssertionError(f"login {email}: {r.status_code} {r.text}")
    client.headers["X-CSRF-Token"] = r.json()["csrf_token"]
    return client


def ws_headers(client) -> dict[str, str]:
    """Headers for ``websockets.connect(url, additional_headers=...)`` carrying the client's session."""
    return {"Cookie": f"cg_session={client.cookies['cg_session']}"}


def start_server(db_path, env: dict[str, str] | None = None, *extra: str) -> tuple[subprocess.Popen, str]:
    """A real ``cuffguard server`` process on free loopback ports over ``db_path``; (process, base URL).

    ``env`` adds ``CUFFGUARD_*`` settings (e.g. a tiny ``CUFFGUARD_SESSION_IDLE_S``). Stop it with
    :func:`stop_process`."""
    import os

    import httpx

    from tests.conftest import CUFFGUARD, free_port

    port, zport = free_port(), free_port()
    proc = subprocess.Popen([*CUFFGUARD, "server", "--port", str(port), "--listen", f"tcp/127.0.0.1:{zport}",
                             "--db", str(db_path), "--log-level", "warning", *extra],
                            env={**os.environ, **(env or {})})
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: proc.poll() is not None or httpx.get(base + "/api/v1/health", timeout=2).status_code == 200,
                 timeout_s=90, what="server health")  # generous: a loaded CI machine
    except AssertionError:
        stop_process(proc)
        raise
    if proc.poll() is not None:
        raise AssertionError(f"server exited with {proc.returncode}")
    return proc, base
