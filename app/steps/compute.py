"""`compute`: one of the named functions of `app.engine.functions` on named inputs; its outputs are
the step's fields. With ``calibration: {sensor, phase}`` its zero and scale also go into the
calibration history."""

from __future__ import annotations

from app.engine.functions import FUNCTIONS
from app.engine.plan import Occurrence
from app.engine.refusals import reason_of
from app.engine.values import MissingValue
from app.procedures import fields as f
from app.procedures.model import Ref, Step
from app.steps.kind import Checker, Context, Outcome, Produced, Scope, StepKind, ended_on
from app.storage.store import Calibration, StepRecord
from drivers.texts import said
from drivers.vocabulary import SENSORS


def produces(step: Step) -> Produced:
    function = FUNCTIONS.get(step.spec["function"])
    return Produced(False, frozenset(function.outputs) if function else frozenset())


def check(checker: Checker, step: Step, scope: Scope) -> None:
    spec = step.spec
    function = FUNCTIONS.get(spec["function"])
    if function is None:
        checker.bad(step.where, f"unknown function '{spec['function']}'; the functions are {', '.join(FUNCTIONS)}")
        return
    for name in spec["inputs"]:
        if name not in function.inputs:
            checker.bad(
                step.where, f"the function {function.name} has no input '{name}'; it takes {', '.join(function.inputs)}"
            )
    for name in function.inputs:
        if name not in spec["inputs"] and name not in function.optional:
            checker.bad(step.where, f"the function {function.name} needs the input '{name}'")
    given = function.together & set(spec["inputs"])
    if given and given != function.together:
        missing = ", ".join(sorted(function.together - given))
        checker.bad(step.where, f"the function {function.name} takes {missing} with {', '.join(sorted(given))}")
    for name in function.whole & set(spec["inputs"]):
        given = spec["inputs"][name]
        if not isinstance(given, Ref) or given.field is not None:
            checker.bad(
                step.where, f"the function {function.name} takes a step's every field as '{name}': $name, not {given}"
            )
    calibration = spec.get("calibration")
    if calibration is not None:
        if not function.calibration:
            checker.bad(step.where, f"the function {function.name} gives no calibration to record")
        if calibration.get("sensor") not in SENSORS:
            checker.bad(step.where, f"the calibration's sensor is one of {', '.join(SENSORS)}")
        if calibration.get("phase", "after") not in ("before", "after"):
            checker.bad(step.where, "the calibration's phase is 'before' or 'after' (trimming)")
        for key in calibration:
            if key not in ("sensor", "phase"):
                checker.bad(step.where, f"unknown calibration key '{key}'; use sensor and phase")


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    spec = occurrence.step.spec
    function = FUNCTIONS[spec["function"]]
    inputs = {
        name: _whole(occurrence, ctx, given) if name in function.whole else ctx.values.resolve(occurrence, given)
        for name, given in spec["inputs"].items()
    }
    if function.pools is not None:
        pooled, over = function.pools
        inputs[f"{pooled}_earlier"] = ctx.values.earlier(occurrence, spec["inputs"][pooled].name, over == "condition")
    if function.numbered:
        inputs["iteration"] = occurrence.loops[-1].index if occurrence.loops else 1
    try:
        outputs = function.run(**inputs)
    except (ValueError, TypeError, ArithmeticError) as error:
        return ended_on("failed", said("engine.of", what=function.name, reason=reason_of(error)), ctx.lang)
    calibrations = []
    if spec.get("calibration"):
        sensor, phase = spec["calibration"]["sensor"], spec["calibration"].get("phase", "after")
        for output, quantity in function.calibration.items():
            uncertainty_key = function.uncertainty.get(output)
            calibrations.append(
                Calibration(
                    sensor,
                    quantity,
                    float(outputs[output]),
                    function.outputs[output],
                    outputs.get(uncertainty_key) if uncertainty_key else None,
                    phase,
                )
            )
    return Outcome(StepRecord("passed", calibrations=calibrations), outputs, function.outputs)


def _whole(occurrence: Occurrence, ctx: Context, given: Ref) -> dict[str, object]:
    found = ctx.values.lookup(occurrence, given.name)
    if found is None:
        raise MissingValue(said("engine.missing_value", ref=str(given)))
    return dict(found)


KIND = StepKind(
    "compute",
    {"function": f.ident, "inputs": f.mapping_of(f.value), "name": f.ident, "calibration": f.mapping_of(f.value)},
    required=("function", "inputs", "name"),
    produces=produces,
    check=check,
    run=run,
)
