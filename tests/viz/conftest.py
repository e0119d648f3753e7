"""A real server process for the 3D-view tests: two clinicians, a patient of the first, sessions."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import httpx
import pytest

from tests.conftest import CUFFGUARD, free_port
from tests.helpers import create_user, login, stop_process, wait_for

OWNER, OTHER = "viz-owner@clinic.test", "viz-other@clinic.test"
#: High targets and margin: the session keeps running while the tests watch it (a still laptop pose
#: fatigues supraspinatus by about 0.3 per minute).
SESSION_BODY = {"device_id": None, "mode": "laptop", "targets": {"infraspinatus": 0.9, "supraspinatus": 0.9},
                "version": "controller", "balancer": "predictive", "margin": 0.5, "max_duration_s": 900}


@dataclass
class VizServer:
    base_url: str
    port: int
    proc: subprocess.Popen
    owner: httpx.Client
    other: httpx.Client
    patient_id: int
    running: dict = field(default_factory=dict)  # session id → join token

    def create_session(self) -> int:
        r = self.owner.post("/api/v1/sessions", json={"patient_id": self.patient_id, **SESSION_BODY})
        assert r.status_code == 201, r.text
        return int(r.json()["id"])

    def running_session(self) -> tuple[int, str]:
        """A started laptop session and its patient join token (waits for the models to load)."""
        for sid, token in self.running.items():
            if self.owner.get(f"/api/v1/sessions/{sid}").json()["state"] == "running":
                return sid, token
        sid = self.create_session()

        def started() -> bool:
            r = self.owner.post(f"/api/v1/sessions/{sid}/start", timeout=60.0)
            if r.status_code == 409 and "loading" in r.text:
                time.sleep(0.5)
                return False
            assert r.status_code == 200, r.text
            return True

        wait_for(started, timeout_s=240, interval_s=0.5, what="session start (models loaded)")
        token = self.owner.post(f"/api/v1/sessions/{sid}/join").json()["token"]
        self.running[sid] = token
        return sid, token


@pytest.fixture(scope="package")
def viz_server(tmp_path_factory) -> Iterator[VizServer]:
    port, zport = free_port(), free_port()
    db = tmp_path_factory.mktemp("viz") / "cg.db"
    create_user(db, OWNER)
    create_user(db, OTHER)
    # A coarse grid loads (or builds once into the cache) quickly; the view does not depend on it.
    env = {**os.environ, "CUFFGUARD_GRID_RESOLUTION_DEG": "15"}
    proc = subprocess.Popen([*CUFFGUARD, "server", "--port", str(port), "--listen", f"tcp/127.0.0.1:{zport}",
                             "--db", str(db), "--log-level", "warning"], env=env)
    base = f"http://127.0.0.1:{port}"
    owner = other = None
    try:
        wait_for(lambda: httpx.get(base + "/api/v1/health", timeout=2).status_code == 200, timeout_s=60,
                 what="server health")
        owner, other = login(base, OWNER), login(base, OTHER)
        r = owner.post("/api/v1/patients", json={"code": "VIZ-1", "side": "right", "sex": "female", "mass_kg": 65,
                                                 "upper_arm_m": 0.3, "forearm_m": 0.26, "hand_m": 0.19})
        assert r.status_code == 201, r.text
        yield VizServer(base, port, proc, owner, other, int(r.json()["id"]))
    finally:
        for c in (owner, other):
            if c is not None:
                c.close()
        stop_process(proc)
        assert proc.returncode in (0, -signal.SIGTERM), f"server exit code {proc.returncode}"
