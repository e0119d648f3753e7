"""When a live session's device counts as lost, when as back, and when the session may resume by itself.

A session pauses (and the robot holds compliantly) as soon as its device is *lost*: its liveliness
token is gone, or it has sent no sample for ``LOST_S`` — confirmed after ``LOST_GRACE_S`` more, which
the runner spends waiting with the interpreter lock released, so that samples Zenoh queued while this
*server* process was starved arrive first. Silence to pause ≤ 0.25 s (issue 16).

The device is *back* after ``BACK_S`` of regular samples, so a stuttering device does not flap.

A *stutter* — a silence of at most ``STUTTER_S`` while the device's liveliness token stayed — resumes
the session by itself once the device is back: on a shared or loaded machine a simulated robot or a
camera adapter is sometimes not scheduled for a few hundred milliseconds, and asking the clinician to
press Resume for that would make sessions unusable. Anything longer, a vanished token (process died,
link dropped, router restarted) or a pause by the clinician in between leaves the session paused
until the clinician resumes it.

Pure: the runner passes in what it observed and the monotonic time; no clock, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

LOST_S = 0.21
LOST_GRACE_S = 0.04
BACK_S = 1.0
STUTTER_S = 1.5


@dataclass
class DeviceWatch:
    """Online/offline bookkeeping of one session's device (the session runner's thread only)."""

    online: bool = True  # sessions start only with their device online
    ok_since: float | None = None
    lost_at: float | None = None
    stutter: bool = False  # the current loss may end in an automatic resume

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
            self.online, self.lost_at, self.stutter = False, now, alive
            return "lost"
        if not alive or (not fresh and self.lost_at is not None and now - self.lost_at > STUTTER_S):
            self.stutter = False  # too long, or the device went away: the clinician decides
        if not fresh:
            return None
        self.ok_since = self.ok_since if self.ok_since is not None else now
        if now - self.ok_since < BACK_S:
            return None
        self.online = True
        return "back"

    def clinician_acted(self) -> None:
        """A pause, resume or stop by the clinician: no automatic resume for the current loss."""
        self.stutter = False

    def resume_by_itself(self) -> bool:
        """After ``"back"``: whether the loss was a stutter the session resumes from by itself."""
        out, self.stutter = self.stutter, False
        return out
