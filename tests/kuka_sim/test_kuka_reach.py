"""Reachability of thesis range-of-motion poses for a patient placement (robotsim/reach.py)."""

from __future__ import annotations

import numpy as np

from cuffguard.biomech import robot_angles as ra
from cuffguard.robotsim.config import SimConfig
from cuffguard.robotsim.reach import reachability, thesis_test_poses


def test_thesis_test_poses_span_table_ii() -> None:
    p = np.degrees(thesis_test_poses())
    assert p.shape == (125, 3)
    np.testing.assert_allclose(p.min(axis=0), [-80, 0, -80])
    np.testing.assert_allclose(p.max(axis=0), [80, 144, 90])


def test_reach_of_the_default_set_up() -> None:
    cfg = SimConfig()
    start_model_q = ra.thorax_angles_to_model_q(cfg.start_angles)  # the simulator starts there: reachable
    far = np.asarray(cfg.shoulder_pos) + np.array([3.0, 0.0, 0.0])
    poses = np.stack([start_model_q, np.radians([20.0, 60.0, 0.0])])
    near = reachability(cfg.shoulder_rot, cfg.shoulder_pos, cfg.geometry.humerus_m, poses, tool=cfg.tool)
    assert near.reachable[0] and near.reason[0] == ""
    away = reachability(cfg.shoulder_rot, far, cfg.geometry.humerus_m, poses, tool=cfg.tool)
    assert not away.reachable.any() and set(away.reason) == {"ik"} and away.fraction == 0.0
