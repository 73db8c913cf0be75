"""End to end in a real headless browser against `npo serve --sim`: a short stage-3 run from the start
page to the protocol's download, a bad entry asked again with its reason, a reload and another
browser showing the same run, an abort in the middle of a series with the bench torn down, sign-in
off loopback with CSRF protection, and the whole campaign watched with the simulated operator."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from support.scripts import SHOWN_TEXT, foreign
from support.sim_campaign import stage_run
from web.serving import Server, start_server

from app.instruments import NoPrompts
from app.station import open_instrument, parse_station
from app.storage.store import Store
from app.web.accounts import Accounts

PASSWORD = "bench-pass-2026"


@pytest.fixture(scope="module")
def console(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The loopback console on the simulator; the browser answers."""
    server = start_server(tmp_path_factory.mktemp("console") / "npo.sqlite", "--sim", "--lang", "en")
    yield server
    assert server.stop() == 0, "".join(server.output)


@pytest.fixture(autouse=True)
def bench_left_free(request: pytest.FixtureRequest, browser: Any) -> Iterator[None]:
    """A run a failed test left waiting is aborted after it: the console has one bench, and the next
    tests could not start theirs (one failure on CI once failed the two tests after it too)."""
    yield
    if "console" not in request.fixturenames:
        return
    server: Server = request.getfixturevalue("console")
    context = browser.new_context()
    try:
        page = context.new_page()
        page.on("dialog", lambda dialog: dialog.accept())
        page.goto(server.url)  # the console opens on its active run, if it has one
        if re.search(r"/runs/\d+$", page.url) and page.locator("#abort").count():
            page.click("#abort")
            page.wait_for_selector("#run-status", timeout=30_000)
    finally:
        context.close()


# ---------------------------------------------------------------------------------- helpers
def wait_key(page: Any, key: str, text: str | None = None, timeout_ms: int = 20_000) -> int:
    """Wait for the question ``key`` (its prompt containing ``text``); its id."""
    page.wait_for_function(
        "([key, text]) => { const q = document.querySelector('#question');"
        " return q && q.dataset.key === key && (!text || q.innerText.includes(text)); }",
        arg=[key, text],
        timeout=timeout_ms,
    )
    return int(page.get_attribute("#question", "data-question"))


def start_run(page: Any, server: Server, procedure: str, device: str, operator: str | None, **parameters: str) -> int:
    page.goto(f"{server.url}/start?procedure={procedure}")
    page.fill("#device", device)
    if operator is not None:
        page.fill("#operator", operator)
    if procedure == "stage3_kpa5":  # stage 3 on its own: the nominal K_a, a deviation the run records
        page.fill("#calibration-override", "a test of the console, not of the device")
    if parameters:
        page.click("details.params summary")
        for name, value in parameters.items():
            page.fill(f"#param-{name}", value)
    page.click("#start-run")
    page.wait_for_url(re.compile(r"/runs/\d+$"))
    return int(page.url.rsplit("/", 1)[1])


ROOM = (("ambient.air_temperature_c", "21.5"), ("ambient.pressure_kpa", "100.2"), ("ambient.humidity_pct", "45"))
"""The room's air, asked as every stage begins."""


def room(page: Any) -> None:
    for number, (key, value) in enumerate(ROOM):
        # the run's first question comes after its instruments are opened and identified: on a machine
        # loaded by the other worker's kill-and-resume processes that took over the 20 s of the others
        wait_key(page, key, timeout_ms=60_000 if number == 0 else 20_000)
        page.fill("#answer-value", value)
        page.click("#answer-send")


def angle(page: Any, degrees: str, minutes: str = "", seconds: str = "") -> None:
    page.fill("#angle-deg", degrees)
    page.fill("#angle-min", minutes)
    page.fill("#angle-sec", seconds)
    page.click("#answer-send")


def final_status(page: Any, timeout_ms: int = 30_000) -> str:
    page.wait_for_selector("#run-status", timeout=timeout_ms)
    return str(page.get_attribute("#run-status", "data-status"))


def show_run(server: Server, run_id: int) -> dict[str, Any]:
    with Store(server.db) as store:
        return store.show_run(run_id)


def completed(page: Any, server: Server, run_id: int) -> None:
    """The run went through to its end and every check passed."""
    status = final_status(page)
    failed = [m["step_path"] for m in show_run(server, run_id)["measurements"] if m["verdict"] == "fail"]
    assert status == "passed" and not failed, (status, failed)


ONE_POSITION = {"psi_values": "[90]", "theta_values": "[0]", "phi_values": "[0]"}


# ---------------------------------------------------------------------------------- the tests
def test_a_short_stage3_run_from_start_to_protocol(console: Server, page: Any, shoot: Any) -> None:
    page.goto(f"{console.url}/start?procedure=stage3_kpa5")
    page.click("#check-instruments")
    page.wait_for_selector("#station .pass")
    assert page.locator("#station .fail").count() == 0, page.inner_text("#station")
    shoot(page, "start")
    run_id = start_run(
        page, console, "stage3_kpa5", "НПО-101", "Ivanov", psi_values="[0, 90]", theta_values="[0]", phi_values="[0]"
    )
    room(page)
    wait_key(page, "instruction.mount")
    assert "Step 2 of 28" in page.inner_text("#panel-status")
    page.click("#answer-yes")
    wait_key(page, "stand.set", "Ψ = 0°")
    page.click("#answer-yes")
    wait_key(page, "stand.set", "Ψ = 90°")
    assert page.locator("#matrix .cell.passed").count() == 1 and page.locator("#matrix .cell.current").count() == 1
    page.click("#answer-no")  # the stand is not exactly at the setting: the verniers are read
    wait_key(page, "stand.psi")
    angle(page, "89", "57")
    wait_key(page, "stand.theta")
    angle(page, "0", "6")
    wait_key(page, "stand.phi")
    angle(page, "-0", "6")
    completed(page, console, run_id)
    assert page.locator("#results tbody tr").count() == 6
    shoot(page, "results")
    assert page.locator("#protocol-pdf").count() == 0, "no PDF before the protocol is issued"
    page.click("#protocol-issue")
    page.wait_for_selector("#protocol-designation")
    with page.expect_download() as html_download:
        page.click("#protocol-html")
    html = Path(html_download.value.path()).read_text(encoding="utf-8")
    assert "НПО-101" in html and re.search(r"NPO-\d{4}-\d{4}", html)
    assert html_download.value.suggested_filename.endswith(".en.html")
    with page.expect_download() as pdf_download:
        page.click("#protocol-pdf")
    assert Path(pdf_download.value.path()).read_bytes()[:5] == b"%PDF-"
    info = show_run(console, run_id)
    assert info["operator"] == "Ivanov"
    stand = [m for m in info["measurements"] if m["step_path"] == "positions[2].stand" and m["name"] == "set.psi_deg"]
    assert stand and stand[0]["value"] == pytest.approx(89.95)
    with Accounts(console.db) as accounts:
        who = accounts.step_users(run_id)
    mount = next(step["id"] for step in info["steps"] if step["path"] == "mount")
    assert who[mount] == [{"user": "Ivanov", "signed_in": False, "answers": 1}]


def test_the_start_page_says_what_a_shorter_stage2_series_saves(console: Server, page: Any) -> None:
    """Typing fewer turns each way in stage 2's parameters updates the estimate as it is typed."""
    page.goto(f"{console.url}/start?procedure=stage2_eps_n")
    assert page.text_content("#estimate") == "The platform turns: 64 series, 6.4 h"
    page.click("details.params summary")
    page.fill("#param-turns", "1")
    page.wait_for_selector("#estimate-difference")
    assert page.text_content("#estimate-difference") == "3.2 h"
    assert "saved" in (page.text_content("#estimate") or "")


def test_a_bad_entry_is_asked_again_with_the_reason(console: Server, page: Any, shoot: Any) -> None:
    run_id = start_run(page, console, "stage3_kpa5", "НПО-102", "Petrov", **ONE_POSITION)
    wait_key(page, "ambient.air_temperature_c")
    page.fill("#answer-value", "215")  # 21.5 °C with its decimal point lost
    page.click("#answer-send")
    page.wait_for_selector("#refusal")
    assert "215 °C is above the upper limit 40 °C" in page.inner_text("#refusal")
    assert page.get_attribute("#question", "data-key") == "ambient.air_temperature_c"
    room(page)
    wait_key(page, "instruction.mount")
    page.click("#answer-yes")
    wait_key(page, "stand.set")
    page.click("#answer-no")
    first = wait_key(page, "stand.psi")
    angle(page, "90", "75")
    page.wait_for_selector("#refusal")
    assert "minutes must be in [0, 60), not 75" in page.inner_text("#refusal")
    again = int(page.get_attribute("#question", "data-question"))
    assert again != first and page.get_attribute("#question", "data-key") == "stand.psi"
    assert page.input_value("#angle-min") == "", "asked again with an empty form"
    shoot(page, "question")
    angle(page, "400")
    page.wait_for_function("() => (document.querySelector('#refusal') || {}).innerText?.includes('above')")
    assert "400° is above the upper limit 360°" in page.inner_text("#refusal")
    angle(page, "90", "3")
    wait_key(page, "stand.theta")
    assert page.locator("#refusal").count() == 0
    angle(page, "0")
    wait_key(page, "stand.phi")
    angle(page, "0.1")
    completed(page, console, run_id)
    with Accounts(console.db) as accounts:
        refused = [a for a in accounts.actions(run_id) if a["action"] == "refused"]
    assert [a["path"] for a in refused] == ["ambient", "positions[1].stand", "positions[1].stand"]


def test_what_is_typed_survives_the_event_stream_reconnecting(console: Server, page: Any) -> None:
    """A stream that opens sends every panel as it stands, the question the page shows among them:
    the operator's half-typed answer stays (once, a loaded machine's late stream emptied the field
    between the test's typing and its click, and "" was refused as not a number)."""
    run_id = start_run(page, console, "stage3_kpa5", "НПО-106", "Petrov", **ONE_POSITION)
    question = wait_key(page, "ambient.air_temperature_c")
    page.route("**/events", lambda route: route.fulfill(status=503, body="down"))  # the network drops
    page.reload()
    assert wait_key(page, "ambient.air_temperature_c") == question
    page.evaluate(
        "() => { window.questionFrames = 0; document.body.addEventListener('htmx:sseBeforeMessage',"
        " (event) => { if (event.target.id === 'panel-question') window.questionFrames += 1; }); }"
    )
    page.fill("#answer-value", "21.5")
    page.unroute("**/events")  # back: the stream reconnects and sends the question again
    page.wait_for_function("() => window.questionFrames > 0")
    assert page.input_value("#answer-value") == "21.5"
    page.click("#answer-send")
    wait_key(page, "ambient.pressure_kpa")
    page.click("#abort")
    assert final_status(page) == "aborted"
    with Accounts(console.db) as accounts:
        answers = [a["detail"] for a in accounts.actions(run_id) if a["action"] in ("answer", "refused")]
    assert answers[:1] == ["ambient.air_temperature_c: '21.5'"], answers


def test_a_reload_and_another_browser_show_the_same_run(console: Server, browser: Any, page: Any) -> None:
    run_id = start_run(page, console, "stage3_kpa5", "НПО-103", "Sidorov", **ONE_POSITION)
    room(page)
    question = wait_key(page, "instruction.mount")
    page.reload()
    assert page.url.endswith(f"/runs/{run_id}") and wait_key(page, "instruction.mount") == question
    other = browser.new_context(viewport={"width": 1280, "height": 860})
    try:
        second = other.new_page()
        second.goto(console.url)
        assert second.url.endswith(f"/runs/{run_id}"), "the console opens on the active run"
        assert wait_key(second, "instruction.mount") == question
        second.goto(f"{console.url}/start?procedure=stage3_kpa5")
        assert second.is_disabled("#start-run") and "A run is active" in second.inner_text("main")
        csrf = second.input_value("#start-form input[name=csrf_token]")
        response = second.request.post(
            f"{console.url}/start",
            form={"csrf_token": csrf, "procedure": "stage3_kpa5", "device": "НПО-999", "operator": "Intruder"},
        )
        assert response.url.endswith(f"/runs/{run_id}"), "a second start goes to the active run"
        with Store(console.db) as store:
            assert [r["device"] for r in store.list_runs()].count("НПО-999") == 0
        second.goto(console.url)
        second.click("#answer-yes")  # answered in the other browser: the first page follows
        wait_key(page, "stand.set")
    finally:
        other.close()
    page.context.close()  # every browser closed: the run lives on in the server
    fresh = browser.new_context().new_page()
    try:
        fresh.goto(console.url)
        assert fresh.url.endswith(f"/runs/{run_id}")
        wait_key(fresh, "stand.set")
        fresh.click("#answer-yes")
        completed(fresh, console, run_id)
    finally:
        fresh.context.close()


def test_an_abort_in_a_series_stops_the_platform_and_sets_sa1_to_a(console: Server, page: Any, shoot: Any) -> None:
    run_id = start_run(page, console, "stage3_kpa5", "НПО-104", "Ivanov", turns="10", speed_dps="2", **ONE_POSITION)
    room(page)
    wait_key(page, "instruction.mount")
    page.click("#answer-yes")
    wait_key(page, "stand.set")
    page.click("#answer-yes")
    page.wait_for_selector("#series")
    page.wait_for_function("() => Number(document.querySelector('#trip-count').innerText) >= 6")
    progress = page.inner_text("#panel-status")
    assert "positions[1].series" in progress and not re.search(r"\wpositions\[1\]\.series", progress), progress
    shoot(page, "series")
    station = parse_station(Store(console.db).run_row(run_id)["station_text"], "stored station")
    sa1 = open_instrument(station.instruments["sa1"], NoPrompts(), "en")
    platform = open_instrument(station.instruments["platform"], NoPrompts(), "en")
    try:
        assert sa1.position() == "omega" and platform.status().rotating, "mid-series"
        page.click("#abort")
        assert final_status(page) == "aborted"
        assert sa1.position() == "a"
        assert not platform.status().rotating
    finally:
        sa1.close()
        platform.close()
    info = show_run(console, run_id)
    assert info["status"] == "aborted"
    series = [s for s in info["steps"] if s["path"] == "positions[1].series"]
    assert [s["state"] for s in series] == ["aborted"]
    assert any(entry["kind"] == "abort" for entry in info["log"])


@pytest.fixture(scope="module")
def signed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A console off loopback (127.0.0.2), with an account and years of stage-1 calibrations."""
    folder = tmp_path_factory.mktemp("signed")
    db = folder / "npo.sqlite"
    with Store(db) as store:
        for number, when in enumerate(("2024-03-12", "2024-11-05", "2025-06-20", "2026-02-10", "2026-11-30")):
            run_id = stage_run(store, folder, "stage1_calibration", device="НПО-017", seed=number + 1)
            stamp = f"{when}T09:{10 + number}:00.000+00:00"
            store.conn.execute("UPDATE calibrations SET created = ? WHERE run_id = ?", (stamp, run_id))
            store.conn.execute("UPDATE runs SET started = ?, finished = ? WHERE id = ?", (stamp, stamp, run_id))
    with Accounts(db) as accounts:
        accounts.add_user("ivanov", PASSWORD)
    server = start_server(db, "--sim", "--lang", "en", "--host", "127.0.0.2")
    yield server
    assert server.stop() == 0, "".join(server.output)


def test_sign_in_is_required_off_loopback_and_forms_need_the_token(signed: Server, page: Any, shoot: Any) -> None:
    assert signed.url.startswith("http://127.0.0.2:")
    page.goto(f"{signed.url}/start")
    assert "/login?next=%2Fstart" in page.url
    assert page.request.post(f"{signed.url}/start", form={"procedure": "stage3_kpa5"}, max_redirects=0).status == 401
    page.fill("input[name=name]", "ivanov")
    page.fill("input[name=password]", "not-the-password")
    page.click("button[type=submit]")
    assert "Wrong name or password" in page.inner_text("main")
    page.fill("input[name=password]", PASSWORD)
    page.click("button[type=submit]")
    page.wait_for_url(re.compile(r"/start$"))
    assert page.inner_text(".user") == "ivanov" and page.input_value("#operator") == "ivanov"
    form = {"procedure": "stage3_kpa5", "device": "НПО-105", "operator": "ivanov"}
    assert page.request.post(f"{signed.url}/start", form=form, max_redirects=0).status == 403, "no token"
    assert (
        page.request.post(f"{signed.url}/start", form={**form, "csrf_token": "forged"}, max_redirects=0).status == 403
    )
    csrf = page.input_value("#start-form input[name=csrf_token]")
    cross = page.request.post(
        f"{signed.url}/start",
        form={**form, "csrf_token": csrf},
        headers={"Origin": "http://evil.example"},
        max_redirects=0,
    )
    assert cross.status == 403, "a page of another site cannot post with the user's cookie"
    with Store(signed.db) as store:
        assert all(r["procedure"] == "stage1_calibration" for r in store.list_runs())
    page.goto(f"{signed.url}/history?sensor=accel_x&quantity=zero")
    assert page.locator("#trend svg circle").count() >= 5 and page.locator("#history tbody tr").count() == 5
    shoot(page, "history")
    page.goto(f"{signed.url}/runs")
    assert page.locator("#runs tbody tr").count() == 5
    page.click("text=Sign out")
    page.wait_for_url(re.compile(r"/login"))


@pytest.mark.slow
def test_the_whole_campaign_watched_with_the_simulated_operator(tmp_path: Path, page: Any, shoot: Any) -> None:
    server = start_server(tmp_path / "npo.sqlite", "--sim", "--operator-sim", "--lang", "ru")
    try:
        started = time.monotonic()
        run_id = start_run(page, server, "campaign", "НПО-106", "Симулятор")
        page.wait_for_selector("text=Отвечает симулированный оператор")
        page.wait_for_function("() => document.querySelectorAll('#matrix .cell.passed').length >= 20", timeout=120_000)
        assert page.locator(".progress-row").count() == 2, "the campaign and its stage"
        assert "stage3_kpa5" in page.inner_text("#panel-status") or "Этап 3" in page.inner_text("#panel-status")
        shoot(page, "campaign")
        assert final_status(page, timeout_ms=180_000) == "passed"
        info = show_run(server, run_id)
        stages = [show_run(server, child) for child in info["child_runs"]]
        assert [stage["status"] for stage in stages] == ["passed", "passed", "passed"]
        assert len([m for m in stages[2]["measurements"] if m["verdict"] == "pass"]) == 216
        assert page.locator("#protocol-issue").count() == 1
        # the constants stage 1 found, and the checks by stage and condition, folded
        assert page.locator("#constants tbody tr").count() == 8
        assert "Масштабный коэффициент" in page.inner_text("#constants") and "±" in page.inner_text("#constants")
        assert page.locator("#results details.stage").count() == 3
        conditions = page.locator("#results details.condition")
        # stage 2's series: 8 conditions at each of the 4 settings of the dividing head, the campaign's one repeat
        assert conditions.count() == 2 + 32 + 72, "stage 1 and 2's own checks, each εN series, each position"
        assert page.locator("#results details.condition[open]").count() <= 2, "passed conditions are folded"
        assert page.locator("#results tbody tr:visible").count() < 30, "not 240 rows"
        assert not foreign(page.evaluate(SHOWN_TEXT), "ru"), sorted(set(foreign(page.evaluate(SHOWN_TEXT), "ru")))
        print(f"campaign in the browser: {time.monotonic() - started:.0f} s")
    finally:
        assert server.stop() == 0, "".join(server.output)
