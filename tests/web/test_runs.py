"""The run manager without a browser: one active run, answers, pause and skip, abort, who did each
step, a server stop that leaves the run resumable, the start page's parameters."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.engine_support import NO_INSTRUMENTS

from app.errors import NpoError
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.station import parse_station
from app.storage.store import Store
from app.web.operator import Verdict
from app.web.runs import Actor, ConsoleBusy, RunManager, parse_overrides, yaml_text

PROCEDURE = Path(__file__).parent / "procedures" / "console_test.yaml"
IVANOV = Actor("ivanov", True)
PETROV = Actor("petrov", True)


@pytest.fixture
def manager(database: Path | str):
    manager = RunManager(database, parse_station(NO_INSTRUMENTS, "test-station.yaml"))
    yield manager
    manager.shutdown(timeout_s=5)


def wait_question(manager: RunManager, key: str, timeout_s: float = 5.0):
    def asked() -> bool:
        live = manager.active
        pending = live.operator.pending if live is not None else None
        return pending is not None and pending.question.key == key

    assert manager.wait_until(asked, timeout_s), f"no question {key!r}: {manager.snapshot()}"
    return manager.active.operator.pending


def answer(manager: RunManager, key: str, value: str, actor: Actor = IVANOV) -> Verdict:
    return manager.answer(wait_question(manager, key).id, value, actor)


def wait_finished(manager: RunManager) -> dict:
    assert manager.wait_until(lambda: manager.live is not None and manager.live.finished, 10), manager.snapshot()
    return manager.snapshot()


def start(manager: RunManager, actor: Actor = IVANOV, **overrides) -> int:
    return manager.start(load(PROCEDURE), "SN-1", actor.name, overrides, "en", actor)


def test_a_run_answered_from_the_console_passes_and_records_who_did_each_step(manager: RunManager) -> None:
    run_id = start(manager)
    assert manager.active is not None and manager.active.run_id == run_id
    assert answer(manager, "instruction.mount", "y").status == "accepted"
    assert answer(manager, "entry.u", "1.5", PETROV).status == "accepted"
    assert answer(manager, "entry.angle", "12° 30′").status == "accepted"
    wait_question(manager, "entry.u")
    snap = manager.snapshot()
    assert snap["chain"][0]["cells"][0].state == "passed" and snap["chain"][0]["cells"][1].current
    answer(manager, "entry.u", "2")
    answer(manager, "entry.angle", "359.5")
    snap = wait_finished(manager)
    assert snap["state"] == "passed" and manager.active is None
    with Store(manager.db_path) as store:
        info = store.show_run(run_id)
    assert info["status"] == "passed"
    assert [m["value"] for m in info["measurements"] if m["name"] == "angle"] == [12.5, 359.5]
    who = manager.accounts.step_users(run_id)
    by_path = {step["path"]: who[step["id"]] for step in info["steps"]}
    assert by_path["mount"] == [{"user": "ivanov", "signed_in": True, "answers": 1}]
    assert by_path["points[1].u"] == [{"user": "petrov", "signed_in": True, "answers": 1}]
    assert by_path["points[1].check_u"] == [{"user": "ivanov", "signed_in": True, "answers": 0}], (
        "a step that asks nothing is attended by the last to answer"
    )
    assert [a["action"] for a in manager.accounts.actions(run_id)][:2] == ["start", "answer"]


def test_one_active_run_per_station(manager: RunManager) -> None:
    run_id = start(manager)
    wait_question(manager, "instruction.mount")
    with pytest.raises(ConsoleBusy) as busy:
        start(manager, PETROV)
    assert busy.value.run_id == run_id
    with Store(manager.db_path) as store:
        assert len(store.list_runs()) == 1
    manager.abort(IVANOV)
    wait_finished(manager)
    assert start(manager, PETROV) == run_id + 1, "free again once the run has ended"


def test_a_bad_entry_is_refused_and_the_question_asked_again(manager: RunManager) -> None:
    start(manager)
    answer(manager, "instruction.mount", "y")
    verdict = answer(manager, "entry.u", "12")
    assert verdict.status == "refused" and verdict.reason == "12 V is above the upper limit 10 V"
    again = wait_question(manager, "entry.u")
    assert again.refused == verdict.reason
    assert manager.answer(again.id, "3", IVANOV).status == "accepted"
    refused = [a for a in manager.accounts.actions(manager.active.run_id) if a["action"] == "refused"]
    assert len(refused) == 1 and "above the upper limit" in refused[0]["detail"]


def test_pause_then_skip_with_a_reason(manager: RunManager) -> None:
    run_id = start(manager)
    answer(manager, "instruction.mount", "y")
    wait_question(manager, "entry.u")
    assert manager.pause(IVANOV)
    wait_question(manager, "engine.paused")
    assert manager.snapshot()["state"] == "paused"
    assert not manager.pause(IVANOV), "already waiting for the operator's decision"
    answer(manager, "engine.paused", "skip")
    answer(manager, "engine.skip_reason", "the probe is broken")
    answer(manager, "entry.angle", "10")
    answer(manager, "entry.u", "1")
    answer(manager, "entry.angle", "20")
    snap = wait_finished(manager)
    assert snap["state"] == "failed", "the check of the skipped entry cannot pass"
    with Store(manager.db_path) as store:
        steps = store.show_run(run_id)["steps"]
    u = [s for s in steps if s["path"] == "points[1].u"]
    assert [s["state"] for s in u] == ["aborted", "skipped"] and u[-1]["note"] == "the probe is broken"


def test_abort_at_a_question_ends_the_run_aborted(manager: RunManager) -> None:
    run_id = start(manager)
    answer(manager, "instruction.mount", "y")
    wait_question(manager, "entry.u")
    assert manager.abort(PETROV)
    assert wait_finished(manager)["state"] == "aborted"
    with Store(manager.db_path) as store:
        info = store.show_run(run_id)
    assert info["status"] == "aborted"
    assert any(entry["kind"] == "abort" for entry in info["log"])
    assert [a["user_name"] for a in manager.accounts.actions(run_id) if a["action"] == "abort"] == ["petrov"]


def test_a_server_stop_leaves_the_run_interrupted_and_resumable(tmp_path: Path) -> None:
    station = parse_station(NO_INSTRUMENTS, "test-station.yaml")
    first = RunManager(tmp_path / "npo.sqlite", station)
    run_id = start(first)
    answer(first, "instruction.mount", "y")
    answer(first, "entry.u", "1")
    wait_question(first, "entry.angle")
    first.shutdown(timeout_s=5)
    assert first.live is not None and first.live.state == "interrupted"
    second = RunManager(tmp_path / "npo.sqlite", station)
    try:
        with Store(second.db_path) as store:
            info = store.show_run(run_id)
            assert info["status"] == "interrupted", "the stopped console owns it no more"
            assert [(s["path"], s["state"], s["note"]) for s in info["steps"]][-1] == (
                "points[1].angle",
                "aborted",
                "interrupted: the console is shutting down",
            )
        assert second.resume(run_id, PETROV) == run_id
        # interrupted in the middle of points[1]: the iteration runs again from its first step
        answer(second, "entry.u", "1.5", PETROV)
        answer(second, "entry.angle", "45", PETROV)
        answer(second, "entry.u", "2", PETROV)
        answer(second, "entry.angle", "46", PETROV)
        assert wait_finished(second)["state"] == "passed"
        assert [a["action"] for a in second.accounts.actions(run_id)].count("resume") == 1
        with Store(second.db_path) as store:
            info = store.show_run(run_id)
            assert [(r["group_path"], r["interrupted"], r["superseded"]) for r in info["restarts"]] == [
                ("points[1]", "points[1].angle", 2)
            ]
            superseded = [(s["path"], s["state"]) for s in info["steps"] if s["superseded_by"]]
            assert superseded == [("points[1].u", "passed"), ("points[1].angle", "aborted")]
            assert store.final_measurements(run_id)["points[1].u"]["u"]["value"] == 1.5
            entered = [m["value"] for m in info["measurements"] if m["step_path"].endswith(".u")]
            assert entered == [1.5, 2.0], "the superseded entry of 1 is no measurement"
            assert store.final_states(run_id) == dict.fromkeys(
                ["mount", "points[1].u", "points[1].angle", "points[1].check_u"]
                + ["points[2].u", "points[2].angle", "points[2].check_u"],
                "passed",
            )
    finally:
        second.shutdown(timeout_s=5)


def test_a_finished_run_cannot_be_resumed(manager: RunManager) -> None:
    run_id = start(manager)
    manager.abort(IVANOV)
    wait_finished(manager)
    with pytest.raises(NpoError, match="only an interrupted run"):
        manager.resume(run_id, IVANOV)


def test_the_start_pages_parameters() -> None:
    procedure = load(PROCEDURE)
    assert yaml_text(procedure.parameters["points"].default) == "[1, 2]"
    assert parse_overrides(procedure, {"points": "[1, 2]", "limit": "5.0"}) == {}, "defaults are not overrides"
    assert parse_overrides(procedure, {"points": "[3]", "limit": "2"}) == {"points": [3], "limit": 2}
    with pytest.raises(NpoError, match="points: '3' is not a non-empty list"):
        parse_overrides(procedure, {"points": "3"})
    with pytest.raises(NpoError, match="limit: 'high' is not a number"):
        parse_overrides(procedure, {"limit": "high"})
    with pytest.raises(NpoError, match="no parameter 'turns'"):
        parse_overrides(procedure, {"turns": "3"})


def test_a_bench_fault_at_the_start_leaves_the_console_free(tmp_path: Path) -> None:
    station = parse_station(NO_INSTRUMENTS, "test-station.yaml")
    manager = RunManager(tmp_path / "npo.sqlite", station)
    try:
        stage3 = load(procedure_path("stage3_kpa5"))
        with pytest.raises(NpoError, match="the station has no instrument"):
            manager.start(stage3, "SN-1", "ivanov", {}, "en", IVANOV, "a test of the console, not of the device")
        assert manager.active is None
        assert start(manager) >= 1
    finally:
        manager.shutdown(timeout_s=5)
