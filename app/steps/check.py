"""`check`: a value against its limits (low/high, or nominal ± tolerance): a measurement with its
verdict under its decision rule (`app.procedures.decision`). Out of limits the step fails, and
``on_fail`` says what then: go on (the default: the verdict is the result), ask the operator, or stop
the run; a conditional pass passes the step (the value is within its limits), its verdict says the rest."""

from __future__ import annotations

from app.engine.plan import Occurrence
from app.procedures import fields as f
from app.procedures.model import Step
from app.steps.kind import LIMITS, Checker, Context, Outcome, Scope, StepKind, judge, limits
from app.storage.store import StepRecord
from drivers.texts import said, said_in


def check(checker: Checker, step: Step, scope: Scope) -> None:
    checker.limits(step, required=True)


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    spec = occurrence.step.spec
    value = float(ctx.values.resolve(occurrence, spec["value"]))
    low, high = limits(spec, occurrence, ctx)
    judged = judge(spec, occurrence, ctx, value, low, high)
    name = spec.get("name") or str(spec["value"]).lstrip("$")
    measurement = judged.measurement(name, value, spec["unit"], low, high)
    unknown_u = judged.unknown_u and judged.verdict != "fail"
    note, note_said = said_in(said("decision.unknown_u"), ctx.lang) if unknown_u else ("", "")
    return Outcome(
        StepRecord(
            "failed" if judged.verdict == "fail" else "passed",
            measurements=[measurement],
            note=note,
            note_said=note_said,
        )
    )


KIND = StepKind(
    "check",
    {"value": f.ref, "name": f.ident, "on_fail": f.choice("continue", "ask", "abort"), **LIMITS},
    required=("value",),
    defaults={"unit": "", "on_fail": "continue"},
    failure_is_result=True,
    check=check,
    run=run,
)
