"""``cuffguard bench viz``: 3D-view update cost per frame (1 and 10 clients) and its effect on a session pipeline.

Set-up, all in this process except the viewers: a :class:`~cuffguard.viz.server.VizServer` at 30 Hz
with a scripted robot session (:class:`~cuffguard.viz.fake.FakeSource`: a new pose + joint states every
frame, a new board every ``--board-every`` frames), headless viser clients in a child process (they
send the camera message a browser sends, then read everything), and a stand-in for the session
pipeline on its own thread: the muscle-level step (inverse dynamics + RMR on osqp) at up to 1 kHz.

Reported: the update thread's time per tick that sent something (pose every frame, grid when the board
changed) with 1 and 10 clients, and the pipeline step's median / p99 with 0 and with 10 open views —
the 3D view shares the GIL with the pipeline, so that difference is what viewers cost a session.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import subprocess
import sys
import threading
import time

NAME = "viz"
HELP = "time the 3D view's scene updates (1 and 10 clients) and their effect on a session pipeline"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=8.0, help="measuring time per configuration")
    parser.add_argument("--clients", type=int, default=10, help="viewers in the many-clients run")
    parser.add_argument("--board-every", type=int, default=10, help="frames between board changes (balancer)")


def _percentiles(values: list[float]) -> dict[str, float]:
    import numpy as np

    if not values:
        return {"n": 0}
    a = np.asarray(values)
    return {"n": int(a.size), "median_ms": round(float(np.median(a)), 4), "p99_ms": round(float(np.percentile(a, 99)),
                                                                                       4)}


class _Feeder(threading.Thread):
    """Publishes a new frame at ~30 Hz along a precomputed trajectory (IK done up front)."""

    def __init__(self, source, frames: list, boards: list, board_every: int) -> None:
        super().__init__(daemon=True)
        self.source, self.frames, self.boards, self.board_every = source, frames, boards, board_every
        self.stop = threading.Event()

    def run(self) -> None:
        k = 0
        while not self.stop.wait(1 / 30):
            pose, joints = self.frames[k % len(self.frames)]
            self.source.publish(pose, joints)
            if k % self.board_every == 0:
                self.source.set_board(self.boards[(k // self.board_every) % len(self.boards)])
            k += 1


class _Pipeline(threading.Thread):
    """The muscle-level step at up to 1 kHz; records each step's duration [ms]."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        from cuffguard.modeltools.defaults import load_default_solver

        self.solver = load_default_solver()
        self.stop = threading.Event()
        self.record = False
        self.steps_ms: list[float] = []
        self.steps_cpu_ms: list[float] = []

    def run(self) -> None:
        import numpy as np

        k = 0
        next_t = time.perf_counter()
        while not self.stop.is_set():
            q = np.array([0.5 + 0.3 * math.sin(k * 1e-3), 0.8 + 0.2 * math.cos(k * 7e-4), 0.1])
            t0, c0 = time.perf_counter(), time.thread_time()
            self.solver.solve(q, qd=np.zeros(3), dt_s=1e-3)
            if self.record:
                self.steps_ms.append((time.perf_counter() - t0) * 1e3)
                self.steps_cpu_ms.append((time.thread_time() - c0) * 1e3)
            k += 1
            next_t += 1e-3
            delay = next_t - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_t = time.perf_counter()


def _spawn_clients(urls: list[str], seconds: float) -> subprocess.Popen:
    code = ("import sys; from cuffguard.bench.viz import _clients_main; "
            "_clients_main(sys.argv[1].split(','), float(sys.argv[2]))")
    return subprocess.Popen([sys.executable, "-c", code, ",".join(urls), str(seconds)])


def _clients_main(urls: list[str], seconds: float) -> None:
    """Child process: headless viewers that send the camera message, then read until ``seconds`` pass."""
    import websockets
    from websockets.typing import Subprotocol

    from cuffguard.viz.server import camera_message, subprotocol

    async def one(url: str) -> None:
        async with websockets.connect(url, subprotocols=[Subprotocol(subprotocol())], max_size=None,
                                      compression=None) as ws:
            await ws.send(camera_message())
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(ws.recv(), timeout=0.5)

    async def main() -> None:
        await asyncio.gather(*(one(u) for u in urls))

    asyncio.run(main())


def run(args: argparse.Namespace) -> dict:
    import numpy as np

    from cuffguard.viz.fake import demo_board
    from cuffguard.viz.scene_geometry import RobotKinematics, RobotSetup, SceneGeometry
    from cuffguard.viz.server import VizServer

    setup = RobotSetup()
    geom = SceneGeometry(robot=setup)
    kin = RobotKinematics(setup)
    frames, q = [], None
    for k in range(120):  # a 4 s loop of poses, IK up front (the runner has joint states)
        pose = np.array([0.6 + 0.4 * math.sin(2 * math.pi * k / 120), 0.9 + 0.3 * math.cos(2 * math.pi * k / 120), 0.1])
        q = kin.joints_for_pose(pose, geom.upper_arm_m, q)
        frames.append((pose, q))
    boards = [demo_board(layer=k % 5, seed=k) for k in range(6)]
    source = _BenchSource(geom)
    out: dict[str, object] = {"rate_hz": 30, "board_every_frames": args.board_every,
                              "board_points": len(boards[0]["allowed"]) * len(boards[0]["allowed"][0])}
    pipeline = _Pipeline()
    pipeline.start()
    try:
        with VizServer(rate_hz=30.0) as viz:
            feeder = _Feeder(source, frames, boards, args.board_every)
            feeder.start()
            try:
                out["pipeline_step_0_views"] = _pipeline_only(pipeline, args.seconds)
                for n in (1, args.clients):
                    tick, steps = _with_clients(viz, source, pipeline, n, args.seconds)
                    out[f"update_tick_{n}_clients"] = tick
                    if n == args.clients:
                        out[f"pipeline_step_{n}_views"] = steps
            finally:
                feeder.stop.set()
    finally:
        pipeline.stop.set()
        pipeline.join(2.0)
    return out


def _steps(pipeline: _Pipeline, seconds: float) -> dict:
    wall, cpu = _percentiles(pipeline.steps_ms), _percentiles(pipeline.steps_cpu_ms)
    return {**wall, "cpu_median_ms": cpu.get("median_ms"), "cpu_p99_ms": cpu.get("p99_ms"),
            "steps_per_s": round(wall["n"] / seconds, 1)}


def _pipeline_only(pipeline: _Pipeline, seconds: float) -> dict:
    pipeline.steps_ms.clear()
    pipeline.steps_cpu_ms.clear()
    pipeline.record = True
    time.sleep(seconds)
    pipeline.record = False
    return _steps(pipeline, seconds)


def _with_clients(viz, source, pipeline: _Pipeline, n: int, seconds: float) -> tuple[dict, dict]:
    urls = [viz.upstream_ws(viz.issue_ticket(1, source)) for _ in range(n)]
    proc = _spawn_clients(urls, seconds + 15.0)
    try:
        deadline = time.monotonic() + 15.0
        while len(viz.clients()) < n:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"only {len(viz.clients())} of {n} viewers connected")
            time.sleep(0.05)
        time.sleep(1.0)  # let the initial scenes go out
        viz.stats.tick_ms.clear()
        viz.stats.tick_cpu_ms.clear()
        pipeline.steps_ms.clear()
        pipeline.steps_cpu_ms.clear()
        pipeline.record = True
        time.sleep(seconds)
        pipeline.record = False
        ticks, ticks_cpu = list(viz.stats.tick_ms), list(viz.stats.tick_cpu_ms)
    finally:
        proc.terminate()
        proc.wait(10.0)
    deadline = time.monotonic() + 10.0
    while viz.clients() and time.monotonic() < deadline:
        time.sleep(0.05)
    result: dict[str, float | None] = dict(_percentiles(ticks))
    cpu = _percentiles(ticks_cpu)
    result.update(cpu_median_ms=cpu.get("median_ms"), cpu_p99_ms=cpu.get("p99_ms"),
                  cpu_per_client_median_ms=round((cpu.get("median_ms") or 0.0) / n, 4),
                  ticks_per_s=round(len(ticks) / seconds, 1))
    return result, _steps(pipeline, seconds)


class _BenchSource:
    """FakeSource without IK in the loop: frames carry precomputed joint states."""

    def __init__(self, geom) -> None:
        from cuffguard.viz.fake import FakeSource

        self._fake = FakeSource(geom)
        self._lock = threading.Lock()
        self._frame: dict | None = None
        self.seq = 0

    def publish(self, pose, joints) -> None:
        layer = (self._fake.board() or {}).get("layer", 0)
        with self._lock:
            self.seq += 1
            self._frame = {"seq": self.seq, "t_s": self.seq / 30, "state": "running", "mode": "robot",
                           "pose_rad": list(map(float, pose)), "joints_rad": list(map(float, joints)),
                           "force_n": [5.0, -10.0, 3.0], "layer": layer, "n_layers": 5,
                           "board_seq": self._fake.board_seq,
                           "bundles": {"Infraspinatus_I": 0.1, "Supraspinatus_A": 0.2},
                           "targets": {"infraspinatus": 0.2, "supraspinatus": 0.2}}

    def set_board(self, board: dict) -> None:
        self._fake.set_board(board)

    def latest_frame(self) -> dict | None:
        with self._lock:
            return self._frame

    def board(self) -> dict | None:
        return self._fake.board()

    def geometry(self):
        return self._fake.geometry()
