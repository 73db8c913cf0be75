"""The console against a hostile web page, a hostile client and a password guesser (issue 14), each
attack tried against the console served by uvicorn on a real socket, on loopback and on all
addresses: a foreign Host (DNS rebinding), a POST from another origin, a body or a field too large,
sessions asked for in a loop, a session outliving its password or its user, guessed passwords, a
GET that would issue a protocol, a large plan holding up every other request, an event stream
closed by its client or cut by the server's stop, and the headers every response carries."""

from __future__ import annotations

import logging
import re
import socket
import sqlite3
import struct
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from web.live import Live, serving

from app.procedures.parameters import MAX_TEXT_LENGTH
from app.web.accounts import Accounts
from app.web.headers import CONTENT_SECURITY_POLICY
from app.web.hosts import HostPolicy
from app.web.limits import MAX_BODY_BYTES
from app.web.security import LIFETIME_S, Sessions, SessionsFull
from app.web.throttle import SignInThrottle

PASSWORD = "bench-pass-2026"
BINDS = ("127.0.0.1", "0.0.0.0")


def token(html: str) -> str:
    found = re.search(r'name="csrf_token" value="([^"]+)"', html)
    assert found, "the page has a form with the CSRF token"
    return found.group(1)


def client(live: Live, host: str | None = None) -> httpx.Client:
    headers = {"host": host} if host else {}
    return httpx.Client(base_url=live.url, headers=headers, follow_redirects=False, verify=False, timeout=30)


def runs_in(db: Path) -> int:
    if not db.exists():
        return 0
    with sqlite3.connect(db) as conn:
        return int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])


def start_form(csrf: str, **values: str) -> dict[str, str]:
    return {"csrf_token": csrf, "procedure": "console_test", "device": "SN-7", "operator": "Ivanov", **values}


def signed_in(live: Live, name: str = "ivanov", password: str = PASSWORD) -> httpx.Client:
    browser = client(live)
    csrf = token(browser.get("/login").text)
    answer = browser.post("/login", data={"csrf_token": csrf, "name": name, "password": password, "next": "/start"})
    assert answer.status_code == 303, answer.text
    return browser


@pytest.fixture
def accounts_db(tmp_path: Path) -> Path:
    db = tmp_path / "npo.sqlite"
    with Accounts(db) as accounts:
        accounts.add_user("ivanov", PASSWORD)
    return db


# ---------------------------------------------------------------------------------- DNS rebinding
@pytest.mark.parametrize("bind", BINDS)
def test_a_foreign_host_is_refused_before_any_route(tmp_path: Path, bind: str) -> None:
    db = tmp_path / "npo.sqlite"
    with serving(db, bind, allowed=("bench.lab.local",)) as live:
        port = live.port
        for name in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}", f"bench.lab.local:{port}"):
            assert client(live, name).get("/login").status_code in (200, 303), name
        own = client(live)
        csrf = token(own.get("/login").text)
        for foreign in (f"evil.example:{port}", "evil.example", f"127.0.0.1:{port + 1}", f"localhost.evil:{port}"):
            rebound = client(live, foreign)
            rebound.cookies = own.cookies
            page = rebound.get("/start")
            assert page.status_code == 400 and "allowed-host" in page.text, (foreign, page.status_code)
            # the page of a rebound name sends its own name as Host and as Origin: refused before the route
            posted = rebound.post(
                "/start", data=start_form(csrf), headers={"origin": f"http://{foreign}", "host": foreign}
            )
            assert posted.status_code == 400, (foreign, posted.status_code)
        assert runs_in(db) == 0, "no run was started"


def test_a_post_from_another_origin_is_refused_even_with_the_token(tmp_path: Path) -> None:
    db = tmp_path / "npo.sqlite"
    with serving(db) as live:
        browser = client(live)
        csrf = token(browser.get("/start").text)
        for origin in (f"http://evil.example:{live.port}", "null", f"https://127.0.0.1:{live.port}"):
            answer = browser.post("/start", data=start_form(csrf), headers={"origin": origin})
            assert answer.status_code == 403, origin
        assert runs_in(db) == 0
        other_name = browser.post(
            "/start",
            data=start_form(csrf, **{"param.points": "[1]"}),
            headers={"origin": f"http://localhost:{live.port}"},
        )
        assert other_name.status_code == 303, "an origin under a name the console is served under is its own"
        assert runs_in(db) == 1


def test_the_names_a_console_answers_to() -> None:
    policy = HostPolicy.serving("192.168.1.10", 8443, ["Bench.Lab.Local", "bench:9000", "fe80::1"])
    for accepted in ("127.0.0.1:8443", "LOCALHOST:8443", "[::1]:8443", "192.168.1.10:8443", "bench.lab.local:8443"):
        assert policy.accepts(accepted), accepted
    assert policy.accepts("bench:9000") and policy.accepts("[fe80::1]:8443")
    for refused in ("bench.lab.local", "127.0.0.1", "192.168.1.10:80", "evil.example:8443", "bench:8443"):
        assert not policy.accepts(refused), refused
    on_443 = HostPolicy.serving("0.0.0.0", 443, ["bench.lab.local"])
    assert on_443.accepts("bench.lab.local") and on_443.accepts("bench.lab.local:443")
    assert not on_443.accepts("0.0.0.0:443"), "a wildcard address is no name"


# ---------------------------------------------------------------------------------- headers
@pytest.mark.parametrize("bind", BINDS)
def test_every_response_carries_the_security_headers(tmp_path: Path, bind: str) -> None:
    with serving(tmp_path / "npo.sqlite", bind) as live:
        for answer in (
            client(live).get("/login"),
            client(live).get("/static/console.js"),
            client(live, "evil.example").get("/login"),
        ):
            assert answer.headers["content-security-policy"] == CONTENT_SECURITY_POLICY
            assert answer.headers["x-content-type-options"] == "nosniff"
            assert answer.headers["referrer-policy"] == "same-origin"
            assert "strict-transport-security" not in answer.headers, "HSTS only over HTTPS"
    policy = dict(part.strip().split(" ", 1) for part in CONTENT_SECURITY_POLICY.split(";"))
    assert policy["frame-ancestors"] == "'none'" and policy["script-src"] == "'self'"


def test_the_templates_hold_no_inline_script() -> None:
    templates = Path(__file__).resolve().parents[2] / "app" / "web" / "templates"
    for path in templates.rglob("*.html"):
        text = path.read_text(encoding="utf-8")
        for script in re.findall(r"<script\b[^>]*>", text):
            assert "src=" in script, f"{path.name}: inline script {script}"
        assert not re.search(r"\son[a-z]+\s*=", text), f"{path.name}: an inline event handler"
        assert "javascript:" not in text and "hx-on" not in text, path.name


# ---------------------------------------------------------------------------------- limits
def test_a_body_beyond_the_cap_is_refused_before_the_route(tmp_path: Path) -> None:
    db = tmp_path / "npo.sqlite"
    with serving(db) as live:
        browser = client(live)
        csrf = token(browser.get("/start").text)
        padding = "x" * MAX_BODY_BYTES
        declared = browser.post("/start", data=start_form(csrf, note=padding))
        assert declared.status_code == 413 and "64 KiB" in declared.text

        def chunks() -> Iterator[bytes]:  # no Content-Length: counted as it arrives
            yield f"csrf_token={csrf}&procedure=console_test&device=SN-7&note=".encode()
            for _ in range(MAX_BODY_BYTES // 1024 + 1):
                yield b"x" * 1024

        streamed = browser.post(
            "/start", content=chunks(), headers={"content-type": "application/x-www-form-urlencoded"}
        )
        assert streamed.status_code == 413
        assert runs_in(db) == 0


def test_a_field_beyond_its_length_is_refused_by_its_name(tmp_path: Path) -> None:
    db = tmp_path / "npo.sqlite"
    with serving(db) as live:
        browser = client(live)
        csrf = token(browser.get("/start").text)
        for name, limit in (("device", 64), ("operator", 64), ("param.points", MAX_TEXT_LENGTH)):
            long = "1" * (limit + 1)
            answer = browser.post("/start", data=start_form(csrf, **{name: long}))
            assert answer.status_code == 400 and f"«{name}»" in answer.text and str(limit) in answer.text, name
        assert runs_in(db) == 0
        exact = browser.post("/start", data=start_form(csrf, device="D" * 64, **{"param.points": "[1]"}))
        assert exact.status_code == 303, "64 characters are allowed"
        run_id = int(exact.headers["location"].rsplit("/", 1)[1])
        question = re.search(r'data-question="(\d+)"', wait_for(browser, f"/runs/{run_id}", 'data-question="'))
        assert question
        answer = browser.post(
            f"/runs/{run_id}/answer",
            data={"csrf_token": csrf, "question_id": question.group(1), "kind": "text", "answer": "a" * 2001},
        )
        assert answer.status_code == 400 and "«answer»" in answer.text


def wait_for(browser: httpx.Client, path: str, text: str, timeout_s: float = 10.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        html = browser.get(path).text
        if text in html:
            return html
        time.sleep(0.05)
    raise AssertionError(f"{path} never showed {text!r}")


# ---------------------------------------------------------------------------------- sessions
def test_sessions_are_made_only_for_a_page_with_a_form(tmp_path: Path) -> None:
    with serving(tmp_path / "npo.sqlite") as live:
        for _ in range(30):
            for path in ("/history", "/runs", "/static/console.css", "/start/estimate?procedure=console_test"):
                answer = client(live).get(path)
                assert answer.status_code == 200 and "set-cookie" not in answer.headers, path
        assert len(live.console.sessions) == 0
        assert "set-cookie" in client(live).get("/start").headers, "the start page has a form"
        assert len(live.console.sessions) == 1


def test_the_number_of_sessions_is_capped() -> None:
    sessions = Sessions("en", max_sessions=3)
    signed = [sessions.new(user="ivanov", credential="c"), sessions.new(user="petrov", credential="c")]
    first = sessions.new()
    second = sessions.new()  # full: the anonymous session seen least recently goes
    assert len(sessions) == 3 and sessions.get(first.id) is None and sessions.get(second.id) is second
    assert all(sessions.get(s.id) is s for s in signed), "a signed-in session is never pushed out"
    sessions.new(user="sidorov", credential="c")
    with pytest.raises(SessionsFull):
        sessions.new()


def test_a_session_ends_after_its_lifetime_however_busy() -> None:
    sessions = Sessions("en")
    session = sessions.new(user="ivanov", credential="c")
    session.created -= LIFETIME_S + 1
    session.seen = time.monotonic()
    assert sessions.get(session.id) is None


@pytest.mark.parametrize("change", ["password", "removed"])
def test_a_session_ends_when_its_password_changes_or_its_user_goes(accounts_db: Path, change: str) -> None:
    with serving(accounts_db, "0.0.0.0") as live:
        browser = signed_in(live)
        assert browser.get("/start").status_code == 200
        with Accounts(accounts_db) as accounts:  # as `npo users` does, from another connection
            if change == "password":
                accounts.set_password("ivanov", "another-pass-1")
            else:
                accounts.remove_user("ivanov")
        answer = browser.get("/start")
        assert answer.status_code == 303 and answer.headers["location"].startswith("/login")
        assert len(live.console.sessions) == 0


# ---------------------------------------------------------------------------------- password guessing
def test_growing_delays_then_a_lock() -> None:
    now = [0.0]
    throttle = SignInThrottle(account_failures=5, clock=lambda: now[0])
    delays = [throttle.failed("ivanov", "10.0.0.1") for _ in range(4)]
    assert delays == [0.25, 0.5, 1.0, 2.0]
    assert throttle.retry_after_s("ivanov", "10.0.0.2") is None
    throttle.failed("ivanov", "10.0.0.3")
    assert throttle.retry_after_s("IVANOV", "10.0.0.9") == 300, "the name is locked from any address"
    now[0] += 301
    assert throttle.retry_after_s("ivanov", "10.0.0.9") is None, "the lock is temporary"


def test_guessed_passwords_are_locked_out_alike_for_known_and_unknown_names(
    accounts_db: Path, caplog: pytest.LogCaptureFixture
) -> None:
    throttle = SignInThrottle(account_failures=3, address_failures=8, base_delay_s=0.01, max_delay_s=0.02)
    with serving(accounts_db, "0.0.0.0", throttle=throttle) as live:
        browser = client(live)
        csrf = token(browser.get("/login").text)

        def attempt(name: str, password: str) -> httpx.Response:
            return browser.post("/login", data={"csrf_token": csrf, "name": name, "password": password})

        answers: dict[str, list[httpx.Response]] = {}
        with caplog.at_level(logging.WARNING, logger="npo.web"):
            for name in ("ivanov", "nobody"):
                answers[name] = [attempt(name, f"guess-{n}") for n in range(4)]
        for name, seen in answers.items():
            assert [a.status_code for a in seen] == [401, 401, 401, 429], name
            assert int(seen[-1].headers["retry-after"]) > 0
        assert answers["ivanov"][-1].text == answers["nobody"][-1].text.replace("nobody", "ivanov")
        assert answers["ivanov"][0].text == answers["nobody"][0].text.replace("nobody", "ivanov")
        assert attempt("ivanov", PASSWORD).status_code == 429, "locked: the right password too"
        assert "sign-in locked" in caplog.text and "'ivanov'" in caplog.text and "'nobody'" in caplog.text
        for n in range(2):  # the address has 6 failures: two more on new names lock it
            assert attempt(f"user{n}", "guess").status_code == 401
        locked = attempt("user9", "guess")
        assert locked.status_code == 429 and "address" in caplog.text


# ---------------------------------------------------------------------------------- event streams
def test_an_event_stream_closed_by_its_client_or_cut_by_a_stop_leaves_no_traceback(tmp_path: Path) -> None:
    with serving(tmp_path / "npo.sqlite") as live:
        browser = client(live)
        csrf = token(browser.get("/start").text)
        started = browser.post("/start", data=start_form(csrf, **{"param.points": "[1, 2]"}))
        run_id = int(started.headers["location"].rsplit("/", 1)[1])
        question = re.search(r'data-question="(\d+)"', wait_for(browser, f"/runs/{run_id}", 'data-question="'))
        assert question

        def stream() -> socket.socket:
            sock = socket.create_connection(("127.0.0.1", live.port))
            sock.sendall(
                f"GET /runs/{run_id}/events HTTP/1.1\r\nHost: 127.0.0.1:{live.port}\r\n"
                f"Cookie: npo_session={browser.cookies['npo_session']}\r\n\r\n".encode()
            )
            assert b"text/event-stream" in sock.recv(4096)
            return sock

        reset, closed, left_open = stream(), stream(), stream()
        reset.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        reset.close()
        closed.close()
        answered = browser.post(
            f"/runs/{run_id}/answer",
            data={"csrf_token": csrf, "question_id": question.group(1), "kind": "confirm", "answer": "y"},
        )
        assert answered.status_code == 303
        wait_for(browser, f"/runs/{run_id}", "entry.u")  # the streams had a change to send
        time.sleep(2 * 0.12)
        assert live.log.records == [], live.logged()
    left_open.close()
    assert not [r for r in live.log.records if r.levelno >= logging.ERROR or r.exc_info], live.logged()


# ---------------------------------------------------------------------------------- the event loop
LARGE_PLAN = """\
schema: npo-procedure/1
id: large_plan
version: "1.0"
title: {ru: "Большой план", en: "A large plan"}
instruments: []
parameters:
  a: {value: [1], title: {ru: "A", en: "A"}}
  b: {value: [1], title: {ru: "B", en: "B"}}
steps:
  - id: outer
    kind: loop
    matrix: {row: $a}
    steps:
      - id: inner
        kind: loop
        matrix: {column: $b}
        steps:
          - id: look
            kind: instruction
            text: {ru: "Посмотрите", en: "Look"}
"""


def test_a_large_plan_does_not_hold_up_other_requests(tmp_path: Path) -> None:
    """A start whose plan has 20,000 steps (which held every request up for 4 s when it ran on the loop) is expanded off the event loop:
    other requests are answered while it is."""
    procedures = tmp_path / "procedures"
    procedures.mkdir()
    (procedures / "large_plan.yaml").write_text(LARGE_PLAN, encoding="utf-8")
    with serving(tmp_path / "npo.sqlite", procedures_dir=procedures) as live:
        browser = client(live)
        csrf = token(browser.get("/start?procedure=large_plan").text)
        form = {
            "csrf_token": csrf,
            "procedure": "large_plan",
            "device": "SN-7",
            "operator": "Ivanov",
            "param.a": "[" + ", ".join(str(n) for n in range(1000)) + "]",
            "param.b": "[" + ", ".join(str(n) for n in range(20)) + "]",
        }
        done = threading.Event()
        slow: list[httpx.Response] = []

        def post() -> None:
            slow.append(browser.post("/start", data=form))
            done.set()

        answered_meanwhile = 0
        worker = threading.Thread(target=post)
        worker.start()
        other = client(live)
        while not done.is_set():
            if other.get("/static/console.css").status_code == 200 and not done.is_set():
                answered_meanwhile += 1
        worker.join()
        assert slow[0].status_code == 303, slow[0].text
        assert answered_meanwhile > 0, "no other request was answered while the plan was expanded"
