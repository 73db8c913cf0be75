"""`ambient`: the laboratory's air as the operator reads it at the start of a stage — its temperature
and, where the procedure asks for them, its pressure and humidity — for the protocol's conditions.

A reading outside the plausible range of its quantity is refused and asked again, with the limit and
the unit shown: a temperature typed in °F, a pressure in hPa or mmHg, a decimal comma lost
(``215`` for 21.5 °C) are caught where they are typed, not in the signed protocol.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.engine.plan import Occurrence
from app.procedures import fields as f
from app.procedures.model import Step
from app.steps.kind import Checker, Context, Outcome, Produced, Scope, StepKind
from app.storage.store import StepRecord
from drivers.texts import text


@dataclass(frozen=True)
class AmbientQuantity:
    """A quantity of the room's air: its unit and its plausible range (a laboratory's room, not every
    climate)."""

    unit: str
    low: float
    high: float


AMBIENT: dict[str, AmbientQuantity] = {
    "air_temperature_c": AmbientQuantity("°C", 5.0, 40.0),
    "pressure_kpa": AmbientQuantity("kPa", 80.0, 110.0),
    "humidity_pct": AmbientQuantity("%", 0.0, 100.0),
}
"""What the step may ask, in the order it asks: the air temperature always, the others optional."""

REQUIRED = "air_temperature_c"


def _asked(step: Step) -> list[str]:
    return [str(name) for name in step.spec["quantities"]]


def produces(step: Step) -> Produced:
    return Produced(False, frozenset(name for name in _asked(step) if name in AMBIENT))


def check(checker: Checker, step: Step, scope: Scope) -> None:
    asked = _asked(step)
    unknown = [name for name in asked if name not in AMBIENT]
    if unknown:
        checker.bad(
            step.where,
            f"the ambient step '{step.id}' cannot ask {', '.join(unknown)}; it asks {', '.join(AMBIENT)}",
        )
    if REQUIRED not in asked:
        checker.bad(step.where, f"the ambient step '{step.id}' must ask the {REQUIRED} (the protocol states it)")
    if len(set(asked)) != len(asked):
        checker.bad(step.where, f"the ambient step '{step.id}' asks a quantity twice")


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    produced: dict[str, float] = {}
    units: dict[str, str] = {}
    for name in _asked(occurrence.step):
        quantity = AMBIENT[name]
        produced[name] = ctx.operator.ask_number(
            text(f"ambient.{name}", ctx.lang), quantity.unit, quantity.low, quantity.high, key=f"ambient.{name}"
        )
        units[name] = quantity.unit
    return Outcome(StepRecord("passed"), produced, units)


KIND = StepKind(
    "ambient",
    {"name": f.ident, "quantities": f.list_of(f.ident)},
    defaults={"name": "ambient", "quantities": list(AMBIENT)},
    produces=produces,
    check=check,
    run=run,
)
