"""Who is asking: session cookies, CSRF, roles, patient access and the login rate limit.

- The session cookie ``cg_session`` (HttpOnly, SameSite=Strict, Secure over https) carries a random
  id; the server keeps its SHA-256 (:mod:`cuffguard.store.auth_sessions`).
- Unsafe methods (POST/PUT/PATCH/DELETE) authenticated by the cookie must send the session's CSRF
  token in ``X-CSRF-Token`` (compared in constant time), else 403.
- Every refused attempt (no/invalid/expired session, bad CSRF token, a patient the user may not
  open) leaves an audit row; so does every allowed access to patient data.
- Failed logins are counted in memory per email and per client address (one process; a restart
  forgets them); more than ``LOGIN_LIMIT`` within ``LOGIN_WINDOW_S`` → 429 with ``Retry-After``.
"""

from __future__ import annotations

import hmac
import math
import threading
import time
import urllib.parse
from collections import OrderedDict, deque
from typing import Annotated

from fastapi import Depends, HTTPException, Request, WebSocket, status

from cuffguard.store.audit import AuditRepository
from cuffguard.store.auth_sessions import AuthSession, AuthSessionRepository
from cuffguard.store.db import Database
from cuffguard.store.patients import Patient, PatientRepository
from cuffguard.store.users import User

SESSION_COOKIE = "cg_session"
CSRF_HEADER = "X-CSRF-Token"
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
LOGIN_LIMIT = 5
LOGIN_WINDOW_S = 60.0
NOT_SIGNED_IN = "not signed in (or the session has ended): sign in at POST /api/v1/auth/login"
PATIENT_NOT_FOUND = "patient not found"


def client_address(conn: Request | WebSocket) -> str | None:
    return conn.client.host if conn.client else None


def _path_patient_id(conn: Request | WebSocket) -> int | None:
    value = conn.path_params.get("patient_id")
    try:
        return None if value is None else int(value)
    except (TypeError, ValueError):
        return None


def _resolve(conn: Request | WebSocket) -> tuple[AuthSession, User] | None:
    cookie = conn.cookies.get(SESSION_COOKIE)
    if not cookie or len(cookie) > 256:
        return None
    settings = conn.app.state.settings
    return AuthSessionRepository(conn.app.state.db).resolve(cookie, idle_s=settings.session_idle_s)


def same_origin(conn: Request | WebSocket) -> bool:
    """False when a browser's ``Origin`` names another site than this server's ``Host`` (cross-site form
    posts and WebSocket upgrades); requests without ``Origin`` (tests, tools) pass: cookies decide."""
    origin = conn.headers.get("origin")
    if origin is None:
        return True
    o = urllib.parse.urlsplit(origin)
    return o.scheme in ("http", "https") and o.netloc.lower() == conn.headers.get("host", "").lower()


def signed_in(request: Request) -> bool:
    """Whether the request carries a valid (unexpired) sign-in cookie; for page loads, no audit."""
    return _resolve(request) is not None


def _deny(conn: Request | WebSocket, user_id: int | None, action: str, reason: str) -> None:
    method = getattr(conn, "method", "WS")
    AuditRepository(conn.app.state.db).record(user_id, action, patient_id=_path_patient_id(conn),
                                              client=client_address(conn), allowed=False,
                                              detail=f"{method} {conn.url.path}: {reason}")


def current_user(request: Request) -> User:
    """The signed-in user (401 otherwise); unsafe methods also need the session's CSRF token (403)."""
    found = _resolve(request)
    if found is None:
        reason = "no session cookie" if SESSION_COOKIE not in request.cookies else "unknown or expired session"
        _deny(request, None, "auth.denied", reason)
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, NOT_SIGNED_IN)
    session, user = found
    if request.method in UNSAFE_METHODS:
        sent = request.headers.get(CSRF_HEADER, "")
        if not hmac.compare_digest(sent.encode(), session.csrf_token.encode()):
            _deny(request, user.id, "csrf.denied", "missing X-CSRF-Token" if not sent else "wrong X-CSRF-Token")
            raise HTTPException(status.HTTP_403_FORBIDDEN,
                                f"missing or wrong {CSRF_HEADER} header (the csrf_token from the login answer)")
    request.state.auth_session = session
    return user


def admin_user(request: Request, user: Annotated[User, Depends(current_user)]) -> User:
    if not user.is_admin:
        _deny(request, user.id, "admin.denied", "admin role required")
        raise HTTPException(status.HTTP_403_FORBIDDEN, "this needs an admin account")
    return user


CurrentUserDep = Annotated[User, Depends(current_user)]
AdminDep = Annotated[User, Depends(admin_user)]


async def websocket_user(websocket: WebSocket) -> User | None:
    """The user of the upgrade request's session cookie, or None (the caller closes with 4401).

    A refused upgrade is audited. Browsers do not send a SameSite=Strict cookie on a cross-site
    upgrade, which is what keeps another site's page from opening the stream."""
    found = _resolve(websocket)
    if found is None:
        _deny(websocket, None, "auth.denied", "websocket without a valid session")
        return None
    return found[1]


def require_patient(db: Database, user: User, patient_id: int, action: str, client: str | None) -> Patient:
    """The patient when ``user`` may open it (shared with them or theirs), audited either way;
    otherwise HTTPException(404) — the same answer as for an id that does not exist."""
    patients = PatientRepository(db)
    patient = patients.get(patient_id)
    allowed = patient is not None and patients.access_role(patient_id, user.id) is not None
    AuditRepository(db).record(user.id, action, patient_id=patient_id, client=client, allowed=allowed,
                               detail=None if allowed else ("no such patient" if patient is None else "not shared"))
    if not allowed:
        raise HTTPException(status.HTTP_404_NOT_FOUND, PATIENT_NOT_FOUND)
    assert patient is not None
    return patient


def cookie_secure(request: Request) -> bool:
    forced = request.app.state.settings.cookie_secure
    return request.url.scheme == "https" if forced is None else bool(forced)


class LoginRateLimiter:
    """Failed-login counter per key ("email:…", "client:…") over a sliding window, in memory.

    Thread-safe; at most ``max_keys`` keys are kept (the least recently failed are forgotten)."""

    def __init__(self, limit: int = LOGIN_LIMIT, window_s: float = LOGIN_WINDOW_S, max_keys: int = 10_000) -> None:
        self.limit, self.window_s, self.max_keys = limit, window_s, max_keys
        self._failures: OrderedDict[str, deque[float]] = OrderedDict()
        self._lock = threading.Lock()

    def retry_after(self, keys: list[str], now: float | None = None) -> int | None:
        """Seconds until a login for these keys is accepted again, or None when it may go ahead."""
        now = time.monotonic() if now is None else now
        wait = 0.0
        with self._lock:
            for key in keys:
                times = self._prune(key, now)
                if len(times) >= self.limit:
                    # (t − now) + window, not t + window − now: at t == now the latter can round to
                    # just above the window and report window + 1 s (hypothesis found t = now).
                    wait = max(wait, (times[-self.limit] - now) + self.window_s)
        return max(1, math.ceil(wait)) if wait > 0 else None

    def failed(self, keys: list[str], now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        with self._lock:
            for key in keys:
                times = self._failures.setdefault(key, deque())
                times.append(now)
                self._failures.move_to_end(key)
                while len(times) > self.limit:
                    times.popleft()
            while len(self._failures) > self.max_keys:
                self._failures.popitem(last=False)

    def _prune(self, key: str, now: float) -> deque[float]:
        times = self._failures.get(key, deque())
        while times and times[0] <= now - self.window_s:
            times.popleft()
        return times


def login_limiter(request: Request) -> LoginRateLimiter:
    """The app's limiter (created on first use, one per app)."""
    state = request.app.state
    with _LIMITER_LOCK:
        limiter = getattr(state, "login_limiter", None)
        if limiter is None:
            limiter = state.login_limiter = LoginRateLimiter()
    return limiter


_LIMITER_LOCK = threading.Lock()
