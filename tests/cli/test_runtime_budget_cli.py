"""`npo run --sim` of stage 2 under guarded acceptance, its tolerance set so that the series' error lies
within it by less than the U the run evaluates: the terminal says conditional pass, in Russian and in
English, and the protocol says which U the series were judged with (the same edge under simple acceptance
is a pass: tests/engine/test_runtime_budgets.py). The simulator's stepped clock
repeats a seed's readings, so the first run (simple acceptance, a wide tolerance) finds the edge."""

from __future__ import annotations

import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from app.procedures.shipped import procedure_path

NPO = str(Path(sys.executable).with_name("npo"))
SHORT_STAGE2 = ["turns=1", "speeds_dps=[6]", "delays_s=[0]", "noise_levels_v=[0.002]", "repeats=1", "azimuths_deg=[0]"]


def npo_run(folder: Path, procedure: str, lang: str, tolerance: float) -> subprocess.CompletedProcess[str]:
    parameters = [
        arg for value in [*SHORT_STAGE2, f"azimuth_tolerance_deg={tolerance!r}"] for arg in ("--param", value)
    ]
    command = [NPO, "run", procedure, "--sim", "--operator-sim", "--seed", "7", "--lang", lang]
    command += ["--device", "SN-12", "--operator", "Simulated", "--db", str(folder / "npo.sqlite"), *parameters]
    command += ["--calibration-override", "a test of the run's budgets"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=folder)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


@pytest.mark.slow
def test_the_terminal_says_a_series_within_its_u_of_the_limit_is_a_conditional_pass(tmp_path: Path) -> None:
    text = procedure_path("stage2_eps_n").read_text(encoding="utf-8")
    (tmp_path / "guarded.yaml").write_text(text.replace("\ninstruments:", "\ndecision_rule: guarded\ninstruments:", 1))
    npo_run(tmp_path, "stage2_eps_n", "en", 1.0)
    with sqlite3.connect(tmp_path / "npo.sqlite") as conn:
        error, expanded = conn.execute(
            "SELECT m.value, m.expanded_uncertainty FROM measurements m JOIN steps s ON s.id = m.step_id "
            "WHERE s.path LIKE '%check_azimuth'"
        ).fetchone()
    assert expanded is not None and expanded > 0.0
    edge = abs(error) + expanded / 2
    for lang, verdict, summary in (
        ("en", "conditional pass", "conditional pass (within the guard band): 1"),
        ("ru", "условно годен", "условно годен (в защитной полосе): 1"),
    ):
        done = npo_run(tmp_path, "guarded.yaml", lang, edge)
        lines = done.stdout.splitlines()
        # the check's value, on the line under its step's
        check = {"en": "Azimuth error", "ru": "Погрешность азимута"}[lang]
        line = lines[next(i for i, line in enumerate(lines) if re.match(rf"\[\d+/\d+\] .* · {check}$", line)) + 1]
        assert line.endswith(f" {verdict}"), line
        assert summary in done.stdout
    report = [NPO, "report", "3", "--db", str(tmp_path / "npo.sqlite"), "--format", "html", "--lang", "ru"]
    issued = subprocess.run([*report, "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert issued.returncode == 0, issued.stdout + issued.stderr
    (html,) = tmp_path.glob("*.ru.html")
    shown = html.read_text(encoding="utf-8")
    assert "Каждая серия оценена во время прогона с напечатанным U" in shown
    assert "условно соответствует" in shown
