"""The protocol's words for its decision rules (issue 12 §5; ILAC-G8:09/2019), in Russian and English,
merged into `app.reports.labels` (which checks that both languages have the same keys)."""

from __future__ import annotations

LABELS: dict[str, dict[str, str]] = {
    "ru": {
        "conditional": "условно соответствует",
        "conditional_short": "усл. соотв.",
        "decision_rules": "Правила принятия решения и источники допусков",
        "rule_simple": (
            "Правило простой приёмки (ILAC-G8:09/2019, защитная полоса w = 0): значение в пределах допуска "
            "признаётся соответствующим («соответствует»), за пределами допуска — не соответствующим "
            "(«не соответствует»). Неопределённость измерения в решении не учитывается: вблизи границы "
            "допуска риск ошибочного решения достигает 50 %."
        ),
        "rule_guarded": (
            "Правило приёмки с защитной полосой (ILAC-G8:09/2019, защитная полоса w = U, расширенная "
            "неопределённость значения с указанным коэффициентом охвата k): значение внутри допуска не ближе "
            "чем на U к его границе признаётся соответствующим («соответствует»); значение внутри допуска, "
            "но ближе чем на U к границе, или значение с неизвестной U — «условно соответствует»: оно в "
            "пределах допуска, но соответствие не подтверждено с вероятностью охвата U; значение за пределами "
            "допуска не соответствует («не соответствует»)."
        ),
        "rule_chosen": "Где выбрано",
        "rule_overall": (
            "Этап, среди проверок которого есть «условно соответствует» и нет «не соответствует», заключается "
            "как «условно соответствует», а не «соответствует»; статус его прогона (методика выполнена, ни одно "
            "значение не вышло за допуск) остаётся «пройден»."
        ),
        "rule_unrecorded": (
            "Часть заключений записана до того, как правило принятия решения стало записываться вместе с ними: "
            "они вынесены по правилу простой приёмки."
        ),
        "rule_unknown_u": (
            "Для части значений, проверенных с защитной полосой, неопределённость не известна: они "
            "«условно соответствуют», если лежат в пределах допуска (U не принимается равной нулю)."
        ),
        "source_provisional_note": (
            "Предварительный допуск ещё не взят из технических условий прибора или инструкции лаборатории; "
            "заключение по нему также предварительное."
        ),
        "check": "Проверка",
        "limit_source": "Источник допуска",
        "rule": "Правило",
        "largest_u": "Наибольшая U (k)",
        "verdict_counts": "Заключения",
        "u_not_known": "не известна",
        "not_recorded": "не записано",
    },
    "en": {
        "conditional": "conditional pass",
        "conditional_short": "cond. pass",
        "decision_rules": "Decision rules and the sources of the limits",
        "rule_simple": (
            "Simple acceptance (ILAC-G8:09/2019, guard band w = 0): a value within its tolerance limits is "
            "stated to conform (“pass”), a value beyond them not to conform (“fail”). The measurement "
            "uncertainty is not taken into the decision: near a limit the risk of a wrong decision reaches 50 %."
        ),
        "rule_guarded": (
            "Guarded acceptance (ILAC-G8:09/2019, guard band w = U, the value's expanded uncertainty with the "
            "coverage factor k stated): a value within its tolerance limits by at least U is stated to conform "
            "(“pass”); a value within them by less than U, or one whose U is not known, is a “conditional "
            "pass”: it lies within the limits, but its conformity is not demonstrated at the coverage of U; a "
            "value beyond a tolerance limit does not conform (“fail”)."
        ),
        "rule_chosen": "Chosen in",
        "rule_overall": (
            "A stage whose checks include a conditional pass and no failure is concluded “conditional pass”, "
            "not “pass”; the status of its run (the procedure was carried out and no value is beyond its "
            "limits) stays “passed”."
        ),
        "rule_unrecorded": (
            "Some verdicts were recorded before the decision rule was recorded with them: they were reached "
            "by simple acceptance."
        ),
        "rule_unknown_u": (
            "Some values checked under guarded acceptance have no known uncertainty: within their limits they "
            "are a conditional pass (U is never taken as zero)."
        ),
        "source_provisional_note": (
            "A provisional limit is not yet taken from the device's specification or a laboratory instruction; "
            "a verdict against it is provisional as well."
        ),
        "check": "Check",
        "limit_source": "Source of the limit",
        "rule": "Rule",
        "largest_u": "Largest U (k)",
        "verdict_counts": "Verdicts",
        "u_not_known": "not known",
        "not_recorded": "not recorded",
    },
}

TERMS: dict[str, dict[str, dict[str, str]]] = {
    "rule_origin": {
        "ru": {
            "step": "в проверке методики",
            "procedure": "в методике",
            "station": "в файле стенда",
            "default": "ни в методике, ни в файле стенда (по умолчанию)",
        },
        "en": {
            "step": "the procedure's check",
            "procedure": "the procedure",
            "station": "the station file",
            "default": "neither the procedure nor the station file (the default)",
        },
    },
}
