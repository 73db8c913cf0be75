"""The `npo` command: one sub-command module per group, each registering itself on the parser."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from app import __version__
from app.cli import bench, calc, db, demo, history, keys, report, run, serve, sim, study, sync, uncertainty, users
from app.errors import NpoError

COMMAND_MODULES = (calc, run, bench, sim, demo, serve, users, keys, report, history, study, uncertainty, db, sync)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="npo", description="NPO Bench: test executive for the НПО")
    parser.add_argument("--version", action="version", version=f"npo {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        return int(args.handler(args) or 0)
    except NpoError as error:
        print(f"npo: {error}", file=sys.stderr)
        return error.exit_status
    except BrokenPipeError:
        # The reader (`head`, a closed pager) went away: nothing left to say to it.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("npo: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
