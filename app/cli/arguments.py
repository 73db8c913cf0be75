"""Argument types the commands share, so a bad value gets the same clear message everywhere."""

from __future__ import annotations

import argparse
import math

from app.errors import NpoError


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


def add_db(parser: argparse.ArgumentParser) -> None:
    """``--db FILE|URL``, the same for every command that reads or writes results."""
    parser.add_argument("--db", metavar="FILE|URL", help=DB_HELP)


def add_station_id(parser: argparse.ArgumentParser) -> None:
    """``--station-id NAME``: the bench's name in a laboratory, where its station file names none."""
    parser.add_argument(
        "--station-id",
        metavar="NAME",
        help="the station's name, recorded with every run, where the station file has no station_id "
        "(a simulator's): two simulated benches are two stations",
    )
