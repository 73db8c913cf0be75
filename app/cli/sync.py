"""`npo sync`: what a station's journal holds that the lab's server has not got, pushed to it."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.cli.arguments import add_db
from app.errors import NpoError
from app.storage.connection import database_location, is_server
from app.storage.journal import sync


def register(commands: argparse._SubParsersAction) -> None:
    syncing = commands.add_parser("sync", help="forward a station's journal to the lab's server")
    syncing.add_argument("--journal", required=True, metavar="FILE", help="the station's journal")
    add_db(syncing, writes=True)
    syncing.set_defaults(handler=_sync)


def _sync(args: argparse.Namespace) -> int:
    location = database_location(args.db)
    if not is_server(location):
        raise NpoError(f"{location}: npo sync forwards a journal to a lab server: give --db postgresql://…")
    held = sync(Path(args.journal), str(location), print)
    return 1 if held else 0
