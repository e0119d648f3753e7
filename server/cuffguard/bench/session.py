"""``cuffguard bench session``: the stages of one live session, and device sample → clinician frame latency.

Stages (one thread, no I/O): the muscle stage per device sample (RMR solve with velocities and an
interaction wrench + Peternel's Eq. 1) at 200 Hz along a smooth arm path, the balancer update (every
0.1 s), the game tick (every 1/30 s) and the frame encode (``session_frame`` dict + JSON, plus the
``board`` message when it changed). Latency: a real session runner in camera mode on a real Zenoh
link inside this process (a publisher thread sends shoulder angles at ``--rate-hz``); per frame,
the frame's ``server_t_ns`` minus the newest sample's ``t_ns`` (the sender's clock; same machine). The
WebSocket hop to a browser is measured by ``cuffguard bench live``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

NAME = "session"
HELP = "per-stage time of one live session and device-sample → clinician-frame latency"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated session time for the stages")
    parser.add_argument("--latency-seconds", type=float, default=10.0, help="wall time of the latency run")
    parser.add_argument("--rate-hz", type=float, default=200.0, help="device sample rate")
    parser.add_argument("--resolution-deg", type=float, default=5.0, help="balancer grid step")


def _stats(ms: list[float]) -> dict:
    a = np.asarray(ms)
    return {"median": round(float(np.median(a)), 4), "p99": round(float(np.percentile(a, 99)), 4), "n": int(a.size)}


def _path(t: float) -> np.ndarray:
    """A slow figure-of-eight through loading poses [rad]."""
    return np.array([0.6 + 0.5 * np.sin(0.4 * t), 1.0 + 0.4 * np.sin(0.8 * t), 0.3 * np.sin(0.3 * t)])


def _pipeline(models, seed: int = 0):
    from cuffguard.game.pipeline import Pipeline, PipelineConfig
    from cuffguard.game.rules import GameConfig

    targets = {"infraspinatus": 0.8, "supraspinatus": 0.8}
    return Pipeline(models.grid, models.params, targets, models.muscles(),
                    PipelineConfig(game=GameConfig(max_duration_s=3600.0)), np.random.default_rng(seed))


def stages(models, seconds: float, rate_hz: float) -> dict:
    from cuffguard.session.frames import FrameContext, board_message, session_frame

    pipe = _pipeline(models)
    dt, tick_dt = 1.0 / rate_hz, 1.0 / 30.0
    times: dict[str, list[float]] = {"muscle_step_ms": [], "balancer_update_ms": [], "game_tick_ms": [],
                                     "frame_encode_ms": []}
    wrench = np.array([2.0, -5.0, 1.0, 0.1, 0.0, 0.05])
    next_tick, q_prev, t, seq = 0.0, _path(0.0), 0.0, 0
    last_board = None
    while t < seconds:
        t += dt
        q = _path(t)
        t0 = time.perf_counter()
        pipe.observe(q, (q - q_prev) / dt, dt, wrench)
        times["muscle_step_ms"].append((time.perf_counter() - t0) * 1e3)
        q_prev = q
        if t < next_tick:
            continue
        next_tick += tick_dt
        t0 = time.perf_counter()
        if pipe.balance(q, pipe.t_s):
            times["balancer_update_ms"].append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        pipe.tick(q, tick_dt)
        times["game_tick_ms"].append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        ctx = FrameContext(1, "robot", "controller", 0.05, "running", True, False, None, time.time_ns(), q,
                           wrench[:3], np.zeros(7))
        text = json.dumps(session_frame(pipe, ctx, seq, time.time_ns()))
        if (pipe.board_seq, pipe.layer) != last_board:
            text += json.dumps(board_message(pipe))
            last_board = (pipe.board_seq, pipe.layer)
        times["frame_encode_ms"].append((time.perf_counter() - t0) * 1e3)
        seq += 1
    out = {k: _stats(v) for k, v in times.items()}
    out["solver_failures"] = pipe.solver_failures
    out["muscle_samples"] = pipe.samples
    return out


def _publisher(endpoint: str, device: str, rate_hz: float, stop: threading.Event) -> None:
    from cuffguard.bus import codec, keys
    from cuffguard.bus.connection import BusConfig, open_connection
    from cuffguard.bus.messages import ShoulderAngles

    with open_connection(BusConfig(connect=(endpoint,))) as bus:
        token = bus.liveliness().declare_token(keys.key("alive", device))
        pub = bus.declare_publisher(keys.key("angles", device), express=True)
        try:
            t0, k = time.monotonic(), 0
            while not stop.is_set():
                q = _path(time.monotonic() - t0)
                pub.put(codec.encode(codec.new(ShoulderAngles, seq=k, angles=q, source="bench")))
                k += 1
                time.sleep(max(0.0, t0 + k / rate_hz - time.monotonic()))
        finally:
            pub.undeclare()
            token.undeclare()


def latency(models, seconds: float, rate_hz: float) -> dict:
    import socket

    from cuffguard.bus.connection import BusConfig, open_connection
    from cuffguard.session.device_hub import DeviceHub
    from cuffguard.session.runner import SessionRunner
    from cuffguard.store.db import Database
    from cuffguard.store.samples import SampleRepository
    from cuffguard.store.sessions import SessionRepository

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    device, stop = "bench-angles", threading.Event()
    with tempfile.TemporaryDirectory() as tmp, open_connection(BusConfig(listen=(endpoint,))) as bus:
        db = Database(Path(tmp) / "bench.db")
        with db.transaction() as conn:
            conn.execute("INSERT INTO patients (code, side, sex, mass_kg, upper_arm_m, forearm_m, hand_m, created_at) "
                         "VALUES ('BENCH', 'right', 'male', 75, 0.28, 0.26, 0.19, 0)")
        hub = DeviceHub(bus, silence_s=1.0)
        hub.start()
        pub = threading.Thread(target=_publisher, args=(endpoint, device, rate_hz, stop), daemon=True)
        pub.start()
        sessions, samples = SessionRepository(db), SampleRepository(db)
        rec = sessions.create(1, device, "camera", {}, {}, None)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not ((state := hub.latest(device)) is not None and state.online):
            time.sleep(0.05)
        runner = SessionRunner(rec.id, "camera", device, _pipeline(models), hub=hub, sessions=sessions,
                               samples=samples, setup=None, geometry={})
        lat: list[float] = []
        seen = [-1]

        def on_frame() -> None:
            f = runner.latest_frame()
            if f is not None and f["seq"] != seen[0] and f["sample_t_ns"] is not None and f["state"] == "running":
                seen[0] = f["seq"]
                lat.append((f["server_t_ns"] - f["sample_t_ns"]) * 1e-6)

        runner.subscribe(on_frame)
        runner.start()
        time.sleep(seconds)
        runner.request("stop")
        runner.thread.join(5)
        stop.set()
        pub.join(5)
        hub.close()
        n_rows = samples.count(rec.id)
        db.close()
    out = {"sample_to_frame_ms": _stats(lat[5:] or [float("nan")]), "samples_stored_per_s": round(n_rows / seconds, 1)}
    return out


def run(args: argparse.Namespace) -> dict:
    from cuffguard.session.models import ModelStore

    models = ModelStore(args.resolution_deg)
    models.wait()
    assert models.grid is not None, models.error
    result = {"grid_shape": list(models.grid.axes.shape), "device_rate_hz": args.rate_hz,
              "stages": stages(models, args.seconds, args.rate_hz),
              "latency": latency(models, args.latency_seconds, args.rate_hz)}
    result["note"] = "sample_to_frame = newest device sample (sender clock) → session frame made (server clock)"
    return result
