"""When a live session's device counts as lost and when as back (issue 10, "Safety").

A session pauses (and the robot holds compliantly) as soon as its device is *lost*: its liveliness
token is gone, or it has sent no sample for ``LOST_S`` — confirmed after ``LOST_GRACE_S`` more, which
the runner spends waiting with the interpreter lock released, so that samples Zenoh queued while this
*server* process was starved arrive first and are not mistaken for a silent device. Silence to pause
≤ 0.25 s, as the issue asks. The device is *back* after ``BACK_S`` of regular samples, so a stuttering
device does not flap; the session then resumes only on the clinician's action.

Pure: the runner passes in what it observed and the monotonic time; no clock, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

LOST_S = 0.21
LOST_GRACE_S = 0.04
BACK_S = 1.0


@dataclass
class DeviceWatch:
    """Online/offline bookkeeping of one session's device (the session runner's thread only)."""

    online: bool = True  # sessions start only with their device online
    ok_since: float | None = None

    @staticmethod
    def fresh(alive: bool, age_s: float | None) -> bool:
        """Liveliness present and a sample within ``LOST_S``."""
        return alive and age_s is not None and age_s <= LOST_S

    def needs_grace(self, alive: bool, age_s: float | None) -> bool:
        """True when an online device just fell silent with its token still there: wait
        ``LOST_GRACE_S`` for queued samples before calling it lost."""
        return self.online and alive and not self.fresh(alive, age_s)

    def update(self, alive: bool, age_s: float | None, now: float) -> str | None:
        """``"lost"``, ``"back"`` or None (no change) after one observation at ``now`` [s]."""
        fresh = self.fresh(alive, age_s)
        if not fresh:
            self.ok_since = None  # any gap restarts the count of regular samples
        if self.online:
            if fresh:
                return None
            self.online = False
            return "lost"
        if not fresh:
            return None
        self.ok_since = self.ok_since if self.ok_since is not None else now
        if now - self.ok_since < BACK_S:
            return None
        self.online = True
        return "back"
