"""Issue 16's done-when: a lab of two simulated stations (two `npo serve --sim` processes with their own
station ids and journals, one throwaway PostgreSQL cluster) runs two campaigns at once, started
through the consoles' HTTP API under its security rules (the session's CSRF token, a same-origin
POST); the server is stopped (``pg_ctl stop -m immediate``) in the middle of both and started again;
both campaigns end on the server with every step exactly once, their protocols issued with distinct
numbers, their calibrations in the history with their station. Nothing is left running.

The campaigns are the shipped one, whole, with its own parameters (about 40 s each on an idle
machine): the heaviest test of the console, marked slow as the suite marks its heavy tests."""

from __future__ import annotations

import contextlib
import html
import re
import sqlite3
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import psycopg
import pytest
from storage.test_journal import steps_of
from support.engine_support import NO_INSTRUMENTS
from support.postgres import Cluster
from support.processes import descendants, kill_all, left_alive, simulators_under
from web.serving import Server, start_server
from web.test_browser import final_status, start_run
from web.test_lab import PASSWORD, who_did_what

from app.reports import registry
from app.reports.runs import stage_run_ids
from app.station import named, parse_station
from app.storage.history import calibration_history
from app.storage.store import Store
from app.web.accounts import Accounts
from app.web.console import Console

STATIONS = {"bench-a": 3, "bench-b": 4}
"""Each station's id and its simulator's seed."""
VERDICTS = ("passed",)
"""How both campaigns end: npo serve --sim runs on the simulator's stepped clock, so a seed gives the
same readings whatever the machine's load, and a server stopped in the middle changes nothing of them."""
CAMPAIGN_S = 900.0
"""How long both campaigns may take on a loaded machine: a deadline, not a measure of speed."""


def wait(what: str, condition: Callable[[], object], timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"never: {what}"
        time.sleep(0.05)


def on_server(url: str) -> dict[str, int]:
    """Station → the steps the server holds of its runs."""
    with psycopg.connect(url) as conn:
        rows = conn.execute(
            "SELECT r.station_id, COUNT(*) FROM steps s JOIN runs r ON r.id = s.run_id GROUP BY r.station_id"
        ).fetchall()
    return {str(station): int(count) for station, count in rows}


def journal_query(journal: Path, sql: str) -> int:
    with contextlib.closing(sqlite3.connect(journal, timeout=10)) as conn:
        return int(conn.execute(sql).fetchone()[0])


def in_journal(journal: Path) -> int:
    return journal_query(journal, "SELECT COUNT(*) FROM steps")


def not_passed(journal: Path) -> list[tuple[str, ...]]:
    """(run, path, state, note, error) of each step of the journal that did not pass: why a campaign failed."""
    with contextlib.closing(sqlite3.connect(journal, timeout=10)) as conn:
        return conn.execute(
            "SELECT run_id, path, state, note, error FROM steps WHERE state != 'passed' AND superseded_by IS NULL"
        ).fetchall()


def campaign_status(client: httpx.Client) -> str | None:
    found = re.search(r'id="run-status" data-status="(\w+)"', client.get("/runs/1").text)
    return found.group(1) if found else None


def console_client(server: Server) -> tuple[httpx.Client, str]:
    """A client of the console with its session's cookie, and the session's CSRF token."""
    client = httpx.Client(base_url=server.url, headers={"Origin": server.url}, timeout=60)
    found = re.search(r'name="csrf_token" value="([^"]+)"', client.get("/start").text)
    assert found, "the start page carries the session's token"
    return client, found.group(1)


@pytest.mark.slow
def test_two_simulated_stations_run_two_campaigns_through_a_server_restart(postgres: Cluster, tmp_path: Path) -> None:
    url = postgres.new_database()
    journals = {name: tmp_path / f"npo-journal-{name}.sqlite" for name in STATIONS}
    servers: dict[str, Server] = {}
    started: list[int] = []
    clients: dict[str, tuple[httpx.Client, str]] = {}
    try:
        for name, seed in STATIONS.items():
            servers[name] = start_server(
                url,  # type: ignore[arg-type]
                "--sim",
                "--operator-sim",
                "--lang",
                "en",
                "--seed",
                str(seed),
                "--station-id",
                name,
                "--journal",
                str(journals[name]),
            )
            started += descendants(servers[name].process.pid)
            assert len(simulators_under(servers[name].process.pid)) == 1
            clients[name] = console_client(servers[name])
        for name, (client, csrf) in clients.items():
            refused = client.post(
                "/start",
                data={"csrf_token": csrf, "procedure": "campaign", "device": f"SN-{name}", "operator": "Sim"},
                headers={"Origin": "http://evil.example"},
            )
            assert refused.status_code == 403, "a cross-origin POST starts nothing"
            begun = client.post(
                "/start", data={"csrf_token": csrf, "procedure": "campaign", "device": f"SN-{name}", "operator": "Sim"}
            )
            assert begun.status_code == 303 and begun.headers["location"] == "/runs/1", begun.text

        wait("both campaigns under way on the server", lambda: min(on_server(url).get(n, 0) for n in STATIONS) >= 3)
        postgres.stop("immediate")
        try:
            at_stop = {name: in_journal(journal) for name, journal in journals.items()}
            for name, (client, _) in clients.items():
                assert campaign_status(client) is None, f"{name}: the campaign is still running at the stop"
                wait(f"{name} says results are held", lambda c=client: 'id="held-locally"' in c.get("/runs/1").text)
                page = html.unescape(client.get("/runs/1").text)
                assert re.search(r"Results are held locally in the station's journal \(\d+ records\)", page)
            for name, journal in journals.items():
                wait(f"{name} goes on without the server", lambda j=journal, n=name: in_journal(j) >= at_stop[n] + 5)
        finally:
            postgres.restart()

        for name, (client, _) in clients.items():
            wait(f"{name}'s campaign ends", lambda c=client: campaign_status(c) is not None, CAMPAIGN_S)
            assert campaign_status(client) in VERDICTS, not_passed(journals[name])
            wait(
                f"{name}'s journal forwarded",
                lambda j=journals[name]: journal_query(j, "SELECT COUNT(*) FROM journal WHERE forwarded IS NULL") == 0,
            )
            assert 'id="held-locally"' not in client.get("/runs/1").text
            output = "".join(servers[name].output)
            assert "results held locally" in output and "the results server is back" in output, output

        for client, csrf in clients.values():
            issued = client.post("/runs/1/protocol/issue", data={"csrf_token": csrf})
            assert issued.status_code == 303, issued.text
        history = clients["bench-a"][0].get("/history").text
        for name in STATIONS:
            assert re.search(rf'<td class="id">SN-{name}</td>.*?class="id station">{name}<', history, re.S), name
    finally:
        for server in servers.values():
            server.stop()
        for client, _ in clients.values():
            client.close()
        left = left_alive(started)
        kill_all(started)
    assert not left, "a console or its simulator was left running"
    assert all(server.process.returncode == 0 for server in servers.values())

    with Store(url) as server:
        campaigns = {run["station_id"]: run for run in server.list_runs() if run["procedure"] == "campaign"}
        assert sorted(campaigns) == sorted(STATIONS)
        numbers = {
            name: registry.find(server, stage_run_ids(server, [run["run_id"]])) for name, run in campaigns.items()
        }
        stages = {name: server.show_run(run["run_id"])["child_runs"] for name, run in campaigns.items()}
        calibrated = {name: server.show_run(children[0])["status"] for name, children in stages.items()}
        calibrations = {name: server.calibration_records(children[0]) for name, children in stages.items()}
    assert calibrated == dict.fromkeys(STATIONS, "passed"), "both devices calibrated (stage 1) on the server"
    assert all(len(records) > 0 for records in calibrations.values())
    assert all(numbers.values()) and len({record.number for record in numbers.values() if record}) == 2
    for name, journal in journals.items():
        assert len(stages[name]) == 3, f"{name}: the campaign's three stages are on the server"
        with Store(journal) as store:
            uuids = [row[0] for row in store.conn.execute("SELECT run_uuid FROM runs ORDER BY id")]
        assert len(uuids) == 4
        for run_uuid in uuids:
            assert steps_of(url, run_uuid) == steps_of(journal, run_uuid), f"{name}: every step on the server, once"
    postgres.drop(url)


def history_rows(page: Any, server: Server, device: str) -> list[tuple[str, bool]]:
    """(sensor · quantity, held) of each row of the console's history of ``device``."""
    page.goto(f"{server.url}/history?device={device}")
    rows = page.locator("#history tbody tr")
    return [
        (
            f"{rows.nth(i).locator('td').nth(2).inner_text()} · {rows.nth(i).locator('td').nth(3).inner_text()}",
            "held" in (rows.nth(i).get_attribute("class") or ""),
        )
        for i in range(rows.count())
    ]


def test_a_station_console_started_with_the_server_down_runs_stage_1_and_catches_up(
    postgres: Cluster, tmp_path: Path, page: Any
) -> None:
    url = postgres.new_database()
    journal = tmp_path / "npo-journal-bench-c.sqlite"
    with Accounts(url) as accounts:
        accounts.add_user("petrova", PASSWORD)
    earlier = Console(url, named(parse_station(NO_INSTRUMENTS, "bench-c.yaml"), "bench-c"), True, journal=journal)
    earlier.manager.shutdown()  # a session of the console while the server answered: its accounts copied
    postgres.stop("immediate")
    server: Server | None = None
    started: list[int] = []
    try:
        server = start_server(
            url,  # type: ignore[arg-type]
            "--sim",
            "--operator-sim",
            "--lang",
            "en",
            "--require-sign-in",
            "--station-id",
            "bench-c",
            "--journal",
            str(journal),
        )
        started = descendants(server.process.pid)
        page.goto(f"{server.url}/start")
        page.wait_for_selector("#accounts-offline")
        page.fill("input[name=name]", "petrova")
        page.fill("input[name=password]", PASSWORD)
        page.click("button[type=submit]")
        page.wait_for_url(re.compile(r"/start$"))
        run_id = start_run(page, server, "stage1_calibration", "SN-C", None)
        assert final_status(page, 120_000) == "passed"
        held = int(page.get_attribute("#held-locally", "data-held") or 0)
        assert held > 0 and f"Results are held locally in the station's journal ({held} records)" in page.inner_text(
            "#held-locally"
        )
        assert page.locator("#protocol-provisional").count() == 1 and page.locator("#protocol-issue").count() == 0
        page.goto(f"{server.url}/runs/{run_id}/protocol.html")
        assert "PROVISIONAL" in page.content()
        before = history_rows(page, server, "SN-C")
        assert before and all(row_held for _, row_held in before), before
        assert len(set(before)) == len(before), "each calibration once"

        postgres.restart()
        wait(
            "the backlog forwarded",
            lambda: journal_query(journal, "SELECT COUNT(*) FROM journal WHERE forwarded IS NULL") == 0,
        )
        page.goto(f"{server.url}/runs/{run_id}")
        page.wait_for_selector("#run-place")
        assert page.locator("#held-locally").count() == 0 and page.locator("#protocol-provisional").count() == 0
        page.click("#protocol-issue")
        page.wait_for_selector("#protocol-designation")
        after = history_rows(page, server, "SN-C")
        assert sorted(name for name, _ in after) == sorted(name for name, _ in before), "once, not twice"
        assert not any(row_held for _, row_held in after)
    finally:
        if not postgres.running:
            postgres.restart()
        if server is not None:
            assert server.stop() == 0, "".join(server.output)
        left = left_alive(started)
        kill_all(started)
    assert not left, "the console or its simulator was left running"
    with Store(journal) as kept:
        run_uuid = kept.run_row(run_id)["run_uuid"]
    with Store(url) as lab:
        on_server = int(lab.conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run_uuid,)).fetchone()[0])
        assert registry.find(lab, [on_server]) is not None, "the protocol issued from the server's records"
        assert len(calibration_history(lab, device="SN-C")) == len(before)
    assert steps_of(url, run_uuid) == steps_of(journal, run_uuid)
    assert who_did_what(url, on_server) == who_did_what(journal, run_id), "who did what, on the server once"
    postgres.drop(url)
