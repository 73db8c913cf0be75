"""The protocol's sections: each is found in its registry, and a stage procedure that lacks what its
section reads is refused before it runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app.cli.main import main
from app.procedures.shipped import procedure_path
from app.reports.sections.registry import FALLBACK, SECTIONS, section_for


def test_every_stage_has_its_section_and_the_others_their_checks() -> None:
    assert {"stage1_calibration", "stage2_eps_n", "stage3_kpa5"} <= set(SECTIONS)
    assert section_for("campaign") is FALLBACK and FALLBACK.template == "_checks.html.j2"
    for name in SECTIONS:
        assert main(["validate", str(procedure_path(name))]) == 0


@pytest.mark.parametrize(
    "stage, renames, message",
    [
        (
            "stage2_eps_n",
            [("      - id: reference\n", "      - id: gyro_reference\n")],
            r":1:1: the protocol's stage 2 section reads the step 'azimuths.reference', which is missing",
        ),
        (
            "stage2_eps_n",
            [
                ("    name: eps_n\n", "    name: epsilon\n"),
                ("$eps_n}", "$epsilon}"),
                ("{series: $eps_n,", "{series: $epsilon,"),
            ],
            r":\d+:13: the protocol's stage 2 section reads 'azimuths.conditions.series' as series named 'eps_n', "
            "not 'epsilon'",
        ),
        (
            "stage3_kpa5",
            [("accel_scale_v_per_ms2", "accel_k_v_per_ms2")],
            r":1:1: the protocol's stage 3 section reads the parameter 'accel_scale_v_per_ms2', which is missing",
        ),
        (
            "stage1_calibration",
            [("  - id: dusy_scale_trim\n", "  - id: dusy_trim_of_scale\n")],
            r":1:1: the protocol's stage 1 section reads the step 'dusy_scale_trim', which is missing",
        ),
    ],
)
def test_a_renamed_step_is_an_error_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], stage: str, renames: list[tuple[str, str]], message: str
) -> None:
    """Each procedure stays valid in itself (its references follow the renaming): only its section
    notices that it no longer finds what it reads."""
    text = procedure_path(stage).read_text(encoding="utf-8")
    for old, new in renames:
        assert old in text
        text = text.replace(old, new)
    renamed = tmp_path / f"{stage}.yaml"
    renamed.write_text(text, encoding="utf-8")
    assert main(["validate", str(renamed)]) == 2
    assert re.search(re.escape(str(renamed)) + message, capsys.readouterr().err)
    db = tmp_path / "db.sqlite"
    assert (
        main(["run", str(renamed), "--sim", "--operator-sim", "--device", "X", "--operator", "Y", "--db", str(db)]) == 2
    )
    assert not db.exists(), "refused before anything ran"
