"""Fixed-step 1 kHz simulation of the iiwa under impedance control, coupled to the virtual patient.

Plant: robot (links + F/T sensor + brace) and patient arm, each integrated with forward dynamics
(pinocchio ABA) and semi-implicit Euler (q̇ += a·dt, then q += q̇·dt), dt = 1 ms. They are coupled
at the elbow by a stiff spring-damper standing for brace padding and soft tissue (6 DoF,
``Coupling``); its wrench acts on the arm and, reversed, on the robot. Joints stop hard at the
datasheet limits (position clamped, velocity zeroed) and velocities are capped at the datasheet
speeds. Robot control, coupling and integration run every step; setpoint, null-space projector
and the patient's muscles every ``OUTER`` = 5 steps (200 Hz, held in between).

The F/T sensor reading is the wrench the brace side exerts on the sensor: the patient's wrench on
the brace plus the brace's weight minus its inertial force (brace rotational inertia neglected), in
the sensor frame, torque about the sensor origin.

Modes: "impedance" (setpoint trails the patient), "hold" (setpoint frozen, at least ``hold_gains``),
"compliant" (no stiffness: damping and the robot's own gravity compensation only),
"compliant_hold" (setpoint frozen, soft ``compliant_gains``; entered by the heartbeat watchdog).
Watchdog: once a heartbeat has been seen — or from the start with ``require_heartbeat`` — no
heartbeat for ``heartbeat_timeout_s`` (0.2 s) → "compliant_hold"; only "resume" (with a live
heartbeat) leaves it. Deterministic: same seed, same commands → same trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from cuffguard.biomech import robot_angles as ra
from cuffguard.robotsim import iiwa, ik_batch, ik_srs, reach
from cuffguard.robotsim.config import Coupling, SimConfig, brace_geometry
from cuffguard.robotsim.impedance import NullSpaceGains, SetpointTracker, check_gains, impedance_torque, null_projector
from cuffguard.robotsim.patient import IntentSource, Muscles, build_arm

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Steps per outer-loop update (5 → 200 Hz): setpoint, null-space projector and the patient's
#: muscles (a 150 ms-delayed, 0.35 s-smoothed human does not need 1 kHz; tremor at 9 Hz is well
#: resolved at 200 Hz). Robot control, coupling and integration run every step (1 kHz).
OUTER = 5
_NEAR_LIMIT_RAD = math.radians(2.0)
#: Limit checks run every step only when a joint is this close to a band (checked at 200 Hz). At the
#: capped speeds a joint moves at most 180 °/s · 5 ms = 0.9° between checks, so 2° is safe.
_GUARD_RAD = math.radians(2.0)
_UNREACHABLE_LAG_M = 0.05  # setpoint error the controller cannot close inside the ROM → unreachable
COMMANDS = ("heartbeat", "set_impedance", "hold", "compliant", "compliant_hold", "resume", "set_rom")
__all__ = ["COMMANDS", "Coupling", "SimConfig", "Simulator", "Snapshot", "brace_geometry"]


@dataclass
class Snapshot:
    """What the robot reports (SI units); see :class:`cuffguard.bus.messages.RobotState`."""

    t: float
    q: NDArray
    qd: NDArray
    tau: NDArray
    flange_pose: NDArray
    wrench: NDArray
    mode: str
    heartbeat_ok: bool
    unreachable: bool
    limit_margin_rad: float
    limit_joint: int
    rom_margin_rad: float
    stiffness: NDArray
    damping: NDArray
    note: str


def _pose7(pose: pin.SE3) -> NDArray:
    """Position + unit quaternion (w, x, y, z), w ≥ 0."""
    x, y, z, w = pin.Quaternion(pose.rotation).coeffs()
    quat = np.array([w, x, y, z]) if w >= 0 else -np.array([w, x, y, z])
    return np.concatenate([pose.translation, quat])


def null_space_energy(q: NDArray, ns: NullSpaceGains) -> NDArray:
    """Potential [J] of the null-space torques at joint angles ``q`` (..., 7): the posture springs plus
    the soft-limit springs (:func:`~cuffguard.robotsim.impedance.impedance_torque`)."""
    over = np.maximum(np.abs(q) - ns.soft_limit, 0.0)
    return 0.5 * np.sum(ns.posture_stiffness * q ** 2 + ns.k_limit * over ** 2, axis=-1)


def _start_ik(robot: iiwa.IiwaModel, tool: iiwa.Tool, target: pin.SE3, ns: NullSpaceGains,
              r_bp: NDArray, p_bp: NDArray) -> tuple[NDArray, float]:
    """Start configuration: of the closed-form solutions (:mod:`ik_srs`, all branches, 5° swivel steps)
    inside the joint limits and clear of the patient's body (:func:`reach.collides`; P in B = ``r_bp``,
    ``p_bp``), the one at the least null-space energy — where the null-space controller
    would take the arm anyway, so the robot does not swing its elbow round after the start — polished
    by :func:`iiwa.solve_ik`. Otherwise the multi-start IK of :mod:`ik_batch` (widest joint-limit
    margin among the converged starts). Returns (q, pose error norm)."""
    cand = ik_srs.brace_ik(target.rotation[None], target.translation[None], tool, 72)[0]
    inside = ik_srs.inside_limits(cand)
    if inside.any():
        inside[inside] = ~reach.collides(cand[inside], r_bp, p_bp)
    if inside.any():
        energy = np.where(inside, null_space_energy(np.nan_to_num(cand), ns), np.inf)
        q, err = iiwa.solve_ik(robot, target, cand[int(np.argmin(energy))])
        if err <= 1e-3:
            return q, err
    qs, pos_err, rot_err = ik_batch.solve(target.rotation[None], target.translation[None], tool, n_seeds=16)
    good = (pos_err[0] < 1e-3) & (rot_err[0] < 1e-3)
    margins = np.min(iiwa.Q_LIMIT - np.abs(qs[0]), axis=1)
    k = int(np.argmax(np.where(good, margins, -np.inf))) if good.any() else int(np.argmin(pos_err[0] + rot_err[0]))
    return iiwa.solve_ik(robot, target, qs[0, k])


class Simulator:
    """Robot and arm as one pinocchio model (robot joints 0–6, arm joints 7–9), so each 1 ms step
    costs one Jacobian pass, one gravity pass (controller's view) and one ABA."""

    def __init__(self, config: SimConfig | None = None, intent: IntentSource | None = None) -> None:
        self.cfg = c = config if config is not None else SimConfig()
        g = np.asarray(c.gravity_base, dtype=float)
        robot = iiwa.build(c.tool, g)
        ctrl = iiwa.build(None, g)
        self.robot = robot
        self.r_bp, self.p_bp, _, _ = c.geometry.arrays()
        self.intent = intent
        self.t = 0.0
        self.k, self.d = check_gains(c.stiffness, c.damping)
        self.tracker = SetpointTracker(c.deadband_rad)
        self.mode = "compliant_hold" if c.require_heartbeat else "impedance"
        self.note = "waiting for the first heartbeat" if c.require_heartbeat else ""
        self._hb_seen = False
        self._last_hb = -np.inf
        start = np.asarray(c.start_angles, dtype=float)
        self.target = self._brace_target(start)
        q_robot, err = _start_ik(robot, c.tool, self.target, c.nullspace, self.r_bp, self.p_bp)
        if err > 1e-3:
            raise ValueError(f"start pose {np.degrees(start).round(1).tolist()}° is not reachable (IK error {err:.3g})")
        self.tracker.update(start, follow=False)
        armature = list(iiwa.ARMATURE)
        if c.patient is not None:
            arm, _ = build_arm(c.patient, self.r_bp, self.p_bp, g)
            self.model = pin.appendModel(robot.model, arm, 0, pin.SE3.Identity())
            self.ctrl_model = pin.appendModel(ctrl.model, arm, 0, pin.SE3.Identity())
            armature += [c.patient.armature] * 3
            self.muscles: Muscles | None = Muscles(c.patient, c.dt * OUTER, c.seed)
            q_init = np.concatenate([q_robot, start])
        else:
            self.model, self.ctrl_model = robot.model, ctrl.model
            self.muscles = None
            q_init = q_robot
        for mdl in (self.model, self.ctrl_model):
            mdl.armature = np.array(armature)
            mdl.gravity = pin.Motion(g, np.zeros(3))
        self.data = self.model.createData()
        self.ctrl_data = self.ctrl_model.createData()
        self.f_brace = self.model.getFrameId("brace")
        self.f_sensor = self.model.getFrameId("ft_sensor")
        self.f_flange = self.model.getFrameId("flange")
        self.f_elbow = self.model.getFrameId("elbow") if self.muscles is not None else -1
        self.nv = self.model.nv
        self.q = q_init
        self.v = np.zeros(self.nv)
        self.a = np.zeros(self.nv)
        self._friction = np.array([iiwa.JOINT_FRICTION] * 7 + ([c.patient.passive_damping] * 3 if c.patient else []))
        self._tau_cmd = np.zeros(iiwa.N_JOINTS)
        self._w = np.zeros(6)        # coupling wrench on the arm, world-aligned, at the elbow
        self._null = np.eye(iiwa.N_JOINTS)
        self._jac = np.zeros((6, iiwa.N_JOINTS))
        self._tau_m = np.zeros(3)
        self._k_step = 0
        self._near_soft = self._near_hard = True  # until the first outer-loop check
        self.limit_hits = 0
        self._kc = np.array([c.coupling.k_lin] * 3 + [c.coupling.k_rot] * 3)
        self._dc = np.array([c.coupling.d_lin] * 3 + [c.coupling.d_rot] * 3)
        self._qmax = np.concatenate([iiwa.Q_LIMIT, np.full(self.nv - 7, np.inf)])
        self._vmax = np.concatenate([iiwa.QD_LIMIT, np.full(self.nv - 7, np.inf)])

    @property
    def target(self) -> pin.SE3:
        """The impedance setpoint: brace pose in the robot base."""
        return pin.SE3(self._rot_d, self._pos_d)

    @target.setter
    def target(self, pose: pin.SE3) -> None:
        self._rot_d, self._pos_d = pose.rotation.copy(), pose.translation.copy()

    @property
    def qa(self) -> NDArray:
        """Patient arm joint angles = shoulder angles (pe, se, ar) [rad]."""
        return self.q[7:10]

    # -- setpoints -----------------------------------------------------------------------------
    def _brace_target(self, theta: NDArray) -> pin.SE3:
        r_ph = ra.humerus_rotation(theta)
        rot = self.r_bp @ r_ph
        pos = self.p_bp + rot @ np.array([0.0, -self.cfg.geometry.humerus_m, 0.0])
        return pin.SE3(rot, pos)

    def brace_angles(self) -> NDArray:
        pose = self.data.oMf[self.f_brace]
        return ra.angles_from_direction_and_rotation(self.r_bp.T @ (pose.translation - self.p_bp),
                                                     self.r_bp.T @ pose.rotation)

    # -- commands ------------------------------------------------------------------------------
    def command(self, name: str, stiffness: NDArray | None = None, damping: NDArray | None = None,
                rom: NDArray | None = None) -> None:
        """Apply one robot command at the current simulated time; bad arguments raise ValueError."""
        if name == "heartbeat":
            self._hb_seen = True
            self._last_hb = self.t
        elif name == "set_impedance":
            if stiffness is None or damping is None:
                raise ValueError("set_impedance needs stiffness and damping")
            self.k, self.d = check_gains(stiffness, damping)
        elif name == "hold":
            self._freeze("hold", "holding position")
        elif name == "compliant":
            self.mode, self.note = "compliant", "compliant (commanded)"
        elif name == "compliant_hold":
            self._freeze("compliant_hold", "compliant hold (commanded)")
        elif name == "resume":
            if not self.heartbeat_ok():
                self.note = "resume refused: no live heartbeat"
                return
            self.mode, self.note = "impedance", ""
            self.tracker.theta_d = None
        elif name == "set_rom":
            self.tracker.set_rom(rom)
        else:
            raise ValueError(f"unknown robot command {name!r}; known: {COMMANDS}")

    def _freeze(self, mode: str, note: str) -> None:
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.target = self.data.oMf[self.f_brace].copy()
        self.mode, self.note = mode, note

    def trip_watchdog(self) -> None:
        """Enter compliant hold now (the adapter's wall-clock watchdog calls this)."""
        self._freeze("compliant_hold",
                     f"no heartbeat for {self.cfg.heartbeat_timeout_s * 1000:.0f} ms: compliant hold")
        self._last_hb = min(self._last_hb, self.t - 2 * self.cfg.heartbeat_timeout_s)

    def heartbeat_ok(self) -> bool:
        watching = self._hb_seen or self.cfg.require_heartbeat
        return not watching or self.t - self._last_hb <= self.cfg.heartbeat_timeout_s

    def _gains(self) -> tuple[NDArray, NDArray]:
        c = self.cfg
        if self.mode == "hold":
            return np.maximum(self.k, c.hold_gains), self.d
        if self.mode == "compliant":
            return np.zeros(6), self.d
        if self.mode == "compliant_hold":
            return np.asarray(c.compliant_gains, dtype=float), self.d
        return self.k, self.d

    # -- the step ------------------------------------------------------------------------------
    def step(self) -> None:
        c, dt, m, d = self.cfg, self.cfg.dt, self.model, self.data
        if self.mode != "compliant_hold" and not self.heartbeat_ok():
            self.trip_watchdog()
        q, v = self.q, self.v
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacement(m, d, self.f_brace)
        jac_full = pin.getFrameJacobian(m, d, self.f_brace, LWA)
        jac = jac_full[:, :7]
        pose = d.oMf[self.f_brace]
        p_r, rot_r = pose.translation, pose.rotation
        self._k_step += 1
        grav = pin.computeGeneralizedGravity(self.ctrl_model, self.ctrl_data, q)
        if self._k_step % OUTER == 1:  # outer loop at 200 Hz: setpoint, null space, patient
            if self.mode == "impedance" and self.tracker.update(self.brace_angles(), follow=True):
                assert self.tracker.theta_d is not None  # update() always sets it
                self.target = self._brace_target(self.tracker.theta_d)
            self._null = null_projector(jac, c.nullspace.damping_lambda)
            self._jac = jac
            q_abs = np.abs(q[:7])
            self._near_soft = bool((q_abs - (c.nullspace.soft_limit - _GUARD_RAD)).max() > 0.0)
            self._near_hard = bool((q_abs - (iiwa.Q_LIMIT - _GUARD_RAD)).max() > 0.0)
            if self.muscles is not None:
                intent = self.intent.at(self.t - self.muscles.p.reaction_delay_s) if self.intent is not None else None
                if intent is not None:  # intents are model coordinates; the patient's joints thorax angles
                    intent = ra.model_q_to_thorax_angles(intent)
                self._tau_m = self.muscles.torque(q[7:], v[7:], grav[7:], intent)
        k, dmp = self._gains()
        tau_r = impedance_torque(q[:7], v[:7], jac, p_r, rot_r, self._pos_d, self._rot_d,
                                 k, dmp, grav[:7], c.nullspace, self._null, self._near_soft)
        self._tau_cmd = tau_r
        if self.muscles is not None:
            pin.updateFramePlacement(m, d, self.f_elbow)
            jac_c = jac_full - pin.getFrameJacobian(m, d, self.f_elbow, LWA)
            pose_a = d.oMf[self.f_elbow]
            w = self._kc * np.concatenate((p_r - pose_a.translation, pin.log3(rot_r @ pose_a.rotation.T)))
            w += self._dc * (jac_c @ v)
            self._w = w
            tau = np.concatenate((tau_r, self._tau_m)) - jac_c.T @ w - self._friction * v
        else:
            tau = tau_r - self._friction * v
        self.a = pin.aba(m, d, q, v, tau)
        v = np.minimum(np.maximum(v + dt * self.a, -self._vmax), self._vmax)
        q = q + dt * v
        if self._near_hard and (np.abs(q) - self._qmax).max() > 0.0:
            self.limit_hits += 1
            hit = np.abs(q) > self._qmax
            q = np.minimum(np.maximum(q, -self._qmax), self._qmax)
            v[hit] = 0.0
        self.q, self.v = q, v
        self.t += dt

    def run_until(self, t_end: float, max_steps: int | None = None) -> int:
        """Step until the simulated time reaches ``t_end`` [s]; returns the number of steps."""
        n = round((t_end - self.t) / self.cfg.dt)
        n = max(0, n if max_steps is None else min(n, max_steps))
        for _ in range(n):
            self.step()
        return n

    # -- reporting -----------------------------------------------------------------------------
    def sensor_wrench(self) -> NDArray:
        """F/T reading in the sensor frame (force [N], torque about the sensor origin [N·m])."""
        m, d, tool = self.model, self.data, self.cfg.tool
        pin.forwardKinematics(m, d, self.q, self.v, self.a)
        pin.updateFramePlacements(m, d)
        sensor = d.oMf[self.f_sensor]
        brace = d.oMf[self.f_brace]
        r = sensor.rotation
        com = sensor.translation + r @ tool.brace_com_in_sensor
        acc = pin.getFrameClassicalAcceleration(m, d, self.f_sensor, LWA).linear
        load = tool.brace_mass_kg * (m.gravity.linear - acc)
        f_patient = -self._w[:3]
        force = f_patient + load
        torque = (pin.skew(brace.translation - sensor.translation) @ f_patient - self._w[3:]
                  + pin.skew(com - sensor.translation) @ load)
        return np.concatenate([r.T @ force, r.T @ torque])

    def snapshot(self) -> Snapshot:
        d = self.data
        wrench = self.sensor_wrench()  # also updates the frame placements
        fl = d.oMf[self.f_flange]
        margin, joint = iiwa.limit_margin(self.q[:7])
        theta = self.brace_angles()
        jac = self._jac[:3]  # from the last step (1 ms old)
        # Translational manipulability sqrt(det(J Jᵀ)) [m³]: ~0.05–0.2 in the workspace, → 0 at singularities.
        (a, b, c), (_, e, f), (_, _, i) = (jac @ jac.T).tolist()  # symmetric 3×3
        det = a * (e * i - f * f) - b * (b * i - f * c) + c * (b * f - e * c)
        manipulability = math.sqrt(max(det, 0.0))
        rom_margin = self.tracker.rom_margin(theta)
        lag = float(np.linalg.norm(self._pos_d - d.oMf[self.f_brace].translation))
        reasons = []
        if margin < _NEAR_LIMIT_RAD:
            reasons.append(f"joint A{joint + 1} at its limit")
        if manipulability < 2e-3:
            reasons.append("near a singularity")
        if self.mode in ("impedance", "hold") and lag > _UNREACHABLE_LAG_M and rom_margin >= 0.0:
            reasons.append(f"brace {lag * 100:.0f} cm from its setpoint")
        unreachable = bool(reasons)
        note = "; ".join([n for n in (self.note, ", ".join(reasons) + ": pose unreachable" if reasons else "") if n])
        tau_link = self._tau_cmd - iiwa.ARMATURE * self.a[:7] - iiwa.JOINT_FRICTION * self.v[:7]
        k, dmp = self._gains()
        return Snapshot(
            t=self.t, q=self.q[:7].copy(), qd=self.v[:7].copy(), tau=tau_link,
            flange_pose=_pose7(fl),
            wrench=wrench, mode=self.mode, heartbeat_ok=self.heartbeat_ok(),
            unreachable=unreachable, limit_margin_rad=margin, limit_joint=joint,
            rom_margin_rad=min(rom_margin, 1e3), stiffness=k.copy(), damping=dmp.copy(),
            note=note,
        )
