"""Session runtime fixtures: a small stand-in force field (tests only, not a muscle model), a real sqlite file."""

from __future__ import annotations

import numpy as np
import pytest

from cuffguard.control.fatigue_grid import GridAxes, StaticForceGrid, build_static_grid
from cuffguard.fatigue.peternel import PeternelParams
from cuffguard.game.pipeline import MuscleSample, Pipeline, PipelineConfig
from cuffguard.game.rules import GameConfig
from cuffguard.store.db import Database

GROUPS = {"infraspinatus": ("Infraspinatus_I", "Infraspinatus_S"),
          "supraspinatus": ("Supraspinatus_P", "Supraspinatus_A")}
NAMES = ("Infraspinatus_I", "Infraspinatus_S", "Supraspinatus_P", "Supraspinatus_A")


def field_forces(poses: np.ndarray) -> np.ndarray:
    """(N, 3) poses [rad] → (N, 4) forces [N]: rest with the arm down, infraspinatus with external
    rotation, supraspinatus toward the scapular plane (a smooth made-up field)."""
    pe, se, ar = poses[:, 0], poses[:, 1], poses[:, 2]
    lift = np.sin(np.clip(se, 0.0, np.pi / 2)) ** 1.5
    ext = 0.5 + 0.5 * np.tanh(1.5 * ar)
    scap = 0.5 + 0.5 * np.cos(pe - 0.4)
    return np.stack([1000.0 * (0.03 + 0.3 * lift * (0.25 + 0.75 * ext)),
                     1000.0 * (0.03 + 0.25 * lift * (0.35 + 0.65 * ext)),
                     550.0 * (0.03 + 0.3 * lift * scap * (0.9 - 0.5 * ext)),
                     550.0 * (0.03 + 0.34 * lift * (0.4 + 0.6 * scap) * (1.0 - 0.6 * ext))], axis=1)


class FieldMuscles:
    """The field as a muscle model; ``fail_every`` > 0 makes every n-th frame fail (a solver failure)."""

    def __init__(self, fail_every: int = 0) -> None:
        self.fail_every, self.calls = fail_every, 0

    def __call__(self, q, qd, wrench, dt_s) -> MuscleSample:
        self.calls += 1
        if self.fail_every and self.calls % self.fail_every == 0:
            return MuscleSample(np.full(4, np.nan), None, False)
        f = field_forces(np.asarray(q, dtype=float)[None])[0]
        return MuscleSample(f, f / np.array([1000.0, 1000.0, 550.0, 550.0]), True)


@pytest.fixture(scope="session")
def grid() -> StaticForceGrid:
    return build_static_grid(GridAxes.thesis(np.deg2rad(15.0)), field_forces, NAMES, GROUPS)


@pytest.fixture(scope="session")
def params() -> PeternelParams:
    return PeternelParams.from_max_force([1000.0, 1000.0, 550.0, 550.0])


def make_pipeline(grid, params, targets=0.03, *, version="controller", fail_every=0, max_duration_s=120.0,
                  seed=1) -> Pipeline:
    cfg = PipelineConfig(game=GameConfig(version=version, max_duration_s=max_duration_s))
    return Pipeline(grid, params, {"infraspinatus": targets, "supraspinatus": targets}, FieldMuscles(fail_every),
                    cfg, np.random.default_rng(seed))


@pytest.fixture
def db(tmp_path) -> Database:
    d = Database(tmp_path / "sessions.db")
    with d.transaction() as conn:
        conn.execute("INSERT INTO users (email, role, password_hash, created_at) "
                     "VALUES ('c@x.test', 'clinician', 'x', 0)")
        conn.execute("INSERT INTO patients (code, side, sex, mass_kg, upper_arm_m, forearm_m, hand_m, created_at) "
                     "VALUES ('P1', 'right', 'male', 75, 0.28, 0.26, 0.19, 0)")
    yield d
    d.close()
