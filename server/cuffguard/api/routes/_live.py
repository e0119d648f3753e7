"""The WebSocket stream of one session, shared by the clinician's ``…/live`` and the patient's ``/play/{token}``.

The runner thread calls a tiny notifier (``loop.call_soon_threadsafe``) after each frame or event;
this coroutine then sends the newest frame (the runner makes them at 30 Hz; bursts are capped,
:class:`RateCap`; frames in between are skipped, never queued), a ``board`` first whenever the board
or the player's layer changed since this client's last one, and (clinicians) the events. A session
not started yet is waited for.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import deque
from collections.abc import Callable

from fastapi import WebSocket, WebSocketDisconnect

from cuffguard.session.frames import play_frame
from cuffguard.session.manager import SessionManager
from cuffguard.session.runner import SessionRunner
from cuffguard.store.sessions import ENDED, SessionRepository

MAX_RATE_HZ = 30.0
BURST_HEADROOM = 1.2
#: Patient messages handled by ``on_text``: returns an error message to send back, or None.
TextHandler = Callable[[str, "SessionRunner | None"], "dict | None"]


async def _receive(websocket: WebSocket, manager: SessionManager, session_id: int,
                   on_text: TextHandler | None) -> None:
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        while True:
            text = await websocket.receive_text()
            if on_text is None:  # the clinician's stream takes no messages: say so and count it
                runner = manager.get(session_id)
                if runner is not None:
                    runner.count_bad_input()
                await websocket.send_json({"type": "error", "detail": "this stream takes no messages"})
                continue
            reply = on_text(text, manager.get(session_id))
            if reply is not None:
                await websocket.send_json(reply)


async def _wait_runner(websocket: WebSocket, manager: SessionManager, session_id: int,
                       receiver: asyncio.Task) -> SessionRunner | None:
    repo = SessionRepository(websocket.app.state.db)
    while not receiver.done():
        runner = manager.get(session_id)
        if runner is not None:
            return runner
        rec = repo.get(session_id)
        if rec is None or rec.state in ENDED:
            return None
        await asyncio.sleep(0.2)
    return None


async def stream_session(websocket: WebSocket, manager: SessionManager, session_id: int, *, clinician: bool,
                         on_text: TextHandler | None = None) -> None:
    receiver = asyncio.create_task(_receive(websocket, manager, session_id, on_text))
    remove: Callable[[], None] | None = None
    try:
        runner = await _wait_runner(websocket, manager, session_id, receiver)
        if runner is None:
            if not receiver.done():
                rec = SessionRepository(websocket.app.state.db).get(session_id)
                result = (rec.result if rec else None) or {}
                await websocket.send_json({"type": "end", "score": float(result.get("score", 0.0)),
                                           "end_reason": str(result.get("end_reason", "ended"))}
                                          if not clinician else {"type": "error", "detail": "session has ended"})
                await websocket.close()
            return
        loop = asyncio.get_running_loop()
        fresh = asyncio.Event()

        def notify() -> None:
            loop.call_soon_threadsafe(fresh.set)

        remove = runner.subscribe(notify)
        _, cursor = runner.events_since(0)
        if clinician:
            cursor = 0  # a clinician joining late sees what happened so far
        await _pump(websocket, runner, fresh, receiver, clinician, cursor)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        if remove is not None:
            remove()
        receiver.cancel()


class RateCap:
    """At most ``rate_hz`` sends in any one-second window, as a guard against bursts only.

    The runner makes the frames at 30 Hz (``TICK_S``); a cap at exactly that rate, whether as an even
    spacing or per second, is a queue loaded to 100 %: after one late frame every later frame was held
    back by the same delay (measured: +20 ms at p50). So the stream caps at ``BURST_HEADROOM`` × 30
    per second and the runner's schedule keeps the average at 30 Hz."""

    def __init__(self, rate_hz: float) -> None:
        self.n, self.sent = int(rate_hz), deque[float]()

    def wait_s(self, now: float) -> float:
        """Seconds to wait before the next send at ``now`` (monotonic) may go."""
        while self.sent and now - self.sent[0] >= 1.0 - 1e-6:
            self.sent.popleft()
        return 0.0 if len(self.sent) < self.n else self.sent[0] + 1.0 - now

    def record(self, now: float) -> None:
        self.sent.append(now)


async def _pump(websocket: WebSocket, runner: SessionRunner, fresh: asyncio.Event, receiver: asyncio.Task,
                clinician: bool, cursor: int) -> None:
    last_seq, last_board = -1, None
    cap = RateCap(MAX_RATE_HZ * BURST_HEADROOM)
    while not receiver.done():
        fresh.clear()
        if clinician:
            events, cursor = runner.events_since(cursor)
            for ev in events:
                await websocket.send_json({"type": "event", **ev})
        frame = runner.latest_frame()
        if frame is not None and frame["seq"] != last_seq:
            wait = cap.wait_s(time.monotonic())
            if wait > 0:
                await asyncio.sleep(wait)
                frame = runner.latest_frame() or frame  # newest wins
            board = runner.board()
            if board is not None and (board["board_seq"], board["layer"]) != last_board:
                await websocket.send_json(board)
                last_board = (board["board_seq"], board["layer"])
            await websocket.send_json(frame if clinician else play_frame(frame))
            last_seq = frame["seq"]
            cap.record(time.monotonic())
            if runner.ended and frame["state"] == runner.state and not clinician:
                await websocket.send_json({"type": "end", "score": frame["score"],
                                           "end_reason": runner.end_reason or runner.state})
                await websocket.close()
                return
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(fresh.wait(), timeout=1.0)
