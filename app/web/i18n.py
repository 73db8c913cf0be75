"""The console's own texts in Russian and English: the words of its pages. The words it shares with
the terminal and the protocols (states, verdicts, choices, units, sensors, instruments) are the
catalogue's (`drivers.texts`), and the engine's prompts come in the run's language."""

from __future__ import annotations

from drivers.texts import LANGS, check_catalogue, language

__all__ = ["LANGS", "TEXTS", "language", "text"]

TEXTS: dict[str, dict[str, str]] = {
    "app": {"ru": "Пульт оператора НПО", "en": "NPO operator console"},
    "nav.start": {"ru": "Новый прогон", "en": "New run"},
    "nav.live": {"ru": "Текущий прогон", "en": "Active run"},
    "nav.runs": {"ru": "Прогоны", "en": "Runs"},
    "nav.history": {"ru": "История калибровок", "en": "Calibration history"},
    "nav.signout": {"ru": "Выйти", "en": "Sign out"},
    "nav.simulator": {"ru": "симулятор", "en": "simulator"},
    "nav.simop": {"ru": "симулированный оператор", "en": "simulated operator"},
    "signin.title": {"ru": "Вход", "en": "Sign in"},
    "signin.name": {"ru": "Пользователь", "en": "User"},
    "signin.password": {"ru": "Пароль", "en": "Password"},
    "signin.submit": {"ru": "Войти", "en": "Sign in"},
    "signin.bad": {"ru": "Неверное имя или пароль", "en": "Wrong name or password"},
    "signin.offline": {
        "ru": "Сервер результатов недоступен: входят пользователи, которых эта станция уже знает, с паролем, "
        "который она видела последним. Новый пользователь войдёт, когда сервер вернётся.",
        "en": "The results server cannot be reached: the users this station knows sign in, with the password it "
        "last saw. A user new to this station signs in once the server is back.",
    },
    "signin.why": {
        "ru": "Пульт доступен не только с этого компьютера: войдите под своей учётной записью (npo users add ИМЯ).",
        "en": "The console listens beyond this computer: sign in with your account (npo users add NAME).",
    },
    "signin.none": {
        "ru": "Учётных записей ещё нет: создайте их командой npo users add ИМЯ.",
        "en": "There are no accounts yet: create them with npo users add NAME.",
    },
    "start.title": {"ru": "Новый прогон", "en": "Start a run"},
    "start.procedure": {"ru": "Методика", "en": "Procedure"},
    "start.device": {"ru": "Заводской номер прибора", "en": "Device serial number"},
    "start.operator": {"ru": "Оператор", "en": "Operator"},
    "start.calibration_override": {
        "ru": "Причина работы без действующей калибровки (только если её нет)",
        "en": "Reason to run without a valid calibration (only where there is none)",
    },
    "start.calibration_override_hint": {
        "ru": "Этап 3 переводит напряжения по последней успешной калибровке этапа 1 этого прибора; без неё "
        "или с устаревшей запуск отклоняется, если не указана причина. Причина записывается в прогон и в протокол.",
        "en": "Stage 3 converts the voltages with this device's latest passed stage-1 calibration; without one, or "
        "with one too old, the start is refused unless a reason is given. The reason is recorded with the run "
        "and printed in the protocol.",
    },
    "start.parameters": {"ru": "Параметры методики", "en": "Procedure parameters"},
    "start.parameters_hint": {
        "ru": "Значения в записи YAML, например [0, 90]; изменённые записываются с прогоном.",
        "en": "Values in YAML, e.g. [0, 90]; the changed ones are recorded with the run.",
    },
    "start.choose": {"ru": "Показать параметры", "en": "Show its parameters"},
    "start.submit": {"ru": "Начать прогон", "en": "Start the run"},
    "start.steps": {"ru": "шагов", "en": "steps"},
    "start.version": {"ru": "версия", "en": "version"},
    "start.busy": {"ru": "На стенде идёт прогон", "en": "A run is active on this station"},
    "start.estimate": {"ru": "Вращение платформы", "en": "The platform turns"},
    "start.series": {"ru": "серий", "en": "series"},
    "start.estimate_own": {"ru": "с параметрами методики", "en": "with the procedure's own parameters"},
    "start.saved": {"ru": "экономия", "en": "saved"},
    "start.more": {"ru": "дольше на", "en": "longer by"},
    "station.title": {"ru": "Стенд", "en": "Station"},
    "station.site": {"ru": "Место", "en": "Site"},
    "station.instrument": {"ru": "Прибор", "en": "Instrument"},
    "station.driver": {"ru": "Драйвер", "en": "Driver"},
    "station.connection": {"ru": "Подключение", "en": "Connection"},
    "station.serial": {"ru": "Зав. №", "en": "Serial"},
    "station.due": {"ru": "Поверка до", "en": "Calibration due"},
    "station.overdue": {"ru": "просрочена", "en": "overdue"},
    "station.check": {"ru": "Проверить приборы", "en": "Check the instruments"},
    "station.identity": {"ru": "Идентификация", "en": "Identity"},
    "station.reading": {"ru": "Отсчёт", "en": "Reading"},
    "station.ok": {"ru": "исправен", "en": "OK"},
    "station.fault": {"ru": "НЕИСПРАВЕН", "en": "FAULT"},
    "station.by_operator": {"ru": "читает оператор", "en": "read by the operator"},
    "station.busy": {"ru": "Приборы заняты текущим прогоном", "en": "The instruments are in use by the active run"},
    "run.title": {"ru": "Прогон", "en": "Run"},
    "run.device": {"ru": "прибор", "en": "device"},
    "run.operator": {"ru": "оператор", "en": "operator"},
    "run.step": {"ru": "Шаг", "en": "Step"},
    "run.of": {"ru": "из", "en": "of"},
    "run.left": {"ru": "осталось около", "en": "about"},
    "run.left_after": {"ru": "", "en": "left"},
    "run.pause": {"ru": "Пауза", "en": "Pause"},
    "run.abort": {"ru": "Прервать прогон", "en": "Abort the run"},
    "run.abort_confirm": {
        "ru": "Прервать прогон? Платформа будет остановлена, SA1 — в «a».",
        "en": "Abort the run? The platform is stopped and SA1 set to «a».",
    },
    "run.working": {"ru": "Выполняется", "en": "Working on"},
    "run.waiting": {"ru": "Ожидание ответа оператора", "en": "Waiting for the operator"},
    "run.refused": {"ru": "Не принято", "en": "Not accepted"},
    "run.yes": {"ru": "Да — выполнено", "en": "Yes — done"},
    "run.no": {"ru": "Нет", "en": "No"},
    "run.true": {"ru": "да", "en": "yes"},
    "run.false": {"ru": "нет", "en": "no"},
    "run.send": {"ru": "Ввести", "en": "Enter"},
    "run.limits": {"ru": "пределы", "en": "limits"},
    "run.angle_hint": {
        "ru": "градусы ° минуты ′ секунды ″; или десятичные градусы в первом поле",
        "en": "degrees ° minutes ′ seconds ″; or decimal degrees in the first box",
    },
    "run.text_hint": {"ru": "можно оставить пустым", "en": "may be left empty"},
    "run.messages": {"ru": "Сообщения", "en": "Messages"},
    "run.simop": {"ru": "Отвечает симулированный оператор", "en": "The simulated operator answers"},
    "run.series": {"ru": "Серия εN", "en": "εN series"},
    "run.series_last": {"ru": "Последняя серия εN", "en": "Last εN series"},
    "run.platform": {"ru": "Угол платформы ε", "en": "Platform angle ε"},
    "run.travel": {"ru": "пройдено", "en": "travelled"},
    "run.trips": {"ru": "Срабатывания компаратора", "en": "Comparator trips"},
    "run.series_left": {"ru": "серии осталось", "en": "of the series left"},
    "run.reading": {"ru": "Текущий отсчёт", "en": "Live reading"},
    "run.tries": {"ru": "подстроек", "en": "trims"},
    "run.matrix": {"ru": "Матрица", "en": "Matrix"},
    "run.results": {"ru": "Результаты", "en": "Results"},
    "run.no_results": {"ru": "Результатов пока нет", "en": "No results yet"},
    "run.steps": {"ru": "Шаги", "en": "Steps"},
    "run.superseded": {"ru": "заменена: группа выполнена заново", "en": "superseded: its group was run again"},
    "run.protocol": {"ru": "Протокол", "en": "Protocol"},
    "run.protocol_open": {"ru": "Открыть (HTML)", "en": "Open (HTML)"},
    "run.protocol_html": {"ru": "Скачать HTML", "en": "Download HTML"},
    "run.protocol_pdf": {"ru": "Скачать PDF", "en": "Download PDF"},
    "run.protocol_missing": {"ru": "Протоколы ещё не подключены к пульту", "en": "Protocols are not available yet"},
    "run.resume": {"ru": "Продолжить прогон", "en": "Resume the run"},
    "run.part_of": {"ru": "Этап кампании", "en": "A stage of campaign run"},
    "run.live_link": {"ru": "к текущему прогону", "en": "to the active run"},
    "run.who": {"ru": "Кто выполнил", "en": "Done by"},
    "run.log": {"ru": "Журнал", "en": "Log"},
    "run.crash": {"ru": "Прогон остановлен ошибкой пульта", "en": "The run stopped on a console error"},
    "run.new": {"ru": "Новый прогон", "en": "Start another run"},
    "col.step": {"ru": "Шаг", "en": "Step"},
    "col.kind": {"ru": "Вид", "en": "Kind"},
    "col.state": {"ru": "Итог", "en": "State"},
    "col.quantity": {"ru": "Величина", "en": "Quantity"},
    "col.value": {"ru": "Значение", "en": "Value"},
    "col.limits": {"ru": "Пределы", "en": "Limits"},
    "col.verdict": {"ru": "Вывод", "en": "Verdict"},
    "col.note": {"ru": "Примечание", "en": "Note"},
    "col.run": {"ru": "Прогон", "en": "Run"},
    "col.procedure": {"ru": "Методика", "en": "Procedure"},
    "col.device": {"ru": "Прибор", "en": "Device"},
    "col.operator": {"ru": "Оператор", "en": "Operator"},
    "col.status": {"ru": "Состояние", "en": "Status"},
    "col.started": {"ru": "Начат", "en": "Started"},
    "col.finished": {"ru": "Окончен", "en": "Finished"},
    "col.date": {"ru": "Дата", "en": "Date"},
    "col.station": {"ru": "Станция", "en": "Station"},
    "lab.held": {
        "ru": "Результаты хранятся локально в журнале станции ({count} записей): сервер результатов недоступен. "
        "Прогон продолжается; записи будут переданы, когда сервер вернётся.",
        "en": "Results are held locally in the station's journal ({count} records): the results server cannot be "
        "reached. The run goes on; the records are forwarded when the server returns.",
    },
    "lab.held_chip": {"ru": "в журнале станции", "en": "held locally"},
    "lab.run_on_server": {"ru": "На сервере результатов: прогон {run}.", "en": "On the results server: run {run}."},
    "lab.run_partly_on_server": {
        "ru": "На сервере результатов: прогон {run}; ещё {count} записей в журнале станции.",
        "en": "On the results server: run {run}; {count} more records held in the station's journal.",
    },
    "lab.run_not_on_server": {
        "ru": "Ещё не на сервере результатов: {count} записей в журнале станции.",
        "en": "Not on the results server yet: {count} records held in the station's journal.",
    },
    "lab.run_of_lab": {
        "ru": "Прогон другой станции лаборатории, с сервера результатов.",
        "en": "A run of another station of the laboratory, from the results server.",
    },
    "lab.run_held": {
        "ru": "Прогон {run_id} ещё не весь на сервере результатов ({count} записей в журнале станции): протокол "
        "оформляется с сервера, когда записи будут переданы.",
        "en": "Run {run_id} is not all on the results server yet ({count} records held in the station's journal): "
        "its protocol is issued from the server once they are forwarded.",
    },
    "lab.unreachable_list": {
        "ru": "Сервер результатов недоступен: показаны только прогоны этой станции.",
        "en": "The results server cannot be reached: only this station's runs are shown.",
    },
    "lab.unreachable_history": {
        "ru": "Сервер результатов недоступен: показаны только калибровки этой станции.",
        "en": "The results server cannot be reached: only this station's calibrations are shown.",
    },
    "col.sensor": {"ru": "Датчик", "en": "Sensor"},
    "col.phase": {"ru": "Фаза", "en": "Phase"},
    "col.uncertainty": {"ru": "Неопределённость", "en": "Uncertainty"},
    "runs.title": {"ru": "Прогоны", "en": "Runs"},
    "runs.none": {"ru": "Прогонов нет", "en": "No runs"},
    "filter.all": {"ru": "все", "en": "all"},
    "filter.apply": {"ru": "Показать", "en": "Show"},
    "filter.from": {"ru": "с", "en": "from"},
    "filter.to": {"ru": "по", "en": "to"},
    "history.title": {"ru": "История калибровок", "en": "Calibration history"},
    "history.none": {"ru": "Результатов калибровки нет", "en": "No calibration results"},
    "history.trend": {"ru": "Тренд", "en": "Trend"},
    "history.pick": {
        "ru": "Выберите датчик и величину, чтобы увидеть тренд",
        "en": "Choose a sensor and a quantity to see the trend",
    },
    "csrf.bad": {
        "ru": "Форма устарела или пришла не с этого пульта; обновите страницу.",
        "en": "The form is stale or did not come from this console; reload the page.",
    },
    "error": {"ru": "Ошибка", "en": "Error"},
    "limits.field": {
        "ru": "Поле «{field}» длиннее {limit} знаков",
        "en": "The field «{field}» is longer than {limit} characters",
    },
    "sessions.full": {
        "ru": "Пульт обслуживает предельное число сеансов; попробуйте позже.",
        "en": "The console holds as many sessions as it may; try again later.",
    },
    "signin.locked": {
        "ru": "Слишком много неудачных попыток входа; повторите через {minutes} мин.",
        "en": "Too many failed sign-ins; try again in {minutes} min.",
    },
    "protocol.issue": {"ru": "Выпустить протокол", "en": "Issue the protocol"},
    "protocol.issue_revision": {
        "ru": "Выпустить заново (новая редакция, если данные прогона изменились)",
        "en": "Issue again (a new revision if the run's data changed)",
    },
    "protocol.not_issued": {
        "ru": "ПРЕДВАРИТЕЛЬНЫЙ ПРОСМОТР — протокол не выпущен: номер не присвоен, документ не подписан "
        "и не имеет силы. Выпустить его можно кнопкой «Выпустить протокол» на странице прогона.",
        "en": "PREVIEW — the protocol is not issued: it has no number, is not signed and is not valid. "
        "It is issued with the button «Issue the protocol» on the run's page.",
    },
    "protocol.issue_first": {
        "ru": "Протокол прогона {run_id} ещё не выпущен: выпустите его на странице прогона",
        "en": "The protocol of run {run_id} is not issued yet: issue it on the run's page",
    },
    "protocol.no_signature": {
        "ru": "{designation} выпущен без подписи: у HTML нет подписи",
        "en": "{designation} was issued unsigned: its HTML has no signature",
    },
    "protocol.draft_number": {"ru": "(не выпущен)", "en": "(not issued)"},
    "protocol.provisional": {
        "ru": "Предварительный, из журнала станции: выпускается с сервера результатов после синхронизации",
        "en": "Provisional, from the station's journal: issued from the results server once synchronised",
    },
    "protocol.provisional_unsigned": {
        "ru": "У предварительного протокола нет подписи: он подписывается при выпуске с сервера результатов.",
        "en": "A provisional protocol has no signature: it is signed when issued from the results server.",
    },
    "protocol.issued": {"ru": "Выпущен", "en": "Issued"},
    "protocol.preview": {"ru": "Предварительный просмотр", "en": "Preview"},
    "serve.cleartext": {
        "ru": "npo serve: ВНИМАНИЕ: пульт доступен по сети без TLS — пароли и сеансы передаются открытым "
        "текстом; укажите --certfile и --keyfile (docs/console.md, «Безопасность»)",
        "en": "npo serve: WARNING: the console listens on the network without TLS — passwords and sessions "
        "cross it in clear; give --certfile and --keyfile (docs/console.md, Security)",
    },
    "serve.names": {
        "ru": "npo serve: пульт отвечает только на имена {names}; имя или адрес, которые набирают "
        "операторы, добавляет --allowed-host",
        "en": "npo serve: the console answers only to the names {names}; --allowed-host adds a name "
        "or address the operators type",
    },
    "history.before": {"ru": "до подстройки", "en": "as found"},
    "history.after": {"ru": "после подстройки", "en": "as left"},
    "history.change": {"ru": "изменение", "en": "change"},
    "history.drift": {"ru": "уход", "en": "drift"},
    "history.axis_time": {"ru": "дата калибровки", "en": "date of the calibration"},
    "history.legend_before": {"ru": "до подстройки (как найдено)", "en": "as found (before trimming)"},
    "history.legend_after": {"ru": "после подстройки, ± u", "en": "as left (after trimming), ± u"},
    "history.legend_exceeded": {"ru": "уход больше допустимого", "en": "drift beyond its limit"},
    "history.point_before": {"ru": "прогон {run}: до подстройки {value}", "en": "run {run}: as found {value}"},
    "history.point_after": {"ru": "прогон {run}: после подстройки {value}", "en": "run {run}: as left {value}"},
    "run.not_signed_in": {
        "ru": "не входил в систему (пульт на этом компьютере)",
        "en": "not signed in (a console on this computer)",
    },
    "run.answers": {"ru": "ответов", "en": "answers"},
    "run.constants": {"ru": "Найденные калибровочные константы", "en": "The calibration constants found"},
    "run.constants_hint": {
        "ru": "до и после подстройки, с расширенной неопределённостью U = k·u, k = tₚ(ν), ν = n − 1 отсчётов",
        "en": "before and after trimming, with the expanded uncertainty U = k·u, k = tₚ(ν), ν = n − 1 readings",
    },
    "run.checks_of": {"ru": "проверок", "en": "checks"},
    "run.checks_failed": {"ru": "не пройдено", "en": "failed"},
    "run.checks_conditional": {
        "ru": "условно годны (в защитной полосе)",
        "en": "conditional passes (within the guard band)",
    },
    "run.stage": {"ru": "Этап", "en": "Stage"},
    "run.condition": {"ru": "Условие", "en": "Condition"},
    "col.before": {"ru": "До подстройки", "en": "Before trimming"},
    "col.after": {"ru": "После подстройки", "en": "After trimming"},
    "col.tolerance": {"ru": "Допуск", "en": "Tolerance"},
    "time.s": {"ru": "{value} с", "en": "{value} s"},
    "time.min": {"ru": "{value} мин", "en": "{value} min"},
    "time.h": {"ru": "{value} ч", "en": "{value} h"},
}


check_catalogue(TEXTS, "the console text")


def text(key: str, lang: str, **values: object) -> str:
    """The console's text ``key`` in ``lang``; an unknown key is a programming error (KeyError)."""
    variant = TEXTS[key][language(lang)]
    return variant.format(**values) if values else variant
