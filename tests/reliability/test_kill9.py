"""SIGKILL of the server mid-session: ≤ 1 s of samples lost, the sqlite file intact, the session marked
``interrupted`` on restart, and the server serving again. ``make test`` runs 2 cycles; the figure in
docs/reliability.md comes from ``CUFFGUARD_KILL_CYCLES=20`` (command there).

Lost = session time of the newest *running* frame a clinician socket received before the kill − the
newest stored sample's session time: what the server had computed and shown but not written."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import statistics
import threading

import pytest

from cuffguard.bench._stack import Stack
from tests.helpers import wait_for

pytestmark = [pytest.mark.integration, pytest.mark.reliability]
CYCLES = int(os.environ.get("CUFFGUARD_KILL_CYCLES", "2"))
#: A coarse balancer grid keeps the server's first start short (the grid is cached after that).
FAST = {"CUFFGUARD_GRID_RESOLUTION_DEG": "15"}


def _stored(db_path, session_id: int) -> tuple[int, float | None]:
    with sqlite3.connect(f"file:{db_path}?mode=ro", uri=True) as conn:
        n, last = conn.execute("SELECT COUNT(*), MAX(t_s) FROM session_samples WHERE session_id=?",
                               (session_id,)).fetchone()
    return n, last


class Watcher(threading.Thread):
    """A clinician socket in a thread: the session time of the newest running frame it saw."""

    def __init__(self, url: str, cookie: str) -> None:
        super().__init__(daemon=True)
        self.url, self.cookie = url, cookie
        self.last_running_t_s: float | None = None
        self.frames = 0

    def run(self) -> None:
        from websockets.sync.client import connect

        try:
            with connect(self.url, additional_headers={"Cookie": self.cookie}, max_size=2**23) as ws:
                for raw in ws:
                    msg = json.loads(raw)
                    if msg.get("type") == "session_frame" and msg["state"] == "running":
                        self.last_running_t_s, self.frames = msg["t_s"], self.frames + 1
        except Exception:  # the server was killed: that is the point
            pass


def _resume_if_paused(stack: Stack, sid: int) -> bool:
    """A loaded machine can starve the device long enough (250 ms) to pause the session: resume it, as
    a clinician would (never counts as done)."""
    if stack.api("GET", f"/sessions/{sid}")["state"] == "paused":
        stack.client.post(f"/sessions/{sid}/resume")
    return False


def _integrity(db_path) -> str:
    with sqlite3.connect(db_path) as conn:
        return conn.execute("PRAGMA integrity_check").fetchone()[0]


def test_sigkill_mid_session_loses_under_a_second(tmp_path) -> None:
    stack = Stack(tmp_path)
    losses: list[float] = []
    try:
        stack.start_server(env=FAST)
        stack.start_fleet(["k9"], 50.0)
        for cycle in range(CYCLES):
            sid, _ = stack.create_session("k9", "camera", max_duration_s=600.0, seed=cycle)
            watcher = Watcher(stack.base_url.replace("http", "ws") + f"/api/v1/sessions/{sid}/live",
                              stack.cookie_header())
            watcher.start()
            stack.start_session(sid)
            # kill at a different phase of the 0.5 s write batches each cycle
            want = 45 + 7 * (cycle % 5)
            wait_for(lambda w=want, wt=watcher, s_=sid: wt.frames >= w or _resume_if_paused(stack, s_),
                     timeout_s=300, interval_s=0.1, what=f"running frames (cycle {cycle})")
            stack.server.send_signal(signal.SIGKILL)
            stack.server.wait()
            watcher.join(5)
            assert _integrity(stack.db_path) == "ok"
            _, last = _stored(stack.db_path, sid)
            lost = watcher.last_running_t_s - (last if last is not None else 0.0)
            losses.append(lost)
            assert lost <= 1.0, f"cycle {cycle}: lost {lost:.2f} s of samples"
            print(f"cycle {cycle}: lost {lost:.3f} s", flush=True)

            stack.start_server(env=FAST)
            assert stack.api("GET", f"/sessions/{sid}")["state"] == "interrupted"
            assert stack.api("GET", "/health")["status"] == "ok"
            wait_for(lambda: any(d["id"] == "k9" and d["online"] for d in stack.api("GET", "/devices")),
                     timeout_s=30, what="the device back with the new server")
    finally:
        stack.close()
    print(f"\nkill -9 cycles: {len(losses)}, samples lost [s]: median {statistics.median(losses):.3f}, "
          f"max {max(losses):.3f} ({sorted(round(x, 3) for x in losses)}); integrity_check ok every time")
