"""``cuffguard users create|list|disable|enable|set-password``: accounts in the sqlite store.

Passwords never go on the command line (they would land in shell history and ``ps``): they are read
as one line from stdin with ``--password-stdin``, or asked for twice on a terminal.
"""

from __future__ import annotations

import argparse
import getpass
import json
import sys
from datetime import UTC, datetime
from pathlib import Path

ORDER = 20


def add_parser(sub: argparse._SubParsersAction) -> None:
    from cuffguard.api.settings import Settings

    default_db = Settings().db_path
    parser = sub.add_parser("users", help="manage clinician and admin accounts",
                            description="Create, list, disable accounts and set passwords in the server's database.")
    cmds = parser.add_subparsers(dest="users_command", metavar="ACTION", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--db", type=Path, default=default_db, help=f"sqlite file (default {default_db})")

    p = cmds.add_parser("create", help="create an account")
    p.add_argument("email")
    p.add_argument("--role", choices=["clinician", "admin"], required=True)
    p.add_argument("--name", default="", help="display name")
    p.add_argument("--password-stdin", action="store_true", help="read the password as one line from stdin")
    common(p)
    p.set_defaults(func=_create)

    p = cmds.add_parser("list", help="list accounts")
    p.add_argument("--json", action="store_true", help="JSON instead of a table")
    common(p)
    p.set_defaults(func=_list)

    for name, func, text in (("disable", _disable, "disable an account (ends its sessions)"),
                             ("enable", _enable, "enable a disabled account")):
        p = cmds.add_parser(name, help=text)
        p.add_argument("email")
        common(p)
        p.set_defaults(func=func)

    p = cmds.add_parser("set-password", help="set a new password (ends the account's sessions)")
    p.add_argument("email")
    p.add_argument("--password-stdin", action="store_true", help="read the password as one line from stdin")
    common(p)
    p.set_defaults(func=_set_password)


def read_password(from_stdin: bool) -> str:
    from cuffguard.cli import UsageError
    from cuffguard.store.users import check_password_policy

    if from_stdin:
        line = sys.stdin.readline()
        password = line[:-1] if line.endswith("\n") else line
        password = password.rstrip("\r")
    elif sys.stdin.isatty():
        password = getpass.getpass("password: ")
        if getpass.getpass("again: ") != password:
            raise UsageError("the two passwords differ")
    else:
        raise UsageError("no terminal to ask for the password: pipe it in with --password-stdin")
    check_password_policy(password)
    return password


def _open(args: argparse.Namespace):
    from cuffguard.store.db import Database

    return Database(args.db)


def _find(repo, email: str):
    from cuffguard.cli import UsageError

    user = repo.by_email(email)
    if user is None:
        raise UsageError(f"no user with email {email.strip().lower()}")
    return user


def _create(args: argparse.Namespace) -> int:
    from cuffguard.store.users import UserRepository

    password = read_password(args.password_stdin)
    db = _open(args)
    try:
        user = UserRepository(db).create(args.email, password, role=args.role, display_name=args.name)
    finally:
        db.close()
    print(f"created {user.role} {user.email} (id {user.id}) in {args.db}")
    return 0


def _list(args: argparse.Namespace) -> int:
    from cuffguard.store.users import UserRepository

    db = _open(args)
    try:
        users = UserRepository(db).list()
    finally:
        db.close()
    if args.json:
        print(json.dumps([{**u.public(), "disabled": u.disabled, "created_at": u.created_at} for u in users]))
        return 0
    print(f"{'id':>4}  {'email':<32} {'role':<10} {'state':<9} {'created (UTC)':<17} name")
    for u in users:
        created = datetime.fromtimestamp(u.created_at, UTC).strftime("%Y-%m-%d %H:%M")
        state = "disabled" if u.disabled else "active"
        print(f"{u.id:>4}  {u.email:<32} {u.role:<10} {state:<9} {created:<17} {u.display_name}")
    return 0


def _set_disabled(args: argparse.Namespace, disabled: bool) -> int:
    from cuffguard.store.users import UserRepository

    db = _open(args)
    try:
        repo = UserRepository(db)
        user = repo.set_disabled(_find(repo, args.email).id, disabled)
    finally:
        db.close()
    print(f"{'disabled' if disabled else 'enabled'} {user.email}")
    return 0


def _disable(args: argparse.Namespace) -> int:
    return _set_disabled(args, True)


def _enable(args: argparse.Namespace) -> int:
    return _set_disabled(args, False)


def _set_password(args: argparse.Namespace) -> int:
    from cuffguard.store.users import UserRepository

    password = read_password(args.password_stdin)
    db = _open(args)
    try:
        repo = UserRepository(db)
        user = _find(repo, args.email)
        repo.set_password(user.id, password)
    finally:
        db.close()
    print(f"password set for {user.email}; their sessions have ended")
    return 0
