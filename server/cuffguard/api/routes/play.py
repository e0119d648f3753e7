"""The patient's game socket ``WS /api/v1/play/{token}``: their game only, and their inputs.

The token (from ``POST /sessions/{id}/join``) opens exactly one session until it ends or expires; it
is no login and opens no other route. Server → patient: ``board``, ``play_frame``, ``end``; patient →
server: ``pointer``/``layer`` (laptop), ``intent`` (robot/camera: forwarded to the device's ``input``
key), ``rating`` (0–10). Anything else is answered with an ``error``, counted, and the game goes on.
"""

from __future__ import annotations

import hashlib
import json
import math

from fastapi import APIRouter, WebSocket

from cuffguard.api.routes._live import stream_session
from cuffguard.session.runner import SessionRunner
from cuffguard.store.sessions import SessionRepository

router = APIRouter(tags=["play"])
MAX_TEXT = 4096
#: type → field → (kind, length) of each patient message (``shared/schemas/ws_play_input``).
INPUTS: dict[str, dict[str, tuple[str, int]]] = {
    "pointer": {"xy": ("vector", 2)},
    "layer": {"delta": ("step", 0)},
    "intent": {"pose_rad": ("vector", 3)},
    "rating": {"value": ("rating", 0)},
}
MODES_OF = {"pointer": ("laptop",), "layer": ("laptop",), "intent": ("robot", "camera"),
            "rating": ("robot", "camera", "laptop")}


def _number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def parse_input(text: str, mode: str | None) -> tuple[dict | None, str | None]:
    """(message, None) for a valid patient input, else (None, why)."""
    if len(text) > MAX_TEXT:
        return None, f"message longer than {MAX_TEXT} characters"
    try:
        msg = json.loads(text)
    except ValueError:
        return None, "not JSON"
    if not isinstance(msg, dict) or msg.get("type") not in INPUTS:
        return None, f"unknown message; expected type one of {sorted(INPUTS)}"
    kind = msg["type"]
    spec = INPUTS[kind]
    if set(msg) != {"type", *spec}:
        return None, f"{kind} takes exactly the fields {sorted(spec)}"
    for name, (check, n) in spec.items():
        value = msg[name]
        if check == "vector" and not (isinstance(value, list) and len(value) == n and all(map(_number, value))):
            return None, f"{kind}.{name} must be {n} finite numbers [rad]"
        if check == "step" and value not in (-1, 1):
            return None, f"{kind}.{name} must be -1 or 1"
        if check == "rating" and not (_number(value) and 0 <= value <= 10):
            return None, f"{kind}.{name} must be a number from 0 to 10"
    if mode is not None and mode not in MODES_OF[kind]:
        return None, f"{kind} is not an input of a {mode} session"
    return msg, None


@router.websocket("/play/{token}")
async def play(websocket: WebSocket, token: str) -> None:
    await websocket.accept()
    repo = SessionRepository(websocket.app.state.db)
    session_id = repo.session_of_token(hashlib.sha256(token.encode()).hexdigest()) if len(token) < 200 else None
    if session_id is None:
        await websocket.send_json({"type": "error", "detail": "invalid or expired link"})
        await websocket.close(code=4404)
        return
    rec = repo.get(session_id)
    mode = rec.mode if rec else None
    early_bad = [0]

    def on_text(text: str, runner: SessionRunner | None) -> dict | None:
        msg, why = parse_input(text, mode)
        if msg is None:
            if runner is not None:
                runner.count_bad_input()
            else:
                early_bad[0] += 1
            return {"type": "error", "detail": why}
        if runner is not None and not runner.ended:
            runner.submit(msg)
        return None

    await stream_session(websocket, websocket.app.state.sessions, session_id, clinician=False, on_text=on_text)
