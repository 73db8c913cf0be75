"""`npo validate`, `npo run`, `npo resume`, `npo runs list|show`: the guided run in a terminal."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from app.calibration_chain import CalibrationRefused
from app.cli.arguments import (
    LANG_HELP,
    add_db,
    add_journal,
    add_station_id,
    database_to_write,
    existing_database,
    journal_of,
    run_language,
)
from app.cli.progress import TerminalProgress
from app.cli.tables import print_table, table_lines
from app.errors import NpoError
from app.procedures.model import Procedure
from app.procedures.naming import step_name, untitled
from app.procedures.parameters import ParameterError, override_value
from app.procedures.shipped import procedure_path
from app.reports.sections.registry import load_reported
from app.session import Bench, Session, resumable, trims
from app.simulator import simulated_operator, simulator_process
from app.station import load_station, named
from app.storage.connection import is_server, shown
from app.storage.journal import JournaledStore, lab_station_id, station_store
from app.storage.store import Store, count_states
from drivers.operator import TerminalOperator
from drivers.texts import limits, number, quantity, render, term, text


def _add_bench(parser: argparse.ArgumentParser, required: bool) -> None:
    where = parser.add_mutually_exclusive_group(required=required)
    where.add_argument("--station", metavar="FILE", help="the station file of the bench")
    where.add_argument("--sim", action="store_true", help="run against the simulator, started here")
    parser.add_argument(
        "--operator-sim", action="store_true", help="with --sim: a simulated operator answers every prompt"
    )
    parser.add_argument(
        "--lang", choices=("ru", "en"), help=f"the language of the run: its prompts and its record; {LANG_HELP}"
    )
    parser.add_argument("--seed", type=int, default=1, help="with --sim: the simulator's seed (default 1)")
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument(
        "--step",
        type=float,
        metavar="S",
        help="with --sim: the simulator's stepped clock, each request to the bench S simulated seconds (default: "
        "the simulator's own step); a smaller step makes a series take longer in real time, not read otherwise",
    )
    clock.add_argument(
        "--time-scale",
        type=float,
        metavar="X",
        help="with --sim: the simulator on the wall clock, X simulated seconds a second (default: its stepped "
        "clock, on which a seed repeats its results; the wall clock is for timing something against a running "
        "series)",
    )
    add_station_id(parser)
    add_journal(parser)


def register(commands: argparse._SubParsersAction) -> None:
    validate = commands.add_parser("validate", help="check procedure files without running them")
    validate.add_argument(
        "files", nargs="+", metavar="FILE", help="a procedure file, or the name of a shipped one (stage1_calibration)"
    )
    validate.set_defaults(handler=_validate)

    run = commands.add_parser("run", help="run a procedure step by step")
    run.add_argument("procedure", help="a procedure file, or the name of a shipped one")
    _add_bench(run, required=True)
    run.add_argument("--device", required=True, metavar="SN", help="serial number of the device under test")
    run.add_argument("--operator", required=True, metavar="NAME", help="who runs the test")
    run.add_argument(
        "--param",
        "--set",
        dest="param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a procedure parameter: a number or a list of numbers, e.g. --param turns=3, --set speeds_dps=[3, 6]",
    )
    run.add_argument(
        "--calibration-override",
        metavar="REASON",
        help="start although the device has no stage-1 calibration the rules accept (none, or too old): "
        "the written reason is recorded with the run and printed in its protocol",
    )
    run.add_argument("--quiet", action="store_true", help="print only the summary")
    add_db(run, writes=True)
    run.set_defaults(handler=_run)

    resume = commands.add_parser("resume", help="continue an interrupted run from its first unfinished step")
    resume.add_argument("run_id", type=int, metavar="RUN_ID", help="the interrupted run (npo runs list shows them)")
    _add_bench(resume, required=True)
    resume.add_argument("--quiet", action="store_true", help="print only the summary")
    add_db(resume, writes=False)
    resume.set_defaults(handler=_resume)

    runs = commands.add_parser("runs", help="the runs stored in the database")
    kinds = runs.add_subparsers(dest="runs_kind", metavar="list|show", required=True)
    listing = kinds.add_parser("list", help="every run, oldest first")
    add_db(listing, writes=False)
    listing.add_argument("--json", action="store_true", help="print JSON instead of a table")
    listing.add_argument("--station", dest="station_id", metavar="NAME", help="only the runs of this station")
    listing.set_defaults(handler=_runs_list)
    show = kinds.add_parser("show", help="one run with its steps and measurements")
    show.add_argument("run_id", type=int, metavar="RUN_ID", help="the run (npo runs list shows them)")
    add_db(show, writes=False)
    show.add_argument("--json", action="store_true", help="print JSON instead of text")
    show.set_defaults(handler=_runs_show)


def _validate(args: argparse.Namespace) -> int:
    status = 0
    for name in args.files:
        try:
            procedure = load_reported(procedure_path(name))
        except NpoError as error:
            print(str(error), file=sys.stderr)
            status = 2
            continue
        count = sum(1 for _ in procedure.walk())
        print(f"{procedure.source}: ok — {procedure.id} {procedure.version}, {count} steps")
        for step in untitled(procedure):
            shown = " / ".join(dict.fromkeys(step_name(step, lang) for lang in ("ru", "en")))
            print(
                f"warning: {step.where}: '{step.id}' has no title in both languages: shown as {shown}", file=sys.stderr
            )
    return status


def _overrides(pairs: list[str], procedure: Procedure) -> dict[str, Any]:
    overrides = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name:
            raise NpoError(f"--param {pair!r}: write NAME=VALUE")
        try:
            overrides[name] = override_value(procedure, name, text)
        except ParameterError as error:
            raise NpoError(f"--param {error}") from None
    return overrides


@contextlib.contextmanager
def bench_for(args: argparse.Namespace, procedure: Procedure) -> Iterator[Bench]:
    """The station's bench, or a simulator started for this command and stopped after it.

    The simulated device comes as delivered (untrimmed) to a procedure that trims it (stage 1, the
    campaign) and as calibrated to one that does not (stage 2 or 3 on their own). `--operator-sim`
    works with `--sim` and with a station file that `npo sim` wrote.
    """
    with contextlib.ExitStack() as stack:
        if args.sim:
            station_file = stack.enter_context(
                simulator_process(
                    seed=args.seed,
                    trimmed=not trims(procedure),
                    lang=run_language(args.lang),
                    time_scale=args.time_scale,
                    step_s=args.step,
                )
            )
        else:
            station_file = Path(args.station)
        station = named(load_station(station_file), args.station_id)
        lang = run_language(args.lang, station.site.lang)
        operator = simulated_operator(station, lang) if args.operator_sim else TerminalOperator(lang=lang)
        bench = Bench(station, operator, lang)
        stack.callback(bench.close)
        yield bench


def progress_of(args: argparse.Namespace, bench: Bench) -> TerminalProgress:
    """The run's progress on the terminal the operator answers at (one line state for both)."""
    line = bench.operator.line if isinstance(bench.operator, TerminalOperator) else None
    return TerminalProgress(quiet=args.quiet, lang=bench.lang, line=line)


def _summary(store: Store, run_id: int) -> None:
    """What the run came to, in its language."""
    info = store.show_run(run_id)
    lang = info["lang"]
    final = store.final_states(run_id)
    counts = count_states(final.values())
    status = term("status", info["status"], lang)
    print(
        text(
            "terminal.summary",
            lang,
            run_id=run_id,
            procedure=info["procedure"],
            version=info["procedure_version"],
            device=info["device"],
            status=status,
        )
    )
    shown_counts = ", ".join(f"{term('status', state, lang)}: {n}" for state, n in sorted(counts.items()))
    print(text("terminal.steps", lang, counts=shown_counts))
    failed = [path for path, state in final.items() if state in ("failed", "error")]
    if failed:
        print(text("terminal.not_passed", lang, paths=", ".join(failed[:10]) + (" …" if len(failed) > 10 else "")))
    conditional = [m["step_path"] for m in info["measurements"] if m["verdict"] == "conditional"]
    if conditional:
        listed = ", ".join(conditional[:10]) + (" …" if len(conditional) > 10 else "")
        print("  " + text("summary.conditional", lang, count=len(conditional), steps=listed))
    db = shown(store.path)
    print(text("terminal.results", lang, db=db, command=f"npo runs show {run_id} --db {db}"))
    if isinstance(store, JournaledStore):
        on_server = store.server_run_id(run_id)
        server = shown(store.server)
        print(
            text("terminal.on_server", lang, server=server, run=on_server)
            if on_server is not None
            else text("terminal.held", lang, server=server, command="npo sync")
        )
        command = f"npo report {run_id} --journal {store.path} --db {server}"
        print(text("terminal.protocol_of_journal", lang, command=command))


def results_store(args: argparse.Namespace, *, writes: bool) -> Store:
    """The results database; a lab server's through the station's journal (store and forward). A file
    that is not there is created, and said so, by a command that ``writes`` (a run), refused by one
    that continues what it holds (a resume)."""
    location = database_to_write(args.db) if writes else existing_database(args.db)
    if not is_server(location):
        return Store(location)
    station = named(load_station(args.station), args.station_id) if args.station else None
    station_id = lab_station_id(station.station_id if station is not None else args.station_id)
    return station_store(location, station_id, journal_of(args, station.source if station else "", station_id), _say)


def _say(message: str) -> None:
    print(f"npo: {message}", file=sys.stderr, flush=True)


def _exit_status(status: str) -> int:
    return 0 if status == "passed" else 1


def _run(args: argparse.Namespace) -> int:
    procedure = load_reported(procedure_path(args.procedure))
    overrides = _overrides(args.param, procedure)
    with results_store(args, writes=True) as store, bench_for(args, procedure) as bench:
        session = Session(
            store, bench, listener=progress_of(args, bench), calibration_override=args.calibration_override
        )
        try:
            run_id = session.start(procedure, args.device, args.operator, overrides)
        except CalibrationRefused as refused:
            raise NpoError(render(refused.said, bench.lang)) from None
        shown_start = {"procedure": procedure.id, "version": procedure.version, "device": args.device}
        print(text("terminal.started", bench.lang, run_id=run_id, **shown_start))
        result = session.run(procedure, run_id)
        _summary(store, run_id)
    return _exit_status(result.status)


def _resume(args: argparse.Namespace) -> int:
    with results_store(args, writes=False) as store:
        procedure = resumable(store, args.run_id)
        with bench_for(args, procedure) as bench:
            session = Session(store, bench, listener=progress_of(args, bench))
            procedure = session.resume(args.run_id)
            print(
                text(
                    "terminal.resumed",
                    bench.lang,
                    run_id=args.run_id,
                    procedure=procedure.id,
                    version=procedure.version,
                )
            )
            result = session.run(procedure, args.run_id)
            _summary(store, args.run_id)
    return _exit_status(result.status)


def _runs_list(args: argparse.Namespace) -> int:
    with Store(existing_database(args.db)) as store:
        runs = store.list_runs(station_id=args.station_id)
    if args.json:
        columns = ("run_id", "procedure", "device", "operator", "status", "started", "finished", "station_id")
        print(
            json.dumps(
                [{k: r[k] for k in columns} for r in runs],
                ensure_ascii=False,
                indent=1,
            )
        )
        return 0
    columns = ("run", "procedure", "device", "operator", "station", "status", "started", "finished")
    rows = [
        [
            str(r["run_id"]),
            r["procedure"],
            r["device"],
            r["operator"],
            r["station_id"] or "—",
            r["status"],
            r["started"],
            r["finished"] or "—",
        ]
        for r in runs
    ]
    print_table(columns, rows, right=(0,))
    return 0


def _runs_show(args: argparse.Namespace) -> int:
    with Store(existing_database(args.db)) as store:
        info = store.show_run(args.run_id)
    if args.json:
        print(json.dumps(info, ensure_ascii=False, indent=1))
        return 0
    print(
        f"run {info['run_id']}: {info['procedure']} {info['procedure_version']} · device {info['device']} · "
        f"operator {info['operator']} · {info['status']} · language {info['lang']}"
    )
    print(
        f"  started {info['started']}, finished {info['finished'] or '—'}; site {info['site']} "
        f"φ0 = {number(info['latitude_deg'], 'deg', 'en')}°, g = {number(info['g_ms2'], 'm/s²', 'en')} m/s²"
    )
    if info["calibration_run_id"] is not None or info["calibration_override"] is not None:
        used = (
            f"run {info['calibration_run_id']}" if info["calibration_run_id"] is not None else "none (nominal values)"
        )
        override = f"; overridden: {info['calibration_override']}" if info["calibration_override"] else ""
        print(f"  calibration: {used}{override}")
    steps = [
        [
            step["path"],
            step["kind"],
            step["state"] + (" (superseded: its group was restarted)" if step["superseded_by"] else ""),
            step["error"] or step["note"],
        ]
        for step in info["steps"]
    ]
    if steps:
        print()
        for line in table_lines(("step", "kind", "state", "note"), steps):
            print(f"  {line}")
    for restart in info["restarts"]:
        print(
            f"  restarted {restart['group_path']} at {restart['at']} (interrupted at {restart['interrupted']}; "
            f"{restart['superseded']} attempts superseded)"
        )
    checks = [
        [
            m["step_path"],
            m["name"],
            quantity(m["value"], m["unit"], "en"),
            limits(m["low"], m["high"], m["unit"], "en"),
            quantity(m["expanded_uncertainty"], m["unit"], "en") if m["expanded_uncertainty"] is not None else "—",
            m["decision_rule"] or "—",
            m["verdict"],
        ]
        for m in info["measurements"]
        if m["verdict"] is not None
    ]
    if checks:
        print()
        for line in table_lines(("step", "value", "measured", "limits", "U", "rule", "verdict"), checks, right=(2, 4)):
            print(f"  {line}")
    return 0
