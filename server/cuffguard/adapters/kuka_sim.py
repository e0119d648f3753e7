"""``kuka-sim``: a simulated KUKA LBR iiwa 7 R800 holding a virtual patient's elbow, on the bus.

Publishes ``cuffguard/device/<id>/robot/state`` (:class:`RobotState`) at ``--rate-hz`` while the
simulation (:mod:`cuffguard.robotsim`) runs at 1 kHz, paced by the wall clock; subscribes to
``robot/cmd`` (:class:`RobotCmd`) and, with ``--patient input``, to ``input`` (:class:`PoseIntent`).

Heartbeat: once a heartbeat has arrived, 200 ms (wall clock) without one trips the watchdog →
mode "compliant_hold", ``heartbeat_ok=False`` and a note; "resume" (with live heartbeats) leaves
it. Before the first heartbeat the robot runs unsupervised unless ``--require-heartbeat`` (then it
starts in compliant hold) — ``make run``'s demo device runs without it.
"""

from __future__ import annotations

import collections
import json
import time
from dataclasses import dataclass, field

import msgspec
import numpy as np

from cuffguard.adapters.base import Adapter, AdapterConfig, register
from cuffguard.biomech import robot_angles as ra
from cuffguard.bus import codec
from cuffguard.bus.messages import DeviceInfo, PoseIntent, RobotCmd, RobotState
from cuffguard.robotsim import bot, script
from cuffguard.robotsim.config import DEFAULT_PLACEMENT, PLACEMENTS, Placement
from cuffguard.robotsim.patient import IntentSource, LatestIntent
from cuffguard.robotsim.simulator import SimConfig, Simulator, brace_geometry

#: Never simulate more than this per tick: a stalled process catches up slowly instead of freezing.
MAX_CATCH_UP_S = 0.05


def _vector(text: str, n: int, name: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n or not np.all(np.isfinite(values)):
        raise ValueError(f"{name} must be {n} comma-separated finite numbers, got {text!r}")
    return values


_DEFAULT = PLACEMENTS[DEFAULT_PLACEMENT]


@dataclass(frozen=True)
class KukaSimConfig(AdapterConfig):
    rate_hz: float = field(default=200.0, metadata={"help": "robot states published per second [Hz]"})
    patient: str = field(default="bot", metadata={"help": "intent source: bot | input | script:FILE"})
    seed: int = field(default=0, metadata={"help": "seed of the bot and the tremor noise"})
    require_heartbeat: bool = field(default=False, metadata={
        "help": "start in compliant hold until the first heartbeat (default: run unsupervised until one arrives)"})
    stiffness_trans: float = field(default=300.0, metadata={"help": "translational stiffness [N/m]"})
    stiffness_rot: float = field(default=10.0, metadata={"help": "rotational stiffness [N·m/rad]"})
    shoulder_pos: str = field(default=",".join(f"{v:.15g}" for v in _DEFAULT.shoulder_pos), metadata={
        "help": "patient's right GH centre in the robot base, x,y,z [m] (default: the default placement)"})
    shoulder_yaw_deg: float = field(default=_DEFAULT.patient_yaw_deg, metadata={
        "help": "patient's turn about the vertical from facing the robot [deg]"})
    mount_rpy_deg: str = field(default=",".join(f"{v:.15g}" for v in _DEFAULT.mount_rpy_deg), metadata={
        "help": "robot base orientation in the room, roll,pitch,yaw [deg] (sets gravity in the base)"})
    brace_mount: str = field(default=",".join(f"{v:.15g}" for v in _DEFAULT.brace_mount), metadata={
        "help": "brace on the flange: approach azimuth,elevation,roll [deg],shift x,y [m] (0,0,0,0,0 = lateral)"})
    report_setup: bool = field(default=True, metadata={
        "help": "report the simulator's set-up in the device info (--no-report-setup: behave like a robot "
                "that reports none, so the server falls back to its lab defaults)"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.patient not in ("bot", "input") and not self.patient.startswith("script:"):
            raise ValueError(f"--patient must be bot, input or script:FILE, got {self.patient!r}")
        if self.patient.startswith("script:"):
            script.load_script(self.patient.split(":", 1)[1])  # fail at start-up with the file's problem
        _vector(self.shoulder_pos, 3, "shoulder_pos")
        _vector(self.mount_rpy_deg, 3, "mount_rpy_deg")
        self.placement().tool()  # a bad brace mount fails here, with the tool's message

    def placement(self) -> Placement:
        return Placement(_vector(self.shoulder_pos, 3, "shoulder_pos"), self.shoulder_yaw_deg,
                         _vector(self.mount_rpy_deg, 3, "mount_rpy_deg"), _vector(self.brace_mount, 5, "brace_mount"))

    def sim_config(self) -> SimConfig:
        place = self.placement()
        rot, pos, gravity = place.arrays()
        k = (self.stiffness_trans,) * 3 + (self.stiffness_rot,) * 3
        return SimConfig(seed=self.seed, require_heartbeat=self.require_heartbeat, stiffness=k, tool=place.tool(),
                         shoulder_pos=tuple(pos), shoulder_rot=tuple(map(tuple, rot)), gravity_base=tuple(gravity))


@register
class KukaSimAdapter(Adapter):
    name = "kuka-sim"
    kind = "robot"
    config_class = KukaSimConfig
    description = "simulated KUKA LBR iiwa 7 with impedance control and a virtual patient arm"

    def setup(self) -> None:
        cfg = self.config
        assert isinstance(cfg, KukaSimConfig)
        self._cmds: collections.deque[RobotCmd] = collections.deque(maxlen=1000)
        self._intents: collections.deque[np.ndarray] = collections.deque(maxlen=1000)
        sim_cfg = cfg.sim_config()
        intent: IntentSource
        if cfg.patient == "bot":
            intent = bot.WanderBot(seed=cfg.seed, start=ra.thorax_angles_to_model_q(sim_cfg.start_angles))
        elif cfg.patient == "input":
            intent = self._latest = LatestIntent()
            self.subscribe("input", PoseIntent, self._on_input)
        else:
            times, angles = script.load_script(cfg.patient.split(":", 1)[1])
            intent = script.ScriptIntent(times, angles, loop=True)
        self.sim = Simulator(sim_cfg, intent)
        self._wall0: float | None = None
        self._last_hb_wall: float | None = None
        self._cmd_note = ""
        self.subscribe("robot_cmd", RobotCmd, self._on_cmd)
        self.publisher("robot_state")

    def info(self) -> DeviceInfo:
        """Say where this simulated patient sits (the brace geometry of the simulator's set-up), so the
        server converts flange poses with the same geometry the simulator uses."""
        from cuffguard.session.device_setup import setup_json

        cfg = self.config
        assert isinstance(cfg, KukaSimConfig)
        if not cfg.report_setup:
            return super().info()
        geometry = brace_geometry(self.sim.cfg)
        return msgspec.structs.replace(super().info(), setup=json.dumps(setup_json(geometry)))

    # Zenoh callbacks run on Zenoh threads: only decode and queue here (deque appends are atomic).
    def _on_cmd(self, cmd: RobotCmd) -> None:
        if cmd.command == "heartbeat":
            self._last_hb_wall = time.monotonic()
        self._cmds.append(cmd)

    def _on_input(self, msg: PoseIntent) -> None:
        self._intents.append(codec.array(msg, "angles").copy())

    def _apply_commands(self) -> None:
        sim = self.sim
        while self._cmds:
            cmd = self._cmds.popleft()
            try:
                sim.command(cmd.command,
                            stiffness=codec.array(cmd, "stiffness") if cmd.stiffness is not None else None,
                            damping=codec.array(cmd, "damping") if cmd.damping is not None else None,
                            rom=codec.array(cmd, "rom") if cmd.rom is not None else None)
                if cmd.command != "heartbeat":
                    self._cmd_note = ""
            except ValueError as exc:
                self._cmd_note = f"rejected {cmd.command}: {exc}"
        while self._intents:
            self._latest.push(sim.t, self._intents.popleft())

    def tick(self, t_s: float) -> None:
        sim = self.sim
        now = time.monotonic()
        self._apply_commands()
        # Wall-clock watchdog as well: if the simulation runs slower than real time, sim time alone
        # would stretch the 200 ms.
        if (self._last_hb_wall is not None and now - self._last_hb_wall > sim.cfg.heartbeat_timeout_s
                and sim.mode != "compliant_hold"):
            sim.trip_watchdog()
        if self._wall0 is None:
            self._wall0 = t_s - sim.t
        target = t_s - self._wall0
        sim.run_until(min(target, sim.t + MAX_CATCH_UP_S))
        if target - sim.t > 1.0:  # fell far behind (stalled machine): re-anchor, do not spiral
            self._wall0 = t_s - sim.t
        snap = sim.snapshot()
        note = snap.note or self._cmd_note
        self.publish("robot_state", RobotState, q=snap.q, qd=snap.qd, tau=snap.tau, flange_pose=snap.flange_pose,
                     wrench=snap.wrench, mode=snap.mode, heartbeat_ok=snap.heartbeat_ok,
                     unreachable=snap.unreachable, limit_margin_rad=snap.limit_margin_rad,
                     sim_time_s=snap.t, note=note, limit_joint=snap.limit_joint,
                     rom_margin_rad=None if snap.rom_margin_rad >= 1e3 else snap.rom_margin_rad,
                     stiffness=snap.stiffness, damping=snap.damping)
