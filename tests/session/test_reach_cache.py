"""A robot set-up's reach map: cache keys, the on-disk round trip, the model store's one job per set-up,
and the restricted grid a robot session plays on."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from cuffguard.biomech.robot_angles import BraceGeometry
from cuffguard.control.fatigue_grid import GridAxes, build_static_grid
from cuffguard.robotsim.config import SimConfig
from cuffguard.robotsim.reach_grid import ReachGrid
from cuffguard.session import models, reach_cache
from cuffguard.session.models import ModelStore
from tests.session.conftest import GROUPS, NAMES, field_forces

AXES = GridAxes.thesis(np.deg2rad(30.0))


def test_the_key_changes_with_every_field_the_reach_depends_on() -> None:
    geom = SimConfig().geometry
    base = reach_cache.reach_key(geom, AXES)
    assert base == reach_cache.reach_key(dataclasses.replace(geom), AXES)
    moved = dataclasses.replace(geom, shoulder_pos=tuple(np.add(geom.shoulder_pos, [0.0, 0.0, 0.01])))
    for other in (moved, dataclasses.replace(geom, humerus_m=geom.humerus_m + 0.01),
                  dataclasses.replace(geom, brace_mass_kg=1.0)):
        assert reach_cache.reach_key(other, AXES) != base
    assert reach_cache.reach_key(geom, GridAxes.thesis(np.deg2rad(20.0))) != base
    assert reach_cache.reach_key(geom, AXES, stride=2) != base


def test_a_map_is_computed_once_then_read_back(tmp_path, monkeypatch) -> None:
    geom = SimConfig().geometry
    first, key = reach_cache.load_or_build_reach(geom, AXES, directory=tmp_path)
    assert first.reachable.shape == AXES.shape and 0.0 < first.fraction < 1.0
    assert len(list(tmp_path.glob("robot-reach-*.npz"))) == 1

    def no_compute(*_a, **_k):
        raise AssertionError("computed again")

    monkeypatch.setattr(reach_cache, "reach_grid", no_compute)
    again, key2 = reach_cache.load_or_build_reach(geom, AXES, directory=tmp_path)
    assert key2 == key and again.evaluated == first.evaluated
    np.testing.assert_array_equal(again.reachable, first.reachable)


def test_a_damaged_cache_file_is_computed_again(tmp_path) -> None:
    geom = SimConfig().geometry
    good, key = reach_cache.load_or_build_reach(geom, AXES, directory=tmp_path)
    path = next(tmp_path.glob("robot-reach-*.npz"))
    path.write_bytes(b"not an npz")
    back, _ = reach_cache.load_or_build_reach(geom, AXES, directory=tmp_path)
    np.testing.assert_array_equal(back.reachable, good.reachable)
    assert reach_cache._load(path, key, AXES.shape) is not None  # stored whole again


class _Store(ModelStore):
    """A model store whose grid is ready at once (only its axes matter here)."""

    def __init__(self, grid) -> None:
        super().__init__()
        self.grid = grid
        self._ready.set()


def test_the_store_computes_each_set_up_once_in_the_background(grid, monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("CUFFGUARD_CACHE_DIR", str(tmp_path))
    release, calls = threading.Event(), []

    def slow(geometry, axes, directory=None, stride=4):
        calls.append(geometry)
        release.wait(10)
        return ReachGrid(np.ones(axes.shape, dtype=bool), 7), "k"

    # the job would compute in a child process, where this test's stand-in does not exist: run it here
    monkeypatch.setattr(models, "run_in_process", lambda fn, *a, **k: slow(*a, **k))
    store = _Store(grid)
    geom = SimConfig().geometry
    job = store.reach_job(geom)
    assert not job.done.wait(0.05)  # computing in its own thread: the caller goes on
    assert store.reach_job(dataclasses.replace(geom)) is job  # the same set-up shares the job
    release.set()
    assert job.done.wait(10) and job.key == "k" and job.result is not None and job.result.evaluated == 7
    assert len(calls) == 1


def test_a_map_not_yet_stored_is_computed_in_a_child_process_and_stored(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("CUFFGUARD_CACHE_DIR", str(tmp_path))

    def not_here(*_a, **_k):
        raise AssertionError("computed in the server's own process")

    monkeypatch.setattr(reach_cache, "reach_grid", not_here)  # patched here only, not in a child
    geom = SimConfig().geometry
    job = _Store(build_static_grid(AXES, field_forces, NAMES, GROUPS)).reach_job(geom)
    assert job.done.wait(120) and job.error is None and job.result is not None
    assert job.result.reachable.shape == AXES.shape and 0.0 < job.result.fraction < 1.0
    stored, key = reach_cache.cached_reach(geom, AXES)
    assert key == job.key and stored is not None
    np.testing.assert_array_equal(stored.reachable, job.result.reachable)
    # stored now: the next store reads it in its own thread, without a child process
    monkeypatch.setattr(models, "run_in_process", not_here)
    again = _Store(build_static_grid(AXES, field_forces, NAMES, GROUPS)).reach_job(geom)
    assert again.done.wait(10) and again.error is None and again.result is not None
    np.testing.assert_array_equal(again.result.reachable, job.result.reachable)


def test_a_set_up_the_robot_model_cannot_describe_ends_its_job_with_the_reason(grid, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("CUFFGUARD_CACHE_DIR", str(tmp_path))
    job = _Store(grid).reach_job(BraceGeometry(brace_in_flange_pos=(0.0, 0.0, 0.01)))
    assert job.done.wait(10) and job.result is None
    assert job.error is not None and "no iiwa tool" in job.error


def test_a_restricted_grid_marks_the_unreachable_poses_invalid_and_keeps_the_rest(grid) -> None:
    allowed = np.zeros(grid.axes.shape, dtype=bool)
    allowed[:, :4, :] = True
    r = grid.restricted(allowed)
    np.testing.assert_array_equal(r.valid, grid.valid & allowed)
    np.testing.assert_array_equal(r.forces_n[r.valid], grid.forces_n[r.valid])
    assert r.names == grid.names and r.groups == grid.groups and r.axes is grid.axes
    with pytest.raises(ValueError, match="boolean array of shape"):
        grid.restricted(allowed[:, :, :3])
    with pytest.raises(ValueError, match="boolean array of shape"):
        grid.restricted(allowed.astype(float))


def test_a_restricted_grid_keeps_the_forces_of_the_poses_it_takes_away(grid) -> None:
    # A trip priced across a pose the robot cannot hold still costs what that pose costs.
    allowed = np.zeros(grid.axes.shape, dtype=bool)
    r = grid.restricted(allowed)
    assert not r.valid.any()
    np.testing.assert_array_equal(r.forces_n, grid.forces_n)
    twice = r.restricted(np.ones(grid.axes.shape, dtype=bool))
    assert not twice.valid.any()  # restrictions add up
    np.testing.assert_array_equal(twice.forces_n, grid.forces_n)  # and still keep the forces


def test_a_session_starts_on_the_whole_grid_and_is_limited_when_the_map_arrives(grid, params) -> None:
    from cuffguard.session.models import ReachJob
    from cuffguard.session.robot_reach import PendingReach
    from tests.session.conftest import make_pipeline

    pipe = make_pipeline(grid, params)
    pipe.balance(pipe.q, 0.0, force=True)
    assert pipe.out.allowed.any()
    job = ReachJob.__new__(ReachJob)  # a job whose thread has not finished yet
    job.done, job.result, job.key, job.error = threading.Event(), None, None, None
    pending = PendingReach(job, 1)
    assert pending.poll(pipe) is None and pipe.grid.valid.any()
    allowed = np.zeros(grid.axes.shape, dtype=bool)
    allowed[:, :, : grid.axes.shape[2] // 2] = True  # the robot reaches half the planes of elevation
    job.result, job.key = ReachGrid(allowed, 5), "k"
    job.done.set()
    detail = pending.poll(pipe)
    assert detail == {"reachable_fraction": round(float(allowed.mean()), 4), "evaluated_poses": 5, "map": "k"}
    assert pending.poll(pipe) is None  # once
    # The next balance updates the board at once, whatever its period, and offers only reachable poses.
    assert pipe.balance(pipe.q, 0.01)
    assert pipe.out.allowed.any() and not np.any(pipe.out.allowed & ~allowed)


def test_a_map_that_failed_keeps_the_whole_grid_and_says_why(grid, params) -> None:
    from cuffguard.session.models import ReachJob
    from cuffguard.session.robot_reach import PendingReach
    from tests.session.conftest import make_pipeline

    pipe = make_pipeline(grid, params)
    job = ReachJob.__new__(ReachJob)
    job.done, job.result, job.key, job.error = threading.Event(), None, None, "no iiwa tool has that"
    job.done.set()
    before = pipe.grid.valid.copy()
    assert PendingReach(job, 1).poll(pipe) == {"reachable_fraction": None, "error": "no iiwa tool has that"}
    np.testing.assert_array_equal(pipe.grid.valid, before)


def test_a_force_grid_not_yet_stored_is_built_in_a_child_process(tmp_path, monkeypatch) -> None:
    from cuffguard.session import grid_cache

    monkeypatch.setenv("CUFFGUARD_CACHE_DIR", str(tmp_path))

    def not_here(*_a, **_k):
        raise AssertionError("built in the server's own process")

    monkeypatch.setattr(grid_cache, "build_static_grid", not_here)  # patched here only, not in a child
    store = ModelStore(resolution_deg=30.0)
    assert store.wait(300)
    assert store.grid is not None and store.grid.axes.shape == GridAxes.thesis(np.deg2rad(30.0)).shape
    assert len(list(tmp_path.glob("force-grid-*.npz"))) == 1  # stored for the next server
    again = ModelStore(resolution_deg=30.0)
    monkeypatch.setattr(models, "run_in_process", not_here)  # stored now: read without a child process
    assert again.wait(60) and again.grid is not None
    np.testing.assert_array_equal(again.grid.forces_n, store.grid.forces_n)
