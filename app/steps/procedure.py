"""`procedure`: another procedure file (relative to this one), run as a run of its own linked to
this one, with ``parameters`` passed to it: a campaign's stages."""

from __future__ import annotations

from app.calibration_chain import CalibrationRefused
from app.engine.controls import RunAborted
from app.engine.plan import Occurrence
from app.procedures import fields as f
from app.procedures.model import Step
from app.steps.kind import Checker, Context, Outcome, Scope, StepKind, ended_on
from app.storage.store import StepRecord
from drivers.errors import said_of
from drivers.texts import render, said, said_in, said_term


def check(checker: Checker, step: Step, scope: Scope) -> None:
    child = checker.procedure.children.get(step.id)
    for name in step.spec.get("parameters", {}):
        if child is not None and name not in child.parameters:
            checker.bad(step.where, f"the procedure {step.spec['file']} has no parameter '{name}'")


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    try:
        status = ctx.run_child(occurrence)
    except CalibrationRefused as refused:
        return ended_on("failed", said_of(refused), ctx.lang)
    if status == "aborted":
        aborted = said("engine.included_aborted", path=occurrence.path)
        raise RunAborted(render(aborted, ctx.lang), aborted)
    ended, ended_said = said_in(said("engine.included_ended", status=said_term("status", status)), ctx.lang)
    return Outcome(StepRecord("passed" if status == "passed" else "failed", note=ended, note_said=ended_said))


KIND = StepKind(
    "procedure",
    {"file": f.string, "parameters": f.mapping_of(f.value)},
    required=("file",),
    defaults={"parameters": {}},
    includes=True,
    check=check,
    run=run,
)
