"""``cuffguard run`` on a fresh database prints a demo login that works, once."""

from __future__ import annotations

import re
import subprocess
import threading

import httpx
import pytest

from cuffguard.commands.run import demo_login_lines
from tests.conftest import CUFFGUARD, free_port
from tests.helpers import stop_process, wait_for

pytestmark = pytest.mark.integration


def test_run_prints_a_demo_login_once_and_it_works(tmp_path) -> None:
    db = str(tmp_path / "demo.db")
    port, zport = free_port(), free_port()
    proc = subprocess.Popen([*CUFFGUARD, "run", "--port", str(port), "--listen", f"tcp/127.0.0.1:{zport}",
                             "--db", db, "--device", "synthetic", "--log-level", "warning"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        wait_for(lambda: any("Press Ctrl-C" in x for x in lines), timeout_s=90, what="the banner")
        found = re.search(r"sign in\s+(\S+@\S+)\s+password (\S+)", "".join(lines))
        assert found, "".join(lines)
        email, password = found.groups()
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=60) as c:
            r = c.post("/api/v1/auth/login", json={"email": email, "password": password})
            assert r.status_code == 200, r.text
            assert [p["code"] for p in c.get("/api/v1/patients").json()] == ["DEMO-001"]
    finally:
        stop_process(proc)
        reader.join(timeout=5)
    later = "\n".join(demo_login_lines(db))  # what the next `cuffguard run` prints
    assert email in later and password not in later and "shown at first start" in later
