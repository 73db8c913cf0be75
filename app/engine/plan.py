"""A procedure laid out as the flat list of step occurrences a run goes through.

Loops expand here (their lists are fixed once the parameters are), so a run knows from the start
that it is at step k of N and at position k of 72, and every occurrence has a path such as
`positions[12].series` that the database keys its records by, and the group it runs in (the unit a
resumed run restarts: a loop's iteration, or a `group` step).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from app.errors import NpoError
from app.procedures.model import Procedure, Ref, Step, Text, Where

GROUP = "group"
"""The kind of step that only marks its steps as a group (`app.steps.group`)."""
MAX_OCCURRENCES = 100_000
"""Steps one run may lay out: stage 3 of the method has 865 (72 positions of a dozen steps); a plan
over a hundred times longer is a mistake, or an attack on the console, and only ties the server up."""


class PlanTooLong(NpoError):
    """The expanded plan would exceed MAX_OCCURRENCES; ``where`` is the loop or step that overflows it."""

    def __init__(self, where: Where, count: int) -> None:
        self.where = where
        self.detail = (
            f"the plan would have {count:,} steps, beyond the maximum of {MAX_OCCURRENCES:,}; "
            "shorten the loops' lists or repeats"
        )
        super().__init__(f"{where}: {self.detail}")


@dataclass(frozen=True)
class LoopPosition:
    loop_id: str
    index: int
    """1-based iteration number, repeats included."""
    count: int
    scope: str
    """The path prefix of this iteration: values produced inside are visible only under it."""
    bindings: Mapping[str, Any]
    title: Text | None = None
    """The loop's title, for naming where the run is."""


@dataclass(frozen=True)
class Occurrence:
    path: str
    step: Step
    loops: tuple[LoopPosition, ...]
    group: str = ""
    """The group it runs in: steps that must run together in one physical state, restarted from the
    first when a run resumes in their middle. The outermost `group` step around it (its path), else
    the innermost loop iteration (``positions[5]``); "" for a step that is a unit of its own."""

    scopes: tuple[str, ...] = ("",)
    """The scopes its values are looked up in: the run's own (""), then each loop's iteration from the
    outermost in (`LoopPosition.scope`). Laid out with the plan, once an iteration: every `$` reference
    a step resolves walks them."""


def parameters_of(procedure: Procedure, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The procedure's parameters, the given ones in place of their defaults."""
    values = {name: parameter.default for name, parameter in procedure.parameters.items()}
    for name, value in (overrides or {}).items():
        if name not in values:
            raise NpoError(f"{procedure.source}: the procedure has no parameter '{name}'")
        values[name] = value
    return values


def _resolve_parameter(value: Any, parameters: Mapping[str, Any]) -> Any:
    if isinstance(value, Ref):
        if value.field is not None or value.name not in parameters:
            raise NpoError(f"{value.where}: a loop's values may refer only to parameters, not {value}")
        return parameters[value.name]
    return value


def _repeats(step: Step, parameters: Mapping[str, Any]) -> int:
    repeats = _resolve_parameter(step.spec["repeats"], parameters)
    if (
        isinstance(repeats, bool)
        or not isinstance(repeats, (int, float))
        or not float(repeats).is_integer()
        or repeats < 1
    ):
        raise NpoError(f"{step.where}: a loop's repeats must be a whole number of at least 1, not {repeats!r}")
    return int(repeats)


def _lists(step: Step, parameters: Mapping[str, Any]) -> list[list[Any]]:
    lists = []
    for name, given in step.spec["matrix"].items():
        values = _resolve_parameter(given, parameters)
        if isinstance(values, (int, float)) and not isinstance(values, bool):
            values = [values]  # a parameter given one number: the loop runs that one value
        if not isinstance(values, list):
            raise NpoError(f"{step.where}: the loop variable '{name}' needs a list of values")
        lists.append(values)
    return lists


def _count(step: Step, parameters: Mapping[str, Any]) -> int:
    """The loop's number of iterations, counted without building them."""
    rows = (
        math.prod(len(values) for values in _lists(step, parameters))
        if "matrix" in step.spec
        else len(step.spec["rows"])
    )
    return rows * _repeats(step, parameters)


def _size(steps: tuple[Step, ...], parameters: Mapping[str, Any]) -> int:
    return sum(
        (_count(step, parameters) if step.kind == "loop" else 1) * _size(step.steps, parameters) if step.steps else 1
        for step in steps
    )


def _iterations(step: Step, parameters: Mapping[str, Any]) -> list[dict[str, Any]]:
    spec = step.spec
    if "matrix" in spec:
        names = list(spec["matrix"])
        lists = [[_resolve_parameter(v, parameters) for v in values] for values in _lists(step, parameters)]
        rows = [dict(zip(names, combination)) for combination in itertools.product(*lists)]
    else:
        rows = [{k: _resolve_parameter(v, parameters) for k, v in row.items()} for row in spec["rows"]]
    repeats = _repeats(step, parameters)
    return [dict(row, repeat=repeat) for row in rows for repeat in range(1, repeats + 1)]


def expand(procedure: Procedure, parameters: Mapping[str, Any]) -> list[Occurrence]:
    """The plan; PlanTooLong, naming the largest top-level loop, when it would exceed MAX_OCCURRENCES
    (counted first: a product of three lists of a thousand values is a billion positions)."""
    sizes = [(_size((step,), parameters), step) for step in procedure.steps]
    total = sum(size for size, _ in sizes)
    if total > MAX_OCCURRENCES:
        raise PlanTooLong(max(sizes, key=lambda item: item[0])[1].where, total)
    plan: list[Occurrence] = []

    def visit(
        steps: tuple[Step, ...],
        prefix: str,
        loops: tuple[LoopPosition, ...],
        scopes: tuple[str, ...],
        group: str,
        marked: bool,
    ) -> None:
        """``marked``: inside a `group` step, which stays the group of everything in it."""
        for step in steps:
            path = f"{prefix}{step.id}"
            if not step.steps:  # a step without a body of its own (all but a loop or a group) runs as it is
                plan.append(Occurrence(path, step, loops, group, scopes))
                continue
            if step.kind == GROUP:  # its steps, once, under its path; it scopes no values
                visit(step.steps, path + ".", loops, scopes, group if marked else path, True)
                continue
            iterations = _iterations(step, parameters)
            for index, bindings in enumerate(iterations, start=1):
                scope = f"{path}[{index}]"
                position = LoopPosition(step.id, index, len(iterations), scope, bindings, step.title)
                visit(
                    step.steps, scope + ".", loops + (position,), scopes + (scope,), group if marked else scope, marked
                )

    visit(procedure.steps, "", (), ("",), "", False)
    return plan
