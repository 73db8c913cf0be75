"""The protocol's words for the metrology of issue 12 — the reference chain, the calibration chain,
the complete budgets and the decision rules — in Russian and English, merged into `app.reports.labels`
(which checks that both languages have the same keys)."""

from __future__ import annotations

LABELS: dict[str, dict[str, str]] = {
    "ru": {
        "sighting": (
            "отсчёт по зеркалу платформы A = {reading}°, угол платформы при визировании ε = {platform}°, "
            "смещение зеркала δ_m = {offset}°: Ψ = A − ε − δ_m"
        ),
        "calibration_used": (
            "Напряжения акселерометров переведены по калибровке этапа 1 этого прибора: прогон {run} от {date}"
        ),
        "calibration_values": "масштаб K_a и нуль: X — {scale_x} В/(м/с²), {zero_x} В; Y — {scale_y} В/(м/с²), {zero_y} В",
        "calibration_nominal": ("У прибора нет калибровки этапа 1: напряжения переведены по номинальному K_a без нуля"),
        "calibration_override": "Отступление: правила калибровки не соблюдены по решению оператора, причина: «{reason}»",
    },
    "en": {
        "sighting": (
            "mirror on the platform read at A = {reading}°, platform angle at the sighting ε = {platform}°, "
            "mirror offset δ_m = {offset}°: Ψ = A − ε − δ_m"
        ),
        "calibration_used": (
            "The accelerometers' voltages converted with this device's stage-1 calibration: run {run} of {date}"
        ),
        "calibration_values": "scale K_a and zero: X {scale_x} V/(m/s²), {zero_x} V; Y {scale_y} V/(m/s²), {zero_y} V",
        "calibration_nominal": (
            "The device has no stage-1 calibration: the voltages converted with the nominal K_a and no zero"
        ),
        "calibration_override": "Deviation: the calibration rules were overridden by the operator, reason: “{reason}”",
    },
}

TERMS: dict[str, dict[str, dict[str, str]]] = {}
