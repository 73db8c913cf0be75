"""The console in Russian, in Chromium, on a database that already holds an English run of the same
procedure: a stage-3 run started (the same procedure in the other language is one procedure), a
vernier reading far from the setting asked again with the difference and kept as a deviation, and
every page read for words of the other script (identifiers — step paths, station names, procedure
ids, in monospace — are codes, not words), the live series' angles with the decimal comma. The protocol downloaded in Russian names the deviation
and has its number once in its running header."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from support.scripts import SHOWN_TEXT, foreign
from web.serving import ROOT, Server, start_server

from app.storage.store import Store

ONE_POSITION = {"psi_values": "[90]", "theta_values": "[0]", "phi_values": "[0]"}


@pytest.fixture(scope="module")
def russian(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """`npo serve --sim` with no --lang (the default: Russian) on a database holding an English run."""
    folder = tmp_path_factory.mktemp("russian")
    db = folder / "npo.sqlite"
    english = subprocess.run(
        [sys.executable, "-m", "app.cli.main", "run", "stage3_kpa5", "--sim", "--operator-sim", "--lang", "en"]
        + ["--device", "SN-001", "--operator", "Ivanova", "--db", str(db), "--quiet"]
        + ["--calibration-override", "a trial of the languages, no stage 1 needed"]
        + [f"--param={name}={value}" for name, value in ONE_POSITION.items()],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert english.returncode == 0, english.stderr
    server = start_server(db, "--sim")
    yield server
    assert server.stop() == 0, "".join(server.output)


def wait_key(page: Any, key: str) -> None:
    page.wait_for_function(
        "(key) => { const q = document.querySelector('#question'); return q && q.dataset.key === key; }", arg=key
    )


def angle(page: Any, degrees: str) -> None:
    page.fill("#angle-deg", degrees)
    page.click("#answer-send")


def assert_russian(page: Any, where: str) -> None:
    words = foreign(page.evaluate(SHOWN_TEXT), "ru")
    assert not words, f"{where}: English on a Russian page: {sorted(set(words))}"


def test_a_russian_run_on_a_database_with_an_english_one(russian: Server, page: Any) -> None:
    page.goto(f"{russian.url}/start?procedure=stage3_kpa5")
    assert page.get_attribute("html", "lang") == "ru"
    assert_russian(page, "the start page")
    page.fill("#device", "SN-001")
    page.fill("#operator", "Иванова")
    page.fill("#calibration-override", "проверка языков, без этапа 1")
    page.click("details.params summary")
    for name, value in ONE_POSITION.items():
        page.fill(f"#param-{name}", value)
    page.click("#start-run")
    page.wait_for_url(re.compile(r"/runs/\d+$"))
    run_id = int(page.url.rsplit("/", 1)[1])
    wait_key(page, "ambient.air_temperature_c")
    assert_russian(page, "the room's air asked")
    for key, value in (
        ("ambient.air_temperature_c", "21,5"),
        ("ambient.pressure_kpa", "100,2"),
        ("ambient.humidity_pct", "45"),
    ):
        wait_key(page, key)
        page.fill("#answer-value", value)
        page.click("#answer-send")
    wait_key(page, "instruction.mount")
    assert_russian(page, "the run's page")
    page.click("#answer-yes")
    wait_key(page, "stand.set")
    page.click("#answer-no")
    wait_key(page, "stand.psi")
    angle(page, "93")
    wait_key(page, "stand.far.psi")
    prompt = page.inner_text("#question .prompt")
    assert "93° 0′ 0″ отличается от заданного 90° 0′ 0″ на 3° 0′ 0″" in prompt, prompt
    assert_russian(page, "the question of a far reading")
    where = page.inner_text(".progress-row")
    assert "Установка стенда в положение Ψ, Θ, Φ" in where and "Положения стенда 1/1" in where, where
    page.click("#answer-yes")
    wait_key(page, "stand.theta")
    angle(page, "0")
    wait_key(page, "stand.phi")
    angle(page, "0")
    trips = page.wait_for_function(
        "() => { const cells = [...document.querySelectorAll('table.trips td.n')].map(c => c.textContent);"
        " return cells.length ? cells : null; }",
        timeout=60_000,
    ).json_value()
    assert all(re.fullmatch(r"-?\d+,\d{3}", angle_text) for angle_text in trips), f"the series' trips: {trips}"
    page.wait_for_selector("#run-status", timeout=60_000)
    assert page.get_attribute("#run-status", "data-status") in ("passed", "failed")
    assert_russian(page, "the finished run's page")
    assert "оператор подтвердил отсчёт" in page.inner_text("main")
    steps = page.inner_text("table.steps")
    assert "Отсчёт ЦВX\npositions[1].u_x" in steps, steps
    with Store(russian.db) as store:
        runs = store.list_runs()
        assert [r["procedure"] for r in runs] == ["stage3_kpa5", "stage3_kpa5"]
        assert store.conn.execute("SELECT COUNT(*) FROM procedures").fetchone()[0] == 1
        assert store.show_run(run_id)["lang"] == "ru"
    for path in ("/runs", "/history"):
        page.goto(f"{russian.url}{path}")
        assert_russian(page, path)
    page.goto(f"{russian.url}/runs/{run_id}")
    page.click("#protocol-issue")
    page.wait_for_selector("#protocol-designation")
    assert_russian(page, "the issued protocol's run page")
    with page.expect_download() as download:
        page.click("#protocol-pdf")
    pdf = Path(download.value.path())
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    assert "отличается от заданного 90° 0′ 0″ на 3° 0′ 0″" in " ".join(text.split())
    assert "НПО НПО" not in text and re.search(r"Протокол № NPO-\d{4}-\d{4}", text)
