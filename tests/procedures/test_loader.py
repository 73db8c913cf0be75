"""Procedures: the shipped ones load; every fault is named with file, line and column."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.cli.main import main
from app.engine.plan import expand, parameters_of
from app.procedures.loader import load
from app.procedures.nodes import ProcedureError
from app.procedures.shipped import PROCEDURES_DIR

PROCEDURES = PROCEDURES_DIR

HEAD = """\
schema: npo-procedure/1
id: demo
version: "1"
title: {ru: Проба, en: Trial}
instruments: [voltmeter_x, sa1, platform]
parameters:
  samples: {value: 5}
steps:
"""


def write(tmp_path: Path, body: str, head: str = HEAD) -> Path:
    path = tmp_path / "proc.yaml"
    path.write_text(head + body, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", ["stage1_calibration", "stage2_eps_n", "stage3_kpa5", "campaign"])
def test_shipped_procedures_load(name: str) -> None:
    procedure = load(PROCEDURES / f"{name}.yaml")
    assert procedure.title.ru and procedure.title.en
    assert len(procedure.sha256) == 64


def test_stage3_has_the_72_positions_of_the_method() -> None:
    procedure = load(PROCEDURES / "stage3_kpa5.yaml")
    plan = expand(procedure, parameters_of(procedure))
    stands = [o for o in plan if o.step.id == "stand"]
    assert len(stands) == 72
    positions = {
        (o.loops[0].bindings["psi_deg"], o.loops[0].bindings["theta_deg"], o.loops[0].bindings["phi_deg"])
        for o in stands
    }
    assert {p[0] for p in positions} == set(range(0, 360, 45))
    assert {p[1] for p in positions} == {p[2] for p in positions} == {-15, 0, 15}
    assert stands[11].path == "positions[12].stand"


def test_campaign_includes_the_three_stages() -> None:
    campaign = load(PROCEDURES / "campaign.yaml")
    assert [c.id for c in campaign.children.values()] == ["stage1_calibration", "stage2_eps_n", "stage3_kpa5"]


CASES = [
    ("  - id: a\n    kind: instruction\n    text: hi\n    colour: red\n", 12, 13, "unknown key 'colour'"),
    ("  - id: a\n    kind: teleport\n", 10, 11, "unknown step kind 'teleport'"),
    (
        "  - id: a\n    kind: measure\n    instrument: voltmeter_x\n    samples: many\n    name: u\n",
        12,
        14,
        "expected a whole number",
    ),
    ("  - id: a\n    kind: measure\n    instrument: voltmeter_y\n    name: u\n", 9, 5, "does not declare"),
    (
        "  - id: a\n    kind: compute\n    function: teleport\n    inputs: {x: 1}\n    name: c\n",
        9,
        5,
        "unknown function 'teleport'",
    ),
    (
        "  - id: a\n    kind: check\n    value: $nothing\n    low: 0\n    source: provisional\n",
        11,
        12,
        "$nothing names nothing produced before this point",
    ),
    ("  - id: a\n    kind: check\n    value: $samples\n", 9, 5, "needs limits"),
    (
        "  - id: a\n    kind: set\n    instrument: sa1\n    action: position\n    value: b\n",
        9,
        5,
        "takes one of a, omega",
    ),
    ("  - id: a\n    kind: set\n    instrument: sa1\n    action: explode\n", 9, 5, "has no set action 'explode'"),
    (
        "  - id: a\n    kind: instruction\n    text: hi\n  - id: a\n    kind: instruction\n    text: ho\n",
        12,
        9,
        "used twice",
    ),
    ("  - id: a\n    kind: instruction\n    text: {de: hallo}\n", 11, 16, "unknown language 'de'"),
    ("  - id: a\n    kind: instruction\n    text: 'Set {psi}'\n", 9, 5, "shows {psi}"),
    (
        "  - id: m\n    kind: measure\n    instrument: voltmeter_x\n    name: u\n"
        "  - id: c\n    kind: check\n    value: $u.mean\n    low: 0\n    source: provisional\n",
        15,
        12,
        "has no field 'mean'",
    ),
    (
        "  - id: l\n    kind: loop\n    matrix: {k: [1, 2]}\n    steps:\n"
        "      - id: m\n        kind: measure\n        instrument: voltmeter_x\n        name: u\n"
        "  - id: c\n    kind: check\n    value: $u\n    low: 0\n    source: provisional\n",
        19,
        12,
        "$u names nothing",
    ),
    (
        "  - id: s\n    kind: series\n    turns: 1\n    speed_dps: 6\n    name: e\n    sampling: triggered\n",
        9,
        5,
        "samples on the drive's triggers but names no voltmeter: add 'sample: voltmeter_y'",
    ),
    (
        "  - id: s\n    kind: series\n    turns: 1\n    speed_dps: 6\n    name: e\n    sample: voltmeter_x\n"
        "    sampling: sometimes\n",
        15,
        15,
        "expected one of clock, triggered",
    ),
]


@pytest.mark.parametrize("body, line, column, message", CASES)
def test_errors_name_file_line_and_column(tmp_path: Path, body: str, line: int, column: int, message: str) -> None:
    path = write(tmp_path, body)
    with pytest.raises(ProcedureError) as raised:
        load(path)
    text = str(raised.value)
    assert f"{path}:{line}:{column}: " in text and message in text, text


def test_all_problems_are_reported_at_once(tmp_path: Path) -> None:
    path = write(tmp_path, "  - id: a\n    kind: instruction\n    txt: hi\n  - id: B\n    kind: nothing\n")
    with pytest.raises(ProcedureError) as raised:
        load(path)
    assert len(raised.value.problems) >= 3


@pytest.mark.parametrize(
    "text, message",
    [
        ("steps: [\n", "not valid YAML"),
        ("", "the file is empty"),
        ("- 1\n- 2\n", "a procedure is a mapping"),
        ("id: x\n", "lacks 'version'"),
    ],
)
def test_malformed_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ProcedureError, match=message):
        load(path)


def test_missing_file_and_included_file(tmp_path: Path) -> None:
    with pytest.raises(ProcedureError, match="no such procedure file"):
        load(tmp_path / "none.yaml")
    path = write(tmp_path, "  - id: s\n    kind: procedure\n    file: gone.yaml\n")
    with pytest.raises(ProcedureError, match=r"proc.yaml:9:5: the procedure file .*gone.yaml does not exist"):
        load(path)


def test_npo_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = str(PROCEDURES / "stage2_eps_n.yaml")
    bad = str(write(tmp_path, "  - id: a\n    kind: teleport\n"))
    assert main(["validate", good]) == 0
    assert "ok" in capsys.readouterr().out
    assert main(["validate", good, bad]) == 2
    captured = capsys.readouterr()
    assert f"{bad}:10:11: unknown step kind" in captured.err and "Traceback" not in captured.err
