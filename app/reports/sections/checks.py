"""A procedure the protocol has no section of its own for: every check it made, with its limits and
verdict."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from app.reports.runs import StageRun
from app.reports.sections.section import Section
from app.storage.store import Store


@dataclass(frozen=True)
class Checks:
    run: StageRun
    rows: list[dict[str, Any]]

    @property
    def verdict(self) -> str | None:
        """pass when no check failed, a conditional pass when one was; a failed check leaves the section
        incomplete, not failed."""
        verdicts = [row["verdict"] for row in self.rows]
        return None if "fail" in verdicts else "conditional" if "conditional" in verdicts else "pass"


class ChecksSection(Section):
    procedure: ClassVar[str | None] = None
    template = "_checks.html.j2"
    title = "section of checks"

    def build(self, store: Store, run: StageRun) -> Checks:
        rows = [
            {"path": path, **row}
            for path, named in run.measured.items()
            for row in named.values()
            if row["verdict"] is not None
        ]
        return Checks(run, rows)


SECTION = ChecksSection()
