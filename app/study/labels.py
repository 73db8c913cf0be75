"""The words of the study's plots and protocol section, in Russian and English."""

from __future__ import annotations

from typing import Literal

Lang = Literal["ru", "en"]
LANGS: tuple[Lang, ...] = ("ru", "en")
ARCSEC_PER_DEG = 3600.0

_TEXT: dict[str, dict[Lang, str]] = {
    "title": {"ru": "Исследование точности определения εN", "en": "Accuracy study of εN"},
    "comparator": {"ru": "компаратор", "en": "comparator"},
    "harmonic": {"ru": "гармонический МНК", "en": "harmonic fit"},
    "expected": {"ru": "ожидаемый разброс σ/(A·√4n)", "en": "expected spread σ/(A·√4n)"},
    "crb": {"ru": "граница Крамера–Рао", "en": "Cramér–Rao bound"},
    "predicted": {"ru": "расчёт", "en": "predicted"},
    "std": {"ru": "СКО ошибки εN, ″", "en": "std of the εN error, ″"},
    "rms": {"ru": "СКО от истины εN, ″", "en": "rms εN error, ″"},
    "error": {"ru": "ошибка εN, ″", "en": "εN error, ″"},
    "efficiency": {"ru": "эффективность", "en": "efficiency"},
    "noise_mv": {"ru": "шум ДУС σ, мВ", "en": "rate sensor (ДУС) noise σ, mV"},
    "ratio_r": {"ru": "r = наклон шума / наклон сигнала", "en": "r = noise slope / signal slope"},
    "series_min": {"ru": "длительность серии, мин", "en": "series time, min"},
    "regime": {"ru": "r ≤ 0,2", "en": "r ≤ 0.2"},
    "zero_v": {"ru": "смещение нуля, В", "en": "zero offset, V"},
    "delay_s": {"ru": "запаздывание, с", "en": "delay, s"},
    "noise_v": {"ru": "шум, мВ", "en": "noise, mV"},
    "hysteresis_v": {"ru": "гистерезис, В", "en": "hysteresis, V"},
    "speed_dps": {"ru": "скорость, °/с", "en": "speed, °/s"},
    "turns": {"ru": "число оборотов n", "en": "turns n"},
    "axis_tilt_deg": {"ru": "наклон оси вращения α, °", "en": "rotation axis tilt α, °"},
    "rev_speed_ratio": {"ru": "отношение скоростей ω_обр/ω_пр", "en": "speed ratio ω_rev/ω_fwd"},
    "drift_v_per_s": {"ru": "дрейф нуля, мВ/с", "en": "zero drift, mV/s"},
    "speed_sweep": {"ru": "по скорости", "en": "speed sweep"},
    "turns_sweep": {"ru": "по числу оборотов", "en": "turns sweep"},
    "plot_noise": {"ru": "Разброс εN в зависимости от шума", "en": "Spread of εN against the noise"},
    "plot_factors": {
        "ru": "Ошибка εN по факторам (остальные — номинал)",
        "en": "εN error by factor (the others nominal)",
    },
    "plot_time": {"ru": "Точность и длительность серии", "en": "Accuracy against series time"},
    "plot_systematics": {
        "ru": "Систематические ошибки, не компенсируемые реверсом",
        "en": "Systematic errors the reversal does not cancel",
    },
    "condition": {"ru": "условие", "en": "condition"},
    "series_s": {"ru": "T, с", "en": "T, s"},
    "bias": {"ru": "смещ.", "en": "bias"},
    "std_short": {"ru": "СКО", "en": "std"},
    "rms_short": {"ru": "СКВ", "en": "rms"},
    "reference": {"ru": "предел", "en": "limit"},
    "failures": {"ru": "отказы", "en": "failed"},
    "defect": {"ru": "дефект", "en": "defect"},
    "value": {"ru": "значение", "en": "value"},
    "measured": {"ru": "измерено", "en": "measured"},
    "nominal": {"ru": "номинал", "en": "nominal"},
    "rotation_min": {"ru": "время вращения, мин", "en": "rotation time, min"},
    "u_eps_n": {"ru": "СКО εN, ″", "en": "u(εN), ″"},
    "plot_transports": {
        "ru": "Через транспорты стенда, отсчёты по углу: точность и время вращения",
        "en": "Through the bench's transports, angle-triggered: accuracy against rotation time",
    },
    "memory_512": {"ru": "память 512 (34401A)", "en": "memory 512 (34401A)"},
    "memory": {"ru": "память", "en": "memory"},
    "measured_at": {"ru": "измерено", "en": "measured"},
    "target": {"ru": "цель", "en": "target"},
}


def text(key: str, lang: Lang) -> str:
    return _TEXT[key][lang]


def number(value: float, lang: Lang, digits: int = 3) -> str:
    """``value`` to ``digits`` significant figures, with the decimal comma in Russian."""
    formatted = f"{value:.{digits}g}"
    return formatted.replace(".", ",") if lang == "ru" else formatted
