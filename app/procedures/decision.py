"""Decision rules (ISO/IEC 17025:2017 §7.1.3, §7.8.6; ILAC-G8:09/2019) and the sources of limits.

A check's limits are its tolerance limits. The rule says where the acceptance limits lie:

- ``simple`` — simple acceptance, guard band w = 0: a value within its tolerance limits passes;
- ``guarded`` — guarded acceptance, w = U (the value's expanded uncertainty): a value within its
  limits by at least U passes; one within them by less than U — or one whose U is not known — is a
  *conditional pass* (ILAC-G8 §4.2.3): conformity is not shown at the coverage of U, so it is never
  reported as a plain pass.

A value beyond a tolerance limit fails under either rule: guarded acceptance guards against a false
acceptance; it never relaxes a rejection.

The rule of a check is its own ``rule:``, else its procedure's ``decision_rule:``, else its station
file's ``decision_rule:``, else simple acceptance (the origin is recorded with the verdict). Every
limit names its ``source:``: the device's specification, a laboratory instruction, or ``provisional``
(an invented limit, awaiting one of the two).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import yaml

from app.procedures import fields as f
from app.procedures.nodes import items, kind_name, scalar

RULES = ("simple", "guarded")
ORIGINS = ("step", "procedure", "station", "default")
"""Where a check's rule was chosen; ``default``: nowhere, simple acceptance."""
VERDICTS = ("pass", "conditional", "fail")
SOURCE_KINDS = ("specification", "instruction")
PROVISIONAL = "provisional"
COVERAGE_FACTOR = 2.0
"""k of a check's guard band when its ``coverage_factor:`` is not given (about 95 % for a normal
distribution with many degrees of freedom); the protocol prints the k used."""


@dataclass(frozen=True)
class Rule:
    name: str
    """simple or guarded."""
    origin: str
    """step, procedure, station or default."""


@functools.lru_cache(maxsize=64)
def chosen(step_rule: str | None, procedure_rule: str | None, station_rule: str | None) -> Rule:
    """The rule of a check: the most particular choice wins (the same few combinations for every check
    of a run: resolved once each)."""
    for name, origin in ((step_rule, "step"), (procedure_rule, "procedure"), (station_rule, "station")):
        if name is not None:
            return Rule(name, origin)
    return Rule("simple", "default")


def decide(value: float, low: float | None, high: float | None, rule: str, expanded_u: float | None) -> str:
    """pass, conditional or fail of ``value`` against its tolerance limits under ``rule``; ``expanded_u``
    is U (None: not known, which under guarded acceptance can show no conformity)."""
    if (low is not None and value < low) or (high is not None and value > high):
        return "fail"
    if rule == "simple":
        return "pass"
    if expanded_u is None:
        return "conditional"
    margin = min(value - low if low is not None else math.inf, high - value if high is not None else math.inf)
    return "pass" if margin >= expanded_u else "conditional"


def combined(verdicts: list[str | None], complete: bool) -> str:
    """A stage's verdict from its checks': fail when one failed; else incomplete unless every check
    was made (``complete``); else a conditional pass when one was conditional — a stage with a value in
    its guard band is not a plain pass — and pass when all passed."""
    if "fail" in verdicts:
        return "fail"
    if not complete or None in verdicts:
        return "incomplete"
    return "conditional" if "conditional" in verdicts else "pass"


def source_text(kind: str, reference: str = "") -> str:
    """The stored form of a limit's source: ``provisional``, ``specification: …``, ``instruction: …``."""
    return kind if kind == PROVISIONAL else f"{kind}: {reference}"


def split_source(stored: str | None) -> tuple[str | None, str]:
    """(kind, the document's reference) of a stored source; (None, "") for none."""
    if not stored:
        return None, ""
    kind, _, reference = stored.partition(": ")
    return kind, reference


def source(reader: f.Reader, node: yaml.Node) -> Any:
    """``source: provisional``, ``source: {specification: "ТУ …, п. 3.2"}`` or ``source: {instruction: "…"}``."""
    usage = (
        "a limit's source is 'provisional', {specification: <the device's specification, clause>} "
        "or {instruction: <the laboratory instruction, clause>}"
    )
    if isinstance(node, yaml.ScalarNode):
        if scalar(node) == PROVISIONAL:
            return PROVISIONAL
        return reader.bad(node, f"{usage}; found {kind_name(node)}")
    if not isinstance(node, yaml.MappingNode):
        return reader.bad(node, f"{usage}; found {kind_name(node)}")
    found = list(items(node, reader.source, reader.problems))
    if len(found) != 1:
        return reader.bad(node, f"{usage}: exactly one of {' or '.join(SOURCE_KINDS)}")
    kind, reference_node = found[0]
    if kind not in SOURCE_KINDS:
        return reader.bad(reference_node, f"unknown kind of source '{kind}'; {usage}")
    reference = scalar(reference_node) if isinstance(reference_node, yaml.ScalarNode) else None
    if not isinstance(reference, str) or not reference.strip():
        return reader.bad(
            reference_node, f"the {kind} needs its document and clause as text, found {kind_name(reference_node)}"
        )
    return source_text(kind, reference.strip())


def rule(reader: f.Reader, node: yaml.Node) -> Any:
    found = scalar(node) if isinstance(node, yaml.ScalarNode) else None
    if found not in RULES:
        return reader.bad(
            node,
            "a decision rule is 'simple' (simple acceptance, guard band w = 0) or 'guarded' "
            f"(guarded acceptance, w = U), found {kind_name(node)}",
        )
    return found


def coverage_factor(reader: f.Reader, node: yaml.Node) -> Any:
    value = f.number(reader, node)
    if isinstance(value, float) and not 1.0 <= value <= 20.0:
        return reader.bad(node, f"a coverage factor k is a number from 1 to 20, found {kind_name(node)}")
    return value
