"""Real processes for the reliability tests: a Zenoh router, a server and adapters that are its clients.

The router is the official ``zenohd`` when it is on PATH, else :mod:`tests.reliability.zenoh_router`
(a zenoh-python session in router mode: the same engine).
"""

from __future__ import annotations

import importlib.util
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import httpx

from tests.conftest import CUFFGUARD, free_port
from tests.helpers import stop_process, wait_for

PY_ROUTER = Path(__file__).with_name("zenoh_router.py")
EMAIL, PASSWORD = "reliability@clinic.test", "correct-horse-battery-staple"


def accounts_exist() -> bool:
    """Whether this build has accounts (issue 9): then the API needs a signed-in user."""
    return importlib.util.find_spec("cuffguard.commands.users") is not None


@dataclass
class Router:
    """A router on loopback; ``kill()`` + ``start()`` restarts it on the same endpoint."""

    endpoint: str
    config: Path | None = None
    cwd: Path | None = None
    proc: subprocess.Popen | None = None
    log: Path | None = None

    @property
    def engine(self) -> str:
        return "zenohd" if shutil.which("zenohd") else "zenoh-python router"

    def start(self) -> Router:
        if shutil.which("zenohd"):
            cmd = ["zenohd", "--no-multicast-scouting", "-l", self.endpoint]
            if self.config:
                cmd += ["-c", str(self.config)]
        else:
            cmd = [sys.executable, str(PY_ROUTER), "--listen", self.endpoint]
            if self.config:
                cmd += ["--config", str(self.config)]
        out = open(self.log, "ab") if self.log else subprocess.DEVNULL  # noqa: SIM115 (lives with the process)
        self.proc = subprocess.Popen(cmd, cwd=self.cwd, stdout=out, stderr=subprocess.STDOUT)
        port = int(self.endpoint.rsplit(":", 1)[1])
        wait_for(lambda: _listening(port) or self.proc.poll() is not None, timeout_s=20, what="router listening")
        assert self.proc.poll() is None, f"router exited with {self.proc.returncode}"
        return self

    def kill(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()

    def stop(self) -> None:
        if self.proc:
            stop_process(self.proc)


def _listening(port: int) -> bool:
    import socket

    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


@dataclass
class Server:
    """``cuffguard server`` as a Zenoh client of ``connect`` (or with its own bus args)."""

    db_path: Path
    bus_args: list[str]
    port: int = field(default_factory=free_port)
    proc: subprocess.Popen | None = None
    client: httpx.Client | None = None

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, *extra: str) -> Server:
        if accounts_exist() and not self.db_path.exists():
            subprocess.run([*CUFFGUARD, "users", "create", EMAIL, "--role", "clinician", "--password-stdin",
                            "--db", str(self.db_path)], input=PASSWORD + "\n", text=True, check=True,
                           capture_output=True)
        self.proc = subprocess.Popen([*CUFFGUARD, "server", "--port", str(self.port), "--db", str(self.db_path),
                                      "--log-level", "warning", *self.bus_args, *extra])
        wait_for(lambda: httpx.get(self.base_url + "/api/v1/health", timeout=2).status_code == 200
                 or self.proc.poll() is not None, timeout_s=180, what="server health")
        assert self.proc.poll() is None, f"server exited with {self.proc.returncode}"
        self.client = httpx.Client(base_url=self.base_url + "/api/v1", timeout=10)
        if accounts_exist():
            r = self.client.post("/auth/login", json={"email": EMAIL, "password": PASSWORD})
            r.raise_for_status()
            self.client.headers["X-CSRF-Token"] = r.json()["csrf_token"]
        return self

    def devices(self) -> dict[str, dict]:
        assert self.client is not None
        return {d["id"]: d for d in self.client.get("/devices").json()}

    def online(self, device_id: str) -> bool:
        return bool(self.devices().get(device_id, {}).get("online"))

    def stop(self) -> None:
        if self.client:
            self.client.close()
        if self.proc:
            stop_process(self.proc)


def start_adapter(name: str, device_id: str, bus_args: list[str], *extra: str) -> subprocess.Popen:
    return subprocess.Popen([*CUFFGUARD, "adapter", name, "--id", device_id, *bus_args, *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
