"""What a run leaves behind: JSON read-back, warnings, retries, a reader beside the writer."""

from __future__ import annotations

import datetime as dt
import json
import sqlite3
import threading
from pathlib import Path

from app.cli.main import main
from app.engine.events import RunEvent, StepFinished
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station, parse_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench
from drivers.sim.modbus_server import FaultPlan

NO_STAGE1 = "a test of the engine, not of the device: the nominal K_a and no zero"


def test_runs_list_and_show_json(tmp_path: Path, capsys) -> None:
    db = str(tmp_path / "npo.sqlite")
    status = main(
        [
            "run",
            "stage3_kpa5",
            "--sim",
            "--station-id",
            "sim-1",
            "--operator-sim",
            "--device",
            "SN-9",
            "--operator",
            "Petrov",
            "--db",
            db,
            "--quiet",
            "--param",
            "psi_values=[90]",
            "--param",
            "theta_values=[0]",
            "--param",
            "phi_values=[15]",
            "--calibration-override",
            "a test of the engine, not of the device",
        ]
    )
    assert status == 0
    capsys.readouterr()
    assert main(["runs", "list", "--db", db, "--json"]) == 0
    runs = json.loads(capsys.readouterr().out)
    assert runs == [
        {
            "run_id": 1,
            "procedure": "stage3_kpa5",
            "device": "SN-9",
            "operator": "Petrov",
            "status": "passed",
            "started": runs[0]["started"],
            "finished": runs[0]["finished"],
            "station_id": "sim-1",
        }
    ]
    assert main(["runs", "show", "1", "--db", db, "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["run_id"] == 1 and shown["status"] == "passed" and shown["station_id"] == "sim-1"
    assert {"path", "kind", "state", "started", "finished"} <= set(shown["steps"][0])
    assert {"step_path", "name", "value", "unit", "low", "high", "verdict"} <= set(shown["measurements"][0])
    verdicts = {m["verdict"] for m in shown["measurements"]}
    assert verdicts == {None, "pass"}
    assert shown["parameters"]["psi_values"] == [90]


def test_overdue_calibration_is_warned_and_recorded(tmp_path: Path, store: Store) -> None:
    procedure = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=8, trimmed=True) as simulator:
        text = simulator.station_text(today=dt.date.today() - dt.timedelta(days=400))
        station = parse_station(text, "overdue.yaml")
        operator = simulator.simulated_operator()
        session = Session(store, Bench(station, operator, "en"), calibration_override=NO_STAGE1)
        run_id = session.start(
            procedure, "SN-8", "Simulated", {"psi_values": [0], "theta_values": [0], "phi_values": [0]}
        )
        session.bench.close()
    logged = [entry["message"] for entry in store.show_run(run_id)["log"] if entry["kind"] == "warning"]
    assert logged[-1] == f"calibration rules overridden by the operator: {NO_STAGE1}"  # no stage 1 before
    warnings = [{"message": message} for message in logged[:-1]]
    assert warnings and all("calibration was due" in w["message"] for w in warnings)
    assert any(w["message"].startswith("voltmeter_x:") for w in warnings)
    due = {i["name"]: i["calibration_due"] for i in store.show_run(run_id)["instruments"]}
    assert due["voltmeter_x"] < dt.date.today().isoformat()


def test_an_error_then_retry_records_both_attempts(tmp_path: Path, store: Store) -> None:
    procedure = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=9, trimmed=True) as simulator:
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        operator = simulator.simulated_operator()
        answer_choice = operator.ask_choice

        def retry_on_error(prompt, choices, *, key=None):
            return "retry" if key == "engine.on_error" else answer_choice(prompt, choices, key=key)

        operator.ask_choice = retry_on_error
        session = Session(store, Bench(station, operator, "en"), calibration_override=NO_STAGE1)
        run_id = session.start(
            procedure, "SN-10", "Simulated", {"psi_values": [45], "theta_values": [0], "phi_values": [0]}
        )
        simulator.modbus.set_fault(2, FaultPlan("exception", count=1))  # SA1 refuses one write
        result = session.run(procedure, run_id)
        session.bench.close()
    assert result.status == "passed"
    attempts = [
        (s["path"], s["attempt"], s["state"])
        for s in store.show_run(run_id)["steps"]
        if s["path"] == "positions[1].sa1_a"
    ]
    assert attempts == [("positions[1].sa1_a", 1, "error"), ("positions[1].sa1_a", 2, "passed")]
    assert any(entry["kind"] == "retry" for entry in store.show_run(run_id)["log"])


def test_a_second_process_reads_while_a_run_writes(tmp_path: Path) -> None:
    db = tmp_path / "npo.sqlite"
    procedure = load(procedure_path("stage3_kpa5"))
    seen: list[int] = []
    with SimulatedBench(seed=10, trimmed=True) as simulator, Store(db) as store:
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        session = Session(store, Bench(station, simulator.simulated_operator(), "en"), calibration_override=NO_STAGE1)
        run_id = session.start(
            procedure, "SN-11", "Simulated", {"psi_values": [0, 180], "theta_values": [0], "phi_values": [0]}
        )
        reader = sqlite3.connect(db, timeout=1.0, check_same_thread=False)

        def read(event: RunEvent) -> None:
            if isinstance(event, StepFinished):
                seen.append(reader.execute("SELECT COUNT(*) FROM steps WHERE run_id = ?", (run_id,)).fetchone()[0])

        session.listener = read
        worker = threading.Thread(target=session.run, args=(procedure, run_id))
        worker.start()
        worker.join(60)
        session.bench.close()
        reader.close()
        log = store.show_run(run_id)["log"]
    assert seen == sorted(seen) and seen[-1] == 2 + 2 * 13  # ambient, mount, 2 positions
    assert not [entry for entry in log if "display failed" in entry["message"]]
