"""The pages over HTTP without a browser: CSRF, sign-in, one run per station, answers, the event stream."""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from support.engine_support import NO_INSTRUMENTS

from app.station import parse_station
from app.storage.store import Store
from app.web.accounts import Accounts
from app.web.console import Console
from app.web.security import needs_sign_in, safe_next
from app.web.server import create_app

PROCEDURES = Path(__file__).parent / "procedures"
BASE = "http://127.0.0.1:8000"


def console(tmp_path: Path, sign_in: bool) -> Console:
    return Console(
        tmp_path / "npo.sqlite",
        parse_station(NO_INSTRUMENTS, "test-station.yaml"),
        require_sign_in=sign_in,
        lang="en",
        procedures_dir=PROCEDURES,
    )


@pytest.fixture
def loopback(tmp_path: Path) -> Iterator[TestClient]:
    with TestClient(create_app(console(tmp_path, False)), base_url=BASE, follow_redirects=False) as client:
        yield client


def token(html: str) -> str:
    found = re.search(r'name="csrf_token" value="([^"]+)"', html)
    assert found, "the page has a form with the CSRF token"
    return found.group(1)


def start_form(csrf: str, **values: str) -> dict[str, str]:
    return {
        "csrf_token": csrf,
        "procedure": "console_test",
        "device": "SN-7",
        "operator": "Ivanov",
        "param.points": "[1]",
        **values,
    }


WAIT_S = 30.0
"""How long a page may take to show what the run behind it does: a deadline by the clock, generous
for a loaded machine, not a count of polls whose own time grows with the load."""


def wait_page(client: TestClient, url: str, shows: Callable[[str], object]) -> str:
    """Fetch ``url`` until ``shows`` is true of the page; the page."""
    deadline = time.monotonic() + WAIT_S
    while not shows(page := client.get(url).text):
        assert time.monotonic() < deadline, f"{url} never showed what was awaited:\n{page}"
        time.sleep(0.02)
    return page


def wait_question(client: TestClient, run_id: int, key: str) -> int:
    def question(html: str) -> re.Match[str] | None:
        found = re.search(r'data-question="(\d+)" data-kind="\w+" data-key="([^"]*)"', html)
        return found if found and found.group(2) == key else None

    found = question(wait_page(client, f"/runs/{run_id}", question))
    assert found is not None
    return int(found.group(1))


def test_which_addresses_need_sign_in() -> None:
    assert not needs_sign_in("127.0.0.1") and not needs_sign_in("::1") and not needs_sign_in("localhost")
    assert needs_sign_in("0.0.0.0") and needs_sign_in("127.0.0.2") and needs_sign_in("192.168.1.10")


def test_redirects_stay_on_the_console() -> None:
    assert safe_next("/runs/3?x=1") == "/runs/3?x=1"
    for bad in ("//evil.example/", "https://evil.example/", "evil", "/\\evil", None, ""):
        assert safe_next(bad) == "/"


def test_a_form_without_the_sessions_token_is_refused(loopback: TestClient) -> None:
    csrf = token(loopback.get("/start").text)
    without = {k: v for k, v in start_form(csrf).items() if k != "csrf_token"}
    assert loopback.post("/start", data=without).status_code == 403
    assert loopback.post("/start", data=start_form("forged")).status_code == 403
    stranger = TestClient(loopback.app, base_url=BASE, follow_redirects=False)
    assert stranger.post("/start", data=start_form(csrf)).status_code == 403, "another browser's token"
    cross = loopback.post("/start", data=start_form(csrf), headers={"Origin": "http://evil.example"})
    assert cross.status_code == 403
    with Store(loopback.app.state.console.db_path) as store:
        assert store.list_runs() == []


def test_start_answer_and_one_run_per_station(loopback: TestClient) -> None:
    csrf = token(loopback.get("/start").text)
    started = loopback.post("/start", data=start_form(csrf))
    assert started.status_code == 303 and started.headers["location"] == "/runs/1"
    assert loopback.get("/").headers["location"] == "/runs/1", "the console opens on the active run"
    again = loopback.post("/start", data=start_form(csrf, device="SN-8"))
    assert again.headers["location"] == "/runs/1", "a second start shows the active run"
    with Store(loopback.app.state.console.db_path) as store:
        assert len(store.list_runs()) == 1
    qid = wait_question(loopback, 1, "instruction.mount")
    page = loopback.get("/runs/1").text
    assert "Mount the device" in page and 'sse-connect="/runs/1/events"' in page
    answered = loopback.post(
        "/runs/1/answer", data={"csrf_token": csrf, "question_id": str(qid), "kind": "confirm", "answer": "y"}
    )
    assert answered.status_code == 303
    qid = wait_question(loopback, 1, "entry.u")
    refused = loopback.post(
        "/runs/1/answer",
        data={"csrf_token": csrf, "question_id": str(qid), "kind": "number", "answer": "abc"},
        headers={"HX-Request": "true"},
    )
    assert refused.status_code == 204 and refused.headers["X-Verdict"] == "refused"
    assert "“abc” is not a number" in loopback.get("/runs/1").text
    qid = wait_question(loopback, 1, "entry.u")
    loopback.post("/runs/1/answer", data={"csrf_token": csrf, "question_id": str(qid), "kind": "number", "answer": "2"})
    qid = wait_question(loopback, 1, "entry.angle")
    loopback.post(
        "/runs/1/answer",
        data={"csrf_token": csrf, "question_id": str(qid), "kind": "angle", "deg": "10", "min": "30", "sec": "36"},
    )
    page = wait_page(loopback, "/runs/1", lambda html: 'id="run-status"' in html)
    assert 'data-status="passed"' in page, re.findall(r'data-status="[^"]*"|class="chip[^<]*<', page)
    with Store(loopback.app.state.console.db_path) as store:
        angle = [m for m in store.show_run(1)["measurements"] if m["name"] == "angle"]
    assert angle[0]["value"] == pytest.approx(10.51)


def test_the_event_stream_carries_the_panels(loopback: TestClient) -> None:
    csrf = token(loopback.get("/start").text)
    loopback.post("/start", data=start_form(csrf))
    wait_question(loopback, 1, "instruction.mount")
    events = []
    with loopback.stream("GET", "/runs/1/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        for line in stream.iter_lines():
            if line.startswith("event: "):
                events.append(line.removeprefix("event: "))
            if "data: " in line and "Mount the device" in line:
                break
            if len(events) > 10:
                break
    assert "status" in events and "question" in events
    loopback.post("/runs/1/abort", data={"csrf_token": csrf})
    wait_page(loopback, "/runs/1", lambda html: 'data-status="aborted"' in html)
    with loopback.stream("GET", "/runs/1/events") as stream:
        body = stream.read().decode()
    assert "event: finished" in body, "a finished run's stream tells the page to reload"


def test_sign_in_is_required_off_loopback(tmp_path: Path) -> None:
    with Accounts(tmp_path / "npo.sqlite") as accounts:
        accounts.add_user("ivanov", "secret-pass")
    with TestClient(create_app(console(tmp_path, True)), base_url=BASE, follow_redirects=False) as client:
        response = client.get("/start")
        assert response.status_code == 303 and response.headers["location"] == "/login?next=%2Fstart"
        assert client.get("/runs/1/events").status_code == 303
        assert client.post("/start", data={}).status_code == 401
        assert client.get("/static/console.css").status_code == 200, "the sign-in page's assets are open"
        page = client.get("/login?next=/start").text
        csrf = token(page)
        assert client.post("/login", data={"name": "ivanov", "password": "secret-pass"}).status_code == 403
        wrong = client.post("/login", data={"csrf_token": csrf, "name": "ivanov", "password": "nope-nope"})
        assert wrong.status_code == 401 and "Wrong name or password" in wrong.text
        before = client.cookies.get("npo_session")
        right = client.post(
            "/login", data={"csrf_token": csrf, "name": "ivanov", "password": "secret-pass", "next": "/start"}
        )
        assert right.status_code == 303 and right.headers["location"] == "/start"
        assert client.cookies.get("npo_session") != before, "a new session on sign-in"
        start = client.get("/start").text
        assert 'class="user">ivanov' in start and 'name="operator" id="operator" value="ivanov" readonly' in start
        new_csrf = token(start)
        assert new_csrf != csrf
        client.post("/start", data=start_form(new_csrf, operator="someone else"))
        with Store(tmp_path / "npo.sqlite") as store:
            assert store.list_runs()[0]["operator"] == "ivanov", "signed in, the operator is the user"
        client.post("/runs/1/abort", data={"csrf_token": new_csrf})
        assert client.post("/logout", data={"csrf_token": new_csrf}).headers["location"] == "/login"
        assert client.get("/start").status_code == 303


def test_the_language_switch(loopback: TestClient) -> None:
    assert "Start a run" in loopback.get("/start").text
    switched = loopback.get("/lang/ru?next=/start")
    assert switched.headers["location"] == "/start"
    assert "Новый прогон" in loopback.get("/start").text
    assert loopback.get("/lang/ru?next=https://evil.example/").headers["location"] == "/"


def test_runs_and_history_pages(loopback: TestClient) -> None:
    assert loopback.get("/runs").status_code == 200
    page = loopback.get("/history?sensor=accel_x&quantity=zero")
    assert page.status_code == 200 and "No calibration results" in page.text
    assert "until" in loopback.get("/history?since=2026-05-01&until=2026-04-01").text
    assert loopback.get("/runs/99").status_code == 404


def test_the_start_page_estimates_the_rotation_and_the_time_a_shorter_series_saves(tmp_path: Path) -> None:
    """Stage 2's matrix as shipped, at each of the dividing head's 4 settings: 2 speeds × 2 delays × 2 noise
    levels × 2 repeats = 16 series of 2 turns each way, 8 at 3 °/s (8 min each) and 8 at 6 °/s (4 min):
    96 min, 6.4 h in all. One turn each way (the harmonic fit on the trigger pulses needs no more) halves
    it, and the page says what it saves."""
    station = parse_station(NO_INSTRUMENTS, "test-station.yaml")
    shipped = Console(tmp_path / "npo.sqlite", station, require_sign_in=False, lang="en")
    with TestClient(create_app(shipped), base_url=BASE, follow_redirects=False) as client:
        page = client.get("/start?procedure=stage2_eps_n").text
        assert re.search(r'id="estimate">The platform turns: 64 series, 6\.4 h</p>', page), page
        shorter = client.get("/start/estimate", params={"procedure": "stage2_eps_n", "param.turns": "1"}).text
        assert "64 series, 3.2 h (with the procedure&#39;s own parameters 6.4 h: saved" in shorter
        assert '<b id="estimate-difference">3.2 h</b>' in shorter
        longer = client.get("/start/estimate", params={"procedure": "stage2_eps_n", "param.turns": "3"}).text
        assert "64 series, 9.6 h" in longer and 'longer by <b id="estimate-difference">3.2 h</b>' in longer
        wrong = client.get("/start/estimate", params={"procedure": "stage2_eps_n", "param.turns": "many"}).text
        assert wrong.strip().endswith('id="estimate"></p>')
        campaign = client.get("/start?procedure=campaign").text
        assert re.search(r"The platform turns: \d+ series", campaign), "the stages a campaign includes count"
