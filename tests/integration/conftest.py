"""A real server process on free loopback ports (HTTP + Zenoh), shared by the integration tests."""

from __future__ import annotations

import signal
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass

import httpx
import pytest

from tests.conftest import CUFFGUARD, free_port
from tests.helpers import create_user, login, stop_process, wait_for, ws_headers

#: The account the shared server fixture signs in with (devices need a signed-in user).
USER_EMAIL = "it-clinician@clinic.test"


@dataclass
class RunningServer:
    base_url: str
    zenoh_endpoint: str
    proc: subprocess.Popen
    db_path: str
    client: httpx.Client | None = None  # signed in as USER_EMAIL once the server is up

    def get(self, path: str) -> httpx.Response:
        if self.client is None:
            return httpx.get(self.base_url + path, timeout=5.0)
        return self.client.get(path, timeout=5.0)

    def ws_headers(self) -> dict[str, str]:
        """Headers for ``websockets.connect`` with the signed-in session cookie."""
        assert self.client is not None
        return ws_headers(self.client)

    def devices(self) -> dict[str, dict]:
        return {d["id"]: d for d in self.get("/api/v1/devices").json()}

    def start_adapter(self, name: str, device_id: str, *extra: str) -> subprocess.Popen:
        return subprocess.Popen([*CUFFGUARD, "adapter", name, "--id", device_id, "--connect", self.zenoh_endpoint,
                                 *extra])


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[RunningServer]:
    port, zport = free_port(), free_port()
    db = tmp_path_factory.mktemp("srv") / "cg.db"
    endpoint = f"tcp/127.0.0.1:{zport}"
    create_user(db, USER_EMAIL)
    proc = subprocess.Popen([*CUFFGUARD, "server", "--port", str(port), "--listen", endpoint, "--db", str(db),
                             "--log-level", "warning"])
    srv = RunningServer(f"http://127.0.0.1:{port}", endpoint, proc, str(db))
    try:
        wait_for(lambda: srv.get("/api/v1/health").status_code == 200, timeout_s=90, what="server health")
        srv.client = login(srv.base_url, USER_EMAIL)
        yield srv
    finally:
        if srv.client is not None:
            srv.client.close()
        stop_process(proc)
        # uvicorn re-raises SIGTERM after its graceful shutdown; -9 would mean it hung and was killed.
        assert proc.returncode in (0, -signal.SIGTERM), f"server exit code {proc.returncode}"
