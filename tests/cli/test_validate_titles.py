"""`npo validate` warns of a step the operator would see by its kind and id, or in one language only,
and still accepts the procedure; the shipped procedures give no such warning."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.cli.main import main

CUSTOM = """\
schema: npo-procedure/1
id: custom
version: "1"
title: {ru: "Своя методика", en: "A custom procedure"}
instruments: [voltmeter_x]
steps:
  - id: u_x
    kind: measure
    instrument: voltmeter_x
    samples: 2
    name: u_x
  - id: note
    kind: instruction
    title: "Read the voltmeter"
    text: {ru: "Снимите отсчёт", en: "Take the reading"}
  - id: done
    kind: instruction
    title: {ru: "Конец", en: "The end"}
    text: {ru: "Готово", en: "Done"}
"""


def test_a_step_without_a_title_in_both_languages_is_warned_of_not_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "custom.yaml"
    path.write_text(CUSTOM, encoding="utf-8")
    assert main(["validate", str(path)]) == 0
    out, err = capsys.readouterr()
    assert "custom.yaml: ok — custom 1, 3 steps" in out
    warnings = err.splitlines()
    assert len(warnings) == 2, err
    assert (
        f"warning: {path}:7:5: 'u_x' has no title in both languages: shown as измерение (u_x) / measurement (u_x)"
        in err
    )
    assert f"{path}:12:5: 'note' has no title in both languages: shown as Read the voltmeter" in err


def test_the_shipped_procedures_validate_without_a_warning(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "campaign", "stage1_calibration", "stage2_eps_n", "stage3_kpa5"]) == 0
    out, err = capsys.readouterr()
    assert out.count(": ok — ") == 4 and err == "", err
