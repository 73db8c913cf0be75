"""A run is owned by the process that runs it, through a lock the system drops when that process ends
(a file's flock, the server's advisory lock): a run recorded running whose lock nobody holds is
interrupted, and two owners are impossible. On each engine."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.engine_support import start

from app.errors import NpoError
from app.procedures.loader import parse
from app.storage.ownership import RunOwned
from app.storage.store import Store
from drivers.operator import ScriptedOperator

PROCEDURE = """\
id: owned
version: "1"
title: Owned
instruments: []
steps:
  - {id: hello, kind: instruction, text: Hello}
"""

HOLDER = """
import sys, time
sys.path.insert(0, {tests!r})
from support.engine_support import start
from app.procedures.loader import parse
from app.storage.store import Store
from drivers.operator import ScriptedOperator
store = Store({db!r})
start(store, parse({text!r}, "owned.yaml"), ScriptedOperator([]))
print("owned", flush=True)
time.sleep(600)
"""


def test_the_owner_holds_the_run_and_nobody_else_can_claim_it(database: Path | str) -> None:
    db = database
    procedure = parse(PROCEDURE, "owned.yaml")
    with Store(db) as owner, Store(db) as other:
        _, run_id = start(owner, procedure, ScriptedOperator([]))
        assert other.show_run(run_id)["status"] == "running"
        with pytest.raises(RunOwned, match=f"run {run_id} is being run by another process"):
            other.claim_run(run_id)
        with pytest.raises(RunOwned):
            owner.claim_run(run_id)
        owner.close()
        assert other.show_run(run_id)["status"] == "interrupted", "its owner is gone"
        other.claim_run(run_id)
        assert other.show_run(run_id)["status"] == "running"
        with Store(db) as third:
            assert third.list_runs()[0]["status"] == "running"
            with pytest.raises(RunOwned):
                third.claim_run(run_id)
        other.finish_run(run_id, "passed")
        if isinstance(db, Path):
            assert not Path(f"{db}-run-{run_id}.lock").exists(), "a finished run's lock file is removed"
        with Store(db) as fourth, pytest.raises(NpoError, match=f"run {run_id} is passed"):
            fourth.claim_run(run_id)


def test_a_run_whose_owner_is_killed_is_interrupted_at_once(database: Path | str) -> None:
    db = database
    tests = str(Path(__file__).resolve().parents[1])
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER.format(tests=tests, db=str(db), text=PROCEDURE)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "owned"
        with Store(db) as store:
            assert store.list_runs()[0]["status"] == "running"
            os.kill(holder.pid, signal.SIGKILL)
            holder.wait()
            # no timer to wait out: the lock went with the process (on the server, with its session, which
            # ends as the server reads the closed connection: a moment later, well within the second)
            deadline = time.monotonic() + (0.0 if isinstance(db, Path) else 1.0)
            while store.list_runs()[0]["status"] == "running" and time.monotonic() < deadline:
                time.sleep(0.01)
            assert store.list_runs()[0]["status"] == "interrupted"
            assert store.list_runs(status="interrupted")[0]["run_id"] == 1
            store.claim_run(1)
            assert store.show_run(1)["status"] == "running"
    finally:
        holder.kill()
        holder.wait()
