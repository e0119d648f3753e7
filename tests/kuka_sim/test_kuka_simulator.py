"""The 1 kHz simulation: impedance step response, static wrench, limits, heartbeat, ROM, determinism."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

from cuffguard.biomech import robot_angles as ra
from cuffguard.robotsim.bot import WanderBot
from cuffguard.robotsim.iiwa import Q_LIMIT, QD_LIMIT, TAU_LIMIT, Tool
from cuffguard.robotsim.simulator import SimConfig, Simulator, brace_geometry

# A set-up with the arm well inside its joint ranges, so the linear analysis below applies.
#: No patient, an upright robot facing the shoulder (the lab's rotation and lateral brace mount).
FREE = dict(patient=None, start_angles=tuple(np.radians([30.0, 60.0, 10.0])), shoulder_pos=(0.8, -0.2, 0.7),
            shoulder_rot=ra.DEFAULT_SHOULDER_ROT, gravity_base=ra.DEFAULT_GRAVITY_BASE, tool=Tool())


def _linear_step(sim: Simulator, dx: np.ndarray, n: int) -> np.ndarray:
    """x-response of the closed loop linearised at the current pose: what the gains imply."""
    m, d, ns = sim.model, sim.data, sim.cfg.nullspace
    mass = pin.crba(m, d, sim.q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    mass[np.diag_indices(7)] += m.armature
    jac = pin.computeFrameJacobian(m, d, sim.q, sim.f_brace, pin.LOCAL_WORLD_ALIGNED)
    k, dmp = (np.diag(g) for g in sim._gains())
    null = np.eye(7) - jac.T @ np.linalg.solve(jac @ jac.T + ns.damping_lambda * np.eye(6), jac)
    posture = np.zeros((7, 7))
    posture[4, 4] = posture[6, 6] = ns.k_posture
    stiff = jac.T @ k @ jac + null @ posture
    damp = jac.T @ dmp @ jac + np.diag(sim._friction) + ns.d_joint * null
    minv = np.linalg.inv(mass)
    a = np.zeros((15, 15))
    a[:7, 7:14] = np.eye(7)
    a[7:14, :7] = -minv @ stiff
    a[7:14, 7:14] = -minv @ damp
    a[7:14, 14] = minv @ jac.T @ k @ dx
    step = expm(a * sim.cfg.dt)
    x, out = np.zeros(15), np.empty(n)
    x[14] = 1.0
    for i in range(n):
        x = step @ x
        out[i] = (jac[:3] @ x[:7])[0]
    return out


def _overshoot_and_settling(y: np.ndarray, dt: float) -> tuple[float, float]:
    final = y[-300:].mean()
    outside = np.nonzero(np.abs(y - final) > 0.05 * abs(final))[0]
    return (y.max() - final) / final, (outside[-1] + 1) * dt if len(outside) else 0.0


def _step_response(damping: float) -> float:
    sim = Simulator(SimConfig(**FREE, stiffness=(1500.0,) * 3 + (60.0,) * 3, damping=(damping,) * 3 + (3.0,) * 3))
    sim.command("hold")
    sim.run_until(0.5)
    dx = np.array([0.02, 0, 0, 0, 0, 0])
    x0 = sim.data.oMf[sim.f_brace].translation[0]
    predicted = _linear_step(sim, dx, 3000)
    target = sim.target
    sim.target = pin.SE3(target.rotation, target.translation + dx[:3])
    measured = np.empty(3000)
    for i in range(3000):
        sim.step()
        measured[i] = sim.data.oMf[sim.f_brace].translation[0] - x0
    os_pred, ts_pred = _overshoot_and_settling(predicted, sim.cfg.dt)
    os_meas, ts_meas = _overshoot_and_settling(measured, sim.cfg.dt)
    assert measured[-300:].mean() == pytest.approx(0.02, rel=0.05)
    assert os_meas == pytest.approx(os_pred, abs=0.04)
    assert ts_meas <= 1.3 * ts_pred + 0.1   # settles within what the gains imply
    assert np.sqrt(np.mean((measured - predicted) ** 2)) < 0.1 * 0.02  # and follows the whole curve
    return os_meas


def test_impedance_step_response_matches_what_the_gains_imply() -> None:
    light, heavy = _step_response(25.0), _step_response(80.0)
    assert heavy < light - 0.03  # more damping, less overshoot: the gains matter


def test_static_wrench_is_the_uncompensated_arm_and_brace_load() -> None:
    cfg = SimConfig(seed=2)
    sim = Simulator(cfg)
    sim.muscles.active = False   # a relaxed patient: the robot carries arm + brace
    sim.command("hold")
    sim.run_until(5.0)
    assert np.abs(sim.v).max() < 2e-3  # at rest (the null-space mode is the slowest)
    snap = sim.snapshot()
    geom = brace_geometry(cfg)
    arm = ra.arm_wrench_from_sensor(snap.wrench, snap.flange_pose, geom)
    # Arm statics about the GH centre (P axes): the brace's moment balances the arm's weight.
    elbow, _ = ra.elbow_pose_in_shoulder(snap.flange_pose, geom)
    r_bp = np.asarray(geom.shoulder_rot)
    gravity_moment = np.zeros(3)
    pin.forwardKinematics(sim.model, sim.data, sim.q)
    for j in range(8, 11):
        inertia = sim.model.inertias[j]
        com_p = r_bp.T @ (sim.data.oMi[j].act(inertia.lever) - np.asarray(geom.shoulder_pos))
        gravity_moment += np.cross(com_p, r_bp.T @ (inertia.mass * np.asarray(geom.gravity_base)))
    brace_moment = np.cross(elbow, arm[:3]) + arm[3:]
    np.testing.assert_allclose(brace_moment, -gravity_moment, atol=0.05)
    assert np.linalg.norm(gravity_moment) > 3.0  # N·m: a real load, not a trivial zero
    # The sensor carries the brace's weight plus part of the arm's, never more than both.
    _, r_bf = ra._pose(snap.flange_pose)
    down = np.asarray(geom.gravity_base) / np.linalg.norm(geom.gravity_base)  # the base need not be upright
    lift = float((r_bf @ snap.wrench[:3]) @ down)
    arm_mass = sum(sim.model.inertias[j].mass for j in range(8, 11))
    assert 9.81 * cfg.tool.brace_mass_kg < lift < 9.81 * (cfg.tool.brace_mass_kg + arm_mass)


def test_joint_limits_speeds_and_torques_hold_while_the_bot_plays() -> None:
    start = ra.thorax_angles_to_model_q(SimConfig().start_angles)  # the bot moves in model coordinates
    sim = Simulator(SimConfig(seed=5), intent=WanderBot(seed=5, start=start))
    worst_q = worst_v = worst_tau = 0.0
    for _ in range(40):
        sim.run_until(sim.t + 0.25)
        snap = sim.snapshot()
        worst_q = max(worst_q, float(np.max(np.abs(snap.q) / Q_LIMIT)))
        worst_v = max(worst_v, float(np.max(np.abs(snap.qd) / QD_LIMIT)))
        worst_tau = max(worst_tau, float(np.max(np.abs(sim._tau_cmd) / TAU_LIMIT)))
    assert worst_q < 1.0 and worst_v <= 1.0 and worst_tau <= 1.0
    assert sim.limit_hits == 0
    assert np.ptp(np.degrees(sim.qa)) > 0  # the arm moved


def test_pushing_past_reach_never_exceeds_the_joint_limits() -> None:
    sim = Simulator(SimConfig(patient=None))
    sim.command("hold")
    target = sim.target
    sim.target = pin.SE3(target.rotation, target.translation + np.array([0.6, -0.6, -0.5]))
    for _ in range(1500):
        sim.step()
        assert np.all(np.abs(sim.q) <= Q_LIMIT) and np.all(np.abs(sim.v) <= QD_LIMIT)
    assert sim.snapshot().unreachable


def test_heartbeat_loss_goes_compliant_hold_within_250_ms() -> None:
    sim = Simulator(SimConfig(), intent=WanderBot(seed=1))
    sim.run_until(0.3)
    assert sim.mode == "impedance" and sim.snapshot().heartbeat_ok  # unsupervised before the first one
    sim.command("heartbeat")
    t_beat = sim.t
    while sim.mode != "compliant_hold" and sim.t < t_beat + 1.0:
        sim.step()
    assert 0.2 <= sim.t - t_beat <= 0.25
    snap = sim.snapshot()
    assert not snap.heartbeat_ok and "heartbeat" in snap.note
    sim.command("resume")
    assert sim.mode == "compliant_hold" and "refused" in sim.note
    sim.command("heartbeat")
    sim.command("resume")
    assert sim.mode == "impedance"


def test_require_heartbeat_starts_in_compliant_hold() -> None:
    sim = Simulator(SimConfig(require_heartbeat=True))
    assert sim.mode == "compliant_hold" and not sim.heartbeat_ok()


def test_rom_limits_make_the_robot_resist() -> None:
    def final_se(rom: np.ndarray | None) -> float:
        start = np.asarray(SimConfig().start_angles)
        push_up = WanderBot(seed=0, box=np.array([[start[0], start[0] + 1e-6], [1.6, 1.6 + 1e-6],
                                                   [start[2], start[2] + 1e-6]]), start=start)
        sim = Simulator(SimConfig(stiffness=(800.0,) * 3 + (20.0,) * 3), intent=push_up)
        sim.command("set_rom", rom=rom)
        sim.run_until(4.0)
        return float(sim.qa[1])

    free = final_se(None)
    rom = np.array([[-1.0, 1.0], [0.3, 0.9], [-1.0, 1.0]])
    limited = final_se(rom)
    assert free > 1.1
    assert limited < free - 0.15


def test_same_seed_same_motion() -> None:
    def run(seed: int) -> np.ndarray:
        sim = Simulator(SimConfig(seed=seed), intent=WanderBot(seed=seed))
        sim.run_until(1.0)
        return sim.q.copy()

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


def test_bad_commands_are_value_errors() -> None:
    sim = Simulator(SimConfig(patient=None))
    with pytest.raises(ValueError, match="unknown"):
        sim.command("dance")
    with pytest.raises(ValueError, match="stiffness"):
        sim.command("set_impedance", stiffness=np.full(6, -1.0), damping=np.ones(6))
    with pytest.raises(ValueError, match="ROM"):
        sim.command("set_rom", rom=np.array([[1.0, 0.0]] * 3))
    with pytest.raises(ValueError, match="not reachable"):
        Simulator(SimConfig(patient=None, shoulder_pos=(3.0, 0.0, 0.0)))


def test_commanded_compliant_hold_is_immediate_and_resume_needs_a_heartbeat() -> None:
    sim = Simulator(SimConfig(), intent=WanderBot(seed=2))
    sim.command("heartbeat")
    sim.run_until(0.1)
    sim.command("compliant_hold")
    assert sim.mode == "compliant_hold" and "commanded" in sim.snapshot().note
    sim.run_until(0.5)  # no heartbeat since 0.1 s: resume is refused until one arrives
    sim.command("resume")
    assert sim.mode == "compliant_hold"
    sim.command("heartbeat")
    sim.command("resume")
    assert sim.mode == "impedance"
