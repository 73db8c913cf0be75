"""A loaded procedure: plain frozen data, every piece knowing where in its file it came from."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

LANGS = ("ru", "en")


@dataclass(frozen=True)
class Where:
    source: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.source}:{self.line}:{self.column}"


@dataclass(frozen=True)
class Text:
    """An operator text in Russian and English; either may stand in for the other."""

    ru: str
    en: str

    def get(self, lang: str) -> str:
        return self.ru if lang == "ru" else self.en


@dataclass(frozen=True)
class Ref:
    """``$name`` or ``$name.field``: a parameter, a loop variable or a value a step produced."""

    name: str
    field: str | None
    where: Where

    def __str__(self) -> str:
        return f"${self.name}" + (f".{self.field}" if self.field else "")


@dataclass(frozen=True)
class Parameter:
    name: str
    default: Any
    unit: str
    title: Text | None
    where: Where


@dataclass(frozen=True)
class Step:
    id: str
    kind: str
    where: Where
    title: Text | None
    spec: Mapping[str, Any]
    """The kind's own fields, validated; references are `Ref`, texts are `Text`."""
    steps: tuple[Step, ...] = ()
    """The body of a `loop`, or the steps of an included procedure."""


@dataclass(frozen=True)
class Procedure:
    id: str
    version: str
    title: Text
    description: Text | None
    instruments: tuple[str, ...]
    parameters: Mapping[str, Parameter]
    steps: tuple[Step, ...]
    source: str
    text: str
    sha256: str
    children: Mapping[str, Procedure] = field(default_factory=dict)
    """Procedures a campaign runs, by step id."""
    decision_rule: str | None = None
    """The decision rule of its checks unless a check chooses its own (`app.procedures.decision`)."""

    def walk(self) -> Iterator[Step]:
        def visit(steps: tuple[Step, ...]) -> Iterator[Step]:
            for step in steps:
                yield step
                yield from visit(step.steps)

        yield from visit(self.steps)
