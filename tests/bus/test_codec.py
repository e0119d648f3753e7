import math

import msgspec
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cuffguard.bus import codec
from cuffguard.bus.messages import (
    ALL_TYPES,
    DeviceInfo,
    PoseIntent,
    RobotCmd,
    RobotState,
    ShoulderAngles,
    Skeleton,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
vec = lambda n: st.lists(finite, min_size=n, max_size=n)  # noqa: E731
seqs = st.integers(min_value=0, max_value=2**63 - 1)
t_ns = st.integers(min_value=1, max_value=2**63 - 1)


@given(vec(3), seqs, t_ns, st.text(max_size=20))
def test_angles_round_trip(angles, seq, t, source) -> None:
    msg = codec.new(ShoulderAngles, seq=seq, t_ns=t, angles=angles, source=source)
    out = codec.decode(codec.encode(msg), ShoulderAngles)
    assert out == msg
    np.testing.assert_array_equal(codec.array(out, "angles"), np.array(angles))


@given(vec(7), vec(7), vec(7), vec(7), vec(6), st.sampled_from(["impedance", "hold", "compliant", "compliant_hold"]),
       st.booleans(), seqs)
def test_robot_state_round_trip(q, qd, tau, pose, wrench, mode, ok, seq) -> None:
    msg = codec.new(RobotState, seq=seq, q=q, qd=qd, tau=tau, flange_pose=pose, wrench=wrench, mode=mode,
                    heartbeat_ok=ok)
    out = codec.decode(codec.encode(msg), RobotState)
    assert out == msg
    assert codec.array(out, "wrench").shape == (6,)


@given(st.lists(st.text(min_size=1, max_size=12), min_size=0, max_size=25), st.data())
def test_skeleton_round_trip_keeps_nan_joints(joints, data) -> None:
    n = len(joints)
    pos = np.array(data.draw(st.lists(st.floats(width=64, allow_infinity=False), min_size=3 * n,
                                      max_size=3 * n))).reshape(n, 3)
    conf = np.ones(n, dtype=np.float32)
    msg = codec.new(Skeleton, seq=1, joints=joints, positions=pos, confidence=conf)
    out = codec.decode(codec.encode(msg), Skeleton)
    np.testing.assert_array_equal(codec.array(out, "positions"), pos)  # NaN == NaN for assert_array_equal
    assert codec.array(out, "positions").shape == (n, 3)


def test_robot_cmd_optional_arrays() -> None:
    msg = codec.new(RobotCmd, seq=3, command="set_rom", rom=[[-1, 1], [0, 2], [-1, 1.5]])
    out = codec.decode(codec.encode(msg), RobotCmd)
    assert out.stiffness is None
    assert codec.array(out, "rom").shape == (3, 2)
    with pytest.raises(ValueError, match="not set"):
        codec.array(out, "stiffness")


def test_decode_any_dispatches_on_type() -> None:
    info = codec.new(DeviceInfo, seq=0, device_id="d1", kind="robot", adapter="kuka-sim", rate_hz=200.0)
    assert isinstance(codec.decode_any(codec.encode(info)), DeviceInfo)
    intent = codec.new(PoseIntent, seq=0, angles=[0, 1, 0])
    assert isinstance(codec.decode_any(codec.encode(intent)), PoseIntent)


def _angles_payload(**override) -> bytes:
    good = msgspec.msgpack.decode(codec.encode(codec.new(ShoulderAngles, seq=1, angles=[0.1, 0.2, 0.3])))
    good.update(override)
    return msgspec.msgpack.encode({k: v for k, v in good.items() if v is not _DROP})


_DROP = object()


# Ids by position and reason: the payloads carry t_ns, and ids made from them would differ between
# collections (pytest-xdist's workers must collect the same tests).
_MALFORMED = [
    (b"", "malformed"),
    (b"\xc1", "malformed"),
    (b"not msgpack at all", "schema"),
    (codec.encode(codec.new(ShoulderAngles, seq=1, angles=[0, 0, 0]))[:-3], "malformed"),
    (msgspec.msgpack.encode([1, 2, 3]), "schema"),
    (_angles_payload(v=2), "version"),
    (_angles_payload(v=0), "version"),
    (_angles_payload(v="1"), "version"),
    (_angles_payload(type="robot_state"), "schema"),
    (_angles_payload(extra=1), "schema"),
    (_angles_payload(seq=_DROP), "schema"),
    (_angles_payload(seq=-1), "header"),
    (_angles_payload(t_ns=0), "header"),
    (_angles_payload(seq="7"), "schema"),
    (_angles_payload(angles=b"\x00" * 16), "array"),
    (_angles_payload(angles=[0.1, 0.2, 0.3]), "schema"),
    (_angles_payload(angles=codec.pack([0.0, math.nan, 0.0])), "non_finite"),
    (_angles_payload(angles=codec.pack([0.0, math.inf, 0.0])), "non_finite"),
]


@pytest.mark.parametrize(("payload", "reason"), _MALFORMED, ids=[f"{k}-{r}" for k, (_, r) in enumerate(_MALFORMED)])
def test_malformed_payloads_are_rejected_with_a_reason(payload: bytes, reason: str) -> None:
    with pytest.raises(codec.DecodeError) as info:
        codec.decode(payload, ShoulderAngles)
    assert info.value.reason == reason


def test_new_validates_before_sending() -> None:
    with pytest.raises(codec.DecodeError, match="non_finite"):
        codec.new(ShoulderAngles, seq=0, angles=[0, float("nan"), 0])
    with pytest.raises(codec.DecodeError, match="array"):
        codec.new(RobotState, seq=0, q=[0] * 6, qd=[0] * 7, tau=[0] * 7, flange_pose=[0] * 7, wrench=[0] * 6,
                  mode="hold", heartbeat_ok=True)


def test_arrays_are_little_endian_raw_buffers() -> None:
    msg = codec.new(ShoulderAngles, seq=0, angles=[1.0, 2.0, 3.0])
    raw = msgspec.msgpack.decode(codec.encode(msg))["angles"]
    assert isinstance(raw, bytes) and raw == np.array([1.0, 2.0, 3.0], dtype="<f8").tobytes()


def test_decode_stats_count_by_reason() -> None:
    stats = codec.DecodeStats()
    for payload in (b"", _angles_payload(v=9), _angles_payload(v=9)):
        try:
            codec.decode(payload, ShoulderAngles)
        except codec.DecodeError as exc:
            stats.record("test", exc)
    assert stats.snapshot() == {"malformed": 1, "version": 2}
    assert stats.total() == 3


def test_every_type_has_a_distinct_tag() -> None:
    tags = [t.__struct_config__.tag for t in ALL_TYPES]
    assert len(set(tags)) == len(tags)
