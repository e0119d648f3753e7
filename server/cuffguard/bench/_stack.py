"""A real CuffGuard stack on loopback for benchmarks: a server process with a signed-in clinician, a
patient, camera/robot sessions with join links, and a fleet of simulated devices in one process.

Used by ``cuffguard bench load`` (and the reliability tests). Everything binds 127.0.0.1 on free ports
and lives in a temporary directory; :meth:`Stack.close` stops every child process.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from cuffguard.commands._children import start_child, stop_all

EMAIL, PASSWORD = "bench@clinic.test", "correct-horse-battery-staple"
PATIENT = {"code": "BENCH-1", "display_name": "Bench patient", "side": "right", "sex": "male", "mass_kg": 75.0,
           "upper_arm_m": 0.30, "forearm_m": 0.27, "hand_m": 0.19}
CLI = [sys.executable, "-m", "cuffguard.cli"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(predicate, timeout_s: float, what: str, interval_s: float = 0.05):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            value = predicate()
            if value:
                return value
        except Exception:  # not up yet
            pass
        time.sleep(interval_s)
    raise RuntimeError(f"timed out after {timeout_s:g} s waiting for {what}")


def create_user(db_path: Path) -> None:
    """The bench clinician, written straight into the (new) database before the server opens it."""
    from cuffguard.store.db import Database
    from cuffguard.store.users import UserRepository

    db = Database(db_path)
    try:
        if UserRepository(db).by_email(EMAIL) is None:
            UserRepository(db).create(EMAIL, PASSWORD, role="clinician", display_name="Bench")
    finally:
        db.close()


@dataclass
class Stack:
    tmp: Path
    zenoh_endpoint: str = field(default_factory=lambda: f"tcp/127.0.0.1:{free_port()}")
    port: int = field(default_factory=free_port)
    server: subprocess.Popen | None = None
    children: list[subprocess.Popen] = field(default_factory=list)
    client: httpx.Client | None = None
    patient_id: int | None = None
    #: Zenoh arguments of the server; default: listen on :attr:`zenoh_endpoint` (devices connect there).
    server_bus: list[str] | None = None

    @property
    def db_path(self) -> Path:
        return self.tmp / "bench.db"

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start_server(self, *extra: str, timeout_s: float = 300.0,
                     env: dict[str, str] | None = None) -> subprocess.Popen:
        """(Re)start the server on the same port, bus endpoint and database (``env`` adds variables)."""
        import os

        create_user(self.db_path)
        bus = self.server_bus if self.server_bus is not None else ["--listen", self.zenoh_endpoint]
        self.server = start_child([*CLI, "server", "--port", str(self.port), *bus,
                                        "--db", str(self.db_path), "--log-level", "warning", *extra],
                                       env={**os.environ, **(env or {})})
        wait_until(lambda: self.server.poll() is not None or
                   httpx.get(self.base_url + "/api/v1/health", timeout=2).status_code == 200, timeout_s, "server")
        if self.server.poll() is not None:
            raise RuntimeError(f"the server exited with code {self.server.returncode}")
        self.login()
        return self.server

    def login(self) -> httpx.Client:
        if self.client is not None:
            self.client.close()
        self.client = httpx.Client(base_url=self.base_url + "/api/v1", timeout=20)
        r = self.client.post("/auth/login", json={"email": EMAIL, "password": PASSWORD})
        r.raise_for_status()
        self.client.headers["X-CSRF-Token"] = r.json()["csrf_token"]
        return self.client

    def cookie_header(self) -> str:
        assert self.client is not None
        return "; ".join(f"{k}={v}" for k, v in self.client.cookies.items())

    def api(self, method: str, path: str, **kw) -> Any:  # the decoded JSON body
        assert self.client is not None
        r = self.client.request(method, path, **kw)
        if r.status_code >= 300:
            raise RuntimeError(f"{method} {path}: {r.status_code} {r.text[:300]}")
        return r.json()

    def ensure_patient(self) -> int:
        if self.patient_id is None:
            found = [p for p in self.api("GET", "/patients") if p["code"] == PATIENT["code"]]
            self.patient_id = found[0]["id"] if found else self.api("POST", "/patients", json=PATIENT)["id"]
        return self.patient_id

    def spawn(self, *argv: str, quiet: bool = True) -> subprocess.Popen:
        out = subprocess.DEVNULL if quiet else None
        proc = start_child([*CLI, *argv], stdout=out, stderr=out)
        self.children.append(proc)
        return proc

    def start_fleet(self, ids: list[str], rate_hz: float) -> subprocess.Popen:
        """One process publishing shoulder angles for every id (cheaper than one adapter process each)."""
        proc = start_child([sys.executable, "-m", "cuffguard.bench._fleet", "--connect", self.zenoh_endpoint,
                                 "--rate-hz", str(rate_hz), *ids])
        self.children.append(proc)
        wait_until(lambda: proc.poll() is not None or
                   sum(d["online"] for d in self.api("GET", "/devices") if d["id"] in ids) == len(ids),
                   60, f"{len(ids)} devices online")
        if proc.poll() is not None:
            raise RuntimeError(f"the device fleet exited with code {proc.returncode}")
        return proc

    def create_session(self, device_id: str | None, mode: str, *, targets: float = 0.9,
                       max_duration_s: float = 900.0, **extra) -> tuple[int, str]:
        """A created session and its join token."""
        body = {"patient_id": self.ensure_patient(), "device_id": device_id, "mode": mode,
                "targets": {"infraspinatus": targets, "supraspinatus": targets}, "version": "controller",
                "balancer": "predictive", "margin": 0.05, "max_duration_s": max_duration_s, **extra}
        sid = self.api("POST", "/sessions", json=body)["id"]
        token = self.api("POST", f"/sessions/{sid}/join")["token"]
        return sid, token

    def start_session(self, session_id: int, timeout_s: float = 900.0) -> dict:
        """Start a created session; waits while the server is still loading its muscle models."""
        assert self.client is not None
        deadline = time.monotonic() + timeout_s
        while True:
            r = self.client.post(f"/sessions/{session_id}/start", timeout=timeout_s)
            if r.status_code < 300:
                return r.json()
            if "loading" not in r.text or time.monotonic() > deadline:
                raise RuntimeError(f"start session {session_id}: {r.status_code} {r.text[:300]}")
            time.sleep(1.0)

    def cpu_s(self) -> float:
        """User + system CPU time of the server process so far [s] (Linux /proc)."""
        assert self.server is not None
        fields_ = Path(f"/proc/{self.server.pid}/stat").read_text().rsplit(")", 1)[1].split()
        import os

        return (int(fields_[11]) + int(fields_[12])) / os.sysconf("SC_CLK_TCK")

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        stop_all([p for p in (self.server, *self.children) if p is not None], timeout_s=10.0)
