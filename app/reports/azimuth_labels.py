"""The protocol's words for stage 2 over the dividing head's azimuths (issue 12, section 7), in Russian and
English, merged into `app.reports.labels` (which checks that both languages have the same keys)."""

from __future__ import annotations

MARKUP = frozenset({"axis_tilt_line", "separation_note"})
"""Those of its labels that carry a subscript."""

LABELS: dict[str, dict[str, str]] = {
    "ru": {
        "azimuths": "По установкам делительной головки",
        "azimuths_intro": (
            "Серии повторены при {n} установках делительной головки; при каждой зеркало платформы визировано "
            "гирокомпасом заново"
        ),
        "azimuth_no": "Установка",
        "azimuth_no_short": "Уст.",
        "head_setting": "Угол головки α",
        "std_series": "СКО по сериям",
        "turning_part": "Поворотная часть",
        "residual": "Остаток",
        "mean_over_azimuths": "Среднее по установкам",
        "constant_part": "Постоянная часть (методическая погрешность и постоянные смещения)",
        "turning_line": (
            "Часть, поворачивающаяся с азимутом, a·cos Ψ + b·sin Ψ: a = {a}°, b = {b}°, амплитуда {amplitude}°, "
            "наибольшая при Ψ = {peak}°"
        ),
        "axis_tilt_line": (
            "Ей соответствует наклон оси вращения платформы в приборе a<sub>X</sub> = {x}° (к оси X), a<sub>Y</sub> = {y}° "
            "(к оси Y): {magnitude}° в направлении {direction}° от X к Y"
        ),
        "stage2_flat": (
            "Прогон записан по методике этапа 2 до повторения серий при нескольких установках делительной "
            "головки (одно визирование, головка не поворачивалась): постоянная и поворачивающаяся с азимутом "
            "части погрешности не разделяются, даны серии и их условия"
        ),
        "separation_missing": "Различных установок меньше трёх: поворачивающаяся часть не определяется, дано только среднее",
        "separation_note": (
            "Погрешность каждой установки приближена первой гармоникой e(Ψ) = c + a·cos Ψ + b·sin Ψ по опорному азимуту Ψ "
            "прибора при этой установке (МНК с весами 1/u²). Постоянная часть c — методическая погрешность, общая для "
            "всех азимутов, и смещения, которые не поворачиваются с прибором: ошибка принятого смещения зеркала δ_m "
            "(входит в c с обратным знаком), остаточный наклон шпинделя от вертикали, смещение оси ДУС от нуля отсчёта "
            "угла платформы, систематическая погрешность гирокомпаса; повороты головки их между собой не разделяют. "
            "Часть a·cos Ψ + b·sin Ψ даёт наклон оси вращения платформы в приборе: a = −tg φ0·a<sub>Y</sub>, b = −tg φ0·a<sub>X</sub>. "
            "± — расширенная неопределённость U (k = t<sub>p</sub>(ν<sub>эфф</sub>)); амплитуда, не превышающая неопределённостей a и b, "
            "наклона не доказывает"
        ),
    },
    "en": {
        "azimuths": "Per setting of the dividing head",
        "azimuths_intro": (
            "The series are repeated at {n} settings of the dividing head; at each the gyrocompass sights the "
            "platform's mirror anew"
        ),
        "azimuth_no": "Setting",
        "azimuth_no_short": "Set.",
        "head_setting": "Head angle α",
        "std_series": "Std over series",
        "turning_part": "Turning part",
        "residual": "Residual",
        "mean_over_azimuths": "Mean over the settings",
        "constant_part": "The part that stays (the method's error and the constant biases)",
        "turning_line": (
            "The part that turns with the azimuth, a·cos Ψ + b·sin Ψ: a = {a}°, b = {b}°, amplitude {amplitude}°, "
            "largest at Ψ = {peak}°"
        ),
        "axis_tilt_line": (
            "It implies a tilt of the platform's rotation axis in the device a<sub>X</sub> = {x}° (toward X), a<sub>Y</sub> = {y}° "
            "(toward Y): {magnitude}° toward {direction}° from X to Y"
        ),
        "stage2_flat": (
            "The run was recorded with stage 2's procedure of before the series were repeated at several settings "
            "of the dividing head (one sighting, the head not turned): the part of the error that stays and the "
            "part that turns with the azimuth cannot be separated; the series and their conditions are given"
        ),
        "separation_missing": (
            "Fewer than three distinct settings: the part that turns is not determined; only the mean is given"
        ),
        "separation_note": (
            "The error at each setting is fitted with its first harmonic e(Ψ) = c + a·cos Ψ + b·sin Ψ in the device's "
            "reference azimuth Ψ at that setting (least squares, weights 1/u²). The part that stays, c, is the "
            "method's error common to every azimuth and the biases that do not turn with the device: an error of "
            "the stated mirror offset δ_m (it enters c with the opposite sign), the spindle's residual tilt from the "
            "vertical, an offset of the rate sensor (ДУС) axis from the platform angle's zero, a systematic error of "
            "the gyrocompass; turning the head does not tell them apart. The part a·cos Ψ + b·sin Ψ gives the tilt "
            "of the platform's rotation axis in the device: a = −tan φ0·a<sub>Y</sub>, b = −tan φ0·a<sub>X</sub>. ± is the expanded "
            "uncertainty U (k = t<sub>p</sub>(ν<sub>eff</sub>)); an amplitude within the uncertainties of a and b is no evidence of a tilt"
        ),
    },
}

TERMS: dict[str, dict[str, dict[str, str]]] = {}
"""No words of a closed vocabulary of its own."""
