"""How a step or a loop is named to the operator and in a protocol: its title in the language asked,
else its kind's name with its id («измерение (u_x)»), so a procedure without titles still reads in
that language. The id stays the record's path, shown beside the name where a reader needs it."""

from __future__ import annotations

import re

from app.procedures.model import Procedure, Step, Text
from drivers.texts import term

_INDEX = re.compile(r"\[\d+\]")


def named(title: Text | None, kind: str, step_id: str, lang: str) -> str:
    if title is not None:
        return title.get(lang)
    return f"{term('kind', kind, lang)} ({step_id})"


def step_name(step: Step, lang: str) -> str:
    return named(step.title, step.kind, step.id, lang)


def path_name(procedure: Procedure | None, path: str, lang: str) -> str:
    """The name of the step a recorded path (``positions[2].u_x``) is an occurrence of; the path
    itself when the procedure is not known or no longer has that step."""
    if procedure is None:
        return path
    step_id = _INDEX.sub("", path).rsplit(".", 1)[-1]
    step = next((s for s in procedure.walk() if s.id == step_id), None)
    return step_name(step, lang) if step is not None else path


def untitled(procedure: Procedure) -> list[Step]:
    """The steps and loops an operator would see named by their kind and id, or in one language in
    both (a title given as one text, or in one language only): what `npo validate` warns of."""
    return [step for step in procedure.walk() if step.title is None or step.title.ru == step.title.en]
