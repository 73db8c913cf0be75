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
        "psi_u_note": (
            "U погрешности Ψ — по линейному бюджету через коэффициенты чувствительности решения (GUM); в каждом "
            "положении он проверен методом Монте-Карло ({trials} испытаний, JCGM 101, разд. 8: концы интервалов "
            "сравнены с допуском по {digits} значащей цифре u): подтверждён в {validated} из {total} положений; "
            "в остальных (отмечены «МК») U — по методу Монте-Карло (большая из полуширин его интервала 95,45 %)."
        ),
        "eps_n_pooled_note": (
            "Составляющая εN по типу A — модель шума σ/(A·√(4n)): шум срабатываний компаратора объединён "
            "по сериям прогона до серии положения включительно (всего {series} серий, ν = {dof}), как его "
            "мог объединить прогон, вынося решение; A — амплитуда ДУС каждой серии."
        ),
        "verdict_u_note": (
            "Решения вынесены во время прогона с напечатанным здесь U: линейного бюджета (GUM), а где метод "
            "Монте-Карло с ним не согласился (отмечены «МК») — Монте-Карло; прогон вычислял оба так же, как протокол."
        ),
        "stage2_budget_note": (
            "Каждая серия оценена во время прогона с напечатанным U: составляющая εN — гармоническая "
            "аппроксимация серии, или шум срабатываний компаратора, объединённый по уже выполненным сериям "
            "того же условия (при всех установках головки), или разброс пар самой серии; какая — в строке бюджета."
        ),
        "mc_short": "МК",
        "mc_title": "Проверка методом Монте-Карло (JCGM 101, разд. 8)",
        "mc_trials": "Число испытаний, начальное число генератора",
        "mc_u": "Стандартное отклонение испытаний",
        "mc_interval": "Вероятностно-симметричный интервал 95,45 % относительно оценки",
        "gum_interval": "Интервал GUM y ± U относительно оценки",
        "mc_differences": "Расхождения концов d<sub>н</sub>, d<sub>в</sub>",
        "mc_tolerance": "Числовой допуск δ (по {digits} значащей цифре u<sub>c</sub>)",
        "mc_validated": "линейный бюджет подтверждён: U по GUM",
        "mc_not_validated": "линейный бюджет не подтверждён: U по методу Монте-Карло",
        "mc_outcome": "Итог",
        "mc_unavailable": "Монте-Карло невозможен: часть испытаний выходит за область решения; U по GUM",
        "k_stage1": "k = t<sub>p</sub>(ν), ν = n − 1 отсчётов вольтметра",
        "k_stage1_infinite": "где число отсчётов не записано, ν принято бесконечным и k = 2",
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
        "psi_u_note": (
            "U of the error of Ψ: the linear budget through the solver's sensitivity coefficients (GUM), checked "
            "at every position against a Monte Carlo of {trials} trials (JCGM 101 §8: the ends of the intervals "
            "compared to the tolerance of {digits} significant digit of u): validated at {validated} of {total} "
            "positions; at the others (marked MC) U is the Monte Carlo's (the larger half-width of its 95.45 % "
            "interval)."
        ),
        "eps_n_pooled_note": (
            "The εN type-A term is the noise model σ/(A·√(4n)): the comparator's trip noise pooled over the "
            "run's series up to the position's own (of {series} series in all, ν = {dof}), as the run could "
            "pool it when it judged the position; A the rate sensor (ДУС) amplitude of each series."
        ),
        "verdict_u_note": (
            "The verdicts were made during the run with the U printed here: the linear budget's (GUM), or where "
            "the Monte Carlo disagreed with it (marked MC) the Monte Carlo's; the run evaluated both as the protocol does."
        ),
        "stage2_budget_note": (
            "Each series was judged during the run with the U printed: its εN term is the series' harmonic fit, "
            "or the comparator's trip noise pooled over the series of its condition run before it (at every "
            "setting of the head), or the dispersion of its own pairs; its budget row says which."
        ),
        "mc_short": "MC",
        "mc_title": "Monte Carlo check (JCGM 101 §8)",
        "mc_trials": "Trials, generator seed",
        "mc_u": "Standard deviation of the trials",
        "mc_interval": "Probabilistically symmetric 95.45 % interval about the estimate",
        "gum_interval": "The GUM's interval y ± U about the estimate",
        "mc_differences": "Differences of the ends d<sub>low</sub>, d<sub>high</sub>",
        "mc_tolerance": "Numerical tolerance δ (from {digits} significant digit of u<sub>c</sub>)",
        "mc_validated": "the linear budget is validated: U from the GUM",
        "mc_not_validated": "the linear budget is not validated: U from the Monte Carlo",
        "mc_outcome": "Outcome",
        "mc_unavailable": "no Monte Carlo: some trials fall outside the solver's domain; U from the GUM",
        "k_stage1": "k = t<sub>p</sub>(ν), ν = n − 1 of the voltmeter readings",
        "k_stage1_infinite": "where the number of readings is not recorded, ν is taken as infinite and k = 2",
    },
}

MARKUP = frozenset({"mc_differences", "mc_tolerance", "k_stage1"})
"""Its labels that carry markup (a subscript)."""

TERMS: dict[str, dict[str, dict[str, str]]] = {
    "contribution": {
        "ru": {
            "theta": "Θ вычисленный (суммарная u его составляющих)",
            "phi": "Φ вычисленный (суммарная u его составляющих)",
            "eps_n_harmonic": "εN: гармоническая аппроксимация серии",
            "eps_n_pooled": "εN: модель шума σ/(A·√(4n)), шум объединён по сериям",
            "eps_n_pairs": "εN: разброс пар серии",
            "lat": "Широта φ0",
            "verticality_xz": "Наклон, не видимый акселерометрами (плоскость XZ)",
            "verticality_yz": "Наклон, не видимый акселерометрами (плоскость YZ)",
            "axis_tilt_x": "Наклон оси вращения платформы к X",
            "axis_tilt_y": "Наклон оси вращения платформы к Y",
            "zero_x": "Нуль акселерометра X (этап 1)",
            "zero_y": "Нуль акселерометра Y (этап 1)",
            "scale_x": "Масштаб K_a акселерометра X (этап 1)",
            "scale_y": "Масштаб K_a акселерометра Y (этап 1)",
        },
        "en": {
            "theta": "Θ as computed (combined u of its inputs)",
            "phi": "Φ as computed (combined u of its inputs)",
            "eps_n_harmonic": "εN: the series' harmonic fit",
            "eps_n_pooled": "εN: noise model σ/(A·√(4n)), noise pooled over the series",
            "eps_n_pairs": "εN: dispersion of the series' pairs",
            "lat": "Latitude φ0",
            "verticality_xz": "Tilt the accelerometers do not see (XZ plane)",
            "verticality_yz": "Tilt the accelerometers do not see (YZ plane)",
            "axis_tilt_x": "Tilt of the platform's rotation axis toward X",
            "axis_tilt_y": "Tilt of the platform's rotation axis toward Y",
            "zero_x": "Zero of accelerometer X (stage 1)",
            "zero_y": "Zero of accelerometer Y (stage 1)",
            "scale_x": "Scale K_a of accelerometer X (stage 1)",
            "scale_y": "Scale K_a of accelerometer Y (stage 1)",
        },
    }
}
