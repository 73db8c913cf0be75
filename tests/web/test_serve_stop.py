"""SIGTERM to `npo serve --sim` with a run in progress is a graceful stop: the run's current step is
recorded as interrupted and the run left interrupted, the simulator stopped, nothing left running,
exit status 143. Another console on the same database resumes it from the run's page."""

from __future__ import annotations

import re
import signal
import sqlite3
import time
from pathlib import Path
from typing import Any

from support.processes import descendants, kill_all, left_alive, simulators_under
from web.serving import start_server

from app.storage.store import Store


def counted(db: Path) -> int:
    with sqlite3.connect(db, timeout=5) as conn:
        return conn.execute("SELECT COUNT(*) FROM steps WHERE superseded_by IS NULL AND state = 'passed'").fetchone()[0]


def test_sigterm_stops_the_console_and_its_run_which_another_console_resumes(tmp_path: Path, page: Any) -> None:
    db = tmp_path / "npo.sqlite"
    first = start_server(db, "--sim", "--operator-sim", "--lang", "en")
    started = descendants(first.process.pid)
    try:
        simulators = simulators_under(first.process.pid)
        assert len(simulators) == 1, started
        page.goto(f"{first.url}/start?procedure=stage3_kpa5")
        page.fill("#device", "НПО-113")
        page.fill("#operator", "Simulated")
        page.fill("#calibration-override", "a test of stopping the console, not of the device")
        page.click("details.params summary")
        for name, value in {"psi_values": "[0, 120, 240]", "theta_values": "[15]", "phi_values": "[-15]"}.items():
            page.fill(f"#param-{name}", value)
        page.click("#start-run")
        page.wait_for_url(re.compile(r"/runs/\d+$"))
        run_id = int(page.url.rsplit("/", 1)[1])
        deadline = time.monotonic() + 60
        while counted(db) < 2 + 13 + 6 and time.monotonic() < deadline:  # into the second position's series
            time.sleep(0.01)
        first.process.send_signal(signal.SIGTERM)
        assert first.process.wait(40) == 143, "".join(first.output)
        assert not left_alive(started), "the console left a process behind"
    finally:
        kill_all(started)
        first.stop()
    with Store(db) as store:
        info = store.show_run(run_id)
    assert info["status"] == "interrupted"
    last = info["steps"][-1]
    assert last["state"] == "aborted" and last["note"] == "interrupted: the console is shutting down", last
    assert last["path"].startswith("positions[2].")
    assert [entry["kind"] for entry in info["log"]][-1] == "interrupt"

    second = start_server(db, "--sim", "--operator-sim", "--lang", "en")
    try:
        page.goto(f"{second.url}/runs/{run_id}")
        assert page.get_attribute("#run-status", "data-status") == "interrupted"
        page.click("#resume")
        page.wait_for_selector("#run-status", timeout=120_000)
        assert page.get_attribute("#run-status", "data-status") == "passed"
    finally:
        assert second.stop() == 0, "".join(second.output)
    with Store(db) as store:
        info = store.show_run(run_id)
        states = store.final_states(run_id)
    assert info["status"] == "passed" and set(states.values()) == {"passed"} and len(states) == 2 + 3 * 13
    assert [(r["group_path"], r["interrupted"]) for r in info["restarts"]] == [("positions[2]", last["path"])]
