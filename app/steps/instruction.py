"""`instruction`: the operator is told what to do and confirms it; declined, the step fails."""

from __future__ import annotations

from app.engine.plan import Occurrence
from app.procedures import fields as f
from app.steps.kind import Context, Outcome, StepKind, text_of
from app.storage.store import StepRecord
from drivers.texts import said, said_in


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    prompt = text_of(occurrence.step.spec["text"], occurrence, ctx)
    if ctx.operator.confirm(prompt, key=f"instruction.{occurrence.step.id}"):
        return Outcome(StepRecord("passed"))
    note, note_said = said_in(said("engine.not_confirmed"), ctx.lang)
    return Outcome(StepRecord("failed", note=note, note_said=note_said))


KIND = StepKind("instruction", {"text": f.text}, required=("text",), run=run)
