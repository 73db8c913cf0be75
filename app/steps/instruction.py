"""`instruction`: the operator is told what to do and confirms it; declined, the step fails."""

from __future__ import annotations

from app.engine.plan import Occurrence
from app.procedures import fields as f
from app.steps.kind import Context, Outcome, StepKind, text_of
from app.storage.store import StepRecord
from drivers.texts import text


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    prompt = text_of(occurrence.step.spec["text"], occurrence, ctx)
    if ctx.operator.confirm(prompt, key=f"instruction.{occurrence.step.id}"):
        return Outcome(StepRecord("passed"))
    return Outcome(StepRecord("failed", note=text("engine.not_confirmed", ctx.lang)))


KIND = StepKind("instruction", {"text": f.text}, required=("text",), run=run)
