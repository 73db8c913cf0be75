"""The checks of meaning made before a run: instruments, actions, functions and references.

Every reference must name something already produced at that point of the procedure: a parameter,
the site (`$site.latitude_deg`, `$site.g_ms2`, `$site.height_m`), the device's stage-1 calibration
(`$calibration.accel_x_scale_v_per_ms2`, …: app.calibration_chain), a hand-read instrument's stated
accuracy as a standard uncertainty (`$accuracy.quadrant_u_deg`, …: app.station.accuracy_u_deg), the
figures of a run's budgets (`$uncertainty`, whole, for a budget step: app.maths.error_budgets), a loop
variable in scope, or a value of an earlier step. A loop's values stay inside the loop.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from app.calibration_chain import FIELDS as CALIBRATION_FIELDS
from app.engine.actions import ACTIONS, Action, argument_words
from app.maths.error_budgets import UNCERTAINTY_FIELDS
from app.procedures.model import Procedure, Ref, Step, Where
from app.procedures.nodes import Problems
from app.station import ACCURACY_FIELDS
from app.steps.kind import Produced, Scope, placeholders
from app.steps.registry import KINDS
from drivers.vocabulary import INSTRUMENTS

SITE_FIELDS = frozenset({"latitude_deg", "height_m", "g_ms2"})


def _refs(value: Any) -> Iterable[Ref]:
    if isinstance(value, Ref):
        yield value
    elif isinstance(value, Mapping):
        for item in value.values():
            yield from _refs(item)
    elif isinstance(value, (list, tuple)):
        for item in value:
            yield from _refs(item)


def calibration_fields(procedure: Procedure) -> frozenset[str]:
    """The fields of the device's calibration the procedure's own steps take (``$calibration.…``)."""
    return frozenset(
        ref.field for step in procedure.walk() for ref in _refs(step.spec) if ref.name == "calibration" and ref.field
    )


def takes_calibration(procedure: Procedure) -> bool:
    """The procedure, or one it includes (a campaign's stage 3), converts voltages with the calibration."""
    return bool(calibration_fields(procedure)) or any(takes_calibration(c) for c in procedure.children.values())


class Checker:
    """The checks every step gets (its references, the values its texts show), then its kind's own
    (`app.steps.kind.StepKind.check`), which may use the services below."""

    def __init__(self, procedure: Procedure) -> None:
        self.procedure = procedure
        self.problems = Problems()

    def bad(self, where: Where, message: str) -> None:
        self.problems.add(where, message)

    def run(self) -> None:
        procedure = self.procedure
        for name in procedure.instruments:
            if name not in INSTRUMENTS:
                self.bad(
                    Where(procedure.source, 1, 1),
                    f"unknown instrument '{name}'; the station's names are {', '.join(INSTRUMENTS)}",
                )
        scope = Scope({name: Produced(True) for name in procedure.parameters})
        scope.names["site"] = Produced(False, SITE_FIELDS)
        scope.names["calibration"] = Produced(False, frozenset(CALIBRATION_FIELDS))
        scope.names["accuracy"] = Produced(False, frozenset(ACCURACY_FIELDS.values()))
        scope.names["uncertainty"] = Produced(True, UNCERTAINTY_FIELDS)
        self.steps(procedure.steps, scope)
        self.problems.raise_if_any()

    def steps(self, steps: tuple[Step, ...], scope: Scope) -> None:
        for step in steps:
            self.step(step, scope)
            produced = KINDS[step.kind].produces(step)
            name = step.spec.get("name")
            if produced is not None and name:
                scope.names[name] = produced

    def step(self, step: Step, scope: Scope) -> None:
        spec = step.spec
        for ref in _refs(spec):
            self.resolve(ref, scope)
        for text_field in ("text", "prompt"):
            for name in placeholders(spec.get(text_field)):
                if name not in scope.names or not scope.names[name].main:
                    self.bad(
                        step.where,
                        f"the text of step '{step.id}' shows {{{name}}}, which is not a value known at this point",
                    )
        KINDS[step.kind].check(self, step, scope)

    def resolve(self, ref: Ref, scope: Scope) -> None:
        found = scope.names.get(ref.name)
        if found is None:
            self.bad(
                ref.where,
                f"{ref} names nothing produced before this point "
                f"(known here: {', '.join(sorted(scope.names)) or 'nothing'})",
            )
        elif ref.field is None and not found.main:
            self.bad(ref.where, f"{ref} has no value of its own; use one of its fields: {', '.join(found.listed())}")
        elif ref.field is not None and not found.has(ref.field):
            listed = found.listed()
            self.bad(
                ref.where,
                f"{ref}: '{ref.name}' has no field '{ref.field}'"
                + (f"; its fields are {', '.join(listed)}" if listed else ""),
            )

    def instrument(self, step: Step, allowed: Iterable[str] | None = None) -> str | None:
        name = step.spec.get("instrument")
        if name is None:
            return None
        if name not in self.procedure.instruments:
            self.bad(
                step.where,
                f"step '{step.id}' uses the instrument '{name}', which the procedure's "
                "'instruments' list does not declare",
            )
        allowed = tuple(allowed or ())
        if allowed and name not in allowed:
            self.bad(step.where, f"a {step.kind} step works with {', '.join(allowed)}, not '{name}'")
        return str(name)

    def limits(self, step: Step, required: bool) -> None:
        spec = step.spec
        band = "low" in spec or "high" in spec
        tolerance = "nominal" in spec or "tolerance" in spec
        if band and tolerance:
            self.bad(step.where, f"step '{step.id}': give low/high or nominal ± tolerance, not both")
        elif tolerance and not ("nominal" in spec and "tolerance" in spec):
            self.bad(step.where, f"step '{step.id}': nominal and tolerance go together")
        elif required and not (band or tolerance):
            self.bad(step.where, f"step '{step.id}' needs limits: low and/or high, or nominal and tolerance")
        if (band or tolerance) and "source" not in spec:
            self.bad(
                step.where,
                f"step '{step.id}': its limits need their source: 'source: provisional', "
                "'source: {specification: …}' (the device's) or 'source: {instruction: …}' (the laboratory's)",
            )
        rule, origin = spec.get("rule"), "its rule"
        if rule is None:
            rule, origin = self.procedure.decision_rule, "the procedure's decision_rule"
        if rule == "guarded" and "standard_uncertainty" not in spec:
            self.bad(
                step.where,
                f"step '{step.id}' follows guarded acceptance ({origin}), which needs the value's "
                "standard_uncertainty (the guard band is U = k·u); give it, or choose rule: simple",
            )
        if "coverage_factor" in spec and "standard_uncertainty" not in spec:
            self.bad(step.where, f"step '{step.id}': a coverage_factor goes with a standard_uncertainty")

    def action(self, step: Step, kind: str) -> Action | None:
        instrument = self.instrument(step)
        if instrument is None:
            self.bad(step.where, f"step '{step.id}' names an action but no instrument")
            return None
        action = ACTIONS.get((instrument, step.spec.get("action", "")))
        if action is None or action.kind != kind:
            known = [a.name for (i, _), a in ACTIONS.items() if i == instrument and a.kind == kind]
            self.bad(
                step.where,
                f"'{instrument}' has no {kind} action '{step.spec.get('action')}'"
                + (f"; it has: {', '.join(known)}" if known else ""),
            )
            return None
        value = step.spec.get("value")
        if action.value is None and value is not None:
            self.bad(step.where, f"the action {instrument}.{action.name} takes no value")
        elif action.value is not None and value is None:
            self.bad(step.where, f"the action {instrument}.{action.name} needs a value")
        elif isinstance(action.value, tuple) and not isinstance(value, Ref) and value not in action.value:
            self.bad(step.where, f"{instrument}.{action.name} takes one of {', '.join(action.value)}, not {value!r}")
        args = step.spec.get("args") or {}
        expected = action.args or {}
        for arg in expected:
            if arg not in args and not expected[arg].endswith("?"):
                self.bad(step.where, f"{instrument}.{action.name} needs the argument '{arg}'")
        for arg, given in args.items():
            if arg not in expected:
                self.bad(
                    step.where,
                    f"{instrument}.{action.name} has no argument '{arg}'; it takes {', '.join(expected) or 'none'}",
                )
            elif "|" in expected[arg] and not isinstance(given, Ref) and given not in argument_words(expected[arg]):
                self.bad(
                    step.where,
                    f"the argument '{arg}' is one of {', '.join(argument_words(expected[arg]))}, not {given!r}",
                )
        return action


def check(procedure: Procedure) -> None:
    Checker(procedure).run()
