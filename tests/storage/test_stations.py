"""Stations have names in a laboratory (issue 16): the station file's ``station_id:`` or
``--station-id``, recorded with every run, shown and filtered by `npo runs list` and the history; one
run at a time on a station, held by the database's schema whoever writes; protocol numbers that two
stations issuing at once never share. On both engines."""

from __future__ import annotations

import json
import re
import threading
from dataclasses import replace
from pathlib import Path

import pytest
from support.engine_support import NO_INSTRUMENTS

from app.cli.main import main
from app.errors import NpoError
from app.procedures.loader import ProcedureError
from app.reports import registry
from app.station import Station, named, parse_station
from app.storage.connection import IntegrityError
from app.storage.history import run_history
from app.storage.store import RunInfo, StationBusy, Store


def station(station_id: str | None = None) -> Station:
    text = (f"station_id: {station_id}\n" if station_id else "") + NO_INSTRUMENTS
    return parse_station(text, "bench.yaml")


def test_a_station_file_names_its_station_and_a_bad_name_is_placed() -> None:
    assert station("bench-1").station_id == "bench-1"
    assert station().station_id is None
    assert named(station(), "sim-2").station_id == "sim-2"
    assert named(station("bench-1"), "bench-1").station_id == "bench-1"
    with pytest.raises(NpoError, match="names its station 'bench-1'; --station-id bench-2 would rename it"):
        named(station("bench-1"), "bench-2")
    with pytest.raises(NpoError, match="--station-id: station id 'a b'"):
        named(station(), "a b")
    with pytest.raises(ProcedureError, match=r"bench.yaml:1:\d+: station_id: 1 to 64 letters"):
        parse_station("station_id: [1, 2]\n" + NO_INSTRUMENTS, "bench.yaml")


def info(station_id: str | None, device: str = "SN-1") -> RunInfo:
    return RunInfo(
        procedure_name="p",
        procedure_version="1",
        procedure_title="P",
        procedure_text="id: p\n",
        procedure_path="p.yaml",
        device_serial=device,
        device_type="НПО",
        operator="Tester",
        station="bench.yaml",
        station_text=NO_INSTRUMENTS,
        site_name="Test lab",
        latitude_deg=55.75,
        height_m=150.0,
        gravity_model="seed",
        g_ms2=9.8156,
        software_version="test",
        lang="en",
        station_id=station_id,
    )


def test_one_run_at_a_time_on_a_station(database: Path | str) -> None:
    with Store(database) as store:
        first = store.create_run(info("bench-a"), [])
        with pytest.raises(StationBusy, match=f"station bench-a is running run {first}"):
            store.create_run(info("bench-a"), [])
        other = store.create_run(info("bench-b"), [])
        store.create_run(info(None), [])
        store.create_run(info(None), [])
        stage = store.create_run(replace(info("bench-a"), parent_run_id=first), [])
        assert store.run_row(stage)["parent_run_id"] == first, "a campaign's stage runs beside it"
        with pytest.raises(IntegrityError):  # the schema holds it for any client, not the store alone
            store.conn.execute("UPDATE runs SET station_id = 'bench-a' WHERE id = ?", (other,))
        store.finish_run(first, "passed")
        second = store.create_run(info("bench-a"), [])
        store.owners.release(second)  # as the system does when the owner's process dies
        third = store.create_run(info("bench-a"), [])
        assert store.show_run(second)["status"] == "interrupted", "the run of a process gone is interrupted"
        with pytest.raises(StationBusy, match=f"running run {third}"):
            store.claim_run(second)
        store.finish_run(third, "failed")
        store.claim_run(second)
        assert store.show_run(second)["status"] == "running"
        assert [r["run_id"] for r in store.list_runs(station_id="bench-a")] == [first, stage, second, third]
        assert {e.station_id for e in run_history(store, device="SN-1")} == {"bench-a", "bench-b", None}


def test_runs_list_and_history_show_the_station(database: Path | str, capsys: pytest.CaptureFixture[str]) -> None:
    with Store(database) as store:
        for station_id, device in (("bench-1", "SN-1"), ("bench-2", "SN-2"), ("bench-1", "SN-2")):
            store.finish_run(store.create_run(info(station_id, device), []), "passed")
    db = str(database)
    assert main(["runs", "list", "--db", db, "--station", "bench-1", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [(r["device"], r["station_id"]) for r in listed] == [("SN-1", "bench-1"), ("SN-2", "bench-1")]
    assert main(["runs", "list", "--db", db]) == 0
    table = capsys.readouterr().out
    assert re.search(r"SN-2\s+Tester\s+bench-2\s+passed", table), table
    assert main(["history", "runs", "--db", db, "--device", "SN-2", "--format", "csv"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert "station_id" in rows[0].split(",")
    assert [row.split(",")[rows[0].split(",").index("station_id")] for row in rows[1:]] == ["bench-2", "bench-1"]


def test_two_stations_issuing_at_once_never_share_a_number(database: Path | str) -> None:
    with Store(database) as store:
        runs = []
        for number in range(8):
            run_id = store.create_run(info(f"bench-{number % 2}", f"SN-{number}"), [])
            store.finish_run(run_id, "passed")
            runs.append(run_id)
    numbers: list[str] = []
    failures: list[BaseException] = []

    def station_issues(mine: list[int]) -> None:
        try:
            with Store(database) as own:
                for run_id in mine:
                    numbers.append(registry.issue(own, [run_id]).number)
        except BaseException as error:
            failures.append(error)

    threads = [threading.Thread(target=station_issues, args=(runs[start::2],)) for start in (0, 1)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failures
    assert sorted(int(n.rsplit("-", 1)[1]) for n in numbers) == list(range(1, 9))
