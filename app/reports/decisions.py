"""The protocol's statement of its decision rules (ISO/IEC 17025:2017 §7.8.6; ILAC-G8:09/2019): per
check of every run, its limits, their source, the rule its values were judged by and where that rule
was chosen, the largest U, and how many of its values passed, passed conditionally or failed.

The rows come from the verdicts as recorded (schema 9 keeps the rule, U, k and the source with each
one); a verdict recorded before that has no rule of its own and is said so.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from app.procedures.decision import PROVISIONAL, VERDICTS, split_source
from app.reports.runs import StageRun

_INDEX = re.compile(r"\[\d+\]")


@dataclass
class Decision:
    run: StageRun
    step: str
    """The check's step id, as the procedure names it (its loop's iterations counted together)."""
    name: str
    unit: str
    low: float | None
    high: float | None
    source_kind: str | None
    source_reference: str
    rule: str | None
    """simple, guarded; None: recorded before the rules were."""
    origin: str | None
    largest_u: float | None = None
    coverage_factor: float | None = None
    unknown_u: int = 0
    """Values judged without a known U."""
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(VERDICTS, 0))

    def title(self, lang: str) -> str:
        if self.run.procedure is not None:
            return self.run.step_name(self.step, lang)
        return self.name


@dataclass(frozen=True)
class Decisions:
    rows: list[Decision]

    @property
    def rules(self) -> list[tuple[str, list[str]]]:
        """Each rule in use with the places it was chosen, simple acceptance first."""
        found: dict[str, dict[str, None]] = {}
        for row in self.rows:
            if row.rule is not None:
                found.setdefault(row.rule, {})[row.origin or "default"] = None
        return [(rule, list(found[rule])) for rule in ("simple", "guarded") if rule in found]

    @property
    def one_rule(self) -> bool:
        """Every check followed the same rule chosen in the same place: the words above say it once."""
        return len({(row.rule, row.origin) for row in self.rows}) == 1

    @property
    def guarded(self) -> bool:
        return any(row.rule == "guarded" for row in self.rows)

    @property
    def unrecorded(self) -> bool:
        return any(row.rule is None for row in self.rows)

    @property
    def provisional(self) -> bool:
        return any(row.source_kind == PROVISIONAL for row in self.rows)

    @property
    def unknown_u(self) -> bool:
        return any(row.unknown_u for row in self.rows if row.rule == "guarded")


def decisions(runs: Sequence[StageRun]) -> Decisions:
    grouped: dict[tuple[object, ...], Decision] = {}
    for run in runs:
        for path, named in run.measured.items():
            for row in named.values():
                if row["verdict"] is None:
                    continue
                step = _INDEX.sub("", path).rsplit(".", 1)[-1]
                source_kind, reference = split_source(row.get("limit_source"))
                key = (
                    run.run_id,
                    step,
                    row["name"],
                    row["low"],
                    row["high"],
                    row.get("limit_source"),
                    row.get("decision_rule"),
                )
                decision = grouped.get(key)
                if decision is None:
                    decision = grouped[key] = Decision(
                        run,
                        step,
                        row["name"],
                        row["unit"],
                        row["low"],
                        row["high"],
                        source_kind,
                        reference,
                        row.get("decision_rule"),
                        row.get("rule_origin"),
                    )
                decision.counts[row["verdict"]] = decision.counts.get(row["verdict"], 0) + 1
                expanded_u = row.get("expanded_uncertainty")
                if expanded_u is None:
                    decision.unknown_u += 1
                elif decision.largest_u is None or expanded_u > decision.largest_u:
                    decision.largest_u, decision.coverage_factor = expanded_u, row.get("coverage_factor")
    return Decisions(list(grouped.values()))
