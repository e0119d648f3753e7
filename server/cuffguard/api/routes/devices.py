"""``GET /api/v1/devices`` and the live stream ``WS /api/v1/devices/{device_id}/live``."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Literal

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import BaseModel

from cuffguard.api.deps import HubDep, WsHubDep
from cuffguard.api.security import CurrentUserDep, websocket_user
from cuffguard.session.device_setup import device_state_payload

router = APIRouter(tags=["devices"])


class Device(BaseModel):
    id: str
    kind: str
    online: bool
    last_seen: float | None
    rate_hz: float
    #: Robots only: "reported" (the robot sent its set-up), "none" (it sent none: robot sessions use the
    #: lab's default set-up) or "pending" (its info has not arrived yet); null for other devices.
    setup: Literal["reported", "none", "pending"] | None = None


@router.get("/devices", response_model=list[Device])
def list_devices(hub: HubDep, user: CurrentUserDep) -> list[dict]:
    return hub.devices()


@router.websocket("/devices/{device_id}/live")
async def live(websocket: WebSocket, device_id: str, hub: WsHubDep) -> None:
    """Stream the device's newest state: a frame as soon as a sample arrives, at most ``ws_rate_hz``
    frames per second; samples in between are skipped (newest wins), so nothing queues up."""
    user = await websocket_user(websocket)
    await websocket.accept()
    if user is None:  # accepted first so that the client sees the close code
        await websocket.close(code=4401, reason="not signed in")
        return
    if not hub.exists(device_id):
        await websocket.send_json({"type": "error", "detail": f"unknown device {device_id!r}"})
        await websocket.close(code=4404)
        return
    period = 1.0 / websocket.app.state.settings.ws_rate_hz
    loop = asyncio.get_running_loop()
    fresh = asyncio.Event()

    def wake() -> None:  # on a Zenoh thread: hand over to the event loop
        loop.call_soon_threadsafe(fresh.set)

    remove = hub.listen(device_id, wake)
    last: tuple | None = None
    receiver = asyncio.create_task(_drain(websocket))
    try:
        while not receiver.done():
            state = device_state_payload(hub.latest(device_id))
            marker = None if state is None else (state["seq"], state["online"])
            if state is not None and marker != last:
                await websocket.send_json(state)
                last = marker
                await asyncio.sleep(period)  # the rate limit: at most one frame per screen refresh
            fresh.clear()
            # Wake on the next sample, or after a second to notice a device that went silent.
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(fresh.wait(), timeout=1.0)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        remove()
        receiver.cancel()


async def _drain(websocket: WebSocket) -> None:
    """Read (and ignore) client frames so a closed socket ends the stream promptly."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        while True:
            await websocket.receive_text()
