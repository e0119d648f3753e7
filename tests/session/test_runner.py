"""A laptop session's runner thread on a real sqlite file: lifecycle, storage, inputs, frames vs schemas."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from cuffguard.api.routes.play import parse_input
from cuffguard.session.runner import SessionRunner
from cuffguard.store.samples import SampleRepository
from cuffguard.store.sessions import SessionRepository
from tests.helpers import wait_for
from tests.session.conftest import make_pipeline

SCHEMAS = Path(__file__).resolve().parents[2] / "shared" / "schemas"


def _schema(name: str) -> dict:
    return json.loads((SCHEMAS / f"{name}.schema.json").read_text())


def _runner(db, pipe, **kw) -> tuple[SessionRunner, SessionRepository, SampleRepository]:
    sessions, samples = SessionRepository(db), SampleRepository(db)
    rec = sessions.create(1, None, "laptop", {"targets": pipe.targets}, {}, 1)
    runner = SessionRunner(rec.id, "laptop", None, pipe, hub=None, sessions=sessions, samples=samples, setup=None,
                           geometry={"side": "right"}, **kw)
    return runner, sessions, samples


def test_laptop_session_runs_to_completion_and_stores_everything(db, grid, params) -> None:
    runner, sessions, samples = _runner(db, make_pipeline(grid, params, targets=0.02), rating_period_s=1.0)
    frames: list[dict] = []
    runner.subscribe(lambda: frames.append(runner.latest_frame()))
    runner.start()
    try:
        wait_for(lambda: runner.latest_frame() and runner.latest_frame()["rating_due"], timeout_s=20, what="prompt")
        runner.submit({"type": "rating", "value": 4})
        while not runner.ended:
            runner.submit({"type": "pointer", "xy": [0.4, 1.3]})  # toward the loading poses
            wait_for(lambda: runner.ended or len(frames) % 5 == 0, timeout_s=5, what="frames")
            assert runner.latest_frame()["t_s"] < 100
    finally:
        runner.request("stop")
        runner.thread.join(5)
    rec = sessions.get(runner.session_id)
    assert rec.state in ("completed", "safety_stop") and rec.result["end_reason"] == rec.state
    assert rec.columns[:4] == ["t_s", "pe_rad", "se_rad", "ar_rad"]
    n = samples.count(rec.id)
    assert n >= 20 * rec.result["duration_s"], "≥ 20 samples per second of session"
    kinds = [e["kind"] for e in samples.events(rec.id)]
    assert kinds[0] == "start" and kinds[-1] == "end" and "rating" in kinds, samples.events(rec.id)
    frame_schema, board_schema, event_schema = _schema("ws_session_frame"), _schema("ws_board"), _schema("ws_event")
    for f in [f for f in frames if f is not None][::10]:
        jsonschema.validate(f, frame_schema)
    jsonschema.validate(runner.board(), board_schema)
    for ev in runner.events_since(0)[0]:
        jsonschema.validate({"type": "event", **ev}, event_schema)
    row = samples.page(rec.id, n - 1, 1)[0]
    assert len(row) == len(rec.columns) and row[rec.columns.index("t_s")] == pytest.approx(rec.result["duration_s"])


def test_pause_freezes_the_game_and_only_resume_continues(db, grid, params) -> None:
    runner, sessions, _samples = _runner(db, make_pipeline(grid, params, targets=0.5))
    runner.start()
    try:
        wait_for(lambda: runner.latest_frame()["t_s"] > 0.3, timeout_s=20, what="playing")
        assert runner.request("pause") is None
        assert sessions.get(runner.session_id).state == "paused"
        t_paused = runner.latest_frame()["t_s"]
        n = len(runner.events_since(0)[0])
        runner.submit({"type": "pointer", "xy": [0.4, 1.3]})
        wait_for(lambda: runner.latest_frame()["seq"] > 0, what="frames go on")
        assert runner.latest_frame()["t_s"] == t_paused and runner.latest_frame()["state"] == "paused"
        assert runner.request("pause") is None, "pausing a paused session is a no-op, not an error"
        assert runner.request("resume") is None
        assert runner.request("resume") is None
        wait_for(lambda: runner.latest_frame()["t_s"] > t_paused + 0.2, timeout_s=20, what="time moves again")
        kinds = [e["kind"] for e in runner.events_since(n - 1)[0]]
        assert kinds[:2] == ["pause", "resume"]
        assert kinds.count("pause") == kinds.count("resume") == 1, "the repeated requests recorded nothing"
    finally:
        assert runner.request("stop") is None
        runner.thread.join(5)
    rec = sessions.get(runner.session_id)
    assert rec.state == "stopped" and rec.result["end_reason"] == "stopped by clinician"
    assert runner.request("resume") == "session is stopped"


def test_bad_patient_inputs_are_rejected_and_counted(db, grid, params) -> None:
    bad = ["{", "[]", '{"type": "jump"}', '{"type": "pointer", "xy": [1]}', '{"type": "pointer", "xy": [1, NaN]}',
           '{"type": "layer", "delta": 3}', '{"type": "rating", "value": 11}', '{"type": "rating", "value": true}',
           '{"type": "pointer", "xy": [0, 1], "extra": 1}', '{"type": "intent", "pose_rad": [0, 1, 0]}']
    for text in bad:
        msg, why = parse_input(text, "laptop")
        assert msg is None and why, text
    ok, why = parse_input('{"type": "pointer", "xy": [0.2, 1.0]}', "laptop")
    assert ok == {"type": "pointer", "xy": [0.2, 1.0]} and why is None
    play_input = _schema("ws_play_input")
    jsonschema.validate(ok, play_input)
    for text in bad[2:]:
        try:
            obj = json.loads(text)
        except ValueError:
            continue
        if obj.get("type") != "intent" and "NaN" not in text:  # NaN is not JSON; Python's parser allows it
            with pytest.raises(jsonschema.ValidationError):
                jsonschema.validate(obj, play_input)
    runner, sessions, _ = _runner(db, make_pipeline(grid, params, targets=0.5))
    runner.start()
    try:
        for _ in range(3):
            runner.count_bad_input()
        runner.submit({"type": "intent", "pose_rad": [0.0, 1.0, 0.0]})  # not a laptop input: counted too
        wait_for(lambda: runner.bad_inputs == 4, what="counted")
        assert not runner.ended
    finally:
        runner.request("stop")
        runner.thread.join(5)
    assert sessions.get(runner.session_id).bad_inputs == 4


def test_unfinished_sessions_become_interrupted_and_keep_their_samples(db, grid, params) -> None:
    runner, sessions, samples = _runner(db, make_pipeline(grid, params, targets=0.5))
    runner.start()
    wait_for(lambda: samples.count(runner.session_id) > 10, timeout_s=20, what="samples flushed")
    runner.request("pause")
    kept = samples.count(runner.session_id)
    # A dead server leaves the row 'paused'; the next start marks it interrupted (the runner here is
    # stopped afterwards without touching the state, as a killed process would not).
    runner._sub = None
    assert sessions.interrupt_unfinished() == [runner.session_id]
    rec = sessions.get(runner.session_id)
    assert rec.state == "interrupted" and rec.ended_at is not None
    assert samples.count(rec.id) >= kept and samples.events(rec.id)[-1]["kind"] == "interrupted"
    runner.state = "interrupted"
    runner.thread.join(5)


def test_a_session_that_gets_nowhere_raises_the_no_progress_alert_and_a_gain_clears_it(db, grid, params) -> None:
    from cuffguard.game.progress import ProgressConfig

    runner, _, samples = _runner(db, make_pipeline(grid, params, targets=0.2),
                                 progress=ProgressConfig(window_s=1.0, min_rise=0.002))

    def kinds() -> list[str]:
        return [e["kind"] for e in runner.events_since(0)[0]]

    runner.start()
    try:
        runner.submit({"type": "pointer", "xy": [0.0, 0.0]})  # the arm down: nothing loads
        wait_for(lambda: "no_progress" in kinds(), timeout_s=20, what="the no-progress alert")
        assert runner.state == "running"  # an alert for the clinician, not a stop
        runner.submit({"type": "pointer", "xy": [0.4, 1.3]})  # toward the loading poses
        wait_for(lambda: "progress" in kinds(), timeout_s=20, what="progress again")
    finally:
        runner.request("stop")
        runner.thread.join(5)
    stored = [e["kind"] for e in samples.events(runner.session_id)]
    assert stored.index("no_progress") < stored.index("progress")
    event_schema = _schema("ws_event")
    for ev in runner.events_since(0)[0]:
        jsonschema.validate({"type": "event", **ev}, event_schema)
