"""The protocol states its decision rules (ISO/IEC 17025:2017 §7.8.6) in both languages: the rule in
words and where it was chosen, every limit beside its source, U, and the conditional pass a guarded
check reached, in HTML and in the PDF's text (pdftotext)."""

from __future__ import annotations

import datetime as dt
import html
import re
import subprocess
from pathlib import Path

import pytest
from support.engine_support import NO_INSTRUMENTS

from app.procedures.loader import load
from app.reports import write_protocols
from app.session import Bench, Session
from app.station import parse_station
from app.storage.store import Store
from drivers.operator import ScriptedOperator

PROCEDURE = """\
schema: npo-procedure/1
id: rules
version: '1'
title: {ru: Проверка правил, en: Rules under test}
instruments: []
parameters:
  u_deg: {value: 0.05, unit: deg}
steps:
  - id: reading
    kind: entry
    prompt: {ru: Отсчёт, en: Reading}
    unit: deg
    name: reading
  - id: guarded
    kind: check
    title: {ru: Отклонение с защитной полосой, en: Deviation with a guard band}
    value: $reading
    nominal: 0
    tolerance: 0.5
    unit: deg
    source: {specification: "ТУ НПО-01, п. 3.2"}
    rule: guarded
    standard_uncertainty: $u_deg
  - id: simple
    kind: check
    title: {ru: Отклонение без защитной полосы, en: Deviation without a guard band}
    value: $reading
    high: 0.5
    unit: deg
    source: provisional
"""


def _text(page: str) -> str:
    """The words a reader reads: inline markup dropped, every other tag a space."""
    inline = re.sub(r"</?(?:span|b)\b[^>]*>", "", page)
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", inline)).split())


@pytest.fixture(scope="module")
def protocols(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], Path]:
    folder = tmp_path_factory.mktemp("rules")
    path = folder / "rules.yaml"
    path.write_text(PROCEDURE, encoding="utf-8")
    procedure = load(path)
    with Store(folder / "npo.sqlite") as store:
        station = parse_station(NO_INSTRUMENTS + "decision_rule: simple\n", "station.yaml")
        session = Session(store, Bench(station, ScriptedOperator(["0.45"]), "en"))
        run_id = session.start(procedure, "SN-1", "Tester", {})
        assert session.run(procedure, run_id).status == "passed"
        written = write_protocols(store, [run_id], folder / "out", today=dt.date(2026, 12, 16))
    return {(p.suffixes[0][1:], p.suffix[1:]): p for p in written}


WORDS = {
    "ru": [
        "Правила принятия решения и источники допусков",
        "Правило приёмки с защитной полосой (ILAC-G8:09/2019, защитная полоса w = U",
        "Правило простой приёмки (ILAC-G8:09/2019, защитная полоса w = 0)",
        "Где выбрано: в проверке методики",
        "технические условия прибора: ТУ НПО-01, п. 3.2",
        "предварительный",
        "Предварительный допуск ещё не взят из технических условий прибора",
        "усл. соотв.: 1",
        "условно соответствует",
        "0,1000",
    ],
    "en": [
        "Decision rules and the sources of the limits",
        "Guarded acceptance (ILAC-G8:09/2019, guard band w = U",
        "Simple acceptance (ILAC-G8:09/2019, guard band w = 0)",
        "Chosen in: the procedure's check",
        "the device's specification: ТУ НПО-01, п. 3.2",
        "provisional",
        "A provisional limit is not yet taken from the device's specification",
        "cond. pass: 1",
        "conditional pass",
        "0.1000",
    ],
}


@pytest.mark.parametrize("lang", ["ru", "en"])
def test_the_html_states_the_rules_and_the_sources(protocols, lang: str) -> None:
    text = _text(protocols[(lang, "html")].read_text(encoding="utf-8"))
    missing = [words for words in WORDS[lang] if words not in text]
    assert not missing, missing
    conclusion = text[text.index(WORDS[lang][0]) :]
    # the stage is concluded a conditional pass, never a plain one, though its run passed
    last_row = conclusion[conclusion.rindex("Rules under test" if lang == "en" else "Проверка правил") :]
    assert ("conditional pass" if lang == "en" else "условно соответствует") in last_row


@pytest.mark.parametrize("lang", ["ru", "en"])
def test_the_pdf_reads_the_same(protocols, lang: str) -> None:
    done = subprocess.run(
        ["pdftotext", "-layout", str(protocols[(lang, "pdf")]), "-"], capture_output=True, text=True, check=True
    )
    text = " ".join(done.stdout.split())
    for words in (WORDS[lang][0], WORDS[lang][4].split(":")[0], WORDS[lang][8]):
        assert words in text, words
