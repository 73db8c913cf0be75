"""The `group` step: the steps it holds are one unit of re-execution, as a loop's iteration is. A run
interrupted in its middle restarts it from its first step, the attempts made in it superseded; the
values its steps produce are used after it as if it were not there."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.engine_support import empty_bench
from support.postgres import Cluster

from app.engine.controls import Stopped
from app.engine.plan import expand, parameters_of
from app.procedures.loader import load
from app.session import Session
from app.storage.journal import JournaledStore
from app.storage.store import Store
from drivers.operator import ScriptedOperator

PROCEDURE = """\
schema: npo-procedure/1
id: grouped
version: "1"
title: Grouped
instruments: []
steps:
  - id: begin
    kind: instruction
    text: Begin
  - id: mounted
    kind: group
    title: {ru: "В одном положении", en: "In one mounting"}
    steps:
      - id: first
        kind: entry
        prompt: First reading
        key: first
        name: first
      - id: rows
        kind: loop
        rows: [{k: 1}, {k: 2}]
        steps:
          - id: second
            kind: entry
            prompt: "Second reading {k}"
            key: second
            name: second
  - id: cells
    kind: loop
    rows: [{k: 1}]
    steps:
      - id: alone
        kind: instruction
        text: Outside the inner group
      - id: inner
        kind: group
        steps:
          - id: third
            kind: entry
            prompt: Third reading
            key: third
            name: third
  - id: after
    kind: compute
    function: angle_error
    inputs: {computed_deg: $first, reference_deg: 0}
    name: after
"""


def grouped(tmp_path: Path):
    path = tmp_path / "grouped.yaml"
    path.write_text(PROCEDURE, encoding="utf-8")
    return load(path)


def test_each_step_knows_its_group(tmp_path: Path) -> None:
    procedure = grouped(tmp_path)
    plan = expand(procedure, parameters_of(procedure))
    assert [(o.path, o.group) for o in plan] == [
        ("begin", ""),
        ("mounted.first", "mounted"),
        ("mounted.rows[1].second", "mounted"),  # a loop inside a group stays in it
        ("mounted.rows[2].second", "mounted"),
        ("cells[1].alone", "cells[1]"),
        ("cells[1].inner.third", "cells[1].inner"),  # a group inside an iteration is its own
        ("after", ""),
    ]


def answers(question) -> object:
    return {"first": 3.0, "second": 4.0, "third": 5.0}.get(question.key, True)


def stopped_at_second_reading_2(question) -> object:
    """The first process: stopped (as by SIGTERM) while the step ``mounted.rows[2].second`` asks."""
    if question.prompt == "Second reading 2":
        raise Stopped("the test stops it")
    return answers(question)


def test_a_group_interrupted_in_its_middle_runs_again_from_its_first_step(tmp_path: Path, database: Path | str) -> None:
    """On each engine (the restart marks attempts superseded: the one change a station makes to a step)."""
    procedure = grouped(tmp_path)
    with Store(database) as store:
        session = Session(store, empty_bench(ScriptedOperator(stopped_at_second_reading_2)))
        run_id = session.start(procedure, "SN-1", "Tester")
        with pytest.raises(Stopped):
            session.run(procedure, run_id)
        assert store.show_run(run_id)["status"] == "interrupted"

        operator = ScriptedOperator(answers)
        session = Session(store, empty_bench(operator))
        resumed = session.resume(run_id)
        assert session.run(resumed, run_id).status == "passed"
        asked = [entry.key for entry in operator.transcript if entry.key in ("first", "second", "third")]
        info = store.show_run(run_id)
        attempts = [(s["path"], s["state"], bool(s["superseded_by"])) for s in info["steps"]]
        measured = store.final_measurements(run_id)
    assert asked == ["first", "second", "second", "third"], "the group asked again from its first step"
    assert [(r["group_path"], r["interrupted"], r["superseded"]) for r in info["restarts"]] == [
        ("mounted", "mounted.rows[2].second", 3)
    ]
    assert attempts[:5] == [
        ("begin", "passed", False),
        ("mounted.first", "passed", True),
        ("mounted.rows[1].second", "passed", True),
        ("mounted.rows[2].second", "aborted", True),
        ("mounted.first", "passed", False),
    ]
    assert measured["after"]["after.error_deg"]["value"] == pytest.approx(3.0), "$first is known after the group"


def test_a_restart_and_a_stop_reach_the_lab_server_through_the_journal(tmp_path: Path, postgres: Cluster) -> None:
    """A station writing to a server journals the interruption and the restart too: the server's record
    of the run supersedes the same attempts and counts each step once."""
    url = postgres.new_database()
    procedure = grouped(tmp_path)
    with JournaledStore(tmp_path / "journal.sqlite", url, "bench-g") as store:
        session = Session(store, empty_bench(ScriptedOperator(stopped_at_second_reading_2)))
        run_id = session.start(procedure, "SN-1", "Tester")
        with pytest.raises(Stopped):
            session.run(procedure, run_id)
        session = Session(store, empty_bench(ScriptedOperator(answers)))
        assert session.run(session.resume(run_id), run_id).status == "passed"
        run_uuid = store.run_row(run_id)["run_uuid"]
    with Store(url) as server:
        server_id = server.conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run_uuid,)).fetchone()[0]
        info = server.show_run(server_id)
        states = server.final_states(server_id)
    assert info["status"] == "passed" and set(states.values()) == {"passed"} and len(states) == 7
    assert [(r["group_path"], r["superseded"]) for r in info["restarts"]] == [("mounted", 3)]
    assert [s["path"] for s in info["steps"] if s["superseded_by"]] == [
        "mounted.first",
        "mounted.rows[1].second",
        "mounted.rows[2].second",
    ]
    assert [e["kind"] for e in info["log"]].count("interrupt") == 1
