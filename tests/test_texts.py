"""Every text an operator or a reader sees, in both languages, and none in the other's script.

Walked: the catalogue (`drivers.texts`: the bench's words, the drivers', the engine's and the
terminal's texts), the console's (`app.web.i18n`), the protocol's (`app.reports.labels`) and the
study's, every text of the shipped procedures, and every prompt the hand-read and simulated
instruments compose, in each language, with each of their words. A Russian text may hold Latin
letters only as designations (axis letters, SA1, ISO/IEC, PDF, a command), an English one Cyrillic
only as the Russian designation in parentheses after the English name: a rate sensor (ДУС).
"""

from __future__ import annotations

import io
import string
from collections.abc import Iterator
from pathlib import Path

import pytest
from support.scripts import foreign

from app.cli.progress import TerminalProgress
from app.procedures.loader import load
from app.procedures.model import Procedure, Step, Text, Where
from app.procedures.naming import path_name, step_name
from app.procedures.shipped import PROCEDURES_DIR, procedure_path
from app.reports import labels
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from app.study import labels as study_labels
from app.web import i18n
from drivers import texts
from drivers.manual import (
    ManualConditions,
    ManualDividingHead,
    ManualGyrocompass,
    ManualQuadrant,
    ManualStand,
    ManualTrims,
)
from drivers.operator import Question, ScriptedOperator, TerminalOperator
from drivers.sim.bench import SimulatedBench
from drivers.vocabulary import INSTRUMENTS, POINTINGS, QUADRANT_PLANES, QUANTITIES, RESISTORS, SENSORS, SPINDLES


def filled(template: str) -> str:
    """A text with each ``{value}`` given a number, as it is shown."""
    names = {name for _, name, _, _ in string.Formatter().parse(template) if name}
    return template.format(**dict.fromkeys(names, "1"))


def shipped() -> list[Procedure]:
    return [load(path) for path in sorted(PROCEDURES_DIR.glob("*.yaml"))]


def procedure_texts(procedure: Procedure) -> Iterator[tuple[str, Text]]:
    for name in ("title", "description"):
        if getattr(procedure, name, None) is not None:
            yield f"{procedure.id}.{name}", getattr(procedure, name)
    for name, parameter in procedure.parameters.items():
        if parameter.title is not None:
            yield f"{procedure.id}.parameters.{name}", parameter.title
    for step in procedure.walk():
        if step.title is not None:
            yield f"{procedure.id}.{step.id}.title", step.title
        for key, value in step.spec.items():
            if isinstance(value, Text):
                yield f"{procedure.id}.{step.id}.{key}", value


def prompts(lang: str) -> list[str]:
    """What the hand-read instruments ask and show, with every word of their vocabularies, and the
    engine's choices as the terminal lists them."""
    said = ScriptedOperator(lambda question: True if question.kind == "confirm" else "0", lang=lang)
    ManualGyrocompass("gyrocompass", said, lang=lang).read_azimuth_deg()
    stand = ScriptedOperator(["n", "30", "y", "0", "0"], lang=lang)
    ManualStand("stand", stand, lang=lang).set_position(0, 0, 0)
    declined = ScriptedOperator(["n", "0", "n", "0", "0"], lang=lang)
    ManualDividingHead("dividing_head", declined, lang=lang).set_angle(0)
    ManualConditions("dus_conditions", declined, lang=lang).apply(delay_s=0.1, noise_v=0.01)
    for subject in (None, "spindle", "OZ"):
        ManualQuadrant("quadrant", said, lang=lang).read_angle_deg(subject)
    for plane in QUADRANT_PLANES:
        ManualQuadrant("quadrant", said, lang=lang).read_angle_deg("spindle", plane)
    head = ManualDividingHead("dividing_head", said, lang=lang)
    for spindle in SPINDLES:
        head.set_spindle(spindle)
    for sensor in SENSORS:
        for pointing in POINTINGS:
            head.mount(sensor, pointing)
    for resistor in RESISTORS:
        ManualTrims("trims", said, lang=lang).trim(resistor, 0.5, 0.0, 0.1, "V")
    choices = TerminalOperator(lang=lang)._prompt_text(
        Question("choice", "?", choices=("next", "retry", "skip", "abort"))
    )
    return [entry.prompt for entry in said.transcript + stand.transcript + declined.transcript] + [choices]


def every_text(lang: str) -> Iterator[tuple[str, str]]:
    for kind, table in texts.TERMS.items():
        for key, word in table[lang].items():
            yield f"term {kind}.{key}", word
    for key, variants in texts.TEXTS.items():
        yield f"text {key}", filled(variants[lang])
    for key, variants in i18n.TEXTS.items():
        yield f"console {key}", filled(variants[lang])
    for key in labels.Labels(lang):
        yield f"protocol {key}", filled(str(labels.Labels(lang)[key]))
    for kind, table in labels._TERMS.items():
        for key, word in table[lang].items():
            yield f"protocol term {kind}.{key}", word
    for key, variants in study_labels._TEXT.items():
        yield f"study {key}", variants[lang]
    for procedure in shipped():
        for where, text in procedure_texts(procedure):
            yield f"procedure {where}", filled(text.get(lang))
    for number, prompt in enumerate(prompts(lang)):
        yield f"prompt {number}", prompt


@pytest.mark.parametrize("lang", texts.LANGS)
def test_no_text_holds_a_word_of_the_other_script(lang: str) -> None:
    wrong = {where: words for where, text in every_text(lang) if (words := foreign(text, lang))}
    assert not wrong, f"{len(wrong)} {lang} texts with words of the other script: {wrong}"


def test_the_check_finds_a_text_of_the_other_script() -> None:
    assert foreign("пройден: 61, passed", "ru") == ["passed"]
    assert foreign("10 V", "ru") == ["V"]
    assert foreign("ось X, SA1 в «a»", "ru") == []
    assert foreign("масштаб ДУС 10 (°/ч)/В", "ru") == []
    assert foreign("ДУС channel X", "en") == ["ДУС"]
    assert foreign("rate sensor (ДУС), channel X", "en") == []
    assert foreign("voltmeter (вольтметр)", "en") == ["вольтметр"]
    assert foreign("не подписан (docs/protocols.md)", "ru") == []


def test_every_word_of_the_vocabulary_has_its_text() -> None:
    for kind, names in (
        ("sensor", SENSORS),
        ("axis", SENSORS),
        ("quantity", QUANTITIES),
        ("pointing", POINTINGS),
        ("spindle", SPINDLES),
        ("resistor", RESISTORS),
        ("instrument", INSTRUMENTS),
    ):
        for lang in texts.LANGS:
            missing = set(names) - set(texts.TERMS[kind][lang])
            assert not missing, (kind, lang, missing)


def test_every_state_and_unit_of_the_record_has_its_words() -> None:
    from app.storage.store import RUN_STATUSES

    steps = ("pending", "running", "passed", "failed", "skipped", "aborted", "error")
    for lang in texts.LANGS:
        assert set(RUN_STATUSES) | set(steps) <= set(texts.TERMS["status"][lang])
        units = {parameter.unit for p in shipped() for parameter in p.parameters.values() if parameter.unit}
        assert units <= set(texts.TERMS["unit"][lang]), units - set(texts.TERMS["unit"][lang])


def test_every_loop_variable_of_the_shipped_procedures_has_its_words() -> None:
    """A finished run's page names each condition by its loop's variables (`texts.binding`)."""
    variables = {
        name for p in shipped() for step in p.walk() if step.kind == "loop" for name in step.spec.get("matrix", {})
    }
    assert {"speed_dps", "turns_each_way", "psi_deg"} <= variables
    for lang in texts.LANGS:
        assert variables <= set(texts.TERMS["variable"][lang]), variables - set(texts.TERMS["variable"][lang])
        assert texts.binding("speed_dps", 3.0, lang) == {"ru": "скорость = 3,00 °/с", "en": "speed = 3.00 °/s"}[lang]


def test_every_step_and_loop_of_the_shipped_procedures_has_its_title_in_both_languages() -> None:
    untitled = [f"{p.id}.{step.id}" for p in shipped() for step in p.walk() if step.title is None]
    assert not untitled, f"steps without a title: {untitled}"
    for procedure in shipped():
        for step in procedure.walk():
            for lang in texts.LANGS:
                shown = step.title.get(lang)
                assert shown and shown != step.id, (procedure.id, step.id, lang)
                assert not foreign(shown, lang), (procedure.id, step.id, lang, foreign(shown, lang))
            assert step.title.ru != step.title.en, (procedure.id, step.id)


def test_a_step_without_a_title_is_named_by_its_kind_in_the_language_asked() -> None:
    measure = Step("u_x", "measure", Where("custom.yaml", 3, 5), None, {})
    assert step_name(measure, "ru") == "измерение (u_x)"
    assert step_name(measure, "en") == "measurement (u_x)"
    stage3 = load(procedure_path("stage3_kpa5"))
    assert path_name(stage3, "positions[2].u_x", "ru") == "Отсчёт ЦВX"
    assert path_name(stage3, "positions[2].gone", "ru") == "positions[2].gone"
    assert path_name(None, "positions[2].u_x", "ru") == "positions[2].u_x"


SMALL_RUNS = {
    "stage1_calibration": {},
    "stage2_eps_n": {
        "speeds_dps": [6.0],
        "delays_s": [0.0],
        "noise_levels_v": [0.002],
        "repeats": 1,
        "azimuths_deg": [0],
        "turns": 1,
    },
    "stage3_kpa5": {"psi_values": [0, 90], "theta_values": [15], "phi_values": [-15], "turns": 1},
}


def progress_lines(tmp_path: Path, lang: str) -> list[str]:
    """What the terminal prints while each stage runs on the simulator in ``lang``: each step's line
    (where the loops stand, the step's name) and each value checked."""
    shown = io.StringIO()
    with SimulatedBench(seed=4, trimmed=True) as simulator, Store(tmp_path / f"{lang}.sqlite") as store:
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        bench = Bench(station, simulator.simulated_operator(lang=lang), lang)
        session = Session(store, bench, listener=TerminalProgress(shown, lang=lang), calibration_override="a test")
        try:
            for procedure_id, parameters in SMALL_RUNS.items():
                procedure = load(procedure_path(procedure_id))
                run_id = session.start(procedure, "SN-4", "Simulated", parameters)
                assert session.run(procedure, run_id).status == "passed", procedure_id
        finally:
            bench.close()
    return shown.getvalue().splitlines()


@pytest.mark.parametrize("lang", texts.LANGS)
def test_the_terminal_names_every_step_of_each_stage_in_the_run_language(tmp_path: Path, lang: str) -> None:
    lines = progress_lines(tmp_path, lang)
    steps = [line for line in lines if line.startswith("[")]
    assert len(steps) > 100, lines
    wrong = {line: words for line in lines if (words := foreign(line, lang))}
    assert not wrong, f"{len(wrong)} {lang} progress lines with words of the other script: {wrong}"
    loop = {"ru": "Положения стенда 2/2 · ", "en": "Stand positions 2/2 · "}[lang]
    assert any(loop in line for line in steps), steps
    assert not any("positions[" in line or "(mount)" in line for line in steps), steps
