"""Live sessions: ``POST/GET /api/v1/sessions``, ``GET /sessions/{id}``, ``POST …/start|pause|resume|stop``,
``GET …/samples?format=csv|json``, ``GET …/events``, ``POST …/join`` and ``WS …/live`` (clinicians).

Only clinicians the session's patient is shared with may touch a session; anyone else gets 404, as for
an id that does not exist. Every access, allowed or denied, is audited with the session id.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import secrets
import time
from collections.abc import Iterator
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request, WebSocket, status
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, ConfigDict, Field

from cuffguard.api.deps import DbDep
from cuffguard.api.routes._live import stream_session
from cuffguard.api.routes.calibrations import check_camera_session
from cuffguard.api.security import CurrentUserDep, client_address, websocket_user
from cuffguard.session.config import SessionConfig
from cuffguard.session.device_setup import robot_setup
from cuffguard.session.manager import SessionManager
from cuffguard.store.audit import AuditRepository
from cuffguard.store.db import Database
from cuffguard.store.patients import Patient, PatientRepository
from cuffguard.store.samples import SampleRepository
from cuffguard.store.sessions import SessionRecord, SessionRepository
from cuffguard.store.users import User

router = APIRouter(tags=["sessions"])
NOT_FOUND = "session not found"
#: Which device kinds can drive which session mode.
DEVICE_KINDS = {"robot": ("robot",), "camera": ("angles", "skeleton")}


class SessionIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    patient_id: int
    device_id: str | None = None
    mode: Literal["robot", "camera", "laptop"]
    targets: dict[str, float]
    version: Literal["controller", "baseline"] = "controller"
    balancer: Literal["thesis", "predictive"] = "predictive"
    margin: float = Field(0.05, allow_inf_nan=False)
    max_duration_s: float = Field(900.0, allow_inf_nan=False)
    rating_period_s: float = Field(60.0, allow_inf_nan=False)
    seed: int | None = None
    robot_setup: dict | None = None
    calibration_id: int | None = None


def _sessions(request: Request | WebSocket) -> SessionManager:
    return request.app.state.sessions


def _hash(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def open_session(db: Database, user: User, session_id: int, action: str,
                 client: str | None) -> tuple[SessionRecord, Patient]:
    """The session and its patient when ``user`` may open it (audited); HTTPException(404) otherwise."""
    rec = SessionRepository(db).get(session_id)
    patients = PatientRepository(db)
    patient = None if rec is None else patients.get(rec.patient_id)
    allowed = patient is not None and patients.access_role(patient.id, user.id) is not None
    AuditRepository(db).record(user.id, action, patient_id=None if rec is None else rec.patient_id,
                               session_id=session_id, client=client, allowed=allowed,
                               detail=None if allowed else ("no such session" if rec is None else "not shared"))
    if not allowed or rec is None or patient is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, NOT_FOUND)
    return rec, patient


def _check_patient(db: Database, user: User, patient_id: int, client: str | None) -> Patient:
    patients = PatientRepository(db)
    patient = patients.get(patient_id)
    allowed = patient is not None and patients.access_role(patient_id, user.id) is not None
    AuditRepository(db).record(user.id, "session.create", patient_id=patient_id, client=client, allowed=allowed,
                               detail=None if allowed else "patient not found or not shared")
    if not allowed or patient is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "patient not found")
    return patient


def _state(request: Request, rec: SessionRecord) -> dict:
    return SessionRepository(request.app.state.db).get(rec.id).to_api()  # type: ignore[union-attr]


@router.post("/sessions", status_code=status.HTTP_201_CREATED)
def create_session(body: SessionIn, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    try:
        cfg = SessionConfig.from_json(body.model_dump())
    except (ValueError, TypeError) as exc:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY, str(exc)) from None
    patient = _check_patient(db, user, body.patient_id, client_address(request))
    if body.mode == "laptop":
        device_id = None
    else:
        if body.device_id is None:
            raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY, f"a {body.mode} session needs a device_id")
        state = request.app.state.hub.latest(body.device_id)
        if state is None:
            raise HTTPException(status.HTTP_404_NOT_FOUND, f"device {body.device_id!r} not found")
        if state.kind != "unknown" and state.kind not in DEVICE_KINDS[body.mode]:
            raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY,
                                f"device {body.device_id!r} is a {state.kind} device, not usable for {body.mode}")
        device_id = body.device_id
    if body.mode == "robot":
        try:
            robot_setup(cfg.robot_setup, patient.upper_arm_m)
        except (ValueError, TypeError) as exc:
            raise HTTPException(status.HTTP_422_UNPROCESSABLE_ENTITY, str(exc)) from None
    if body.mode == "camera":
        check_camera_session(db, patient, cfg.calibration_id, state.kind)  # 422: no T_max, foreign calibration
    models = _sessions(request).models
    rec = SessionRepository(db).create(patient.id, device_id, body.mode, cfg.to_json(), dict(models.versions),
                                       user.id)
    AuditRepository(db).record(user.id, "session.created", patient_id=patient.id, session_id=rec.id,
                               client=client_address(request))
    _sessions(request).prepare(rec, patient)  # a new robot set-up's reach map starts computing now
    return rec.to_api()


@router.get("/sessions")
def list_sessions(request: Request, user: CurrentUserDep, db: DbDep,
                  patient_id: Annotated[int | None, Query()] = None) -> list[dict]:
    repo = SessionRepository(db)
    if patient_id is not None:
        _check_list(db, user, patient_id, client_address(request))
        return [r.to_api() for r in repo.list(patient_id)]
    mine = {p.id for p in PatientRepository(db).list_for(user.id, include_archived=True)}
    AuditRepository(db).record(user.id, "session.list", client=client_address(request))
    return [r.to_api() for r in repo.list() if r.patient_id in mine]


def _check_list(db: Database, user: User, patient_id: int, client: str | None) -> None:
    patients = PatientRepository(db)
    allowed = patients.get(patient_id) is not None and patients.access_role(patient_id, user.id) is not None
    AuditRepository(db).record(user.id, "session.list", patient_id=patient_id, client=client, allowed=allowed)
    if not allowed:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "patient not found")


@router.get("/sessions/{session_id}")
def get_session(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    rec, _ = open_session(db, user, session_id, "session.read", client_address(request))
    return rec.to_api()


@router.post("/sessions/{session_id}/start")
def start_session(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    rec, patient = open_session(db, user, session_id, "session.start", client_address(request))
    try:
        _sessions(request).start(rec, patient)
    except (ValueError, RuntimeError) as exc:
        raise HTTPException(status.HTTP_409_CONFLICT, str(exc)) from None
    return _state(request, rec)


def _control(session_id: int, action: str, request: Request, user: User, db: Database) -> dict:
    rec, _ = open_session(db, user, session_id, f"session.{action}", client_address(request))
    runner = _sessions(request).get(session_id)
    if runner is None:
        if action == "stop" and rec.state == "created":
            SessionRepository(db).update(rec.id, state="stopped", ended_at=time.time(),
                                         result={"end_reason": "stopped before start"})
            SessionRepository(db).expire_tokens(rec.id)
            return _state(request, rec)
        raise HTTPException(status.HTTP_409_CONFLICT, f"session is {rec.state}")
    why = runner.request(action)
    if why is not None:
        raise HTTPException(status.HTTP_409_CONFLICT, why)
    return _state(request, rec)


@router.post("/sessions/{session_id}/pause")
def pause_session(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    return _control(session_id, "pause", request, user, db)


@router.post("/sessions/{session_id}/resume")
def resume_session(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    return _control(session_id, "resume", request, user, db)


@router.post("/sessions/{session_id}/stop")
def stop_session(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    return _control(session_id, "stop", request, user, db)


def _csv_cell(x: float) -> str:
    return "" if not math.isfinite(x) else repr(float(x))


@router.get("/sessions/{session_id}/samples", response_model=None, responses={200: {
    "description": "JSON: a page of rows; CSV: every row, streamed, one header naming columns and units",
    "content": {"application/json": {}, "text/csv": {"schema": {"type": "string"}}}}})
def session_samples(session_id: int, request: Request, user: CurrentUserDep, db: DbDep,
                    format: Annotated[Literal["csv", "json"], Query()] = "json",
                    offset: Annotated[int, Query(ge=0, le=2**63 - 1)] = 0,
                    limit: Annotated[int, Query(ge=1, le=10000)] = 1000) -> dict | StreamingResponse:
    rec, _ = open_session(db, user, session_id, f"session.samples.{format}", client_address(request))
    samples = SampleRepository(db)
    if format == "json":
        rows = samples.page(rec.id, offset, limit)
        more = len(rows) == limit and samples.count(rec.id) > offset + limit
        return {"columns": rec.columns, "rows": rows, "next_offset": offset + len(rows) if more else None}

    def lines() -> Iterator[str]:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(rec.columns)  # one header row; units are the name suffixes (_s, _rad, _n)
        for k, row in enumerate(samples.iter_rows(rec.id), 1):
            writer.writerow([_csv_cell(x) for x in row])
            if k % 500 == 0:
                yield buf.getvalue()
                buf.seek(0)
                buf.truncate()
        yield buf.getvalue()

    return StreamingResponse(lines(), media_type="text/csv",
                             headers={"Content-Disposition": f'attachment; filename="session-{rec.id}.csv"'})


@router.get("/sessions/{session_id}/events")
def session_events(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> list[dict]:
    rec, _ = open_session(db, user, session_id, "session.events", client_address(request))
    return SampleRepository(db).events(rec.id)


def new_join_token() -> str:
    """A random URL-safe token of 256 bits that does not start with "-": join tokens go on command
    lines (``cuffguard patient-bot --token …``), where a leading dash reads as an option — one token
    in 64 did, and the bot refused it. (Dropping those costs under 0.03 bits.)"""
    while True:
        token = secrets.token_urlsafe(32)
        if not token.startswith("-"):
            return token


@router.post("/sessions/{session_id}/join")
def join_link(session_id: int, request: Request, user: CurrentUserDep, db: DbDep) -> dict:
    """A patient link: a random 256-bit token, stored hashed, valid until the session ends (≤ 12 h)."""
    rec, _ = open_session(db, user, session_id, "session.join_link", client_address(request))
    if rec.state not in ("created", "running", "paused"):
        raise HTTPException(status.HTTP_409_CONFLICT, f"session is {rec.state}")
    token = new_join_token()
    ttl = request.app.state.settings.join_token_ttl_s
    SessionRepository(db).add_join_token(rec.id, _hash(token), time.time() + ttl, user.id)
    return {"token": token, "url": f"/play/{token}"}


@router.websocket("/sessions/{session_id}/live")
async def live(websocket: WebSocket, session_id: int) -> None:
    """The clinician's stream: board, session frames (≤ 30 Hz, newest wins) and events."""
    user = await websocket_user(websocket)
    await websocket.accept()
    if user is None:
        await websocket.close(code=4401)
        return
    try:
        open_session(websocket.app.state.db, user, session_id, "session.live", client_address(websocket))
    except HTTPException:
        await websocket.send_json({"type": "error", "detail": NOT_FOUND})
        await websocket.close(code=4404)
        return
    await stream_session(websocket, _sessions(websocket), session_id, clinician=True)
