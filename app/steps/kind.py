"""What a kind of step is, in one object: its fields and defaults, what it produces, the checks of
its meaning, what it does when it runs, and how the console shows it running.

A handler (`StepKind.run`) gets the occurrence and the run's `Context` and returns the `Outcome` to
commit; it raises only for the errors the engine handles (a driver's, a missing value, the
operator's interruption).
"""

from __future__ import annotations

import string
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from app.engine.controls import Stopped
from app.engine.events import RunEvent
from app.engine.plan import Occurrence
from app.engine.values import MissingValue, Values
from app.procedures import decision
from app.procedures import fields as f
from app.procedures.fields import FieldType
from app.procedures.model import Procedure, Step, Text, Where
from app.storage.store import Established, Measurement, StepRecord, StoredState
from drivers.protocols import Instrument, Operator, Platform, Trims, Voltmeter
from drivers.texts import Said, said_in

LIMITS: dict[str, FieldType] = {
    "low": f.number,
    "high": f.number,
    "nominal": f.number,
    "tolerance": f.number,
    "unit": f.string,
    "source": decision.source,
    "rule": decision.rule,
    "standard_uncertainty": f.number,
    "coverage_factor": decision.coverage_factor,
}
"""The fields of a value's limits (`check`, `adjust`): low/high, or nominal ± tolerance, and its unit;
where the limits come from, the decision rule, and the value's standard uncertainty u with the k of
its guard band U = k·u (`app.procedures.decision`)."""


@dataclass(frozen=True)
class Produced:
    """What a step adds, under its `name`, to the values later steps may use."""

    main: bool
    """It has a value of its own (``$name``)."""
    fields: frozenset[str] = frozenset()
    """Its fields (``$name.field``)."""
    numbered: frozenset[str] = frozenset()
    """Fields with a running number, as templates: ``pair_{}_deg`` stands for pair_1_deg, pair_2_deg, …"""

    def has(self, name: str) -> bool:
        if name in self.fields:
            return True
        for template in self.numbered:
            head, _, tail = template.partition("{}")
            number = name[len(head) : len(name) - len(tail)] if name.startswith(head) and name.endswith(tail) else ""
            if number.isdigit() and number[0] != "0":
                return True
        return False

    def listed(self) -> list[str]:
        """The fields as a procedure's author reads them: ``pair_N_deg`` for a numbered one."""
        return sorted(self.fields | {template.replace("{}", "N") for template in self.numbered})


@dataclass
class Scope:
    """The names known at a point of a procedure, and what each produces."""

    names: dict[str, Produced] = field(default_factory=dict)

    def child(self) -> Scope:
        return Scope(dict(self.names))


class Checker(Protocol):
    """What a kind's checks may ask of the procedure's checker (`app.procedures.check.Checker`)."""

    procedure: Procedure

    def bad(self, where: Where, message: str) -> None: ...

    def instrument(self, step: Step, allowed: Iterable[str] | None = None) -> str | None:
        """The step's instrument, refused unless the procedure declares it (and it is one of ``allowed``)."""

    def limits(self, step: Step, required: bool) -> None:
        """low/high or nominal ± tolerance, not both; their source; what guarded acceptance needs."""

    def action(self, step: Step, kind: str) -> object:
        """The step's instrument action of ``kind`` ("set" or "entry") with its value and arguments."""

    def steps(self, steps: tuple[Step, ...], scope: Scope) -> None:
        """Check a body of steps in ``scope``, adding what each produces."""


@dataclass
class Context:
    run_id: int
    instruments: Mapping[str, Instrument]
    """The open drivers by station name, each filling its role (`drivers.protocols.ROLES`)."""
    operator: Operator
    values: Values
    lang: str
    emit: Callable[[RunEvent], None]
    checkpoint: Callable[[], None]
    """Raises when the operator asked to pause or abort: called inside long steps."""
    run_child: Callable[[Occurrence], str]
    """Runs an included procedure as a run of its own; its final status."""
    procedure_rule: str | None = None
    """The decision rule the procedure chose (``decision_rule:``), if it did."""
    station_rule: str | None = None
    """The decision rule the station file chose, if it did."""

    def voltmeter(self, name: str) -> Voltmeter:
        driver = self.instruments[name]
        assert isinstance(driver, Voltmeter), f"{name} is not a voltmeter"  # the station checked it at opening
        return driver

    def platform(self, name: str) -> Platform:
        driver = self.instruments[name]
        assert isinstance(driver, Platform), f"{name} is not a platform drive"
        return driver

    def trims(self) -> Trims:
        driver = self.instruments["trims"]
        assert isinstance(driver, Trims), "trims are not trim resistors"
        return driver


@dataclass
class Outcome:
    record: StepRecord
    produced: dict[str, Any] | None = None
    units: Mapping[str, str] = field(default_factory=dict)
    operator_gone: bool = False
    """The operator's input ended (EOF, an exhausted script): the run cannot go on."""
    stopped: Stopped | None = None
    """The process is stopping: the step is recorded as interrupted, then the run stops."""
    established: Established | None = None
    """The state the step set, that later steps rely on: recorded with it, set again on resume."""


def ended_on(state: str, why: Said, lang: str, **record: Any) -> Outcome:
    """A step ended ``state`` (failed, error) for the reason ``why``: its error in the run's language,
    recorded with what it says (`drivers.texts.recorded`), so a protocol in the other language says it
    in its own."""
    error, error_said = said_in(why, lang)
    return Outcome(StepRecord(state, error=error, error_said=error_said, **record))


@dataclass(frozen=True)
class LiveView:
    """How the console draws a running step of the kind: ``template`` (under app/web/templates/live/)
    gets the latest event of type ``latest`` and the last few of type ``history``."""

    template: str
    latest: type
    history: type | None = None
    remaining_s: Callable[[Any], float | None] | None = None
    """How long the step still needs, from its latest event (the console adds it to the time left)."""


def _nothing(step: Step) -> Produced | None:
    return None


def _no_checks(checker: Checker, step: Step, scope: Scope) -> None:
    return None


def _no_state(step: Step) -> str | None:
    return None


@dataclass(frozen=True)
class StepKind:
    name: str
    fields: Mapping[str, FieldType]
    """Field → the reader of its value (`app.procedures.fields`)."""
    required: tuple[str, ...] = ()
    defaults: Mapping[str, Any] = field(default_factory=dict)
    body: bool = False
    """Its steps follow under ``steps`` (a loop): the planner expands them, nothing runs the step itself."""
    exactly_one: tuple[str, ...] = ()
    """Fields of which a step gives exactly one."""
    includes: bool = False
    """Its ``file`` is a procedure the loader loads (and checks) with this one."""
    failure_is_result: bool = False
    """Failed, it is a result (a value out of its limits), not a deviation from the procedure."""
    shows_value: bool = False
    """The terminal prints its value when it ends (a series' εN)."""
    produces: Callable[[Step], Produced | None] = _nothing
    check: Callable[[Checker, Step, Scope], None] = _no_checks
    """The checks of its meaning before a run, beyond its references (`app.procedures.check`)."""
    run: Callable[[Occurrence, Context], Outcome] | None = None
    live: LiveView | None = None
    rotation_s: Callable[[Occurrence, Values], float] | None = None
    """How long it turns the platform, from its values known before the run (`app.engine.estimate`)."""
    establishes: Callable[[Step], str | None] = _no_state
    """The key of the state the step sets (`Outcome.established`), known before it runs."""
    sets_only: bool = False
    """It sets its state and reads nothing: a resumed run whose next steps begin with such steps
    leaves their states for them to set, rather than setting them once more first."""
    reestablish: Callable[[StoredState, Context], str] | None = None
    """Sets a state a step of the kind recorded again (a resumed run, a continued pause); what was
    set, for the run's log."""

    def allowed_keys(self) -> list[str]:
        return sorted({"id", "kind", "title", *self.fields} | ({"steps"} if self.body else set()))


def text_of(text: Text | None, occurrence: Occurrence, ctx: Context) -> str:
    if text is None:
        return ""
    try:
        return text.get(ctx.lang).format_map(ctx.values.text_mapping(occurrence))
    except (KeyError, ValueError, IndexError):
        return text.get(ctx.lang)


def placeholders(text: Text | None) -> set[str]:
    """The ``{name}`` values a text shows, in either language."""
    if text is None:
        return set()
    names = set()
    for variant in (text.ru, text.en):
        for _, field_name, _, _ in string.Formatter().parse(variant):
            if field_name:
                names.add(field_name)
    return names


def limits(spec: Mapping[str, Any], occurrence: Occurrence, ctx: Context) -> tuple[float | None, float | None]:
    resolve = ctx.values.resolve
    nominal = resolve(occurrence, spec.get("nominal"))
    if nominal is not None:  # then the checker allowed no low or high
        tolerance = resolve(occurrence, spec.get("tolerance"))
        return nominal - tolerance, nominal + tolerance
    return resolve(occurrence, spec.get("low")), resolve(occurrence, spec.get("high"))


@dataclass(frozen=True)
class Judgement:
    """A value judged against its limits under its decision rule (`app.procedures.decision`)."""

    verdict: str
    rule: decision.Rule
    expanded_u: float | None
    """U = k·u; None where the value's uncertainty is not known."""
    coverage_factor: float
    source: str | None

    @property
    def unknown_u(self) -> bool:
        """Guarded acceptance without U: no trim and no second reading can make it a plain pass."""
        return self.rule.name == "guarded" and self.expanded_u is None

    def measurement(self, name: str, value: float, unit: str, low: float | None, high: float | None) -> Measurement:
        return Measurement(
            name,
            value=value,
            unit=unit,
            low=low,
            high=high,
            verdict=self.verdict,
            expanded_uncertainty=self.expanded_u,
            coverage_factor=self.coverage_factor if self.expanded_u is not None else None,
            decision_rule=self.rule.name,
            rule_origin=self.rule.origin,
            limit_source=self.source,
        )


def judge(
    spec: Mapping[str, Any], occurrence: Occurrence, ctx: Context, value: float, low: float | None, high: float | None
) -> Judgement:
    rule = decision.chosen(spec.get("rule"), ctx.procedure_rule, ctx.station_rule)
    try:
        u = ctx.values.resolve(occurrence, spec.get("standard_uncertainty"))
        k = float(ctx.values.resolve(occurrence, spec.get("coverage_factor", decision.COVERAGE_FACTOR)))
    except MissingValue:
        # the step that gives them left them out (a calibration without repeated readings, a budget
        # without an input)
        u, k = None, decision.COVERAGE_FACTOR
    expanded_u = None if u is None else k * abs(float(u))
    return Judgement(decision.decide(value, low, high, rule.name, expanded_u), rule, expanded_u, k, spec.get("source"))
