"""``/viz/<session_id>/``: the 3D view, proxied to the loopback viser server behind the clinician's cookie.

- ``GET /viz/{id}/`` (and any file below it): viser's static client, fetched from the viser server with
  httpx, after the cookie (401) and the patient-access rule of the session's patient (404) allow it.
- ``WS /viz/{id}/`` (the viser client connects its WebSocket to the page's own path): the same checks
  (close 4401 / 4404; a cross-origin upgrade closes 4403), then a one-time ticket binds the upstream
  connection ``ws://127.0.0.1:<port>/?cg_ticket=…`` to the session's frame source, and both directions
  are relayed byte for byte until either side closes. See docs/architecture.md, "3D view".

A running session's source is its runner (``app.state.sessions.get(id)``); an ended one is reviewed from
its stored samples (:class:`~cuffguard.viz.source.ReviewSource`, scrubbed in time by the viewer).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import urllib.parse
from typing import TYPE_CHECKING, Any

import httpx
import numpy as np
import websockets
from fastapi import APIRouter, HTTPException, Request, WebSocket, status
from fastapi.responses import RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect

from cuffguard.api.security import CurrentUserDep, client_address, require_patient, same_origin, websocket_user
from cuffguard.store.db import Database
from cuffguard.viz.source import FrameSource, ReviewSource

if TYPE_CHECKING:
    from cuffguard.viz.server import VizServer

log = logging.getLogger(__name__)
router = APIRouter(include_in_schema=False)
SESSION_NOT_FOUND = "session not found"
#: Response headers passed through from viser's static server.
_PASS_HEADERS = ("content-type", "content-encoding", "content-length")


def _viz(app: Any) -> VizServer:
    viz = getattr(app.state, "viz", None)
    if viz is None:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, "the 3D view is not running on this server")
    return viz


def session_patient(app: Any, session_id: int) -> int | None:
    """The patient id of a session (running or stored), None if there is no such session."""
    from cuffguard.store.sessions import SessionRepository

    rec = SessionRepository(app.state.db).get(session_id)
    return None if rec is None else rec.patient_id


def frame_source(app: Any, session_id: int) -> FrameSource | None:
    """The running session's runner, else a review of its stored samples (None if there is no session)."""
    manager = getattr(app.state, "sessions", None)
    runner = manager.get(session_id) if manager is not None else None
    if runner is not None and not getattr(runner, "ended", False):
        return runner
    return stored_source(app.state.db, session_id)


def stored_source(db: Database, session_id: int) -> ReviewSource | None:
    from cuffguard.session.device_setup import robot_setup, setup_json
    from cuffguard.store.patients import PatientRepository
    from cuffguard.store.samples import SampleRepository
    from cuffguard.store.sessions import SessionRepository

    rec = SessionRepository(db).get(session_id)
    if rec is None:
        return None
    rows = list(SampleRepository(db).iter_rows(session_id))
    data = np.stack(rows) if rows else np.zeros((0, len(rec.columns)))
    patient = PatientRepository(db).get(rec.patient_id)
    geometry: dict[str, Any] = {"patient": patient}
    if rec.mode == "robot":  # the set-up as the runner used it: stored overrides over the lab defaults
        setup = robot_setup(rec.config.get("robot_setup"), getattr(patient, "upper_arm_m", None))
        geometry["robot_setup"] = setup_json(setup)
    try:
        return ReviewSource(rec.columns, data, geometry=geometry, mode=rec.mode, session_id=session_id)
    except ValueError:  # no pose columns stored (e.g. a session that never started)
        return ReviewSource(["t_s", "pe_rad", "se_rad", "ar_rad"], np.zeros((0, 4)), geometry=geometry,
                            mode=rec.mode, session_id=session_id)


def _authorise(app: Any, user: Any, session_id: int, action: str, client: str | None) -> None:
    patient_id = session_patient(app, session_id)
    if patient_id is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, SESSION_NOT_FOUND)
    require_patient(app.state.db, user, patient_id, action, client)


@router.get("/viz/{session_id}")
def viz_no_slash(session_id: int) -> RedirectResponse:
    """The viser client connects to its page's path: keep it at the trailing-slash URL."""
    return RedirectResponse(f"/viz/{session_id}/", status_code=status.HTTP_307_TEMPORARY_REDIRECT)


@router.get("/viz/{session_id}/")
@router.get("/viz/{session_id}/{path:path}")
async def viz_static(session_id: int, request: Request, user: CurrentUserDep, path: str = "") -> Response:
    viz = _viz(request.app)
    # viser's client is one self-contained index.html, so this is about one audited request per page open.
    await run_in_threadpool(_authorise, request.app, user, session_id, "viz.page", client_address(request))
    url = f"{viz.upstream_http}/{urllib.parse.quote(path)}"
    # Streamed raw, so a gzip body from viser reaches the browser still encoded (with its header).
    async with httpx.AsyncClient(timeout=10.0) as client, client.stream(
            "GET", url, headers={"Accept-Encoding": request.headers.get("accept-encoding", "identity")}) as upstream:
        body = b"".join([chunk async for chunk in upstream.aiter_raw()])
    if upstream.status_code != 200:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "no such file in the 3D view")
    headers = {k: v for k, v in upstream.headers.items() if k.lower() in _PASS_HEADERS}
    headers["Cache-Control"] = "private, no-cache"
    return Response(body, status_code=200, headers=headers)


@router.websocket("/viz/{session_id}/")
@router.websocket("/viz/{session_id}")  # the viser client drops the page path's trailing slash
async def viz_socket(websocket: WebSocket, session_id: int) -> None:
    if not same_origin(websocket):
        await websocket.close(code=4403)
        return
    user = await websocket_user(websocket)
    if user is None:
        await websocket.close(code=4401)
        return
    app = websocket.app
    try:
        await run_in_threadpool(_authorise, app, user, session_id, "viz.open", client_address(websocket))
        viz = _viz(app)
        source = await run_in_threadpool(frame_source, app, session_id)
        if source is None:
            raise HTTPException(status.HTTP_404_NOT_FOUND, SESSION_NOT_FOUND)
    except HTTPException as exc:
        await websocket.close(code=4404 if exc.status_code == 404 else 4503)
        return
    ticket = viz.issue_ticket(session_id, source)
    offered = list(websocket.scope.get("subprotocols") or [])
    try:
        upstream = await websockets.connect(viz.upstream_ws(ticket), subprotocols=offered or None,
                                            max_size=None, compression=None, open_timeout=5.0)
    except (OSError, websockets.WebSocketException, TimeoutError):
        log.exception("viz: cannot reach the viser server")
        await websocket.close(code=1011)
        return
    async with upstream:
        await websocket.accept(subprotocol=upstream.subprotocol)
        await _relay(websocket, upstream)


async def _relay(browser: WebSocket, upstream: Any) -> None:
    async def down() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await browser.send_bytes(message)
            else:
                await browser.send_text(message)

    async def up() -> None:
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, websockets.ConnectionClosed,
                                     RuntimeError):
                await task
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await browser.close()
