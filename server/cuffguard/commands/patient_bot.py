"""``cuffguard patient-bot``: a simulated patient that plays a session through its play link.

It joins ``WS /api/v1/play/{token}`` like a browser tab and plays with the simulated player of
``simulate`` (:class:`cuffguard.game.players.ControllerPlayer`), seeing only what a patient sees: the
board layers it has been shown, its dot, the enemy and the bonus. In a laptop session it moves the
pointer and presses the layer keys; in a robot (or camera) session it sends pose intents, which the
server forwards to the device's ``input`` key (``kuka-sim --patient input`` drives its virtual patient
with them). It rates its exertion 0–10 whenever prompted and prints a JSON summary at the end
(exit 0 when the session ended, 1 if the connection was lost first, 2 for a bad link).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

ORDER = 60


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("patient-bot", help="a simulated patient playing a session through its join link",
                       description="Join a session's play socket and play it like a patient until it ends.")
    p.add_argument("--server", required=True, help="server base URL, e.g. http://127.0.0.1:8000")
    p.add_argument("--token", required=True, help="the token of the join link (POST /sessions/{id}/join)")
    p.add_argument("--seed", type=int, default=0, help="seed of the player's choices and ratings")
    p.add_argument("--timeout-s", type=float, default=3600.0, help="give up after this long [s]")
    p.set_defaults(func=run)


def play_url(server: str, token: str) -> str:
    from cuffguard.cli import UsageError

    base = server.rstrip("/")
    if base.startswith("https://"):
        return "wss://" + base[len("https://"):] + f"/api/v1/play/{token}"
    if base.startswith("http://"):
        return "ws://" + base[len("http://"):] + f"/api/v1/play/{token}"
    raise UsageError(f"--server must start with http:// or https://, got {server!r}")


def run(args: argparse.Namespace) -> int:
    from websockets.exceptions import ConnectionClosed, InvalidStatus
    from websockets.sync.client import connect

    from cuffguard.game.remote_player import RemotePlayer

    url = play_url(args.server, args.token)
    bot = RemotePlayer(args.seed)
    t0 = time.monotonic()
    refused = None
    try:
        with connect(url, open_timeout=10, max_size=2**22) as ws:
            print(f"patient-bot: joined {url.split('/play/')[0]}/play/…", file=sys.stderr, flush=True)
            while time.monotonic() - t0 < args.timeout_s and not bot.ended:
                try:
                    raw = ws.recv(timeout=5.0)
                except TimeoutError:
                    continue
                except ConnectionClosed as closed:  # messages sent before the close were read already
                    code = closed.rcvd.code if closed.rcvd else None
                    refused = code if code in (4401, 4404) else None
                    break
                for reply in bot.handle(json.loads(raw)):
                    try:
                        ws.send(json.dumps(reply))
                    except ConnectionClosed:  # the game just ended: read what is left (the end message)
                        break
    except (InvalidStatus, OSError) as exc:
        print(f"cuffguard patient-bot: error: cannot connect to {url}: {exc}", file=sys.stderr)
        return 1
    if refused is not None:
        print(f"cuffguard patient-bot: error: the link was refused (close code {refused})", file=sys.stderr)
        return 2
    summary = bot.summary()
    summary["wall_s"] = round(time.monotonic() - t0, 2)
    print(json.dumps(summary))
    return 0 if bot.ended else 1
