"""The runner's device-loss rule on fakes (no real clock): a silence past ``LOST_S`` pauses the session
only if no sample turns up in the ``LOST_GRACE_S`` that follows, during which Zenoh's thread may deliver
what it queued while this process was starved; a vanished liveliness token pauses at once; after the
device is back the clinician resumes."""

from __future__ import annotations

from cuffguard.session import device_watch as dw
from cuffguard.session import runner as runner_mod
from cuffguard.session.device_hub import DeviceState
from cuffguard.session.runner import SessionRunner
from cuffguard.store.samples import SampleRepository
from cuffguard.store.sessions import SessionRepository
from tests.session.conftest import make_pipeline


class Hub:
    def __init__(self) -> None:
        self.alive, self.age_s = True, 0.01

    def latest(self, device_id: str) -> DeviceState:
        return DeviceState(device_id, "angles", "fake", self.alive, self.alive, None, self.age_s)


class Sub:
    """``wait`` plays Zenoh's receive thread: it may deliver (the device's age drops) or not."""

    def __init__(self, hub: Hub, delivers: bool) -> None:
        self.hub, self.delivers = hub, delivers
        self.waits: list[float] = []

    def drain(self) -> list:
        return []

    def wait(self, timeout_s: float) -> bool:
        self.waits.append(timeout_s)
        if self.delivers:
            self.hub.age_s = 0.002
        return self.delivers


def _runner(db, grid, params, delivers: bool) -> tuple[SessionRunner, Hub, Sub]:
    sessions, samples = SessionRepository(db), SampleRepository(db)
    rec = sessions.create(1, None, "camera", {"targets": {}}, {}, 1)
    hub = Hub()
    runner = SessionRunner(rec.id, "camera", "cam-1", make_pipeline(grid, params), hub=hub,  # type: ignore[arg-type]
                           sessions=sessions, samples=samples, setup=None, geometry={"side": "right"})
    sub = Sub(hub, delivers)
    runner._sub = sub  # type: ignore[assignment]
    return runner, hub, sub


def _kinds(runner: SessionRunner) -> list[str]:
    return [e["kind"] for e in runner.events_since(0)[0]]


def test_a_silence_ended_by_queued_samples_does_not_pause(db, grid, params) -> None:
    runner, hub, sub = _runner(db, grid, params, delivers=True)
    hub.age_s = dw.LOST_S + 0.05
    runner._drain_device()
    assert sub.waits == [dw.LOST_GRACE_S]
    assert runner.state == "running" and "device_lost" not in _kinds(runner)


def test_a_silence_that_lasts_through_the_grace_pauses(db, grid, params) -> None:
    runner, hub, sub = _runner(db, grid, params, delivers=False)
    hub.age_s = dw.LOST_S + 0.05
    runner._drain_device()
    assert sub.waits == [dw.LOST_GRACE_S]
    assert runner.state == "paused" and _kinds(runner)[-2:] == ["device_lost", "pause"]


def test_a_vanished_liveliness_token_pauses_without_waiting(db, grid, params) -> None:
    runner, hub, sub = _runner(db, grid, params, delivers=True)
    hub.alive = False
    runner._drain_device()
    assert sub.waits == [] and runner.state == "paused"


def test_the_rule_stays_within_the_issues_250_ms() -> None:
    assert dw.LOST_S + dw.LOST_GRACE_S <= 0.25


def test_after_the_device_is_back_only_the_clinician_resumes(db, grid, params, monkeypatch) -> None:
    runner, hub, _ = _runner(db, grid, params, delivers=False)
    clock = [100.0]
    monkeypatch.setattr(runner_mod.time, "monotonic", lambda: clock[0])
    hub.age_s = dw.LOST_S + 0.05
    runner._drain_device()
    assert runner.state == "paused" and not runner._watch.online
    hub.age_s, clock[0] = 0.005, 100.3  # samples again after a short silence
    runner._drain_device()
    assert not runner._watch.online, "back only after BACK_S of regular samples"
    clock[0] = 100.3 + dw.BACK_S
    runner._drain_device()
    assert runner._watch.online and runner.state == "paused", "the device is back; the session waits"
    assert _kinds(runner)[-3:] == ["device_lost", "pause", "device_back"]
    assert runner._command("resume") is None and runner.state == "running"
