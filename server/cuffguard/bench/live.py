"""``cuffguard bench live``: adapter sample → server → browser WebSocket latency on loopback.

Starts a real server process and N synthetic adapter processes (one per stream), connects one
WebSocket client per device and measures, per received frame, client wall clock − the sample's own
``t_ns`` (the adapter's wall clock at publication; same machine, same clock).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import time

import numpy as np

from cuffguard.commands._children import start_child, stop_all

NAME = "live"
HELP = "adapter sample → browser WebSocket latency (p50/p99) with N concurrent device streams"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--streams", type=int, default=1, help="concurrent devices/WebSocket clients (default 1)")
    parser.add_argument("--rate-hz", type=float, default=50.0, help="adapter publish rate (default 50)")
    parser.add_argument("--seconds", type=float, default=10.0, help="measuring time (default 10)")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get_json(url: str, cookies: dict | None = None):
    import httpx

    headers = {"Cookie": f"cg_session={cookies['cg_session']}"} if cookies else None
    return httpx.get(url, timeout=2.0, headers=headers).json()


_BENCH_USER, _BENCH_PASSWORD = "bench@cuffguard.local", "bench-password-not-secret"


def _bench_user(db_path: str) -> None:
    """The account the benchmark signs in with (devices need a signed-in user)."""
    from cuffguard.store.db import Database
    from cuffguard.store.users import UserRepository

    db = Database(db_path)
    try:
        UserRepository(db).create(_BENCH_USER, _BENCH_PASSWORD)
    finally:
        db.close()


def _login(port: int) -> dict:
    import httpx

    r = httpx.post(f"http://127.0.0.1:{port}/api/v1/auth/login", timeout=60.0,
                   json={"email": _BENCH_USER, "password": _BENCH_PASSWORD})
    r.raise_for_status()
    return {"cg_session": r.cookies["cg_session"]}


def _wait(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if predicate():
                return
        except Exception:  # not up yet
            pass
        time.sleep(0.05)
    raise RuntimeError(f"timed out waiting for {what}")


async def _client(url: str, seconds: float, out: list[float], cookies: dict) -> None:
    import websockets

    async with websockets.connect(url, additional_headers={"Cookie": f"cg_session={cookies['cg_session']}"}) as ws:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            frame = json.loads(await asyncio.wait_for(ws.recv(), timeout=5))
            if frame.get("type") == "device_state" and frame["t_ns"] > 0:
                out.append((time.time_ns() - frame["t_ns"]) / 1e6)


def run(args: argparse.Namespace) -> dict:
    if args.streams < 1:
        raise ValueError("--streams must be >= 1")
    import tempfile

    port, zport = _port(), _port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    base = [sys.executable, "-m", "cuffguard.cli"]
    procs: list[subprocess.Popen] = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            _bench_user(f"{tmp}/bench.db")
            procs.append(start_child([*base, "server", "--port", str(port), "--listen", endpoint,
                                           "--db", f"{tmp}/bench.db", "--log-level", "warning"]))
            _wait(lambda: _get_json(f"http://127.0.0.1:{port}/api/v1/health")["status"] == "ok", 30, "server")
            cookies = _login(port)
            ids = [f"bench-{i}" for i in range(args.streams)]
            for device_id in ids:
                procs.append(start_child([*base, "adapter", "synthetic", "--id", device_id, "--connect", endpoint,
                                               "--rate-hz", str(args.rate_hz)]))
            _wait(lambda: sum(d["online"] for d in _get_json(f"http://127.0.0.1:{port}/api/v1/devices", cookies))
                  == args.streams, 60, "devices online")
            latencies: list[list[float]] = [[] for _ in ids]

            async def main() -> None:
                await asyncio.gather(*(_client(f"ws://127.0.0.1:{port}/api/v1/devices/{d}/live", args.seconds, out,
                                               cookies) for d, out in zip(ids, latencies, strict=True)))

            asyncio.run(main())
        finally:
            stop_all(procs, timeout_s=10.0)
    flat = np.concatenate([np.asarray(x) for x in latencies])
    per_stream_rate = [len(x) / args.seconds for x in latencies]
    return {
        "streams": args.streams,
        "adapter_rate_hz": args.rate_hz,
        "frames": int(flat.size),
        "latency_ms_p50": round(float(np.percentile(flat, 50)), 3),
        "latency_ms_p99": round(float(np.percentile(flat, 99)), 3),
        "latency_ms_max": round(float(flat.max()), 3),
        "frames_per_s_per_stream_min": round(min(per_stream_rate), 1),
    }
