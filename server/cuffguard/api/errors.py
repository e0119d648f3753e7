"""The error responses every ``/api/v1`` route may give, declared once for the OpenAPI document.

FastAPI documents only a route's success and its request-validation 422; the API also answers
400 (a body that is not JSON), 401 (not signed in), 403 (CSRF token or role), 404 (not found, or not
yours: the same answer), 409 (state conflicts), 422 (validation, also raised by routes with a
one-line ``detail``) and 429 (sign-in rate limit). Declaring them keeps the schema honest for
clients and for schemathesis (``tests/reliability/test_openapi_fuzz.py``), which fails on
undocumented status codes.
"""

from __future__ import annotations

from typing import Any

from fastapi import Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel


class ValidationIssue(BaseModel):
    """One of FastAPI's request-validation errors (it may carry more keys: ``input``, ``ctx``, ``url``)."""

    loc: list[str | int]
    msg: str
    type: str


class ErrorOut(BaseModel):
    """``detail``: one readable line, or (request validation) a list of FastAPI's error objects."""

    detail: str | list[ValidationIssue]


ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorOut, "description": "the request body could not be parsed"},
    401: {"model": ErrorOut, "description": "not signed in, or the sign-in expired"},
    403: {"model": ErrorOut, "description": "missing or wrong X-CSRF-Token, or the role does not allow it"},
    404: {"model": ErrorOut, "description": "no such resource, or not one this user may open"},
    409: {"model": ErrorOut, "description": "the resource is in a state that does not allow this"},
    422: {"model": ErrorOut, "description": "the request is invalid"},
    429: {"model": ErrorOut, "description": "too many failed sign-ins; see Retry-After"},
}


def out_of_range_id(request: Request, exc: Exception) -> JSONResponse:
    """An id past sqlite's 64-bit INTEGER range names nothing that can exist: the same 404 as any
    unknown id (rather than a 500 from the driver). Other overflows are real errors and re-raised."""
    if "SQLite INTEGER" not in str(exc):
        raise exc
    return JSONResponse({"detail": "not found"}, status_code=404)
