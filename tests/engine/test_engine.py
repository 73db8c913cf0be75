"""The engine on steps that need no instrument: order, states, values, records, operator choices."""

from __future__ import annotations

from pathlib import Path

from support.engine_support import start

from app.engine.controls import Controls
from app.engine.events import StepStarted
from app.procedures.loader import load
from drivers.operator import ScriptedOperator


def procedure(tmp_path: Path, steps: str, parameters: str = "  limit: {value: 10}\n", instruments: str = "[]"):
    path = tmp_path / "p.yaml"
    path.write_text(
        f"schema: npo-procedure/1\nid: trial\nversion: '1'\ntitle: Trial\n"
        f"instruments: {instruments}\nparameters:\n{parameters}steps:\n{steps}",
        encoding="utf-8",
    )
    return load(path)


STEPS = """\
  - id: hello
    kind: instruction
    text: {ru: "Начните", en: "Begin"}
  - id: temperature
    kind: entry
    prompt: {en: "Room temperature", ru: "Температура"}
    unit: °C
    low: 10
    high: 35
    key: temperature_c
    name: temperature
  - id: matrix
    kind: loop
    matrix: {a: [1, 2], b: [10, 20]}
    repeats: 2
    steps:
      - id: note
        kind: instruction
        text: "a = {a}, b = {b}, repeat {repeat}"
      - id: error
        kind: compute
        function: angle_error
        inputs: {computed_deg: $b, reference_deg: $a}
        name: e
      - id: check
        kind: check
        value: $e.error_deg
        low: 0
        high: $limit
        source: provisional
        unit: deg
"""


def answers(question):
    if question.key == "temperature_c":
        return answers.queue.pop(0)
    return True


def test_a_run_goes_through_every_step_and_records_it(tmp_path: Path, store) -> None:
    answers.queue = ["hot", "50", "21.5"]  # a word and a value above the limit are re-asked
    operator = ScriptedOperator(answers)
    proc = procedure(tmp_path, STEPS)
    session, run_id = start(store, proc, operator)
    events = []
    session.listener = events.append
    result = session.run(proc, run_id)
    shown = store.show_run(run_id)
    paths = [s["path"] for s in shown["steps"]]
    assert paths[:2] == ["hello", "temperature"]
    assert paths[2] == "matrix[1].note" and paths[-1] == "matrix[8].check" and len(paths) == 2 + 8 * 3
    # a=1,b=10 passes (9 ≤ 10); a=1,b=20 fails (19 > 10) and so on: half the checks fail
    checks = [m for m in shown["measurements"] if m["verdict"] is not None]
    assert [m["verdict"] for m in checks] == ["pass", "pass", "fail", "fail"] * 2
    assert checks[0]["low"] == 0 and checks[0]["high"] == 10 and checks[0]["unit"] == "deg"
    temperature = [m for m in shown["measurements"] if m["name"] == "temperature"]
    assert temperature[0]["value"] == 21.5 and temperature[0]["unit"] == "°C"
    assert result.status == "failed" and shown["status"] == "failed"
    refused = [t for t in operator.transcript if t.refused]
    assert len(refused) == 2
    notes = [t.prompt for t in operator.transcript if t.prompt.startswith("a = ")]
    assert notes[0] == "a = 1, b = 10, repeat 1" and notes[1] == "a = 1, b = 10, repeat 2"
    started = [e for e in events if isinstance(e, StepStarted)]
    assert started[0].index == 1 and started[0].total == 26
    assert started[-1].loops == (("loop (matrix)", 8, 8),)


def test_a_declined_instruction_fails_the_step(tmp_path: Path, store) -> None:
    proc = procedure(tmp_path, "  - id: hello\n    kind: instruction\n    text: Begin\n")
    session, run_id = start(store, proc, ScriptedOperator([False, "next"]))
    assert session.run(proc, run_id).status == "failed"
    assert store.show_run(run_id)["steps"][0]["state"] == "failed"


def test_a_failed_step_may_be_retried(tmp_path: Path, store) -> None:
    proc = procedure(tmp_path, "  - id: hello\n    kind: instruction\n    text: Begin\n")
    operator = ScriptedOperator([False, "retry", True])
    session, run_id = start(store, proc, operator)
    assert session.run(proc, run_id).status == "passed"
    steps = store.show_run(run_id)["steps"]
    assert [(s["attempt"], s["state"]) for s in steps] == [(1, "failed"), (2, "passed")]
    assert [t.key for t in operator.transcript if t.kind == "choice"] == ["engine.on_fail"]


ABORTING = """\
  - id: value
    kind: entry
    prompt: Value
    name: v
  - id: check
    kind: check
    value: $v
    high: 1
    source: provisional
    on_fail: abort
  - id: never
    kind: instruction
    text: never reached
"""


def test_a_failed_check_marked_abort_ends_the_run(tmp_path: Path, store) -> None:
    proc = procedure(tmp_path, ABORTING)
    session, run_id = start(store, proc, ScriptedOperator([5]))
    assert session.run(proc, run_id).status == "aborted"
    shown = store.show_run(run_id)
    assert [s["path"] for s in shown["steps"]] == ["value", "check"]
    assert any(entry["kind"] == "abort" for entry in shown["log"])


def test_pause_then_skip_records_the_reason(tmp_path: Path, store) -> None:
    proc = procedure(
        tmp_path,
        "  - id: one\n    kind: instruction\n    text: One\n  - id: two\n    kind: instruction\n    text: Two\n",
    )
    controls = Controls()

    def answer(question):
        if question.key == "engine.paused":
            return "skip"
        if question.key == "engine.skip_reason":
            return "the lamp is broken"
        controls.request("pause")  # the operator presses pause while on step one
        return True

    session, run_id = start(store, proc, ScriptedOperator(answer))
    session.controls = controls
    result = session.run(proc, run_id)
    steps = {s["path"]: s for s in store.show_run(run_id)["steps"]}
    assert steps["one"]["state"] == "passed"
    assert steps["two"]["state"] == "skipped" and steps["two"]["note"] == "the lamp is broken"
    assert result.status == "passed"


def test_abort_request_between_steps(tmp_path: Path, store) -> None:
    proc = procedure(
        tmp_path,
        "  - id: one\n    kind: instruction\n    text: One\n  - id: two\n    kind: instruction\n    text: Two\n",
    )
    controls = Controls()

    def answer(question):
        controls.request("abort")
        return True

    session, run_id = start(store, proc, ScriptedOperator(answer))
    session.controls = controls
    assert session.run(proc, run_id).status == "aborted"
    assert [s["path"] for s in store.show_run(run_id)["steps"]] == ["one"]


def test_a_missing_value_fails_the_step_that_needs_it(tmp_path: Path, store) -> None:
    steps = """\
  - id: bad
    kind: compute
    function: level_azimuth
    inputs: {eps_n_deg: $text}
    name: az
  - id: check
    kind: check
    value: $az.psi_deg
    low: 0
    source: provisional
"""
    proc = procedure(tmp_path, steps, parameters="  text: {value: [1]}\n")
    session, run_id = start(store, proc, ScriptedOperator(["next"]))
    assert session.run(proc, run_id).status == "failed"
    steps = {s["path"]: s for s in store.show_run(run_id)["steps"]}
    assert steps["bad"]["state"] == "failed" and "level_azimuth" in steps["bad"]["error"]
    assert steps["check"]["state"] == "failed" and "$az.psi_deg is not available" in steps["check"]["error"]
