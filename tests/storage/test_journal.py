"""Store and forward (issue 16): a station writing to the lab's server commits to its journal first and
forwards it in order, once; two stations whose server stops (``pg_ctl stop -m immediate``) in the
middle of their runs and starts again end with every step of both runs on the server exactly once."""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import re
import sqlite3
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
from app.storage.journal import BATCH, JOURNALED, Backlog, JournaledStore, forward, prepare_journal
from app.storage.store import Calibration, Established, Measurement, RunInfo, StepRecord, Store, measurement_of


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


def lab_run(station_id: str) -> RunInfo:
    return RunInfo(
        procedure_name="forwarding",
        procedure_version="1",
        procedure_title="Forwarding",
        procedure_text="forwarding",
        procedure_path="",
        device_serial="SN-F",
        device_type="НПО",
        operator="Petrov",
        station="",
        station_text="",
        site_name="Lab",
        latitude_deg=55.75,
        height_m=0.0,
        gravity_model="seed",
        g_ms2=9.8156,
        software_version="test",
        lang="en",
        station_id=station_id,
    )


def step(n: int) -> StepRecord:
    """A step with something of every kind, each told apart by ``n``."""
    return StepRecord(
        "passed" if n % 3 else "failed",
        note=f"note {n}",
        measurements=[Measurement(f"m{k}", n + k / 10, unit="V", low=0.0, high=9.0, verdict="pass") for k in range(3)],
        readings={"voltmeter_x": [n + k / 100 for k in range(5)], "voltmeter_y": [-n - k / 100 for k in range(4)]},
        events=[("fwd", "up", 10.0 * n), ("rev", "down", -10.0 * n)],
        calibrations=[Calibration("dus_x", "zero", n / 1000, "V", 1e-5)],
        log=[("note", f"log of step {n}", "")],
        established=Established("sa1", "sa1", bool(n % 2), {"n": n}),
    )


def content(location: Path | str, run_uuid: str) -> dict[str, list[tuple[object, ...]]]:
    """Everything the run recorded, table by table in the order of the ids, steps named by path."""
    with Store(location) as store:
        run_id = store.conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run_uuid,)).fetchone()[0]
        queries = {
            "steps": "SELECT s.path, s.attempt, s.state, s.note, s.finished, s.superseded_by IS NULL FROM steps s "
            "WHERE s.run_id = ? ORDER BY s.id",
            "measurements": "SELECT s.path, m.name, m.value, m.verdict FROM measurements m JOIN steps s "
            "ON s.id = m.step_id WHERE s.run_id = ? ORDER BY m.id",
            "readings": "SELECT s.path, r.channel, r.seq, r.value FROM readings r JOIN steps s ON s.id = r.step_id "
            "WHERE s.run_id = ? ORDER BY s.id, r.channel, r.seq",
            "events": "SELECT s.path, e.seq, e.direction, e.angle_deg FROM series_events e JOIN steps s "
            "ON s.id = e.step_id WHERE s.run_id = ? ORDER BY s.id, e.seq",
            "calibrations": "SELECT s.path, c.value, c.created FROM calibrations c JOIN steps s ON s.id = c.step_id "
            "WHERE c.run_id = ? ORDER BY c.id",
            "log": "SELECT l.kind, l.message, l.at, s.path FROM run_log l LEFT JOIN steps s ON s.id = l.step_id "
            "WHERE l.run_id = ? ORDER BY l.id",
            "states": "SELECT s.path, st.key, st.lasting, st.state_json FROM step_states st JOIN steps s "
            "ON s.id = st.step_id WHERE s.run_id = ? ORDER BY st.step_id",
            "run": "SELECT status, started, finished FROM runs WHERE id = ?",
        }
        return {name: [tuple(row) for row in store.conn.execute(sql, (run_id,))] for name, sql in queries.items()}


def test_a_batch_partly_applied_before_goes_through_once_in_order_each_row_on_its_step(
    postgres: Cluster, tmp_path: Path
) -> None:
    url = postgres.new_database()
    nowhere = f"postgresql://postgres@/npo?host={tmp_path}/no-server&port=1"
    journal = tmp_path / "journal.sqlite"
    with JournaledStore(journal, nowhere, "bench-f") as store:
        run_id = store.create_run(lab_run("bench-f"), [])
        for n in range(4):
            store.record_step(run_id, f"first[{n}]", "measure", 1, f"2026-01-01T00:00:0{n}+00:00", step(n), "SN-F")
        with contextlib.closing(connect(journal)) as conn, Store(url) as server:
            assert forward(conn, server) == 5
            # the server applied the last two, and its answer was lost: they go again in the next batch
            conn.execute("UPDATE journal SET forwarded = NULL, server_id = NULL WHERE seq > 3")
        store.log(run_id, "note", "between the steps", store.conn.execute("SELECT MAX(id) FROM steps").fetchone()[0])
        for n in range(4, 9):
            store.record_step(run_id, f"group.second[{n}]", "measure", 1, "2026-01-01T00:01:00+00:00", step(n), "SN-F")
        store.restart_group(run_id, "group", "group.second[8]")
        store.record_step(run_id, "group.second[4]", "measure", 2, "2026-01-01T00:02:00+00:00", step(9), "SN-F")
        store.finish_run(run_id, "failed")
        run_uuid = store.run_row(run_id)["run_uuid"]
        with contextlib.closing(connect(journal)) as conn, Store(url) as server:
            assert Backlog(conn).count() == 2 + 1 + 5 + 1 + 1 + 1
            assert forward(conn, server) == 11
            assert Backlog(conn).count() == 0
    on_server, in_journal = content(url, run_uuid), content(journal, run_uuid)
    assert len(on_server["steps"]) == 10 and len(on_server["readings"]) == 10 * 9
    assert sum(1 for row in on_server["steps"] if not row[-1]) == 5, "the restart superseded the group's attempts"
    assert on_server == in_journal
    with Store(url) as server:
        receipts = server.conn.execute("SELECT COUNT(*) FROM journal_receipts WHERE run_uuid = ?", (run_uuid,))
        assert receipts.fetchone()[0] == 14


def test_a_backlog_of_several_batches_goes_through_whole_every_row_on_its_step(
    postgres: Cluster, tmp_path: Path
) -> None:
    url = postgres.new_database()
    nowhere = f"postgresql://postgres@/npo?host={tmp_path}/no-server&port=1"
    journal = tmp_path / "journal.sqlite"
    steps = 2 * BATCH + 17
    with JournaledStore(journal, nowhere, "bench-b") as store:
        run_id = store.create_run(lab_run("bench-b"), [])
        for n in range(steps):
            store.record_step(run_id, f"steps[{n}]", "measure", 1, "2026-01-01T00:00:00+00:00", step(n), "SN-F")
        store.finish_run(run_id, "passed")
        run_uuid = store.run_row(run_id)["run_uuid"]
        with contextlib.closing(connect(journal)) as conn, Store(url) as server:
            assert forward(conn, server) == steps + 2
            assert Backlog(conn).count() == 0
    on_server, in_journal = content(url, run_uuid), content(journal, run_uuid)
    assert len(on_server["steps"]) == steps and on_server["run"][0][0] == "passed"
    assert on_server == in_journal


def test_a_measurement_decoded_from_a_journal_is_the_one_recorded() -> None:
    recorded = Measurement("psi_deg", 90.01, unit="deg", low=89.0, high=91.0, verdict="pass", expanded_uncertainty=0.02)
    assert measurement_of(dataclasses.asdict(recorded)) == recorded
    older = {"name": "u_x", "value": 1.5, "unit": "V", "low": None, "high": None, "verdict": None}  # before U and rules
    assert measurement_of(older) == Measurement("u_x", 1.5, unit="V")
    with pytest.raises(TypeError, match="wrong"):
        measurement_of({"name": "u_x", "wrong": 1})


JOURNAL_BEFORE_THE_CONSOLES_RECORDS = """
CREATE TABLE journal (
    seq        INTEGER PRIMARY KEY,
    station_id TEXT NOT NULL,
    run_uuid   TEXT NOT NULL,
    run_seq    INTEGER NOT NULL,
    operation  TEXT NOT NULL CHECK (operation IN ('create_run', 'claim_run', 'finish_run', 'interrupt_run', 'log',
                                                  'record_step', 'restart_group')),
    payload    TEXT NOT NULL,
    at         TEXT NOT NULL,
    local_id   INTEGER,
    server_id  INTEGER,
    forwarded  TEXT,
    UNIQUE (station_id, run_uuid, run_seq)
);
CREATE INDEX journal_held ON journal (forwarded, seq);
CREATE INDEX journal_local ON journal (operation, local_id);
"""
"""The journal's table as the first lab release made it."""


def test_a_journal_made_before_the_consoles_records_is_remade_with_its_rows_in_order(tmp_path: Path) -> None:
    conn = connect(tmp_path / "old.sqlite")
    conn.executescript(JOURNAL_BEFORE_THE_CONSOLES_RECORDS)
    rows = [("bench", "uuid-1", n, "log", "{}", "2026-01-01T00:00:00", None) for n in (1, 2)]
    conn.executemany(
        "INSERT INTO journal (station_id, run_uuid, run_seq, operation, payload, at, local_id) "
        "VALUES (?, ?, ?, ?, ?, ?, ?)",
        rows,
    )
    with pytest.raises(sqlite3.IntegrityError):
        conn.execute(
            "INSERT INTO journal (station_id, run_uuid, run_seq, operation, payload, at) "
            "VALUES ('bench', 'uuid-1', 3, 'console_action', '{}', '')"
        )
    prepare_journal(conn)
    conn.execute(
        "INSERT INTO journal (station_id, run_uuid, run_seq, operation, payload, at) "
        "VALUES ('bench', 'uuid-1', 3, 'console_action', '{}', '')"
    )
    assert [tuple(r) for r in conn.execute("SELECT seq, run_seq, operation FROM journal ORDER BY seq")] == [
        (1, 1, "log"),
        (2, 2, "log"),
        (3, 3, "console_action"),
    ]
    indexes = {
        r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'index' AND tbl_name = 'journal'")
    }
    assert {"journal_held", "journal_local"} <= indexes
    conn.close()
