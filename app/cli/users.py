"""`npo users`: the accounts operators sign in to the console with (`npo serve` off loopback).

    npo users add ivanov                 # asks for the password twice
    printf 'secret-pass\n' | npo users add ivanov --db results.sqlite     # a script: from stdin
    npo users passwd ivanov | npo users remove ivanov | npo users list

Passwords are kept as salted scrypt hashes in the results database, never as text.
"""

from __future__ import annotations

import argparse
import getpass
import json
import sys

from app.cli.arguments import add_db, database_to_write, existing_database
from app.errors import NpoError
from app.storage.connection import database_location
from app.web.accounts import Accounts, check_password


def register(commands: argparse._SubParsersAction) -> None:
    users = commands.add_parser("users", help="the console's user accounts")
    kinds = users.add_subparsers(dest="users_kind", metavar="add|passwd|remove|list", required=True)
    for name, text, handler in (
        ("add", "a new account (asks for its password)", _add),
        ("passwd", "set an account's password", _passwd),
        ("remove", "delete an account", _remove),
    ):
        command = kinds.add_parser(name, help=text)
        command.add_argument("name", help="the user name (letters, digits, '.', '_', '-')")
        add_db(command, writes=name == "add")
        command.set_defaults(handler=handler)
    listing = kinds.add_parser("list", help="the accounts")
    add_db(listing, writes=False)
    listing.add_argument("--json", action="store_true", help="print JSON instead of a table")
    listing.set_defaults(handler=_list)


def read_password(name: str) -> str:
    """Twice at a terminal; from a pipe, the first line (a second line, if given, must repeat it)."""
    if sys.stdin.isatty():
        first = getpass.getpass(f"password for {name}: ")
        check_password(first)
        if getpass.getpass("again: ") != first:
            raise NpoError("the two passwords differ")
        return first
    lines = sys.stdin.read().splitlines()
    if not lines or not lines[0]:
        raise NpoError("no password on standard input (give it on the first line)")
    if len(lines) > 1 and lines[1] and lines[1] != lines[0]:
        raise NpoError("the two passwords on standard input differ")
    return check_password(lines[0])


def _add(args: argparse.Namespace) -> int:
    with Accounts(database_to_write(args.db)) as accounts:
        if accounts.exists(args.name):
            raise NpoError(f"there is already a user {args.name!r}")
        accounts.add_user(args.name, read_password(args.name))
    print(f"user {args.name} added to {database_location(args.db)}")
    return 0


def _passwd(args: argparse.Namespace) -> int:
    with Accounts(existing_database(args.db)) as accounts:
        if not accounts.exists(args.name):
            raise NpoError(f"there is no user {args.name!r}")
        accounts.set_password(args.name, read_password(args.name))
    print(f"password of {args.name} changed")
    return 0


def _remove(args: argparse.Namespace) -> int:
    with Accounts(existing_database(args.db)) as accounts:
        accounts.remove_user(args.name)
    print(f"user {args.name} removed")
    return 0


def _list(args: argparse.Namespace) -> int:
    with Accounts(existing_database(args.db)) as accounts:
        users = accounts.users()
    if args.json:
        print(json.dumps(users, ensure_ascii=False, indent=1))
    else:
        for user in users:
            print(f"{user['name']:<24} created {user['created']}, password set {user['password_set']}")
    return 0
