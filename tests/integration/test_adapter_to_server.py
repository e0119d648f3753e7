"""Adapter process → Zenoh over loopback → server process → REST and WebSocket."""

from __future__ import annotations

import asyncio
import itertools
import json
import signal
import sqlite3
import time

import pytest
import websockets

from cuffguard.bus.connection import BusConfig, open_connection
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.integration


def test_synthetic_device_appears_streams_and_goes_offline_when_killed(server) -> None:
    adapter = server.start_adapter("synthetic", "synth-a", "--rate-hz", "50")
    try:
        dev = wait_for(lambda: server.devices().get("synth-a", {}).get("online") and server.devices()["synth-a"],
                       timeout_s=20, what="synth-a online")
        wait_for(lambda: server.devices()["synth-a"]["kind"] == "angles", what="kind from the info queryable")
        rate = wait_for(lambda: 40 <= server.devices()["synth-a"]["rate_hz"] <= 60 and
                        server.devices()["synth-a"]["rate_hz"], timeout_s=10, what="~50 Hz")
        assert dev["last_seen"] is not None and rate > 0
    finally:
        adapter.send_signal(signal.SIGKILL)
        adapter.wait()
    killed = time.monotonic()
    wait_for(lambda: not server.devices()["synth-a"]["online"], timeout_s=1.0, interval_s=0.01,
             what="offline within one second of the kill")
    assert time.monotonic() - killed <= 1.0
    with sqlite3.connect(server.db_path) as conn:
        events = [r[0] for r in conn.execute("SELECT event FROM device_events WHERE device_id='synth-a' ORDER BY id")]
    assert events[0] == "online"
    wait_for(lambda: _events(server.db_path, "synth-a")[-1] == "offline", timeout_s=10, what="offline event stored")


def _events(db_path: str, device_id: str) -> list[str]:
    with sqlite3.connect(db_path) as conn:
        return [r[0] for r in conn.execute("SELECT event FROM device_events WHERE device_id=? ORDER BY id",
                                           (device_id,))]


def test_websocket_streams_newest_state(server) -> None:
    adapter = server.start_adapter("synthetic", "synth-ws", "--rate-hz", "200")
    try:
        wait_for(lambda: server.devices().get("synth-ws", {}).get("online"), timeout_s=20, what="synth-ws online")
        frames = asyncio.run(_collect(server.base_url.replace("http", "ws") + "/api/v1/devices/synth-ws/live", 40,
                                     server.ws_headers()))
    finally:
        stop_process(adapter)
    seqs = [f["seq"] for f in frames]
    assert all(b > a for a, b in itertools.pairwise(seqs)), "frames must carry strictly newer states"
    # 200 Hz in, screen rate out: newest wins, states in between are skipped rather than queued.
    assert seqs[-1] - seqs[0] > len(seqs) - 1
    assert all(f["type"] == "device_state" and f["device_id"] == "synth-ws" for f in frames)
    assert len({tuple(f["angles_rad"]) for f in frames}) > 10, "the angles move"


async def _collect(url: str, n: int, headers: dict[str, str]) -> list[dict]:
    out = []
    async with websockets.connect(url, additional_headers=headers) as ws:
        while len(out) < n:
            out.append(json.loads(await asyncio.wait_for(ws.recv(), timeout=10)))
    return out


def test_unknown_device_websocket_gets_an_error(server) -> None:
    async def go() -> tuple[dict, int]:
        async with websockets.connect(server.base_url.replace("http", "ws") + "/api/v1/devices/nobody/live",
                                      additional_headers=server.ws_headers()) as ws:
            first = json.loads(await ws.recv())
            try:
                await ws.recv()
            except websockets.ConnectionClosed as closed:
                return first, closed.rcvd.code if closed.rcvd else -1
            return first, 0

    first, code = asyncio.run(go())
    assert first["type"] == "error" and "nobody" in first["detail"]
    assert code == 4404


def test_malformed_payloads_are_counted_not_fatal(server) -> None:
    before = server.get("/api/v1/health").json()["rejected_payloads"]
    with open_connection(BusConfig(connect=(server.zenoh_endpoint,))) as session:
        pub = session.declare_publisher("cuffguard/device/garbage-1/angles")
        wait_for(lambda: pub.matching_status.matching, what="publisher matched")
        for payload in (b"\x00\x01junk", b"", b"\x93\x01\x02\x03"):
            pub.put(payload)
        wait_for(lambda: server.get("/api/v1/health").json()["rejected_payloads"] >= before + 3,
                 what="three rejections counted")
        pub.undeclare()
    assert "garbage-1" not in server.devices()
    assert server.get("/api/v1/health").json()["status"] == "ok"


def test_robot_device_gets_shoulder_angles_from_its_flange_pose(server) -> None:
    """kuka-sim publishes flange poses; the server turns them into shoulder angles for the browser."""
    adapter = server.start_adapter("kuka-sim", "kuka-it", "--rate-hz", "200")
    try:
        wait_for(lambda: server.devices().get("kuka-it", {}).get("kind") == "robot", timeout_s=30,
                 what="robot device with its kind")
        frames = asyncio.run(_collect(server.base_url.replace("http", "ws") + "/api/v1/devices/kuka-it/live", 20,
                                     server.ws_headers()))
    finally:
        stop_process(adapter)
    angles = [f["angles_rad"] for f in frames if f["angles_rad"] is not None]
    assert len(angles) >= 15
    lo, hi = [-1.40, -0.01, -1.40], [1.40, 2.52, 1.58]  # thesis range of motion (rad) with a small margin
    for a in angles:
        assert all(lo[i] <= a[i] <= hi[i] for i in range(3)), a
    for f in frames:
        assert f["robot_mode"] in ("impedance", "hold", "compliant", "compliant_hold")
        force = sum(x * x for x in f["wrench"][:3]) ** 0.5
        assert 0.0 < force < 200.0, f["wrench"]  # the brace and a resting arm weigh tens of newtons, not hundreds
