"""``cuffguard server``: the API/web server with its Zenoh session and sqlite store."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ORDER = 10


def add_server_arguments(parser: argparse.ArgumentParser) -> None:
    from cuffguard.api.settings import Settings
    from cuffguard.bus.connection import add_bus_arguments

    # Flags left unset fall back to CUFFGUARD_* environment variables, then to the built-in defaults.
    defaults = Settings()
    parser.add_argument("--host", help=f"HTTP bind address (env CUFFGUARD_HOST; default {defaults.host})")
    parser.add_argument("--port", type=int, help=f"HTTP port (env CUFFGUARD_PORT; default {defaults.port})")
    parser.add_argument("--db", type=Path, help=f"sqlite file (env CUFFGUARD_DB; default {defaults.db_path})")
    parser.add_argument("--web-dir", type=Path, help="built web UI to serve (env CUFFGUARD_WEB_DIR)")
    parser.add_argument("--demo", action="store_const", const=True, default=None,
                        help="demo mode: a demo account and patient are made (env CUFFGUARD_DEMO=1); "
                             "never with real patients")
    parser.add_argument("--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"])
    add_bus_arguments(parser, role="server")
    parser.set_defaults(mode=None)  # unset: CUFFGUARD_ZENOH_MODE, else peer


def settings_from_args(args: argparse.Namespace):
    from cuffguard.api.settings import Settings, bus_from_env
    from cuffguard.bus.connection import BusConfig, config_from_args
    from cuffguard.cli import UsageError

    try:
        env_bus = bus_from_env(os.environ)
        cli_bus = config_from_args(argparse.Namespace(**{**vars(args), "mode": args.mode or env_bus.mode}))
        endpoints = cli_bus if args.listen or args.connect else env_bus
        bus = BusConfig(mode=cli_bus.mode, listen=endpoints.listen, connect=endpoints.connect, extra=cli_bus.extra)
        return Settings.from_env(host=args.host, port=args.port, bus=bus, db_path=args.db, web_dir=args.web_dir,
                                 demo=args.demo)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("server", help="run the API and web server",
                            description="Run the CuffGuard server: REST + WebSocket API, web UI, Zenoh bus.")
    add_server_arguments(parser)
    parser.set_defaults(func=run)


#: The interpreter's thread switch interval in the server [s] (Python's default is 5 ms).
SWITCH_INTERVAL_S = 0.001


def tune_interpreter() -> None:
    """A shorter GIL switch interval for the server process. Zenoh calls the device-sample callback
    on its receive thread, and that thread waits for the interpreter lock once per sample; with a
    session thread busy solving, each wait lasted up to the default 5 ms, so at 200 samples per second
    the receive thread fell behind in bursts (arrival gaps of 250–450 ms measured on loopback while
    the sender kept its 5 ms period) and sessions paused for a "lost" device. At 1 ms the waits fit."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from cuffguard.api.app import create_app

    settings = settings_from_args(args)
    tune_interpreter()
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level=args.log_level)
    return 0
