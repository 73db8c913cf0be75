"""What a run tells its displays (the terminal, the console) while it goes: typed, frozen events.

Every event carries the id of the run it belongs to (a campaign's stages are runs of their own). A
display is a `Listener`; one that fails is noted in the run's log once and never stops the run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Literal

from app.storage.store import Measurement
from drivers.protocols import Direction, SeriesProgress, Slope

Decision = Literal["paused", "on_error", "on_fail", "skip_reason"]
"""What the engine asks the operator about a step: what next after a pause, an error or a failure
(continue, retry, skip, abort), or the reason for skipping it."""


@dataclass(frozen=True)
class StepStarted:
    run_id: int
    index: int
    """1-based position of the occurrence in the run's plan."""
    total: int
    path: str
    kind: str
    title: str
    """The step's name in the run's language (`app.procedures.naming`)."""
    loops: tuple[tuple[str, int, int], ...]
    """(loop's name, iteration, iterations) from the outermost loop in."""


@dataclass(frozen=True)
class StepFinished:
    run_id: int
    index: int
    total: int
    path: str
    kind: str
    state: str
    error: str
    note: str
    seconds: float | None
    """How long the attempt took; None for a skip, where nothing ran."""
    measurements: tuple[Measurement, ...]


@dataclass(frozen=True)
class SeriesProgressed:
    """Where a running εN series is (a `series` step), as its platform drive reports it."""

    run_id: int
    progress: SeriesProgress


@dataclass(frozen=True)
class TripSeen:
    """One comparator trip of a running series, as the platform reported it."""

    run_id: int
    direction: Direction
    slope: Slope
    angle_deg: float


@dataclass(frozen=True)
class ReadingTaken:
    """One reading of an `adjust` step's trim loop, with its limits."""

    run_id: int
    label: str
    value: float
    unit: str
    low: float | None
    high: float | None
    tries: int


@dataclass(frozen=True)
class DecisionAsked:
    """The engine waits for the operator's word about ``path``: until `DecisionMade`, nothing runs."""

    run_id: int
    path: str
    decision: Decision


@dataclass(frozen=True)
class DecisionMade:
    run_id: int
    path: str
    decision: Decision
    answer: str


@dataclass(frozen=True)
class GroupRestarted:
    """A resumed run restarts the group it was interrupted in from its first step: the attempts made
    in it so far are superseded (kept, never counted)."""

    run_id: int
    group: str
    interrupted: str
    """The step the run had reached."""
    superseded: int


@dataclass(frozen=True)
class StateReestablished:
    """Before it goes on, a resumed (or continued) run has set again a state the next steps rely on."""

    run_id: int
    key: str
    path: str
    """The step that had set it."""
    what: str


@dataclass(frozen=True)
class RunFinished:
    run_id: int
    status: str
    """passed, failed, aborted, or interrupted (the process is stopping: it can be resumed)."""
    counts: Mapping[str, int]
    """State → how many steps ended in it (their last attempt)."""


RunEvent = (
    StepStarted
    | StepFinished
    | SeriesProgressed
    | TripSeen
    | ReadingTaken
    | DecisionAsked
    | DecisionMade
    | GroupRestarted
    | StateReestablished
    | RunFinished
)
Listener = Callable[[RunEvent], None]
