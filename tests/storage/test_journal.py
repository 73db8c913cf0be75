"""Store and forward (issue 16): a station writing to the lab's server commits to its journal first and
forwards it in order, once; two stations whose server stops (``pg_ctl stop -m immediate``) in the
middle of their runs and starts again end with every step of both runs on the server exactly once."""

from __future__ import annotations

import contextlib
import inspect
import re
import threading
import time
from pathlib import Path

import pytest
from support.postgres import Cluster
from support.sim_campaign import stage_run

from app.cli.main import main
from app.engine.events import RunEvent, StepStarted
from app.reports import registry
from app.storage.connection import connect
from app.storage.journal import JOURNALED, Backlog, JournaledStore, forward
from app.storage.store import Store


def test_every_write_the_engine_makes_is_journaled() -> None:
    writers = {
        name
        for name, method in inspect.getmembers(Store, inspect.isfunction)
        if not name.startswith("_") and "self.write()" in inspect.getsource(method)
    }
    assert writers == set(JOURNALED)


def steps_of(location: Path | str, run_uuid: str) -> list[tuple[str, int, str, int, int]]:
    """(path, attempt, state, measurements, calibrations) of every step of the run, in order."""
    with Store(location) as store:
        run_id = store.conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run_uuid,)).fetchone()[0]
        return [
            (row[0], row[1], row[2], row[3], row[4])
            for row in store.conn.execute(
                "SELECT s.path, s.attempt, s.state, "
                "(SELECT COUNT(*) FROM measurements m WHERE m.step_id = s.id), "
                "(SELECT COUNT(*) FROM calibrations c WHERE c.step_id = s.id) "
                "FROM steps s WHERE s.run_id = ? ORDER BY s.started, s.path, s.attempt",
                (run_id,),
            )
        ]


def forwarded(store: Store) -> int:
    return int(store.conn.execute("SELECT COUNT(*) FROM journal WHERE forwarded IS NOT NULL").fetchone()[0])


def test_two_stations_lose_nothing_and_store_nothing_twice_through_a_server_restart(
    postgres: Cluster, tmp_path: Path
) -> None:
    url = postgres.new_database()
    stopped = threading.Barrier(2, action=lambda: postgres.stop("immediate"), timeout=120)
    started = threading.Barrier(2, action=postgres.restart, timeout=120)
    reports: dict[str, list[str]] = {"bench-a": [], "bench-b": []}
    runs: dict[str, str] = {}
    failures: list[BaseException] = []

    def station(name: str, seed: int) -> None:
        count = 0

        def outage(event: RunEvent) -> None:
            nonlocal count
            if isinstance(event, StepStarted):
                count += 1
                if count == 4:
                    deadline = time.monotonic() + 60
                    while not forwarded(store) and time.monotonic() < deadline:
                        time.sleep(0.01)
                    stopped.wait()  # both runs are under way, and the server has the first of each
                elif count == 12:
                    started.wait()  # both went on without the server

        try:
            with JournaledStore(tmp_path / f"{name}.sqlite", url, name, reports[name].append) as store:
                run_id = stage_run(
                    store, tmp_path / name, "stage1_calibration", device=f"SN-{name}", seed=seed, listener=outage
                )
                runs[name] = store.run_row(run_id)["run_uuid"]
        except BaseException as error:
            failures.append(error)
            stopped.abort()
            started.abort()

    for name in reports:
        (tmp_path / name).mkdir()
    threads = [threading.Thread(target=station, args=(name, seed)) for seed, name in enumerate(reports, 3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failures, failures
    for name, run_uuid in runs.items():
        held = [r for r in reports[name] if "results held locally" in r]
        assert held and re.search(r"\(\d+ records\)", held[0]), reports[name]
        assert "the results server is back" in reports[name][-1], reports[name]
        journal = steps_of(tmp_path / f"{name}.sqlite", run_uuid)
        assert len(journal) > 12
        assert steps_of(url, run_uuid) == journal, f"{name}: the server holds every step of the journal, once"
        with contextlib.closing(connect(tmp_path / f"{name}.sqlite")) as conn:
            assert Backlog(conn).count() == 0
    with Store(url) as server:
        listed = server.list_runs()
        assert sorted((r["station_id"], r["status"]) for r in listed) == [("bench-a", "passed"), ("bench-b", "passed")]
        numbers = {registry.issue(server, [r["run_id"]]).number for r in listed}
        assert len(numbers) == 2


def test_a_record_sent_again_is_stored_once_and_npo_sync_pushes_the_backlog(
    postgres: Cluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    postgres.stop()
    try:
        with JournaledStore(tmp_path / "journal.sqlite", url, "bench-c") as store:
            run_id = stage_run(store, tmp_path, "stage1_calibration", device="SN-C", seed=5)
            run_uuid = store.run_row(run_id)["run_uuid"]
    finally:
        postgres.restart()
    journal = tmp_path / "journal.sqlite"
    assert main(["sync", "--journal", str(journal), "--db", url]) == 0
    out = capsys.readouterr().out
    held = re.search(rf"held: station bench-c, run {run_uuid}: (\d+) records", out)
    assert held, out
    assert f"forwarded {held.group(1)} of {held.group(1)} records" in out
    with contextlib.closing(connect(journal)) as conn:
        conn.execute(
            "UPDATE journal SET forwarded = NULL, server_id = NULL WHERE seq > (SELECT MAX(seq) - 5 FROM journal)"
        )
        with Store(url) as server:
            assert forward(conn, server) == 5
    assert steps_of(url, run_uuid) == steps_of(journal, run_uuid)
    assert main(["sync", "--journal", str(journal), "--db", url]) == 0
    assert "forwarded 0 of 0 records" in capsys.readouterr().out


def test_npo_run_to_a_server_goes_through_the_journal(
    postgres: Cluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    base = [
        "run",
        "stage1_calibration",
        "--sim",
        "--operator-sim",
        "--device",
        "SN-D",
        "--operator",
        "Petrov",
        "--lang",
        "en",
    ]
    assert main([*base, "--db", url, "--quiet"]) == 2
    assert "needs a name: station_id: in its station file, or --station-id NAME" in capsys.readouterr().err
    journal = tmp_path / "bench-d.sqlite"
    assert main([*base, "--db", url, "--quiet", "--station-id", "bench-d", "--journal", str(journal)]) == 0
    out = capsys.readouterr().out
    on_server = re.search(r"on the server .*: run (\d+)", out)
    assert on_server, out
    with Store(url) as server:
        info = server.show_run(int(on_server.group(1)))
    assert (info["station_id"], info["device"], info["status"]) == ("bench-d", "SN-D", "passed")
    assert steps_of(url, info["run_uuid"]) == steps_of(journal, info["run_uuid"])


def test_a_stage_3_forwarded_names_its_calibration_run_by_the_server_id(postgres: Cluster, tmp_path: Path) -> None:
    url = postgres.new_database()
    with Store(url) as elsewhere:  # another station's run first: the server's ids are not the journal's
        stage_run(elsewhere, tmp_path, "stage1_calibration", device="SN-OTHER", seed=7)
    with JournaledStore(tmp_path / "journal.sqlite", url, "bench-e") as store:
        stage1 = stage_run(store, tmp_path, "stage1_calibration", device="SN-E", seed=6)
        small = {"psi_values": [90], "theta_values": [0], "phi_values": [15]}
        stage3 = stage_run(store, tmp_path, "stage3_kpa5", device="SN-E", seed=6, parameters=small)
        assert store.run_row(stage3)["calibration_run_id"] == stage1
        local_uuids = {store.run_row(run)["run_uuid"]: run for run in (stage1, stage3)}
    with Store(url) as server:
        by_uuid = {row["run_uuid"]: row["id"] for row in server.conn.execute("SELECT id, run_uuid FROM runs")}
        on_server = {local: by_uuid[run_uuid] for run_uuid, local in local_uuids.items()}
        assert on_server[stage1] != stage1
        assert server.run_row(on_server[stage3])["calibration_run_id"] == on_server[stage1]
