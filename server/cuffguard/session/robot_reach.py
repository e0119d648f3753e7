"""A robot session's board limited to the poses its robot can hold the arm in, once the map is ready.

The map (:mod:`cuffguard.session.reach_cache`) takes ≈ 10–20 s for a set-up seen for the first time
(it starts computing when the session is created), so a session does not wait for it: it starts on
the whole grid and :class:`PendingReach` limits its board as soon as the map is there — before the
first board for a set-up already computed, within seconds otherwise. Runs on the session's loop thread.
"""

from __future__ import annotations

import logging

from cuffguard.game.pipeline import Pipeline
from cuffguard.session.models import ReachJob

log = logging.getLogger(__name__)


class PendingReach:
    """Applies a :class:`~cuffguard.session.models.ReachJob`'s map to a session's pipeline once."""

    def __init__(self, job: ReachJob, session_id: int) -> None:
        self.job, self.session_id, self.applied = job, session_id, False

    def poll(self, pipe: Pipeline) -> dict | None:
        """The first time the map is ready: limit ``pipe`` to it and return what the session records
        (its ``robot_reach`` event); else None. A set-up the robot model cannot describe keeps the whole
        grid, and the detail says why."""
        if self.applied or not self.job.done.is_set():
            return None
        self.applied = True
        result = self.job.result
        if result is None:
            log.warning("session %s: the board is not limited to the robot's reach: %s", self.session_id,
                        self.job.error)
            return {"reachable_fraction": None, "error": self.job.error}
        pipe.restrict(result.reachable)
        # "map": the cache file's name (robot-reach-<map>.npz), enough to tell set-ups apart in a review
        return {"reachable_fraction": round(result.fraction, 4), "evaluated_poses": result.evaluated,
                "map": (self.job.key or "")[:24]}


__all__ = ["PendingReach"]
