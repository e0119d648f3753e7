"""A device session's samples into the pipeline: shoulder angles, arm wrench, the muscle stage.

Runs on the session runner's thread. Each sample is converted (robot flange or camera skeleton →
model angles, :mod:`cuffguard.session.device_setup` / :mod:`cuffguard.session.camera_stage`) and,
while the session runs, fed to :meth:`Pipeline.observe` with the speed and interval from the previous
sample's device clock — at the device's rate. A sample that waited longer than ``MAX_LAG_S`` (a
starved thread's backlog) is *held* (:meth:`Pipeline.hold`: the last forces over its interval) unless
it is among the newest ``MIN_SOLVED`` of its batch, so a starved loop catches up quickly and still
covers all the time in the fatigue; a burst of fresh samples is solved in full.
"""

from __future__ import annotations

import time

import numpy as np

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.bus import codec
from cuffguard.bus.messages import RobotState
from cuffguard.game.pipeline import Pipeline
from cuffguard.session.camera_stage import CameraStage
from cuffguard.session.device_hub import Received
from cuffguard.session.device_setup import angles_of, arm_wrench_of

#: Longest interval one sample integrates [s]; a longer gap (a pause, a lost device) is not fatigue time.
MAX_DT_S = 0.1
MAX_LAG_S = 0.1
MIN_SOLVED = 4


class DeviceIntake:
    """The newest pose, force and joints of the device, and the pipeline's muscle stage fed from it."""

    def __init__(self, pipe: Pipeline, setup: BraceGeometry | None, camera: CameraStage | None) -> None:
        self.pipe, self.setup, self.camera = pipe, setup, camera
        self.pose = pipe.q.copy()
        self.force: np.ndarray | None = None
        self.joints: np.ndarray | None = None
        self.last: Received | None = None
        self._prev: tuple[np.ndarray, int] | None = None

    def restart(self) -> None:
        """The next sample starts a new interval (after a pause: that time is not integrated)."""
        self._prev = None

    def take(self, items: list[Received], running: bool) -> None:
        """One drained batch, oldest first."""
        newest, stale = len(items) - MIN_SOLVED, time.monotonic() - MAX_LAG_S  # one clock read per batch
        for k, item in enumerate(items):
            self._one(item, running, solve=k >= newest or item.arrival >= stale)

    def _one(self, item: Received, running: bool, solve: bool) -> None:
        msg = item.msg
        try:
            q = angles_of(msg, self.setup) if self.camera is None else self.camera.angles_of(msg, self.setup)
            wrench = arm_wrench_of(msg, self.setup)
        except ValueError:
            self.pipe.solver_failures += 1  # an unconvertible pose counts as a failed frame
            return
        if q is None:
            return
        self.last, self.pose = item, q
        self.force = None if wrench is None else wrench[:3]
        self.joints = np.array(codec.array(msg, "q"), dtype=float) if isinstance(msg, RobotState) else None
        if not running:
            self._prev = None
            return
        prev, self._prev = self._prev, (q, msg.t_ns)
        if prev is None:
            return
        dt = min(max((msg.t_ns - prev[1]) * 1e-9, 1e-3), MAX_DT_S)
        if solve:
            self.pipe.observe(q, (q - prev[0]) / dt, dt, wrench)
        else:
            self.pipe.hold(dt)
