"""A Zenoh router for tests where ``zenohd`` is not installed: the same engine, from zenoh-python.

    python tests/reliability/zenoh_router.py --listen tcp/127.0.0.1:7447 [--config router.json5]

Runs until SIGTERM/SIGINT, then closes its session. ``--config`` is a zenoh JSON5 file (the same file
``zenohd -c`` takes); ``--listen`` replaces the file's listen endpoints. Prints ``ready`` once listening.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading

import zenoh


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--listen", action="append", required=True)
    parser.add_argument("--config", default=None)
    args = parser.parse_args()
    config = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
    config.insert_json5("mode", '"router"')
    config.insert_json5("listen/endpoints", json.dumps(args.listen))
    config.insert_json5("scouting/multicast/enabled", "false")
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(config):
        print("ready", flush=True)
        stop.wait()


if __name__ == "__main__":
    main()
