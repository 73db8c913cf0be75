"""`npo history calibrations|runs|plot`: the results of years of use, filtered, as a table, CSV or JSON."""

from __future__ import annotations

import argparse
import contextlib
import csv
import datetime as dt
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from app.cli.arguments import add_db, existing_database
from app.errors import NpoError
from app.storage.connection import StorageError, connect, is_server
from app.storage.history import CalibrationEntry, Period, calibration_history, run_history
from app.storage.journal import Backlog
from app.storage.lab import lab_calibration_history
from app.storage.store import RUN_STATUSES, Store
from drivers.texts import DEFAULT_LANG
from drivers.vocabulary import QUANTITIES, SENSORS

CALIBRATION_COLUMNS = (
    "device",
    "sensor",
    "quantity",
    "run_id",
    "date",
    "operator",
    "station_id",
    "before",
    "before_u",
    "after",
    "after_u",
    "unit",
    "previous",
    "previous_run_id",
    "change",
    "drift",
    "limit",
    "limit_kind",
    "exceeded",
    "held",
)
RUN_COLUMNS = (
    "run_id",
    "procedure",
    "version",
    "device",
    "operator",
    "station_id",
    "status",
    "started",
    "finished",
    "parent_run_id",
)


def _date(text: str) -> dt.date:
    try:
        return dt.date.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a date such as 2026-03-31") from None


def _common(parser: argparse.ArgumentParser, *, formats: bool = True) -> None:
    parser.add_argument("--device", metavar="SN", help="serial number of the device (default: every device)")
    parser.add_argument(
        "--since", type=_date, metavar="DATE", help="from this day (UTC), inclusive (default: the first)"
    )
    parser.add_argument("--until", type=_date, metavar="DATE", help="to this day (UTC), inclusive (default: the last)")
    if formats:
        parser.add_argument(
            "--format", choices=("table", "csv", "json"), default="table", help="table, csv or json (default table)"
        )
    add_db(parser, writes=False)
    parser.add_argument(
        "--journal",
        metavar="FILE",
        help="with --db URL: a station's journal: the calibrations it holds that the server has not got yet are "
        "shown with the server's (held: yes); when the server cannot be reached, the journal's history (with a note)",
    )


def _sensor_filters(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sensor", choices=SENSORS, help=f"one of {', '.join(SENSORS)} (default: every sensor)")
    parser.add_argument("--quantity", choices=QUANTITIES, help="zero (offset) or scale (factor) (default: both)")


def register(commands: argparse._SubParsersAction) -> None:
    history = commands.add_parser("history", help="calibration results and runs over time")
    kinds = history.add_subparsers(dest="history_kind", metavar="calibrations|runs|plot", required=True)

    calibrations = kinds.add_parser("calibrations", help="every calibration result, with the change since the last")
    _sensor_filters(calibrations)
    _common(calibrations)
    calibrations.set_defaults(handler=_calibrations)

    runs = kinds.add_parser("runs", help="the runs, filtered")
    runs.add_argument("--procedure", metavar="NAME", help="procedure id, e.g. stage1_calibration (default: every one)")
    runs.add_argument("--status", choices=RUN_STATUSES, help=f"one of {', '.join(RUN_STATUSES)} (default: any)")
    runs.add_argument("--station", dest="station_id", metavar="NAME", help="the runs of this station")
    _common(runs)
    runs.set_defaults(handler=_runs)

    plot = kinds.add_parser("plot", help="the calibration results in time, as SVG or PNG")
    _sensor_filters(plot)
    _common(plot, formats=False)
    plot.add_argument("--out", required=True, metavar="FILE.svg|png", help="the plot's file: SVG or PNG by its ending")
    plot.add_argument(
        "--lang", choices=("ru", "en"), default=DEFAULT_LANG, help=f"the plot's language (default {DEFAULT_LANG})"
    )
    plot.set_defaults(handler=_plot)


def _journal_of(args: argparse.Namespace) -> tuple[Path | str, Path | None]:
    """The database to read and the ``--journal`` beside it (checked), or None."""
    location = existing_database(args.db)
    if args.journal is None:
        return location, None
    journal = Path(args.journal)
    if not is_server(location):
        raise NpoError(f"--journal {journal} goes with --db postgresql://…, the lab's server")
    if not journal.exists():
        raise NpoError(f"{journal}: no such journal")
    return location, journal


def _server_or_journal(location: Path | str, journal: Path) -> Store | None:
    """The lab's server, None when it cannot be reached (said on stderr: the journal's history then)."""
    try:
        return Store(location)
    except StorageError as error:
        print(
            f"npo: the lab's server cannot be reached ({error}): the history of this station's journal "
            f"{journal} only, not the lab's",
            file=sys.stderr,
        )
        return None


def _open(args: argparse.Namespace) -> Store:
    """The database to read: the lab's server, or with ``--journal`` the station's journal when the
    server cannot be reached, said on stderr; records the journal holds unforwarded are named."""
    location, journal = _journal_of(args)
    if journal is None:
        return Store(location, create=False)
    server = _server_or_journal(location, journal)
    if server is None:
        return Store(journal, create=False)
    with contextlib.closing(connect(journal, create=False)) as conn:
        held = Backlog(conn).count()
    if held:
        print(f"npo: {held} records held in {journal} are not on the server yet (npo sync)", file=sys.stderr)
    return server


def _cell(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _emit(rows: Sequence[dict[str, Any]], columns: Sequence[str], fmt: str) -> None:
    if fmt == "json":
        print(json.dumps([{c: row[c] for c in columns} for row in rows], ensure_ascii=False, indent=1))
        return
    if fmt == "csv":
        writer = csv.writer(sys.stdout, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows([["" if row[c] is None else row[c] for c in columns] for row in rows])
        return
    table = [[_cell(row[c]) for c in columns] for row in rows]
    widths = [max([len(c)] + [len(line[i]) for line in table]) for i, c in enumerate(columns)]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)).rstrip())
    for line in table:
        print("  ".join(cell.ljust(w) for cell, w in zip(line, widths)).rstrip())


def _calibration_entries(args: argparse.Namespace) -> list[CalibrationEntry]:
    """The calibrations the command's filters select; with ``--journal``, the server's and those the
    journal holds that the server has not got yet (`app.storage.lab.lab_calibration_history`)."""
    filters: dict[str, Any] = {
        "device": args.device,
        "sensor": args.sensor,
        "quantity": args.quantity,
        "period": Period.of_dates(args.since, args.until),
    }
    location, journal = _journal_of(args)
    if journal is None:
        with Store(location, create=False) as store:
            return calibration_history(store, **filters)
    with contextlib.ExitStack() as stack:
        server = _server_or_journal(location, journal)
        if server is not None:
            stack.enter_context(server)
        kept = stack.enter_context(Store(journal, create=False))
        entries = lab_calibration_history(server, kept, **filters)
    held = sum(1 for entry in entries if entry.held)
    if held:
        print(
            f"npo: {held} calibrations held in {journal} are not on the server yet (held: yes; npo sync)",
            file=sys.stderr,
        )
    return entries


def _calibrations(args: argparse.Namespace) -> int:
    entries = _calibration_entries(args)
    _emit([e.to_dict() for e in entries], CALIBRATION_COLUMNS, args.format)
    return 0


def _runs(args: argparse.Namespace) -> int:
    with _open(args) as store:
        entries = run_history(
            store,
            device=args.device,
            procedure=args.procedure,
            status=args.status,
            period=Period.of_dates(args.since, args.until),
            station_id=args.station_id,
        )
    _emit([e.__dict__ for e in entries], RUN_COLUMNS, args.format)
    return 0


def _plot(args: argparse.Namespace) -> int:
    from app.figures import save
    from app.reports.budgets import stage1_coverage
    from app.reports.labels import Labels
    from app.reports.plots import trend_figure

    if not args.out.lower().endswith((".svg", ".png")):
        raise NpoError(f"--out {args.out}: the file must end in .svg or .png")
    with _open(args) as store:  # the server's or, without it, the journal's: the coverage is read where they are
        entries = calibration_history(
            store,
            device=args.device,
            sensor=args.sensor,
            quantity=args.quantity,
            period=Period.of_dates(args.since, args.until),
        )
        coverage = stage1_coverage(store, [e.run_id for e in entries])
    figure = trend_figure(entries, Labels(args.lang), coverage)
    if figure is None:
        raise NpoError("no calibration results match: nothing to plot")
    save(figure, args.out)
    print(args.out)
    return 0
