"""Every word a protocol prints, in Russian and English: the templates hold no language of their own.

The words a protocol shares with the console and the terminal (sensors, quantities, units,
instruments, states, the log's kinds) are the catalogue's (`drivers.texts`); the labels here are the
protocol's own. Both languages have the same keys (checked at import), so a label missing in one
language is a failure at start-up, not a hole in a signed document.
"""

from __future__ import annotations

from collections.abc import Mapping

from markupsafe import Markup

from app.reports import azimuth_labels, decision_labels, metrology_labels
from drivers import texts
from drivers.texts import LANGS

_LABELS: dict[str, dict[str, str]] = {
    "ru": {
        "doc_title": "Протокол испытаний",
        "protocol_no": "Протокол №",
        "page": "стр.",
        "of": "из",
        "subject": "Испытания макета наземного прибора ориентации",
        "general": "Общие сведения",
        "laboratory": "Лаборатория, место испытаний",
        "latitude": "Широта места φ0",
        "height": "Высота над уровнем моря",
        "gravity": "Ускорение силы тяжести g",
        "gravity_how": "Как получено g",
        "device": "Объект испытаний",
        "device_type": "Тип",
        "device_serial": "Заводской номер",
        "test_dates": "Даты испытаний",
        "issue_date": "Дата выпуска протокола",
        "operator": "Испытания провёл",
        "software": "Программное обеспечение",
        "software_tests": "при испытаниях",
        "software_report": "при выпуске протокола",
        "method": "Методика испытаний",
        "stage": "Этап",
        "procedure": "Процедура",
        "version": "Версия",
        "run": "Прогон",
        "status": "Состояние",
        "started": "Начало",
        "finished": "Окончание",
        "parameters": "Параметры",
        "instruments": "Средства измерений и оборудование",
        "instrument": "Средство",
        "driver": "Драйвер",
        "identity": "Идентификация",
        "serial": "Зав. №",
        "calibration_due": "Поверка действительна до",
        "overdue": "ПРОСРОЧЕНА",
        "not_stated": "не указано",
        "results": "Результаты испытаний",
        "stage1": "Калибровка акселерометров и ДУС",
        "stage2": "Серии вращений и угол εN",
        "stage3": "Углы Эйлера–Крылова на стенде КПА-5",
        "other_stage": "Результаты проверок",
        "sensor": "Датчик",
        "quantity": "Величина",
        "unit": "Ед.",
        "before_trim": "До подстройки",
        "after_trim": "После подстройки",
        "trim": "Подстройка",
        "trim_reading": "Отсчёт: начальный → конечный",
        "limits": "Допуск",
        "tries": "Подстроек",
        "verdict": "Заключение",
        "previous": "Предыдущая калибровка",
        "change": "Изменение",
        "drift": "Уход до подстройки",
        "drift_limit": "Допустимый уход",
        "drift_exceeded": "превышен допустимый уход",
        "no_previous": "более ранних калибровок этого прибора в базе нет",
        "trend_title": "Калибровки этого прибора",
        "trend_after": "после подстройки, ± U (k = tₚ(ν))",
        "trend_before": "до подстройки",
        "trend_exceeded": "уход больше допустимого",
        "series": "Серия",
        "speed": "Скор.",
        "delay": "Запазд.",
        "noise": "Шум",
        "repeat": "Повт.",
        "eps_n": "εN",
        "pair_std": "СКО по парам",
        "pairs": "Пар",
        "sampling_triggered": (
            "Отсчёты ДУС для гармонического МНК взяты вольтметром по импульсам платформы при каждом угле, "
            "кратном шагу {step}° (по углу), и сопоставлены углам по порядку, без часов ЭВМ"
        ),
        "sampling_clock": "Отсчёты ДУС для гармонического МНК сопоставлены углам платформы по часам ЭВМ",
        "sampling_none": "εN — по отсчётам компаратора; сигнал ДУС вольтметром не измерялся",
        "estimates": "εN двумя методами",
        "estimate_reported": "В протокол",
        "estimate_comparator": "компаратор",
        "estimate_harmonic": "гармонический МНК",
        "readings_n": "Отсчётов",
        "difference": "Разность (МНК − компаратор)",
        "agreement": "|Δ| / u",
        "estimates_note": (
            "± — стандартная неопределённость (k = 1). При отсчётах по импульсам платформы в протокол идёт оценка "
            "с меньшей неопределённостью, при отсчётах по часам ЭВМ — оценка компаратора; другая — независимая "
            "проверка: их разность сравнивается с совместной неопределённостью "
            "√(u₁² + u₂²); |Δ| / u не более 2 — оценки согласуются"
        ),
        "series_number": "Номер серии",
        "azimuth": "Ψ",
        "reference": "Ψ гирокомпаса",
        "reference_line": "Опорный азимут оси X по гирокомпасу 1Г17",
        "mirror_reading": "отсчёт по зеркалу",
        "verticality": "Отклонение оси от вертикали",
        "ambient_title": "Условия испытаний (воздух в лаборатории в начале каждого прогона)",
        "air_temperature": "Температура воздуха",
        "air_pressure": "Атмосферное давление",
        "air_humidity": "Относительная влажность",
        "spindle_verticality": "Отклонение шпинделя от вертикали по квадранту в плоскостях прибора",
        "verticality_when": "в начале / перед калибровкой ДУС",
        "initial_azimuth": "Начальный азимут оси X по гирокомпасу 1Г17",
        "head_at_sighting": "отсчёт делительной головки при визировании",
        "head_settings": "Отсчёты делительной головки, вычисленные по нему (Восток–Запад / меридиан)",
        "error": "Погрешность",
        "error_short": "Δ",
        "expanded_u": "U (k = t<sub>p</sub>(ν<sub>эфф</sub>), p = 95,45 %)",
        "conditions": "По условиям опыта",
        "mean_error": "Средняя погрешность",
        "std_repeats": "СКО по повторениям",
        "worst_error": "Наибольшая погрешность",
        "n_series": "Серий",
        "position": "Пол.",
        "set": "Установлено на стенде",
        "computed": "Вычислено",
        "errors": "Погрешности",
        "angle": "Угол",
        "n_positions": "Положений",
        "mean": "Среднее",
        "rms": "СКП",
        "worst": "Наибольшая",
        "tolerance": "Допуск",
        "passed_of": "В допуске",
        "summary_verdict": "Итоговое заключение по этапу",
        "plot_series": "Погрешность азимута каждой серии относительно гирокомпаса, ± U (k = 2)",
        "plot_series_axis": "ΔΨ = Ψ − Ψ гирокомпаса, ′",
        "plot_reference": "азимут по гирокомпасу",
        "plot_tolerance": "допуск",
        "plot_conditions": "скорость, запаздывание, шум",
        "plot_errors": "Погрешности углов в зависимости от Ψ для каждой пары Θ, Φ",
        "plot_histogram": "Распределение погрешностей",
        "uncertainty": "Неопределённость измерений",
        "uncertainty_intro": (
            "Неопределённость оценена по Руководству ISO/IEC Guide 98-3 (GUM). Стандартные неопределённости "
            "по типу A получены из разброса наблюдений (серии εN, повторения, отсчёты вольтметров), по типу B — "
            "из паспортных пределов: нониусы стенда КПА-5 (равномерное распределение), заявленная точность "
            "гирокомпаса из файла стенда (равномерное или нормальное распределение — как её указывает свидетельство), "
            "погрешность вольтметров. Расширенная неопределённость U = k·u<sub>c</sub>, где k = t<sub>p</sub>(ν<sub>эфф</sub>) — коэффициент "
            "Стьюдента для вероятности охвата p = 95,45 % при эффективном числе степеней свободы ν<sub>эфф</sub> по формуле "
            "Уэлча–Саттеруэйта (GUM G.3, G.4), а не постоянное 2: так, при двух парах εN ν = 1 и k ≈ 14. "
            "Калибровки этапа 1 приведены с k = t<sub>p</sub>(ν), ν = n − 1 отсчётов вольтметра. Бюджет Ψ этапа 3 "
            "учитывает все входные величины с коэффициентами чувствительности решения (Θ и Φ — с остаточными "
            "погрешностями нуля и масштаба акселерометров по калибровке этапа 1) и проверен методом Монте-Карло "
            "(JCGM 101). "
            "Ниже — бюджеты для наибольшей U каждой величины; U в таблицах результатов получены по той же модели."
        ),
        "budget_of": "Бюджет неопределённости",
        "budget_for": "для",
        "contribution": "Составляющая",
        "type": "Тип",
        "distribution": "Распределение",
        "quoted": "Исходное значение",
        "divisor": "Делитель",
        "u_i": "u(xᵢ)",
        "c_i": "cᵢ",
        "u_contribution": "|cᵢ|·u(xᵢ)",
        "dof": "ν",
        "share": "Вклад, %",
        "combined_u": "Суммарная стандартная неопределённость u<sub>c</sub>",
        "dof_eff": "Эффективное число степеней свободы ν<sub>эфф</sub>",
        "coverage": "Коэффициент охвата k",
        "expanded": "Расширенная неопределённость U",
        "infinite": "∞",
        "deviations": "Отступления от методики, замечания",
        "no_deviations": "Отступлений от методики нет.",
        "step": "Шаг",
        "attempt": "Попытка",
        "state": "Состояние",
        "reason": "Причина, примечание",
        "followed": "Далее",
        "retried": "повторён",
        "operator_notes": "Примечания к пройденным шагам",
        "restarts": "Группы шагов, выполненные заново после прерывания",
        "restart_group": "Группа",
        "restart_interrupted": "Прервана на шаге",
        "restart_at": "Начата заново",
        "restart_superseded": "Попыток заменено",
        "run_log": "Журнал прогона",
        "time": "Время",
        "kind": "Вид",
        "message": "Сообщение",
        "conclusion": "Заключение",
        "stage_status": "Состояние прогона",
        "statement": (
            "Результаты испытаний относятся только к объекту, прошедшему испытания. Протокол не может быть "
            "частично воспроизведён без письменного разрешения лаборатории."
        ),
        "signatures": "Подписи",
        "performed_by": "Испытания провёл",
        "approved_by": "Утверждаю",
        "name_position": "должность, Ф. И. О.",
        "signature": "подпись",
        "date": "дата",
        "end_of_protocol": "Конец протокола №",
        "pass": "соответствует",
        "fail": "не соответствует",
        "incomplete": "не завершено",
        "pass_short": "соотв.",
        "fail_short": "не соотв.",
        "incomplete_short": "не зав.",
        "none": "—",
        "yes": "да",
        "no": "нет",
        "sha256": "SHA-256",
        "site_model_seed": "по формуле методики g = g0 + 0,0517·sin²φ0",
        "site_model_wgs84": "нормальная сила тяжести WGS-84 (формула Сомильяны) с поправкой на высоту",
        "site_model_given": "задано в файле стенда (по результатам гравиметрической съёмки)",
        "converted_psi": "Ψ = 360° − εN (ε отсчитывается от оси X к оси Y)",
        "budget_note_gyro_missing": "точность гирокомпаса в файле стенда не указана; её составляющая принята равной нулю",
        "voltmeter_spec": "Погрешность вольтметров принята по характеристике",
        "voltmeter_model": "34401A, предел 10 В, на 1 год",
        "of_reading": "от показания",
        "of_range": "от предела",
        # the issue: a revision (ISO/IEC 17025 §7.8.8) and the electronic signature (app.reports.issuing)
        "revision_short": "ред.",
        "amended": "Изменённый протокол: редакция",
        "of_date": "от",
        "replacing": "взамен",
        "amendment_clause": "ISO/IEC 17025, п. 7.8.8",
        "signed_electronically": (
            "Подписан электронной подписью: PDF — подписью PAdES, HTML — отделённой подписью CMS в файле .p7s "
            "рядом с ним. Сертификат"
        ),
        "unsigned": (
            "Не подписан электронной подписью: при выпуске ключ подписи лаборатории не был задан. Подлинность "
            "файла подтверждает только запись о выпуске в базе данных лаборатории (npo report --verify)."
        ),
        "provisional_title": "Предварительный протокол испытаний, без номера",
        "provisional_mark": "ПРЕДВАРИТЕЛЬНЫЙ",
        "provisional_note": (
            "Предварительный протокол: составлен по журналу станции, когда сервер лаборатории был недоступен. "
            "Номер лаборатории ему не присвоен; он не выпущен, не подписан, и ссылаться на него нельзя. Номера "
            "прогонов в нём — номера журнала станции. Протокол выпускается после синхронизации журнала с сервером "
            "(npo sync, затем npo report)."
        ),
        "provisional_station": "Станция",
    },
    "en": {
        "doc_title": "Test report",
        "protocol_no": "Test report No.",
        "page": "page",
        "of": "of",
        "subject": "Tests of the engineering model of the ground orientation device",
        "general": "General information",
        "laboratory": "Laboratory, place of testing",
        "latitude": "Latitude φ0",
        "height": "Height above sea level",
        "gravity": "Gravity g",
        "gravity_how": "How g was obtained",
        "device": "Item tested",
        "device_type": "Type",
        "device_serial": "Serial number",
        "test_dates": "Dates of the tests",
        "issue_date": "Date of issue",
        "operator": "Tested by",
        "software": "Software",
        "software_tests": "during the tests",
        "software_report": "issuing this report",
        "method": "Test method",
        "stage": "Stage",
        "procedure": "Procedure",
        "version": "Version",
        "run": "Run",
        "status": "Status",
        "started": "Started",
        "finished": "Finished",
        "parameters": "Parameters",
        "instruments": "Measuring instruments and equipment",
        "instrument": "Instrument",
        "driver": "Driver",
        "identity": "Identity",
        "serial": "Serial No.",
        "calibration_due": "Calibration due",
        "overdue": "OVERDUE",
        "not_stated": "not stated",
        "results": "Test results",
        "stage1": "Calibration of the accelerometers and the rate sensor (ДУС)",
        "stage2": "Rotation series and the angle εN",
        "stage3": "Euler–Krylov angles on the KPA-5 stand",
        "other_stage": "Results of the checks",
        "sensor": "Sensor",
        "quantity": "Quantity",
        "unit": "Unit",
        "before_trim": "Before trimming",
        "after_trim": "After trimming",
        "trim": "Trimming",
        "trim_reading": "Reading: initial → final",
        "limits": "Limits",
        "tries": "Trims",
        "verdict": "Verdict",
        "previous": "Previous calibration",
        "change": "Change",
        "drift": "Drift as found",
        "drift_limit": "Drift limit",
        "drift_exceeded": "drift limit exceeded",
        "no_previous": "the database holds no earlier calibration of this device",
        "trend_title": "Calibrations of this device",
        "trend_after": "as left (after trimming), ± U (k = tₚ(ν))",
        "trend_before": "as found (before trimming)",
        "trend_exceeded": "drift beyond its limit",
        "series": "Series",
        "speed": "Speed",
        "delay": "Delay",
        "noise": "Noise",
        "repeat": "Rep.",
        "eps_n": "εN",
        "pair_std": "Std over pairs",
        "pairs": "Pairs",
        "sampling_triggered": (
            "The rate sensor (ДУС) readings of the harmonic fit were taken by the voltmeter at the platform's trigger pulses, "
            "at every angle that is a multiple of {step}° (angle-triggered), and paired with the angles by their "
            "order, without the PC's clock"
        ),
        "sampling_clock": "The rate sensor (ДУС) readings of the harmonic fit were paired with the platform angle by the PC's clock",
        "sampling_none": "εN from the comparator's trips; the rate sensor (ДУС) signal was not read by a voltmeter",
        "estimates": "εN by both estimators",
        "estimate_reported": "Reported",
        "estimate_comparator": "comparator",
        "estimate_harmonic": "harmonic fit",
        "readings_n": "Readings",
        "difference": "Difference (fit − comparator)",
        "agreement": "|Δ| / u",
        "estimates_note": (
            "± is the standard uncertainty (k = 1). With readings at the platform's pulses the estimate with the smaller "
            "uncertainty is reported, with readings paired by the PC's clock the comparator's; the other is the "
            "independent check: their difference is set against their combined uncertainty √(u₁² + u₂²); "
            "|Δ| / u up to 2, the two agree"
        ),
        "series_number": "Series number",
        "azimuth": "Ψ",
        "reference": "Gyrocompass Ψ",
        "reference_line": "Reference azimuth of the X axis from the gyrocompass (1Г17)",
        "mirror_reading": "mirror reading",
        "verticality": "Deviation of the axis from the vertical",
        "ambient_title": "Test conditions (the laboratory's air at the start of each run)",
        "air_temperature": "Air temperature",
        "air_pressure": "Air pressure",
        "air_humidity": "Relative humidity",
        "spindle_verticality": "Deviation of the spindle from the vertical by the quadrant, in the device's planes",
        "verticality_when": "at the start / before the rate sensor (ДУС) calibration",
        "initial_azimuth": "Initial azimuth of the X axis from the gyrocompass (1Г17)",
        "head_at_sighting": "the dividing head read at the sighting",
        "head_settings": "The dividing head's settings computed from it (East–West / meridian)",
        "error": "Error",
        "error_short": "Δ",
        "expanded_u": "U (k = t<sub>p</sub>(ν<sub>eff</sub>), p = 95.45 %)",
        "conditions": "Per test condition",
        "mean_error": "Mean error",
        "std_repeats": "Std over repeats",
        "worst_error": "Worst error",
        "n_series": "Series",
        "position": "Pos.",
        "set": "Set on the stand",
        "computed": "Computed",
        "errors": "Errors",
        "angle": "Angle",
        "n_positions": "Positions",
        "mean": "Mean",
        "rms": "RMS",
        "worst": "Worst",
        "tolerance": "Tolerance",
        "passed_of": "Within tolerance",
        "summary_verdict": "Summary verdict of the stage",
        "plot_series": "Azimuth error of each series against the gyrocompass, ± U (k = 2)",
        "plot_series_axis": "ΔΨ = Ψ − gyrocompass Ψ, ′",
        "plot_reference": "gyrocompass azimuth",
        "plot_tolerance": "tolerance",
        "plot_conditions": "speed, delay, noise",
        "plot_errors": "Angle errors against Ψ for each Θ, Φ pair",
        "plot_histogram": "Distribution of the errors",
        "uncertainty": "Measurement uncertainty",
        "uncertainty_intro": (
            "The uncertainty is evaluated after ISO/IEC Guide 98-3 (GUM). Type A standard uncertainties come "
            "from the dispersion of observations (the εN series, the repeats, the voltmeter readings), type B "
            "from stated limits: the KPA-5 stand verniers (rectangular), the gyrocompass accuracy stated in the "
            "station file (rectangular or normal, as its certificate states it), the voltmeters' accuracy. The "
            "expanded uncertainty is U = k·u<sub>c</sub> with k = t<sub>p</sub>(ν<sub>eff</sub>), Student's factor for a coverage probability "
            "p = 95.45 % at the effective degrees of freedom ν<sub>eff</sub> of the Welch–Satterthwaite formula (GUM G.3, "
            "G.4), not a fixed 2: with two εN pairs ν = 1 and k is about 14. The stage-1 calibrations are given "
            "with k = t<sub>p</sub>(ν), ν = n − 1 of the voltmeter readings. Stage 3's Ψ budget takes every input "
            "with the solver's sensitivity coefficient (Θ and Φ with the residuals of the accelerometers' zeros and "
            "scales from the stage-1 calibration) and is checked by a Monte Carlo (JCGM 101). The budgets below are those of the largest U of each quantity; "
            "the U in the results tables follow the same model."
        ),
        "budget_of": "Uncertainty budget",
        "budget_for": "for",
        "contribution": "Contribution",
        "type": "Type",
        "distribution": "Distribution",
        "quoted": "Quoted",
        "divisor": "Divisor",
        "u_i": "u(xᵢ)",
        "c_i": "cᵢ",
        "u_contribution": "|cᵢ|·u(xᵢ)",
        "dof": "ν",
        "share": "Share, %",
        "combined_u": "Combined standard uncertainty u<sub>c</sub>",
        "dof_eff": "Effective degrees of freedom ν<sub>eff</sub>",
        "coverage": "Coverage factor k",
        "expanded": "Expanded uncertainty U",
        "infinite": "∞",
        "deviations": "Deviations from the method, remarks",
        "no_deviations": "No deviations from the method.",
        "step": "Step",
        "attempt": "Attempt",
        "state": "State",
        "reason": "Reason, note",
        "followed": "Then",
        "retried": "retried",
        "operator_notes": "Notes on steps that passed",
        "restarts": "Groups of steps run again after an interruption",
        "restart_group": "Group",
        "restart_interrupted": "Interrupted at",
        "restart_at": "Restarted",
        "restart_superseded": "Attempts superseded",
        "run_log": "Run log",
        "time": "Time",
        "kind": "Kind",
        "message": "Message",
        "conclusion": "Conclusion",
        "stage_status": "Run status",
        "statement": (
            "The results relate only to the item tested. This report shall not be reproduced except in full "
            "without the written approval of the laboratory."
        ),
        "signatures": "Signatures",
        "performed_by": "Tested by",
        "approved_by": "Approved by",
        "name_position": "position, name",
        "signature": "signature",
        "date": "date",
        "end_of_protocol": "End of test report No.",
        "pass": "pass",
        "fail": "fail",
        "incomplete": "incomplete",
        "pass_short": "pass",
        "fail_short": "fail",
        "incomplete_short": "incompl.",
        "none": "—",
        "yes": "yes",
        "no": "no",
        "sha256": "SHA-256",
        "site_model_seed": "the method's formula g = g0 + 0.0517·sin²φ0",
        "site_model_wgs84": "WGS-84 normal gravity (Somigliana) with the height correction",
        "site_model_given": "given in the station file (from a gravimetric survey)",
        "converted_psi": "Ψ = 360° − εN (ε counted from the X axis toward Y)",
        "budget_note_gyro_missing": "the station file states no gyrocompass accuracy; its contribution is taken as zero",
        "voltmeter_spec": "The voltmeters' accuracy is taken as that of",
        "voltmeter_model": "34401A, 10 V range, 1 year",
        "of_reading": "of reading",
        "of_range": "of range",
        # the issue: a revision (ISO/IEC 17025 §7.8.8) and the electronic signature (app.reports.issuing)
        "revision_short": "rev.",
        "amended": "Amended report: revision",
        "of_date": "of",
        "replacing": "replacing",
        "amendment_clause": "ISO/IEC 17025, 7.8.8",
        "signed_electronically": (
            "Signed electronically: the PDF with a PAdES signature, the HTML with a detached CMS signature in the "
            ".p7s file beside it. Certificate"
        ),
        "unsigned": (
            "Not signed electronically: no signing key of the laboratory was configured at its issue. Only the "
            "record of issue in the laboratory's database vouches for this file (npo report --verify)."
        ),
        "provisional_title": "Provisional test report, not numbered",
        "provisional_mark": "PROVISIONAL",
        "provisional_note": (
            "Provisional: made from the station's journal while the laboratory's server could not be reached. "
            "No laboratory number is taken for it; it is neither issued nor signed, and is not to be cited. Its "
            "run numbers are the station journal's. The protocol is issued once the journal is synchronised with "
            "the server (npo sync, then npo report)."
        ),
        "provisional_station": "Station",
    },
}

_TERMS: dict[str, dict[str, dict[str, str]]] = {
    "contribution": {
        "ru": {
            "repeatability": "Повторяемость (разброс повторений)",
            "stand_vernier_psi": "Нониус стенда, Ψ",
            "stand_vernier_theta": "Нониус стенда, Θ",
            "stand_vernier_phi": "Нониус стенда, Φ",
            "series_dispersion": "Разброс значений εN в серии",
            "gyrocompass": "Гирокомпас 1Г17",
            "voltmeter_x": "Погрешность вольтметра ЦВX",
            "voltmeter_y": "Погрешность вольтметра ЦВY",
            "readings_x": "Разброс отсчётов ЦВX",
            "readings_y": "Разброс отсчётов ЦВY",
        },
        "en": {
            "repeatability": "Repeatability (dispersion of repeats)",
            "stand_vernier_psi": "Stand vernier, Ψ",
            "stand_vernier_theta": "Stand vernier, Θ",
            "stand_vernier_phi": "Stand vernier, Φ",
            "series_dispersion": "Dispersion of εN in the series",
            "gyrocompass": "Gyrocompass (1Г17)",
            "voltmeter_x": "Accuracy of voltmeter X (ЦВX)",
            "voltmeter_y": "Accuracy of voltmeter Y (ЦВY)",
            "readings_x": "Dispersion of the readings of voltmeter X (ЦВX)",
            "readings_y": "Dispersion of the readings of voltmeter Y (ЦВY)",
        },
    },
    "distribution": {
        "ru": {"normal": "нормальное", "rectangular": "равномерное", "triangular": "треугольное", "": "—"},
        "en": {"normal": "normal", "rectangular": "rectangular", "triangular": "triangular", "": "—"},
    },
    "measurand": {
        "ru": {
            "psi": "погрешности Ψ",
            "theta": "погрешности Θ",
            "phi": "погрешности Φ",
            "azimuth": "погрешности азимута (этап 2)",
            "azimuth_mean": "средней погрешности азимута (этап 2)",
        },
        "en": {
            "psi": "the error of Ψ",
            "theta": "the error of Θ",
            "phi": "the error of Φ",
            "azimuth": "the azimuth error (stage 2)",
            "azimuth_mean": "the mean azimuth error (stage 2)",
        },
    },
}


for _module in (metrology_labels, decision_labels, azimuth_labels):
    for _lang in LANGS:
        _LABELS[_lang].update(_module.LABELS[_lang])
    for _kind, _table in _module.TERMS.items():
        for _lang in LANGS:
            _TERMS.setdefault(_kind, {}).setdefault(_lang, {}).update(_table[_lang])


def _check_same_keys() -> None:
    for table in [_LABELS, *(_TERMS.values())]:
        ru, en = set(table["ru"]), set(table["en"])
        if ru != en:
            raise AssertionError(f"labels differ between ru and en: {sorted(ru ^ en)}")


_check_same_keys()


MARKUP = (
    frozenset({"uncertainty_intro", "combined_u", "dof_eff", "expanded_u"})
    | azimuth_labels.MARKUP
    | metrology_labels.MARKUP
)
"""The labels that carry markup (a subscript): given to the templates as such, not escaped."""


class Labels(Mapping[str, str]):
    """The labels of one language; ``term(kind, key)`` for the words of a closed vocabulary, the key
    itself standing in for one the vocabulary lacks (a custom procedure's unit, say)."""

    def __init__(self, lang: str) -> None:
        if lang not in LANGS:
            raise ValueError(f"language {lang!r} is not ru or en")
        self.lang = lang
        self._labels = _LABELS[lang]

    def __getitem__(self, key: str) -> str:
        label = self._labels[key]
        return Markup(label) if key in MARKUP else label

    def __getattr__(self, key: str) -> str:
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self._labels)

    def __len__(self) -> int:
        return len(self._labels)

    def term(self, kind: str, key: str | None) -> str:
        """The protocol's own closed vocabularies here (contributions, distributions, measurands), the
        words it shares with the console and the terminal from the catalogue (`drivers.texts`)."""
        if key is None:
            return self._labels["none"]
        if kind in _TERMS:
            return _TERMS[kind][self.lang].get(key, key)
        return texts.term(kind, key, self.lang)
