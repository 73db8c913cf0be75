"""The catalogue of what an operator or a reader sees, in Russian and English: one home for the words
of the bench (sensors, instruments, units, states, choices) and for every prompt, note and line the
drivers, the engine and the terminal write.

The console's pages (`app.web.i18n`) and the protocols (`app.reports.labels`) keep the texts of their
own layer and take every shared word from here, so a state or a unit reads the same at the terminal,
in the console and in a protocol. It lives at the bottom, beside the vocabulary (`drivers` may not
import `app`), and imports nothing of the project: `tests/test_texts.py` checks that every word of the
vocabulary has its entry here, and that no text of one language holds a word of the other's script.

English texts name the instruments by their English names with the Russian designation beside them,
in parentheses: a rate sensor (ДУС), a voltmeter X (ЦВX), the gyrocompass (1Г17).
"""

from __future__ import annotations

import json
import math
import re
import string
from collections.abc import Mapping
from typing import Any, Literal

Lang = Literal["ru", "en"]
LANGS: tuple[Lang, ...] = ("ru", "en")
DEFAULT_LANG: Lang = "ru"
"""The language of a command that is told none and whose station says none."""

TERMS: dict[str, dict[str, dict[str, str]]] = {
    "sensor": {
        "ru": {
            "accel_x": "Акселерометр X",
            "accel_y": "Акселерометр Y",
            "dus_x": "ДУС, канал X",
            "dus_y": "ДУС, канал Y",
        },
        "en": {
            "accel_x": "Accelerometer X",
            "accel_y": "Accelerometer Y",
            "dus_x": "Rate sensor (ДУС), channel X",
            "dus_y": "Rate sensor (ДУС), channel Y",
        },
    },
    "axis": {
        "ru": {
            "accel_x": "ось акселерометра X",
            "accel_y": "ось акселерометра Y",
            "dus_x": "ось канала X ДУС",
            "dus_y": "ось канала Y ДУС",
        },
        "en": {
            "accel_x": "the accelerometer X axis",
            "accel_y": "the accelerometer Y axis",
            "dus_x": "the axis of the rate sensor's (ДУС) channel X",
            "dus_y": "the axis of the rate sensor's (ДУС) channel Y",
        },
    },
    "quantity": {
        "ru": {"zero": "Смещение нуля", "scale": "Масштабный коэффициент"},
        "en": {"zero": "Zero offset", "scale": "Scale factor"},
    },
    "pointing": {
        "ru": {
            "horizontal": "была горизонтальна",
            "up": "была направлена вверх",
            "down": "была направлена вниз",
            "north": "была направлена на север",
            "south": "была направлена на юг",
            "east": "была направлена на восток",
            "west": "была направлена на запад",
        },
        "en": {
            "horizontal": "horizontal",
            "up": "pointing up",
            "down": "pointing down",
            "north": "pointing north",
            "south": "pointing south",
            "east": "pointing east",
            "west": "pointing west",
        },
    },
    "spindle": {
        "ru": {"vertical": "вертикально", "horizontal": "горизонтально"},
        "en": {"vertical": "vertical", "horizontal": "horizontal"},
    },
    "subject": {
        "ru": {"spindle": "шпиндель", "OZ": "ось OZ"},
        "en": {"spindle": "the spindle", "OZ": "the OZ axis"},
    },
    "resistor": {
        "ru": {
            "ptna_x_zero": "ПТНА_X (нуль)",
            "ptna_x_scale": "ПТНА_X (масштаб)",
            "ptna_y_zero": "ПТНА_Y (нуль)",
            "ptna_y_scale": "ПТНА_Y (масштаб)",
            "updus_x": "УПДУС_X (нуль ДУС X)",
            "updus_y": "УПДУС_Y (нуль ДУС Y)",
            "ptnd_x": "ПТНД_X (масштаб ДУС X)",
            "ptnd_y": "ПТНД_Y (масштаб ДУС Y)",
        },
        "en": {
            "ptna_x_zero": "accelerometer X zero trim (ПТНА_X)",
            "ptna_x_scale": "accelerometer X scale trim (ПТНА_X)",
            "ptna_y_zero": "accelerometer Y zero trim (ПТНА_Y)",
            "ptna_y_scale": "accelerometer Y scale trim (ПТНА_Y)",
            "updus_x": "rate sensor X zero compensation (УПДУС_X)",
            "updus_y": "rate sensor Y zero compensation (УПДУС_Y)",
            "ptnd_x": "rate sensor X scale trim (ПТНД_X)",
            "ptnd_y": "rate sensor Y scale trim (ПТНД_Y)",
        },
    },
    "unit": {
        "ru": {
            "deg": "°",
            "V": "В",
            "V/(m/s²)": "В/(м/с²)",
            "(°/h)/V": "(°/ч)/В",
            "deg/s": "°/с",
            "s": "с",
            "m": "м",
            "m/s²": "м/с²",
            "arcmin": "′",
            "arcsec": "″",
            "turn": "об.",
            "°C": "°C",
            "kPa": "кПа",
            "%": "%",
            "": "",
        },
        "en": {
            "deg": "°",
            "V": "V",
            "V/(m/s²)": "V/(m/s²)",
            "(°/h)/V": "(°/h)/V",
            "deg/s": "°/s",
            "s": "s",
            "m": "m",
            "m/s²": "m/s²",
            "arcmin": "′",
            "arcsec": "″",
            "turn": "turns",
            "°C": "°C",
            "kPa": "kPa",
            "%": "%",
            "": "",
        },
    },
    "instrument": {
        "ru": {
            "voltmeter_x": "Цифровой вольтметр ЦВX",
            "voltmeter_y": "Цифровой вольтметр ЦВY",
            "sa1": "Переключатель SA1",
            "platform": "Привод платформы",
            "gyrocompass": "Гирокомпас 1Г17",
            "stand": "Стенд КПА-5",
            "quadrant": "Оптический квадрант",
            "dividing_head": "Оптическая делительная головка",
            "dus_conditions": "Задатчик условий сигнала ДУС",
            "trims": "Подстроечные резисторы",
        },
        "en": {
            "voltmeter_x": "Digital voltmeter X (ЦВX)",
            "voltmeter_y": "Digital voltmeter Y (ЦВY)",
            "sa1": "Switch SA1",
            "platform": "Platform drive",
            "gyrocompass": "Gyrocompass (1Г17)",
            "stand": "KPA-5 stand",
            "quadrant": "Optical quadrant",
            "dividing_head": "Optical dividing head",
            "dus_conditions": "Rate sensor (ДУС) signal conditions",
            "trims": "Trim resistors",
        },
    },
    "status": {
        "ru": {
            "running": "выполняется",
            "pausing": "пауза запрошена",
            "paused": "на паузе",
            "aborting": "прерывается",
            "stopping": "пульт останавливается",
            "interrupted": "приостановлен",
            "running_elsewhere": "выполняется в другом процессе",
            "passed": "пройден",
            "failed": "не пройден",
            "aborted": "прерван",
            "skipped": "пропущен",
            "error": "ошибка",
            "pending": "ожидает",
        },
        "en": {
            "running": "running",
            "pausing": "pause requested",
            "paused": "paused",
            "aborting": "aborting",
            "stopping": "the console is stopping",
            "interrupted": "interrupted",
            "running_elsewhere": "running in another process",
            "passed": "passed",
            "failed": "failed",
            "aborted": "aborted",
            "skipped": "skipped",
            "error": "error",
            "pending": "pending",
        },
    },
    "verdict": {
        "ru": {"pass": "годен", "conditional": "условно годен", "fail": "не годен"},
        "en": {"pass": "pass", "conditional": "conditional pass", "fail": "fail"},
    },
    "decision_rule": {
        "ru": {"simple": "простая приёмка (w = 0)", "guarded": "приёмка с защитной полосой (w = U)"},
        "en": {"simple": "simple acceptance (w = 0)", "guarded": "guarded acceptance (w = U)"},
    },
    "limit_source": {
        "ru": {
            "provisional": "предварительный",
            "specification": "технические условия прибора",
            "instruction": "инструкция лаборатории",
        },
        "en": {
            "provisional": "provisional",
            "specification": "the device's specification",
            "instruction": "laboratory instruction",
        },
    },
    "log": {
        "ru": {
            "warning": "предупреждение",
            "note": "примечание",
            "retry": "повтор",
            "skip": "пропуск",
            "pause": "пауза",
            "interrupt": "прерывание",
            "resume": "продолжение",
            "abort": "прерывание",
            "error": "ошибка",
        },
        "en": {
            "warning": "warning",
            "note": "note",
            "retry": "retry",
            "skip": "skip",
            "pause": "pause",
            "interrupt": "interruption",
            "resume": "resume",
            "abort": "abort",
            "error": "error",
        },
    },
    "choice": {
        "ru": {
            "next": "Перейти к следующему шагу",
            "retry": "Повторить этот шаг",
            "skip": "Пропустить шаг, указав причину",
            "abort": "Прервать прогон",
        },
        "en": {
            "next": "Go on to the next step",
            "retry": "Repeat this step",
            "skip": "Skip this step, giving a reason",
            "abort": "Abort the run",
        },
    },
    "instrument_kind": {
        # what our own drivers' and the simulator's identities name (`identity`): descriptive words,
        # keyed by the English of the stored identity
        "ru": {
            "1Г17 gyrocompass": "гирокомпас 1Г17",
            "KPA-5 stand": "стенд КПА-5",
            "optical quadrant": "оптический квадрант",
            "optical dividing head": "оптическая делительная головка",
            "ДУС signal conditions": "задатчик условий сигнала ДУС",
            "trim resistors": "подстроечные резисторы",
            "platform drive": "привод платформы",
            "SA1 relay module": "релейный модуль SA1",
            "control unit": "блок управления",
        },
        "en": {
            "1Г17 gyrocompass": "gyrocompass (1Г17)",
            "KPA-5 stand": "KPA-5 stand",
            "optical quadrant": "optical quadrant",
            "optical dividing head": "optical dividing head",
            "ДУС signal conditions": "rate sensor (ДУС) signal conditions",
            "trim resistors": "trim resistors",
            "platform drive": "platform drive",
            "SA1 relay module": "SA1 relay module",
            "control unit": "control unit",
        },
    },
    "direction": {
        "ru": {"fwd": "вперёд", "rev": "назад"},
        "en": {"fwd": "forward", "rev": "back"},
    },
    "sa1": {
        "ru": {"a": "«a» (акселерометры)", "omega": "«ω» (ДУС)"},
        "en": {"a": "«a» (accelerometers)", "omega": "«ω» (rate sensor, ДУС)"},
    },
    "check": {
        "ru": {
            "verticality": "отклонение от вертикали",
            "error_deg": "погрешность азимута",
            "psi_error_deg": "Ψ",
            "theta_error_deg": "Θ",
            "phi_error_deg": "Φ",
            "scale_error": "отклонение масштаба от номинала",
            "zero_error_v": "остаточный нуль",
        },
        "en": {
            "verticality": "deviation from the vertical",
            "error_deg": "azimuth error",
            "psi_error_deg": "Ψ",
            "theta_error_deg": "Θ",
            "phi_error_deg": "Φ",
            "scale_error": "scale's deviation from nominal",
            "zero_error_v": "residual zero",
        },
    },
    "variable": {
        "ru": {
            "psi_deg": "Ψ",
            "theta_deg": "Θ",
            "phi_deg": "Φ",
            "speed_dps": "скорость",
            "delay_s": "запаздывание",
            "noise_v": "шум",
            "turns_each_way": "оборотов в каждую сторону",
            "head_deg": "угол делительной головки",
            "repeat": "повторение",
        },
        "en": {
            "psi_deg": "Ψ",
            "theta_deg": "Θ",
            "phi_deg": "Φ",
            "speed_dps": "speed",
            "delay_s": "delay",
            "noise_v": "noise",
            "turns_each_way": "turns each way",
            "head_deg": "dividing head angle",
            "repeat": "repeat",
        },
    },
    "kind": {
        "ru": {
            "instruction": "указание",
            "set": "установка",
            "entry": "ввод",
            "measure": "измерение",
            "adjust": "подстройка",
            "compute": "расчёт",
            "check": "проверка",
            "series": "серия",
            "loop": "цикл",
            "procedure": "методика",
            "ambient": "условия в лаборатории",
        },
        "en": {
            "instruction": "instruction",
            "set": "setting",
            "entry": "entry",
            "measure": "measurement",
            "adjust": "trim",
            "compute": "computation",
            "check": "check",
            "series": "series",
            "loop": "loop",
            "procedure": "procedure",
            "ambient": "laboratory conditions",
        },
    },
    "angle_part": {
        "ru": {"degrees": "градусы", "minutes": "минуты", "seconds": "секунды"},
        "en": {"degrees": "degrees", "minutes": "minutes", "seconds": "seconds"},
    },
}
"""Kind → language → key → the word: the closed vocabularies."""

TEXTS: dict[str, dict[str, str]] = {
    # the answers a dialogue operator refuses (drivers.operator)
    "answer.not_number": {"ru": "«{answer}» — не число", "en": "“{answer}” is not a number"},
    "answer.not_finite": {"ru": "«{answer}» — не конечное число", "en": "“{answer}” is not a finite number"},
    "answer.below": {"ru": "{value} меньше нижнего предела {limit}", "en": "{value} is below the lower limit {limit}"},
    "answer.above": {"ru": "{value} больше верхнего предела {limit}", "en": "{value} is above the upper limit {limit}"},
    "answer.not_yes_no": {
        "ru": "«{answer}»: ответьте д (да) или н (нет)",
        "en": "“{answer}”: answer y (yes) or n (no)",
    },
    "answer.not_choice": {
        "ru": "«{answer}» нет среди вариантов: {choices}",
        "en": "“{answer}” is not one of the choices: {choices}",
    },
    "answer.wrong_type": {
        "ru": "«{answer}» — не ответ на этот вопрос",
        "en": "“{answer}” is not an answer to this question",
    },
    "answer.try_again": {"ru": "повторите ввод", "en": "try again"},
    "answer.confirm_hint": {"ru": "[Enter = да, н = нет]", "en": "[Enter = yes, n = no]"},
    "answer.angle_hint": {"ru": "° ′ ″ или десятичные градусы", "en": "° ′ ″ or decimal degrees"},
    "answer.choice_hint": {"ru": "номер или слово", "en": "a number or a word"},
    "answer.eof": {
        "ru": "ввод закончился в ожидании ответа на «{prompt}»",
        "en": "input ended while waiting for an answer to “{prompt}”",
    },
    "answer.exhausted": {
        "ru": "у сценария оператора не осталось ответа на «{prompt}»",
        "en": "the scripted operator has no answer left for “{prompt}”",
    },
    "answer.attempts": {
        "ru": "нет верного ответа на «{prompt}» за {attempts} попыток",
        "en": "no valid answer to “{prompt}” after {attempts} attempts",
    },
    "answer.angle": {"ru": "«{answer}» — не угол: {detail}", "en": "“{answer}” is not an angle: {detail}"},
    "angle.empty": {"ru": "пустой ввод", "en": "the angle is empty"},
    "angle.unreadable": {
        "ru": "не удаётся прочитать «{rest}» (введите десятичные градусы или градусы ° минуты ′ секунды ″)",
        "en": "cannot read “{rest}” (use decimal degrees or degrees ° minutes ′ seconds ″)",
    },
    "angle.order": {
        "ru": "части должны идти в порядке градусы, минуты, секунды, каждая не более одного раза",
        "en": "the parts must be degrees, minutes, seconds in that order, each at most once",
    },
    "angle.fraction": {
        "ru": "дробной может быть только последняя часть, а не {part} ({value})",
        "en": "only the last part may have a fraction, not the {part} ({value})",
    },
    "angle.range": {"ru": "{part} должны быть в [0, 60), а не {value}", "en": "{part} must be in [0, 60), not {value}"},
    "angle.no_number": {"ru": "в записи нет числа", "en": "there is no number in it"},
    "reading.ok": {"ru": "НОРМА", "en": "OK"},
    "reading.low": {"ru": "НИЖЕ", "en": "LOW"},
    "reading.high": {"ru": "ВЫШЕ", "en": "HIGH"},
    # the instruments read and set by hand (drivers.manual)
    "manual.azimuth": {
        "ru": "Наведите гирокомпас 1Г17 на зеркало платформы и введите азимут",
        "en": "Sight the platform mirror with the gyrocompass (1Г17) and enter its azimuth",
    },
    "manual.stand_set": {
        "ru": "Установите стенд КПА-5 в Ψ = {psi}, Θ = {theta}, Φ = {phi}. "
        "Установлено точно? (нет — ввести отсчёты по нониусам)",
        "en": "Set the KPA-5 stand to Ψ = {psi}, Θ = {theta}, Φ = {phi}. "
        "Is it set exactly? (no: enter the vernier readings)",
    },
    "manual.stand_read": {
        "ru": "Стенд КПА-5: отсчёт по нониусу {angle}",
        "en": "KPA-5 stand: vernier reading of {angle}",
    },
    "manual.stand_far": {
        "ru": "Отсчёт {angle} = {read} отличается от заданного {set} на {difference}, "
        "больше пятикратной погрешности нониуса ({limit}). Отсчёт верен? (нет — ввести снова)",
        "en": "The reading {angle} = {read} differs from the setting {set} by {difference}, more than five "
        "times the vernier's accuracy ({limit}). Is the reading right? (no: enter it again)",
    },
    "manual.stand_deviation": {
        "ru": "{angle}: отсчёт по нониусу {read} отличается от заданного {set} на {difference} "
        "(больше {limit}); оператор подтвердил отсчёт",
        "en": "{angle}: the vernier reading {read} differs from the setting {set} by {difference} "
        "(more than {limit}); the operator confirmed the reading",
    },
    "manual.quadrant": {"ru": "Введите отсчёт оптического квадранта", "en": "Enter the optical quadrant reading"},
    "manual.quadrant_of": {
        "ru": "Введите отсчёт оптического квадранта: {subject}",
        "en": "Enter the optical quadrant reading of {subject}",
    },
    "ambient.air_temperature_c": {
        "ru": "Температура воздуха в лаборатории, °C (термометр)",
        "en": "Air temperature in the laboratory, °C (thermometer)",
    },
    "ambient.pressure_kpa": {
        "ru": "Атмосферное давление, кПа (барометр; 760 мм рт. ст. = 101,3 кПа)",
        "en": "Air pressure, kPa (barometer; 1013 hPa = 101.3 kPa)",
    },
    "ambient.humidity_pct": {
        "ru": "Относительная влажность воздуха, % (гигрометр)",
        "en": "Relative humidity of the air, % (hygrometer)",
    },
    "manual.quadrant_plane": {
        "ru": "{reading} в плоскости {plane} прибора",
        "en": "{reading} in the device's {plane} plane",
    },
    "manual.spindle": {
        "ru": "Установите шпиндель делительной головки {orientation} (проверьте оптическим квадрантом)",
        "en": "Set the dividing head's spindle {orientation} (check it with the optical quadrant)",
    },
    "manual.head_set": {
        "ru": "Поверните делительную головку на {angle}. Установлено точно? (нет — ввести отсчёт)",
        "en": "Turn the dividing head to {angle}. Is it set exactly? (no: enter the reading)",
    },
    "manual.head_read": {"ru": "Отсчёт делительной головки", "en": "Dividing head reading"},
    "manual.mount": {
        "ru": "Установите прибор на делительной головке так, чтобы {axis} {pointing}",
        "en": "Mount the device on the dividing head with {axis} {pointing}",
    },
    "manual.conditions_set": {
        "ru": "Задайте условия сигнала ДУС: задержка {delay}, шум {noise}. Задано точно? (нет — ввести заданные значения)",
        "en": "Set the rate sensor (ДУС) signal conditions: delay {delay}, noise {noise}. "
        "Set as given? (no: enter the values set)",
    },
    "manual.delay": {
        "ru": "Введённая задержка сигнала ДУС",
        "en": "Delay introduced into the rate sensor (ДУС) signal",
    },
    "manual.noise": {
        "ru": "Введённый уровень шума сигнала ДУС",
        "en": "Noise level introduced into the rate sensor (ДУС) signal",
    },
    "manual.trim": {
        "ru": "Подстройте {resistor}: показание {value}, {direction}; цель {target}",
        "en": "Trim the {resistor}: the reading is {value}, {direction}; the target is {target}",
    },
    "manual.raise": {"ru": "увеличьте", "en": "raise it"},
    "manual.lower": {"ru": "уменьшите", "en": "lower it"},
    "manual.hold": {"ru": "сохраните", "en": "keep it"},
    "manual.trimmed": {
        "ru": "{resistor} подстроен? (Enter — измерить снова)",
        "en": "Is the {resistor} trimmed? (Enter to read again)",
    },
    "manual.declined": {"ru": "оператор не подтвердил: {prompt}", "en": "the operator did not confirm: {prompt}"},
    # the simulator's instruments, where a person at `--sim` has no screwdriver (drivers.sim.control)
    "sim.conditions": {
        "ru": "На имитаторе заданы условия сигнала ДУС: задержка {delay}, шум {noise}",
        "en": "Rate sensor (ДУС) signal conditions set on the simulator: delay {delay}, noise {noise}",
    },
    "sim.trim_reading": {
        "ru": "{resistor}: показание {value}, цель {target}",
        "en": "{resistor}: the reading is {value}, the target {target}",
    },
    "sim.trim_turns": {
        "ru": "На сколько оборотов повернуть {resistor}? (+ увеличивает; один оборот {effect})",
        "en": "How many turns of the {resistor}? (+ raises; one turn {effect})",
    },
    "sim.zero_effect": {"ru": "сдвигает нуль на {volts}", "en": "moves the zero by {volts}"},
    "sim.scale_effect": {"ru": "меняет масштаб на {percent} %", "en": "changes the scale by {percent} %"},
    "sim.turned": {
        "ru": "{resistor}: повёрнут на {turns} об., положение {position} об.",
        "en": "{resistor}: turned by {turns} turns to {position} turns",
    },
    # the engine's questions and what it writes into the record (app.engine, app.steps), in the run's language
    "engine.paused": {
        "ru": "Шаг «{step}»: {note}. Что дальше?",
        "en": "Step “{step}”: {note}. What next?",
    },
    "engine.on_error": {
        "ru": "Шаг «{step}» не выполнен из-за ошибки: {error}. Что дальше?",
        "en": "Step “{step}” stopped on an error: {error}. What next?",
    },
    "engine.on_fail": {
        "ru": "Шаг «{step}» не пройден: {why}. Что дальше?",
        "en": "Step “{step}” failed: {why}. What next?",
    },
    "engine.skip_reason": {
        "ru": "Шаг «{step}»: причина пропуска",
        "en": "Step “{step}”: the reason for skipping it",
    },
    "engine.pause_note": {"ru": "приостановлен оператором", "en": "paused by the operator"},
    "engine.abort_note": {"ru": "прерван оператором", "en": "aborted by the operator"},
    "engine.ctrl_c": {"ru": "прерван с терминала (Ctrl-C)", "en": "interrupted at the terminal (Ctrl-C)"},
    "engine.no_answer": {"ru": "оператор не ответил: {detail}", "en": "the operator gave no answer: {detail}"},
    "engine.step_failed": {"ru": "шаг не пройден", "en": "the step failed"},
    "engine.chose": {"ru": "{path}: оператор выбрал «{choice}»", "en": "{path}: the operator chose “{choice}”"},
    "engine.retried": {"ru": "{path}: повтор после: {why}", "en": "{path}: retried after: {why}"},
    "engine.paused_log": {"ru": "{path}: {note}", "en": "{path}: {note}"},
    "engine.aborted_after": {"ru": "{path}: {note}, затем прерван", "en": "{path}: {note}, then aborted"},
    "engine.aborted_error": {
        "ru": "{path}: прерван после ошибки: {error}",
        "en": "{path}: aborted after an error: {error}",
    },
    "engine.aborted_fail": {
        "ru": "{path}: прерван после отказа: {why}",
        "en": "{path}: aborted after a failure: {why}",
    },
    "engine.aborted_check": {
        "ru": "{path}: проверка не пройдена, и методика велит остановиться",
        "en": "{path}: the check failed and the procedure says to stop",
    },
    "engine.not_confirmed": {"ru": "оператор не подтвердил", "en": "the operator did not confirm"},
    "decision.unknown_u": {
        "ru": "неопределённость значения не известна: при приёмке с защитной полосой соответствие не показано",
        "en": "the value's uncertainty is not known: guarded acceptance cannot show conformity",
    },
    "decision.within_guard_band": {
        "ru": "в допуске, но в защитной полосе после подстроек: {tries}",
        "en": "within its limits but inside the guard band after {tries} trims",
    },
    "engine.not_trimmed": {
        "ru": "не в допуске после подстроек: {tries}",
        "en": "not within limits after {tries} trims",
    },
    "engine.included_ended": {"ru": "вложенный прогон: {status}", "en": "the included run ended {status}"},
    "engine.included_aborted": {
        "ru": "{path}: вложенный прогон прерван",
        "en": "{path}: the included procedure was aborted",
    },
    "engine.overdue": {
        "ru": "{instrument}: срок поверки истёк {date}",
        "en": "{instrument}: its calibration was due on {date} and has passed",
    },
    "engine.calibration_overridden": {
        "ru": "правила калибровки отменены оператором: {reason}",
        "en": "calibration rules overridden by the operator: {reason}",
    },
    "engine.calibration_journal_only": {
        "ru": "сервер лаборатории недоступен: калибровка взята из журнала этой станции (прогон {run}), "
        "калибровки, выполненные на других стендах, не просмотрены",
        "en": "the lab's server cannot be reached: the calibration is the latest in this station's journal "
        "(run {run}); calibrations made on other benches were not looked at",
    },
    "engine.warning": {"ru": "ВНИМАНИЕ: {warning}", "en": "WARNING: {warning}"},
    # why a run may not take the device's calibration (app.calibration_chain.CalibrationRefused)
    "calibration.none": {
        "ru": "у изделия {device} в этой базе нет пройденной калибровки (этап 1)",
        "en": "device {device} has no passed stage-1 calibration in this database",
    },
    "calibration.none_journal": {
        "ru": "у изделия {device} в журнале этой станции нет пройденной калибровки (этап 1), а сервер "
        "лаборатории, где может быть калибровка с другого стенда, недоступен ({unreachable})",
        "en": "device {device} has no passed stage-1 calibration in this station's journal, and the lab's "
        "server, which may hold one made on another bench, cannot be reached ({unreachable})",
    },
    "calibration.run_stage1": {
        "ru": "{problem}: сначала выполните этап 1 или начните с письменно указанной причиной",
        "en": "{problem}: run stage 1 first, or override with a written reason",
    },
    "calibration.lacks": {
        "ru": "изделие {device}: в его последней пройденной калибровке (прогон {run} от {date}) нет "
        "{fields}, которые нужны этой методике",
        "en": "device {device}: its latest passed calibration (run {run} of {date}) lacks {fields}, "
        "which this procedure takes",
    },
    "calibration.too_old": {
        "ru": "изделие {device}: его последней пройденной калибровке (прогон {run} от {date}) {age} сут., "
        "больше срока действия калибровки, заданного станцией ({validity_days} сут.)",
        "en": "device {device}: its latest passed calibration (run {run} of {date}) is {age} days old, "
        "beyond the station's calibration_validity_days of {validity_days}",
    },
    "calibration.again": {
        "ru": "{problem}: откалибруйте его снова или начните с письменно указанной причиной",
        "en": "{problem}: calibrate it again, or override with a written reason",
    },
    "calibration.not_recorded": {
        "ru": "прогон не записал калибровку при начале, а она ему нужна",
        "en": "the run recorded no calibration at its start, and takes one",
    },
    "calibration.took_nominal": {
        "ru": "прогон взял номинальные значения",
        "en": "the run took the nominal values",
    },
    "calibration.no_nominal": {
        "ru": "{problem}, а в методике нет номинального {parameter} для {field}",
        "en": "{problem}, and the procedure has no nominal {parameter} to take for {field}",
    },
    # why a series' harmonic fit gave no εN (app.steps.series, app.maths.harmonic)
    "harmonic.failed": {"ru": "гармонический МНК не дал εN: {detail}", "en": "the harmonic fit gave no εN: {detail}"},
    "harmonic.too_few": {
        "ru": "в направлении «{direction}» отсчётов {samples}, нужно не меньше {needed}",
        "en": "direction {direction} has {samples} samples, the fit needs at least {needed}",
    },
    "harmonic.coverage": {
        "ru": "в направлении «{direction}» отсчёты покрывают слишком малую часть оборота",
        "en": "direction {direction}: the samples cover too little of a turn",
    },
    "harmonic.no_harmonic": {
        "ru": "в направлении «{direction}» у сигнала нет первой гармоники",
        "en": "direction {direction}: the signal has no first harmonic",
    },
    "harmonic.noise": {
        "ru": "в направлении «{direction}» амплитуда {amplitude_v} меньше трёх её неопределённостей ({u_amplitude_v}): "
        "сигнал теряется в шуме",
        "en": "direction {direction}: the amplitude {amplitude_v} is within three of its uncertainties "
        "({u_amplitude_v}): the signal is lost in the noise",
    },
    "harmonic.no_amplitude": {
        "ru": "амплитуда ДУС не определена: ни в одном направлении отсчёты не покрывают оборот с пропусками меньше {gap}",
        "en": "no rate sensor (ДУС) amplitude: neither direction's readings cover the circle with gaps under {gap}",
    },
    "harmonic.voltmeter_failed": {
        "ru": "вольтметр, снимавший сигнал ДУС, отказал: {error}",
        "en": "the sampling voltmeter failed: {error}",
    },
    "sampling.too_few_pulses": {
        "ru": "привод дал {pulses} импульсов ({direction}), меньше {count}, которых ждал вольтметр",
        "en": "the drive pulsed {pulses} times ({direction}), fewer than the {count} the voltmeter waited for",
    },
    "engine.skipped": {"ru": "{path}: {reason}", "en": "{path}: {reason}"},
    # why a step stopped on an error or failed without a result (app.engine, app.steps): the run's record
    # keeps the key, so a protocol in the other language says it in its own
    "engine.missing_value": {
        "ru": "значения {ref} нет: шаг, который его даёт, не завершён (не пройден или пропущен)",
        "en": "{ref} is not available: the step that produces it did not finish (it failed or was skipped)",
    },
    "engine.cannot_include": {
        "ru": "этот прогон не может выполнять вложенные методики",
        "en": "this engine cannot run included procedures",
    },
    "engine.of": {"ru": "{what}: {reason}", "en": "{what}: {reason}"},
    "solver.dus_signal_low": {
        "ru": "амплитуда сигнала ДУС {amplitude} В меньше {multiple} × (гистерезис {hysteresis} В + шум {noise} В) "
        "= {floor} В: срабатывания компаратора не дают надёжного εN",
        "en": "the rate sensor (ДУС) signal's amplitude {amplitude} V is below {multiple} × (hysteresis {hysteresis} V "
        "+ noise {noise} V) = {floor} V: the comparator's trips carry no reliable εN",
    },
    "solver.projection_low": {
        "ru": "амплитуда ДУС показывает проекцию скорости вращения Земли на плоскость XY всего "
        "{measured}·Ω_E = {measured_dph} °/ч, ниже порога {threshold}·Ω_E = {threshold_dph} °/ч: εN не несёт азимута",
        "en": "the rate sensor (ДУС) amplitude shows an Earth-rate projection on the XY plane of only "
        "{measured}·Ω_E = {measured_dph} °/h, below the threshold {threshold}·Ω_E = {threshold_dph} °/h: "
        "εN carries no azimuth",
    },
    "solver.projection_mismatch": {
        "ru": "Ψ = {psi}° даёт проекцию скорости вращения Земли {projection}·Ω_E, а амплитуда ДУС показывает "
        "{measured}·Ω_E: входные данные не одного положения (проверьте Θ, Φ и масштаб ДУС)",
        "en": "Ψ = {psi}° implies an Earth-rate projection of {projection}·Ω_E, but the rate sensor (ДУС) "
        "amplitude shows {measured}·Ω_E: the inputs are not of one position (check Θ, Φ and the rate sensor (ДУС) scale)",
    },
    "solver.pole": {
        "ru": "уравнение для Ψ вырождается (на полюсе скорость вращения Земли не даёт азимута)",
        "en": "the equation for Ψ degenerates (at the pole the Earth rate gives no azimuth)",
    },
    "solver.no_root": {
        "ru": "ни один азимут не согласуется с Θ = {theta}°, Φ = {phi}°, εN = {eps_n}° при φ0 = {lat}°",
        "en": "no azimuth is consistent with Θ = {theta}°, Φ = {phi}°, εN = {eps_n}° at φ0 = {lat}°",
    },
    "solver.opposite": {
        "ru": "ни один азимут не согласуется с входными данными: проекция скорости вращения Земли была бы "
        "направлена против εN при обоих корнях",
        "en": "no azimuth is consistent with these inputs: the Earth-rate projection would point opposite to εN "
        "for both roots",
    },
    "solver.ill_conditioned": {
        "ru": "Ψ здесь плохо обусловлен: dΨ/dεN = {gain} больше {max_gain} (два корня уравнения почти совпадают)",
        "en": "Ψ is ill-conditioned here: dΨ/dεN = {gain} exceeds {max_gain} (the two roots of the seed's "
        "equation nearly coincide)",
    },
    "solver.ambiguous": {
        "ru": "азимут неоднозначен: системе удовлетворяют и {first}°, и {second}°; держите Θ и Φ в пределах ±(15…20)°",
        "en": "ambiguous azimuth: both {first}° and {second}° satisfy the seed's system; keep Θ and Φ within ±(15…20)°",
    },
    "solver.root_projection_low": {
        "ru": "проекция скорости вращения Земли на плоскость XY при Ψ = {psi}° всего {projection}·Ω_E = "
        "{projection_dph} °/ч, ниже порога {threshold}·Ω_E = {threshold_dph} °/ч: εN не несёт азимута",
        "en": "the Earth-rate projection on the XY plane implied by Ψ = {psi}° is only {projection}·Ω_E = "
        "{projection_dph} °/h, below the threshold {threshold}·Ω_E = {threshold_dph} °/h: εN carries no azimuth",
    },
    "solver.not_simple_root": {
        "ru": "Ψ здесь не простой корень: его чувствительности неограниченны",
        "en": "Ψ is not a simple root here: its sensitivities are unbounded",
    },
    "solver.no_xy_projection": {
        "ru": "у скорости вращения Земли нет проекции на плоскость XY: εN и его смещения не определены",
        "en": "the Earth rate has no projection on the XY plane: εN and its shifts are undefined",
    },
    "solver.monte_carlo_invalid": {
        "ru": "в {invalid} из {trials} испытаний Монте-Карло входные данные доходят до значений, при которых у "
        "системы нет допустимого корня: их неопределённости слишком велики для этого положения",
        "en": "in {invalid} of {trials} Monte Carlo trials the inputs reach values where the seed's system has no "
        "valid root: their uncertainties are too wide for this position",
    },
    "solver.reading_not_finite": {
        "ru": "показание {name} не является конечным числом",
        "en": "{name} is not a finite number",
    },
    "solver.g_not_positive": {
        "ru": "g = {g} м/с² должно быть положительным",
        "en": "g = {g} m/s² must be positive",
    },
    "solver.a_x_beyond_g": {
        "ru": "показание акселерометра X по модулю ({a_x} м/с²) не меньше g = {g} м/с²: такого наклона нет "
        "(проверьте показание и калибровку акселерометра X)",
        "en": "|a_x| = {a_x} m/s² is not below g = {g} m/s²: no tilt gives it (check the reading and the "
        "accelerometer X calibration)",
    },
    "solver.tilt_beyond_g": {
        "ru": "ускорения по осям X и Y вместе ({total} м/с²) не меньше g = {g} м/с²: такого наклона нет "
        "(проверьте показания и калибровку акселерометров)",
        "en": "a_x and a_y together (√(a_x² + a_y²) = {total} m/s²) are not below g = {g} m/s²: no tilt gives "
        "them (check the readings and the accelerometers' calibration)",
    },
    "eps_n.bad_direction": {
        "ru": "событие {index}: неизвестное направление {word}",
        "en": "event {index}: direction {word} is not one of fwd, rev",
    },
    "eps_n.bad_slope": {
        "ru": "событие {index}: неизвестный фронт {word}",
        "en": "event {index}: slope {word} is not one of up, down",
    },
    "eps_n.angle_not_finite": {
        "ru": "событие {index}: угол не является конечным числом",
        "en": "event {index}: the angle is not a finite number",
    },
    "eps_n.no_pair": {
        "ru": "в направлении «{direction}» нет полной пары срабатываний компаратора (вверх и вниз)",
        "en": "direction {direction} has no complete up/down pair of comparator events",
    },
    "series.cannot_sample_triggers": {
        "ru": "{instrument} не может снимать отсчёты по внешним импульсам: укажите sampling: clock",
        "en": "{instrument} cannot take readings on external triggers: use sampling: clock",
    },
    "series.no_sampling_output": {
        "ru": "у привода платформы нет выхода импульсов отсчёта: укажите sampling: clock",
        "en": "the platform drive has no sampling output: use sampling: clock",
    },
    "engine.stopped": {"ru": "остановлен ({detail})", "en": "stopped ({detail})"},
    "engine.interrupted": {
        "ru": "{why}: прогон приостановлен, его можно продолжить",
        "en": "{why}: the run is interrupted, to be resumed",
    },
    "engine.not_reestablished": {
        "ru": "{path}: состояние {state} не удалось установить снова: {error}",
        "en": "{path}: {state} could not be set again: {error}",
    },
    "engine.teardown_failed": {
        "ru": "приведение стенда в безопасное состояние: {instrument}: {error}",
        "en": "teardown: {instrument}: {error}",
    },
    "engine.display_failed": {
        "ru": "индикация хода прогона отказала: {error}",
        "en": "the progress display failed: {error}",
    },
    "engine.console_stopped": {
        "ru": "прогон в пульте остановлен ошибкой: {error}",
        "en": "the console's run stopped on an error: {error}",
    },
    # what an instrument's driver reports (drivers.errors.DriverError and the drivers that raise it)
    "driver.error": {"ru": "{instrument} ({port}): {reason}{sent}", "en": "{instrument} on {port}: {reason}{sent}"},
    "driver.sent": {"ru": " (отправлено: «{sent}»)", "en": " after sending '{sent}'"},
    # what a Modbus driver sent, as its errors name it (drivers.modbus_link, drivers.modbus_platform)
    "modbus.read_input": {"ru": "чтение входных регистров {first}-{last}", "en": "read input registers {first}-{last}"},
    "modbus.read_input_one": {"ru": "чтение входного регистра {address}", "en": "read input register {address}"},
    "modbus.read_holding": {
        "ru": "чтение регистров хранения {first}-{last}",
        "en": "read holding registers {first}-{last}",
    },
    "modbus.read_coils": {"ru": "чтение катушек {first}-{last}", "en": "read coils {first}-{last}"},
    "modbus.read_identification": {
        "ru": "чтение идентификации устройства (функция 43/14, базовая)",
        "en": "read device identification (function 43/14, basic)",
    },
    "modbus.write_register": {"ru": "запись регистра {address} = {value}", "en": "write register {address} = {value}"},
    "modbus.write_registers": {
        "ru": "запись регистров {first}-{last} = {values}",
        "en": "write registers {first}-{last} = {values}",
    },
    "modbus.write_coil": {"ru": "запись катушки {address} = {value}", "en": "write coil {address} = {value}"},
    "modbus.write_named": {
        "ru": "запись {name} (регистр {address}) = {value}",
        "en": "write {name} (register {address}) = {value}",
    },
    "modbus.write_named_pair": {
        "ru": "запись {name} (регистры {first}-{last}) = {value}",
        "en": "write {name} (registers {first}-{last}) = {value}",
    },
    "modbus.speed": {"ru": "{speed} °/с", "en": "{speed} °/s"},
    "driver.where_tcp": {"ru": "{address}, адрес {unit}", "en": "{address} unit {unit}"},
    "driver.where_rtu": {"ru": "{port}, {settings}, адрес {unit}", "en": "{port} at {settings} unit {unit}"},
    "driver.line": {"ru": "{baudrate} бод {frame}", "en": "{baudrate} Bd {frame}"},
    "driver.no_reply": {"ru": "нет ответа за {seconds} с", "en": "no reply within {seconds} s"},
    "driver.silent_unit": {
        "ru": "нет ответа за {seconds} с: устройство с адресом {unit} молчит (его адрес, проводка "
        "или настройки линии {settings})",
        "en": "no reply within {seconds} s: unit {unit} is silent (its address, the wiring, "
        "or the line's settings {settings})",
    },
    "driver.crc": {
        "ru": "ответ не прошёл проверку CRC ({frame}): помехи на линии, нет терминатора "
        "или другая скорость либо чётность",
        "en": "a reply failing its CRC check ({frame}): noise on the line, a missing termination, "
        "or another baud rate or parity",
    },
    "driver.foreign_unit": {
        "ru": "ответил адрес {got}, а не {unit} ({frame}): устройство отвечает не на свой адрес",
        "en": "the reply names unit {got}, not unit {unit} ({frame}): a unit answers to an address not its own",
    },
    "driver.incomplete": {
        "ru": "неполный ответ {reply}: нет конца строки за {seconds} с",
        "en": "incomplete reply {reply}: no line end within {seconds} s",
    },
    "driver.write_timeout": {"ru": "запись не завершилась за {seconds} с", "en": "write timed out after {seconds} s"},
    "driver.empty_reply": {"ru": "пустой ответ", "en": "empty reply"},
    "driver.garbled": {"ru": "искажённый ответ ({detail})", "en": "garbled reply ({detail})"},
    "driver.garbled_count": {
        "ru": "искажённый ответ {reply}: значений {count} вместо {samples}",
        "en": "garbled reply {reply}: {count} values instead of {samples}",
    },
    "driver.garbled_number": {
        "ru": "искажённый ответ {reply}: {field} — не число",
        "en": "garbled reply {reply}: {field} is not a number",
    },
    "driver.garbled_ascii": {"ru": "искажённый ответ {reply}: не ASCII", "en": "garbled reply {reply}: not ASCII"},
    "driver.garbled_no_end": {
        "ru": "искажённый ответ: {count} байт без конца строки",
        "en": "garbled reply: {count} bytes without a line end",
    },
    "driver.garbled_error_query": {
        "ru": "искажённый ответ {reply} на запрос ошибок",
        "en": "garbled reply {reply} to the error query",
    },
    "driver.garbled_function": {
        "ru": "искажённый ответ: код функции {got} вместо {expected}",
        "en": "garbled reply: function code {got}, expected {expected}",
    },
    "driver.garbled_function_frame": {
        "ru": "искажённый ответ: код функции {got} вместо {expected} ({frame})",
        "en": "garbled reply: function code {got}, expected {expected} ({frame})",
    },
    "driver.garbled_echo": {
        "ru": "искажённый ответ: эхо {echoed} вместо {value}",
        "en": "garbled reply: echo {echoed} for {value}",
    },
    "driver.garbled_coils": {
        "ru": "искажённый ответ: катушек {count} вместо {asked}",
        "en": "garbled reply: {count} coils for {asked} asked",
    },
    "driver.garbled_no_objects": {
        "ru": "искажённый ответ: нет объектов идентификации",
        "en": "garbled reply: no identification objects",
    },
    "driver.garbled_ack": {
        "ru": "искажённый ответ: подтверждено регистров {count} с адреса {address}",
        "en": "garbled reply: acknowledged {count} registers at {address}",
    },
    "driver.garbled_registers": {
        "ru": "искажённый ответ: регистров {count} вместо {asked}",
        "en": "garbled reply: {count} registers for {asked} asked",
    },
    "driver.relay_stuck": {
        "ru": "катушка {address} читается как {state}: реле не переключилось в «{position}»",
        "en": "coil {address} reads back {state}: the relay did not switch to «{position}»",
    },
    "driver.exception_reply": {"ru": "ответ-исключение {code} ({name})", "en": "exception reply {code} ({name})"},
    "driver.connection_lost": {"ru": "соединение потеряно ({detail})", "en": "connection lost ({detail})"},
    "driver.cannot_open_port": {"ru": "порт не открывается: {error}", "en": "cannot open the port: {error}"},
    "driver.cannot_connect_because": {"ru": "нет соединения: {error}", "en": "cannot connect: {error}"},
    "driver.cannot_open_visa": {
        "ru": "ресурс VISA не открывается: {error}",
        "en": "cannot open the VISA resource: {error}",
    },
    "driver.cannot_set_visa_serial": {
        "ru": "не удалось настроить последовательный порт ресурса VISA: {error}",
        "en": "cannot set the serial port of the VISA resource: {error}",
    },
    "driver.readings_lost": {
        "ru": "соединение потеряно ({cause}): отсчёты в памяти прибора потеряны",
        "en": "connection lost ({cause}): the readings in its memory are lost",
    },
    "driver.lost_again": {
        "ru": "соединение потеряно ({cause}), и снова после повторного подключения",
        "en": "connection lost ({cause}), again after one reconnect",
    },
    "driver.reopen_failed": {
        "ru": "соединение потеряно ({cause}); открыть порт снова не удалось: {reason}",
        "en": "connection lost ({cause}); reopening failed: {reason}",
    },
    "driver.reopen_failed_after_loss": {
        "ru": "после потери соединения открыть порт снова не удалось: {reason}",
        "en": "reopening failed after the connection was lost: {reason}",
    },
    "driver.port_closed": {"ru": "порт закрыт ({why})", "en": "the port is closed ({why})"},
    "driver.closed_by_program": {"ru": "закрыт программой", "en": "closed by the program"},
    "driver.never_opened": {"ru": "ещё не открыт", "en": "not opened yet"},
    "driver.queue_not_empty": {
        "ru": "очередь ошибок прибора не опустошается: {errors} …",
        "en": "the error queue does not empty: {errors} …",
    },
    "driver.still_sending": {
        "ru": "прибор всё ещё передаёт после {seconds} с отбрасывания остатка ответа с ошибкой "
        "(ресинхронизация ждёт {quiet} с тишины на линии)",
        "en": "the instrument is still sending after {seconds} s of discarding the rest of a failed reply "
        "(resynchronising waits for {quiet} s of silence)",
    },
    "driver.communication_failed": {"ru": "обмен не удался ({detail})", "en": "communication failed ({detail})"},
    "driver.no_serial_port": {
        "ru": "последовательный порт не открывается: нет такого устройства",
        "en": "cannot open the serial port: no such device",
    },
    "driver.serial_port_busy": {
        "ru": "последовательный порт не открывается: занят другой программой или нет прав",
        "en": "cannot open the serial port: in use by another program, or not permitted",
    },
    "driver.cannot_connect": {"ru": "нет соединения", "en": "cannot connect"},
    "driver.overload": {
        "ru": "перегрузка: входное напряжение за пределами диапазона {range_v} В",
        "en": "overload: the input is beyond the {range_v} V range",
    },
    "driver.instrument_error": {"ru": "ошибка прибора {errors}", "en": "instrument error {errors}"},
    "driver.drive_fault": {
        "ru": "привод сообщает о неисправности (бит 2 регистра STATUS)",
        "en": "the drive reports a fault (STATUS bit 2)",
    },
    "driver.fifo_overflow": {
        "ru": "очередь событий переполнена (бит 3 регистра STATUS): срабатывания компаратора потеряны",
        "en": "the event FIFO overflowed (STATUS bit 3): comparator trips were lost",
    },
    # the operator's words in a record said again (`render`)
    "said.operator": {"ru": "«{words}» (слова оператора)", "en": "“{words}” (the operator's words)"},
    # a message in its own words (an unexpected exception's) said in the other language (`render`)
    "said.untranslated": {"ru": "«{words}» (сообщение без перевода)", "en": "“{words}” (the message untranslated)"},
    # an instrument's identity as a protocol shows it (`identity`)
    "identity.manual": {"ru": "ручное средство: {kind}", "en": "manual: {kind}"},
    "identity.simulator": {"ru": "симулятор: {kind}", "en": "simulator: {kind}"},
    "identity.serial": {"ru": ", зав. № {serial}", "en": ", s/n {serial}"},
    # the terminal's view of a run (app.cli.progress)
    "terminal.series": {
        "ru": "    серия {direction}: {travel} из {target}, ε = {angle}, срабатываний: {trips}{left}",
        "en": "    series {direction}: {travel} of {target}, ε = {angle}, {trips} trips{left}",
    },
    "terminal.series_left": {"ru": ", осталось {seconds}", "en": ", {seconds} to go"},
    "terminal.finished": {"ru": "прогон {run_id}: {status}", "en": "run {run_id}: {status}"},
    # what `npo run` and `npo resume` say before and after the run (app.cli.run), in the run's language
    "terminal.started": {
        "ru": "прогон {run_id} начат: {procedure} {version}, прибор {device}",
        "en": "run {run_id} started: {procedure} {version} on device {device}",
    },
    "terminal.resumed": {
        "ru": "прогон {run_id} возобновлён: {procedure} {version}",
        "en": "run {run_id} resumed: {procedure} {version}",
    },
    "terminal.summary": {
        "ru": "прогон {run_id} ({procedure} {version}, прибор {device}): {status}",
        "en": "run {run_id} ({procedure} {version}, device {device}): {status}",
    },
    "terminal.steps": {"ru": "  шаги ({counts})", "en": "  steps ({counts})"},
    "terminal.not_passed": {"ru": "  не пройдены: {paths}", "en": "  not passed: {paths}"},
    "terminal.results": {"ru": "  результаты: {db} ({command})", "en": "  results: {db} ({command})"},
    "terminal.on_server": {"ru": "  на сервере {server}: прогон {run}", "en": "  on the server {server}: run {run}"},
    "terminal.protocol_of_journal": {
        "ru": "  протокол: {command} (выпускается с сервера, когда на нём весь прогон, иначе предварительный по журналу)",
        "en": "  its protocol: {command} (issued from the server once it holds the run, else provisional from the journal)",
    },
    "terminal.held": {
        "ru": "  ещё не на сервере {server}: хранится в журнале ({command})",
        "en": "  not yet on the server {server}: held in the journal ({command})",
    },
    # the demo's summary (app.cli.demo)
    # what the demo and npo report issued (app.reports.issuing)
    "issued.what": {
        "ru": "{path}: {designation} ({protocol_lang}, {format})",
        "en": "{path}: {designation} ({protocol_lang}, {format})",
    },
    "issued.unchanged": {
        "ru": ", подлинник, выпущенный {issued} ({by}), без изменений",
        "en": ", the file of record issued {issued} by {by}, unchanged",
    },
    "issued.new": {"ru": " выпущен {issued} ({by})", "en": " issued {issued} by {by}"},
    "issued.amendment": {
        "ru": ", изменение взамен {replaces} (содержание изменилось)",
        "en": ", an amendment replacing {replaces} (the content changed)",
    },
    "issued.unsigned": {
        "ru": "; НЕ ПОДПИСАН: при выпуске ключ подписи не был задан (docs/protocols.md)",
        "en": "; UNSIGNED: no signing key was configured at its issue (docs/protocols.md)",
    },
    "issued.signed_cms": {
        "ru": "; подписан «{signer}» (откреплённая подпись CMS: {signature})",
        "en": "; signed by «{signer}» (detached CMS: {signature})",
    },
    "issued.signed_pades": {"ru": "; подписан «{signer}» (PAdES)", "en": "; signed by «{signer}» (PAdES)"},
    "issued.provisional": {
        "ru": "{path}: ПРЕДВАРИТЕЛЬНЫЙ протокол ({protocol_lang}, {format}) по журналу станции, без номера, не выпущен "
        "и не подписан: выпускается после синхронизации журнала с сервером лаборатории",
        "en": "{path}: a PROVISIONAL protocol ({protocol_lang}, {format}) from the station's journal, not numbered, "
        "neither issued nor signed: it is issued once the journal is synchronised with the lab's server",
    },
    # the demo's own lines (app.cli.demo)
    "demo.started": {
        "ru": "кампания, прогон {run}, на имитаторе: этапы 1, 2 и 3 для прибора {device} (начальное значение ГСЧ {seed})",
        "en": "campaign run {run} on the simulator: stages 1, 2 and 3 for device {device} (seed {seed})",
    },
    "demo.finished": {
        "ru": "кампания завершена за {seconds} с, итог: {status}; результаты в {database}",
        "en": "campaign finished in {seconds} s, status: {status}; results in {database}",
    },
    "demo.protocols": {"ru": "протоколы:", "en": "protocols:"},
    "summary.conditional": {
        "ru": "условно годен (в защитной полосе): {count} — {steps}; это не безусловное «пройден»",
        "en": "conditional pass (within the guard band): {count}, {steps}; not a plain pass",
    },
    "summary.operator": {"ru": "Имитатор оператора", "en": "Simulated operator"},
    "summary.run": {"ru": "прогон", "en": "run"},
    "summary.stage": {"ru": "этап", "en": "stage"},
    "summary.status": {"ru": "итог", "en": "status"},
    "summary.steps_passed": {"ru": "шагов пройдено", "en": "steps passed"},
    "summary.steps": {"ru": "{passed} из {total}", "en": "{passed} of {total}"},
    "summary.calibrated": {
        "ru": "откалибровано и подстроено датчиков: {sensors}",
        "en": "{sensors} sensors calibrated and trimmed",
    },
    "summary.largest": {"ru": "{what} {value} (допуск ±{tolerance})", "en": "{what} {value} (tolerance ±{tolerance})"},
    "summary.errors": {"ru": "наибольшие |значения|: {errors}", "en": "the largest |values|: {errors}"},
    "summary.checks": {
        "ru": "в допуске {passed} из {total} проверок",
        "en": "{passed} of {total} checks within their limits",
    },
}
"""Key → language → the text, with ``{name}`` for the values `text` fills in."""

DIGITS: dict[str, int] = {
    "deg": 4,
    "V": 5,
    "V/(m/s²)": 6,
    "(°/h)/V": 3,
    "deg/s": 2,
    "s": 3,
    "m": 1,
    "m/s²": 5,
    "arcmin": 2,
    "arcsec": 1,
    "turn": 0,
    "°C": 1,
    "kPa": 1,
    "%": 0,
    "": 4,
}
"""Decimals printed per unit, from the instruments' resolution: 0.0001° is 0.36″ (the gyrocompass reads to
10″, the verniers to 3′), 10 µV is the voltmeters' last useful digit on the 10 V range, a scale factor
to 10 µV per m/s², a rate-sensor scale to 0.001 (°/h)/V, a speed to 0.01 °/s, a time to the millisecond; the
room's air as its thermometer (0.1 °C), barometer (0.1 kPa) and hygrometer (1 %) show it."""


_ALIASES = {"°": "deg", "′": "arcmin", "″": "arcsec"}
"""The symbols a driver's question gives for the units of `DIGITS`."""


def _check_complete() -> None:
    """Both languages of every table, with the same keys and the same ``{values}``: checked at import,
    so a text missing in one language is a failure at start-up, not a hole in a prompt."""
    for kind, table in TERMS.items():
        if set(table) != set(LANGS) or set(table["ru"]) != set(table["en"]):
            raise AssertionError(
                f"the terms '{kind}' differ between ru and en: {sorted(set(table['ru']) ^ set(table['en']))}"
            )
    check_catalogue(TEXTS, "the text")


def check_catalogue(texts: Mapping[str, Mapping[str, str]], what: str) -> None:
    """Every text of ``texts`` in both languages with the same ``{values}``; ``what`` names the catalogue
    in the error (the console's has its own)."""
    for key, variants in texts.items():
        if set(variants) != set(LANGS):
            raise AssertionError(f"{what} '{key}' is not in both languages")
        fields = [{name for _, name, _, _ in string.Formatter().parse(variants[lang]) if name} for lang in LANGS]
        if fields[0] != fields[1]:
            raise AssertionError(f"{what} '{key}' has different values in ru and en: {sorted(fields[0] ^ fields[1])}")


_check_complete()


def language(lang: str | None) -> Lang:
    """``lang`` if it is one of the two, else the default (Russian)."""
    return "en" if lang == "en" else "ru" if lang == "ru" else DEFAULT_LANG


def text(key: str, lang: str, **values: object) -> str:
    """The text ``key`` in ``lang`` with ``values`` filled in."""
    return TEXTS[key][language(lang)].format(**values)


def term(kind: str, key: str | None, lang: str) -> str:
    """The word for ``key`` of a closed vocabulary; the key itself where the vocabulary lacks it (a
    custom procedure's unit, say), a dash for none."""
    if key is None:
        return "—"
    return TERMS[kind][language(lang)].get(key, key)


def terms(kind: str, lang: str) -> Mapping[str, str]:
    return TERMS[kind][language(lang)]


def decimal(value: float, digits: int, lang: str) -> str:
    """``value`` with ``digits`` decimals, a decimal comma in Russian, never ``-0``."""
    shown = f"{value:.{digits}f}"
    if shown.startswith("-") and float(shown) == 0.0:
        shown = shown[1:]
    return shown.replace(".", ",") if language(lang) == "ru" else shown


Said = dict[str, Any]
"""What a recorded note or log entry says, so that it can be said again in either language: a
catalogue text (``{"key": …, "values": {…}}``, a value itself a `Said` or plain), a closed vocabulary's
word (``{"term": [kind, key]}``), a number with its unit (``{"quantity": [value, unit]}``), a number
inside a message to fixed decimals or significant digits (``{"decimal": [value, digits]}``,
``{"significant": [value, digits]}``: a decimal comma in Russian), the operator's words as typed (``{"operator": …}``), or a message
in its own words (``{"verbatim": …}``: an instrument's error, say); a list of them is said one after
another, joined by "; "."""


def said(key: str, **values: object) -> Said:
    return {"key": key, "values": values}


def said_term(kind: str, key: str) -> Said:
    return {"term": [kind, key]}


def said_quantity(value: float, unit: str) -> Said:
    return {"quantity": [value, unit]}


def said_decimal(value: float, digits: int) -> Said:
    """``value`` with ``digits`` decimals in the language it is said in (`decimal`)."""
    return {"decimal": [value, digits]}


def said_significant(value: float, digits: int = 6) -> Said:
    """``value`` to ``digits`` significant digits in the language it is said in (`significant`); six, as
    ``{:g}`` gives them, unless told."""
    return {"significant": [value, digits]}


def operator_words(words: str) -> Said:
    return {"operator": words}


def verbatim(message: str, lang: str | None = None) -> Said:
    """A message in its own words; ``lang``, the language it is in (an unexpected exception's English),
    has `render` mark it where it is said in the other."""
    return {"verbatim": message, "lang": lang} if lang else {"verbatim": message}


def render(what: Said | list[Said], lang: str, *, marked: bool = False) -> str:
    """``what`` in ``lang``; ``marked`` quotes the operator's words and says whose they are (a
    protocol's reader must tell them from the program's)."""
    if isinstance(what, list):
        return "; ".join(render(part, lang, marked=marked) for part in what)
    if "operator" in what:
        return text("said.operator", lang, words=what["operator"]) if marked else str(what["operator"])
    if "verbatim" in what:
        own = what.get("lang")
        if marked and own and language(own) != language(lang):
            return text("said.untranslated", lang, words=what["verbatim"])
        return str(what["verbatim"])
    if "term" in what:
        return term(what["term"][0], what["term"][1], lang)
    if "quantity" in what:
        return quantity(what["quantity"][0], what["quantity"][1], lang)
    if "decimal" in what:
        return decimal(float(what["decimal"][0]), int(what["decimal"][1]), lang)
    if "significant" in what:
        return significant(float(what["significant"][0]), int(what["significant"][1]), lang)
    values = {
        name: render(value, lang, marked=marked) if isinstance(value, (dict, list)) else value
        for name, value in what["values"].items()
    }
    return text(what["key"], lang, **values)


def said_in(what: Said | list[Said], lang: str) -> tuple[str, str]:
    """``what`` in the run's language and as it is recorded beside that text (`recorded`)."""
    return render(what, lang), recorded(what)


def recorded(what: Said | list[Said]) -> str:
    """``what`` as the results database keeps it beside the text (`rendered` reads it back)."""
    return json.dumps(what, ensure_ascii=False, sort_keys=True)


def rendered(stored_text: str, stored_said: str | None, lang: str) -> str:
    """A recorded note or log entry in ``lang``, the operator's words marked; as stored where it
    was recorded without its catalogue form (before schema 10), or with one this catalogue no longer
    has."""
    if not stored_said:
        return stored_text
    try:
        return render(json.loads(stored_said), lang, marked=True)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError):
        return stored_text


_OWN_IDENTITY = re.compile(r"(manual|simulator): (.+?)(?:, s/n (.+))?")
"""The identity our hand-read instruments and the simulator's stand-ins give (`drivers.manual`)."""
_SIMULATED_DEVICE = re.compile(r"(NPO-SIM) (.+) (v\d+)")
"""The simulated Modbus modules' device identification: vendor, product, revision."""


def identity(stored: str, lang: str) -> str:
    """An instrument's stored identity in ``lang``: the descriptive words of our own instruments'
    and the simulator's identities translated (model names and serial numbers as they are); an
    instrument's own reply (``*IDN?``, a module's identification) as it gave it."""
    own = _OWN_IDENTITY.fullmatch(stored)
    if own and own[2] in TERMS["instrument_kind"]["en"]:
        serial = text("identity.serial", lang, serial=own[3]) if own[3] else ""
        return text(f"identity.{own[1]}", lang, kind=term("instrument_kind", own[2], lang)) + serial
    simulated = _SIMULATED_DEVICE.fullmatch(stored)
    if simulated and simulated[2] in TERMS["instrument_kind"]["en"]:
        return f"{simulated[1]} {term('instrument_kind', simulated[2], lang)} {simulated[3]}"
    return stored


def significant(value: float, digits: int, lang: str) -> str:
    """``value`` to ``digits`` significant digits (an operator's answer, whatever its size), a decimal
    comma in Russian."""
    shown = f"{value:.{digits}g}"
    return shown.replace(".", ",") if language(lang) == "ru" else shown


def number(value: float | int | None, unit: str, lang: str) -> str:
    """A value as every display prints it: the decimals of its unit (`DIGITS`), a dash for none."""
    if value is None:
        return "—"
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return decimal(float(value), DIGITS.get(_ALIASES.get(unit, unit), 4), lang)


def quantity(value: float | int | None, unit: str, lang: str, space: str = " ") -> str:
    """A value with its unit, joined by ``space`` (a page gives a no-break space, so a unit never
    wraps onto a line of its own); the degree and its minutes and seconds follow the number closely."""
    shown = number(value, unit, lang)
    symbol = term("unit", unit, lang)
    if not symbol or value is None:
        return shown
    return f"{shown}{symbol}" if symbol in ("°", "′", "″") else f"{shown}{space}{symbol}"


UNIT_SUFFIXES = (("_dps", "deg/s"), ("_deg", "deg"), ("_s", "s"), ("_v", "V"), ("_ms2", "m/s²"), ("_m", "m"))
"""A name's unit from its ending, as the project names numbers (`speed_dps`, `noise_v`)."""


def unit_of(name: str) -> str:
    return next((unit for suffix, unit in UNIT_SUFFIXES if name.endswith(suffix)), "")


def binding(name: str, value: object, lang: str) -> str:
    """A loop's variable as the operator reads it: ``скорость = 3,00 °/с``, ``Ψ = 90°``."""
    shown = quantity(value, unit_of(name), lang) if isinstance(value, (int, float)) else str(value)
    return f"{term('variable', name, lang)} = {shown}"


def limits(low: float | None, high: float | None, unit: str, lang: str) -> str:
    """``low … high unit``, an open side as ≥ or ≤; empty without limits."""
    if low is None and high is None:
        return ""
    if low is None:
        return f"≤ {quantity(high, unit, lang)}"
    if high is None:
        return f"≥ {quantity(low, unit, lang)}"
    return f"{number(low, unit, lang)} … {quantity(high, unit, lang)}"
