"""What a new user meets first, from the command line: one database for both languages, one default
language, reading commands that refuse a database that is not there, tables whose columns do not run
together, numbers in one format, and on a terminal a live reading and the check after it on lines
of their own."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ONE_POSITION = ["--param", "psi_values=[90]", "--param", "theta_values=[0]", "--param", "phi_values=[0]"]


def npo(*args: str, cwd: Path | None = None, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli.main", *args],
        cwd=cwd,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT), "NPO_DB": ""},
    )


@pytest.mark.parametrize(
    "command",
    [
        ["runs", "list"],
        ["runs", "show", "1"],
        ["history", "calibrations"],
        ["history", "runs"],
        ["history", "plot", "--out", "trend.svg"],
        ["report", "1"],
        ["report", "--verify", "NPO-2026-0001.ru.pdf"],
        ["users", "list"],
        ["resume", "1", "--sim"],
    ],
)
def test_a_reading_command_refuses_a_database_that_is_not_there(tmp_path: Path, command: list[str]) -> None:
    done = npo(*command, "--db", "missing.sqlite", cwd=tmp_path)
    assert done.returncode == 2, done
    assert "missing.sqlite: no such results database" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "missing.sqlite").exists(), "a reading command created the database"


def test_without_db_nothing_is_created_in_the_folder(tmp_path: Path) -> None:
    done = npo("runs", "list", cwd=tmp_path)
    assert done.returncode == 2 and "npo.sqlite: no such results database" in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def two_languages(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[subprocess.CompletedProcess[str]]]:
    """One database, the same procedure run in English and then with the default language."""
    folder = tmp_path_factory.mktemp("languages")
    command = ["run", "stage3_kpa5", "--sim", "--operator-sim", "--device", "SN-001", "--operator", "Ivanova"]
    command += ["--calibration-override", "a trial of the languages, no stage 1 needed"]
    languages = (["--lang", "en"], [])
    runs = [npo(*command, "--db", "npo.sqlite", "--quiet", *ONE_POSITION, *lang, cwd=folder) for lang in languages]
    return folder, runs


def test_a_database_accepts_a_procedure_in_the_other_language(two_languages) -> None:
    folder, runs = two_languages
    assert [done.returncode for done in runs] == [0, 0], [done.stderr for done in runs]
    assert "npo: creating the results database npo.sqlite" in runs[0].stderr
    assert "creating" not in runs[1].stderr
    with sqlite3.connect(folder / "npo.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM procedures").fetchone()[0] == 1, "one procedure in both languages"
        assert [row[0] for row in db.execute("SELECT lang FROM runs ORDER BY id")] == ["en", "ru"]


def test_npo_run_says_its_start_and_its_end_in_the_runs_language(two_languages) -> None:
    _, (english, russian) = two_languages
    assert "run 1 started: stage3_kpa5 1.1.1 on device SN-001" in english.stdout
    assert "run 1 (stage3_kpa5 1.1.1, device SN-001): passed" in english.stdout
    assert "прогон 2 начат: stage3_kpa5 1.1.1, прибор SN-001" in russian.stdout
    assert "прогон 2 (stage3_kpa5 1.1.1, прибор SN-001): пройден" in russian.stdout
    steps = re.search(r"^  \w+ \(\w+: (\d+)\)$", english.stdout, re.MULTILINE)
    assert steps is not None, english.stdout
    assert f"  шаги (пройден: {steps[1]})" in russian.stdout, "the same run's steps counted in Russian"
    assert "  результаты: npo.sqlite (npo runs show 2" in russian.stdout
    assert not re.search(r"\b(?:run|started|device|passed|steps|results)\b", russian.stdout), russian.stdout


def test_the_default_language_is_russian_and_npo_sim_agrees(two_languages, tmp_path: Path) -> None:
    folder, _ = two_languages
    shown = json.loads(npo("runs", "show", "2", "--db", "npo.sqlite", "--json", cwd=folder).stdout)
    assert shown["lang"] == "ru"
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli.main", "sim", "--station-out", "sim.yaml", "--port", "0"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "sim.yaml").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert re.search(r"^\s*lang: ru\b", (tmp_path / "sim.yaml").read_text(encoding="utf-8"), re.MULTILINE)
    finally:
        process.terminate()
        process.wait(20)


def test_runs_list_keeps_its_columns_apart_and_runs_show_its_numbers_short(two_languages) -> None:
    folder, _ = two_languages
    listed = npo("runs", "list", "--db", "npo.sqlite", cwd=folder).stdout.splitlines()
    header, rows = listed[0], listed[1:]
    assert len(rows) == 2
    for row in rows:
        cells = re.split(r"\s{2,}", row.strip())
        assert cells[1:4] == ["stage3_kpa5", "SN-001", "Ivanova"] and cells[5] == "passed", row
    starts = [header.index(name) for name in ("procedure", "device", "operator", "station", "status", "started")]
    assert all(row[start - 1] == " " for row in rows for start in starts), listed
    shown = npo("runs", "show", "1", "--db", "npo.sqlite", cwd=folder).stdout
    assert "psi_error_deg" in shown
    assert not re.search(r"\d\.\d{7,}", shown), "a number printed with every digit it has"


def test_on_a_terminal_a_live_reading_and_the_check_after_it_are_on_lines_of_their_own(tmp_path: Path) -> None:
    (tmp_path / "trim.yaml").write_text(
        """\
schema: npo-procedure/1
id: trim_once
version: "1"
title: {ru: "Подстройка нуля", en: "A zero trim"}
instruments: [voltmeter_x, sa1, trims]
steps:
  - id: sa1_a
    kind: set
    instrument: sa1
    action: position
    value: a
  - id: zero
    kind: adjust
    instrument: voltmeter_x
    resistor: ptna_x_zero
    nominal: 0
    tolerance: 1
    source: provisional
    unit: V
    name: zero
""",
        encoding="utf-8",
    )
    main, child = pty.openpty()
    command = [sys.executable, "-m", "app.cli.main", "run", "trim.yaml", "--sim", "--device", "SN-001"]
    process = subprocess.Popen(
        [*command, "--operator", "Ivanova", "--db", "npo.sqlite", "--lang", "en"],
        cwd=tmp_path,
        stdin=child,
        stdout=child,
        stderr=child,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    os.close(child)
    output = b""
    try:
        while process.poll() is None or select.select([main], [], [], 0.2)[0]:
            if select.select([main], [], [], 0.2)[0]:
                try:
                    output += os.read(main, 65536)
                except OSError:
                    break
    finally:
        process.wait(60)
        os.close(main)
    text = output.decode("utf-8", "replace")
    assert process.returncode == 0, text
    reading = re.search(r"\r(accelerometer X zero trim \(ПТНА_X\): [^\r\n]*? OK)\x1b\[K", text)
    assert reading, text
    after = text[reading.end() :]
    assert after.startswith(("\r\n", "\n")), f"the check ran into the live reading: {text[reading.start() :]!r}"
    assert re.search(r"^\s+-?\d+\.\d{5} V \[-1\.00000 … 1\.00000 V\] pass\r?$", after, re.MULTILINE), after
