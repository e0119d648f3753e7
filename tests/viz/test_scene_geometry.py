"""Scene geometry: the drawn arm, robot, grid and helpers land where the project's kinematics put them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from cuffguard.biomech.model_angles import humerus_rotation_to_model_q, model_q_to_humerus_rotation
from cuffguard.viz import scene_geometry as sg
from cuffguard.viz.fake import demo_board
from cuffguard.viz.source import ReviewSource, scene_geometry_from

poses = st.tuples(st.floats(-1.2, 2.2), st.floats(0.15, 2.4), st.floats(-1.2, 1.2))
lengths = st.floats(0.15, 0.45)


def _rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = wxyz
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return r @ v


@settings(max_examples=60, deadline=None)
@given(poses, lengths, lengths, st.floats(0.1, 0.25))
def test_arm_segments_keep_their_lengths_and_the_pose_is_recovered(pose, lua, lfa, lh):
    geom = sg.SceneGeometry(upper_arm_m=lua, forearm_m=lfa, hand_m=lh)
    arm = sg.arm_pose(pose, geom)
    assert np.linalg.norm(arm.elbow - arm.shoulder) == pytest.approx(lua)
    assert np.linalg.norm(arm.wrist - arm.elbow) == pytest.approx(lfa)
    assert np.linalg.norm(arm.hand - arm.wrist) == pytest.approx(lh)
    # The elbow flexed 90°: forearm ⟂ humerus; and the model coordinates come back out of the drawn arm.
    assert float((arm.wrist - arm.elbow) @ (arm.elbow - arm.shoulder)) == pytest.approx(0.0, abs=1e-9)
    back = humerus_rotation_to_model_q(arm.rotation)
    assert model_q_to_humerus_rotation(back) == pytest.approx(arm.rotation, abs=1e-9)


@pytest.fixture(scope="module")
def model_arm():
    from cuffguard.biomech.shoulder_dynamics import ShoulderArm
    from cuffguard.modeltools.table_io import load_table

    table = load_table(None)
    return ShoulderArm(table), np.asarray(table.joint.elbow_center_humerus_m)


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0), (0.5, 0.8, 0.1), (1.2, 1.4, -0.5), (-0.6, 2.0, 0.9)])
def test_hand_lands_where_the_model_forward_kinematics_puts_it(q, model_arm):
    """The drawn humerus has the orientation of the project's pinocchio arm model at the same model
    coordinates; with the model's own humerus length the elbow lies within 3.5° of the model's elbow
    centre (the model's is 3.4° off the humerus axis), and the hand is forearm + hand beyond the elbow
    along the forearm, perpendicular to the humerus."""
    arm_model, elbow_h = model_arm
    geom = sg.SceneGeometry(upper_arm_m=float(np.linalg.norm(elbow_h)), forearm_m=0.25, hand_m=0.2)
    arm = sg.arm_pose(q, geom)
    r = arm_model.humerus_rotation(q)
    assert arm.rotation == pytest.approx(r, abs=1e-12)
    model_elbow = r @ elbow_h
    cos = float(arm.elbow @ model_elbow) / (np.linalg.norm(arm.elbow) * np.linalg.norm(model_elbow))
    assert math.degrees(math.acos(min(1.0, cos))) < 3.5
    assert arm.hand == pytest.approx(arm.elbow + r @ np.array([0.45, 0.0, 0.0]), abs=1e-12)
    if q == (0.0, 0.0, 0.0):  # at rest the arm hangs (elbow well below GH) and the hand points forward
        assert arm.elbow[1] < -0.95 * geom.upper_arm_m and arm.hand[0] - arm.elbow[0] > 0.4


def test_the_simulators_default_mount_is_posed_from_a_cold_start_at_every_bot_pose():
    """Stored robot samples carry no joints: the view finds them by IK. With the simulator's default set-up
    (robot hung from above, brace on a bracket) the local IK from its fixed start misses some poses, so the
    closed form seeds it; the brace must land on the drawn elbow at every pose of the bot's box that the
    set-up reaches (47 of 48 for ``mount_searched``)."""
    from cuffguard.robotsim.config import SimConfig, brace_geometry
    from cuffguard.robotsim.reach import bot_box_poses, reachability

    g = brace_geometry(SimConfig())
    setup = sg.RobotSetup(shoulder_rot=g.shoulder_rot, shoulder_pos=g.shoulder_pos,
                          brace_in_flange_rot=g.brace_in_flange_rot, brace_in_flange_pos=g.brace_in_flange_pos)
    geom = sg.SceneGeometry(upper_arm_m=g.humerus_m, robot=setup)
    kin = sg.RobotKinematics(setup)
    cfg = SimConfig()
    poses = bot_box_poses()
    reach = reachability(cfg.shoulder_rot, cfg.shoulder_pos, g.humerus_m, poses, tool=cfg.tool,
                         gravity_base=cfg.gravity_base)
    assert reach.reachable.sum() >= 44
    for pose in poses[reach.reachable]:
        pts = kin.points(kin.joints_for_pose(pose, geom.upper_arm_m))
        assert np.linalg.norm(pts[-1] - sg.arm_pose(pose, geom).elbow) < 1e-3, pose


@pytest.mark.parametrize("pose", [(0.5, 0.8, 0.1), (1.2, 1.0, -0.3), (0.2, 0.5, 0.4)])
def test_robot_brace_lands_on_the_drawn_elbow(pose):
    """The iiwa posed by IK for the flange pose of ``angles_to_flange`` (published D-H kinematics) puts
    its brace — the elbow centre — where the drawn arm has its elbow, and its base where the set-up says."""
    geom = sg.SceneGeometry(upper_arm_m=0.2817, robot=sg.RobotSetup())
    kin = sg.RobotKinematics(geom.robot)
    q = kin.joints_for_pose(pose, geom.upper_arm_m)
    pts = kin.points(q)
    arm = sg.arm_pose(pose, geom)
    assert np.linalg.norm(pts[-1] - arm.elbow) < 1e-3
    _, p_pb = kin.base_pose()
    assert pts[0] == pytest.approx(p_pb)
    r_bp = np.asarray(geom.robot.shoulder_rot)
    assert r_bp @ p_pb + np.asarray(geom.robot.shoulder_pos) == pytest.approx(np.zeros(3), abs=1e-12)
    # The D-H links: base → J2 is 0.34 m, J2 → J4 and J4 → J6 are 0.40 m, J6 → flange 0.126 m.
    for (a, b), length in zip(sg.ROBOT_LINKS[:4], (0.34, 0.40, 0.40, 0.126), strict=True):
        assert np.linalg.norm(pts[b] - pts[a]) == pytest.approx(length, abs=1e-9)


def test_left_arm_is_mirrored_in_the_sagittal_plane():
    right, left = sg.SceneGeometry(), sg.SceneGeometry(side="left")
    pose = (0.3, 1.0, 0.2)
    a, b = sg.arm_pose(pose, right), sg.arm_pose(pose, left)
    assert b.hand == pytest.approx(a.hand * [1, 1, -1])
    assert np.linalg.det(b.rotation) == pytest.approx(1.0)
    assert sg.thorax_box(right)[1][2] < 0 < sg.thorax_box(left)[1][2]  # thorax is medial


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 1e-3))
@example((0.0, 1e-5, -1.0))  # nearly −z: once mapped to an exact half turn, 1e-5 off
def test_quat_z_to_rotates_z_onto_the_direction(v):
    d = np.asarray(v) / np.linalg.norm(v)
    q = sg.quat_z_to(v)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    assert _rotate(q, np.array([0.0, 0.0, 1.0])) == pytest.approx(d, abs=1e-9)


def test_segment_centre_and_length():
    wxyz, centre, length = sg.segment([0, 0, 0], [0, 0, -2])
    assert length == 2.0 and centre == pytest.approx([0, 0, -1])
    assert _rotate(wxyz, np.array([0.0, 0.0, 1.0])) == pytest.approx([0, 0, -1])
    with pytest.raises(ValueError):
        sg.quat_z_to([0, 0, 0])


def test_grid_cell_under_the_pose_sits_on_the_elbow():
    geom = sg.SceneGeometry(upper_arm_m=0.3)
    board = demo_board(layer=2)
    row, col = 7, 11
    pose = (board["plane_elv_rad"][col], board["shoulder_elv_rad"][row], board["axial_rot_rad"][2])
    pts = sg.board_points(board, sg.layer_radius(2, 2, geom), geom)
    n_pe = len(board["plane_elv_rad"])
    assert pts[row * n_pe + col] == pytest.approx(sg.arm_pose(pose, geom).elbow, abs=1e-12)
    # Other layers sit on shells LAYER_STEP_M apart; the highlighted layer is in full colour.
    pts_all, cols = sg.grid_cloud({1: demo_board(layer=1), 2: board}, highlight=2, geom=geom)
    radii = np.linalg.norm(pts_all, axis=1)
    n = len(pts)
    assert radii[:n] == pytest.approx(0.3 - sg.LAYER_STEP_M) and radii[n:] == pytest.approx(0.3)
    assert cols[n:].tolist() == sg.cell_colours(board["allowed"], board["intensity"]).tolist()
    only, _ = sg.grid_cloud({1: demo_board(layer=1), 2: board}, highlight=2, geom=geom, show_all=False)
    assert len(only) == n


def test_cell_colours_separate_allowed_from_bad_and_follow_intensity():
    cols = sg.cell_colours([[1, 1, 0]], [[0.0, 1.0, 1.0]]).astype(int)
    assert cols[2].tolist() == sg.BAD.tolist()
    assert cols[0].tolist() == sg.ALLOWED_LOW.tolist() and cols[1].tolist() == sg.ALLOWED_HIGH.tolist()
    dimmed = sg.cell_colours([[1]], [[1.0]], dim=0.6).astype(int)
    assert np.abs(dimmed[0] - 150).max() < np.abs(cols[1] - 150).max()


def test_check_board_rejects_inconsistent_shapes():
    board = demo_board()
    sg.check_board(board)
    with pytest.raises(ValueError, match="board arrays"):
        sg.check_board({**board, "allowed": board["allowed"][:-1]})
    with pytest.raises(ValueError, match="lacks"):
        sg.check_board({"allowed": []})


def test_force_arrow_and_fatigue_colours():
    arrow = sg.force_arrow([0.0, -0.3, 0.0], [10.0, 0.0, 0.0], m_per_n=0.01)
    assert arrow.shape == (1, 2, 3) and arrow[0, 1] == pytest.approx([0.1, -0.3, 0.0])
    assert sg.force_arrow([0, 0, 0], None) is None and sg.force_arrow([0, 0, 0], [0.1, 0, 0]) is None
    assert sg.fatigue_colour(0.0, 0.2) == (40, 170, 80) and sg.fatigue_colour(0.3, 0.2) == (210, 40, 40)
    segs, cols = sg.muscle_segments({"a": [0, 2, 0], "b": [0, 0, 0]}, {"a": 0.2}, 0.2)
    assert segs.shape == (1, 2, 3) and segs[0, 1] == pytest.approx([0, sg.MUSCLE_LINE_M, 0])
    assert cols[0, 0].tolist() == [210, 40, 40]


def test_trail_keeps_the_newest_points_in_order():
    trail = sg.Trail(4)
    for i in range(6):
        trail.push([0.01 * i, 0, 0])
    assert trail.points()[:, 0] == pytest.approx([0.02, 0.03, 0.04, 0.05])
    assert trail.segments().shape == (3, 2, 3)
    assert not trail.push([0.0501, 0, 0])  # closer than min_step_m: not stored
    trail.clear()
    assert trail.segments().shape == (0, 2, 3)


def test_world_frame_is_z_up_and_right_handed():
    assert sg.to_world([0.0, 1.0, 0.0]) == pytest.approx([0, 0, 1])  # P's up → world z
    assert np.linalg.det(sg.R_WORLD_P) == pytest.approx(1.0)


def test_scene_geometry_from_stored_setup_and_patient():
    from cuffguard.session.device_setup import robot_setup, setup_json

    setup = setup_json(robot_setup({"shoulder_pos": [0.6, -0.5, 0.3]}, humerus_m=0.3))
    geom = scene_geometry_from({"patient": {"upper_arm_m": 0.31, "forearm_m": 0.26, "hand_m": 0.18, "side": "left"},
                                "robot": setup}, mode="robot")
    assert (geom.upper_arm_m, geom.forearm_m, geom.side) == (0.31, 0.26, "left")
    assert geom.robot is not None and geom.robot.shoulder_pos == (0.6, -0.5, 0.3)
    assert not geom.mirrored  # robot set-ups are drawn as placed
    assert scene_geometry_from({"robot": setup}).upper_arm_m == 0.3
    assert scene_geometry_from(None, mode="laptop").robot is None
    with pytest.raises(ValueError):
        sg.SceneGeometry(upper_arm_m=-1.0)


def test_review_source_seeks_in_stored_samples():
    cols = ["t_s", "pe_rad", "se_rad", "ar_rad", "fx_n", "fy_n", "fz_n", "layer", "fatigue_Infraspinatus_I"]
    rows = [[0.1 * i, 0.01 * i, 0.5, 0.0, 1.0, 2.0, None, 1, 0.001 * i] for i in range(100)]
    src = ReviewSource(cols, rows, mode="robot")
    assert src.latest_frame()["t_s"] == pytest.approx(9.9)
    assert src.seek(2.05) == 20
    frame = src.latest_frame()
    assert frame["pose_rad"] == pytest.approx([0.2, 0.5, 0.0]) and frame["layer"] == 1
    assert frame["force_n"] is None  # a missing component: no arrow rather than a wrong one
    assert frame["bundles"]["Infraspinatus_I"] == pytest.approx(0.02)
    assert len(src.path(1.0)) == 11
    assert src.seek(-1.0) == -1 and src.latest_frame() is None
    with pytest.raises(ValueError, match="lack columns"):
        ReviewSource(["t_s"], [[0.0]])


@settings(max_examples=40, deadline=None)
@given(poses, st.sampled_from(["right", "left"]))
def test_the_arm_frame_with_its_fixed_segments_reproduces_the_posed_arm(pose, side):
    """The scene draws the arm as segments fixed in a frame rotated by arm_pose().rotation at GH."""
    geom = sg.SceneGeometry(side=side)
    arm, local = sg.arm_pose(pose, geom), sg.arm_local_points(geom)
    for name in ("elbow", "wrist", "hand"):
        assert arm.rotation @ getattr(local, name) == pytest.approx(getattr(arm, name), abs=1e-12)


def test_protected_lines_of_action_come_from_the_muscle_table():
    from cuffguard.modeltools.table_io import load_table
    from cuffguard.muscles.geometry import MuscleGeometry
    from cuffguard.muscles.groups import PROTECTED_GROUPS

    table = load_table(None)
    lines = sg.ProtectedLines(table)
    q = np.array([0.4, 0.9, 0.1])
    dirs = lines(q)
    bundles = [b for members in PROTECTED_GROUPS.values() for b in members]
    assert sorted(dirs) == sorted(bundles)
    ref = MuscleGeometry(table).evaluate(q)
    for name, d in dirs.items():
        assert d == pytest.approx(ref.directions[table.names.index(name)])
        assert np.linalg.norm(d) == pytest.approx(1.0, abs=0.05)  # single-crossing muscles: unit pull
