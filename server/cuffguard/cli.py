"""The ``cuffguard`` command line.

Each subcommand lives in its own module in :mod:`cuffguard.commands` and exposes ``NAME``, ``HELP``
and ``add_parser(subparsers)``; the parser it adds sets ``func`` to the callable that runs it. Only
modules that exist are listed, so ``--help`` shows working commands only.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from cuffguard import __version__, commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cuffguard", description="Fatigue-adaptive shoulder rehabilitation.")
    parser.add_argument("--version", action="version", version=f"cuffguard {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = []
    for info in pkgutil.iter_modules(commands.__path__):
        if info.name.startswith("_"):
            continue
        modules.append(importlib.import_module(f"cuffguard.commands.{info.name}"))
    for module in sorted(modules, key=lambda m: m.ORDER if hasattr(m, "ORDER") else 50):
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        result = args.func(args)
    except KeyboardInterrupt:
        return 130
    except (UsageError, ValueError) as exc:
        # The core raises ValueError for bad input (NaN angles, out-of-range targets...): one clear line.
        print(f"cuffguard {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0
    return int(result or 0)


class UsageError(Exception):
    """Bad input from the command line: printed as one clear line, exit code 2."""


if __name__ == "__main__":
    # `python -m cuffguard.cli`: run the imported module's main, so that the UsageError that commands
    # import from cuffguard.cli is the class caught above (not a second copy in __main__).
    from cuffguard.cli import main as _main

    sys.exit(_main())
