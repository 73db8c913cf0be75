"""The station's one active run, kept in the server: it survives the browser closing, and every page
(a reload, a second tab, another operator's screen) shows the same run.

`RunManager.start` and `resume` open the bench and record the run in the request's thread (so a
station fault is told on the start page), then run the engine in a worker thread. The engine's
listener and the `WebOperator` update one `LiveRun`, and every change bumps `version`; the pages
poll `version` and render `snapshot()`.
"""

from __future__ import annotations

import json
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from app.engine.controls import Controls, Stopped
from app.engine.events import (
    Decision,
    DecisionAsked,
    DecisionMade,
    GroupRestarted,
    RunEvent,
    RunFinished,
    StepFinished,
    StepStarted,
)
from app.engine.plan import Occurrence, expand, parameters_of
from app.errors import NpoError
from app.procedures.model import Procedure
from app.procedures.naming import step_name
from app.procedures.parameters import ParameterError, override_value
from app.session import Bench, Session, resumable, stored_procedure, trims
from app.station import Station
from app.steps.kind import LiveView
from app.steps.registry import KINDS
from app.storage.connection import is_server
from app.storage.store import FINISHED_STATES, Store
from app.web.accounts import Accounts
from app.web.lab import Lab
from app.web.operator import ServerStopping, Verdict, WebOperator
from drivers.operator import Question
from drivers.texts import said, said_in, verbatim

FINISHED = ("passed", "failed", "aborted", "interrupted")
KEEP_EVENTS = 400


@dataclass
class LiveFeed:
    """What the console shows of a running step of a kind with a live view (`app.steps.kind.LiveView`):
    the latest of its ``latest`` events and the last `KEEP_EVENTS` of its ``history`` events."""

    view: LiveView
    latest: RunEvent | None = None
    history: list[RunEvent] = field(default_factory=list)

    def take(self, event: RunEvent) -> bool:
        if isinstance(event, self.view.latest):
            self.latest = event
        elif self.view.history is not None and isinstance(event, self.view.history):
            self.history.append(event)
            del self.history[:-KEEP_EVENTS]
        else:
            return False
        return True


class ConsoleBusy(NpoError):
    """The station already has an active run."""

    def __init__(self, run_id: int) -> None:
        super().__init__(f"run {run_id} is active on this station: one run at a time")
        self.run_id = run_id


@dataclass(frozen=True)
class Actor:
    """Who does something at the console: an account (signed in) or the operator named on the start
    page of a loopback console (not signed in)."""

    name: str
    signed_in: bool


@dataclass
class Cell:
    """One iteration of a procedure's main loop (a stand position, a condition of stage 2)."""

    scope: str
    index: int
    bindings: dict[str, Any]
    state: str = "pending"  # the worst outcome of its steps so far: pending, passed, skipped, failed, error
    current: bool = False


@dataclass
class RunProgress:
    """Where one run of the chain (a campaign and its current stage) is."""

    run_id: int
    procedure: str
    title: str
    total: int
    plan: list[Occurrence]
    loop_title: str = ""
    cells: list[Cell] = field(default_factory=list)
    index: int = 0
    path: str = ""
    kind: str = ""
    step_title: str = ""
    loops: list[tuple[str, int, int]] = field(default_factory=list)
    done: int = 0
    seconds: list[float] = field(default_factory=list)
    started: float = field(default_factory=time.monotonic)

    def eta_s(self) -> float | None:
        if not self.seconds:
            return None
        mean = sum(self.seconds) / len(self.seconds)
        return mean * max(self.total - max(self.index, self.done), 0)


@dataclass
class LiveRun:
    run_id: int
    procedure: Procedure
    device: str
    operator_name: str
    lang: str
    actor: Actor
    resumed: bool
    bench: Bench
    session: Session
    store: Store
    controls: Controls
    operator: Any
    chain: dict[int, RunProgress] = field(default_factory=dict)
    state: str = "running"  # running, pausing, aborting, stopping, then the run's final status
    awaiting: Decision | None = None
    """The engine waits for the operator's decision (`DecisionAsked`) about a step."""
    feeds: dict[str, LiveFeed] = field(default_factory=dict)
    """Kind → its live feed, from the latest step of that kind that ran in this stage."""
    answers: dict[tuple[int, str], dict[str, int]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    crash: str | None = None
    thread: threading.Thread | None = None
    results_version: int = 0

    @property
    def finished(self) -> bool:
        return self.state in FINISHED

    @property
    def innermost(self) -> RunProgress | None:
        return list(self.chain.values())[-1] if self.chain else None


def yaml_text(value: Any) -> str:
    """A parameter's value as it is typed on the start page (a YAML flow value)."""
    return (
        yaml.safe_dump(value, default_flow_style=True, allow_unicode=True, width=1000)
        .strip()
        .removesuffix("\n...")
        .strip()
    )


def parse_overrides(procedure: Procedure, texts: Mapping[str, str]) -> dict[str, Any]:
    """The parameters typed on the start page that differ from the defaults, each a number or a list
    of numbers of the kind of its default (`app.procedures.parameters`)."""
    overrides: dict[str, Any] = {}
    problems = []
    for name, text in texts.items():
        if name in procedure.parameters and text.strip() == yaml_text(procedure.parameters[name].default):
            continue
        try:
            overrides[name] = override_value(procedure, name, text)
        except ParameterError as error:
            problems.append(str(error))
    if problems:
        raise NpoError("; ".join(problems))
    try:
        expand(procedure, parameters_of(procedure, overrides))
    except NpoError as error:
        raise NpoError(f"the parameters do not make a plan: {error}") from None
    return overrides


def _cells(plan: list[Occurrence]) -> tuple[str, list[Cell]]:
    """The iterations of the plan's first loop, in order."""
    cells: dict[str, Cell] = {}
    loop_id = ""
    for occurrence in plan:
        if not occurrence.loops:
            continue
        outer = occurrence.loops[0]
        if loop_id and outer.loop_id != loop_id:
            continue
        loop_id = outer.loop_id
        if outer.scope not in cells:
            cells[outer.scope] = Cell(outer.scope, outer.index, dict(outer.bindings))
    return loop_id, list(cells.values())


_RANK = {"pending": 0, "aborted": 0, "passed": 1, "skipped": 2, "failed": 3, "error": 4}


def sim_control_config(station: Station) -> Any:
    """The station's way to the simulator's sim-control unit (a ``sim_*`` instrument), or None on a
    real bench."""
    return next((c for c in station.instruments.values() if c.driver.startswith("sim_")), None)


class RunManager:
    """One station, one active run. On a simulator's station (`npo sim`, `npo serve --sim`),
    ``operator_sim`` lets the simulated operator answer instead of the browser."""

    def __init__(
        self, db_path: str | Path, station: Station, *, operator_sim: bool = False, lab: Lab | None = None
    ) -> None:
        """``lab``: where the runs are written (a lab server's through the station's journal), by default
        the results file ``db_path`` itself."""
        self.db_path: Path | str = db_path if is_server(db_path) else Path(db_path)
        self.lab = lab if lab is not None else Lab(self.db_path, station.station_id)
        self.station = station
        self.simulated = sim_control_config(station) is not None
        self.operator_sim = operator_sim
        if operator_sim and not self.simulated:
            raise NpoError(f"{station.source}: a simulated operator needs a simulator's station (npo sim or --sim)")
        self.accounts = Accounts(self.db_path, self.lab.journal, self.lab.journaling)
        self.live: LiveRun | None = None
        self.stopping = False
        self._sim_trimmed = False
        self._lock = threading.RLock()
        self._changed = threading.Condition()
        self.version = 0

    # ------------------------------------------------------------------ notifications
    def bump(self) -> None:
        with self._changed:
            self.version += 1
            self._changed.notify_all()

    def wait_change(self, version: int, timeout_s: float) -> int:
        """Block until ``version`` has moved on (or the timeout); the current version."""
        with self._changed:
            self._changed.wait_for(lambda: self.version != version, timeout_s)
            return self.version

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        version = self.version
        while not predicate():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            version = self.wait_change(version, min(left, 0.5))
        return True

    # ------------------------------------------------------------------ the run
    @property
    def active(self) -> LiveRun | None:
        live = self.live
        return live if live is not None and not live.finished else None

    def _check_free(self) -> None:
        if self.stopping:
            raise NpoError("the console is shutting down")
        if self.active is not None:
            raise ConsoleBusy(self.active.run_id)

    def _operator(self, lang: str) -> Any:
        if self.operator_sim:
            from app.simulator import simulated_operator

            return simulated_operator(self.station, lang)
        return WebOperator(
            lang,  # type: ignore[arg-type]
            on_change=self.bump,
            on_answer=self._on_answer,
            engine_asking=lambda: self.live is not None and self.live.awaiting is not None,
        )

    def _prepare_simulator(self, procedure: Procedure) -> None:
        """As `npo run --sim` does: the simulated device comes as delivered (untrimmed) to a procedure
        that trims it, and as calibrated (every knob at its target, through the sim-control unit) to
        one that does not, unless a run of this console has trimmed it already."""
        if not self.simulated:
            return
        if trims(procedure):
            self._sim_trimmed = True
            return
        if self._sim_trimmed:
            return
        from drivers.sim.control import SimControl

        config = sim_control_config(self.station)
        options = config.options
        with SimControl(
            options.get("host", "127.0.0.1"), options["port"], options.get("unit", 9), instrument="sim_control"
        ) as control:
            for name, target in control.truth().knob_targets.items():
                control.set_knob(name, target)
        self._sim_trimmed = True

    def start(
        self,
        procedure: Procedure,
        device: str,
        operator_name: str,
        overrides: Mapping[str, Any],
        lang: str,
        actor: Actor,
        calibration_override: str | None = None,
    ) -> int:
        """``calibration_override``: the operator's written reason to start without a calibration the
        rules accept (app.calibration_chain), recorded with the run."""
        device, operator_name = device.strip(), operator_name.strip()
        if not device:
            raise NpoError("enter the serial number of the device")
        if not operator_name:
            raise NpoError("enter the operator's name")
        with self._lock:
            self._check_free()
            self._prepare_simulator(procedure)
            store = self.lab.open_store()
            operator = self._operator(lang)
            bench = Bench(self.station, operator, lang)
            controls = Controls()
            session = Session(store, bench, controls=controls, calibration_override=calibration_override)
            try:
                run_id = session.start(procedure, device, operator_name, dict(overrides))
            except BaseException:
                bench.close()
                store.close()
                raise
            live = LiveRun(
                run_id, procedure, device, operator_name, lang, actor, False, bench, session, store, controls, operator
            )
            self._begin(live, "start", f"{procedure.id} {procedure.version} on {device}")
        return run_id

    def resume(self, run_id: int, actor: Actor) -> int:
        with self._lock:
            self._check_free()
            store = self.lab.open_store()
            try:
                procedure = resumable(store, run_id)
                row = store.run_row(run_id)
            except BaseException:
                store.close()
                raise
            lang = str(row["lang"])
            operator = self._operator(lang)
            bench = Bench(self.station, operator, lang)
            controls = Controls()
            session = Session(store, bench, controls=controls)
            try:
                self._prepare_simulator(procedure)
                procedure = session.resume(run_id)
            except BaseException:
                bench.close()
                store.close()
                raise
            live = LiveRun(
                run_id,
                procedure,
                str(row["device"]),
                str(row["operator"]),
                lang,
                actor,
                True,
                bench,
                session,
                store,
                controls,
                operator,
            )
            self._begin(live, "resume", f"{procedure.id} {procedure.version}")
        return run_id

    def _begin(self, live: LiveRun, action: str, detail: str) -> None:
        live.session.listener = lambda event: self._on_event(live, event)
        self._track(live, live.run_id)
        self.accounts.record_action(live.run_id, live.actor.name, live.actor.signed_in, action, detail)
        self.live = live
        live.thread = threading.Thread(target=self._work, args=(live,), name=f"run-{live.run_id}", daemon=True)
        live.thread.start()
        self.bump()

    def _work(self, live: LiveRun) -> None:
        try:
            result = live.session.run(live.procedure, live.run_id)
            live.counts = result.counts
            final = result.status
        except Stopped:
            final = "interrupted"  # the engine recorded the step and the run as interrupted
        except BaseException as error:
            live.crash = f"{type(error).__name__}: {error}"
            traceback.print_exc()
            final = "interrupted"
            for run_id in reversed(list(live.chain)):
                try:
                    stopped, stopped_said = said_in(
                        said("engine.console_stopped", error=verbatim(live.crash, "en")), live.lang
                    )
                    live.store.log(run_id, "error", stopped, said=stopped_said)
                    live.store.interrupt_run(run_id)
                except Exception as again:
                    print(f"npo serve: run {run_id} could not be marked interrupted: {again}", flush=True)
        finally:
            for problem in live.bench.close():
                print(f"npo serve: closing the instruments: {problem}", flush=True)
            if hasattr(live.operator, "close") and not isinstance(live.operator, WebOperator):
                live.operator.close()
        with self._lock:
            live.state = final
            live.store.close()
        self.bump()

    # ------------------------------------------------------------------ the engine's events
    def _track(self, live: LiveRun, run_id: int) -> RunProgress:
        progress = live.chain.get(run_id)
        if progress is not None:
            return progress
        row = live.store.run_row(run_id)
        procedure = live.procedure if run_id == live.run_id else stored_procedure(live.store, run_id)
        plan = expand(procedure, json.loads(row["parameters_json"]))
        loop_id, cells = _cells(plan)
        loop_step = next((s for s in procedure.walk() if s.id == loop_id and s.steps), None) if loop_id else None
        progress = RunProgress(
            run_id,
            procedure.id,
            procedure.title.get(live.lang),
            len(plan),
            plan,
            step_name(loop_step, live.lang) if loop_step else loop_id,
            cells,
        )
        finished = live.store.final_states(run_id)
        progress.done = sum(1 for o in plan if finished.get(o.path) in FINISHED_STATES)
        for path, state in finished.items():
            self._mark(progress, path, state)
        live.chain[run_id] = progress
        live.feeds = {}  # a stage of its own: its own live panels
        return progress

    def _mark(self, progress: RunProgress, path: str, state: str) -> None:
        """A step of ``path`` started (``current``) or ended in ``state``: update its cell."""
        for cell in progress.cells:
            if state == "current":
                cell.current = path.startswith(cell.scope + ".")
            elif path.startswith(cell.scope + ".") and _RANK.get(state, 0) > _RANK.get(cell.state, 0):
                cell.state = state

    def _on_event(self, live: LiveRun, event: RunEvent) -> None:
        if self.stopping and not isinstance(event, RunFinished):
            raise ServerStopping()
        run_id = event.run_id
        answers: dict[str, int] = {}
        with self._lock:
            if isinstance(event, StepStarted):
                live.awaiting = None
                progress = self._track(live, run_id)
                progress.index, progress.path, progress.kind = event.index, event.path, event.kind
                progress.step_title, progress.loops = event.title, list(event.loops)
                self._mark(progress, event.path, "current")
                view = KINDS[event.kind].live
                if view is not None:
                    live.feeds[event.kind] = LiveFeed(view)
            elif isinstance(event, StepFinished):
                progress = self._track(live, run_id)
                if event.seconds is not None:
                    progress.seconds.append(event.seconds)
                if event.state in FINISHED_STATES:
                    progress.done = min(progress.done + 1, progress.total)
                self._mark(progress, event.path, event.state)
                answers = live.answers.pop((run_id, event.path), {})
                live.results_version += 1
            elif isinstance(event, GroupRestarted):
                progress = self._track(live, run_id)
                finished = live.store.final_states(run_id)
                progress.done = sum(1 for o in progress.plan if finished.get(o.path) in FINISHED_STATES)
                for cell in progress.cells:
                    if cell.scope == event.group:
                        cell.state = "pending"
                live.results_version += 1
            elif isinstance(event, DecisionAsked):
                live.awaiting = event.decision
                if event.decision == "paused" and live.state == "pausing":
                    live.state = "running"  # the pause is over: the engine asks what next
            elif isinstance(event, DecisionMade):
                live.awaiting = None
            elif isinstance(event, RunFinished):
                live.awaiting = None
                if run_id != live.run_id:
                    live.chain.pop(run_id, None)
                live.counts = dict(event.counts)
                live.results_version += 1
            else:
                for feed in live.feeds.values():
                    if feed.take(event):
                        break
        if isinstance(event, StepFinished):
            self.accounts.record_step_users(run_id, event.path, answers, live.actor.name, live.actor.signed_in)
        self.bump()

    def _on_answer(self, user: str | None, question: Question, answer: object, refused: str | None) -> None:
        live = self.live
        if live is None:
            return
        actor = live.actor if user is None else Actor(user, live.actor.signed_in)
        innermost = live.innermost
        run_id = innermost.run_id if innermost else live.run_id
        path = innermost.path if innermost else ""
        detail = f"{question.key or question.kind}: {answer!r}" + (f" refused: {refused}" if refused else "")
        self.accounts.record_action(
            run_id, actor.name, actor.signed_in, "refused" if refused else "answer", detail, path
        )
        if refused is None:
            with self._lock:
                counts = live.answers.setdefault((run_id, path), {})
                counts[actor.name] = counts.get(actor.name, 0) + 1
                live.actor = actor  # the one who answered last attends the steps that ask nothing

    # ------------------------------------------------------------------ the console's requests
    def answer(self, question_id: int, answer: object, actor: Actor) -> Verdict:
        live = self.active
        if live is None or not isinstance(live.operator, WebOperator):
            return Verdict("stale")
        if actor.signed_in != live.actor.signed_in:
            actor = Actor(actor.name, live.actor.signed_in)
        return live.operator.submit(question_id, answer, actor.name)

    def pause(self, actor: Actor) -> bool:
        live = self.active
        if live is None or live.state != "running":
            return False
        if live.awaiting is not None:
            return False  # the engine is already waiting for the operator's decision
        operator = live.operator
        pending = operator.pending if isinstance(operator, WebOperator) else None
        path = live.innermost.path if live.innermost else ""
        self.accounts.record_action(live.run_id, actor.name, actor.signed_in, "pause", "", path)
        live.state = "pausing"
        if not (pending is not None and operator.interrupt("pause")):
            live.controls.request("pause")
        self.bump()
        return True

    def abort(self, actor: Actor) -> bool:
        live = self.active
        if live is None:
            return False
        path = live.innermost.path if live.innermost else ""
        self.accounts.record_action(live.run_id, actor.name, actor.signed_in, "abort", "", path)
        live.state = "aborting"
        live.controls.request("abort")
        if isinstance(live.operator, WebOperator):
            live.operator.abort(actor.name)
        self.bump()
        return True

    def stop_run(self) -> LiveRun | None:
        """The console is stopping: the active run stops where it is (its step recorded as
        interrupted, torn down, left interrupted), at its next question or event. Waits for nothing."""
        self.stopping = True
        live = self.active
        if live is not None:
            live.state = "stopping"
            if isinstance(live.operator, WebOperator):
                live.operator.stop()
        self.bump()
        return live

    def shutdown(self, timeout_s: float = 15.0) -> None:
        """Stop the active run (`stop_run`), wait for it, and close the database."""
        live = self.stop_run()
        if live is not None and live.thread is not None:
            live.thread.join(timeout_s)
        self.accounts.close()
        self.lab.close()

    # ------------------------------------------------------------------ for the pages
    def snapshot(self) -> dict[str, Any] | None:
        """The live run as plain data for the templates (None when there is none)."""
        with self._lock:
            live = self.live
            if live is None:
                return None
            operator = live.operator
            pending = operator.pending if isinstance(operator, WebOperator) else None
            messages = list(operator.messages) if isinstance(operator, WebOperator) else []
            transcript = [] if isinstance(operator, WebOperator) else list(getattr(operator, "transcript", [])[-8:])
            chain = []
            for progress in live.chain.values():
                eta = progress.eta_s()
                feed = live.feeds.get(progress.kind)
                remaining = (
                    feed.view.remaining_s(feed.latest)
                    if feed and feed.latest is not None and feed.view.remaining_s is not None
                    else None
                )
                if progress is live.innermost and remaining is not None:
                    eta = (eta or 0.0) + float(remaining)
                chain.append(
                    {
                        "run_id": progress.run_id,
                        "procedure": progress.procedure,
                        "title": progress.title,
                        "index": progress.index,
                        "total": progress.total,
                        "done": progress.done,
                        "path": progress.path,
                        "kind": progress.kind,
                        "step_title": progress.step_title,
                        "loops": list(progress.loops),
                        "loop_title": progress.loop_title,
                        "cells": [Cell(c.scope, c.index, dict(c.bindings), c.state, c.current) for c in progress.cells],
                        "eta_s": eta,
                    }
                )
            return {
                "run_id": live.run_id,
                "procedure": live.procedure.id,
                "version": live.procedure.version,
                "title": live.procedure.title.get(live.lang),
                "device": live.device,
                "operator": live.operator_name,
                "lang": live.lang,
                "actor": live.actor,
                "state": "paused" if live.state == "running" and live.awaiting == "paused" else live.state,
                "awaiting": live.awaiting,
                "finished": live.finished,
                "resumed": live.resumed,
                "chain": chain,
                "pending": pending,
                "messages": messages,
                "transcript": transcript,
                "simulated_operator": not isinstance(operator, WebOperator),
                "feeds": {kind: LiveFeed(f.view, f.latest, list(f.history)) for kind, f in live.feeds.items()},
                "counts": dict(live.counts),
                "crash": live.crash,
                "results_version": live.results_version,
            }
