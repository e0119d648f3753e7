"""Malformed frames on the patient's play socket and the clinician's live socket: the server answers
each with an ``error`` and counts it (the session's ``bad_inputs``, stored at state changes), the game
goes on and both sockets stay open and keep streaming. Messages come from hypothesis: JSON of
every shape, the real message types with wrong fields or values (NaN, huge, wrong types), non-JSON."""

from __future__ import annotations

import json
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from websockets.sync.client import connect

from cuffguard.bench._stack import Stack
from tests.reliability.test_kill9 import FAST

pytestmark = [pytest.mark.integration, pytest.mark.reliability]
PER_RUN = int(os.environ.get("CUFFGUARD_FUZZ_FRAMES", "50"))

_json = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                     lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                  max_size=4), max_leaves=10)
_bad_number = st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, "1", None, True, [1.0]])
_wrong_typed = st.one_of(
    st.builds(lambda xy: {"type": "pointer", "xy": xy},
              st.one_of(st.lists(_bad_number, min_size=2, max_size=2), st.lists(st.floats(), max_size=5), _json)),
    st.builds(lambda d: {"type": "layer", "delta": d}, st.one_of(st.integers(), st.floats(), st.text(), _json)
              .filter(lambda d: d not in (-1, 1))),
    st.builds(lambda v: {"type": "rating", "value": v}, st.one_of(st.floats().filter(lambda v: not 0 <= v <= 10),
                                                                  st.text(), _json)),
    st.builds(lambda p: {"type": "intent", "pose_rad": p}, st.lists(st.floats(), min_size=3, max_size=3)),
    st.builds(lambda t, extra: {"type": t, **extra}, st.sampled_from(["pointer", "layer", "rating", "board", ""]),
              st.dictionaries(st.text(min_size=1, max_size=6), _json, min_size=1, max_size=3)),
)
frames = st.one_of(
    _wrong_typed.map(lambda m: json.dumps(m, allow_nan=True)),  # NaN/Infinity literals as Python writes them
    _json.filter(lambda v: not isinstance(v, dict)).map(json.dumps),
    st.text(max_size=200).filter(lambda s: not s.strip().startswith(("{", "[")) or len(s) < 2),
    st.just("x" * 5000),
)


def test_malformed_frames_are_answered_counted_and_harmless(tmp_path) -> None:
    stack = Stack(tmp_path)
    sent = {"n": 0, "errors": 0, "live_errors": 0}
    try:
        stack.start_server(env=FAST)
        sid, token = stack.create_session(None, "laptop", max_duration_s=600.0)
        stack.start_session(sid)
        ws_base = stack.base_url.replace("http://", "ws://") + "/api/v1"
        with connect(f"{ws_base}/play/{token}", open_timeout=10, max_size=2**23) as play, \
                connect(f"{ws_base}/sessions/{sid}/live", additional_headers={"Cookie": stack.cookie_header()},
                        open_timeout=10, max_size=2**23) as live:

            @settings(max_examples=2, deadline=None, database=None, derandomize=True,
                      suppress_health_check=list(HealthCheck))
            @given(st.lists(frames, min_size=PER_RUN, max_size=PER_RUN))
            def barrage(batch: list[str]) -> None:
                for text in batch:
                    sent["n"] += 1
                    for ws, key in ((play, "errors"), (live, "live_errors")):
                        ws.send(text)
                        while json.loads(ws.recv(timeout=20))["type"] != "error":
                            pass  # frames and boards keep coming before the answer
                        sent[key] += 1

            barrage()
            play.send(json.dumps({"type": "pointer", "xy": [0.1, 1.0]}))  # a good one still works
            live_types = {json.loads(live.recv(timeout=20))["type"] for _ in range(5)}
            play_types = {json.loads(play.recv(timeout=20))["type"] for _ in range(5)}
            assert stack.api("GET", f"/sessions/{sid}")["state"] == "running"
        stack.api("POST", f"/sessions/{sid}/stop")
        session = stack.api("GET", f"/sessions/{sid}")
        assert sent["errors"] == sent["live_errors"] == sent["n"], "every malformed frame was answered"
        assert session["bad_inputs"] == 2 * sent["n"], "every malformed frame counted"
        assert "session_frame" in live_types and "play_frame" in play_types, "both sockets kept streaming"
        assert stack.api("GET", "/health")["status"] == "ok"
    finally:
        stack.close()
    print(f"\nsocket fuzz: {sent['n']} malformed frames on each socket, {sent['errors']} + {sent['live_errors']} "
          f"errors answered, bad_inputs {2 * sent['n']}")
