"""`npo demo`: the whole campaign on the simulator with the simulated operator, headless."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from app.cli.arguments import add_station_id
from app.cli.progress import TerminalProgress
from app.procedures.shipped import procedure_path
from app.reports.sections.registry import load_reported
from app.session import Bench, Session
from app.simulator import simulated_operator, simulator_process
from app.station import load_station, named
from app.storage.connection import database_location, shown
from app.storage.store import Store, count_states

OUTPUT = Path("demo-output")


def register(commands: argparse._SubParsersAction) -> None:
    demo = commands.add_parser("demo", help="the whole campaign on the simulator, with a simulated operator")
    demo.add_argument("--out", default=str(OUTPUT), metavar="DIR", help="where the database and protocols go")
    demo.add_argument(
        "--db",
        metavar="FILE|URL",
        help="record the campaign in this results database (a SQLite file, or a lab server's postgresql:// URL) "
        "beside what it holds; default: a fresh DIR/npo.sqlite ($NPO_DB is not read: a demo starts clean)",
    )
    demo.add_argument("--seed", type=int, default=2026, help="the simulator's seed")
    demo.add_argument("--lang", choices=("ru", "en"), default="ru")
    demo.add_argument("--device", default="НПО-001", metavar="SN")
    demo.add_argument("--verbose", action="store_true", help="show every step")
    add_station_id(demo)
    demo.set_defaults(handler=_demo)


def stage_summary(store: Store, run_id: int) -> list[tuple[str, str, str, str]]:
    """(stage, status, steps passed/total, the worst errors) for the campaign's stage runs."""
    rows = []
    for child_id in store.show_run(run_id)["child_runs"]:
        info = store.show_run(child_id)
        final = store.final_states(child_id)
        passed = count_states(final.values()).get("passed", 0)
        worst: dict[str, float] = {}
        for m in info["measurements"]:
            if m["verdict"] is None or m["value"] is None:
                continue
            label = m["name"].split(".")[-1]
            worst[label] = max(worst.get(label, 0.0), abs(m["value"]))
        highlights = ", ".join(
            f"{name} ≤ {value:.4g}" for name, value in sorted(worst.items()) if name.endswith("_deg")
        )
        trimmed = len({c["sensor"] for c in store.calibration_records(child_id) if c["phase"] == "after"})
        if trimmed:
            highlights = f"{trimmed} sensors calibrated and trimmed" + (f"; {highlights}" if highlights else "")
        rows.append((info["procedure"], info["status"], f"{passed}/{len(final)}", highlights))
    return rows


def _demo(args: argparse.Namespace) -> int:
    from app.reports import issue_protocols  # WeasyPrint and matplotlib: only the demo needs them here
    from app.reports.signing import configured_signer

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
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
        session = Session(store, bench, listener=TerminalProgress(quiet=not args.verbose))
        try:
            run_id = session.start(procedure, args.device, "Simulated operator")
            print(f"campaign run {run_id} on the simulator: stages 1, 2 and 3 for device {args.device}")
            result = session.run(procedure, run_id)
        finally:
            bench.close()
        print(f"\n{'stage':<22} {'status':<8} {'steps':<9} worst |error|, °")
        for stage, status, steps, worst in stage_summary(store, run_id):
            print(f"{stage:<22} {status:<8} {steps:<9} {worst}")
        print(f"\ncampaign: {result.status} in {time.monotonic() - started:.0f} s; results in {shown(database)}")
        print("protocols:")
        for issued in issue_protocols(store, [run_id], out, signer=signer):
            print(f"  {issued.describe()}")
    return 0
