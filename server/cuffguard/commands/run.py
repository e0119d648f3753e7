"""``cuffguard run``: the main job — server, embedded Zenoh endpoint and one simulated device."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time

ORDER = 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    from cuffguard import adapters
    from cuffguard.commands.server import add_server_arguments

    adapters.load_builtin()
    parser = sub.add_parser("run", help="run everything: server, embedded Zenoh, a simulated device",
                            description="Start the server (embedded Zenoh endpoint) and one simulated device, "
                                        "print the URLs, stop cleanly on Ctrl-C.")
    add_server_arguments(parser)
    default_device = "kuka-sim" if "kuka-sim" in adapters.names() else "synthetic"
    parser.add_argument("--device", choices=[n for n in adapters.names() if n != "fake"], default=default_device,
                        help=f"simulated device adapter to start (default {default_device})")
    parser.add_argument("--device-id", default="sim-1", help="id of the simulated device (default sim-1)")
    parser.add_argument("--no-demo", dest="demo", action="store_const", const=False,
                        help="no demo account or patient (demo mode is on by default for `run`)")
    parser.set_defaults(func=run)


def _start_device(args: argparse.Namespace, endpoint: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "cuffguard.cli", "adapter", args.device, "--id", args.device_id,
           "--connect", endpoint]
    from cuffguard.commands._children import start_child

    return start_child(cmd)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from cuffguard.api.app import create_app
    from cuffguard.commands._children import stop_all
    from cuffguard.commands.server import settings_from_args, tune_interpreter

    if args.demo is None and "CUFFGUARD_DEMO" not in os.environ:
        args.demo = True  # `run` is the try-it-out command: demo mode unless --no-demo / CUFFGUARD_DEMO=0
    settings = settings_from_args(args)
    tune_interpreter()
    demo_lines = demo_login_lines(settings.db_path) if settings.demo else []
    endpoint = (settings.bus.listen or settings.bus.connect)[0]
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host=settings.host, port=settings.port,
                                           log_level=args.log_level))
    children: list[subprocess.Popen] = []

    def when_started() -> None:
        while not server.started and not server.should_exit:
            time.sleep(0.05)
        if server.should_exit:
            return
        children.append(_start_device(args, endpoint))
        base = f"http://{settings.host}:{settings.port}"
        print("\nCuffGuard is running\n"
              f"  dashboard   {base}/\n"
              f"  API docs    {base}/docs\n"
              f"  devices     {base}/api/v1/devices\n"
              f"  zenoh       {endpoint}\n"
              f"  device      {args.device} '{args.device_id}'\n"
              f"  database    {settings.db_path}\n"
              + "".join(f"  {line}\n" for line in demo_lines) +
              "Press Ctrl-C to stop.\n", flush=True)

    threading.Thread(target=when_started, daemon=True).start()
    try:
        server.run()
    finally:
        stop_all(children)
    return 0


DEMO_EMAIL = "demo@cuffguard.local"
DEMO_PATIENT_CODE = "DEMO-001"
DEMO_PATIENT: dict[str, object] = {
    "code": DEMO_PATIENT_CODE, "display_name": "Demo patient", "side": "right", "sex": "male", "mass_kg": 75.0,
    "upper_arm_m": 0.30, "forearm_m": 0.27, "hand_m": 0.19, "tmax_nm": None,
    "notes": "made by `cuffguard run` for trying things out"}


def ensure_demo(db) -> tuple[str, str | None] | None:
    """On a database without accounts, create the demo clinician (random password) and a demo patient
    shared with them. Returns (email, password) the first time, (email, None) when the demo account
    already exists, None when the database has other accounts only."""
    import secrets

    from cuffguard.store.patients import PatientRepository
    from cuffguard.store.users import UserRepository

    users = UserRepository(db)
    if users.by_email(DEMO_EMAIL) is not None:
        return DEMO_EMAIL, None
    if users.count() > 0:
        return None
    password = secrets.token_urlsafe(12)  # 16 characters, ~96 bits
    user = users.create(DEMO_EMAIL, password, role="clinician", display_name="Demo clinician")
    patients = PatientRepository(db)
    if patients.by_code(DEMO_PATIENT_CODE) is None:
        patients.create(user.id, DEMO_PATIENT)
    return DEMO_EMAIL, password


def demo_login_lines(db_path) -> list[str]:
    from cuffguard.store.db import Database

    db = Database(db_path)
    try:
        demo = ensure_demo(db)
    finally:
        db.close()
    if demo is None:
        return []
    email, password = demo
    if password is not None:
        return [f"sign in     {email}  password {password}",
                "            (shown this once: it is stored hashed only)"]
    return [f"sign in     {email}  (the password was shown at first start; to set a new one:",
            f"            cuffguard users set-password {email} --password-stdin --db {db_path})"]
