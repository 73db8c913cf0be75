"""What a section of the protocol's results is, in one class: the procedure it reports, the step
values it reads (checked against the procedure before a run, so a renamed step is an error then, not
a blank protocol later), its data builder, its template, its plots and its uncertainty budgets."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from app.maths.uncertainty import Budget
from app.procedures.model import Procedure, Step, Where
from app.reports.labels import Labels
from app.reports.runs import StageRun
from app.steps.registry import KINDS
from app.storage.store import Store

BudgetListing = tuple[Budget | None, str] | tuple[Budget | None, str, Any]
"""A budget a protocol lists in full, what it is of, and optionally its Monte Carlo validation
(`app.maths.error_budgets.PsiEvaluation`), which the template prints beside it."""


@dataclass(frozen=True)
class Reads:
    """A step value a section reads from a run: the step at ``path`` (its loops' ids, then its own,
    dotted: ``conditions.series``) of ``kind``, named ``name`` (a check: the name of its measurement),
    and the fields of it the section uses (a loop: its variables)."""

    path: str
    kind: str
    name: str = ""
    fields: tuple[str, ...] = ()

    def at(self, scope: str = "") -> str:
        """The step's path in a run, inside the loop iteration ``scope`` (``conditions[3]``)."""
        own = self.path.rsplit(".", 1)[-1]
        return f"{scope}.{own}" if scope else self.path

    def value(self, field: str = "") -> str:
        """The stored name of its value (``field`` "": the main one), one of those declared."""
        if field and field not in self.fields:
            raise ValueError(f"{self.path}: the section does not declare that it reads '{field}'")
        return f"{self.name}.{field}" if field else self.name


def _find(steps: Sequence[Step], path: str) -> Step | None:
    head, _, rest = path.partition(".")
    step = next((s for s in steps if s.id == head), None)
    if step is None or not rest:
        return step
    return _find(step.steps, rest)


def _stored_name(step: Step) -> str:
    """The name a step's value is stored under: its ``name``, or for a check the value it checks."""
    if KINDS[step.kind].failure_is_result:
        return str(step.spec.get("name") or str(step.spec["value"]).lstrip("$"))
    return str(step.spec.get("name", ""))


def unread(procedure: Procedure, reads: Sequence[Reads], section: str) -> list[tuple[Where, str]]:
    """Where ``procedure`` lacks what ``section`` reads: each missing step, kind, name or field."""
    problems = []
    for read in reads:
        step = _find(procedure.steps, read.path)
        if step is None:
            problems.append(
                (
                    Where(procedure.source, 1, 1),
                    f"the protocol's {section} reads the step '{read.path}', which is missing",
                )
            )
            continue
        what = f"the protocol's {section} reads '{read.path}' as {read.kind}"
        if step.kind != read.kind:
            problems.append((step.where, f"{what}, not {step.kind}"))
            continue
        if read.kind == "loop":
            rows = step.spec.get("rows") or [{}]
            variables = set(step.spec["matrix"]) if "matrix" in step.spec else set(rows[0])
            missing = [name for name in read.fields if name not in variables]
        else:
            if _stored_name(step) != read.name:
                problems.append((step.where, f"{what} named '{read.name}', not '{_stored_name(step)}'"))
                continue
            produced = KINDS[step.kind].produces(step)
            # a numbered field (pair_N_deg) is given when its first one is
            missing = [name for name in read.fields if produced is None or not produced.has(name.replace("_N_", "_1_"))]
        if missing:
            problems.append((step.where, f"{what}, with {', '.join(missing)}, which it does not give"))
    return problems


class Section(ABC):
    """One section of the results: ``procedure`` is the id of the procedure it reports (None: any
    that has no section of its own), ``template`` its Jinja2 template in app/reports/templates/."""

    procedure: ClassVar[str | None]
    template: ClassVar[str]
    title: ClassVar[str]
    """How an author of procedures is told about it: "stage 2 section"."""
    parameters: ClassVar[tuple[str, ...]] = ()
    """The procedure's parameters it reads."""

    def reads(self, procedure: Procedure) -> list[Reads]:
        """The step values it reads of ``procedure``."""
        return []

    def check(self, procedure: Procedure) -> list[tuple[Where, str]]:
        problems = unread(procedure, self.reads(procedure), self.title)
        for name in self.parameters:
            if name not in procedure.parameters:
                problems.append(
                    (
                        Where(procedure.source, 1, 1),
                        f"the protocol's {self.title} reads the parameter '{name}', which is missing",
                    )
                )
        return problems

    @abstractmethod
    def build(self, store: Store, run: StageRun) -> Any:
        """The section's data, read from the stored run."""

    def plots(self, data: Any, labels: Labels) -> dict[str, str | None]:
        """Its plots as SVG (None: not drawn), by the names its template uses."""
        return {}

    def budgets(self, data: Any, labels: Labels) -> list[BudgetListing]:
        """The uncertainty budgets it lists in full, each with what it is the budget of (and, where it
        has one, its Monte Carlo validation)."""
        return []

    def verdict(self, data: Any) -> str | None:
        """pass, fail, or None (incomplete): the conclusion's line of the section."""
        return str(data.verdict) if data.verdict is not None else None
