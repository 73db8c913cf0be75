"""A database that stops taking writes (a full disk, a read-only file) ends the run with a clear
message; what was committed before stays intact and the run can be resumed once it takes writes."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from app.engine.events import RunEvent, StepFinished
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station
from app.storage.connection import StorageError
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench

NO_STAGE1 = "a test of the engine, not of the device: the nominal K_a and no zero"
POSITIONS = {"psi_values": [0, 90, 180], "theta_values": [0], "phi_values": [0]}


def fail_writes(store: Store, how: str) -> None:
    if how == "full":
        pages = store.conn.execute("PRAGMA page_count").fetchone()[0]
        store.conn.execute(f"PRAGMA max_page_count = {pages}")
    else:
        store.conn.execute("PRAGMA query_only = ON")


@pytest.mark.parametrize("how, message", [("full", "full"), ("read-only", "readonly")])
def test_the_run_ends_clearly_and_nothing_stored_is_lost(tmp_path: Path, how: str, message: str) -> None:
    db = tmp_path / "npo.sqlite"
    procedure = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=11, trimmed=True) as simulator:
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        with Store(db) as store:
            session = Session(
                store, Bench(station, simulator.simulated_operator(), "en"), calibration_override=NO_STAGE1
            )
            run_id = session.start(procedure, "SN-12", "Simulated", POSITIONS)
            finished: list[str] = []

            def stop_taking_writes(event: RunEvent) -> None:
                if isinstance(event, StepFinished):
                    finished.append(event.path)
                    if len(finished) == 9:
                        fail_writes(store, how)

            session.listener = stop_taking_writes
            with pytest.raises(StorageError) as refused:
                session.run(procedure, run_id)
            platform_running = simulator.model.platform_state().running
            sa1 = simulator.model.sa1()
            session.bench.close()
        assert message in str(refused.value) and str(db) in str(refused.value)
        assert "committed before is intact" in str(refused.value)
        assert not platform_running and sa1 == "a", "teardown ran"

        with sqlite3.connect(db) as conn:
            assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
            stored = [row[0] for row in conn.execute("SELECT path FROM steps WHERE run_id = ? ORDER BY id", (run_id,))]
        assert stored == finished and len(finished) >= 9, "every step reported finished is stored, no other"

        with Store(db) as store:
            # the store that owned the run is closed: nobody owns it, so it is interrupted
            assert store.show_run(run_id)["status"] == "interrupted" and store.show_run(run_id)["finished"] is None
            session = Session(
                store, Bench(station, simulator.simulated_operator(), "en"), calibration_override=NO_STAGE1
            )
            procedure = session.resume(run_id)
            result = session.run(procedure, run_id)
            session.bench.close()
            info = store.show_run(run_id)
            paths = [s["path"] for s in info["steps"] if s["superseded_by"] is None]
    assert result.status == "passed"
    assert len(paths) == len(set(paths)) == 2 + 3 * 13  # ambient, mount, 3 positions
    # stopped in the middle of a position: it was run again from its first step
    group, _, _ = stored[-1].partition(".")
    done_in_group = [path for path in stored if path.startswith(f"{group}.")]
    assert [(r["group_path"], r["superseded"]) for r in info["restarts"]] == [(group, len(done_in_group))]
