"""Opening Zenoh connections the same way everywhere: one CLI-to-config helper, always closed on exit.

Zenoh calls it a "session"; CuffGuard says *connection*, because a session here is a patient's
therapy session (:mod:`cuffguard.session`).

Defaults (MISSION.md, Architecture): peer mode, no multicast scouting; the server listens on
``tcp/127.0.0.1:7447`` and adapters connect to it. A real ``zenohd`` router is used by passing
``--mode client --connect tcp/<router>:7447`` to every process.
"""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
MODES = ("peer", "client", "router")


@dataclass(frozen=True)
class BusConfig:
    """Where a process sits on the bus. ``listen``/``connect`` are Zenoh endpoints (``tcp/host:port``)."""

    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    extra: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"zenoh mode must be one of {MODES}, got {self.mode!r}")
        for endpoint in (*self.listen, *self.connect):
            proto, sep, rest = endpoint.partition("/")
            if not sep or not rest or proto not in ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream"):
                raise ValueError(f"invalid zenoh endpoint {endpoint!r}; expected e.g. {DEFAULT_ENDPOINT}")

    def to_zenoh(self) -> zenoh.Config:
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps(self.mode))
        config.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        if self.listen:
            config.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        if self.connect:
            config.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        for path, value in self.extra.items():
            config.insert_json5(path, value)
        return config


def add_bus_arguments(parser: argparse.ArgumentParser, *, role: str) -> None:
    """Add ``--mode/--listen/--connect/--cfg`` like zenoh-python's examples.

    ``role="server"`` listens on :data:`DEFAULT_ENDPOINT` unless told otherwise; ``role="adapter"``
    connects to it.
    """
    group = parser.add_argument_group("zenoh")
    group.add_argument("--mode", choices=MODES, default="peer", help="zenoh session mode (default: peer)")
    group.add_argument("-l", "--listen", action="append", metavar="ENDPOINT", default=None,
                       help="endpoint to listen on (repeatable)"
                       + (f"; default {DEFAULT_ENDPOINT}" if role == "server" else ""))
    group.add_argument("-e", "--connect", action="append", metavar="ENDPOINT", default=None,
                       help="endpoint to connect to (repeatable)"
                       + (f"; default {DEFAULT_ENDPOINT}" if role == "adapter" else ""))
    group.add_argument("--cfg", action="append", metavar="PATH:JSON5", default=[],
                       help="extra zenoh configuration entry, e.g. 'transport/shared_memory/enabled:false'")
    parser.set_defaults(_bus_role=role)


def config_from_args(args: argparse.Namespace) -> BusConfig:
    role = getattr(args, "_bus_role", "adapter")
    listen: Sequence[str] = args.listen or ()
    connect: Sequence[str] = args.connect or ()
    if not listen and not connect:
        if role == "server":
            listen = (DEFAULT_ENDPOINT,)
        else:
            connect = (DEFAULT_ENDPOINT,)
    extra = {}
    for item in args.cfg:
        path, sep, value = item.partition(":")
        if not sep:
            raise ValueError(f"--cfg expects PATH:JSON5, got {item!r}")
        extra[path] = value
    return BusConfig(mode=args.mode, listen=tuple(listen), connect=tuple(connect), extra=extra)


@contextlib.contextmanager
def open_connection(config: BusConfig) -> Iterator[zenoh.Session]:
    """A Zenoh connection that is closed however the block exits (an unclosed one hangs the interpreter)."""
    connection = zenoh.open(config.to_zenoh())
    try:
        yield connection
    finally:
        connection.close()
