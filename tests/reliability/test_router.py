"""Server and adapters as Zenoh clients of a real router on loopback; the router dies and comes back."""

from __future__ import annotations

import sqlite3

import pytest

from tests.conftest import free_port
from tests.helpers import stop_process, wait_for
from tests.reliability.procs import Router, Server, start_adapter

pytestmark = [pytest.mark.integration, pytest.mark.reliability]


@pytest.fixture
def router(tmp_path):
    r = Router(f"tcp/127.0.0.1:{free_port()}", log=tmp_path / "router.log").start()
    yield r
    r.stop()


def _events(db_path, device_id: str) -> list[str]:
    with sqlite3.connect(db_path) as conn:
        return [r[0] for r in conn.execute("SELECT event FROM device_events WHERE device_id=? ORDER BY id",
                                           (device_id,))]


def test_device_through_router_survives_a_router_restart(router, tmp_path) -> None:
    bus = ["--mode", "client", "--connect", router.endpoint]
    server = Server(tmp_path / "cg.db", bus).start()
    adapter = start_adapter("synthetic", "via-router", bus, "--rate-hz", "50")
    try:
        wait_for(lambda: server.online("via-router"), timeout_s=20, what=f"device online through {router.engine}")
        wait_for(lambda: server.devices()["via-router"]["rate_hz"] > 40, timeout_s=10, what="samples flowing")

        router.kill()  # mid-stream, no goodbye
        wait_for(lambda: not server.online("via-router"), timeout_s=5, what="device offline without its router")
        router.start()
        wait_for(lambda: server.online("via-router"), timeout_s=30, what="device back after the router restart")
        wait_for(lambda: server.devices()["via-router"]["rate_hz"] > 40, timeout_s=10, what="samples flowing again")
        assert server.client.get("/health").json()["status"] == "ok"
    finally:
        stop_process(adapter)
        server.stop()
    assert _events(server.db_path, "via-router")[:3] == ["online", "offline", "online"]
