"""The terminal tells a conditional pass from a plain one: the check's line, the run's summary in the
run's language, and `npo runs show` with the check's U and rule."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROCEDURE = """\
schema: npo-procedure/1
id: rules
version: '1'
title: {ru: Правила, en: Rules}
instruments: []
steps:
  - id: reading
    kind: entry
    prompt: {ru: Отсчёт, en: Reading}
    unit: deg
    name: reading
  - id: guarded
    kind: check
    value: $reading
    nominal: 0
    tolerance: 0.5
    unit: deg
    source: provisional
    rule: guarded
    standard_uncertainty: 0.05
"""
STATION = "site: {name: Test lab, latitude_deg: 55.75, height_m: 150, gravity: seed, lang: en}\ninstruments: {}\n"


def npo(tmp_path: Path, *args: str, answer: str = "") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli.main", *args],
        cwd=tmp_path,
        input=answer,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


@pytest.mark.parametrize(
    ("lang", "reading", "verdict", "summary"),
    [
        ("en", "0.45", "conditional pass", "conditional pass (within the guard band): 1, guarded; not a plain pass"),
        ("ru", "0.45", "условно годен", "условно годен (в защитной полосе): 1 — guarded; это не безусловное «пройден»"),
        ("en", "0.35", "pass", None),
    ],
)
def test_a_conditional_pass_is_said_so(tmp_path: Path, lang: str, reading: str, verdict: str, summary: str | None):
    (tmp_path / "rules.yaml").write_text(PROCEDURE, encoding="utf-8")
    (tmp_path / "station.yaml").write_text(STATION, encoding="utf-8")
    run = ["run", "rules.yaml", "--station", "station.yaml", "--device", "SN-1", "--operator", "T"]
    done = npo(tmp_path, *run, "--db", "npo.sqlite", "--lang", lang, answer=f"{reading}\n")
    assert done.returncode == 0, done.stdout + done.stderr
    # the check's value, on the line under its step's (which names it)
    check_line = next(line for line in done.stdout.splitlines() if re.match(r"\s+-?\d", line))
    assert check_line.endswith(f" {verdict}"), check_line
    if summary is None:
        assert "guard band" not in done.stdout
    else:
        assert summary in done.stdout
    shown = npo(tmp_path, "runs", "show", "1", "--db", "npo.sqlite").stdout
    row = [line for line in shown.splitlines() if line.strip().startswith("guarded ")][-1]  # the checks' table
    assert row.split()[-3:] == ["0.1000°", "guarded", "conditional" if summary else "pass"], row
