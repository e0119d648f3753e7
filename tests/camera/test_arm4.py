"""The Table 3 arm on pinocchio: kinematics, static torque closed form, RNEA vs energy balance."""

import math

import numpy as np
import pinocchio as pin
import pytest

from cuffguard.biomech.arm4 import DH_OFFSETS_ALPHAS, build_arm4, forward_points, shoulder_torque
from cuffguard.biomech.segments import arm_params

G = 9.81


@pytest.fixture(scope="module")
def arm():
    return build_arm4(arm_params("male", 78.0, 0.32, 0.26, 0.19, held_kg=0.0))


def test_forward_points_match_pinocchio_frames(arm):
    rng = np.random.default_rng(3)
    for q in rng.uniform(-3, 3, (20, 4)):
        pin.forwardKinematics(arm.model, arm.data, q)
        pin.updateFramePlacements(arm.model, arm.data)
        e, w = forward_points(q, 0.32, 0.26)
        assert np.allclose(arm.data.oMf[arm.model.getFrameId("elbow")].translation, e[0], atol=1e-12)
        assert np.allclose(arm.data.oMf[arm.model.getFrameId("wrist")].translation, w[0], atol=1e-12)


def test_zero_posture_hangs_down_with_forearm_forward():
    e, w = forward_points(np.zeros((1, 4)), 0.3, 0.25)
    assert np.allclose(e[0], [0.3, 0, 0]) and np.allclose(w[0], [0.3, 0.25, 0])


@pytest.mark.parametrize("sex,held", [("male", 0.0), ("female", 0.0), ("male", 2.27), ("female", 1.36)])
def test_static_horizontal_arm_matches_closed_form(sex, held):
    p = arm_params(sex, 70.0, 0.31, 0.25, 0.18, held_kg=held)
    a = build_arm4(p)
    q = np.array([math.pi / 2, 0.0, 0.3, -math.pi / 2])  # straight arm pointing forward
    tau = a.rnea(q, np.zeros(4), np.zeros(4), [G, 0, 0])
    ua, la, hd = p.upper_arm, p.forearm, p.hand
    closed = G * (ua.mass_kg * ua.com_from_proximal_m + la.mass_kg * (0.31 + la.com_from_proximal_m)
                  + hd.mass_kg * (0.56 + hd.com_from_proximal_m))  # hand mass includes the held weight
    assert shoulder_torque(tau) == pytest.approx(closed, rel=1e-9)
    assert abs(tau[0]) == pytest.approx(closed, rel=1e-9)  # all of it about the flexion axis z0


def test_hanging_arm_needs_no_torque(arm):
    tau = arm.rnea(np.array([0.0, 0.0, 0.4, -math.pi / 2]), np.zeros(4), np.zeros(4), [G, 0, 0])
    assert shoulder_torque(tau) == pytest.approx(0.0, abs=1e-9)


def _dh_rotations(q):
    """Independent numpy D-H chain: rotations of frames 3 and 4 in frame 0."""
    r = np.eye(3)
    out = []
    for qi, (off, alpha) in zip(q, DH_OFFSETS_ALPHAS, strict=True):
        th = qi + off
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(alpha), math.sin(alpha)
        r = r @ np.array([[ct, -ca * st, sa * st], [st, ca * ct, -sa * ct], [0, sa, ca]])
        out.append(r)
    return out[2], out[3]


def _energy(p, q, qd, h=1e-6):
    """Kinetic + potential energy from positions and rotations by finite differences (no pinocchio)."""
    def coms_and_rots(qq):
        e, w = forward_points(qq[None], p.upper_arm_m, p.forearm_m)
        r3, r4 = _dh_rotations(qq)
        c3 = e[0] + r3 @ np.array(p.link3_com)
        c4 = w[0] + r4 @ np.array(p.link4_com)
        return c3, c4, r3, r4
    c3, c4, r3, r4 = coms_and_rots(q)
    c3b, c4b, r3b, r4b = coms_and_rots(q + h * qd)
    c3a, c4a, r3a, r4a = coms_and_rots(q - h * qd)
    v3, v4 = (c3b - c3a) / (2 * h), (c4b - c4a) / (2 * h)
    def body_omega(r, ra, rb):
        w = r.T @ (rb - ra) / (2 * h)
        return np.array([w[2, 1], w[0, 2], w[1, 0]])
    w3, w4 = body_omega(r3, r3a, r3b), body_omega(r4, r4a, r4b)
    ke = 0.5 * p.link3_mass * v3 @ v3 + 0.5 * p.link4_mass * v4 @ v4
    ke += 0.5 * w3 @ np.diag(p.link3_inertia) @ w3 + 0.5 * w4 @ np.diag(p.link4_inertia) @ w4
    g = np.array([G, 0.0, 0.0])  # gravity along +x0
    pe = -(p.link3_mass * g @ c3 + p.link4_mass * g @ c4)
    return ke + pe


def test_rnea_power_equals_rate_of_energy_on_a_moving_arm():
    p = arm_params("male", 78.0, 0.32, 0.26, 0.19, held_kg=1.0)
    a = build_arm4(p)
    w = np.array([1.3, 0.7, 1.9, 1.1])
    amp = np.array([1.2, 0.6, 0.9, 0.7])
    base = np.array([0.8, -0.3, 0.2, -0.9])
    for t in np.linspace(0.1, 3.0, 12):
        q, qd, qdd = base + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w**2 * np.sin(w * t)
        tau = a.rnea(q, qd, qdd, [G, 0, 0])
        dt = 1e-4
        def state(s):
            return base + amp * np.sin(w * s), amp * w * np.cos(w * s)
        e_plus, e_minus = _energy(p, *state(t + dt)), _energy(p, *state(t - dt))
        de_dt = (e_plus - e_minus) / (2 * dt)
        assert tau @ qd == pytest.approx(de_dt, rel=1e-4, abs=1e-4)


def test_batched_torques_match_single_calls(arm):
    rng = np.random.default_rng(5)
    q, v, acc = rng.normal(size=(3, 6, 4))
    g = rng.normal(size=(6, 3))
    batch = arm.torques(q, v, acc, g)
    for k in range(6):
        assert np.allclose(batch[k], arm.rnea(q[k], v[k], acc[k], g[k]))


def test_torques_shape_error(arm):
    with pytest.raises(ValueError):
        arm.torques(np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), [G, 0, 0])
