"""Argument types the commands share, so a bad value gets the same clear message everywhere."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from app.errors import NpoError
from app.storage.connection import database_location, is_server
from app.storage.journal import default_journal
from drivers.texts import DEFAULT_LANG


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def finite_number(option: str, text: str) -> float:
    """An option's value as a finite number, refused in one line (no usage dump) when it is not one."""
    try:
        value = float(text)
    except ValueError:
        raise NpoError(f"{option} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise NpoError(f"{option} {text} is not a finite number")
    return value


DB_HELP = (
    "results database: a SQLite file, or a lab server's postgresql://USER@HOST/DATABASE URL "
    "(default: $NPO_DB or ./npo.sqlite)"
)


def add_db(parser: argparse.ArgumentParser, *, writes: bool) -> None:
    """``--db FILE|URL``: a command that writes may create a SQLite file (and says so); one that only
    reads refuses one that is not there."""
    parser.add_argument(
        "--db",
        metavar="FILE|URL",
        help=DB_HELP
        + (
            "; a file is created, and said so, when it does not exist"
            if writes
            else "; it must exist: this command only reads it"
        ),
    )


def add_station_id(parser: argparse.ArgumentParser) -> None:
    """``--station-id NAME``: the bench's name in a laboratory, where its station file names none."""
    parser.add_argument(
        "--station-id",
        metavar="NAME",
        help="the station's name, recorded with every run, where the station file has no station_id "
        "(a simulator's): two simulated benches are two stations",
    )


def add_journal(parser: argparse.ArgumentParser) -> None:
    """``--journal FILE``: where a station writing to a lab server commits its results first."""
    parser.add_argument(
        "--journal",
        metavar="FILE",
        help="with --db URL: the station's journal, where results are committed first and held while the "
        "server cannot be reached (default: npo-journal-STATION_ID.sqlite beside the station file)",
    )


def journal_of(args: argparse.Namespace, station_source: str, station_id: str) -> Path:
    """``--journal``, else the station's default journal (`npo run`, `npo resume`, `npo serve`)."""
    return Path(args.journal) if args.journal else default_journal(station_source, station_id, args.sim)


LANG_HELP = "ru or en (default: the station's lang, else ru)"


def existing_database(cli_value: str | None) -> Path | str:
    """The database a reading command reads: a file that is not there is refused, so a mistyped path
    is not answered with the emptiness of a new database."""
    location = database_location(cli_value)
    if not is_server(location) and not Path(location).exists():
        raise NpoError(
            f"{location}: no such results database (give --db FILE or set NPO_DB; npo demo writes demo-output/npo.sqlite)"
        )
    return location


def database_to_write(cli_value: str | None) -> Path | str:
    """The database a writing command writes, a file created by it when missing: the command says so."""
    location = database_location(cli_value)
    if not is_server(location) and not Path(location).exists():
        print(f"npo: creating the results database {location}", file=sys.stderr)
    return location


def run_language(cli_value: str | None, station_lang: str | None = None) -> str:
    """One default for every command: ``--lang``, else the station's ``lang``, else Russian."""
    return cli_value or station_lang or DEFAULT_LANG
