"""The run loop: each occurrence in order, committed before the next, resumable, torn down always."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from app.engine import resumption
from app.engine.controls import Controls, Interrupted, RunAborted, Stopped
from app.engine.events import (
    Decision,
    DecisionAsked,
    DecisionMade,
    GroupRestarted,
    Listener,
    RunEvent,
    RunFinished,
    StateReestablished,
    StepFinished,
    StepStarted,
)
from app.engine.plan import Occurrence, expand
from app.engine.values import MissingValue, Values, from_measurements, to_measurements
from app.errors import NpoError
from app.procedures.model import Procedure
from app.procedures.naming import named, step_name
from app.steps.kind import Context, Outcome, ended_on
from app.steps.registry import KINDS
from app.storage.store import StepRecord, Store, count_states, now_iso
from drivers.errors import DriverError, said_of
from drivers.operator import OperatorAbort
from drivers.protocols import Instrument, Operator, SafeState
from drivers.texts import Said, operator_words, render, said, said_in, said_term, text, verbatim


class NotReestablished(NpoError):
    """A state the next steps rely on could not be set again (an instrument does not answer, the
    operator did not confirm): the run stays interrupted, to be resumed when it can be. ``said``: why,
    as the catalogue says it (the message is its English)."""

    def __init__(self, what: Said) -> None:
        super().__init__(render(what, "en"))
        self.said = what


@dataclass
class RunResult:
    run_id: int
    status: str
    counts: dict[str, int]


class Engine:
    def __init__(
        self,
        procedure: Procedure,
        store: Store,
        run_id: int,
        instruments: Mapping[str, Instrument],
        operator: Operator,
        *,
        parameters: Mapping[str, Any],
        site: Mapping[str, float],
        calibration: Mapping[str, float] | None = None,
        device_serial: str,
        lang: str = "ru",
        listener: Listener | None = None,
        controls: Controls | None = None,
        run_child: Callable[[Occurrence, Engine], str] | None = None,
        resumed: bool = False,
        station_rule: str | None = None,
        accuracy: Mapping[str, float] | None = None,
        uncertainty: Mapping[str, float] | None = None,
    ) -> None:
        """``resumed``: the run (or the campaign it is a stage of) is resumed in a new process: before
        its first step, the state the next steps rely on is set again (`app.engine.resumption`).
        ``station_rule``: the station file's decision rule (`app.procedures.decision`); ``accuracy``: the
        hand-read instruments' stated accuracy as standard uncertainties (`app.station.accuracy_u_deg`);
        ``uncertainty``: the figures of the run's budgets (`app.maths.error_budgets.UNCERTAINTY_FIELDS`)."""
        self.procedure, self.store, self.run_id = procedure, store, run_id
        self.reestablish_pending = resumed
        self.instruments, self.operator, self.lang = instruments, operator, lang
        self.device_serial = device_serial
        self.listener: Listener = listener or (lambda event: None)
        self.controls = controls or Controls()
        self.run_child = run_child
        self.values = Values(parameters, site, calibration, accuracy, uncertainty)
        self._listener_failed = False
        self.plan = expand(procedure, parameters)
        self.ctx = Context(
            run_id,
            instruments,
            operator,
            self.values,
            lang,
            self.emit,
            self.controls.checkpoint,
            self._run_child,
            procedure.decision_rule,
            station_rule,
        )

    def emit(self, event: RunEvent) -> None:
        """Tell the displays; a display that fails is noted once and never stops the run."""
        try:
            self.listener(event)
        except Exception as error:
            if not self._listener_failed:
                self._listener_failed = True
                self._log("warning", said("engine.display_failed", error=verbatim(repr(error), "en")))

    def run(self) -> RunResult:
        """Every occurrence not yet finished, in order; `Stopped` leaves the run interrupted (torn
        down, its lock released) and is raised again for the caller to end the process."""
        finished = self._restart_interrupted_group(self.store.finished_steps(self.run_id))
        self.attempts = self.store.attempts(self.run_id)
        status = "passed"
        stopped: Stopped | None = None
        unset: NotReestablished | None = None
        try:
            for index, occurrence in enumerate(self.plan, start=1):
                self.values.bind(occurrence)
                if occurrence.path in finished:
                    self._restore(occurrence, finished[occurrence.path])
                    continue
                self._run_occurrence(index, occurrence)
        except RunAborted as reason:
            status = "aborted"
            if reason.said is not None:
                self._log("abort", reason.said)
            else:
                self.store.log(self.run_id, "abort", str(reason) or self._text("engine.abort_note"))
        except Stopped as stop:
            status, stopped = "interrupted", stop
        except NotReestablished as failure:
            status, unset = "interrupted", failure
        finally:
            self.teardown()
        counts = count_states(self.store.final_states(self.run_id).values())
        if status == "interrupted":
            assert stopped is not None or unset is not None, "interrupted by one or the other"
            why = said("engine.stopped", detail=verbatim(str(stopped), "en")) if unset is None else unset.said
            self._log("interrupt", said("engine.interrupted", why=why))
            self.store.interrupt_run(self.run_id)
            self.emit(RunFinished(self.run_id, status, counts))
            if stopped is not None:
                raise stopped
            assert unset is not None, "interrupted by one or the other"
            raise unset
        if status != "aborted" and (counts.get("failed") or counts.get("error")):
            status = "failed"
        self.store.finish_run(self.run_id, status)
        self.emit(RunFinished(self.run_id, status, counts))
        return RunResult(self.run_id, status, counts)

    def _restart_interrupted_group(self, finished: dict[str, int]) -> dict[str, int]:
        """Supersede what was done of the group the run was interrupted in, so it restarts from its
        first step; the finished steps that remain."""
        first = resumption.interrupted_group(self.plan, finished, self.store.final_states(self.run_id))
        if first is None:
            return finished
        superseded = self.store.restart_group(self.run_id, first.group, first.path)
        self.operator.show(resumption.text(self.lang, "restarted", group=first.group, path=first.path))
        self.emit(GroupRestarted(self.run_id, first.group, first.path, superseded))
        return self.store.finished_steps(self.run_id)

    def take_reestablishment(self) -> bool:
        """Hand the setting again of the state over to an included run, whose steps come next."""
        pending, self.reestablish_pending = self.reestablish_pending, False
        return pending

    def _reestablish(self, index: int) -> None:
        """The bench made safe (a run killed mid-series leaves a real platform turning), then the
        states the next steps rely on set again, in the order they were set (`app.engine.resumption`)."""
        self.reestablish_pending = False
        self.teardown()
        states = resumption.to_reestablish(
            self.store.established_states(self.store.campaign_runs(self.run_id)),
            self.run_id,
            self.procedure.instruments,
            resumption.set_by_themselves(self.plan[index - 1 :]),
            self.instruments,
        )
        if not states:
            return
        self.operator.show(resumption.text(self.lang, "setting"))
        for stored in states:
            reestablish = KINDS[stored.kind].reestablish
            assert reestablish is not None, "to_reestablish keeps the kinds that can"
            try:
                what = reestablish(stored, self.ctx)
            except (DriverError, OperatorAbort) as error:
                raise NotReestablished(
                    said("engine.not_reestablished", path=stored.path, state=stored.state.key, error=said_of(error))
                ) from None
            self.store.log(self.run_id, "resume", f"set again: {what}, as {stored.path} (run {stored.run_id}) left it")
            self.operator.show(resumption.text(self.lang, "set", what=what, path=stored.path))
            self.emit(StateReestablished(self.run_id, stored.state.key, stored.path, what))

    def _run_child(self, occurrence: Occurrence) -> str:
        if self.run_child is None:
            raise MissingValue(said("engine.cannot_include"))
        return self.run_child(occurrence, self)

    def _restore(self, occurrence: Occurrence, step_id: int) -> None:
        name = occurrence.step.spec.get("name")
        if name and KINDS[occurrence.step.kind].produces(occurrence.step) is not None:
            produced = from_measurements(name, self.store.step_measurements(step_id))
            if produced:
                self.values.put(occurrence, name, produced)

    def _run_occurrence(self, index: int, occurrence: Occurrence) -> None:
        step = occurrence.step
        while True:
            if self._checkpoint_between_steps(index, occurrence) == "skip":
                return
            if self.reestablish_pending and not KINDS[step.kind].includes:
                self._reestablish(index)  # an included run, whose steps come next, does it itself
            self.emit(
                StepStarted(
                    self.run_id,
                    index,
                    len(self.plan),
                    occurrence.path,
                    step.kind,
                    step_name(step, self.lang),
                    tuple(
                        (named(loop.title, "loop", loop.loop_id, self.lang), loop.index, loop.count)
                        for loop in occurrence.loops
                    ),
                )
            )
            started, clock = now_iso(), time.monotonic()
            outcome = self._attempt(occurrence)
            record = outcome.record
            record.established = outcome.established
            name = step.spec.get("name")
            if outcome.produced is not None and name:
                limited = {m.name for m in record.measurements}
                record.measurements = record.measurements + [
                    m for m in to_measurements(name, outcome.produced, outcome.units) if m.name not in limited
                ]
            step_id = self._record(occurrence, started, record)
            if outcome.produced is not None and name and record.state in ("passed", "failed"):
                self.values.put(occurrence, name, outcome.produced)
            self.emit(
                StepFinished(
                    self.run_id,
                    index,
                    len(self.plan),
                    occurrence.path,
                    step.kind,
                    record.state,
                    record.error,
                    record.note,
                    time.monotonic() - clock,
                    tuple(record.measurements),
                )
            )
            if outcome.stopped is not None:
                raise outcome.stopped
            if outcome.operator_gone:
                raise RunAborted(f"{occurrence.path}: {record.note}")
            if record.state == "aborted":
                if self._after_interruption(index, occurrence, noted(record)) == "skip":
                    return
                continue
            path = occurrence.path
            if record.state == "error":
                prompt = self._text("engine.on_error", step=self._title(occurrence), error=record.error)
                choice = self._decide(occurrence, "on_error", prompt, ("retry", "skip", "abort"))
                if choice == "retry":
                    self._log("retry", said("engine.retried", path=path, why=erred(record)), step_id)
                    continue
                if choice == "skip":
                    self._skip(index, occurrence, erred(record))
                    return
                raise self._aborted(said("engine.aborted_error", path=path, error=erred(record)))
            if record.state == "failed":
                policy = step.spec.get("on_fail", "ask")
                if policy == "abort":
                    raise self._aborted(said("engine.aborted_check", path=path))
                if policy == "ask":
                    why_said = (
                        erred(record) if record.error else noted(record) if record.note else said("engine.step_failed")
                    )
                    why = render(why_said, self.lang)
                    prompt = self._text("engine.on_fail", step=self._title(occurrence), why=why)
                    choice = self._decide(occurrence, "on_fail", prompt, ("next", "retry", "abort"))
                    if choice == "retry":
                        self._log("retry", said("engine.retried", path=path, why=why_said), step_id)
                        continue
                    if choice == "abort":
                        raise self._aborted(said("engine.aborted_fail", path=path, why=why_said))
            return

    def _record(self, occurrence: Occurrence, started: str, record: StepRecord) -> int:
        attempt = self.attempts.get(occurrence.path, 0) + 1
        step_id = self.store.record_step(
            self.run_id, occurrence.path, occurrence.step.kind, attempt, started, record, self.device_serial
        )
        self.attempts[occurrence.path] = attempt
        return step_id

    def _attempt(self, occurrence: Occurrence) -> Outcome:
        run = KINDS[occurrence.step.kind].run
        assert run is not None, "the plan holds no step of a kind that does not run (a loop)"
        try:
            return run(occurrence, self.ctx)
        except Interrupted as interruption:
            why = said("engine.pause_note" if interruption.reason == "pause" else "engine.abort_note")
            note, note_said = said_in(why, self.lang)
            return Outcome(StepRecord("aborted", note=note, note_said=note_said))
        except KeyboardInterrupt:
            note, note_said = said_in(said("engine.ctrl_c"), self.lang)
            return Outcome(StepRecord("aborted", note=note, note_said=note_said))
        except Stopped as stop:
            if KINDS[occurrence.step.kind].includes:
                raise  # the included run recorded its own step as interrupted
            return Outcome(StepRecord("aborted", note=f"interrupted: {stop}"), stopped=stop)
        except OperatorAbort as gone:
            note, note_said = said_in(said("engine.no_answer", detail=verbatim(str(gone))), self.lang)
            return Outcome(StepRecord("aborted", note=note, note_said=note_said), operator_gone=True)
        except DriverError as error:
            events = [(e.direction, e.slope, e.angle_deg) for e in getattr(error, "events", ()) or ()]
            return ended_on("error", error.said, self.lang, events=events)
        except MissingValue as error:
            return ended_on("failed", error.said, self.lang)

    def _checkpoint_between_steps(self, index: int, occurrence: Occurrence) -> str | None:
        request = self.controls.take()
        if request == "abort":
            raise self._aborted(said("engine.abort_note"))
        if request == "pause":
            return self._after_interruption(index, occurrence, said("engine.pause_note"))
        return None

    def _after_interruption(self, index: int, occurrence: Occurrence, why: Said) -> str:
        """Teardown, then the operator's word: repeat the step, skip it (with a reason), or abort."""
        path, note = occurrence.path, render(why, self.lang)
        self._log("pause", said("engine.paused_log", path=path, note=why))
        self.teardown()
        prompt = self._text("engine.paused", step=self._title(occurrence), note=note)
        choice = self._decide(occurrence, "paused", prompt, ("retry", "skip", "abort"))
        if choice == "abort":
            raise self._aborted(said("engine.aborted_after", path=path, note=why))
        self._log("resume", said("engine.chose", path=path, choice=said_term("choice", choice)))
        self.reestablish_pending = True  # the teardown undid what the next steps rely on (SA1 at «a»)
        if choice == "skip":
            self._skip(index, occurrence, why)
        return choice

    def _log(self, kind: str, what: Said, step_id: int | None = None) -> None:
        """An entry of the run's log in the run's language, recorded with what it says."""
        message, recorded_said = said_in(what, self.lang)
        self.store.log(self.run_id, kind, message, step_id, recorded_said)

    def _aborted(self, why: Said) -> RunAborted:
        """The run ends for the reason ``why``, said in the run's language and logged with what it says."""
        return RunAborted(render(why, self.lang), why)

    def _text(self, key: str, **values: object) -> str:
        """A text of the catalogue in the run's language: what the engine asks and what it writes
        into the record is in the language of the run, as the operator's own notes are."""
        return text(key, self.lang, **values)

    def _title(self, occurrence: Occurrence) -> str:
        """How the operator is told which step (`app.procedures.naming`)."""
        return step_name(occurrence.step, self.lang)

    def _skip(self, index: int, occurrence: Occurrence, why: Said) -> None:
        reason = self._decide(occurrence, "skip_reason", self._text("engine.skip_reason", step=self._title(occurrence)))
        because = operator_words(reason) if reason else why
        note, note_said = said_in(because, self.lang)
        entry, entry_said = said_in(said("engine.skipped", path=occurrence.path, reason=because), self.lang)
        self._record(
            occurrence,
            now_iso(),
            StepRecord("skipped", note=note, note_said=note_said, log=[("skip", entry, entry_said)]),
        )
        self.emit(
            StepFinished(
                self.run_id,
                index,
                len(self.plan),
                occurrence.path,
                occurrence.step.kind,
                "skipped",
                "",
                reason,
                None,
                (),
            )
        )

    def _decide(self, occurrence: Occurrence, decision: Decision, prompt: str, choices: tuple[str, ...] = ()) -> str:
        """The operator's word on the step: one of ``choices``, or a free text (a reason) without them.
        The displays are told the engine waits (`DecisionAsked`) until it has the answer."""
        self.emit(DecisionAsked(self.run_id, occurrence.path, decision))
        key = f"engine.{decision}"
        try:
            answer = (
                self.operator.ask_choice(prompt, list(choices), key=key)
                if choices
                else self.operator.ask_text(prompt, key=key)
            )
        except OperatorAbort as gone:
            raise RunAborted(f"the operator did not answer: {gone}") from None
        self.emit(DecisionMade(self.run_id, occurrence.path, decision, answer))
        return answer

    def teardown(self) -> None:
        """Whatever happened, the bench is left safe: each instrument that can be made safe
        (`drivers.protocols.SafeState`) is, in the order of its ``safe_priority`` (the platform
        stopped, then SA1 to «a»); one that fails is logged and the others still made safe."""
        safe = [(name, driver) for name, driver in self.instruments.items() if isinstance(driver, SafeState)]
        for name, driver in sorted(safe, key=lambda item: item[1].safe_priority):
            try:
                driver.make_safe()
            except (DriverError, OSError) as error:
                self._log("warning", said("engine.teardown_failed", instrument=name, error=said_of(error)))


def noted(record: StepRecord) -> Said:
    """What a record's note says: as recorded (`drivers.texts.recorded`), else its text."""
    return json.loads(record.note_said) if record.note_said else verbatim(record.note)


def erred(record: StepRecord) -> Said:
    """What a record's error says: as recorded (`drivers.texts.recorded`), else its text."""
    return json.loads(record.error_said) if record.error_said else verbatim(record.error)
