"""A failed step's error in the protocol's language: the engine's, the drivers' and the solver's errors are
recorded with their catalogue keys (schema 11) and said again in the language of the protocol, of the
console's run view and of the run's log; a record made before the keys prints its error as stored.

The errors happen for real, over the real transports: the shared campaign's (tests/support/sim_campaign.py,
run in Russian: an exception reply, a garbled reply skipped, the values it would have given missing
after it), and an English run on Modbus RTU with a CRC failure retried, a voltmeter that does not answer,
skipped, and the computation that then lacks its value, on SQLite and on PostgreSQL alike."""

from __future__ import annotations

import contextlib
import html
import json
import re
import sqlite3
import subprocess
from pathlib import Path

import httpx
import pytest
from reports.conftest import ISSUED, Rendered
from support.postgres import Cluster
from support.scripts import foreign
from support.sim_campaign import Deciding, copy_db
from web.serving import start_server

from app.cli.main import main
from app.engine.events import RunEvent, StepStarted
from app.procedures.loader import load
from app.reports import write_protocols
from app.session import Bench, Session
from app.station import load_station
from app.storage.connection import connect
from app.storage.journal import JournaledStore, forward
from app.storage.store import Store
from drivers.sim.bench import RELAY_UNIT, SimulatedBench
from drivers.sim.modbus_server import FaultPlan

DEVIATION = re.compile(
    r'<tr><td class="c">\d+</td><td>[^<]*<br><span class="muted">([^<]*)</span></td><td class="c">\d+</td><td class="c">[^<]*</td><td>(.*?)</td>'
    r'<td class="c">',
    re.S,
)
"""A row of the protocol's table of the attempts that did not pass: the step's path (under its name) and
the reason."""
CODES = re.compile(
    r"«[^»]*»|'[^']*'|\$[\w.]+|\b[A-Z][A-Z0-9_]*_[A-Z0-9_]+\b|/dev/\S+?(?=,)|\b\d+[NEO][12]\b"
    r"|\b(?:platform|sa1|voltmeter_[xy]|stand)\b|\b[0-9a-f]{2}(?: [0-9a-f]{2})+\b"
)
"""What an error names as a code in either language: what was sent or received (quoted), a value's
reference, an exception's name, a port, a serial line's frame, an instrument's station name, the bytes
that arrived (in hex)."""
ENGLISH_ERRORS = (
    "is not available",
    "garbled reply",
    "exception reply",
    "no reply within",
    "after sending",
    "read input registers",
    "CRC check",
    "write coil",
)

ERRORS = """\
schema: npo-procedure/1
id: error_texts
version: "1.0"
title: {ru: "Ошибки приборов", en: "Instrument errors"}
instruments: [voltmeter_y, sa1]
steps:
  - id: sa1_a
    kind: set
    instrument: sa1
    action: position
    value: a
  - id: u_y
    kind: measure
    instrument: voltmeter_y
    samples: 1
    name: u_y
  - id: offset
    kind: compute
    function: angle_error
    inputs: {computed_deg: $u_y, reference_deg: 0}
    name: offset
"""


def reasons(page: str) -> dict[str, list[str]]:
    """The protocol's deviations: step path → the reasons given for its attempts, as a reader reads them."""
    found: dict[str, list[str]] = {}
    for path, reason in DEVIATION.findall(page):
        found.setdefault(path, []).append(" ".join(html.unescape(re.sub(r"<[^>]+>", " ", reason)).split()))
    return found


def latin_words(reason: str) -> list[str]:
    return foreign(CODES.sub(" ", reason), "ru")


def pdftotext(path: Path) -> str:
    """The PDF's words, a word the page hyphenated at a line's end joined again."""
    text = subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True, check=True).stdout
    return re.sub(r"(\w)\u2010 (\w)", r"\1\2", " ".join(text.split()))


def test_the_campaigns_errors_read_in_the_protocols_language(rendered: Rendered, tmp_path: Path) -> None:
    """The campaign ran in Russian: its exception reply, its garbled reply and the values missing after
    the skip read in English in the English protocol and in Russian, with no English left, in the
    Russian one (its HTML and its PDF); a record made before schema 11 prints the error as stored."""
    ru, en = reasons(rendered.text("ru")), reasons(rendered.text("en"))
    retried, garbled, missing = "azimuths[1].conditions[2].series", "positions[3].u_y", "positions[3].tilt"
    assert "exception reply 4 (DEVICE_FAILURE) after sending 'read input registers 0-" in en[retried][0]
    assert "ответ-исключение 4 (DEVICE_FAILURE) (отправлено: «чтение входных регистров 0-" in ru[retried][0]
    assert "garbled reply '+#," in en[garbled][0] and "искажённый ответ '+#," in ru[garbled][0]
    assert en[missing] == ["$u_y is not available: the step that produces it did not finish (it failed or was skipped)"]
    assert ru[missing] == ["значения $u_y нет: шаг, который его даёт, не завершён (не пройден или пропущен)"]
    left = {reason: words for given in ru.values() for reason in given if (words := latin_words(reason))}
    assert not left, f"English in the Russian protocol's deviations: {left}"
    text = pdftotext(rendered.paths[("ru", "pdf")])
    assert "значения $tilt.theta_deg нет" in text
    assert not [phrase for phrase in ENGLISH_ERRORS if phrase in text], "English errors in the Russian PDF"
    db = copy_db(rendered.db, tmp_path / "before-11.sqlite")
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE steps SET error_said = NULL")
    with Store(db) as store:
        paths = write_protocols(
            store, [rendered.ids["campaign"]], tmp_path / "out", today=ISSUED, langs=("en",), formats=("html",)
        )
    old = reasons(paths[0].read_text(encoding="utf-8"))
    assert old[missing] == ["значения $u_y нет: шаг, который его даёт, не завершён (не пройден или пропущен)"]


def run_with_errors(store: Store, folder: Path) -> int:
    """An English run on Modbus RTU: SA1's reply fails its CRC check (retried), the voltmeter Y does not
    answer (skipped, the error its reason), and the computation after it lacks its value (gone on)."""
    (folder / "errors.yaml").write_text(ERRORS, encoding="utf-8")
    procedure = load(folder / "errors.yaml")
    with SimulatedBench(seed=11, modbus="rtu", trimmed=True) as simulator:
        station_file = simulator.write_station(folder / "station.yaml")
        operator = Deciding(
            simulator.simulated_operator(),
            {"engine.on_error": ["retry", "skip"], "engine.skip_reason": [""], "engine.on_fail": ["next"]},
        )
        bench = Bench(load_station(station_file), operator, "en")

        faulted: set[str] = set()

        def inject(event: RunEvent) -> None:
            if not isinstance(event, StepStarted) or event.path in faulted:
                return
            if event.path == "sa1_a":
                simulator.modbus.set_fault(RELAY_UNIT, FaultPlan("crc", count=2))
            elif event.path == "u_y":
                simulator.voltmeters["y"].drop_next_reply()
            faulted.add(event.path)

        session = Session(store, bench, listener=inject)
        try:
            run_id = session.start(procedure, "SN-11", "Tester")
            session.run(procedure, run_id)
        finally:
            bench.close()
    return run_id


def test_a_runs_timeouts_and_crc_failures_read_in_the_protocols_language(database: Path | str, tmp_path: Path) -> None:
    with Store(database) as store:
        run_id = run_with_errors(store, tmp_path)
        steps = {(s["path"], s["attempt"]): s for s in store.show_run(run_id)["steps"]}
        assert steps[("sa1_a", 1)]["state"] == "error" and steps[("sa1_a", 2)]["state"] == "passed"
        assert json.loads(steps[("sa1_a", 1)]["error_said"])["values"]["reason"]["key"] == "driver.crc"
        paths = write_protocols(store, [run_id], tmp_path / "out", today=ISSUED, formats=("html",))
    ru, en = (
        reasons(next(p for p in paths if p.suffixes[0] == f".{lang}").read_text("utf-8")) for lang in ("ru", "en")
    )
    assert "a reply failing its CRC check" in en["sa1_a"][0] and "after sending 'write coil" in en["sa1_a"][0]
    assert "ответ не прошёл проверку CRC" in ru["sa1_a"][0] and "(отправлено: «запись катушки" in ru["sa1_a"][0]
    assert "бод" in ru["sa1_a"][0] and "Bd" in en["sa1_a"][0]
    assert [r for r in en["u_y"] if "no reply within 2 s after sending" in r], en["u_y"]
    assert [r for r in ru["u_y"] if "нет ответа за 2 с (отправлено:" in r], ru["u_y"]
    assert en["offset"] == [
        "$u_y is not available: the step that produces it did not finish (it failed or was skipped)"
    ]
    assert ru["offset"] == ["значения $u_y нет: шаг, который его даёт, не завершён (не пройден или пропущен)"]
    left = {reason: words for given in ru.values() for reason in given if (words := latin_words(reason))}
    assert not left, f"English in the Russian protocol's deviations: {left}"


def test_the_journal_forwards_what_an_error_says(postgres: Cluster, tmp_path: Path) -> None:
    """A station that cannot reach the lab's server keeps the run in its journal; forwarded later, the
    server holds each error with what it says, and the server's Russian protocol of the English run says
    the errors in Russian."""
    url = postgres.new_database()
    nowhere = f"postgresql://postgres@/npo?host={tmp_path}/no-server&port=1"
    journal = tmp_path / "journal.sqlite"
    with JournaledStore(journal, nowhere, "bench-e") as store:
        run_id = run_with_errors(store, tmp_path)
        run_uuid = store.run_row(run_id)["run_uuid"]
    with contextlib.closing(connect(journal)) as conn, Store(url) as server:
        assert forward(conn, server) > 0
        said_on = {
            (row["path"], row["attempt"]): row["error_said"]
            for row in server.conn.execute(
                "SELECT s.path, s.attempt, s.error_said FROM steps s JOIN runs r ON r.id = s.run_id "
                "WHERE r.run_uuid = ?",
                (run_uuid,),
            )
        }
        server_run = server.conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run_uuid,)).fetchone()[0]
        paths = write_protocols(server, [server_run], tmp_path / "out", today=ISSUED, langs=("ru",), formats=("html",))
    with Store(journal) as kept:
        said_in_journal = {(s["path"], s["attempt"]): s["error_said"] for s in kept.show_run(run_id)["steps"]}
    assert said_on == said_in_journal and said_on[("offset", 1)]
    ru = reasons(paths[0].read_text(encoding="utf-8"))
    assert "ответ не прошёл проверку CRC" in ru["sa1_a"][0]
    assert ru["offset"] == ["значения $u_y нет: шаг, который его даёт, не завершён (не пройден или пропущен)"]


def test_the_consoles_run_view_says_the_errors_in_its_language(
    rendered: Rendered, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The console's page of the campaign's stage 3 (run in Russian) in English, then in Russian; `npo runs
    show --json` gives what each error says beside its text."""
    db = copy_db(rendered.db, tmp_path / "npo.sqlite")
    server = start_server(db, "--sim")
    try:
        with httpx.Client(base_url=server.url, timeout=60, follow_redirects=True) as client:
            page = {}
            for lang in ("en", "ru"):
                client.get(f"/lang/{lang}")
                page[lang] = html.unescape(client.get(f"/runs/{rendered.ids['stage3']}").text)
    finally:
        assert server.stop() == 0, "".join(server.output)
    assert "$u_y is not available: the step that produces it did not finish" in page["en"]
    assert "garbled reply '+#," in page["en"] and "искажённый ответ" not in page["en"]
    assert "значения $u_y нет: шаг, который его даёт, не завершён" in page["ru"]
    assert "искажённый ответ '+#," in page["ru"] and "garbled reply" not in page["ru"]
    capsys.readouterr()
    assert main(["runs", "show", str(rendered.ids["stage3"]), "--json", "--db", str(db)]) == 0
    shown = {step["path"]: step for step in json.loads(capsys.readouterr().out)["steps"]}
    assert json.loads(shown["positions[3].tilt"]["error_said"]) == {
        "key": "engine.missing_value",
        "values": {"ref": "$u_y"},
    }
