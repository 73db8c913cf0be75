"""A stage-3 run and a campaign, each on a simulator of its own (`--sim`), killed at many random points
with SIGKILL or SIGTERM and resumed each time (a fresh simulator every time): the run passes at the
end with the results of an uninterrupted run of the same seed within the noise, no step counted
twice, the database intact, no simulator left behind, and each killed run interrupted at once."""

from __future__ import annotations

import itertools
import json
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from support.processes import kill_all, left_alive, simulators_under
from support.small_campaign import campaign_files

from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session, trims
from app.simulator import simulated_operator
from app.station import load_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench

NPO = str(Path(sys.executable).with_name("npo"))
SEED = 31
POSITIONS: dict[str, Any] = {
    "psi_values": [0, 45, 90, 135, 180, 225, 270, 315],
    "theta_values": [15],
    "phi_values": [-15],
    "turns": 1,
}
NO_STAGE1 = "a test of kills and resumes, not of the device: stage 3 on the nominal scales"
STEP_S = 10.0
"""The simulator's stepped clock with a step shorter than its default: the drive's driver polls every
50 ms, so at 50 s a request a series is a few polls and the kills, timed by the steps recorded, would
seldom land inside a stage-2 condition or a stage-3 position; at 10 s a series is about half a second.
What the runs read does not depend on the machine's load (on the wall clock a loaded machine put Θ 0.6°
off)."""
CLOCK = ["--step", repr(STEP_S)]
AGREE_DEG = 0.25
"""Two runs of one seed differ by the stand's setting errors (uniform within the verniers' ±3′ for Ψ,
±6′ for Θ and Φ, drawn anew by each process) and the series' noise: a position resumed without its
state is degrees off."""


def counted(db: Path) -> int:
    """The finished steps that count (not superseded), in every run of the database."""
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=5) as conn:
            return conn.execute(
                "SELECT COUNT(*) FROM steps WHERE superseded_by IS NULL AND state IN ('passed', 'failed', 'skipped')"
            ).fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def kill_and_resume(
    first: list[str], resume: list[str], db: Path, points: list[int], kills: int, rng: random.Random
) -> tuple[int, list[int]]:
    """Run ``first``, killing it (and each ``resume`` after it) once its counted steps reach each of
    ``points`` in turn (and one more than where the last was killed: the group interrupted is run
    again first), up to ``kills`` times, then resume it to its end. Checks every kill; the number
    made and every simulator the processes started."""
    simulators: list[int] = []
    made = 0
    command = first
    signals = [signal.SIGKILL, signal.SIGTERM]
    rng.shuffle(signals)
    try:
        for target in sorted(points):
            if made == kills:
                break
            point = max(target, counted(db) + 1)
            process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            deadline = time.monotonic() + 120
            while counted(db) < point and process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
            if rng.random() < 0.5:
                time.sleep(rng.uniform(0.0, 0.12))  # most of a position's time is its series'
            # else at once: in the step after the one just recorded, or between two
            started = simulators_under(process.pid)
            simulators += started
            if process.poll() is not None:  # it finished first
                assert process.returncode == 0, process.communicate()[1]
                break
            how = signals[made % 2]  # as many of each
            process.send_signal(how)
            _, errors = process.communicate(timeout=60)
            with Store(db) as store:
                statuses = {run["run_id"]: run["status"] for run in store.list_runs()}
            if statuses[1] == "passed":
                return made, simulators  # it finished as the signal came
            made += 1
            assert "running" not in statuses.values(), f"killed with {how.name}, a run is still running: {statuses}"
            assert statuses[1] == "interrupted"
            if how == signal.SIGTERM:
                assert process.returncode == 143, errors
            else:
                assert process.returncode == -signal.SIGKILL
            assert started, "the run had started its simulator"  # which must end with it: checked at the end
            if made == 1:  # as the operator sees it, at once
                listing = subprocess.run(
                    [NPO, "runs", "list", "--db", str(db), "--json"], capture_output=True, text=True
                )
                assert json.loads(listing.stdout)[0]["status"] == "interrupted"
                shown = subprocess.run([NPO, "runs", "show", "1", "--db", str(db)], capture_output=True, text=True)
                assert " · interrupted · " in shown.stdout.splitlines()[0], shown.stdout + shown.stderr
            command = resume
        with Store(db) as store:
            ended = store.show_run(1)["status"] == "passed"
        if not ended:
            final = subprocess.run(resume, capture_output=True, text=True, timeout=300)
            assert final.returncode == 0, final.stdout + final.stderr
    finally:
        kill_all(simulators)
    return made, simulators


def kill_points(reference: Path) -> dict[int, list[int]]:
    """Per run, the counts of steps recorded (over the whole database, in order) after which a kill lands
    inside a loop's iteration, the step just recorded and the next being of one iteration; for a run
    without loops (stage 1), every count inside it. Taken from the uninterrupted run, so that they follow
    the procedures as they are."""
    with sqlite3.connect(reference) as conn:
        steps = conn.execute(
            "SELECT run_id, path FROM steps WHERE superseded_by IS NULL "
            "AND state IN ('passed', 'failed', 'skipped') ORDER BY id"
        ).fetchall()
    inside: dict[int, list[int]] = {}
    anywhere: dict[int, list[int]] = {}
    for count, ((run_id, path), (next_run_id, next_path)) in enumerate(itertools.pairwise(steps), start=1):
        if run_id != next_run_id:
            continue
        anywhere.setdefault(run_id, []).append(count)
        iteration = path.rpartition(".")[0]
        if "[" in iteration and next_path.rpartition(".")[0] == iteration:
            inside.setdefault(run_id, []).append(count)
    return {run_id: inside.get(run_id, counts) for run_id, counts in anywhere.items()}


def check_records(db: Path) -> None:
    """Intact, every run passed, each step counted once, superseded attempts only in restarted groups."""
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert {row[0] for row in conn.execute("SELECT status FROM runs")} == {"passed"}
        twice = conn.execute(
            "SELECT run_id, path, COUNT(*) FROM steps WHERE superseded_by IS NULL AND state = 'passed' "
            "GROUP BY run_id, path HAVING COUNT(*) > 1"
        ).fetchall()
        assert twice == [], "a step is counted twice"
        unfinished = conn.execute(
            "SELECT s.run_id, s.path, s.state FROM steps s WHERE s.superseded_by IS NULL AND s.attempt = "
            "(SELECT MAX(attempt) FROM steps t WHERE t.run_id = s.run_id AND t.path = s.path "
            "AND t.superseded_by IS NULL) AND s.state != 'passed'"
        ).fetchall()
        assert unfinished == []
        astray = conn.execute(
            "SELECT s.path, g.group_path FROM steps s JOIN group_restarts g ON g.id = s.superseded_by "
            "WHERE substr(s.path, 1, length(g.group_path) + 1) != g.group_path || '.'"
        ).fetchall()
        assert astray == [], "a restart superseded a step outside its group"


def restarted(db: Path, runs: list[int]) -> list[str]:
    """The groups run again, in ``runs``."""
    with Store(db) as store:
        return [restart["group_path"] for run_id in runs for restart in store.show_run(run_id)["restarts"]]


def results(db: Path, run_id: int) -> dict[str, float]:
    """Step path and measurement name → value, of the attempts that count."""
    with Store(db) as store:
        measured = store.final_measurements(run_id)
    return {
        f"{path}:{name}": row["value"]
        for path, rows in measured.items()
        for name, row in rows.items()
        if row["verdict"] is not None and row["value"] is not None
    }


def assert_agree(resumed: dict[str, float], uninterrupted: dict[str, float], within: float) -> None:
    assert resumed.keys() == uninterrupted.keys()
    off = {
        key: (value, uninterrupted[key]) for key, value in resumed.items() if abs(value - uninterrupted[key]) > within
    }
    assert off == {}, "the resumed run disagrees with the uninterrupted one"


def uninterrupted(procedure: Path, parameters: dict[str, Any], database: Path) -> None:
    """The run as `npo run PROCEDURE --sim --operator-sim --seed SEED` makes it, in this process."""
    loaded = load(procedure)
    with (
        SimulatedBench(seed=SEED, trimmed=not trims(loaded), request_step_s=STEP_S) as simulator,
        Store(database) as store,
    ):
        station = load_station(simulator.write_station(database.with_suffix(".station.yaml")))
        session = Session(
            store, Bench(station, simulated_operator(station, "en"), "en"), calibration_override=NO_STAGE1
        )
        try:
            run_id = session.start(loaded, "SN-31", "Simulated", parameters)
            assert session.run(loaded, run_id).status == "passed"
        finally:
            session.bench.close()


@pytest.mark.slow
def test_stage3_killed_six_times_gives_the_uninterrupted_answer(tmp_path: Path) -> None:
    db, reference = tmp_path / "npo.sqlite", tmp_path / "reference.sqlite"
    uninterrupted(procedure_path("stage3_kpa5"), POSITIONS, reference)
    bench = ["--sim", "--operator-sim", "--seed", str(SEED), "--quiet", *CLOCK]
    positions = [arg for name, value in POSITIONS.items() for arg in ("--param", f"{name}={value}")]
    override = ["--calibration-override", NO_STAGE1]
    run = [NPO, "run", "stage3_kpa5", "--device", "SN-31", "--operator", "Simulated", *positions, *override, *bench]
    rng = random.Random(13)
    made, simulators = kill_and_resume(
        [*run, "--db", str(db)],
        [NPO, "resume", "1", *bench, "--db", str(db)],
        db,
        rng.sample(kill_points(reference)[1], 10),
        6,
        rng,
    )
    assert made >= 5, "the run should be long enough to be killed so often"
    assert len(simulators) >= made and not left_alive(simulators), "a simulator outlived its run"
    check_records(db)
    assert len(restarted(db, [1])) >= made // 2, "most kills land inside a position, which is then run again"
    assert_agree(results(db, 1), results(reference, 1), AGREE_DEG)
    listing = subprocess.run([NPO, "runs", "list", "--db", str(db), "--json"], capture_output=True, text=True)
    assert [run["status"] for run in json.loads(listing.stdout)] == ["passed"]


@pytest.mark.slow
def test_a_campaign_killed_in_every_stage_gives_the_uninterrupted_answer(tmp_path: Path) -> None:
    campaign_files(tmp_path)
    db, reference = tmp_path / "npo.sqlite", tmp_path / "reference.sqlite"
    uninterrupted(tmp_path / "campaign.yaml", {}, reference)
    bench = ["--sim", "--operator-sim", "--seed", str(SEED), "--quiet", *CLOCK]
    run = [NPO, "run", str(tmp_path / "campaign.yaml"), "--device", "SN-32", "--operator", "Simulated", *bench]
    rng = random.Random(7)
    inside = kill_points(reference)
    with Store(reference) as store:
        stage1, stage2, stage3 = store.child_runs(1)
    points = rng.sample(inside[stage1], 2) + rng.sample(inside[stage2], 3) + rng.sample(inside[stage3], 3)
    made, simulators = kill_and_resume(
        [*run, "--db", str(db)], [NPO, "resume", "1", *bench, "--db", str(db)], db, points, len(points), rng
    )
    assert made >= 6
    assert not left_alive(simulators), "a simulator outlived its run"
    check_records(db)
    with Store(reference) as store:
        stages = store.child_runs(1)
    with Store(db) as store:
        assert store.child_runs(1) == stages, "each stage is one run, however often it was resumed"
    for stage in stages:
        assert_agree(results(db, stage), results(reference, stage), AGREE_DEG)
    assert restarted(db, stages), "a kill inside a stage-2 condition or a stage-3 position runs it again"
