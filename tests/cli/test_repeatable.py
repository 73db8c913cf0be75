"""One seed, one record: `npo run --sim --operator-sim` twice with the same seed records the same results,
reading for reading, and its protocol is the same but for the dates and times of the run and of the issue;
another seed records others. The simulator is on its stepped clock (`drivers.sim.bench`), so what the
instruments read does not depend on how the machine schedules the run, the simulator or the tests beside
them (on the wall clock two such runs differ by hundredths of a degree in εN)."""

from __future__ import annotations

import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

NPO = str(Path(sys.executable).with_name("npo"))
SHORT_STAGE2 = ["turns=1", "speeds_dps=[6]", "delays_s=[0.5]", "noise_levels_v=[0.01]", "repeats=1"]
RECORDED = {
    "measurements": "SELECT s.path, m.name, m.value, m.text, m.unit, m.verdict FROM measurements m "
    "JOIN steps s ON s.id = m.step_id ORDER BY m.id",
    "series events": "SELECT s.path, e.seq, e.direction, e.slope, e.angle_deg FROM series_events e "
    "JOIN steps s ON s.id = e.step_id ORDER BY s.id, e.seq",
    "readings": "SELECT s.path, r.channel, r.seq, r.value, r.unit FROM readings r "
    "JOIN steps s ON s.id = r.step_id ORDER BY s.id, r.channel, r.seq",
    "steps": "SELECT path, attempt, state, note, error FROM steps ORDER BY id",
}
TIMES = re.compile(r"\d{4}-\d\d-\d\d(?:[T ]\d\d:\d\d(?::\d\d(?:\.\d+)?)?(?:[+-]\d\d:\d\d|Z)?)?|\d\d:\d\d(?::\d\d)?")
"""A date, a date and time, or a time of day: the fields of a protocol that say when it was run and issued."""


def stage2(folder: Path, seed: int, *, protocol: bool = True) -> dict[str, list[tuple[object, ...]]]:
    """A short stage 2 on a fresh simulator and database; what it recorded, and (``protocol``) its
    protocol (HTML, English) with its dates and times blanked."""
    folder.mkdir()
    db = folder / "npo.sqlite"
    parameters = [arg for value in SHORT_STAGE2 for arg in ("--param", value)]
    command = [NPO, "run", "stage2_eps_n", "--sim", "--operator-sim", "--seed", str(seed), "--lang", "en"]
    command += ["--device", "SN-10", "--operator", "Simulated", "--quiet", "--db", str(db), *parameters]
    command += ["--calibration-override", "a test of the simulator's repeatability"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    with sqlite3.connect(db) as conn:
        recorded = {what: conn.execute(query).fetchall() for what, query in RECORDED.items()}
    if protocol:
        report = [NPO, "report", "1", "--db", str(db), "--format", "html", "--lang", "en", "--out", str(folder)]
        issued = subprocess.run(report, capture_output=True, text=True, timeout=300)
        assert issued.returncode == 0, issued.stdout + issued.stderr
        (html,) = folder.glob("*.en.html")
        recorded["protocol"] = [(TIMES.sub("…", html.read_text(encoding="utf-8")),)]
    return recorded


@pytest.mark.slow
def test_the_same_seed_records_the_same_results_another_seed_others(tmp_path: Path) -> None:
    first, again = stage2(tmp_path / "first", 10), stage2(tmp_path / "again", 10)
    other = stage2(tmp_path / "other", 11, protocol=False)
    assert len(first["readings"]) > 500 and len(first["series events"]) >= 4, "the series was sampled"
    assert "…" in first["protocol"][0][0], "the protocol's dates are the fields set aside"
    for what in RECORDED:
        assert again[what] == first[what], f"the same seed recorded other {what}"
    assert again["protocol"] == first["protocol"], "the same seed's protocol differs beyond its dates and times"
    eps_n = {path: value for path, name, value, *_ in first["measurements"] if name == "eps_n"}
    other_eps_n = {path: value for path, name, value, *_ in other["measurements"] if name == "eps_n"}
    assert eps_n and eps_n.keys() == other_eps_n.keys()
    assert all(other_eps_n[path] != value for path, value in eps_n.items()), "another seed, other noise"
    assert other["readings"] != first["readings"]
