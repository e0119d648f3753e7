"""A scripted FrameSource for tests, benchmarks and demos (like ``adapters/fake.py``).

``FakeSource.set_pose`` publishes a new frame (seq + 1); ``set_board`` a new board (board_seq + 1).
Frames have the fields of the ``session_frame`` message that the view reads.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from cuffguard.viz.scene_geometry import RobotKinematics, RobotSetup, SceneGeometry


def demo_board(layer: int = 0, n_layers: int = 5, seed: int = 0, n_pe: int = 33, n_se: int = 25) -> dict[str, Any]:
    """A board message with a smooth allowed region per layer (deterministic for a seed)."""
    pe = np.linspace(math.radians(-20), math.radians(130), n_pe)
    se = np.linspace(math.radians(10), math.radians(130), n_se)
    pe_g, se_g = np.meshgrid(pe, se, indexing="xy")

    def intensity_of(k: int) -> np.ndarray:
        c = np.random.default_rng(seed + k).uniform(0.3, 1.2, 2)
        return np.clip(1.0 - np.hypot(pe_g - c[0], se_g - c[1]) / 1.2, 0.0, 1.0)

    intensity = intensity_of(layer)
    return {"type": "board", "board_seq": 0, "layer": layer, "n_layers": n_layers,
            "plane_elv_rad": pe.tolist(), "shoulder_elv_rad": se.tolist(),
            "axial_rot_rad": np.linspace(-0.6, 0.6, n_layers).tolist(),
            "allowed": (intensity > 0.35).astype(int).tolist(), "intensity": intensity.round(3).tolist(),
            "layer_cells": [int((intensity_of(k) > 0.35).sum()) for k in range(n_layers)]}


class FakeSource:
    """Thread-safe scripted session: ``mode`` robot (with joint states from IK) or laptop."""

    def __init__(self, geometry: SceneGeometry | None = None, mode: str = "robot", session_id: int = 1) -> None:
        self._geom = geometry or SceneGeometry(robot=RobotSetup() if mode == "robot" else None)
        self.mode, self.session_id = mode, session_id
        self._lock = threading.Lock()
        self._robot = RobotKinematics(self._geom.robot) if self._geom.robot is not None else None
        self._joints: np.ndarray | None = None
        self._frame: dict[str, Any] | None = None
        self._board: dict[str, Any] | None = None
        self.seq = self.board_seq = 0
        self.t_s = 0.0

    def set_pose(self, pose_rad: Any, force_n: Any = (0.0, -8.0, 3.0), layer: int = 0,
                 bundles: dict[str, float] | None = None, t_s: float | None = None) -> dict[str, Any]:
        pose = np.asarray(pose_rad, dtype=float)
        joints = None
        if self._robot is not None:
            self._joints = self._robot.joints_for_pose(pose, self._geom.upper_arm_m, self._joints)
            joints = self._joints.tolist()
        with self._lock:
            self.seq += 1
            self.t_s = self.t_s + 1 / 30 if t_s is None else t_s
            self._frame = {
                "type": "session_frame", "session_id": self.session_id, "seq": self.seq, "state": "running",
                "t_s": self.t_s, "mode": self.mode, "pose_rad": pose.tolist(), "joints_rad": joints,
                "force_n": None if force_n is None else list(force_n), "layer": layer,
                "n_layers": (self._board or {}).get("n_layers", 5), "board_seq": self.board_seq,
                "bundles": bundles or {"Infraspinatus_I": 0.05, "Infraspinatus_S": 0.1,
                                       "Supraspinatus_P": 0.15, "Supraspinatus_A": 0.2},
                "targets": {"infraspinatus": 0.2, "supraspinatus": 0.2},
            }
            return dict(self._frame)

    def set_board(self, board: dict[str, Any]) -> None:
        with self._lock:
            self.board_seq += 1
            self._board = {**board, "board_seq": self.board_seq}
            if self._frame is not None:
                self._frame = {**self._frame, "board_seq": self.board_seq, "seq": self.seq + 1}
                self.seq += 1

    def latest_frame(self) -> dict[str, Any] | None:
        with self._lock:
            return self._frame

    def board(self) -> dict[str, Any] | None:
        with self._lock:
            return self._board

    def geometry(self) -> SceneGeometry:
        return self._geom

