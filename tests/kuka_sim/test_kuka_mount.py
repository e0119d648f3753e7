"""How the brace sits on the flange (iiwa.Tool.brace_rot/brace_shift_m) and the robot-through-the-arm check."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cuffguard.adapters.kuka_sim import KukaSimConfig
from cuffguard.biomech import robot_angles as ra
from cuffguard.robotsim import iiwa, reach
from cuffguard.robotsim.config import DEFAULT_PLACEMENT, LAB_PLACEMENT, PLACEMENTS, SimConfig
from cuffguard.robotsim.simulator import Simulator, brace_geometry

ALONG_HUMERUS = iiwa.brace_mount_rotation(0.0, -np.pi / 2, 0.0)


def test_mount_angles_name_the_approach_direction() -> None:
    np.testing.assert_allclose(iiwa.brace_mount_rotation(0.0, 0.0, 0.0), iiwa.LATERAL_MOUNT, atol=1e-15)
    # elevation −90°: the flange sits below the elbow on the humerus axis, its z axis up the humerus (E's y)
    np.testing.assert_allclose(ALONG_HUMERUS.T @ [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], atol=1e-15)
    tool = iiwa.Tool(brace_rot=tuple(map(tuple, ALONG_HUMERUS)))
    flange_in_e = tool.brace_in_flange().inverse().translation
    np.testing.assert_allclose(flange_in_e, [0.0, -0.1083, 0.0], atol=1e-12)


def test_along_the_humerus_axial_rotation_is_a_turn_of_the_flange_about_its_own_axis() -> None:
    """The reason to search mounts: with the flange on the humerus axis, axial rotation is joint 7's job."""
    tool = iiwa.Tool(brace_rot=tuple(map(tuple, ALONG_HUMERUS)))
    t_fe = tool.brace_in_flange()
    geom = ra.BraceGeometry()
    r_bp, p_bp = np.asarray(geom.shoulder_rot), np.asarray(geom.shoulder_pos)
    flanges = []
    for ar in np.radians([-80.0, 0.0, 90.0]):
        r_ph = ra.humerus_rotation([0.4, 1.2, ar])
        t_be = pin.SE3(r_bp @ r_ph, p_bp + r_bp @ r_ph @ np.array([0.0, -0.2817, 0.0]))
        flanges.append(t_be * t_fe.inverse())
    for f in flanges[1:]:
        np.testing.assert_allclose(f.translation, flanges[0].translation, atol=1e-12)
        np.testing.assert_allclose(f.rotation[:, 2], flanges[0].rotation[:, 2], atol=1e-12)  # same axis
    turn = np.degrees(np.linalg.norm(pin.log3(flanges[0].rotation.T @ flanges[2].rotation)))
    assert turn == pytest.approx(170.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"brace_rot": ((1, 0, 0), (0, 1, 0), (0, 0, -1))}, "brace_rot"),     # a mirror, not a rotation
    ({"brace_rot": ((1, 0, 0), (0, 1, 0))}, "brace_rot"),
    ({"brace_rot": ((2, 0, 0), (0, 1, 0), (0, 0, 1))}, "brace_rot"),
    ({"brace_rot": "x"}, "brace_rot"),
    ({"brace_shift_m": (0.3, 0.0)}, "brace_shift_m"),
    ({"brace_shift_m": (np.nan, 0.0)}, "brace_shift_m"),
    ({"brace_shift_m": (0.0,)}, "brace_shift_m"),
])
def test_bad_mounts_are_rejected(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        iiwa.Tool(**kwargs)
    if "brace_shift_m" in kwargs and len(kwargs["brace_shift_m"]) == 2:  # the adapter's option says why too
        bad = ",".join(str(v) for v in (0, 0, 0, *kwargs["brace_shift_m"]))
        with pytest.raises(ValueError, match=r"brace_shift_m|brace_mount"):
            KukaSimConfig(id="k", brace_mount=bad)


def test_the_default_tool_is_the_default_placements_mount_everywhere() -> None:
    cfg, lab = SimConfig(), ra.BraceGeometry()
    assert PLACEMENTS[DEFAULT_PLACEMENT].tool() == cfg.tool
    assert KukaSimConfig(id="k").sim_config().tool == cfg.tool
    assert PLACEMENTS[LAB_PLACEMENT].tool() == iiwa.Tool()  # the lab's lateral mount: BraceGeometry's defaults
    facing = brace_geometry(SimConfig(tool=iiwa.Tool(), shoulder_pos=lab.shoulder_pos, shoulder_rot=lab.shoulder_rot,
                                      gravity_base=lab.gravity_base))
    for name in ("brace_in_flange_rot", "brace_in_flange_pos", "sensor_in_flange_pos", "brace_com_in_sensor"):
        np.testing.assert_allclose(getattr(lab, name), getattr(facing, name), atol=1e-9, err_msg=name)


@pytest.mark.parametrize("name", sorted(PLACEMENTS))
def test_brace_lands_on_the_elbow_and_the_server_reads_the_arms_angles(name: str) -> None:
    place = PLACEMENTS[name]
    r_bp, p_bp, g_b = place.arrays()
    cfg = SimConfig(tool=place.tool(), shoulder_rot=tuple(map(tuple, r_bp)), shoulder_pos=tuple(p_bp),
                    gravity_base=tuple(g_b))
    sim = Simulator(cfg)
    pin.framesForwardKinematics(sim.model, sim.data, sim.q)
    brace, elbow = sim.data.oMf[sim.f_brace], sim.data.oMf[sim.f_elbow]
    assert np.linalg.norm(brace.translation - elbow.translation) < 1e-4  # the start IK stops at 1e-4
    assert np.linalg.norm(pin.log3(brace.rotation.T @ elbow.rotation)) < 1e-4
    snap = sim.snapshot()
    angles = ra.flange_to_angles(snap.flange_pose, cfg.geometry)
    np.testing.assert_allclose(angles, ra.thorax_angles_to_model_q(sim.qa), atol=1e-3)
    for q in (np.radians([-60.0, 20.0, -70.0]), np.radians([70.0, 130.0, 85.0])):  # and the inverse, exactly
        np.testing.assert_allclose(ra.flange_to_angles(ra.angles_to_flange(q, cfg.geometry), cfg.geometry), q,
                                   atol=1e-9)


def test_a_link_through_the_forearm_is_a_collision_and_one_beside_it_is_not() -> None:
    q = np.zeros((1, 7))  # the arm stands straight up the base's z axis
    pts, _ = reach.robot_points(q)
    elbow, shoulder = np.array([0.3, 0.0, 0.6]), np.array([0.3, 0.0, 0.88])
    through = reach.arm_collides(q, shoulder_pos=shoulder, elbow=elbow, forearm_dir=np.array([-1.0, 0.0, 0.0]))
    beside = reach.arm_collides(q, shoulder_pos=shoulder, elbow=elbow, forearm_dir=np.array([1.0, 0.0, 0.0]))
    assert through.tolist() == [True] and beside.tolist() == [False]
    assert np.allclose(pts[0, :, :2], 0.0) and pts[0, -1, 2] == pytest.approx(1.14 + iiwa.FLANGE_D_M)


def test_bot_box_poses_span_the_bots_box() -> None:
    from cuffguard.robotsim.bot import DEFAULT_BOX

    p = reach.bot_box_poses()
    assert p.shape == (48, 3)
    np.testing.assert_allclose(p.min(axis=0), DEFAULT_BOX[:, 0])
    np.testing.assert_allclose(p.max(axis=0), DEFAULT_BOX[:, 1])
