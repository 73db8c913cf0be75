"""`npo report`: issue the test protocol of one or more runs of a device, or `--verify` an issued file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from app.cli.arguments import add_db, existing_database, run_language
from app.errors import NpoError
from app.storage.connection import is_server
from app.storage.store import Store

if TYPE_CHECKING:
    from app.station import SigningFiles


def register(commands: argparse._SubParsersAction) -> None:
    report = commands.add_parser("report", help="issue the test protocol of runs (HTML, PDF), or verify one")
    report.add_argument(
        "run_ids",
        type=int,
        nargs="*",
        metavar="RUN_ID",
        help="stage runs of one device, or a campaign run standing for its stages",
    )
    report.add_argument(
        "--format", choices=("html", "pdf", "both"), default="both", help="html, pdf or both (default both)"
    )
    report.add_argument(
        "--lang", choices=("ru", "en"), action="append", help="language (repeat for both; default: ru and en)"
    )
    report.add_argument("--out", default=".", metavar="DIR", help="where the files go (default: here)")
    report.add_argument(
        "--study",
        metavar="FILE.json",
        help="add the εN accuracy study saved by `npo study eps-n --out DIR` (DIR/study.json) "
        "at the end of the results",
    )
    report.add_argument("--by", metavar="NAME", help="who issues the protocol, for the record (default: the OS user)")
    report.add_argument(
        "--station",
        metavar="FILE",
        help="the station file whose signing: section names the laboratory's key and certificate "
        "(default: $NPO_SIGNING_KEY and $NPO_SIGNING_CERT; neither: issued unsigned)",
    )
    report.add_argument(
        "--verify",
        metavar="FILE",
        help="check that FILE is a file of record and that its signature holds; exit status 1 if not",
    )
    report.add_argument(
        "--certificate",
        metavar="FILE",
        help="with --verify: trust this certificate (default: the station's, $NPO_SIGNING_CERT, else the one "
        "recorded at issue)",
    )
    report.add_argument(
        "--journal",
        metavar="FILE",
        help="with --db URL: a station's journal, and RUN_IDs are its own (as npo run printed them): the protocol "
        "is issued from the server once the server holds every record of the runs (the journal is forwarded "
        "first), else written from the journal marked provisional, with no number",
    )
    add_db(report, writes=False)
    report.set_defaults(handler=_report)


def _signing_files(station: str | None) -> SigningFiles | None:
    """The station file's signing: section, when a station file is given."""
    if station is None:
        return None
    from app.station import load_station

    return load_station(station).signing


def _verify(store: Store, args: argparse.Namespace) -> int:
    from app.reports.signing import trusted_certificate
    from app.reports.verification import verify

    if args.run_ids or args.study:
        raise NpoError("--verify FILE takes no run ids and no --study")
    configured = trusted_certificate(Path(args.certificate) if args.certificate else None, _signing_files(args.station))
    print(verify(store, Path(args.verify), configured).report())
    return 0


def _from_journal(args: argparse.Namespace) -> int:
    """``--journal``: issued from the server, or provisional from the journal (app.reports.journaled)."""
    from app.reports.journaled import protocols_of_journal
    from app.reports.signing import configured_signer

    location = existing_database(args.db)
    if not is_server(location):
        raise NpoError(f"--journal {args.journal} goes with --db postgresql://…, the lab's server")
    if args.verify or args.certificate:
        raise NpoError("--verify checks a file of record against the server: give it without --journal")
    if not args.run_ids:
        raise NpoError("give the run ids of the protocol (the journal's, as npo run printed them)")
    study = None
    if args.study:
        from app.study.export import load_study

        study = load_study(args.study)
    made = protocols_of_journal(
        Path(args.journal),
        str(location),
        args.run_ids,
        args.out,
        _langs(args),
        _formats(args),
        study=study,
        signer=configured_signer(_signing_files(args.station)),
        issued_by=args.by,
    )
    if made.provisional_because is not None:
        print(f"npo: {made.provisional_because}: the protocol is provisional, from the journal", file=sys.stderr)
    for item in made.written:
        print(item.describe())
    return 0


def _formats(args: argparse.Namespace) -> tuple[str, ...]:
    return ("html", "pdf") if args.format == "both" else (args.format,)


def _langs(args: argparse.Namespace) -> tuple[str, ...]:
    return tuple(dict.fromkeys(args.lang)) if args.lang else ("ru", "en")


def _report(args: argparse.Namespace) -> int:
    if args.journal:
        return _from_journal(args)
    with Store(existing_database(args.db), create=False) as store:
        if args.verify:
            return _verify(store, args)
        if args.certificate:
            raise NpoError("--certificate goes with --verify FILE")
        if not args.run_ids:
            raise NpoError("give the run ids of the protocol, or --verify FILE")
        # The renderers (WeasyPrint, matplotlib) take a second to import: only this command pays for them.
        from app.reports import issue_protocols
        from app.reports.signing import configured_signer

        signer = configured_signer(_signing_files(args.station))
        study = None
        if args.study:
            from app.study.export import load_study

            study = load_study(args.study)
        issued = issue_protocols(
            store, args.run_ids, args.out, _langs(args), _formats(args), study=study, signer=signer, issued_by=args.by
        )
        terminal = args.lang[0] if args.lang else run_language(None)  # the first protocol's, else the default
        for item in issued:
            print(item.describe(terminal))
    return 0
