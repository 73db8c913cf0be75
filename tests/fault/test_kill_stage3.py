"""A stage-3 run on the simulator killed with SIGKILL at 20 random points and resumed each time:
every finished step recorded once, the database intact, the run passed at the end."""

from __future__ import annotations

import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

from app.simulator import simulator_process

NPO = str(Path(sys.executable).with_name("npo"))
KILLS = 20
PARAMETERS = [
    "--param",
    "psi_values=[0, 45, 90, 135, 180, 225, 270, 315]",
    "--param",
    "theta_values=[-15, 0, 15]",
    "--param",
    "phi_values=[-15, 15]",
    "--param",
    "turns=1",
]
STEPS = 1 + 48 * 12  # about twice what 20 kills at up to 0.25 s each leave time for


def finished(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=5) as conn:
            return conn.execute("SELECT COUNT(*) FROM steps").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_twenty_kills_and_resumes(tmp_path: Path) -> None:
    rng = random.Random(20261213)
    db = tmp_path / "npo.sqlite"
    with simulator_process(seed=12, trimmed=True) as station:
        common = ["--station", str(station), "--operator-sim", "--db", str(db), "--quiet"]
        override = ["--calibration-override", "a test of kills and resumes, not of the device"]
        command = [NPO, "run", "stage3_kpa5", "--device", "SN-20", "--operator", "Simulated", *PARAMETERS, *override]
        command += common
        kills = 0
        while kills < KILLS:
            process = subprocess.Popen(
                command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL
            )
            before = finished(db)
            deadline = time.monotonic() + 30
            while finished(db) == before and process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)  # let the run (or the resumed run) record something first
            time.sleep(rng.uniform(0.0, 0.25))
            if process.poll() is not None:
                break  # it finished before this kill
            os.kill(process.pid, signal.SIGKILL)
            process.wait()
            kills += 1
            command = [NPO, "resume", "1", *common]
        if kills == KILLS or process.returncode is None:
            final = subprocess.run([NPO, "resume", "1", *common], capture_output=True, text=True, timeout=120)
            assert final.returncode == 0, final.stdout + final.stderr
    assert kills == KILLS, "the run should be long enough to be killed often"
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert conn.execute("SELECT status FROM runs WHERE id = 1").fetchone()[0] == "passed"
        passed = conn.execute("SELECT path, COUNT(*) FROM steps WHERE state = 'passed' GROUP BY path").fetchall()
        assert len(passed) == STEPS
        assert all(count == 1 for _, count in passed), [p for p in passed if p[1] != 1]
        series = conn.execute("SELECT id FROM steps WHERE kind = 'series' AND state = 'passed'").fetchall()
        for (step_id,) in series:
            assert conn.execute("SELECT COUNT(*) FROM series_events WHERE step_id = ?", (step_id,)).fetchone()[0] >= 3
