"""The PDF: Cyrillic text intact and selectable, the number and "page X of Y" on every page, the font
embedded; a re-render is byte-identical; `npo report --verify` tells an issued file from an altered one."""

from __future__ import annotations

import html
import re
import shutil
import sqlite3
import subprocess

import pytest
from pypdf import PdfReader
from reports.conftest import ISSUED, Rendered
from support.sim_campaign import ROOM_C, ROOM_HUMIDITY_PCT, ROOM_PRESSURE_KPA, copy_db

from app.cli.main import main
from app.reports import write_protocols
from app.reports.render import render_pdf, value_of
from app.storage.store import Store


@pytest.fixture(scope="module")
def pages(rendered: Rendered) -> dict[str, list[str]]:
    return {
        lang: [page.extract_text() for page in PdfReader(rendered.paths[(lang, "pdf")]).pages] for lang in ("ru", "en")
    }


def test_every_page_has_the_number_and_page_x_of_y(pages: dict[str, list[str]]) -> None:
    for lang, label in (("ru", "стр. {} из {}"), ("en", "page {} of {}")):
        count = len(pages[lang])
        assert count >= 5
        for index, text in enumerate(pages[lang], start=1):
            assert "NPO-2026-0001" in text
            assert label.format(index, count) in text


def test_cyrillic_intact_and_selectable(pages: dict[str, list[str]]) -> None:
    text = "\n".join(pages["ru"])
    assert "ПРОТОКОЛ ИСПЫТАНИЙ" in text
    assert "Калибровка акселерометров и ДУС" in text
    assert "Конец протокола № NPO-2026-0001" in text
    assert "Результаты испытаний относятся только к объекту" in re.sub(r"\s+", " ", text)


def pdftotext(path) -> str:
    """The PDF's words, a word the page hyphenated at a line's end joined again."""
    done = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, text=True, check=True)
    return re.sub(r"(\w)\u2010 (\w)", r"\1\2", " ".join(done.stdout.split()))


def unhyphenated(path) -> str:
    """pdftotext's words in reading order, a word hyphenated at a line's end joined again."""
    done = subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True, check=True)
    return " ".join(done.stdout.replace("\u2010\n", "").split())


def test_the_test_conditions_are_each_runs_room_in_either_language(rendered: Rendered) -> None:
    """The air the simulated operator entered at each stage's start, as the simulated room had it, in
    the conditions table of both PDFs: a row per stage run, in the language's decimals."""
    for lang, title, point in (
        ("ru", "Условия испытаний (воздух в лаборатории в начале каждого прогона)", ","),
        ("en", "Test conditions (the laboratory's air at the start of each run)", "."),
    ):
        text = pdftotext(rendered.paths[(lang, "pdf")])
        assert title in text
        table = text[text.index(title) : text.index(title) + 400]
        for number, temperature_c in enumerate(ROOM_C, start=1):
            run_id = rendered.ids[f"stage{number}"]
            row = f"{run_id} {temperature_c:.1f} {ROOM_PRESSURE_KPA:.1f} {ROOM_HUMIDITY_PCT:.0f}".replace(".", point)
            assert row in table, (lang, row, table)


def test_what_a_reader_reads_in_either_language(rendered: Rendered) -> None:
    """pdftotext's words: symbols typeset, not spelled with underscores; the number once in the running
    header; the Russian designations beside their English names; no English in the Russian budget."""
    ru, en = (pdftotext(rendered.paths[(lang, "pdf")]) for lang in ("ru", "en"))
    for text in (ru, en):
        assert "u_c" not in text and "_eff" not in text and "ν_" not in text
        assert "НПО НПО" not in text and "NPO NPO" not in text
    assert "maquette" not in en and "engineering model" in en
    assert "rate sensor (ДУС)" in en and "voltmeter X (ЦВX)" in en
    bare = en.replace("(ДУС)", "").replace("sensor, ДУС", "")
    assert not [bare[m.start() - 60 : m.end() + 20] for m in re.finditer(r"(?<![(\w])ДУС(?! signal)", bare)]
    assert "10 V range" not in ru and "предел 10 В, на 1 год" in ru


def test_the_font_is_embedded(rendered: Rendered) -> None:
    reader = PdfReader(rendered.paths[("ru", "pdf")])
    fonts = set()
    for page in reader.pages:
        for font in page["/Resources"]["/Font"].values():
            descriptor = font.get_object()["/DescendantFonts"][0].get_object()["/FontDescriptor"].get_object()
            assert "/FontFile2" in descriptor
            fonts.add(str(font.get_object()["/BaseFont"]).split("+")[1])
    assert fonts <= {"DejaVu-Sans", "DejaVu-Sans-Bold", "DejaVu-Sans-Oblique", "DejaVu-Sans-Mono"}
    assert "DejaVu-Sans" in fonts


def test_a_re_render_is_byte_identical(rendered: Rendered, tmp_path) -> None:
    with Store(rendered.db) as store:
        revisions = store.conn.execute("SELECT COUNT(*) FROM protocol_revisions").fetchone()[0]
        again = write_protocols(
            store,
            [rendered.ids[s] for s in ("stage1", "stage2", "stage3")],
            tmp_path,
            langs=("ru",),
            today=ISSUED.replace(year=2031),
        )
        assert store.conn.execute("SELECT COUNT(*) FROM protocol_revisions").fetchone()[0] == revisions, (
            "the same content: the files of record again, no revision"
        )
    assert [p.name for p in again] == ["NPO-2026-0001.ru.html", "NPO-2026-0001.ru.pdf"]
    for path in again:
        assert path.read_bytes() == rendered.paths[("ru", path.suffix[1:])].read_bytes()
    html, pdf = (rendered.paths[("ru", fmt)].read_bytes() for fmt in ("html", "pdf"))
    assert render_pdf(html, ISSUED.isoformat(), "NPO-2026-0001/rev0/ru") == pdf, "the PDF renders byte for byte again"


def test_verify(rendered: Rendered, tmp_path, capsys) -> None:
    pdf = rendered.paths[("en", "pdf")]
    assert main(["report", "--verify", str(pdf), "--db", str(rendered.db)]) == 0
    assert "matches protocol NPO-2026-0001 (en, pdf)" in capsys.readouterr().out
    altered = tmp_path / pdf.name
    shutil.copy(pdf, altered)
    with altered.open("ab") as handle:
        handle.write(b"\n%")
    assert main(["report", "--verify", str(altered), "--db", str(rendered.db)]) == 1
    assert "DOES NOT MATCH protocol NPO-2026-0001" in capsys.readouterr().err
    stranger = tmp_path / "other.html"
    stranger.write_text("<html></html>")
    assert main(["report", "--verify", str(stranger), "--db", str(rendered.db)]) == 1
    assert "no issued protocol" in capsys.readouterr().err


def test_stage2_per_azimuth_table_mean_and_turning_part_in_either_language(rendered: Rendered) -> None:
    """pdftotext of both PDFs: a row per setting of the dividing head with its reference and mean error,
    the mean over the settings, the part that stays and the part that turns, each the number the section
    computed from the stored run."""
    from app.reports.runs import load_stage_run
    from app.reports.sections.stage2 import stage2

    with Store(rendered.db) as store:
        data = stage2(load_stage_run(store, rendered.ids["stage2"]))
    separation = data.separation
    assert len(data.azimuths) == 4 and separation is not None and separation.separated
    assert separation.constant is not None and separation.cos_part is not None
    words = {
        "ru": ("По установкам делительной головки", "Среднее по установкам", "Постоянная часть", "поворачивающаяся"),
        "en": (
            "Per setting of the dividing head",
            "Mean over the settings",
            "The part that stays",
            "The part that turns",
        ),
    }
    for lang in ("ru", "en"):
        text = pdftotext(rendered.paths[(lang, "pdf")]).replace("\u00a0", " ")
        for phrase in words[lang]:
            assert phrase in text, (lang, phrase)
        for a in data.azimuths:
            row = f"{a.index} {value_of(a.head_deg, 'deg', lang)} {value_of(a.mirror_reading_deg, 'deg', lang)}"
            assert row in text, (lang, row)
            assert value_of(a.reference_deg, "deg", lang) in text
            assert value_of(a.mean_error_deg, "deg", lang) in text
        assert f"c = {value_of(separation.constant.value_deg, 'deg', lang)} ± " in text
        assert f"a = {value_of(separation.cos_part.value_deg, 'deg', lang)} ± " in text


def test_the_instruments_identities_read_in_the_protocols_language(rendered: Rendered) -> None:
    """The identities of the hand-read instruments and of the simulator's stand-ins are our own words:
    the Russian protocol translates them (model names and serial numbers as they are); an
    instrument's own reply (the voltmeter's *IDN?) stays as the instrument gave it."""
    ru = pdftotext(rendered.paths[("ru", "pdf")])
    instruments = ru.split("3. Средства измерений", 1)[1].split("4. Результаты", 1)[0]
    # the station's names (gyrocompass, quadrant, …) and drivers are codes, and not looked for
    english = ("simulator", "manual", "optical", "dividing", "resistors", "conditions", "drive")
    left = [
        w for w in english + ("relay", "module", "s/n") if re.search(rf"(?<![\w/]){re.escape(w)}(?![\w/])", instruments)
    ]
    assert not left, f"English in the Russian protocol's instruments: {left}"
    assert "NPO-BENCH,SIM-34401A,SIM-DMM-Y,1.0" in instruments
    html = {lang: rendered.text(lang) for lang in ("ru", "en")}
    assert "симулятор: оптическая делительная головка, зав. № SIM-HEAD" in html["ru"]
    assert "ручное средство: гирокомпас 1Г17, зав. № SIM-1G17" in html["ru"]
    assert "NPO-SIM привод платформы v1" in html["ru"]
    assert "simulator: optical dividing head, s/n SIM-HEAD" in html["en"]
    assert "simulator: rate sensor (ДУС) signal conditions" in html["en"] and "NPO-SIM platform drive v1" in html["en"]
    assert "manual: gyrocompass (1Г17), s/n SIM-1G17" in html["en"]


def test_the_records_notes_and_warnings_in_the_protocols_language(rendered: Rendered, tmp_path) -> None:
    """The campaign ran in Russian: its notes and warnings, recorded with their catalogue keys, read
    in English in the English protocol; the operator's reason for a skip stays as typed, marked as
    theirs, in both. A record made before the keys (schema 9) prints as stored."""
    # the HTML's words: in the PDF the reason's lines wrap beside the step's name and path, which
    # pdftotext reads in between them
    ru, en = (" ".join(html.unescape(re.sub(r"<[^>]+>", " ", rendered.text(lang))).split()) for lang in ("ru", "en"))
    for russian in ("вольтметр, снимавший сигнал ДУС", "амплитуда ДУС не определена", "срок поверки истёк"):
        assert russian not in en and russian in ru
    assert "the sampling voltmeter failed: voltmeter_y on" in en
    assert "no rate sensor (ДУС) amplitude" in en
    assert "quadrant: its calibration was due on 2020-10-31 and has passed" in en
    assert "“вольтметр Y перегружен, отсчёт не взят” (the operator's words)" in en
    assert "«вольтметр Y перегружен, отсчёт не взят» (слова оператора)" in ru
    db = copy_db(rendered.db, tmp_path / "before-keys.sqlite")
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE steps SET note_said = NULL")
        conn.execute("UPDATE run_log SET said = NULL")
    with Store(db) as store:
        paths = write_protocols(
            store, [rendered.ids["campaign"]], tmp_path / "out", today=ISSUED, langs=("en",), formats=("html",)
        )
    old = " ".join(next(p for p in paths if p.suffix == ".html").read_text(encoding="utf-8").split())
    assert "вольтметр, снимавший сигнал ДУС, отказал" in old and "срок поверки истёк 2020-10-31" in old
    assert "вольтметр Y перегружен, отсчёт не взят" in old and "(the operator's words)" not in old


def test_the_deviations_name_each_step_in_the_protocols_language_beside_its_path(rendered: Rendered) -> None:
    for lang, name in (("ru", "Отсчёт ЦВY"), ("en", "Voltmeter Y (ЦВY) reading")):
        text = unhyphenated(rendered.paths[(lang, "pdf")])
        deviations = text.split({"ru": "Отступления от методики", "en": "Deviations"}[lang], 1)[-1]
        assert f"{name} positions[3].u_y" in deviations, (lang, deviations[:2000])
