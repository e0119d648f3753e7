"""Many simulated angle devices in one process (``python -m cuffguard.bench._fleet --connect EP ID...``).

Each id is a full :class:`~cuffguard.adapters.synthetic.SyntheticAdapter` (liveliness token, ``info``
queryable, scripted shoulder angles) sharing one Zenoh connection, each on its own thread; SIGTERM
stops them all and closes the connection.
"""

from __future__ import annotations

import argparse
import signal
import threading


def main() -> None:
    from cuffguard import adapters
    from cuffguard.adapters.synthetic import SyntheticAdapter, SyntheticConfig
    from cuffguard.bus.connection import BusConfig, open_connection

    adapters.load_builtin()
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--rate-hz", type=float, default=50.0)
    parser.add_argument("ids", nargs="+")
    args = parser.parse_args()
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    with open_connection(BusConfig(connect=(args.connect,))) as session:
        fleet = [SyntheticAdapter(SyntheticConfig(id=i, rate_hz=args.rate_hz), session) for i in args.ids]
        threads = [threading.Thread(target=a.run, args=(stop,), daemon=True) for a in fleet]
        try:
            for a, t in zip(fleet, threads, strict=True):
                a.connect()
                t.start()
            stop.wait()
        finally:
            stop.set()
            for t in threads:
                t.join(2.0)
            for a in fleet:
                a.close()


if __name__ == "__main__":
    main()
