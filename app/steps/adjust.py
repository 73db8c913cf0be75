"""`adjust`: read, show, let the operator turn a trim resistor, until the reading passes under its
decision rule (or ``max_tries`` trims; under guarded acceptance without U, until it is within its
limits: no trim can show more); the final reading with ``.tries`` and ``.initial``. The trims it
leaves are the device's state from then on: a resumed run sets them back (or has them confirmed)."""

from __future__ import annotations

import math
from typing import Any

from app.engine.controls import RunAborted
from app.engine.events import ReadingTaken
from app.engine.plan import Occurrence
from app.procedures import fields as f
from app.procedures.model import Step
from app.steps.kind import LIMITS, Checker, Context, LiveView, Outcome, Produced, Scope, StepKind, judge, limits
from app.storage.store import Established, StepRecord, StoredState
from drivers.protocols import Restorable
from drivers.texts import said, said_in, term
from drivers.vocabulary import RESISTORS, VOLTMETERS

TRIMS = "trims"
"""The station name of the trim resistors, and the key of the state the trims are: the device's own,
which holds for every stage after the one that trimmed it."""


def produces(step: Step) -> Produced:
    return Produced(True, frozenset({"tries", "initial"}))


def check(checker: Checker, step: Step, scope: Scope) -> None:
    checker.instrument(step, VOLTMETERS)
    checker.limits(step, required=True)
    if step.spec["resistor"] not in RESISTORS:
        checker.bad(step.where, f"unknown resistor '{step.spec['resistor']}'; the trims are {', '.join(RESISTORS)}")
    if "trims" not in checker.procedure.instruments:
        checker.bad(step.where, "an adjust step needs 'trims' in the procedure's instruments")


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    spec = occurrence.step.spec
    voltmeter, trims = ctx.voltmeter(spec["instrument"]), ctx.trims()
    samples = int(ctx.values.resolve(occurrence, spec["samples"]))
    max_tries = int(ctx.values.resolve(occurrence, spec["max_tries"]))
    low, high = limits(spec, occurrence, ctx)
    resistor = spec["resistor"]
    label = term("resistor", resistor, ctx.lang)
    readings: list[float] = []
    tries = 0
    initial = None
    while True:
        volts = voltmeter.read_volts(samples)
        readings += volts
        value = math.fsum(volts) / len(volts)
        initial = value if initial is None else initial
        ctx.operator.show_reading(label, value, spec["unit"], low, high)
        ctx.emit(ReadingTaken(ctx.run_id, label, value, spec["unit"], low, high, tries))
        judged = judge(spec, occurrence, ctx, value, low, high)
        if judged.verdict == "pass" or (judged.verdict == "conditional" and judged.unknown_u) or tries >= max_tries:
            break
        ctx.checkpoint()
        trims.trim(resistor, value, low, high, spec["unit"])
        tries += 1
    measurement = judged.measurement(spec["name"], value, spec["unit"], low, high)
    if judged.verdict == "fail":
        noted = said("engine.not_trimmed", tries=tries)
    elif judged.unknown_u:
        noted = said("decision.unknown_u")
    elif judged.verdict == "conditional":
        noted = said("decision.within_guard_band", tries=tries)
    else:
        noted = None
    note, note_said = said_in(noted, ctx.lang) if noted is not None else ("", "")
    record = StepRecord(
        "failed" if judged.verdict == "fail" else "passed",
        measurements=[measurement],
        readings={spec["instrument"]: readings},
        note=note,
        note_said=note_said,
    )
    state: dict[str, Any] = {"resistor": resistor}
    if isinstance(trims, Restorable):
        state["instrument"] = trims.established()
    return Outcome(
        record,
        {"tries": tries, "initial": initial, "": value},
        {"initial": spec["unit"]},
        established=Established(TRIMS, TRIMS, True, state),
    )


def reestablish(stored: StoredState, ctx: Context) -> str:
    """The trims as the last adjust step left them: set back on an instrument that can (a simulated
    device's knobs), else the operator confirms nobody has turned them since (declined: the run stops)."""
    trims = ctx.trims()
    data = stored.state.data
    label = term("resistor", data["resistor"], ctx.lang)
    if "instrument" in data and isinstance(trims, Restorable):
        trims.reestablish(data["instrument"])
        return TRIMS
    prompt = _TEXTS[ctx.lang if ctx.lang in _TEXTS else "en"].format(path=stored.path, resistor=label)
    if not ctx.operator.confirm(prompt, key="resume.trims"):
        raise RunAborted(f"the operator could not confirm the trims as {stored.path} left them")
    return f"{TRIMS} (confirmed by the operator)"


_TEXTS = {
    "en": "Resuming: the trim resistors must be as step {path} left them ({resistor} last). "
    "Nobody has turned them since?",
    "ru": "Продолжение прогона: подстроечные резисторы должны быть такими, как их оставил шаг {path} "
    "(последним — {resistor}). Их никто не поворачивал?",
}


KIND = StepKind(
    "adjust",
    {
        "instrument": f.ident,
        "resistor": f.ident,
        "name": f.ident,
        "max_tries": f.count,
        "samples": f.count,
        "prompt": f.text,
        **LIMITS,
    },
    required=("instrument", "resistor", "name"),
    defaults={"max_tries": 25, "samples": 3, "unit": "V"},
    produces=produces,
    check=check,
    run=run,
    live=LiveView("adjust.html", ReadingTaken),
    establishes=lambda step: TRIMS,
    reestablish=reestablish,
)
