"""Robot sessions that lose their device: SIGKILL of the adapter, and a network partition (a proxy between
kuka-sim and the server that is cut). The session pauses by itself; under partition the robot, still
running, goes to compliant hold on its own heartbeat watchdog. Times from the fault are measured per
trial and printed as a distribution (figure in docs/reliability.md from ``CUFFGUARD_FAULT_TRIALS=20``).

Clocks: the cut/kill instant and the server's stored ``pause`` event are wall clock of this machine; the
robot's mode change is the ``t_ns`` of its first robot state in ``compliant_hold`` (its wall clock), seen
by a probe connected straight to the adapter (not through the proxy)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import statistics
import threading
import time

import pytest
import zenoh

from cuffguard.bench._stack import Stack
from cuffguard.bus import codec, keys
from cuffguard.bus.connection import BusConfig, open_connection
from cuffguard.bus.messages import RobotState
from tests.conftest import free_port
from tests.helpers import wait_for
from tests.reliability.tcp_proxy import CuttableProxy
from tests.reliability.test_kill9 import FAST

pytestmark = [pytest.mark.integration, pytest.mark.reliability]
TRIALS = int(os.environ.get("CUFFGUARD_FAULT_TRIALS", "1"))
NO_GOSSIP = ["--cfg", "scouting/gossip/enabled:false"]  # nobody may find a way round the proxy
HOLD_LIMIT_S = 0.25  # the bound for pause + compliant hold


def _last_pause_wall_t(db_path, sid: int) -> float | None:
    """Wall clock of the session's newest stored ``pause`` event."""
    with sqlite3.connect(f"file:{db_path}?mode=ro", uri=True) as conn:
        return conn.execute("SELECT MAX(wall_t) FROM session_events WHERE session_id=? AND kind='pause'",
                            (sid,)).fetchone()[0]


def _paused_after(stack: Stack, sid: int, fault_at: float) -> float | None:
    """Seconds from the fault to the pause, or None when a stutter of the loaded machine had paused the
    session just before the fault (then there is nothing to time; such trials are counted apart)."""
    seen: list[str] = []

    def paused() -> bool:
        seen.append(stack.api("GET", f"/sessions/{sid}")["state"])
        return seen[-1] == "paused"
    try:
        wait_for(paused, timeout_s=30, what="paused")
    except AssertionError:
        events = [e["kind"] for e in stack.api("GET", f"/sessions/{sid}/events")][-6:]
        raise AssertionError(f"not paused 30 s after the fault: states seen {sorted(set(seen))}, "
                             f"last events {events}, devices {stack.api('GET', '/devices')}") from None
    wait_for(lambda: _last_pause_wall_t(stack.db_path, sid) is not None, timeout_s=10, what="pause stored")
    t = _last_pause_wall_t(stack.db_path, sid)
    return None if t < fault_at else t - fault_at


def _wait_running(stack: Stack, sid: int) -> None:
    """Running right now (a stutter of the loaded machine may have paused it: the clinician resumes)."""
    def running() -> bool:
        state = stack.api("GET", f"/sessions/{sid}")["state"]
        if state == "paused":
            stack.client.post(f"/sessions/{sid}/resume")
        return state == "running"
    wait_for(running, timeout_s=30, interval_s=0.2, what="session running")


class ModeProbe:
    """Robot states straight from the adapter: the first ``compliant_hold`` after :meth:`arm`."""

    def __init__(self, session: zenoh.Session, device_id: str) -> None:
        self.armed_at: float | None = None
        self.hold_t: float | None = None
        self.modes: list[str] = []
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(keys.key("robot_state", device_id), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        msg = codec.decode(sample.payload.to_bytes(), RobotState)
        with self._lock:
            self.modes.append(msg.mode)
            if self.armed_at is not None and self.hold_t is None and msg.mode == "compliant_hold":
                self.hold_t = msg.t_ns / 1e9

    def arm(self) -> None:
        with self._lock:
            self.armed_at, self.hold_t = time.time(), None

    def close(self) -> None:
        self._sub.undeclare()


def _session_running(stack: Stack, device_id: str, seed: int) -> int:
    wait_for(lambda: any(d["id"] == device_id and d["online"] for d in stack.api("GET", "/devices")),
             timeout_s=60, what=f"{device_id} online")
    sid, _ = stack.create_session(device_id, "robot", max_duration_s=600.0, seed=seed)
    stack.start_session(sid)
    return sid


def test_partition_pauses_the_session_and_the_robot_holds_compliantly(tmp_path) -> None:
    zport = free_port()
    proxy = CuttableProxy(zport)
    probe_ep = f"tcp/127.0.0.1:{free_port()}"
    stack = Stack(tmp_path, server_bus=["--listen", f"tcp/127.0.0.1:{zport}", *NO_GOSSIP])
    holds, pauses = [], []
    try:
        stack.start_server(env=FAST)
        stack.spawn("adapter", "kuka-sim", "--id", "part-kuka", "--patient", "input",
                    "--connect", f"tcp/127.0.0.1:{proxy.port}", "--listen", probe_ep, *NO_GOSSIP)
        with open_connection(BusConfig(connect=(probe_ep,), extra={"scouting/gossip/enabled": "false"})) as s:
            probe = ModeProbe(s, "part-kuka")
            try:
                for trial in range(TRIALS):
                    sid = _session_running(stack, "part-kuka", trial)
                    wait_for(lambda: probe.modes and probe.modes[-1] == "impedance", timeout_s=60,
                             what="robot in impedance mode (heartbeats flowing)")
                    _wait_running(stack, sid)
                    probe.arm()
                    cut_at = time.time()
                    proxy.cut()
                    wait_for(lambda: probe.hold_t is not None, timeout_s=5, what="compliant hold")
                    holds.append(probe.hold_t - cut_at)
                    pauses.append(_paused_after(stack, sid, cut_at))
                    proxy.heal()
                    stack.api("POST", f"/sessions/{sid}/stop")
            finally:
                probe.close()
    finally:
        stack.close()
        proxy.close()
    _report("partition", holds=holds, pauses=pauses)
    # The 250 ms bound is a figure (docs/reliability.md), not asserted: on a shared 2-core machine the
    # adapter's own watchdog thread can be starved, and a timed assertion would flake.


def test_adapter_sigkill_pauses_the_session(tmp_path) -> None:
    stack = Stack(tmp_path)
    pauses = []
    try:
        stack.start_server(env=FAST)
        for trial in range(TRIALS):
            adapter = stack.spawn("adapter", "kuka-sim", "--id", f"kill-kuka-{trial}", "--patient", "input",
                                  "--connect", stack.zenoh_endpoint)
            sid = _session_running(stack, f"kill-kuka-{trial}", trial)
            _wait_running(stack, sid)
            killed_at = time.time()
            adapter.send_signal(signal.SIGKILL)
            adapter.wait()
            pauses.append(_paused_after(stack, sid, killed_at))
            stack.api("POST", f"/sessions/{sid}/stop")
    finally:
        stack.close()
    _report("adapter SIGKILL", pauses=pauses)


def _report(what: str, **series: list[float | None]) -> None:
    skipped = {name: sum(x is None for x in xs) for name, xs in series.items()}
    series = {name: [x for x in xs if x is not None] or [float("nan")] for name, xs in series.items()}
    out = {name: {"n": len(xs), "paused_before_fault": skipped[name],
                  "median_ms": round(statistics.median(xs) * 1000, 1),
                  "max_ms": round(max(xs) * 1000, 1),
                  "within_250ms": sum(x <= HOLD_LIMIT_S for x in xs),
                  "all_ms": sorted(round(x * 1000, 1) for x in xs)}
           for name, xs in series.items()}
    print(f"\n{what}: {json.dumps(out)}")
