"""``cuffguard bench load``: N concurrent live sessions on one server, each with a clinician socket and a
patient bot; device sample → clinician frame latency, frames dropped, server CPU per session.

A real server process, one process publishing N simulated angle devices at ``--rate-hz`` (camera
sessions: the whole pipeline — muscle stage at the device's rate, balancer, game, storage — runs per
session), and in this process, per session, a clinician WebSocket (``…/sessions/{id}/live``) and a
patient bot on the play socket (:class:`~cuffguard.game.remote_player.RemotePlayer`, as
``cuffguard patient-bot`` plays). Latency = clinician receive wall clock − the frame's ``sample_t_ns``
(the device's wall clock at publication; same machine, same clock). ``frames_dropped`` = session
frames the clinician never got (gaps in ``seq``: the stream sends the newest frame and skips the rest
when it falls behind). With ``--sweep 5,10,...`` the sessions are added level by level on the same
server and each level is measured; ``p99_30ms_max_sessions`` is the largest level with p99 ≤ 30 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cuffguard.bench._stack import Stack

NAME = "load"
HELP = "N concurrent live sessions (clinician socket + patient bot each): latency p50/p99, drops, CPU"
P99_LIMIT_MS = 30.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sessions", type=int, default=25, help="concurrent live sessions (default 25)")
    parser.add_argument("--seconds", type=float, default=20.0, help="measuring time per level [s] (default 20)")
    parser.add_argument("--rate-hz", type=float, default=50.0, help="device sample rate [Hz] (default 50)")
    parser.add_argument("--warmup-s", type=float, default=3.0, help="settling time before measuring [s]")
    parser.add_argument("--grid-deg", type=float, default=None,
                        help="balancer grid step [deg] (default: the server's, 5°; a new grid is built once)")
    parser.add_argument("--sweep", default=None, metavar="N,N,...",
                        help="measure at each of these session counts (ascending, last ≤ --sessions)")


@dataclass
class Probe:
    """What one session's two sockets saw during the current measuring window."""

    latencies_ms: list[float] = field(default_factory=list)
    server_ms: list[float] = field(default_factory=list)
    frames: int = 0
    dropped: int = 0
    last_seq: int | None = None
    patient_frames: int = 0
    errors: list[str] = field(default_factory=list)
    measuring: bool = False

    def reset(self) -> None:
        self.latencies_ms, self.server_ms, self.frames, self.dropped, self.patient_frames = [], [], 0, 0, 0
        self.measuring = True


async def _clinician(url: str, cookie: str, probe: Probe, stop: asyncio.Event) -> None:
    import websockets

    async with websockets.connect(url, additional_headers={"Cookie": cookie}, max_size=2**23, open_timeout=60,
                                  ping_timeout=60) as ws:
        while not stop.is_set():
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except TimeoutError:
                continue
            now_ns = time.time_ns()
            msg = json.loads(raw)
            if msg.get("type") != "session_frame":
                continue
            seq = msg["seq"]
            if probe.measuring:
                probe.frames += 1
                if probe.last_seq is not None and seq > probe.last_seq + 1:
                    probe.dropped += seq - probe.last_seq - 1
                if msg.get("sample_t_ns"):
                    probe.latencies_ms.append((now_ns - msg["sample_t_ns"]) / 1e6)
                    probe.server_ms.append((msg["server_t_ns"] - msg["sample_t_ns"]) / 1e6)
            probe.last_seq = seq


async def _patient(url: str, seed: int, probe: Probe, stop: asyncio.Event) -> None:
    import websockets

    from cuffguard.game.remote_player import RemotePlayer

    bot = RemotePlayer(seed)
    async with websockets.connect(url, max_size=2**23, open_timeout=60, ping_timeout=60) as ws:
        while not stop.is_set() and not bot.ended:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except TimeoutError:
                continue
            msg = json.loads(raw)
            if msg.get("type") == "play_frame" and probe.measuring:
                probe.patient_frames += 1
            for reply in bot.handle(msg):
                await ws.send(json.dumps(reply))


async def _guard(coro, probe: Probe) -> None:
    try:
        await coro
    except Exception as exc:  # a socket that fails is reported, not fatal for the others
        probe.errors.append(f"{type(exc).__name__}: {exc}")


def _level(stack: Stack, probes: list[Probe], seconds: float, warmup_s: float, loop_run) -> dict:
    loop_run(asyncio.sleep(warmup_s))
    for p in probes:
        p.reset()
    cpu0, t0 = stack.cpu_s(), time.monotonic()
    loop_run(asyncio.sleep(seconds))
    cpu, wall = stack.cpu_s() - cpu0, time.monotonic() - t0
    for p in probes:
        p.measuring = False
    lat = np.concatenate([np.asarray(p.latencies_ms, dtype=float) for p in probes]) if probes else np.zeros(0)
    srv = np.concatenate([np.asarray(p.server_ms, dtype=float) for p in probes]) if probes else np.zeros(0)
    n = len(probes)
    rates = [p.frames / wall for p in probes]
    return {
        "sessions": n,
        "latency_ms_p50": round(float(np.percentile(lat, 50)), 2) if lat.size else None,
        "latency_ms_p99": round(float(np.percentile(lat, 99)), 2) if lat.size else None,
        "latency_ms_max": round(float(lat.max()), 2) if lat.size else None,
        # sample → frame built in the server (server_t_ns): the rest of latency_ms is socket + client
        "server_latency_ms_p50": round(float(np.percentile(srv, 50)), 2) if srv.size else None,
        "server_latency_ms_p99": round(float(np.percentile(srv, 99)), 2) if srv.size else None,
        "frames": int(sum(p.frames for p in probes)),
        "frames_dropped": int(sum(p.dropped for p in probes)),
        "clinician_frames_per_s_min": round(min(rates), 1) if rates else None,
        "patient_frames_per_s_min": round(min(p.patient_frames / wall for p in probes), 1) if probes else None,
        "server_cpu_pct": round(100.0 * cpu / wall, 1),
        "cpu_pct_per_session": round(100.0 * cpu / wall / max(n, 1), 2),
        "socket_errors": sum(len(p.errors) for p in probes),
    }


def _levels(args: argparse.Namespace) -> list[int]:
    if args.sessions < 1:
        raise ValueError("--sessions must be >= 1")
    if args.seconds <= 0:
        raise ValueError("--seconds must be > 0")
    if not args.sweep:
        return [args.sessions]
    levels = [int(x) for x in args.sweep.split(",") if x.strip()]
    if not levels or levels != sorted(set(levels)) or levels[0] < 1 or levels[-1] > args.sessions:
        raise ValueError("--sweep must be ascending session counts between 1 and --sessions")
    return levels


def run(args: argparse.Namespace) -> dict:
    levels = _levels(args)
    results: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        stack = Stack(Path(tmp))
        loop = asyncio.new_event_loop()
        stop = asyncio.Event()
        tasks: list[asyncio.Task] = []
        probes: list[Probe] = []
        try:
            stack.start_server(env={"CUFFGUARD_GRID_RESOLUTION_DEG": str(args.grid_deg)} if args.grid_deg else None)
            ids = [f"load-{i}" for i in range(levels[-1])]
            stack.start_fleet(ids, args.rate_hz)
            ws_base = stack.base_url.replace("http://", "ws://") + "/api/v1"
            for n in levels:
                while len(probes) < n:
                    i = len(probes)
                    sid, token = stack.create_session(ids[i], "camera", max_duration_s=3600.0, seed=i)
                    stack.start_session(sid)
                    probe = Probe()
                    probes.append(probe)
                    tasks.append(loop.create_task(_guard(_clinician(f"{ws_base}/sessions/{sid}/live",
                                                                    stack.cookie_header(), probe, stop), probe)))
                    tasks.append(loop.create_task(_guard(_patient(f"{ws_base}/play/{token}", i, probe, stop), probe)))
                results.append(_level(stack, probes, args.seconds, args.warmup_s, loop.run_until_complete))
        finally:
            stop.set()
            if tasks:
                loop.run_until_complete(asyncio.wait(tasks, timeout=5))
            loop.close()
            stack.close()
    out = dict(results[-1])
    out.update(device_rate_hz=args.rate_hz, seconds=args.seconds, mode="camera", grid_deg=args.grid_deg or 5.0,
               socket_error_samples=[e for p in probes for e in p.errors][:3])
    if len(results) > 1:
        ok = [r["sessions"] for r in results if r["latency_ms_p99"] is not None and r["latency_ms_p99"] <= P99_LIMIT_MS]
        out["levels"] = results
        out["p99_30ms_max_sessions"] = max(ok) if ok else 0
    return out
