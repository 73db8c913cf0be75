"""The `npo` command: one sub-command module per group, each registering itself on the parser."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from types import FrameType

from app import __version__
from app.engine.controls import Stopped
from app.errors import NpoError

EXIT_TERMINATED = 128 + signal.SIGTERM

COMMAND_MODULES = (
    "calc",
    "run",
    "bench",
    "sim",
    "demo",
    "serve",
    "users",
    "keys",
    "report",
    "history",
    "study",
    "uncertainty",
    "db",
    "sync",
)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """Every command's parser; for ``command`` "sim" only its own, without the imports of all the
    others: the simulator a command starts for itself (`app.simulator`) comes up in a fraction of
    the time (0.3 s against several)."""
    parser = argparse.ArgumentParser(prog="npo", description="NPO Bench: test executive for the НПО")
    parser.add_argument("--version", action="version", version=f"npo {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in ("sim",) if command == "sim" else COMMAND_MODULES:
        importlib.import_module(f"app.cli.{name}").register(commands)
    return parser


@contextlib.contextmanager
def stop_on_sigterm() -> Iterator[None]:
    """While the command runs, SIGTERM stops it gracefully: `Stopped` is raised where the main thread
    is, so a run records its current step as interrupted, is torn down (the platform stopped) and left
    resumable, and its simulator is stopped; the exit status is 143, as for a process SIGTERM killed.
    Another SIGTERM meanwhile does not interrupt that stop. (`npo sim` and the console's server take
    the signal over while they run; the server hands it back here when it has shut down.)"""
    stopping = False

    def stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stopping
        if not stopping:
            stopping = True
            raise Stopped("SIGTERM")

    if threading.current_thread() is not threading.main_thread():
        yield  # a command called from a thread (a test): signals reach only the main thread
        return
    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(words[0] if words else None)
    args = parser.parse_args(words)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        with stop_on_sigterm():
            return int(args.handler(args) or 0)
    except Stopped as stopped:
        print(f"npo: stopped ({stopped})", file=sys.stderr)
        return EXIT_TERMINATED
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
