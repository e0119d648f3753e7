"""The iiwa 7 R800 model, the intent sources and the patient's tremor."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cuffguard.robotsim import bot, iiwa, script
from cuffguard.robotsim.patient import LatestIntent, Muscles, PatientParams


def test_zero_pose_stands_upright_with_the_published_link_lengths() -> None:
    robot = iiwa.build()
    pose = iiwa.frame_pose(robot, np.zeros(7), robot.flange)
    np.testing.assert_allclose(pose.translation, [0, 0, 0.34 + 0.4 + 0.4 + 0.126], atol=1e-12)
    axes = [robot.data.oMi[j].rotation[:, 2] for j in range(1, 8)]
    expected = [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]]
    np.testing.assert_allclose(axes, expected, atol=1e-12)


def test_limits_are_the_datasheet_values() -> None:
    m = iiwa.build().model
    np.testing.assert_allclose(np.degrees(m.upperPositionLimit), [170, 120, 170, 120, 170, 120, 175])
    np.testing.assert_allclose(m.effortLimit, [176, 176, 110, 110, 110, 40, 40])
    np.testing.assert_allclose(np.degrees(m.velocityLimit), [98, 98, 100, 130, 140, 180, 180])


def test_link_centres_of_mass_land_where_the_table_puts_them_at_q0() -> None:
    robot = iiwa.build(tool=None)
    pin.forwardKinematics(robot.model, robot.data, np.zeros(7))
    for j in range(1, 8):
        com = robot.data.oMi[j].act(robot.model.inertias[j].lever)
        np.testing.assert_allclose(com, iiwa.LINK_COM_S[j - 1], atol=1e-12)
    assert sum(robot.model.inertias[j].mass for j in range(1, 8)) == pytest.approx(19.4348)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7))
def test_tool_adds_exactly_its_weight_through_the_jacobian(qs: list[float]) -> None:
    q = np.asarray(qs) * iiwa.Q_LIMIT
    tool = iiwa.Tool()
    with_tool, bare = iiwa.build(tool), iiwa.build(None)
    g_diff = (pin.computeGeneralizedGravity(with_tool.model, with_tool.data, q)
              - pin.computeGeneralizedGravity(bare.model, bare.data, q))
    expected = np.zeros(7)
    flange = pin.SE3(np.eye(3), np.array([0, 0, iiwa.FLANGE_D_M]))
    for mass, at in ((tool.sensor_mass_kg, np.array([0, 0, 0.5 * tool.sensor_thickness_m])),
                     (tool.brace_mass_kg, np.array([0, 0, tool.sensor_thickness_m]) + tool.brace_com_in_sensor)):
        fid = with_tool.model.addFrame(pin.Frame(f"p{at[2]}", 7, flange * pin.SE3(np.eye(3), at),
                                                 pin.FrameType.OP_FRAME))
        data = with_tool.model.createData()
        jac = pin.computeFrameJacobian(with_tool.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        expected += jac[:3].T @ np.array([0, 0, 9.81 * mass])
    np.testing.assert_allclose(g_diff, expected, atol=1e-9)


def test_bad_tool_is_rejected() -> None:
    with pytest.raises(ValueError, match="brace_mass_kg"):
        iiwa.Tool(brace_mass_kg=-1.0)


def test_bot_is_deterministic_smooth_and_inside_its_box() -> None:
    a, b, c = bot.WanderBot(seed=3), bot.WanderBot(seed=3), bot.WanderBot(seed=4)
    t = np.arange(0.0, 60.0, 0.01)
    pa = np.array([a.at(x) for x in t])
    np.testing.assert_array_equal(pa, [b.at(x) for x in t])
    assert not np.allclose(pa, [c.at(x) for x in t])
    assert np.all(pa >= bot.DEFAULT_BOX[:, 0] - 1e-12) and np.all(pa <= bot.DEFAULT_BOX[:, 1] + 1e-12)
    speed = np.abs(np.diff(pa, axis=0)) / 0.01
    assert speed.max() < np.radians(90.0)         # rad/s: human-like, no jumps
    assert np.ptp(pa, axis=0).min() > np.radians(15.0)  # it really wanders


def test_script_parses_interpolates_and_loops() -> None:
    t, a = script.parse_script("# demo\nt_s,pe_deg,se_deg,ar_deg\n0,0,30,0\n2,40,70,20\n")
    s = script.ScriptIntent(t, a)
    np.testing.assert_allclose(np.degrees(s.at(1.0)), [20, 50, 10])
    np.testing.assert_allclose(np.degrees(s.at(5.0)), [40, 70, 20])
    np.testing.assert_allclose(np.degrees(script.ScriptIntent(t, a, loop=True).at(3.0)), [20, 50, 10])


@pytest.mark.parametrize("text, match", [
    ("t,pe,se,ar\n0,0,0,0\n", "header"),
    ("t_s,pe_deg,se_deg,ar_deg\n0,0,x,0\n", ":2:"),
    ("t_s,pe_deg,se_deg,ar_deg\n1,0,0,0\n1,0,0,0\n", "increase"),
    ("t_s,pe_deg,se_deg,ar_deg\n", "no trajectory"),
])
def test_bad_scripts_say_what_is_wrong(text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        script.parse_script(text)


def test_missing_script_file_is_a_value_error(tmp_path) -> None:
    with pytest.raises(ValueError, match="cannot read"):
        script.load_script(tmp_path / "nope.csv")


def test_latest_intent_returns_the_newest_message_not_after_t() -> None:
    li = LatestIntent()
    assert li.at(1.0) is None
    li.push(1.0, [0.1, 0.2, 0.3])
    li.push(2.0, [0.4, 0.5, 0.6])
    np.testing.assert_allclose(li.at(1.5), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(li.at(9.0), [0.4, 0.5, 0.6])
    with pytest.raises(ValueError):
        li.push(3.0, [np.nan, 0, 0])


def test_tremor_has_the_configured_rms_and_band() -> None:
    dt = 1e-3
    m = Muscles(PatientParams(tremor_rms_nm=0.2, torque_limit=(50.0, 50.0, 50.0)), dt, seed=1)
    zeros = np.zeros(3)
    x = np.array([m.torque(zeros, zeros, zeros, None) for _ in range(20000)])[2000:, 0]
    assert np.sqrt(np.mean(x ** 2)) == pytest.approx(0.2, rel=0.25)
    spectrum = np.abs(np.fft.rfft(x)) ** 2
    freqs = np.fft.rfftfreq(len(x), dt)
    assert 7.0 < freqs[np.argmax(spectrum)] < 11.0


angle = st.floats(-1.5, 1.5)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(angle, angle, angle), min_size=1, max_size=30))
def test_setpoint_trails_within_the_dead_band_and_stays_in_the_rom(path: list[tuple[float, float, float]]) -> None:
    from cuffguard.robotsim.impedance import SetpointTracker

    tracker = SetpointTracker(np.radians(3.0))
    rom = np.array([[-1.0, 1.0], [0.2, 1.2], [-0.5, 0.5]])
    tracker.set_rom(rom)
    for theta in path:
        tracker.update(np.asarray(theta), follow=True)
        assert np.all(tracker.theta_d >= rom[:, 0]) and np.all(tracker.theta_d <= rom[:, 1])
        inside = np.clip(theta, rom[:, 0], rom[:, 1])
        assert np.all(np.abs(tracker.theta_d - inside) <= np.radians(3.0) + 1e-12)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 5000.0), min_size=3, max_size=3), st.lists(st.floats(0.0, 300.0), min_size=3,
       max_size=3), st.lists(st.floats(0.0, 200.0), min_size=3, max_size=3), st.floats(0.0, 20.0))
def test_any_impedance_within_bounds_is_accepted_and_beyond_is_not(kt, kr, dt_, dr) -> None:
    from cuffguard.robotsim.impedance import MAX_STIFFNESS, check_gains

    k, d = check_gains(np.r_[kt, kr], np.r_[dt_, [dr] * 3])
    assert k.shape == d.shape == (6,)
    with pytest.raises(ValueError):
        check_gains(np.r_[kt, kr] + MAX_STIFFNESS * 1.01, np.r_[dt_, [dr] * 3])
