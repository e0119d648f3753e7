"""Fuzzing the bus decoders: every payload is either a valid message or a counted DecodeError — no other
exception, nothing invalid accepted. Each hypothesis example draws one hostile payload and a seed for
:data:`MUTANTS` cheap byte mutants of it (hypothesis costs milliseconds per example, a decode microseconds).
``make test`` runs ~3,000 payloads; the figure in docs/reliability.md comes from
``CUFFGUARD_FUZZ_PAYLOADS=100000`` (see there for the command)."""

from __future__ import annotations

import math
import os
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cuffguard.bus import codec
from cuffguard.bus.messages import ALL_TYPES
from tests.reliability.fuzz_payloads import hostile_payloads, mutants

pytestmark = pytest.mark.reliability
PAYLOADS = int(os.environ.get("CUFFGUARD_FUZZ_PAYLOADS", "3000"))
MUTANTS = 19
EXAMPLES = math.ceil(PAYLOADS / (1 + MUTANTS))


def _check_accepted(msg) -> None:
    codec.validate(msg)
    assert codec.decode(codec.encode(msg), type(msg)) == msg
    for name, (_, _, finite) in msg.ARRAYS.items():
        if getattr(msg, name) is not None:
            values = codec.array(msg, name)
            assert not finite or np.all(np.isfinite(values))


def test_bus_decoders_survive_hostile_payloads() -> None:
    tally: Counter[str] = Counter()
    stats = codec.DecodeStats()

    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=PAYLOADS <= 10_000,
              suppress_health_check=list(HealthCheck))
    @given(hostile_payloads(), st.integers(0, 2**32 - 1))
    def one(payload: bytes, seed: int) -> None:
        for p in (payload, *mutants(payload, seed, MUTANTS)):
            tally["payloads"] += 1
            for cls in (*ALL_TYPES, None):
                try:
                    msg = codec.decode_any(p) if cls is None else codec.decode(p, cls)
                except codec.DecodeError as exc:  # anything else escapes and fails the test
                    stats.record("fuzz", exc)
                    tally["rejected"] += 1
                    continue
                tally["accepted"] += 1
                _check_accepted(msg)

    one()
    decodes = tally["payloads"] * (len(ALL_TYPES) + 1)
    assert tally["payloads"] >= PAYLOADS
    assert tally["accepted"] + tally["rejected"] == decodes
    assert stats.total() == tally["rejected"], "every rejection is counted"
    assert set(stats.snapshot()) <= {"malformed", "schema", "version", "header", "array", "non_finite"}
    assert tally["rejected"] > 0.5 * decodes
    print(f"\nbus fuzz: {tally['payloads']} payloads, {decodes} decodes, {tally['accepted']} accepted, "
          f"{tally['rejected']} rejected {dict(sorted(stats.snapshot().items()))}")


@pytest.mark.parametrize("payload", [b"", b"\xc1", b"\x80", b"\x81\xa4type\xa6angles", b"\xdf\xff\xff\xff\xff",
                                     b"\x91" * 10_000 + b"\xc0", b"\xdb\xff\xff\xff\xff"])
def test_edge_payloads_are_rejected_not_fatal(payload: bytes) -> None:
    for cls in ALL_TYPES:
        with pytest.raises(codec.DecodeError):
            codec.decode(payload, cls)
