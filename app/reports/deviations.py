"""Deviations from the procedure, as ISO/IEC 17025 §7.8.2.1 n) asks: what did not go as written.

- every step attempt that did not pass, but a ``check`` out of its limits (that is a result, and the
  results tables show it), with the reason the operator gave or the error, and whether it was retried;
- the operator's notes on steps that passed;
- the groups of steps a resumed run restarted from their first step, and when (the attempts made in
  them before are kept in the record but superseded: neither results nor deviations);
- the run log's warnings, pauses, interruptions, resumptions, aborts and errors (its retries and
  skips are the attempts above, told once).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from app.reports.runs import StageRun
from app.steps.registry import KINDS

LOG_KINDS = ("warning", "note", "pause", "interrupt", "resume", "abort", "error")


@dataclass(frozen=True)
class StepDeviation:
    run_id: int
    path: str
    attempt: int
    state: str
    reason: str
    retried: bool
    reason_said: str | None = None
    """What the reason says, if it is the step's error or note recorded with its catalogue form (schema 11, 10)."""


@dataclass(frozen=True)
class Note:
    run_id: int
    path: str
    note: str
    note_said: str | None = None


@dataclass(frozen=True)
class LogEntry:
    run_id: int
    at: str
    kind: str
    path: str | None
    message: str
    said: str | None = None


@dataclass(frozen=True)
class Restart:
    """A group a resumed run restarted from its first step."""

    run_id: int
    group: str
    interrupted: str
    """The step the run had reached when it was interrupted."""
    at: str
    superseded: int
    """How many attempts made in the group before were superseded."""


@dataclass(frozen=True)
class Deviations:
    steps: list[StepDeviation]
    notes: list[Note]
    log: list[LogEntry]
    restarts: list[Restart] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.steps or self.notes or self.log or self.restarts)


def deviations(runs: list[StageRun]) -> Deviations:
    steps, notes, log, restarts = [], [], [], []
    for run in runs:
        current = [step for step in run.info["steps"] if step["superseded_by"] is None]
        last = {}
        for step in current:
            last[step["path"]] = max(last.get(step["path"], 0), step["attempt"])
        for step in current:
            reason = step["error"] or step["note"]
            if step["state"] == "passed":
                if step["note"]:
                    notes.append(Note(run.run_id, step["path"], step["note"], step["note_said"]))
                continue
            if step["state"] == "failed" and KINDS[step["kind"]].failure_is_result:
                continue
            steps.append(
                StepDeviation(
                    run.run_id,
                    step["path"],
                    step["attempt"],
                    step["state"],
                    reason,
                    step["attempt"] < last[step["path"]],
                    step.get("error_said") if step["error"] else step["note_said"],
                )
            )
        log.extend(
            LogEntry(run.run_id, entry["at"], entry["kind"], entry["step_path"], entry["message"], entry["said"])
            for entry in run.info["log"]
            if entry["kind"] in LOG_KINDS
        )
        restarts.extend(
            Restart(run.run_id, row["group_path"], row["interrupted"], row["at"], row["superseded"])
            for row in run.info["restarts"]
        )
    return Deviations(steps, notes, log, restarts)
