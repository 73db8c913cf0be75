"""A run killed with SIGKILL resumes where it stopped: every finished step kept, none counted twice;
a row interrupted in its middle is run again from its first step (its earlier attempts superseded)."""

from __future__ import annotations

import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.engine_support import NO_INSTRUMENTS

NPO = str(Path(sys.executable).with_name("npo"))
ITERATIONS = 12

PROCEDURE = f"""\
schema: npo-procedure/1
id: resumable
version: "1"
title: Resumable
instruments: []
steps:
  - id: start
    kind: instruction
    text: Begin
  - id: rows
    kind: loop
    rows: [{", ".join(f"{{k: {k}}}" for k in range(1, ITERATIONS + 1))}]
    steps:
      - id: reading
        kind: entry
        prompt: "Reading {{k}}"
        unit: V
        name: reading
      - id: error
        kind: compute
        function: angle_error
        inputs: {{computed_deg: $reading, reference_deg: $k}}
        name: e
      - id: check
        kind: check
        value: $e.error_deg
        nominal: 0
        tolerance: 0.5
        source: provisional
"""


def finished_steps(db: Path) -> int:
    if not db.exists():
        return 0
    with sqlite3.connect(db) as conn:
        try:
            return conn.execute("SELECT COUNT(*) FROM steps WHERE state != 'running'").fetchone()[0]
        except sqlite3.OperationalError:
            return 0


def rows_done(db: Path) -> int:
    """The rows whose every step is committed: resume asks for the readings of the ones after them (a
    row interrupted in its middle is run again from its first step, its reading asked again)."""
    with sqlite3.connect(db) as conn:
        return conn.execute(
            "SELECT COUNT(*) FROM steps WHERE state = 'passed' AND path LIKE '%.check' AND superseded_by IS NULL"
        ).fetchone()[0]


def remaining_answers(db: Path) -> str:
    with sqlite3.connect(db) as conn:
        started = conn.execute("SELECT COUNT(*) FROM steps WHERE state = 'passed' AND path = 'start'").fetchone()[0]
    return ("" if started else "\n") + answers_from(rows_done(db) + 1)


def counted(conn: sqlite3.Connection) -> list[tuple[str, int]]:
    """Path → how many of its passed attempts count (not superseded by a restarted row)."""
    return conn.execute(
        "SELECT path, COUNT(*) FROM steps WHERE state = 'passed' AND superseded_by IS NULL GROUP BY path"
    ).fetchall()


def wait_for(condition, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.02)


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path, Path]:
    procedure, station = tmp_path / "resumable.yaml", tmp_path / "station.yaml"
    procedure.write_text(PROCEDURE, encoding="utf-8")
    station.write_text(NO_INSTRUMENTS, encoding="utf-8")
    return procedure, station, tmp_path / "npo.sqlite"


def answers_from(k: int) -> str:
    """The operator's lines: the confirmation, then reading k for row k."""
    return "".join(f"{value}\n" for value in range(k, ITERATIONS + 1))


@pytest.mark.parametrize("kill_after", [1, 5, 17, 30])
def test_kill_and_resume_loses_nothing_and_repeats_nothing(files, kill_after: int) -> None:
    procedure, station, db = files
    run = subprocess.Popen(
        [
            NPO,
            "run",
            str(procedure),
            "--station",
            str(station),
            "--device",
            "SN-7",
            "--operator",
            "Ivanova",
            "--db",
            str(db),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert run.stdin is not None
    run.stdin.write("\n")
    fed = 0
    while finished_steps(db) < kill_after:
        fed += 1
        run.stdin.write(f"{fed}\n")
        run.stdin.flush()
        wait_for(lambda fed=fed: finished_steps(db) >= min(kill_after, 1 + 3 * fed) or run.poll() is not None)
    os.kill(run.pid, signal.SIGKILL)
    run.wait()
    before = finished_steps(db)
    assert before >= kill_after

    listing = subprocess.run([NPO, "runs", "list", "--db", str(db), "--json"], capture_output=True, text=True)
    assert '"status": "interrupted"' in listing.stdout
    resumed = subprocess.run(
        [NPO, "resume", "1", "--station", str(station), "--db", str(db)],
        input=remaining_answers(db),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr

    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        passed = counted(conn)
        assert len(passed) == 1 + 3 * ITERATIONS
        assert all(count == 1 for _, count in passed), "a step was counted twice"
        assert conn.execute("SELECT status FROM runs WHERE id = 1").fetchone()[0] == "passed"
        values = conn.execute(
            "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id WHERE m.name = 'reading' "
            "AND s.superseded_by IS NULL ORDER BY s.id"
        ).fetchall()
        assert [v[0] for v in values] == list(range(1, ITERATIONS + 1))
        superseded = conn.execute("SELECT COUNT(*) FROM steps WHERE superseded_by IS NOT NULL").fetchone()[0]
        restarts = conn.execute("SELECT COUNT(*) FROM group_restarts").fetchone()[0]
        assert restarts <= 1 and (superseded > 0) == (restarts == 1)


def test_a_finished_run_is_not_resumed(files) -> None:
    procedure, station, db = files
    done = subprocess.run(
        [
            NPO,
            "run",
            str(procedure),
            "--station",
            str(station),
            "--device",
            "SN-7",
            "--operator",
            "Ivanova",
            "--db",
            str(db),
        ],
        input="\n" + answers_from(1),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    again = subprocess.run(
        [NPO, "resume", "1", "--station", str(station), "--db", str(db)], capture_output=True, text=True, timeout=60
    )
    assert again.returncode == 2
    assert "run 1 is passed: only an interrupted run can be resumed" in again.stderr


def test_random_kill_while_running_flat_out(files) -> None:
    procedure, station, db = files
    rng = random.Random(5)
    run = subprocess.Popen(
        [
            NPO,
            "run",
            str(procedure),
            "--station",
            str(station),
            "--device",
            "SN-7",
            "--operator",
            "Ivanova",
            "--db",
            str(db),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    wait_for(lambda: finished_steps(db) >= 0 and db.exists())
    assert run.stdin is not None
    run.stdin.write("\n" + answers_from(1))
    run.stdin.flush()
    time.sleep(rng.uniform(0.0, 0.3))
    os.kill(run.pid, signal.SIGKILL)
    run.wait()
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    status = subprocess.run([NPO, "runs", "list", "--db", str(db), "--json"], capture_output=True, text=True)
    if '"interrupted"' in status.stdout:
        resumed = subprocess.run(
            [NPO, "resume", "1", "--station", str(station), "--db", str(db)],
            input=remaining_answers(db),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert resumed.returncode == 0, resumed.stderr
    with sqlite3.connect(db) as conn:
        counts = counted(conn)
    assert len(counts) == 1 + 3 * ITERATIONS and all(c[1] == 1 for c in counts)
