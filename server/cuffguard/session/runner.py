"""One live session: a thread that runs the pipeline on a device's samples (or the patient's pointer).

The thread (never the asyncio loop, never a Zenoh callback) wakes on each device sample (a
:class:`~cuffguard.session.device_hub.Subscription`) or on its own timer and, in order: applies
clinician commands and patient inputs, feeds every new device sample to the muscle stage
(:mod:`cuffguard.session.device_intake`, at the device's rate), checks the device (lost → paused,
back: :mod:`cuffguard.session.device_watch`), sends the robot a heartbeat every ``HEARTBEAT_S`` while
running, and every ``TICK_S`` (early, right after a fresh sample, when due within ``EARLY_S``) runs
one game frame, publishes it, and then the balancer (when due, ≥ 10 Hz). Samples and events are
written in one transaction every ``FLUSH_S``.

Robot safety: pausing (by the clinician or because the device was lost), stopping or ending sends
the robot ``compliant_hold`` at once and stops the heartbeats, which flow only while the session runs,
so the robot's own watchdog (200 ms, kuka-sim and the real controller alike) holds it compliantly
even when the command cannot reach it; resuming sends heartbeats and then ``resume``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.bus.messages import PoseIntent, RobotCmd
from cuffguard.game.laptop import LaptopConfig, step_dot
from cuffguard.game.pipeline import Pipeline
from cuffguard.game.progress import ProgressConfig, ProgressWatch
from cuffguard.session.camera_stage import CameraStage
from cuffguard.session.device_hub import DeviceHub, Subscription
from cuffguard.session.device_intake import MAX_DT_S, DeviceIntake
from cuffguard.session.device_setup import SETUP_SOURCES
from cuffguard.session.device_watch import LOST_GRACE_S, DeviceWatch
from cuffguard.session.frames import FrameContext, board_message, sample_columns, sample_values, session_frame
from cuffguard.session.robot_reach import PendingReach
from cuffguard.store.samples import SampleRepository
from cuffguard.store.sessions import SessionRepository

log = logging.getLogger(__name__)

TICK_S = 1.0 / 30.0
EARLY_S = 0.5 * TICK_S
HEARTBEAT_S = 0.04
FLUSH_S = 0.5
#: A join link still shows the final score (an ``end`` message, no game) this long after the end [s].
TOKEN_GRACE_S = 300.0
END_STATES = {"completed": "completed", "safety_stop": "safety_stop", "timeout": "stopped"}


class SessionRunner:
    """Thread-safe façade (commands, inputs, newest frame) over one session's loop thread."""

    def __init__(self, session_id: int, mode: str, device_id: str | None, pipeline: Pipeline, *,
                 hub: DeviceHub | None, sessions: SessionRepository, samples: SampleRepository,
                 setup: BraceGeometry | None, geometry: dict, rating_period_s: float = 60.0,
                 laptop: LaptopConfig | None = None, on_end: Callable[[SessionRunner], None] | None = None,
                 camera: CameraStage | None = None, reach: PendingReach | None = None,
                 progress: ProgressConfig | None = None) -> None:
        if mode != "laptop" and (hub is None or device_id is None):
            raise ValueError(f"a {mode} session needs a device")
        self.session_id, self.mode, self.device_id, self.pipe = session_id, mode, device_id, pipeline
        self._reach = reach  # a robot's reach map still being computed: applied when it is ready
        self._progress = ProgressWatch(progress or ProgressConfig())  # "no progress" alert for the clinician
        self.hub, self.sessions, self.samples, self.setup = hub, sessions, samples, setup
        self._geometry, self.rating_period_s, self.on_end = geometry, rating_period_s, on_end
        self.laptop = laptop or LaptopConfig()
        self.camera = camera  # camera mode on a skeleton device: angles + Jang's torque level (camera_stage)
        self.columns = sample_columns(pipeline) + ([] if camera is None else list(camera.columns))
        self.state = "running"
        self.end_reason: str | None = None
        self.bad_inputs = 0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._commands: deque[tuple[str, threading.Event, list]] = deque()
        self._inputs: deque[dict] = deque(maxlen=256)
        self._listeners: set[Callable[[], None]] = set()
        self._events: list[dict] = []
        self._pending_samples: list = []
        self._pending_events: list = []
        self._frame: dict | None = None
        self._board: dict | None = None
        self._seq = 0
        self._sample_seq = 0
        self._sub: Subscription | None = None
        # device / player state (loop thread only)
        self.intake = DeviceIntake(pipeline, setup, camera)
        self._watch = DeviceWatch()
        self._pointer = pipeline.q[:2].copy()
        self._layer = pipeline.layer
        self._next_rating_t = rating_period_s
        self._rating_due = False
        self._safety: str | None = None
        self.thread = threading.Thread(target=self._run, name=f"session-{session_id}", daemon=True)

    # -- any thread --------------------------------------------------------------------------------
    def start(self) -> None:
        self.sessions.update(self.session_id, state="running", started_at=time.time(), columns=self.columns)
        if self.hub is not None and self.device_id is not None:
            self._sub = self.hub.subscribe(self.device_id, notify=None)
        detail: dict = {}
        source = self._geometry.get("robot_setup_source")
        if source:  # robot sessions: whose set-up the angles use, as a key for the UI and as text
            detail["robot_setup_source"] = source
            detail["robot_setup"] = SETUP_SOURCES[source]
        reach = self._geometry.get("robot_reach")
        if reach:  # robot sessions: the share of the board's poses the robot can hold, or why unknown
            detail["robot_reach"] = reach  # the same object a later map's robot_reach event carries
        if self.camera is not None and self.camera.calibration is not None:
            detail["camera"] = self.camera.calibration.to_json()
        self._event("start", detail)
        self.thread.start()

    def request(self, action: str, timeout_s: float = 5.0) -> str | None:
        """Apply ``pause``/``resume``/``stop``/``shutdown`` on the loop thread; None when done, else why not."""
        if not self.thread.is_alive():
            return f"session is {self.state}"
        done = threading.Event()
        out: list[str] = []
        self._commands.append((action, done, out))
        self._wake.set()
        if not done.wait(timeout_s):
            return "the session did not answer in time"
        return out[0] if out else None

    def submit(self, message: dict) -> None:
        """A validated patient input (pointer, layer, intent, rating), applied on the loop thread."""
        self._inputs.append(message)
        self._wake.set()

    def count_bad_input(self) -> None:
        with self._lock:
            self.bad_inputs += 1

    def latest_frame(self) -> dict | None:
        with self._lock:
            return self._frame

    def board(self) -> dict | None:
        with self._lock:
            return self._board

    def geometry(self) -> dict:
        return dict(self._geometry)

    def events_since(self, cursor: int) -> tuple[list[dict], int]:
        with self._lock:
            return self._events[cursor:], len(self._events)

    def subscribe(self, notify: Callable[[], None]) -> Callable[[], None]:
        """``notify()`` after each new frame or event (on the loop thread: keep it tiny); returns the remover."""
        with self._lock:
            self._listeners.add(notify)

        def remove() -> None:
            with self._lock:
                self._listeners.discard(notify)
        return remove

    @property
    def ended(self) -> bool:
        return self.state not in ("running", "paused")

    # -- loop thread ---------------------------------------------------------------------------------
    def _event(self, kind: str, detail: dict) -> None:
        ev = {"t_s": round(self.pipe.t_s, 4), "kind": kind, "detail": detail}
        with self._lock:
            self._events.append(ev)
            self._pending_events.append((ev["t_s"], time.time(), kind, detail))
        self._notify()

    def _notify(self) -> None:
        with self._lock:
            listeners = tuple(self._listeners)
        for notify in listeners:
            try:
                notify()
            except Exception:  # a closed event loop must not stop the session
                log.debug("listener failed", exc_info=True)

    def _run(self) -> None:
        next_tick = last_tick = last_hb = last_flush = time.monotonic()
        self._publish_frame()
        try:
            if self.mode == "robot":
                self._robot("heartbeat")
                self._robot("resume")
            while not self.ended:
                now = time.monotonic()
                beating = self.mode == "robot" and self.state == "running"
                wait = max(0.0, min(next_tick, last_hb + HEARTBEAT_S if beating else next_tick) - now)
                if self._sub is not None:
                    self._sub.wait(wait)
                else:
                    self._wake.wait(wait)
                self._wake.clear()
                self._apply_commands()
                self._apply_inputs()
                self._apply_reach()
                sampled = self._drain_device()
                now = time.monotonic()
                if self.mode == "robot" and self.state == "running" and now - last_hb >= HEARTBEAT_S:
                    self._robot("heartbeat")
                    last_hb = now
                # A tick due within EARLY_S runs right after a fresh sample: the frame then shows that
                # sample (not one up to a device period old); ticks still average TICK_S.
                if now >= next_tick or (sampled and now >= next_tick - EARLY_S):
                    # A starved thread catches up in frames of about TICK_S (≥ 30 samples per second
                    # of session), at most MAX_DT_S at once: beyond that the session clock lags.
                    elapsed = min(now - last_tick, MAX_DT_S)
                    steps = max(1, min(round(elapsed / TICK_S), 3))
                    for _ in range(steps):
                        if not self.ended:
                            self._tick(elapsed / steps)
                    self._publish_frame()
                    if self.state == "running":
                        # After the frame, not before: the balancer (≈ 6 ms when due, ≥ 10 Hz) then never
                        # delays a frame; its new board goes out with the next one.
                        self.pipe.balance(self.intake.pose, self.pipe.t_s)
                    last_tick = now
                    next_tick = max(next_tick + TICK_S, now + 0.25 * TICK_S)
                if now - last_flush >= FLUSH_S or self.ended:
                    self._flush()
                    last_flush = now
        except Exception as exc:
            log.exception("session %s failed", self.session_id)
            self._end("stopped", f"error: {type(exc).__name__}: {exc}")
        finally:
            if self._sub is not None:
                self._sub.close()
            self._flush()
            self._answer_pending()

    def _hold_robot(self) -> None:
        """Command the compliant hold at once; the robot's own watchdog (heartbeats stop) is the backstop
        for when this command cannot reach it (device lost, server dead)."""
        if self.mode == "robot":
            self._robot("compliant_hold")

    def _robot(self, command: str) -> None:
        assert self.hub is not None and self.device_id is not None
        try:
            self.hub.send(self.device_id, "robot_cmd", RobotCmd, command=command)
        except Exception:
            log.warning("could not send %s to %s", command, self.device_id, exc_info=True)

    # commands and inputs ------------------------------------------------------------------------------
    def _apply_commands(self) -> None:
        while self._commands:
            action, done, out = self._commands.popleft()
            why = self._command(action)
            if why is not None:
                out.append(why)
            done.set()

    def _answer_pending(self) -> None:
        while self._commands:
            _, done, out = self._commands.popleft()
            out.append(f"session is {self.state}")
            done.set()

    def _command(self, action: str) -> str | None:
        # Pause and resume ask for a state, so asking for the one the session is in succeeds and changes
        # nothing: a clinician's Pause that crosses the safety's own pause (device lost) is not an error.
        if action == "pause":
            if self.state == "paused":
                return None
            if self.state != "running":
                return f"session is {self.state}"
            self._set_state("paused", "pause", {"by": "clinician"})
        elif action == "resume":
            if self.state == "running":
                return None
            if self.state != "paused":
                return f"session is {self.state}"
            if not self._device_ok():
                return "the device is offline"
            self._resume({})
        elif action == "stop":
            self._end("stopped", "stopped by clinician")
        elif action == "shutdown":
            self._end("interrupted", "server shutdown")
        else:
            return f"unknown action {action!r}"
        return None

    def _resume(self, detail: dict) -> None:
        self.intake.restart()
        self._set_state("running", "resume", detail)
        if self.mode == "robot":
            self._robot("heartbeat")
            self._robot("resume")

    def _apply_reach(self) -> None:
        detail = None if self._reach is None else self._reach.poll(self.pipe)
        if detail is not None:
            self._reach = None
            self._geometry["robot_reach"] = detail
            self._event("robot_reach", detail)

    def _apply_inputs(self) -> None:
        while self._inputs:
            msg = self._inputs.popleft()
            kind = msg["type"]
            if kind == "rating":
                detail = {"value": msg["value"], "prompted": self._rating_due}
                if self.camera is not None:  # Jang's comparison: mean CE [%] over the rating period
                    detail["ce"] = self.camera.stream.rating_period_ce()
                self._event("rating", detail)
                self._rating_due = False
            elif self.state != "running":
                continue
            elif kind == "pointer" and self.mode == "laptop":
                self._pointer = self.pipe.board.clip_xy(msg["xy"])
            elif kind == "layer" and self.mode == "laptop":
                n = self.pipe.grid.axes.axial_rot.size
                self._layer = int(np.clip(self._layer + int(msg["delta"]), 0, n - 1))
            elif kind == "intent" and self.mode != "laptop" and self.hub is not None and self.device_id:
                self.hub.send(self.device_id, "input", PoseIntent, angles=np.asarray(msg["pose_rad"], dtype=float),
                              source="play")
            else:
                self.count_bad_input()

    # device ----------------------------------------------------------------------------------------
    def _device_seen(self) -> tuple[bool, float | None]:
        """(liveliness present, seconds since the newest sample) of this session's device."""
        assert self.hub is not None and self.device_id is not None
        st = self.hub.latest(self.device_id)
        return (False, None) if st is None else (st.alive, st.age_s)

    def _device_ok(self) -> bool:
        return self.mode == "laptop" or DeviceWatch.fresh(*self._device_seen())

    def _drain_device(self) -> bool:
        """Take the device's new samples and check it; True if a sample came."""
        if self._sub is None:
            return False
        sampled = self._take_samples()
        seen = self._device_seen()
        if self._watch.needs_grace(*seen) and self._sub.wait(LOST_GRACE_S):
            sampled = self._take_samples() or sampled
            seen = self._device_seen()
        change = self._watch.update(*seen, time.monotonic())
        if change is None:
            return sampled
        alive, age = seen
        self._event("device_back" if change == "back" else "device_lost",
                    {"alive": alive, "since_last_sample_ms": None if age is None else round(age * 1000.0, 1)})
        if change == "lost" and self.state == "running":
            self._set_state("paused", "pause", {"by": "safety", "reason": "device lost"})
        return sampled

    def _take_samples(self) -> bool:
        assert self._sub is not None
        items = self._sub.drain()
        self.intake.take(items, self.state == "running")
        return bool(items)

    # game ----------------------------------------------------------------------------------------------
    def _tick(self, dt: float) -> None:
        if self.state == "running":
            pipe = self.pipe
            if self.mode == "laptop":
                q = step_dot(pipe.q, self._pointer, self._layer, pipe.board, dt, self.laptop)
                pipe.observe(q, (q - pipe.q) / dt, dt)
                self.intake.pose = q
            else:
                q = self.intake.pose
            layer_before = pipe.layer
            tick = pipe.tick(q, dt)
            for kind, detail in tick.events:
                self._event(kind, detail)
            if pipe.layer != layer_before:
                self._event("layer_change", {"layer": pipe.layer})
            for kind, detail in self._progress.update(pipe.t_s, pipe.levels, pipe.targets):
                self._event(kind, detail)
            if pipe.t_s >= self._next_rating_t and not self._rating_due:
                self._rating_due = True
                self._next_rating_t = pipe.t_s + self.rating_period_s
                self._event("rating_prompt", {})
            row = self._sample_row()
            with self._lock:
                self._pending_samples.append((self._sample_seq, pipe.t_s, time.time(), row))
            self._sample_seq += 1
            if tick.ended:
                reason = tick.reason or "completed"
                if reason == "safety_stop":
                    over = {g: round(pipe.levels[g] - pipe.targets[g], 4) for g in pipe.groups}
                    self._safety = f"fatigue past target by more than the margin: {over}"
                self._end(END_STATES.get(reason, "stopped"), reason)

    def _sample_row(self) -> np.ndarray:
        row = sample_values(self.pipe, self.intake.pose, self.intake.force)
        if self.camera is None:
            return row
        for t_s, gap_s in self.camera.take_gaps():
            self._event("camera_gap", {"camera_t_s": round(t_s, 3), "gap_s": round(gap_s, 3)})
        return np.concatenate([row, self.camera.values()])

    def _publish_frame(self) -> None:
        pipe = self.pipe
        intake = self.intake
        item = intake.last
        ctx = FrameContext(self.session_id, self.mode, pipe.config.version, pipe.config.game.safety_margin,
                           self.state, self._watch.online, self._rating_due, self._safety,
                           None if item is None else int(item.msg.t_ns), intake.pose, intake.force, intake.joints)
        frame = session_frame(pipe, ctx, self._seq, time.time_ns())
        if self.camera is not None:
            frame["camera"] = self.camera.fields()
        self._seq += 1
        with self._lock:
            board = self._board
            stale = board is None or (board["board_seq"], board["layer"]) != (frame["board_seq"], frame["layer"])
        new_board = board_message(pipe, frame["layer"]) if stale else board
        with self._lock:
            self._frame, self._board = frame, new_board
        self._notify()

    # state -------------------------------------------------------------------------------------------------
    def _set_state(self, state: str, event: str, detail: dict) -> None:
        self.state = state
        if state == "paused":
            self._hold_robot()
        self.sessions.update(self.session_id, state=state, solver_failures=self.pipe.solver_failures,
                             bad_inputs=self.bad_inputs)
        self._event(event, detail)
        self._flush()  # state changes are stored at once, with the events that led to them
        self._publish_frame()

    def _end(self, state: str, reason: str) -> None:
        if self.ended:
            return
        self.state, self.end_reason = state, reason
        self._hold_robot()
        result = self.pipe.result(reason)
        result["bad_inputs"] = self.bad_inputs
        if self.camera is not None:
            result["camera"] = self.camera.summary()  # the torque level at the end, pauses included
        self._event("end", {"state": state, "end_reason": reason})
        self._flush()
        self.sessions.update(self.session_id, state=state, ended_at=time.time(), result=result,
                             solver_failures=self.pipe.solver_failures, bad_inputs=self.bad_inputs)
        self.sessions.expire_tokens(self.session_id, grace_s=TOKEN_GRACE_S)
        self._publish_frame()
        if self.on_end is not None:
            self.on_end(self)

    def _flush(self) -> None:
        with self._lock:
            samples, events = self._pending_samples, self._pending_events
            self._pending_samples, self._pending_events = [], []
        if samples or events:
            try:
                self.samples.append(self.session_id, samples, events)
            except Exception:
                log.exception("could not store %d samples of session %s", len(samples), self.session_id)
