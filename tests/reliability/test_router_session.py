"""A robot session through a real Zenoh router (server and kuka-sim both its clients): the router dies
mid-session → the session pauses by itself; the router comes back → the session stays paused until the
clinician resumes it; no stored sample is lost or duplicated across the outage."""

from __future__ import annotations

import itertools
import sqlite3

import pytest

from cuffguard.bench._stack import Stack
from tests.conftest import free_port
from tests.helpers import wait_for
from tests.reliability.procs import Router
from tests.reliability.test_kill9 import FAST

pytestmark = [pytest.mark.integration, pytest.mark.reliability]


def _samples(db_path, sid: int) -> list[tuple[int, float]]:
    with sqlite3.connect(f"file:{db_path}?mode=ro", uri=True) as conn:
        return conn.execute("SELECT seq, t_s FROM session_samples WHERE session_id=? ORDER BY seq", (sid,)).fetchall()


def test_robot_session_through_router_pauses_on_router_loss_and_resumes_by_the_clinician(tmp_path) -> None:
    router = Router(f"tcp/127.0.0.1:{free_port()}", log=tmp_path / "router.log").start()
    bus = ["--mode", "client", "--connect", router.endpoint]
    stack = Stack(tmp_path, server_bus=bus)
    try:
        stack.start_server(env=FAST)
        stack.spawn("adapter", "kuka-sim", "--id", "rr-kuka", "--patient", "input", *bus)
        wait_for(lambda: any(d["id"] == "rr-kuka" and d["online"] for d in stack.api("GET", "/devices")),
                 timeout_s=60, what=f"kuka-sim online through the {router.engine}")
        sid, _ = stack.create_session("rr-kuka", "robot", max_duration_s=600.0)
        stack.start_session(sid)
        state = lambda: stack.api("GET", f"/sessions/{sid}")["state"]  # noqa: E731
        wait_for(lambda: len(_samples(stack.db_path, sid)) >= 30, timeout_s=60, what="samples stored")

        router.kill()
        wait_for(lambda: state() == "paused", timeout_s=10, what="paused without the router")
        router.start()
        wait_for(lambda: any(d["id"] == "rr-kuka" and d["online"] for d in stack.api("GET", "/devices")),
                 timeout_s=60, what="kuka-sim back through the restarted router")
        assert state() == "paused", "a lost device never resumes a session by itself"
        before = len(_samples(stack.db_path, sid))

        def resumed() -> bool:
            r = stack.client.post(f"/sessions/{sid}/resume")
            return r.status_code < 300
        wait_for(resumed, timeout_s=20, interval_s=0.5, what="the clinician's resume accepted")
        assert state() == "running"
        wait_for(lambda: len(_samples(stack.db_path, sid)) >= before + 30, timeout_s=60, what="samples after resume")
        stack.api("POST", f"/sessions/{sid}/stop")
        rows = _samples(stack.db_path, sid)
        kinds = [e["kind"] for e in stack.api("GET", f"/sessions/{sid}/events")]
    finally:
        stack.close()
        router.stop()
    seqs, times = [r[0] for r in rows], [r[1] for r in rows]
    assert seqs == list(range(len(rows))), "no sample lost or duplicated across the outage"
    assert all(b > a for a, b in itertools.pairwise(times)), "session time only moves forward"
    assert kinds.index("device_lost") < kinds.index("resume")
    assert "pause" in kinds
