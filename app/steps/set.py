"""`set`: an instrument action (SA1's position, the stand, the dividing head, the ДУС conditions,
stopping the platform); the action's outputs are what the step produces. The state it sets (but
stopping) is set again when a run resumes after it (`app.engine.actions.reestablish_action`)."""

from __future__ import annotations

from app.engine.actions import established_by, produced_by, reestablish_action, run_action
from app.procedures import fields as f
from app.procedures.model import Step
from app.steps.kind import Checker, Scope, StepKind


def check(checker: Checker, step: Step, scope: Scope) -> None:
    checker.action(step, "set")


KIND = StepKind(
    "set",
    {
        "instrument": f.ident,
        "action": f.ident,
        "value": f.value,
        "args": f.mapping_of(f.value),
        "name": f.ident,
        "text": f.text,
    },
    required=("instrument", "action"),
    produces=produced_by,
    check=check,
    run=run_action,
    establishes=established_by,
    sets_only=True,
    reestablish=reestablish_action,
)
