"""``POST /api/v1/auth/login``, ``GET /api/v1/auth/me``, ``POST /api/v1/auth/logout``."""

from __future__ import annotations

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
from cuffguard.store.users import MAX_PASSWORD_LENGTH, UserRepository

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
    role: str


class SessionOut(BaseModel):
    user: UserOut
    csrf_token: str


@router.post("/auth/login", response_model=SessionOut)
async def login(body: LoginIn, request: Request, response: Response, db: DbDep) -> dict:
    """Sign in: sets the ``cg_session`` cookie and answers the CSRF token for unsafe requests."""
    client = client_address(request)
    email = body.email.strip().lower()
    keys = [f"email:{email}", f"client:{client}"]
    limiter, audit = login_limiter(request), AuditRepository(db)
    retry = limiter.retry_after(keys)
    if retry is not None:
        audit.record(None, "auth.rate_limited", client=client, allowed=False, detail=f"email {email}")
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, "too many failed sign-ins; try again later",
                            headers={"Retry-After": str(retry)})
    users = UserRepository(db)
    user = await run_in_threadpool(users.authenticate, email, body.password)  # argon2: keep the loop free
    if user is None:
        limiter.failed(keys)
        audit.record(None, "auth.login_failed", client=client, allowed=False, detail=f"email {email}")
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, BAD_CREDENTIALS)
    settings = request.app.state.settings
    cookie, session = AuthSessionRepository(db).create(user.id, settings.session_absolute_s, client=client)
    response.set_cookie(SESSION_COOKIE, cookie, max_age=int(settings.session_absolute_s), path="/",
                        httponly=True, samesite="strict", secure=cookie_secure(request))
    # A readable hint (no secret: the HttpOnly cookie decides) that lets a page opened with only the
    # cookies — a new tab, a link — ask GET /auth/me instead of sending the clinician to /login.
    response.set_cookie(SIGNED_IN_HINT, "1", max_age=int(settings.session_absolute_s), path="/",
                        httponly=False, samesite="strict", secure=cookie_secure(request))
    response.headers["Cache-Control"] = "no-store"
    audit.record(user.id, "auth.login", client=client)
    return {"user": user.public(), "csrf_token": session.csrf_token}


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
