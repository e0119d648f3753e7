"""One client's scene: viser handles (client-scoped, so every viewer has its own scene and GUI) and
the diff logic that sends only what changed. :meth:`ClientScene.tick` runs on the viz update thread;
GUI callbacks (viser's thread pool) only set flags that the next tick applies.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from cuffguard.viz import scene_geometry as sg
from cuffguard.viz.source import FrameSource, ReviewSource, scene_geometry_from

#: Camera presets (world frame, z up): position, look-at point [m]. Front looks from in front and a little
#: to the right (so a robot in front does not hide the arm), side from the lateral (right) side, top
#: from above (slightly anterior, so "up" stays defined).
_LOOK_AT = (0.1, -0.1, -0.15)
PRESETS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "front": ((1.7, -0.9, 0.45), _LOOK_AT),
    "side": ((0.1, -2.1, 0.1), _LOOK_AT),
    "top": ((0.35, -0.1, 2.2), _LOOK_AT),
}
_BONE, _ROBOT, _BRACE, _FORCE = (225, 205, 175), (235, 120, 30), (70, 110, 200), (230, 40, 200)
_TRAIL = (30, 160, 200)
TRAIL_SECONDS = 10.0
#: The trail and the muscle lines are refreshed every SLOW_EVERY frames (10 Hz at 30 Hz).
SLOW_EVERY = 3
_EMPTY_SEGMENT = np.zeros((1, 2, 3))
#: Hand mesh axes in H: width along H's y, thickness along z, length along x (the forearm direction).
_HAND_AXES = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


class ClientScene:
    """The scene and GUI of one viewer of one session (live or review)."""

    def __init__(self, client: viser.ClientHandle, source: FrameSource, session_id: int,
                 muscle_directions: Callable[[np.ndarray], Mapping[str, np.ndarray]] | None = None) -> None:
        self.client, self.source, self.session_id = client, source, session_id
        self.review = source if isinstance(source, ReviewSource) else None
        self._muscle_directions = muscle_directions
        self._lock = threading.Lock()
        self._dirty_grid = True
        self._dirty_pose = True
        self._frame_seq: Any = object()
        self._board_key: Any = None
        self._boards: dict[int, Mapping[str, Any]] = {}
        self._n_layers = 1
        self._session_layer = 0
        self._trail = sg.Trail(int(TRAIL_SECONDS * 30 / SLOW_EVERY))
        self._frames = -1
        self.frames_applied = 0
        first = source.latest_frame() or {}
        self.geom = scene_geometry_from(source.geometry(), first.get("mode"))
        self._robot = sg.RobotKinematics(self.geom.robot) if self.geom.robot is not None else None
        self._last_joints: np.ndarray | None = None
        self._status_t = 0.0
        self._last_pose: np.ndarray | None = None
        with client.atomic():
            self._build_scene()
            self._build_gui()
            self.set_camera("front")

    # ---- construction -------------------------------------------------------------------------------
    def _build_scene(self) -> None:
        sc, g = self.client.scene, self.geom
        sc.set_up_direction("+z")
        # No shadow pass: it doubles the rendering of every frame, and clinics without a GPU (and the
        # headless browsers of the tests) render WebGL in software, at ~2 frames/s with it on a busy CPU.
        sc.configure_default_lights(enabled=True, cast_shadow=False)
        sc.add_light_hemisphere("/light", intensity=0.9)
        self.root = sc.add_frame("/cg", show_axes=False, wxyz=_quat(sg.R_WORLD_P))
        dims, centre = sg.thorax_box(g)
        sc.add_box("/cg/thorax", color=(160, 170, 185), dimensions=tuple(dims), position=tuple(centre), opacity=0.85)
        r = 0.045 * g.upper_arm_m / 0.28
        sc.add_icosphere("/cg/gh", radius=1.1 * r, color=_BONE)
        # The arm is a frame at GH rotated by R_PH with the segments fixed in it: one message per frame.
        self.humerus_frame = sc.add_frame("/cg/h", show_axes=False)
        local = sg.arm_local_points(g)
        for name, (a, b), radius in (("humerus", (local.shoulder, local.elbow), r),
                                     ("forearm", (local.elbow, local.wrist), 0.8 * r)):
            wxyz, centre, length = sg.segment(a, b)
            sc.add_cylinder(f"/cg/h/{name}", radius=radius, height=length, color=_BONE, wxyz=wxyz, position=centre)
        sc.add_icosphere("/cg/h/elbow", radius=r, color=_BONE, position=tuple(local.elbow))
        sc.add_cylinder("/cg/h/hand", radius=1.0, height=g.hand_m, scale=(0.11 * g.hand_m, 0.045 * g.hand_m, 1.0),
                        color=(235, 190, 160), wxyz=_quat(_HAND_AXES), position=tuple(0.5 * (local.wrist + local.hand)))
        verts, faces = sg.unit_cylinder()
        self.grid = sc.add_point_cloud("/cg/grid", points=np.zeros((1, 3)), colors=(0, 0, 0), point_size=0.012,
                                       point_shape="circle", visible=False)
        segs = self._trail.padded_segments()
        self.trail = sc.add_line_segments("/cg/trail", points=segs.astype(np.float32),
                                          colors=np.broadcast_to(np.array(_TRAIL, np.uint8), segs.shape).copy(),
                                          thickness=3.0, thickness_units="screen", visible=False)
        self.force = sc.add_arrows("/cg/force", points=np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1e-3]]]),
                                   colors=_FORCE, shaft_radius=0.008, head_radius=0.02, head_length=0.04,
                                   visible=False)
        self.muscles = sc.add_line_segments("/cg/muscles", points=_EMPTY_SEGMENT, colors=(0, 0, 0), thickness=4.0,
                                            thickness_units="screen",
                                            visible=False)
        self.robot = None
        if self._robot is not None:
            r_pb, p_pb = self._robot.base_pose()
            sc.add_cylinder("/cg/robot_base", radius=0.1, height=0.04, color=(90, 90, 95),
                            wxyz=sg.quat_z_to(r_pb[:, 2]), position=tuple(p_pb - 0.02 * r_pb[:, 2]))
            pts0 = self._robot.points(np.zeros(7))
            lengths = [float(np.linalg.norm(pts0[b] - pts0[a])) for a, b in sg.ROBOT_LINKS]
            radii = (0.065, 0.06, 0.055, 0.045, 0.03)
            scales = np.array([[rad, rad, ln] for rad, ln in zip(radii, lengths, strict=True)])
            colours = np.array([_ROBOT] * 4 + [(120, 120, 120)], dtype=np.uint8)
            n = len(scales)
            self.robot = sc.add_batched_meshes_simple(
                "/cg/robot", verts, faces, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
                batched_positions=np.zeros((n, 3)), batched_scales=scales, batched_colors=colours, lod="off")
            # The brace: a cuff on the humerus just above the elbow (moves with the arm frame).
            wxyz, centre, length = sg.segment(local.elbow, local.elbow + np.array([0.0, 0.12, 0.0]))
            self.cuff = sc.add_cylinder("/cg/h/cuff", radius=1.3 * r, height=length, color=_BRACE, wxyz=wxyz,
                                        position=centre)
        self._visible: dict[int, bool] = {}

    def _build_gui(self) -> None:
        gui = self.client.gui
        gui.configure_theme(dark_mode=False, show_logo=False)
        self.status = gui.add_markdown(f"**Session {self.session_id}**")
        self.layer_slider = gui.add_slider("Grid layer", min=0, max=1, step=1, initial_value=0, disabled=True)
        self.follow = gui.add_checkbox("Follow session layer", initial_value=True)
        self.show_grid = gui.add_checkbox("Grid", initial_value=True)
        self.show_all_layers = gui.add_checkbox("All known layers", initial_value=False)
        self.show_robot = gui.add_checkbox("Robot", initial_value=True, visible=self._robot is not None)
        self.show_trail = gui.add_checkbox("Trail", initial_value=True)
        self.show_muscles = gui.add_checkbox("Muscle lines", initial_value=self._muscle_directions is not None,
                                             visible=self._muscle_directions is not None)
        for handle in (self.layer_slider, self.follow, self.show_grid, self.show_all_layers):
            handle.on_update(lambda _e: self._mark(grid=True))
        for handle in (self.show_robot, self.show_trail, self.show_muscles):
            handle.on_update(lambda _e: self._mark(pose=True))
        with gui.add_folder("Camera"):
            for name in PRESETS:

                def on_preset(_e: object, n: str = name) -> None:
                    self.set_camera(n)

                gui.add_button(name.capitalize()).on_click(on_preset)
        if self.review is not None:
            self.time_slider = gui.add_slider("Time [s]", min=0.0, max=max(self.review.duration_s, 0.1), step=0.1,
                                              initial_value=self.review.duration_s)
            self.time_slider.on_update(lambda _e: self._seek(float(self.time_slider.value)))

    # ---- GUI callbacks (viser's threads) --------------------------------------------------------------
    def _mark(self, grid: bool = False, pose: bool = False) -> None:
        with self._lock:
            self._dirty_grid |= grid
            self._dirty_pose |= pose

    def _seek(self, t_s: float) -> None:
        assert self.review is not None
        self.review.seek(t_s)
        with self._lock:
            self._trail.clear()
            self._dirty_pose = True

    def set_camera(self, name: str) -> None:
        position, look_at = PRESETS[name]
        cam = self.client.camera
        with self.client.atomic():  # position first: setting it moves look_at along (viser)
            cam.up_direction = (0.0, 0.0, 1.0)
            cam.position = position
            cam.look_at = look_at

    # ---- updates (viz thread) -------------------------------------------------------------------------
    def tick(self, cache: dict | None = None) -> bool:
        """Apply the source's newest state if it changed (or a GUI flag asks); True if anything was sent.

        ``cache`` (one dict per update pass) shares the posed geometry between viewers of one frame."""
        frame = self.source.latest_frame()
        with self._lock:
            dirty_pose, dirty_grid = self._dirty_pose, self._dirty_grid
            self._dirty_pose = self._dirty_grid = False
        new_frame = frame is not None and frame.get("seq") != self._frame_seq
        key = None if frame is None else (frame.get("board_seq"), frame.get("layer"))
        board = self.source.board() if frame is not None and key != self._board_key else None
        if not (new_frame or dirty_pose or dirty_grid or board is not None):
            return False
        with self.client.atomic():
            if board is not None and frame is not None:  # a board is only fetched with a frame
                self._take_board(board, frame)
                dirty_grid = True
            if frame is not None and (new_frame or dirty_pose):
                self._frame_seq = frame.get("seq")
                self._apply_pose(frame, cache, force=dirty_pose)
                self._update_layer(frame)
            if dirty_grid or (frame is not None and self._layer_changed(frame)):
                self._apply_grid()
        self.frames_applied += 1
        return True

    def _take_board(self, board: Mapping[str, Any], frame: Mapping[str, Any]) -> None:
        self._board_key = (frame.get("board_seq"), frame.get("layer"))
        try:
            sg.check_board(board)
        except ValueError:
            return
        self._n_layers = max(1, int(board.get("n_layers") or len(board.get("axial_rot_rad") or [0])))
        self._boards[int(board.get("layer") or 0)] = board

    def _layer_changed(self, frame: Mapping[str, Any]) -> bool:
        return self.follow.value and frame.get("layer") is not None and int(frame["layer"]) != self.layer_slider.value

    def _update_layer(self, frame: Mapping[str, Any]) -> None:
        if frame.get("layer") is not None:
            self._session_layer = int(frame["layer"])
        n = max(self._n_layers, int(frame.get("n_layers") or 1))
        if self.layer_slider.max != max(n - 1, 1):
            self.layer_slider.max = max(n - 1, 1)
        if self.layer_slider.disabled != bool(self.follow.value):
            self.layer_slider.disabled = bool(self.follow.value)

    def _apply_grid(self) -> None:
        highlight = self._session_layer if self.follow.value else int(self.layer_slider.value)
        if self.follow.value and self.layer_slider.value != highlight:
            self.layer_slider.value = highlight  # type: ignore[misc]  # viser: mypy misses _GuiInputHandle.value's setter
        pts, cols = sg.grid_cloud(self._boards, highlight, self.geom, bool(self.show_all_layers.value))
        show = bool(len(pts)) and bool(self.show_grid.value)
        if show:
            self.grid.points = pts.astype(np.float32)
            self.grid.colors = cols
        self._show(self.grid, show)

    def _posed(self, frame: Mapping[str, Any], pose: np.ndarray, cache: dict | None) -> _Posed:
        key = (id(self.source), frame.get("seq"), self.geom, frame.get("joints_rad") is None)
        if cache is not None and key in cache:
            return cache[key]
        arm = sg.arm_pose(pose, self.geom)
        posed = _Posed(arm, np.asarray(_quat(arm.rotation)), sg.force_arrow(arm.elbow, frame.get("force_n")))
        if self._robot is not None:
            joints = frame.get("joints_rad")
            if joints is None:  # stored samples carry no joint states: pose the robot by IK
                joints = self._robot.joints_for_pose(pose, self.geom.upper_arm_m, self._last_joints)
            self._last_joints = np.asarray(joints, dtype=float)
            pts = self._robot.points(self._last_joints)
            posed.robot_wxyz, posed.robot_centres = sg.place_segments([(pts[a], pts[b]) for a, b in sg.ROBOT_LINKS])
        if cache is not None:
            cache[key] = posed
        return posed

    def _apply_pose(self, frame: Mapping[str, Any], cache: dict | None = None, force: bool = False) -> None:
        pose = np.asarray(frame.get("pose_rad") or (0.0, 0.0, 0.0), dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            return
        posed = self._posed(frame, pose, cache)
        moved = self._last_pose is None or not np.allclose(pose, self._last_pose, atol=1e-5)
        self._last_pose = pose
        if moved:
            self.humerus_frame.wxyz = posed.arm_wxyz
        self._frames += 1
        slow = force or self._frames % SLOW_EVERY == 0 or self.review is not None  # trail, muscles: 10 Hz
        if slow:
            self._apply_trail(posed.arm)
        if posed.arrow is not None:
            self.force.points = posed.arrow.astype(np.float32)
        self._show(self.force, posed.arrow is not None)
        if self.robot is not None:
            show = bool(self.show_robot.value)
            self._show(self.robot, show)
            self._show(self.cuff, show)
            if show and posed.robot_wxyz is not None and posed.robot_centres is not None \
                    and (moved or frame.get("joints_rad") is not None):  # both set whenever there is a robot
                self.robot.batched_wxyzs = posed.robot_wxyz
                self.robot.batched_positions = posed.robot_centres
        if slow:
            self._apply_muscles(frame, pose)
        now = time.monotonic()
        if now - self._status_t >= 0.5:  # text at 2 Hz is plenty
            self._status_t = now
            t, state = frame.get("t_s"), frame.get("state", "")
            when = f" · t = {t:.1f} s" if isinstance(t, int | float) else ""
            self.status.content = f"**Session {self.session_id}** · {state}{when}"

    def _show(self, handle: Any, visible: bool) -> None:
        """Set visibility only when it changes (every property set is a message)."""
        if self._visible.get(id(handle)) != visible:
            handle.visible = visible
            self._visible[id(handle)] = visible

    def _apply_trail(self, arm: sg.ArmPose) -> None:
        if self.review is not None and not len(self._trail.points()):
            self._trail.extend([sg.arm_pose(p, self.geom).elbow for p in self.review.path(TRAIL_SECONDS)])
            moved = True
        else:
            moved = self._trail.push(arm.elbow)
        show = bool(self.show_trail.value) and len(self._trail.points()) > 1
        if show and moved:
            self.trail.points = self._trail.padded_segments().astype(np.float32)
        self._show(self.trail, show)

    def _apply_muscles(self, frame: Mapping[str, Any], pose: np.ndarray) -> None:
        show = self._muscle_directions is not None and bool(self.show_muscles.value)
        if show and self._muscle_directions is not None:
            fatigue = frame.get("bundles") or {}
            targets = frame.get("targets") or {}
            segs, cols = sg.muscle_segments(self._muscle_directions(pose), fatigue,
                                            min(targets.values()) if targets else None)
            if self.geom.mirrored:
                segs = segs @ np.diag([1.0, 1.0, -1.0])
            show = bool(len(segs))
            if show:
                self.muscles.points = segs.astype(np.float32)
                self.muscles.colors = cols
        self._show(self.muscles, show)


@dataclass
class _Posed:
    """The posed geometry of one frame (shared by every viewer of that frame)."""

    arm: sg.ArmPose
    arm_wxyz: np.ndarray
    arrow: np.ndarray | None
    robot_wxyz: np.ndarray | None = None
    robot_centres: np.ndarray | None = None


def _quat(rot: np.ndarray) -> tuple[float, float, float, float]:
    from cuffguard.biomech.robot_angles import quaternion_wxyz

    return tuple(float(x) for x in quaternion_wxyz(rot))  # type: ignore[return-value]
