"""The terminal's view of a run, in the run's language: step k of N, the loop position, a series'
remaining time, each check's value against its limits."""

from __future__ import annotations

from typing import TextIO

from app.engine.events import RunEvent, RunFinished, SeriesProgressed, StepFinished, StepStarted
from app.steps.registry import KINDS
from drivers.operator import TerminalLine
from drivers.texts import limits, number, quantity, term, text


class TerminalProgress:
    """Prints a run's events. ``line`` is the terminal the operator's dialogue writes to, shared so
    that a live line (a reading, a series' progress) is ended before anything else is printed."""

    def __init__(
        self, stream: TextIO | None = None, quiet: bool = False, lang: str = "en", line: TerminalLine | None = None
    ) -> None:
        self.line = line if line is not None else TerminalLine(stream)
        self.quiet, self.lang = quiet, lang

    def __call__(self, event: RunEvent) -> None:
        if self.quiet:  # the command prints its summary
            return
        if isinstance(event, StepStarted):
            # the step's name where the loops stand; its path is the record's, kept in the run's log
            loops = "".join(f"{name} {index}/{count} · " for name, index, count in event.loops)
            self._print(f"[{event.index}/{event.total}] {loops}{event.title}")
        elif isinstance(event, SeriesProgressed) and self.line.tty:
            p = event.progress
            seconds = f"{p.remaining_s:.0f} {term('unit', 's', self.lang)}" if p.remaining_s is not None else None
            left = text("terminal.series_left", self.lang, seconds=seconds) if seconds else ""
            self.line.live(
                text(
                    "terminal.series",
                    self.lang,
                    direction=term("direction", p.direction, self.lang),
                    travel=f"{p.travel_deg:.0f}°",
                    target=f"{p.target_deg:.0f}°",
                    angle=f"{number(p.angle_deg, 'arcmin', self.lang)}°",
                    trips=p.events,
                    left=left,
                ),
                width=120,
            )
        elif isinstance(event, StepFinished):
            self._finished(event)
        elif isinstance(event, RunFinished):
            status = term("status", event.status, self.lang)
            self._print(text("terminal.finished", self.lang, run_id=event.run_id, status=status))

    def _finished(self, event: StepFinished) -> None:
        detail = event.error or event.note
        # a check's value against its limits; a series' εN
        shown = [
            m
            for m in event.measurements
            if m.value is not None and (m.verdict or (KINDS[event.kind].shows_value and "." not in m.name))
        ]
        for m in shown:
            bounds = limits(m.low, m.high, m.unit, self.lang)
            verdict = f" {term('verdict', m.verdict, self.lang)}" if m.verdict else ""
            # the step's line above names a single value; the record's names tell several apart
            named = f"{m.name} = " if len(shown) > 1 else ""
            self._print(f"    {named}{quantity(m.value, m.unit, self.lang)}{f' [{bounds}]' if bounds else ''}{verdict}")
        if event.state != "passed" or detail:
            self._print(f"    → {term('status', event.state, self.lang)}{': ' + detail if detail else ''}")

    def _print(self, line: str) -> None:
        self.line.write(line + "\n")
        self.line.flush()
