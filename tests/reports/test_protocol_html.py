"""The rendered HTML holds what ISO/IEC 17025 §7.8.2 and the issue ask, with the stored numbers."""

from __future__ import annotations

import html
import math
import re

import pytest
from reports.conftest import Rendered
from support.sim_campaign import DEVICE, NOTED, OPERATOR, OVERDUE, RETRIED, SKIP_REASON, SKIPPED

from app.maths.uncertainty import coverage_factor
from app.reports.render import number, with_uncertainty
from app.storage.store import Store


def plain(text: str) -> str:
    """The HTML's text with the tags and plots removed, entities decoded, spaces collapsed."""
    text = re.sub(r'<img class="plot-image"[^>]*>', " ", text)
    text = re.sub(r"<style>.*?</style>", " ", text, flags=re.S)
    text = re.sub(r"<[^>]+>", " ", text)
    return re.sub(r"\s+", " ", html.unescape(text).replace("\u00a0", " "))


@pytest.fixture(scope="module")
def ru(rendered: Rendered) -> str:
    return plain(rendered.text("ru"))


@pytest.fixture(scope="module")
def en(rendered: Rendered) -> str:
    return plain(rendered.text("en"))


@pytest.fixture(scope="module")
def store(rendered: Rendered):
    with Store(rendered.db) as opened:
        yield opened


def test_title_number_lab_site_and_dates(ru: str, en: str) -> None:
    assert "Протокол испытаний" in ru and "Test report" in en
    assert "№ NPO-2026-0001" in ru and "End of test report No. NPO-2026-0001" in en
    assert "Конец протокола № NPO-2026-0001" in ru
    assert "Лаборатория, место испытаний Simulator" in ru
    assert "55,7500°" in ru and "55.7500°" in en
    assert "0,0 м" in ru and "9,81564 м/с²" in ru
    assert "по формуле методики g = g0 + 0,0517·sin²φ0" in ru
    assert "Дата выпуска протокола 2026-12-14" in ru and "Date of issue 2026-12-14" in en
    assert re.search(r"Даты испытаний \d{4}-\d\d-\d\d \d\d:\d\d UTC — \d{4}-\d\d-\d\d \d\d:\d\d UTC", ru)


def test_method_with_sha256_device_and_software(ru: str, store: Store, rendered: Rendered) -> None:
    for stage in ("stage1", "stage2", "stage3"):
        info = store.show_run(rendered.ids[stage])
        assert info["procedure_sha256"] in ru
        assert f"{info['procedure']}" in ru
    assert "Этап 3. Углы Эйлера–Крылова на стенде КПА-5" in ru
    assert f"заводской номер: {DEVICE}" in ru
    assert "npo-bench 0.1.0 (при испытаниях)" in ru
    assert f"Испытания провёл {OPERATOR}" in ru


def test_instruments_with_serial_and_due_dates_overdue_marked(
    ru: str, en: str, store: Store, rendered: Rendered
) -> None:
    for stage in ("stage1", "stage2", "stage3"):
        for item in store.show_run(rendered.ids[stage])["instruments"]:
            assert f"{item['serial']} {item['calibration_due']}" in ru, item
    assert f"{OVERDUE} ПРОСРОЧЕНА" in ru and f"{OVERDUE} OVERDUE" in en
    assert ru.count("ПРОСРОЧЕНА") == 1


def test_deviations_notes_warnings(ru: str, en: str) -> None:
    assert re.search(rf"{re.escape(RETRIED)} 1 ошибка platform \([^ ]+, адрес 1\): ответ-исключение 4 .* повторён", ru)
    assert f"{SKIPPED} 2 пропущен «{SKIP_REASON}» (слова оператора)" in ru
    assert re.search(rf"{re.escape(NOTED)} вольтметр, снимавший сигнал ДУС, отказал: voltmeter_y \(", ru)
    assert f"quadrant: срок поверки истёк {OVERDUE}" in ru
    assert "Deviations from the method, remarks" in en and "retried" in en


def test_signatures_statement_and_end(ru: str, en: str) -> None:
    assert "Результаты испытаний относятся только к объекту, прошедшему испытания" in ru
    assert "The results relate only to the item tested" in en
    assert "Утверждаю" in ru and "Approved by" in en and "подпись" in ru and "signature" in en
    assert ru.rstrip().endswith("— Конец протокола № NPO-2026-0001 —")


def test_stage3_numbers_equal_the_stored_ones(ru: str, store: Store, rendered: Rendered) -> None:
    run = rendered.ids["stage3"]
    rows = store.conn.execute(
        "SELECT s.path, m.name, m.value FROM measurements m JOIN steps s ON s.id = m.step_id "
        "WHERE s.run_id = ? AND s.path LIKE 'positions[2].%'",
        (run,),
    ).fetchall()
    values = {(r["path"].split(".")[1], r["name"]): r["value"] for r in rows}
    for key in (
        ("stand", "set.psi_deg"),
        ("stand", "set.theta_deg"),
        ("azimuth", "azimuth.psi_deg"),
        ("tilt", "tilt.phi_deg"),
    ):
        assert f" {number(values[key], 4, 'ru')} " in ru
    errors = [
        r["value"]
        for r in store.conn.execute(
            "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id WHERE s.run_id = ? "
            "AND s.path LIKE 'positions[%].check_psi'",
            (run,),
        )
    ]
    assert len(errors) == 7  # one position of 8 lost its tilt to the skipped reading
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    worst = max(errors, key=abs)
    assert (
        f"ΔΨ 7 {number(sum(errors) / len(errors), 4, 'ru')} {number(rms, 4, 'ru')} {number(worst, 4, 'ru')} ± 0,5000"
        in ru
    )
    assert "не завершено" in ru  # the position of the skipped reading, and so the stage


def test_stage3_names_the_calibration_the_campaigns_stage1_made(
    ru: str, en: str, store: Store, rendered: Rendered
) -> None:
    stage1, stage3 = rendered.ids["stage1"], rendered.ids["stage3"]
    assert store.show_run(stage3)["calibration_run_id"] == stage1
    assert store.show_run(rendered.ids["campaign"])["calibration_run_id"] == stage1
    made = store.conn.execute("SELECT MAX(created) FROM calibrations WHERE run_id = ?", (stage1,)).fetchone()[0][:10]
    scale_x = store.conn.execute(
        "SELECT value FROM calibrations WHERE run_id = ? AND sensor = 'accel_x' AND quantity = 'scale' "
        "AND phase = 'after'",
        (stage1,),
    ).fetchone()[0]
    assert f"по калибровке этапа 1 этого прибора: прогон {stage1} от {made}" in ru
    assert f"with this device's stage-1 calibration: run {stage1} of {made}" in en
    assert f"X — {number(scale_x, 5, 'ru')} В/(м/с²)" in ru
    assert "Deviation: the calibration rules were overridden" not in en


def test_stage1_and_stage2_numbers_equal_the_stored_ones(ru: str, store: Store, rendered: Rendered) -> None:
    after = store.conn.execute(
        "SELECT value, uncertainty FROM calibrations WHERE run_id = ? AND sensor = 'dus_y' "
        "AND quantity = 'scale' AND phase = 'after'",
        (rendered.ids["stage1"],),
    ).fetchone()
    # U = t_95.45(n − 1)·u, n the zero reading's (the scale's u is made of its s), and k printed beside it
    readings = store.conn.execute(
        "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id "
        "WHERE s.run_id = ? AND m.name = 'dusy_zero_after.n'",
        (rendered.ids["stage1"],),
    ).fetchone()[0]
    k = coverage_factor(readings - 1)
    assert 2.2 < k < 2.5  # not 2: ten readings, ν = 9, t_95.45(9) = 2.32 (GUM table G.2)
    shown = with_uncertainty(after[0], k * after[1], "(°/h)/V", "ru").replace("\u00a0", " ")
    assert f"{shown} ({number(k, 2, 'ru')})" in ru
    tries = store.conn.execute(
        "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id "
        "WHERE s.run_id = ? AND m.name = 'axx_zero_trim.tries'",
        (rendered.ids["stage1"],),
    )
    assert f" {int(tries.fetchone()[0])} соответствует" in ru
    error = store.conn.execute(
        "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id WHERE "
        "s.run_id = ? AND s.path = 'azimuths[2].conditions[2].error'",
        (rendered.ids["stage2"],),
    ).fetchone()
    assert f" {number(error[0], 4, 'ru')} ± " in ru
    references = store.conn.execute(
        "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id WHERE "
        "s.run_id = ? AND m.name = 'reference' ORDER BY s.path",
        (rendered.ids["stage2"],),
    ).fetchall()
    assert len(references) == 4, "a sighting at each of the dividing head's four settings"
    for reference in references:
        assert f" {number(reference[0], 4, 'ru')} " in ru


def test_uncertainty_budgets_listed(ru: str, en: str) -> None:
    assert "Бюджет неопределённости для погрешности Ψ (Этап 3)" in ru
    assert "Uncertainty budget for the azimuth error (stage 2)" in en
    for label in ("Нониус стенда, Ψ", "Разброс значений εN в серии", "Гирокомпас 1Г17", "Погрешность вольтметра ЦВX"):
        assert label in ru
    assert "Коэффициент охвата k 2,00" in ru and "Coverage factor k 2.00" in en


def test_plots_are_svg_with_text(rendered: Rendered) -> None:
    import base64

    text = rendered.text("ru")
    images = re.findall(r'src="data:image/svg\+xml;base64,([^"]+)"', text)
    assert len(images) == 3  # εN pairs, stage-3 errors, histogram (a first calibration has no trend)
    svg = base64.b64decode(images[1]).decode("utf-8")
    assert "<text" in svg and "Погрешности углов" in svg and "<dc:date>" not in svg


def test_stage2_states_its_sampling_and_shows_both_estimates(
    ru: str, en: str, store: Store, rendered: Rendered
) -> None:
    assert "(angle-triggered), and paired with the angles by their order" in en
    assert "εN by both estimators" in en and "εN двумя методами" in ru
    reported = store.conn.execute(
        "SELECT m.text FROM measurements m JOIN steps s ON s.id = m.step_id WHERE "
        "s.run_id = ? AND s.path = 'azimuths[1].conditions[1].series' AND m.name = 'eps_n.estimator'",
        (rendered.ids["stage2"],),
    ).fetchone()
    assert reported[0] in ("harmonic", "comparator")
    difference = store.conn.execute(
        "SELECT m.value FROM measurements m JOIN steps s ON s.id = m.step_id WHERE "
        "s.run_id = ? AND s.path = 'azimuths[1].conditions[1].series' AND m.name = 'eps_n.difference_deg'",
        (rendered.ids["stage2"],),
    ).fetchone()
    assert f"{number(difference[0], 4, 'en')} ± " in en
