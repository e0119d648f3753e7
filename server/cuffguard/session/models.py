"""The models every session shares (static force grid, Peternel parameters, muscle table) and the
per-session muscle model (a fresh RMR solver: it keeps warm-start and activation state).

The grid is loaded from the cache, in a background thread started with the server, so the first session
does not wait on the HTTP request (a grid not yet stored is built in a child process,
:mod:`cuffguard.session.worker`); :meth:`ModelStore.wait` blocks until it is ready.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import numpy as np

from cuffguard.control.fatigue_grid import GridAxes, StaticForceGrid
from cuffguard.fatigue.muscle_groups import thesis_params
from cuffguard.fatigue.peternel import PeternelParams
from cuffguard.game.pipeline import MuscleSample
from cuffguard.session.worker import run_in_process

if TYPE_CHECKING:
    from cuffguard.biomech.robot_angles import BraceGeometry
    from cuffguard.muscles.table import GeometryTable
    from cuffguard.robotsim.reach_grid import ReachGrid

log = logging.getLogger(__name__)


class SolverMuscles:
    """The RMR solver as a pipeline :data:`~cuffguard.game.pipeline.MuscleModel` (grid bundle order).

    The fatigue model gets each bundle's active fibre force: passive tension of a stretched muscle
    recruits no motor units (at high elevation it would otherwise "fatigue" an inactive infraspinatus
    at ~0.01/s). The equilibrium and the joint reaction inside the solver still count it.
    """

    def __init__(self, solver, bundle_names: tuple[str, ...]) -> None:
        self.solver = solver
        self.cols = [solver.names.index(b) for b in bundle_names]
        self._solved = False

    def __call__(self, q, qd, wrench, dt_s: float) -> MuscleSample:
        # Activation dynamics bound a frame by the previous one's activations. Until a frame has been
        # solved there is none (the solver assumes the minimum activation), and a session's first game
        # frame lasts a fraction of a millisecond: bounded, holding the arm was infeasible and every
        # laptop session could start with one failed frame. The first frame is solved as a static pose.
        dynamic = dt_s > 0 and self._solved
        r = self.solver.solve(q, qd=qd, wrench_brace=wrench, dt_s=dt_s if dynamic else None)
        forces = r.active_forces_n[self.cols]
        if not r.ok or not np.all(np.isfinite(forces)):
            return MuscleSample(np.full(len(self.cols), np.nan), None, False)
        self._solved = True
        return MuscleSample(forces, r.activations[self.cols], True)


class ReachJob:
    """One set-up's reach map: read from the cache, or computed once in a child process (it takes
    ≈ 10–20 s of Python loops that would otherwise hold the GIL the running sessions need), waited for
    in its own thread."""

    def __init__(self, setup: BraceGeometry, axes: GridAxes) -> None:
        self.done = threading.Event()
        self.result: ReachGrid | None = None
        self.key: str | None = None
        self.error: str | None = None
        threading.Thread(target=self._run, args=(setup, axes), name="robot-reach", daemon=True).start()

    def _run(self, setup: BraceGeometry, axes: GridAxes) -> None:
        from cuffguard.session import reach_cache

        try:
            self.result, self.key = reach_cache.cached_reach(setup, axes)
            if self.result is None:
                self.result, self.key = run_in_process(reach_cache.load_or_build_reach, setup, axes)
        except ValueError as exc:
            self.error = str(exc)
        except Exception as exc:  # reported to whoever waits
            log.exception("could not compute the robot's reach")
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self.done.set()


class ModelStore:
    """Grid, parameters and table, loaded once per server process."""

    def __init__(self, resolution_deg: float = 5.0) -> None:
        self.resolution_deg = resolution_deg
        self.grid: StaticForceGrid | None = None
        self.params: PeternelParams | None = None
        self.versions: dict = {}
        self.error: str | None = None
        self._table: GeometryTable | None = None
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._reach: dict[str, ReachJob] = {}
        self._reach_lock = threading.Lock()

    def start(self) -> None:
        """Load (or build) the models in a background thread (once; not at all if they are there)."""
        if self._thread is None and not self._ready.is_set():
            self._thread = threading.Thread(target=self._load, name="session-models", daemon=True)
            self._thread.start()

    def _load(self) -> None:
        try:
            from cuffguard.modeltools.table_io import load_table
            from cuffguard.session.grid_cache import cached_grid, load_or_build_grid

            axes = GridAxes.thesis(np.deg2rad(self.resolution_deg))
            self._table = load_table()
            grid, key = cached_grid(axes, table=self._table)
            if grid is None:  # a first build (about a minute of solves) runs off the server's GIL
                grid, key = run_in_process(load_or_build_grid, axes, progress=False)
            self.grid, self.params = grid, thesis_params(names=grid.names)
            self.versions = {"table_hash": self._table.content_hash, "grid_key": key,
                             "grid_resolution_deg": self.resolution_deg, "bundles": list(grid.names)}
        except Exception as exc:  # reported to whoever waits
            log.exception("could not load the session models")
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self._ready.set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """True once the models are ready (False on timeout); raises RuntimeError if loading failed."""
        self.start()
        if not self._ready.wait(timeout_s):
            return False
        if self.error is not None:
            raise RuntimeError(f"session models unavailable: {self.error}")
        return True

    def reach_job(self, setup: BraceGeometry) -> ReachJob:
        """The job computing the robot set-up's reach over the grid (from the disk cache when it is
        there): started on the first request for a set-up, shared by the later ones."""
        from cuffguard.session.reach_cache import reach_key

        self.wait()
        assert self.grid is not None
        key = reach_key(setup, self.grid.axes)
        with self._reach_lock:
            job = self._reach.get(key)
            if job is None:  # a set-up's map is deterministic: a failed one is not tried again
                job = self._reach[key] = ReachJob(setup, self.grid.axes)
        return job

    def muscles(self) -> SolverMuscles:
        """A fresh muscle model for one session."""
        from cuffguard.biomech.shoulder_dynamics import ShoulderArm
        from cuffguard.muscles.geometry import MuscleGeometry
        from cuffguard.muscles.rmr import RMRSolver

        self.wait()
        assert self.grid is not None and self._table is not None
        solver = RMRSolver(MuscleGeometry(self._table), ShoulderArm(self._table))
        return SolverMuscles(solver, self.grid.names)
