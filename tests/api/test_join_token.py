"""Join tokens are safe to pass on a command line."""

from __future__ import annotations

import itertools

from cuffguard.api.routes import sessions


def test_a_join_token_never_starts_with_a_dash(monkeypatch) -> None:
    drawn = itertools.chain(["-looks-like-an-option", "-again"], itertools.repeat("fine-token"))
    monkeypatch.setattr(sessions.secrets, "token_urlsafe", lambda n: next(drawn))
    assert sessions.new_join_token() == "fine-token"


def test_real_join_tokens_are_long_and_dashless_at_the_front() -> None:
    tokens = [sessions.new_join_token() for _ in range(2000)]  # 1 in 64 would start with "-" otherwise
    assert all(not t.startswith("-") and len(t) >= 43 for t in tokens) and len(set(tokens)) == len(tokens)
