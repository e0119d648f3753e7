"""Hypothesis strategies for hostile bus payloads: random bytes, byte-level mutations of valid messages,
and well-formed msgpack maps of the right message types with wrong, missing or extra fields."""

from __future__ import annotations

import math
import random

import msgspec
from hypothesis import strategies as st

from cuffguard.bus import codec
from cuffguard.bus.messages import DeviceInfo, PoseIntent, RobotCmd, RobotState, ShoulderAngles, Skeleton

_f = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-10, max_value=10)


def _vec(n: int):
    return st.lists(_f, min_size=n, max_size=n)


def valid_messages():
    seq = st.integers(0, 2**63 - 1)
    t = st.integers(1, 2**63 - 1)
    joints = st.lists(st.text(min_size=1, max_size=8), max_size=6)
    return st.one_of(
        st.builds(lambda a, s, tt: codec.new(ShoulderAngles, seq=s, t_ns=tt, angles=a), _vec(3), seq, t),
        st.builds(lambda a, s: codec.new(PoseIntent, seq=s, angles=a, source="bot"), _vec(3), seq),
        joints.flatmap(lambda j: st.builds(
            lambda p, s: codec.new(Skeleton, seq=s, joints=j, positions=p, confidence=[1.0] * len(j)),
            st.lists(_vec(3), min_size=len(j), max_size=len(j)).map(lambda rows: rows or [[0.0] * 3][:0]), seq)),
        st.builds(lambda q, w, s: codec.new(RobotState, seq=s, q=q, qd=q, tau=q, flange_pose=q, wrench=w,
                                            mode="impedance", heartbeat_ok=True), _vec(7), _vec(6), seq),
        st.builds(lambda s: codec.new(RobotCmd, seq=s, command="hold"), seq),
        st.builds(lambda s, r: codec.new(DeviceInfo, seq=s, device_id="d-1", kind="robot", adapter="kuka-sim",
                                         rate_hz=r), seq, _f),
    )


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(codec.encode(draw(valid_messages())))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "set", "insert", "delete", "truncate", "extend"]))
        i = draw(st.integers(0, max(len(data) - 1, 0)))
        if op == "flip" and data:
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "set" and data:
            data[i] = draw(st.integers(0, 255))
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete" and data:
            del data[i:i + draw(st.integers(1, 8))]
        elif op == "truncate":
            del data[i:]
        elif op == "extend":
            data += draw(st.binary(min_size=1, max_size=16))
    return bytes(data)


_scalar = st.one_of(st.none(), st.booleans(), st.integers(-(2**63), 2**64 - 1),
                    st.floats(width=64), st.text(max_size=12), st.binary(max_size=64))
_value = st.recursive(_scalar, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=4)),
                      max_leaves=8)


@st.composite
def wrong_fields(draw) -> bytes:
    fields = msgspec.msgpack.decode(codec.encode(draw(valid_messages())))
    names = sorted(fields)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["replace", "drop", "add", "nan_array", "resize_array", "version"]))
        name = draw(st.sampled_from(names))
        if op == "replace":
            fields[name] = draw(_value)
        elif op == "drop":
            fields.pop(name, None)
        elif op == "add":
            fields[draw(st.text(max_size=8))] = draw(_value)
        elif op == "nan_array" and isinstance(fields.get(name), bytes) and len(fields[name]) >= 8:
            fields[name] = codec.pack([draw(st.sampled_from([math.nan, math.inf, -math.inf]))]) + fields[name][8:]
        elif op == "resize_array" and isinstance(fields.get(name), bytes):
            fields[name] = fields[name][: draw(st.integers(0, len(fields[name])))] + draw(st.binary(max_size=9))
        elif op == "version":
            fields["v"] = draw(st.integers(-3, 5))
    return msgspec.msgpack.encode(fields)


def hostile_payloads():
    return st.one_of(st.binary(max_size=256), mutated(), wrong_fields())


def mutants(payload: bytes, seed: int, n: int) -> list[bytes]:
    """``n`` cheap byte-level mutants of ``payload`` (flip, overwrite, cut, splice), seeded by hypothesis."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        data = bytearray(payload)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(data) + 1)
            op = rng.randrange(4)
            if op == 0 and i < len(data):
                data[i] ^= 1 << rng.randrange(8)
            elif op == 1 and i < len(data):
                data[i] = rng.randrange(256)
            elif op == 2:
                del data[i:i + rng.randint(1, 16)]
            else:
                data[i:i] = rng.randbytes(rng.randint(1, 8))
        out.append(bytes(data))
    return out
