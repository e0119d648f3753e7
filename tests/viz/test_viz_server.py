"""The viser server in-process: tickets bind a connection to a session, scenes send only what changed."""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Iterator

import pytest
import websockets

from cuffguard.viz.fake import FakeSource, demo_board
from cuffguard.viz.server import VizServer, camera_message, decode_batch, subprotocol
from tests.helpers import wait_for


class Viewer:
    """A headless viser client on its own thread (sends the camera message, keeps every batch)."""

    def __init__(self, url: str) -> None:
        self.url, self.batches = url, []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self._thread.start()

    async def _main(self) -> None:
        async with websockets.connect(self.url, subprotocols=[subprotocol()], max_size=None) as ws:
            await ws.send(camera_message())
            while not self._stop.is_set():
                with contextlib.suppress(TimeoutError):
                    self.batches.append(decode_batch(await asyncio.wait_for(ws.recv(), timeout=0.1)))

    def names(self) -> set[str]:
        return {m.get("name") for b in list(self.batches) for m in b if m.get("name")}

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


@pytest.fixture
def viz() -> Iterator[VizServer]:
    with VizServer(rate_hz=30.0, muscle_directions=None) as server:
        yield server


def test_a_ticket_binds_one_connection_and_no_ticket_gets_no_scene(viz):
    source = FakeSource(mode="laptop", session_id=5)
    source.set_pose([0.4, 0.8, 0.0])
    ticket = viz.issue_ticket(5, source)
    first = Viewer(viz.upstream_ws(ticket))
    try:
        wait_for(lambda: viz.clients() == {0: 5}, what="the ticketed viewer's scene")
        wait_for(lambda: "/cg/h/humerus" in first.names(), what="the arm in the first viewer's scene")
        again, bare = Viewer(viz.upstream_ws(ticket)), Viewer(f"ws://127.0.0.1:{viz.port}/")
        try:  # both connect (viser knows nothing of tickets), but neither gets a scene
            wait_for(lambda: len(again.batches) and len(bare.batches), what="the other viewers' first batches")
            assert viz.clients() == {0: 5}
        finally:
            again.close()
            bare.close()
    finally:
        first.close()
    wait_for(lambda: not viz.clients(), what="the scene to go with its viewer")


def test_scene_sends_only_what_changed(viz):
    source = FakeSource(mode="robot", session_id=2)
    source.set_pose([0.5, 0.9, 0.1])
    viewer = Viewer(viz.upstream_ws(viz.issue_ticket(2, source)))
    try:
        wait_for(lambda: viz.clients(), what="the viewer's scene")
        scene = viz.scene_of(next(iter(viz.clients())))
        assert scene is not None
        wait_for(lambda: scene.frames_applied >= 1, what="the first frame applied")
        assert not scene.tick()  # nothing new: nothing sent (an idle viewer costs a dict lookup)
        assert not scene.grid.visible
        source.set_board(demo_board(layer=0))
        wait_for(lambda: scene.grid.visible, what="the grid after the first board")
        assert len(scene.grid.points) == 25 * 33
        assert "/cg/robot" in viewer.names() and "/cg/h/cuff" in viewer.names()
        applied = scene.frames_applied
        source.set_pose([0.9, 1.1, 0.2])
        wait_for(lambda: scene.frames_applied > applied, what="the new pose applied")
        wait_for(lambda: any(m.get("type") == "SetOrientationMessage" and m.get("name") == "/cg/h"
                             for b in viewer.batches[-5:] for m in b), what="the arm frame turned")
    finally:
        viewer.close()


def test_the_server_refuses_to_bind_beyond_loopback():
    with pytest.raises(ValueError, match="loopback"):
        VizServer(host="0.0.0.0")
    with pytest.raises(ValueError, match="rate_hz"):
        VizServer(rate_hz=120.0)
