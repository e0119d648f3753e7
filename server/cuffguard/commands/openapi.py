"""``cuffguard openapi [--out PATH] [--check]``: write (or check) the API's OpenAPI document.

The document is built from the app without starting a server (no Zenoh, no database). By default it
goes to ``shared/openapi.json``, the committed snapshot the web app's REST types are generated from
(``npm run gen`` in web/ after refreshing it); ``--out -`` prints it instead.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ORDER = 80


def add_parser(sub: argparse._SubParsersAction) -> None:
    from cuffguard.api.openapi_doc import SNAPSHOT

    parser = sub.add_parser("openapi", help="export the API's OpenAPI document (shared/openapi.json)",
                            description="Write the OpenAPI document of /api/v1, built from the app without "
                                        "starting it, as sorted, indented JSON.")
    parser.add_argument("--out", default=str(SNAPSHOT),
                        help=f"file to write, or - for stdout (default {SNAPSHOT})")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 when the file differs from the app's document")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cuffguard.api.openapi_doc import openapi_text
    from cuffguard.cli import UsageError

    text = openapi_text()
    if args.out == "-":
        if args.check:
            raise UsageError("--check needs a file to compare (--out PATH)")
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    if args.check:
        current = out.read_text(encoding="utf-8") if out.is_file() else None
        if current != text:
            print(f"{out} is stale: run `cuffguard openapi --out {out}`, then `npm run gen` in web/",
                  file=sys.stderr)
            return 1
        print(f"{out} is up to date")
        return 0
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")
    return 0
