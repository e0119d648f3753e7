"""``POST /api/v1/auth/login``, ``GET /api/v1/auth/me``, ``POST /api/v1/auth/logout``."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException, Request, Response, status
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, ConfigDict, Field

from cuffguard.api.deps import DbDep
from cuffguard.api.security import (
    SESSION_COOKIE,
    CurrentUserDep,
    client_address,
    cookie_secure,
    login_limiter,
)
from cuffguard.store.audit import AuditRepository
from cuffguard.store.auth_sessions import AuthSessionRepository
from cuffguard.store.db import Database
from cuffguard.store.users import MAX_PASSWORD_LENGTH, User, UserRepository

#: Name of the readable "someone signed in here" cookie (value "1"; never a credential).
SIGNED_IN_HINT = "cg_signed_in"

router = APIRouter(tags=["auth"])
BAD_CREDENTIALS = "wrong email or password"


class LoginIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    email: str = Field(min_length=1, max_length=254)
    password: str = Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)


class UserOut(BaseModel):
    id: int
    email: str
    display_name: str
    role: Literal["clinician", "admin"]


class SessionOut(BaseModel):
    user: UserOut
    csrf_token: str


async def check_credentials(request: Request, db: Database, email: str, password: str) -> User:
    """The user for ``email``/``password`` (argon2 off the loop), or HTTPException 429 (rate limit) /
    401; failures are rate-limited per email and per client and audited. Shared by the JSON sign-in
    and the HTML form (:mod:`cuffguard.api.routes.login_form`)."""
    client = client_address(request)
    email = email.strip().lower()
    keys = [f"email:{email}", f"client:{client}"]
    limiter, audit = login_limiter(request), AuditRepository(db)
    retry = limiter.retry_after(keys)
    if retry is not None:
        audit.record(None, "auth.rate_limited", client=client, allowed=False, detail=f"email {email}")
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, "too many failed sign-ins; try again later",
                            headers={"Retry-After": str(retry)})
    user = await run_in_threadpool(UserRepository(db).authenticate, email, password)  # argon2: keep the loop free
    if user is None:
        limiter.failed(keys)
        audit.record(None, "auth.login_failed", client=client, allowed=False, detail=f"email {email}")
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, BAD_CREDENTIALS)
    return user


def start_session(request: Request, db: Database, user: User, response: Response) -> str:
    """Create the sign-in session, set its cookies on ``response``, audit; returns the CSRF token."""
    client = client_address(request)
    settings = request.app.state.settings
    cookie, session = AuthSessionRepository(db).create(user.id, settings.session_absolute_s, client=client)
    response.set_cookie(SESSION_COOKIE, cookie, max_age=int(settings.session_absolute_s), path="/",
                        httponly=True, samesite="strict", secure=cookie_secure(request))
    # A readable hint (no secret: the HttpOnly cookie decides) that lets a page opened with only the
    # cookies — a new tab, a link, the form sign-in's redirect — ask GET /auth/me instead of /login.
    response.set_cookie(SIGNED_IN_HINT, "1", max_age=int(settings.session_absolute_s), path="/",
                        httponly=False, samesite="strict", secure=cookie_secure(request))
    response.headers["Cache-Control"] = "no-store"
    AuditRepository(db).record(user.id, "auth.login", client=client)
    return session.csrf_token


@router.post("/auth/login", response_model=SessionOut)
async def login(body: LoginIn, request: Request, response: Response, db: DbDep) -> dict:
    """Sign in: sets the ``cg_session`` cookie and answers the CSRF token for unsafe requests."""
    user = await check_credentials(request, db, body.email, body.password)
    return {"user": user.public(), "csrf_token": start_session(request, db, user, response)}


@router.get("/auth/me", response_model=SessionOut)
def me(user: CurrentUserDep, request: Request, response: Response) -> dict:
    """Who is signed in, with the session's CSRF token (a reloaded page gets it back here)."""
    response.headers["Cache-Control"] = "no-store"
    return {"user": user.public(), "csrf_token": request.state.auth_session.csrf_token}


@router.post("/auth/logout", status_code=status.HTTP_204_NO_CONTENT)
def logout(user: CurrentUserDep, request: Request, db: DbDep) -> Response:
    AuthSessionRepository(db).delete(request.cookies[SESSION_COOKIE])
    AuditRepository(db).record(user.id, "auth.logout", client=client_address(request))
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    response.delete_cookie(SESSION_COOKIE, path="/", httponly=True, samesite="strict", secure=cookie_secure(request))
    response.delete_cookie(SIGNED_IN_HINT, path="/", samesite="strict", secure=cookie_secure(request))
    return response
