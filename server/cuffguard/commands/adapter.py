"""``cuffguard adapter NAME --id ID``: run one device adapter as its own process."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

ORDER = 20


def add_parser(sub: argparse._SubParsersAction) -> None:
    from cuffguard import adapters
    from cuffguard.adapters.cli_options import add_config_arguments
    from cuffguard.bus.connection import add_bus_arguments

    adapters.load_builtin()
    parser = sub.add_parser("adapter", help="run a device adapter (its own process)",
                            description="Run one device adapter; it publishes on the Zenoh bus until stopped.")
    kinds = parser.add_subparsers(dest="adapter", metavar="NAME", required=True)
    for name in adapters.names():
        cls = adapters.get(name)
        p = kinds.add_parser(name, help=cls.description, description=cls.description)
        add_config_arguments(p, cls.config_class)
        p.add_argument("--duration-s", type=float, default=None, help="stop after this many seconds")
        add_bus_arguments(p, role="adapter")
        p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cuffguard import adapters
    from cuffguard.adapters.cli_options import config_from_args
    from cuffguard.bus.connection import config_from_args as bus_config
    from cuffguard.bus.connection import open_connection
    from cuffguard.cli import UsageError

    cls = adapters.get(args.adapter)
    try:
        config = config_from_args(cls.config_class, args)
        bus = bus_config(args)
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with open_connection(bus) as session:
        adapter = cls(config, session)
        try:
            adapter.connect()
            print(f"adapter {cls.name} '{config.id}' publishing at {config.rate_hz:g} Hz "
                  f"({', '.join(bus.connect or bus.listen)})", file=sys.stderr, flush=True)
            adapter.run(stop, duration_s=args.duration_s)
        finally:
            adapter.close()
    return 0
