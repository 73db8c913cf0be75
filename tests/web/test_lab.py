"""The console of a laboratory's station (issue 16): its runs written through the station's journal as
`npo run` writes them, its pages showing a run whether its records are held locally or on the server,
saying (ru/en) that results are held and how many while the server is down; the lab's runs and
calibrations filtered by station, on both engines."""

from __future__ import annotations

import html
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from storage.test_journal import steps_of
from support.engine_support import NO_INSTRUMENTS
from support.postgres import Cluster
from web.test_server import BASE, PROCEDURES, start_form, token, wait_page, wait_question

from app.cli.main import main
from app.procedures.loader import load
from app.reports import registry
from app.session import Bench, Session
from app.station import Station, named, parse_station
from app.storage.journal import Journaling, station_forwarder
from app.storage.store import Calibration, Measurement, StepRecord, Store
from app.web.accounts import Accounts
from app.web.console import Console
from app.web.server import create_app
from drivers.operator import ScriptedOperator


def station(station_id: str) -> Station:
    return named(parse_station(NO_INSTRUMENTS, "test-station.yaml"), station_id)


def run_elsewhere(location: Path | str, station_id: str, device: str) -> int:
    """A run of another station, written straight to the database: the server's ids are not the journal's."""
    procedure = load(PROCEDURES / "console_test.yaml")
    with Store(location) as store:
        session = Session(store, Bench(station(station_id), ScriptedOperator(["y", "2", "10"]), "en"))
        run_id = session.start(procedure, device, "Sidorov", {"points": [1]})
        assert session.run(procedure, run_id).status == "passed"
    return run_id


def answer_the_run(client: TestClient, csrf: str, run_id: int) -> str:
    """Answer the console_test run with one point; its final page."""
    for key, form in (
        ("instruction.mount", {"kind": "confirm", "answer": "y"}),
        ("entry.u", {"kind": "number", "answer": "2"}),
        ("entry.angle", {"kind": "angle", "deg": "10", "min": "0", "sec": "0"}),
    ):
        qid = wait_question(client, run_id, key)
        client.post(f"/runs/{run_id}/answer", data={"csrf_token": csrf, "question_id": str(qid), **form})
    return html.unescape(wait_page(client, f"/runs/{run_id}", lambda page: 'id="run-status"' in page))


@pytest.fixture
def lab_console(postgres: Cluster, tmp_path: Path) -> Iterator[tuple[TestClient, str, Path]]:
    url = postgres.new_database()
    journal = tmp_path / "bench-w.sqlite"
    console = Console(
        url,
        station("bench-w"),
        require_sign_in=False,
        lang="en",
        procedures_dir=PROCEDURES,
        journal=journal,
    )
    with TestClient(create_app(console), base_url=BASE, follow_redirects=False) as client:
        yield client, url, journal
    postgres.drop(url)


def test_a_console_run_goes_on_while_the_server_is_down_and_reaches_it_after(
    postgres: Cluster, lab_console: tuple[TestClient, str, Path]
) -> None:
    client, url, journal = lab_console
    other = run_elsewhere(url, "bench-other", "SN-O")
    csrf = token(client.get("/start").text)
    postgres.stop("immediate")
    try:
        started = client.post("/start", data=start_form(csrf))
        assert started.headers["location"] == "/runs/1", "the console's ids are the journal's, as npo run's"
        page = answer_the_run(client, csrf, 1)
        assert 'data-status="passed"' in page
        held = re.search(r'data-held="(\d+)"', page)
        assert held and int(held.group(1)) > 0, page
        assert f"Results are held locally in the station's journal ({held.group(1)} records)" in page
        assert f"Not on the results server yet: {held.group(1)} records held" in page
        listed = html.unescape(client.get("/runs").text)
        assert "The results server cannot be reached: only this station's runs are shown" in listed
        assert 'href="/runs/1"' in listed and "held locally" in listed
        refused = client.post("/runs/1/protocol/issue", data={"csrf_token": csrf})
        assert refused.status_code == 409 and "is not all on the results server yet" in refused.text
        client.get("/lang/ru?next=/runs/1")
        russian = client.get("/runs/1").text
        assert f"Результаты хранятся локально в журнале станции ({held.group(1)} записей)" in russian
        assert "Ещё не на сервере результатов" in russian
        client.get("/lang/en?next=/runs/1")
    finally:
        postgres.restart()
    page = wait_page(client, "/runs/1", lambda html: "On the results server: run" in html)
    assert 'id="held-locally"' not in page
    on_server = int(re.search(r"On the results server: run (\d+)", page).group(1))  # type: ignore[union-attr]
    assert on_server != 1 and on_server != other
    with Store(journal) as store:
        run_uuid = store.run_row(1)["run_uuid"]
    assert steps_of(url, run_uuid) == steps_of(journal, run_uuid), "every step on the server, once"

    listed = client.get("/runs").text
    assert f'<a href="/runs/1">{on_server}</a>' in listed, "the station's own run: the journal's page"
    assert f'<a href="/lab/runs/{other}">{other}</a>' in listed, "another station's: the server's"
    mine = client.get("/runs?station=bench-w").text
    assert 'href="/runs/1"' in mine and f"/lab/runs/{other}" not in mine
    theirs = client.get("/runs?station=bench-other").text
    assert f"/lab/runs/{other}" in theirs and 'href="/runs/1"' not in theirs
    lab_page = client.get(f"/lab/runs/{other}").text
    assert "A run of another station of the laboratory" in lab_page and "bench-other" in lab_page
    assert 'data-status="passed"' in lab_page and 'action="/lab/runs/' in lab_page
    assert client.get(f"/lab/runs/{on_server}").headers["location"] == "/runs/1"

    issued = client.post("/runs/1/protocol/issue", data={"csrf_token": csrf})
    assert issued.status_code == 303, issued.text
    theirs_issued = client.post(f"/lab/runs/{other}/protocol/issue", data={"csrf_token": csrf})
    assert theirs_issued.status_code == 303, theirs_issued.text
    with Store(url) as server:
        numbers = {run: registry.find(server, [run]) for run in (on_server, other)}
    assert all(numbers.values()) and len({r.number for r in numbers.values() if r}) == 2
    number = numbers[on_server].number  # type: ignore[union-attr]
    assert f'id="protocol-designation">Issued: {number}' in client.get("/runs/1").text


def calibrate(location: Path | str, station_id: str, value: float) -> int:
    """A run of ``station_id`` that recorded a calibration of the device SN-H's accelerometer X zero."""
    with Store(location) as store:
        return calibrate_in(store, station_id, value)


def calibrate_in(store: Store, station_id: str, value: float) -> int:
    """`calibrate` written to ``store`` (a station's journal)."""
    procedure = load(PROCEDURES / "console_test.yaml")
    session = Session(store, Bench(station(station_id), ScriptedOperator([]), "en"))
    run_id = session.start(procedure, "SN-H", "Petrova", {"points": [1]})
    record = StepRecord(
        state="passed",
        measurements=[Measurement("zero", value=value, unit="V")],
        calibrations=[Calibration("accel_x", "zero", value, "V", 1e-5, phase="after")],
    )
    store.record_step(run_id, "mount", "instruction", 1, "2026-01-01T00:00:00", record, "SN-H")
    store.finish_run(run_id, "passed")
    return run_id


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_runs_and_the_history_filter_by_station(database: Path | str, tmp_path: Path, lang: str) -> None:
    bench_1 = calibrate(database, "bench-1", 0.001)
    bench_2 = calibrate(database, "bench-2", 0.003)
    console = Console(database, station("bench-1"), require_sign_in=False, lang=lang, procedures_dir=PROCEDURES)
    with TestClient(create_app(console), base_url=BASE, follow_redirects=False) as client:
        word = {"en": "Station", "ru": "Станция"}[lang]
        runs = client.get("/runs").text
        assert f"<th>{word}</th>" in runs and 'name="station"' in runs
        assert f'href="/runs/{bench_1}"' in runs and f'href="/runs/{bench_2}"' in runs
        only = client.get("/runs?station=bench-2").text
        assert f'href="/runs/{bench_2}"' in only and f'href="/runs/{bench_1}"' not in only
        history = client.get("/history?device=SN-H").text
        assert f"<th>{word}</th>" in history
        assert re.search(r'class="id station">bench-1<', history) and re.search(r'class="id station">bench-2<', history)
        filtered = client.get("/history?device=SN-H&station=bench-2").text
        assert 'class="id station">bench-2<' in filtered and 'class="id station">bench-1<' not in filtered
        assert f'href="/runs/{bench_2}"' in filtered


def test_the_consoles_accounts_outlive_a_server_restart(postgres: Cluster, tmp_path: Path) -> None:
    url = postgres.new_database()
    with Accounts(url, tmp_path / "journal.sqlite") as accounts:
        accounts.add_user("ivanova", "correct horse")
        postgres.stop("immediate")
        postgres.restart()
        assert accounts.verify("ivanova", "correct horse") == "ivanova", "signed in again after the restart"
        assert accounts.credential("nobody") is None
    postgres.drop(url)


def test_a_console_writing_to_a_lab_server_needs_a_station_name(
    postgres: Cluster, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    assert main(["serve", "--sim", "--db", url, "--port", "0"]) == 2
    assert "needs a name: station_id: in its station file, or --station-id NAME" in capsys.readouterr().err
    postgres.drop(url)


PASSWORD = "correct horse"


def sign_in(client: TestClient, name: str, password: str = PASSWORD) -> int:
    """POST the login form; the status (303: signed in)."""
    csrf = token(client.get("/login").text)
    form = {"csrf_token": csrf, "name": name, "password": password, "next": "/start"}
    return client.post("/login", data=form).status_code


def answer(client: TestClient, csrf: str, run_id: int, key: str, kind: str, value: str) -> str:
    qid = wait_question(client, run_id, key)
    return client.post(
        f"/runs/{run_id}/answer", data={"csrf_token": csrf, "question_id": str(qid), "kind": kind, "answer": value}
    ).text


def who_did_what(location: Path | str, run_id: int) -> tuple[list[tuple[object, ...]], list[tuple[object, ...]]]:
    """The console's records of a run, as a database holds them: its actions, and who did each step."""
    with Store(location) as store:
        actions = store.conn.execute(
            "SELECT path, user_name, signed_in, action, detail, at FROM console_actions WHERE run_id = ? ORDER BY id",
            (run_id,),
        ).fetchall()
        users = store.conn.execute(
            "SELECT s.path, s.attempt, u.user_name, u.signed_in, u.answers FROM step_users u "
            "JOIN steps s ON s.id = u.step_id WHERE s.run_id = ? ORDER BY s.path, s.attempt, u.user_name",
            (run_id,),
        ).fetchall()
    return [tuple(row) for row in actions], [tuple(row) for row in users]


def test_a_console_started_with_the_server_down_signs_in_who_it_knows_and_forwards_its_answers(
    postgres: Cluster, tmp_path: Path
) -> None:
    url = postgres.new_database()
    journal = tmp_path / "bench-w.sqlite"
    with Accounts(url) as accounts:
        accounts.add_user("ivanova", PASSWORD)

    def console() -> Console:
        return Console(
            url, station("bench-w"), require_sign_in=True, lang="en", procedures_dir=PROCEDURES, journal=journal
        )

    with TestClient(create_app(console()), base_url=BASE, follow_redirects=False) as client:
        assert sign_in(client, "ivanova") == 303, "signed in on the server: the journal keeps a copy"
    with Accounts(url) as accounts:
        accounts.add_user("newcomer", PASSWORD)
    postgres.stop("immediate")
    try:
        with TestClient(create_app(console()), base_url=BASE, follow_redirects=False) as client:
            login = html.unescape(client.get("/login").text)
            assert "The results server cannot be reached: the users this station knows sign in" in login
            assert sign_in(client, "newcomer") == 401, "a user this station has never seen"
            assert sign_in(client, "ivanova", "not the password") == 401
            assert sign_in(client, "ivanova") == 303
            csrf = token(client.get("/start").text)
            started = client.post("/start", data=start_form(csrf))
            assert started.headers["location"] == "/runs/1", started.text
            answer(client, csrf, 1, "instruction.mount", "confirm", "y")
            answer(client, csrf, 1, "entry.u", "number", "12")
            wait_page(client, "/runs/1", lambda text: "above the upper limit" in text)
            assert client.post("/runs/1/pause", data={"csrf_token": csrf}).status_code in (204, 303)
            answer(client, csrf, 1, "engine.paused", "choice", "skip")
            answer(client, csrf, 1, "engine.skip_reason", "text", "the probe is broken")
            qid = wait_question(client, 1, "entry.angle")
            form = {"csrf_token": csrf, "question_id": str(qid), "kind": "angle", "deg": "10", "min": "", "sec": ""}
            client.post("/runs/1/answer", data=form)
            page = html.unescape(wait_page(client, "/runs/1", lambda text: 'id="run-status"' in text))
            assert 'data-status="failed"' in page, "the check of the skipped entry cannot pass"
            held = re.search(r'data-held="(\d+)"', page)
            assert held and f"Results are held locally in the station's journal ({held.group(1)} records)" in page
            assert 'id="protocol-provisional"' in page and 'id="protocol-issue"' not in page
            provisional = client.get("/runs/1/protocol.html")
            assert provisional.status_code == 200 and "PROVISIONAL" in provisional.text
            assert 'filename="provisional-bench-w-' in provisional.headers["content-disposition"]
            pdf = client.get("/runs/1/protocol.pdf")
            assert pdf.status_code == 200 and pdf.content[:5] == b"%PDF-"
            assert client.get("/runs/1/protocol.html.p7s").status_code == 409, "a provisional protocol is unsigned"
            client.get("/lang/ru?next=/runs/1")
            assert "ПРЕДВАРИТЕЛЬНЫЙ" in client.get("/runs/1/protocol.html").text
            assert "Предварительный, из журнала станции" in client.get("/runs/1").text
            client.get("/lang/en?next=/runs/1")
            postgres.restart()
            page = wait_page(client, "/runs/1", lambda text: "On the results server: run" in text)
            assert 'id="held-locally"' not in page and 'id="protocol-provisional"' not in page
            issued = client.post("/runs/1/protocol/issue", data={"csrf_token": csrf})
            assert issued.status_code == 303, issued.text
    finally:
        if not postgres.running:
            postgres.restart()
    on_server = int(re.search(r"On the results server: run (\d+)", page).group(1))  # type: ignore[union-attr]
    with Store(url) as server:
        record = registry.find(server, [on_server])
        assert record is not None and record.number, "issued from the server's records"
        assert {row["issued_by"] for row in server.conn.execute("SELECT issued_by FROM protocol_issues")} == {"ivanova"}
    actions, users = who_did_what(journal, 1)
    kinds = [(action[1], action[2], action[3]) for action in actions]
    assert kinds.count(("ivanova", 1, "answer")) == 4 and ("ivanova", 1, "refused") in kinds, kinds
    assert ("ivanova", 1, "pause") in kinds and kinds[0] == ("ivanova", 1, "start")
    assert any("the probe is broken" in action[4] for action in actions)
    assert who_did_what(url, on_server) == (actions, users), "every console record on the server, once"
    postgres.drop(url)


def test_the_journals_copy_of_the_accounts_follows_the_server_and_answers_without_it(
    postgres: Cluster, tmp_path: Path
) -> None:
    url = postgres.new_database()
    journal = tmp_path / "bench-k.sqlite"
    with Accounts(url) as on_server:
        on_server.add_user("ivanova", PASSWORD)
        on_server.add_user("sidorov", PASSWORD)
    forwarder = station_forwarder(journal, url)
    try:
        with Accounts(url, journal, Journaling("bench-k", forwarder)) as station_accounts:
            assert station_accounts.verify("ivanova", PASSWORD) == "ivanova"
            with Accounts(url) as on_server:
                on_server.set_password("ivanova", "a new password")
                on_server.remove_user("sidorov")
            assert station_accounts.verify("ivanova", "a new password") == "ivanova", "the server is the authority"
            assert station_accounts.credential("sidorov") is None
            postgres.stop("immediate")
            try:
                assert station_accounts.verify("ivanova", PASSWORD) is None, "the old password no longer"
                assert station_accounts.verify("ivanova", "a new password") == "ivanova", "from the copy"
                assert station_accounts.offline is not None
                assert station_accounts.verify("sidorov", PASSWORD) is None, "removed on the server: gone from the copy"
            finally:
                postgres.restart()
    finally:
        forwarder.close()
    postgres.drop(url)
