"""The session manager (``app.state.sessions``): builds, starts, finds and stops session runners.

One :class:`~cuffguard.session.runner.SessionRunner` thread per running or paused session. On start-up
:meth:`SessionManager.recover` marks sessions a dead server left running or paused as ``interrupted``
(their samples stay); on shutdown :meth:`SessionManager.close` ends live ones the same way.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.game.pipeline import Pipeline, PipelineConfig
from cuffguard.game.rules import GameConfig
from cuffguard.session.camera_stage import camera_stage_for
from cuffguard.session.config import SessionConfig
from cuffguard.session.device_hub import DeviceHub, DeviceState
from cuffguard.session.device_setup import reported_setup, robot_setup, setup_json, setup_source
from cuffguard.session.models import ModelStore
from cuffguard.session.robot_reach import PendingReach
from cuffguard.session.runner import SessionRunner
from cuffguard.store.db import Database
from cuffguard.store.samples import SampleRepository
from cuffguard.store.sessions import SessionRecord, SessionRepository

log = logging.getLogger(__name__)


class SessionManager:
    def __init__(self, db: Database, hub: DeviceHub | None, models: ModelStore) -> None:
        self.db, self.hub, self.models = db, hub, models
        self.sessions = SessionRepository(db)
        self.samples = SampleRepository(db)
        self._runners: dict[int, SessionRunner] = {}
        self._lock = threading.Lock()
        self.models_timeout_s = 30.0
        self.reach_wait_s = 1.0  # a robot set-up's reach map: a stored one loads, a new one follows later
        self.device_wait_s = 10.0  # start waits this long for a device that is (re)connecting

    def recover(self) -> list[int]:
        """Sessions left running/paused by a previous process → ``interrupted``."""
        return self.sessions.interrupt_unfinished()

    def get(self, session_id: int) -> SessionRunner | None:
        with self._lock:
            return self._runners.get(session_id)

    def list(self) -> list[SessionRunner]:
        with self._lock:
            return list(self._runners.values())

    def start(self, record: SessionRecord, patient: object | None = None) -> SessionRunner:
        """Build the pipeline of a ``created`` session and start its thread (ValueError if it cannot run)."""
        with self._lock:
            if record.id in self._runners or record.state != "created":
                raise ValueError(f"session {record.id} is {record.state}, only a created session can start")
        cfg = SessionConfig.from_json(record.config)
        if record.mode != "laptop":
            if self.hub is None or record.device_id is None:
                raise ValueError("this session needs a device")
            st = self.hub.latest(record.device_id)
            deadline = time.monotonic() + self.device_wait_s
            # A robot's set-up comes in its info: wait for that too, so the session does not start on
            # the lab defaults while the reply is on its way.
            while (st is None or not st.online or (record.mode == "robot" and not st.info_seen)) \
                    and time.monotonic() < deadline:
                time.sleep(0.1)
                st = self.hub.latest(record.device_id)
            if st is None or not st.online:
                raise ValueError(f"device {record.device_id!r} is not online")
            if record.mode == "robot" and not st.info_seen:
                log.warning("device %s sent no info: session %s uses the lab's default robot set-up",
                            record.device_id, record.id)
        if not self.models.wait(self.models_timeout_s):
            raise ValueError("the muscle models are still loading; try again in a moment")
        if not record.models:
            self.sessions.update(record.id, models=dict(self.models.versions))
        grid, params = self.models.grid, self.models.params
        assert grid is not None and params is not None
        device = self._device(record)
        setup, reported = self._robot_setup(record, cfg, patient, device)
        game = GameConfig(version=cfg.version, safety_margin=cfg.margin, max_duration_s=cfg.max_duration_s)
        seed = cfg.seed if cfg.seed is not None else record.id
        pipe = Pipeline(grid, params, cfg.targets, self.models.muscles(),
                        PipelineConfig(balancer=cfg.balancer, game=game), np.random.default_rng(seed))
        upper_arm = getattr(patient, "upper_arm_m", None)
        geometry = {"side": getattr(patient, "side", None), "upper_arm_m": upper_arm,
                    "forearm_m": getattr(patient, "forearm_m", None), "hand_m": getattr(patient, "hand_m", None),
                    "mass_kg": getattr(patient, "mass_kg", None), "sex": getattr(patient, "sex", None),
                    "robot_setup": None if setup is None else setup_json(setup),
                    "robot_setup_source": None if setup is None else setup_source(cfg.robot_setup, reported)}
        reach = None if setup is None else self._limit_to_reach(record.id, setup, pipe, geometry)
        camera = camera_stage_for(self.db, record.mode, getattr(device, "kind", None), patient, record.config)
        if camera is not None and camera.calibration is not None:
            geometry["camera"] = camera.calibration.to_json()
        runner = SessionRunner(record.id, record.mode, record.device_id, pipe, hub=self.hub, sessions=self.sessions,
                               samples=self.samples, setup=setup, geometry=geometry,
                               rating_period_s=cfg.rating_period_s, camera=camera, reach=reach)
        with self._lock:
            self._runners[record.id] = runner
        runner.start()
        return runner

    def prepare(self, record: SessionRecord, patient: object | None = None) -> None:
        """Start what a created session will need that takes a while: a robot set-up's reach map."""
        if record.mode != "robot" or self.models.error is not None:
            return
        try:
            setup, _ = self._robot_setup(record, SessionConfig.from_json(record.config), patient,
                                         self._device(record))
            if setup is not None and self.models.wait(0):  # still loading: start will ask for it
                self.models.reach_job(setup)
        except (ValueError, RuntimeError) as exc:  # start reports it; nothing to prepare
            log.info("session %s: nothing prepared: %s", record.id, exc)

    def _device(self, record: SessionRecord) -> DeviceState | None:
        return None if self.hub is None or record.device_id is None else self.hub.latest(record.device_id)

    @staticmethod
    def _robot_setup(record: SessionRecord, cfg: SessionConfig, patient: object | None,
                     device: DeviceState | None) -> tuple[BraceGeometry | None, dict]:
        """A robot session's set-up and what its device reported: the session's own set-up wins over
        the device's, which wins over the lab defaults."""
        if record.mode != "robot":
            return None, {}
        reported = reported_setup(device)
        overrides = {**reported, **(cfg.robot_setup or {})}
        return robot_setup(overrides, getattr(patient, "upper_arm_m", None)), reported

    def _limit_to_reach(self, session_id: int, setup: BraceGeometry, pipe: Pipeline,
                        geometry: dict) -> PendingReach | None:
        """The board holds only the poses the robot can reach: a stored map limits ``pipe`` now (and goes
        into ``geometry``); a new set-up's map is returned pending, for the runner to apply when ready."""
        reach = PendingReach(self.models.reach_job(setup), session_id)
        reach.job.done.wait(self.reach_wait_s)  # a stored map loads in milliseconds
        if (applied := reach.poll(pipe)) is None:
            return reach
        geometry["robot_reach"] = applied
        return None

    def close(self, timeout_s: float = 5.0) -> None:
        """End every live session as ``interrupted`` (server shutdown) and wait for the threads."""
        for runner in self.list():
            if not runner.ended:
                runner.request("shutdown", timeout_s)
        for runner in self.list():
            runner.thread.join(timeout_s)
