"""`group`: steps that must run together in one physical state, such as a mounting and the readings
taken in it. A run resumed in the middle of a group restarts it from its first step (its attempts
so far are kept, superseded). Each iteration of a loop is a group already; a `group` around steps
(a loop's included) makes them one, and its values are known after it as if it were not there."""

from __future__ import annotations

from app.procedures.model import Step
from app.steps.kind import Checker, Scope, StepKind


def check(checker: Checker, step: Step, scope: Scope) -> None:
    checker.steps(step.steps, scope)


KIND = StepKind("group", {}, body=True, check=check)
