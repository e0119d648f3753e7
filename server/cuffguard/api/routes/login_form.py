"""``POST /login``: the sign-in page's HTML form, for a browser (not part of the JSON API).

The dashboard's sign-in form submits natively (a full page load, no script needed): it works before
the app's script has loaded, password managers see a real form post, and the browser lands on the
page it came for with the session cookies set; the app then asks ``GET /api/v1/auth/me`` for its CSRF
token (the readable ``cg_signed_in`` hint tells it to). Same checks as ``POST /api/v1/auth/login``
(:func:`cuffguard.api.routes.auth.check_credentials`: rate limit, argon2, audit).

Answers are ``303 See Other`` redirects: to ``next`` (same-site paths only) on success, back to
``/login?error=…&next=…`` otherwise. Against login CSRF (another site signing a browser in to the
attacker's account), a request whose ``Origin`` is not this server's own is refused with 403; browsers
always send ``Origin`` on a form POST.
"""

from __future__ import annotations

from urllib.parse import parse_qs, urlencode

from fastapi import APIRouter, HTTPException, Request, status
from fastapi.responses import RedirectResponse, Response
from pydantic import ValidationError

from cuffguard.api.deps import DbDep
from cuffguard.api.routes.auth import LoginIn, check_credentials, start_session
from cuffguard.api.security import same_origin

router = APIRouter()
#: A sign-in form is three short fields; anything longer is refused unread.
MAX_FORM_BYTES = 4096
FORM_TYPE = "application/x-www-form-urlencoded"


def safe_next(value: str | None) -> str:
    """A same-site path to return to (never another origin, never /login itself); default /patients."""
    v = (value or "").strip()
    if not v.startswith("/") or v.startswith("//") or v.startswith("/\\") or v.startswith("/login"):
        return "/patients"
    return v


def _back_to_login(error: str, next_path: str) -> RedirectResponse:
    query = urlencode({"error": error, "next": next_path})
    return RedirectResponse(f"/login?{query}", status_code=status.HTTP_303_SEE_OTHER,
                            headers={"Cache-Control": "no-store"})


@router.post("/login", include_in_schema=False)
async def login_form(request: Request, db: DbDep) -> Response:
    if not same_origin(request):
        raise HTTPException(status.HTTP_403_FORBIDDEN, "sign-in from another site refused")
    if request.headers.get("content-type", "").split(";")[0].strip().lower() != FORM_TYPE:
        raise HTTPException(status.HTTP_415_UNSUPPORTED_MEDIA_TYPE, f"the sign-in form posts {FORM_TYPE}")
    body = await request.body()
    if len(body) > MAX_FORM_BYTES:
        raise HTTPException(status.HTTP_413_REQUEST_ENTITY_TOO_LARGE, "sign-in form too large")
    try:
        fields = parse_qs(body.decode("utf-8"), max_num_fields=8, strict_parsing=False)
    except (UnicodeDecodeError, ValueError):
        raise HTTPException(status.HTTP_400_BAD_REQUEST, "malformed sign-in form") from None
    next_path = safe_next((fields.get("next") or [""])[0])
    try:  # the JSON sign-in's own model: same field limits
        body_in = LoginIn(email=(fields.get("email") or [""])[0], password=(fields.get("password") or [""])[0])
    except ValidationError:
        return _back_to_login("missing", next_path)
    try:
        user = await check_credentials(request, db, body_in.email, body_in.password)
    except HTTPException as exc:
        return _back_to_login("rate" if exc.status_code == status.HTTP_429_TOO_MANY_REQUESTS else "credentials",
                              next_path)
    response = RedirectResponse(next_path, status_code=status.HTTP_303_SEE_OTHER)
    start_session(request, db, user, response)
    return response
