"""`npo db upgrade`: apply the schema's migrations to a results database (a lab server's above all).

A SQLite file is migrated whenever it is opened; a server is migrated only by this command, under the
administrator's role: the stations' role may not create tables (docs/lab-server.md).
"""

from __future__ import annotations

import argparse

from app.cli.arguments import add_db, existing_database
from app.storage.connection import shown, upgrade


def register(commands: argparse._SubParsersAction) -> None:
    db = commands.add_parser("db", help="the results database's schema")
    actions = db.add_subparsers(dest="db_command", metavar="ACTION", required=True)
    upgrading = actions.add_parser("upgrade", help="apply the migrations the database lacks")
    add_db(upgrading, writes=False)
    upgrading.set_defaults(handler=_upgrade)


def _upgrade(args: argparse.Namespace) -> int:
    location = existing_database(args.db)
    before, after = upgrade(location)
    if before == after:
        print(f"{shown(location)}: schema version {after}, up to date")
    else:
        print(f"{shown(location)}: schema version {before} → {after}")
    return 0
