"""The `gcs` command line: parse, call, print.

Each group of commands lives in its own module with a `register(subparsers)` function, so that
the parser is assembled here without this file knowing what any command does.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from gcs.errors import GcsError

# Modules that add sub-commands; each exposes register(subparsers).
COMMAND_MODULES = (
    "sitl.cli",
    "gcs.commands.transfer",
    "gcs.commands.plan",
    "gcs.commands.export",
    "gcs.commands.fly",
    "gcs.commands.signing",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcs",
        description="Plan optimal UAV missions, upload them safely over MAVLink and re-plan live.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except GcsError as exc:
        print(f"gcs {args.command}: {exc}", file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print(f"gcs {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
