"""/viz/<session_id>/ through a real server: refused without a cookie or for another clinician's
patient, and for the owner a viser scene that follows the session's pose."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time

import httpx
import pytest
import websockets

from cuffguard.viz.server import camera_message, decode_batch, subprotocol
from tests.helpers import ws_headers

pytestmark = pytest.mark.integration


def _ws_url(srv, sid: int) -> str:
    return f"ws://127.0.0.1:{srv.port}/viz/{sid}/"


async def _refused(url: str, headers: dict[str, str]) -> bool:
    try:
        async with websockets.connect(url, subprotocols=[subprotocol()], additional_headers=headers,
                                      open_timeout=10) as ws:
            await asyncio.wait_for(ws.recv(), timeout=5)
    except websockets.InvalidStatus as exc:
        return exc.response.status_code == 403  # closed before accept: the upgrade is refused
    except websockets.ConnectionClosed as exc:
        return exc.rcvd is not None and exc.rcvd.code in (4401, 4403, 4404)
    return False


def test_page_is_refused_without_a_cookie_and_for_a_foreign_or_missing_session(viz_server):
    sid = viz_server.create_session()
    assert httpx.get(f"{viz_server.base_url}/viz/{sid}/", timeout=10).status_code == 401
    assert viz_server.other.get(f"/viz/{sid}/").status_code == 404
    assert viz_server.owner.get("/viz/999999/").status_code == 404
    assert viz_server.other.get(f"/viz/{sid}/index.html").status_code == 404
    page = viz_server.owner.get(f"/viz/{sid}/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "<script" in page.text and "viser" in page.text.lower()
    redirect = viz_server.owner.get(f"/viz/{sid}", follow_redirects=False)
    assert redirect.status_code == 307 and redirect.headers["location"] == f"/viz/{sid}/"


def test_socket_is_refused_anonymous_foreign_and_cross_origin(viz_server):
    sid = viz_server.create_session()
    url = _ws_url(viz_server, sid)
    owner = ws_headers(viz_server.owner)

    async def main() -> list[bool]:
        return [await _refused(url, {}), await _refused(url, ws_headers(viz_server.other)),
                await _refused(url, {**owner, "Origin": "http://evil.example"}),
                await _refused(_ws_url(viz_server, 999999), owner)]

    assert asyncio.run(main()) == [True, True, True, True]


def _scene_names(batches: list[list[dict]]) -> set[str]:
    return {m.get("name") for batch in batches for m in batch if m.get("name")}


def _orientations(batches: list[list[dict]], name: str) -> list[tuple]:
    return [tuple(m["wxyz"]) for batch in batches for m in batch
            if m.get("type") == "SetOrientationMessage" and m.get("name") == name]


SCENE = {"/cg/thorax", "/cg/h/humerus", "/cg/h/forearm", "/cg/h/hand", "/cg/grid", "/cg/trail"}


def test_owner_gets_a_scene_that_follows_the_pose(viz_server):
    sid, token = viz_server.running_session()
    play_url = f"ws://127.0.0.1:{viz_server.port}/api/v1/play/{token}"

    async def main() -> tuple[list[list[dict]], list[list[dict]]]:
        async with websockets.connect(_ws_url(viz_server, sid), subprotocols=[subprotocol()], max_size=None,
                                      additional_headers=ws_headers(viz_server.owner)) as ws:
            assert ws.subprotocol == subprotocol()
            await ws.send(camera_message())
            before = await _collect(ws, lambda b: _scene_names(b) >= SCENE, 30.0)
            async with websockets.connect(play_url) as play:
                for k in range(20):  # drag the laptop pointer across the board
                    await play.send(json.dumps({"type": "pointer", "xy": [0.2 + 0.05 * k, 0.5 + 0.04 * k]}))
                    await asyncio.sleep(0.1)
                after = await _collect(ws, lambda b: len(set(_orientations(b, "/cg/h"))) >= 3, 30.0)
        return before, after

    before, after = asyncio.run(main())
    names = _scene_names(before)
    assert names >= SCENE
    assert "/cg/robot" not in names  # a laptop session has no robot
    turns = _orientations(after, "/cg/h")
    assert len(set(turns)) >= 3, f"the arm frame did not follow the pointer: {turns[:5]}"


async def _collect(ws, done, timeout_s: float) -> list[list[dict]]:
    """Decoded batches until ``done(batches)`` or the deadline."""
    out: list[list[dict]] = []
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not done(out):
        with contextlib.suppress(TimeoutError):
            out.append(decode_batch(await asyncio.wait_for(ws.recv(), timeout=0.3)))
    return out


@pytest.mark.parametrize("path", ["", "index.html"])
def test_static_files_come_from_viser(viz_server, path):
    sid = viz_server.create_session()
    r = viz_server.owner.get(f"/viz/{sid}/{path}")
    assert r.status_code == 200
    assert viz_server.owner.get(f"/viz/{sid}/no-such-file.js").status_code == 404
