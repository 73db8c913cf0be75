"""`npo demo`: the whole campaign on the simulator with the simulated operator, headless."""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.cli.arguments import add_station_id
from app.cli.progress import TerminalProgress
from app.cli.tables import print_table
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.reports.sections.registry import load_reported
from app.session import Bench, Session
from app.simulator import simulated_operator, simulator_process
from app.station import load_station, named
from app.storage.connection import database_location, shown
from app.storage.store import Store, count_states
from drivers.texts import DEFAULT_LANG, quantity, term, terms, text

OUTPUT = Path("demo-output")
DEVICE = "SN-001"


def register(commands: argparse._SubParsersAction) -> None:
    demo = commands.add_parser("demo", help="the whole campaign on the simulator, with a simulated operator")
    demo.add_argument(
        "--out",
        default=str(OUTPUT),
        metavar="DIR",
        help=f"where the database (npo.sqlite, made anew) and the protocols go (default {OUTPUT})",
    )
    demo.add_argument(
        "--db",
        metavar="FILE|URL",
        help="record the campaign in this results database (a SQLite file, or a lab server's postgresql:// URL) "
        "beside what it holds; default: a fresh DIR/npo.sqlite ($NPO_DB is not read: a demo starts clean)",
    )
    demo.add_argument("--seed", type=int, default=2026, help="the simulator's seed (default 2026)")
    demo.add_argument(
        "--lang",
        choices=("ru", "en"),
        default=DEFAULT_LANG,
        help=f"the language of the runs and of this summary; the protocols come in both (default {DEFAULT_LANG})",
    )
    demo.add_argument(
        "--device", default=DEVICE, metavar="SN", help=f"the serial number of the simulated device (default {DEVICE})"
    )
    demo.add_argument("--verbose", action="store_true", help="show every step")
    add_station_id(demo)
    demo.set_defaults(handler=_demo)


@dataclass(frozen=True)
class StageLine:
    run_id: int
    title: str
    status: str
    steps: str
    result: str


def _check_groups(measurements: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """The checks of a run by what they check (the measurement's name without its step's prefix)."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for m in measurements:
        if m["verdict"] is not None and m["value"] is not None:
            groups.setdefault(m["name"].split(".")[-1], []).append(m)
    return groups


def _result(store: Store, run_id: int, info: dict[str, Any], titles: dict[str, str], lang: str) -> str:
    """What a stage found, in words: its largest errors against their tolerances, its checks passed.
    A check is named by its vocabulary word, else by its step's title (``titles``: step id → title)."""
    parts = []
    trimmed = len({c["sensor"] for c in store.calibration_records(run_id) if c["phase"] == "after"})
    if trimmed:
        parts.append(text("summary.calibrated", lang, sensors=trimmed))
    groups = _check_groups(info["measurements"])
    worst = []
    for name, checks in groups.items():
        symmetric = all(m["low"] is not None and m["high"] is not None and m["low"] == -m["high"] for m in checks)
        if not symmetric:
            continue
        largest = max(checks, key=lambda m: abs(m["value"]))
        unit = largest["unit"]
        step_id = largest["step_path"].rsplit(".", 1)[-1]
        what = term("check", name, lang) if name in terms("check", lang) else titles.get(step_id, name)
        worst.append(
            text(
                "summary.largest",
                lang,
                what=what,
                value=quantity(abs(largest["value"]), unit, lang),
                tolerance=quantity(largest["high"], unit, lang),
            )
        )
    if worst:
        parts.append(text("summary.errors", lang, errors=", ".join(worst)))
    checks = [m for group in groups.values() for m in group]
    if checks:
        passed = sum(1 for m in checks if m["verdict"] != "fail")  # a conditional pass is within its limits
        parts.append(text("summary.checks", lang, passed=passed, total=len(checks)))
    return "; ".join(parts)


def stage_summary(store: Store, run_id: int, lang: str) -> list[StageLine]:
    """One line per stage run of the campaign, in order: its title, status, steps and result in words."""
    lines = []
    for child_id in store.show_run(run_id)["child_runs"]:
        info = store.show_run(child_id)
        final = store.final_states(child_id)
        passed = count_states(final.values()).get("passed", 0)
        procedure = load(info["procedure"], text=store.run_row(child_id)["procedure_text"])
        titles = {step.id: step.title.get(lang) for step in procedure.walk() if step.title is not None}
        lines.append(
            StageLine(
                child_id,
                procedure.title.get(lang),
                term("status", info["status"], lang),
                text("summary.steps", lang, passed=passed, total=len(final)),
                _result(store, child_id, info, titles, lang),
            )
        )
    return lines


def print_summary(store: Store, run_id: int, lang: str) -> None:
    header = [text(f"summary.{column}", lang) for column in ("run", "stage", "status", "steps_passed")]
    for line in stage_summary(store, run_id, lang):
        print()
        print_table(header, [[str(line.run_id), line.title, line.status, line.steps]], right=(0,))
        print(f"     {line.result}")


def _demo(args: argparse.Namespace) -> int:
    from app.reports import issue_protocols  # WeasyPrint and matplotlib: only the demo needs them here
    from app.reports.signing import configured_signer

    out = Path(args.out)
    out.mkdir(mode=0o700, parents=True, exist_ok=True)  # it holds the database and its password hashes
    database: Path | str = database_location(args.db) if args.db else out / "npo.sqlite"
    if not args.db:
        for stale in (database, Path(f"{database}-wal"), Path(f"{database}-shm")):
            stale.unlink(missing_ok=True)
    procedure = load_reported(procedure_path("campaign"))
    signer = (
        configured_signer()
    )  # NPO_SIGNING_KEY and NPO_SIGNING_CERT, if set: a bad key stops here, not after the run
    started = time.monotonic()
    with simulator_process(seed=args.seed, lang=args.lang, folder=out) as station_file, Store(database) as store:
        station = named(load_station(station_file), args.station_id)
        bench = Bench(station, simulated_operator(station, args.lang), args.lang)
        session = Session(store, bench, listener=TerminalProgress(quiet=not args.verbose, lang=args.lang))
        try:
            run_id = session.start(procedure, args.device, text("summary.operator", args.lang))
            print(text("demo.started", args.lang, run=run_id, device=args.device, seed=args.seed))
            result = session.run(procedure, run_id)
        finally:
            bench.close()
        print_summary(store, run_id, args.lang)
        seconds = f"{time.monotonic() - started:.0f}"
        status = term("status", result.status, args.lang)
        print("\n" + text("demo.finished", args.lang, status=status, seconds=seconds, database=shown(database)))
        print(text("demo.protocols", args.lang))
        for issued in issue_protocols(store, [run_id], out, signer=signer):
            print(f"  {issued.describe(args.lang)}")
    return 0
