"""The operator in the browser: the engine's thread waits on a question until a page answers it.

`WebOperator` is a `drivers.operator` dialogue operator, so an answer from the browser goes through
the same `parse_answer` as one typed at the terminal: a bad entry is refused with the same reason
text (in the run's language) and the question is asked again, the refusal shown with it.

The engine's thread calls `confirm`, `ask_number`, … and blocks; the question is published as
`pending` (and `on_change` is called, so the console can push it to every open page). A request
thread calls `submit(question_id, answer, user)`, which hands the raw answer to the engine's thread
and waits for its verdict: accepted, or refused with the reason. A page showing an old question
gets ``stale`` and shows the current one.

`interrupt("pause")` makes the waiting question raise the engine's `Interrupted`, which the engine
handles as a pause of the step (teardown, then it asks: continue, skip or abort). `abort(who)` (the
console's abort button) does the same to a step's question and then answers the engine's own
question (``engine.paused``, ``engine.on_error``) with ``abort``, so the run ends as the engine ends
an aborted run: torn down, the step and the run recorded as aborted. `cancel` makes every question
raise `OperatorAbort` (the operator is gone). `stop` (the server is shutting down) raises
`ServerStopping`, the engine's `Stopped`: the engine records the step as interrupted, tears down and
leaves the run interrupted, to be resumed.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from app.engine.controls import Interrupted, Stopped
from drivers.operator import Lang, OperatorAbort, Question, _DialogueOperator

AnswerHook = Callable[[str | None, Question, object, str | None], None]
"""Called with (user, question, raw answer, refusal reason or None) after each answer is judged."""


class ServerStopping(Stopped):
    """The console is shutting down: the run stops where it is and stays resumable."""

    def __init__(self) -> None:
        super().__init__("the console is shutting down")


@dataclass(frozen=True)
class Pending:
    """A question waiting for the operator; ``refused`` says why the previous answer was refused."""

    id: int
    question: Question
    refused: str | None
    refused_answer: object
    asked_at: float


@dataclass(frozen=True)
class Verdict:
    status: Literal["accepted", "refused", "stale", "timeout"]
    reason: str | None = None
    value: object = None


class WebOperator(_DialogueOperator):
    """See the module doc. ``on_change`` is called (from the engine's thread or a request thread)
    whenever the pending question or the messages change; ``engine_asking`` tells whether the
    question is the engine's own (a decision about a step, `app.engine.events.DecisionAsked`)."""

    def __init__(
        self,
        lang: Lang = "en",
        *,
        on_change: Callable[[], None] | None = None,
        on_answer: AnswerHook | None = None,
        engine_asking: Callable[[], bool] = lambda: False,
        keep_messages: int = 40,
    ) -> None:
        super().__init__(lang, max_attempts=None)
        self._on_change = on_change or (lambda: None)
        self._on_answer = on_answer or (lambda user, question, answer, refused: None)
        self._engine_asking = engine_asking
        self._cond = threading.Condition()
        self._seq = 0
        self._pending: Pending | None = None
        self._reply: tuple[int, object, str | None] | None = None
        self._verdict: tuple[int, Verdict] | None = None
        self._refusal: tuple[str, object] | None = None
        self._answering: tuple[str | None, object] = (None, None)
        self._cancelled: BaseException | None = None
        self._interrupt: str | None = None
        self._aborting: str | None = None
        self.messages: deque[tuple[float, str]] = deque(maxlen=keep_messages)
        self.last_reading: str | None = None

    # ------------------------------------------------------------ the console's side
    @property
    def pending(self) -> Pending | None:
        with self._cond:
            return self._pending

    def submit(self, question_id: int, answer: object, user: str | None = None, timeout_s: float = 10.0) -> Verdict:
        """Answer the pending question ``question_id``; the verdict once the engine has judged it."""
        with self._cond:
            pending = self._pending
            if pending is None or pending.id != question_id or self._reply is not None:
                return Verdict("stale")
            self._reply = (question_id, answer, user)
            self._cond.notify_all()
            deadline = time.monotonic() + timeout_s
            while True:
                verdict = self._verdict
                if (
                    verdict is not None
                    and verdict[0] == question_id
                    and (self._pending is None or self._pending.id != question_id)
                ):
                    return verdict[1]
                if self._cancelled is not None:
                    return Verdict("stale")
                left = deadline - time.monotonic()
                if left <= 0:
                    return Verdict("timeout")
                self._cond.wait(left)

    def cancel(self, reason: str) -> None:
        """The waiting question and every later one raise OperatorAbort(reason)."""
        self._stop_with(OperatorAbort(reason))

    def stop(self) -> None:
        """The server is stopping: the waiting question and every later one raise ServerStopping."""
        self._stop_with(ServerStopping())

    def abort(self, user: str) -> None:
        """Abort the run from the console (see the module doc); ``user`` is recorded as answering."""
        with self._cond:
            self._aborting = user
            self._cond.notify_all()
        self._on_change()

    @property
    def aborting(self) -> bool:
        return self._aborting is not None

    def interrupt(self, what: str = "pause") -> bool:
        """Make the waiting question raise `Interrupted(what)` (once); False if none is waiting."""
        with self._cond:
            if self._pending is None or self._reply is not None:
                return False
            self._interrupt = what
            self._cond.notify_all()
        return True

    def _stop_with(self, error: BaseException) -> None:
        with self._cond:
            if self._cancelled is None:
                self._cancelled = error
            self._cond.notify_all()
        self._on_change()

    # ------------------------------------------------------------ the engine's side
    def _ask(self, question: Question) -> bool | float | str:
        value = super()._ask(question)
        with self._cond:
            if self._pending is not None:
                self._verdict = (self._pending.id, Verdict("accepted", value=value))
            self._pending = None
            self._cond.notify_all()
        user, answer = self._answering
        self._on_answer(user, question, answer, None)
        self._on_change()
        return value

    def _answer(self, question: Question) -> object:
        with self._cond:
            if self._cancelled is not None:
                raise self._cancelled
            aborted = self._abort_answer(question)
            if aborted is not None:
                self._answering = (self._aborting, aborted)
                return aborted
            self._seq += 1
            refused, refused_answer = self._refusal if self._refusal else (None, None)
            self._refusal = None
            self._pending = Pending(self._seq, question, refused, refused_answer, time.time())
            self._cond.notify_all()
        self._on_change()
        with self._cond:
            while (
                self._reply is None and self._cancelled is None and self._interrupt is None and self._aborting is None
            ):
                self._cond.wait()
            if self._reply is not None and self._cancelled is None and self._aborting is None:
                _, answer, user = self._reply
                self._reply = None
                self._answering = (user, answer)
                return answer
            self._pending = None
            self._reply = None
            interrupt, self._interrupt = self._interrupt, None
            self._cond.notify_all()
            if self._cancelled is not None:
                error: BaseException = self._cancelled
            else:
                aborted = self._abort_answer(question)
                if aborted is not None:
                    self._answering = (self._aborting, aborted)
                    return aborted
                error = Interrupted("abort" if self._aborting is not None else str(interrupt))
        self._on_change()
        raise error

    def _abort_answer(self, question: Question) -> str | None:
        """While aborting: ``abort`` to a question offering it; OperatorAbort to the engine's other
        questions (a skip reason); None to a step's question (it is interrupted instead)."""
        if self._aborting is None:
            return None
        if question.kind == "choice" and "abort" in question.choices:
            return "abort"
        if self._engine_asking():
            raise OperatorAbort(f"the run was aborted from the console by {self._aborting}")
        return None

    def _refuse(self, reason: str) -> None:
        user, answer = self._answering
        with self._cond:
            self._refusal = (reason, answer)
            if self._pending is not None:
                self._verdict = (self._pending.id, Verdict("refused", reason))
            self._cond.notify_all()
        if self._pending is not None:
            self._on_answer(user, self._pending.question, answer, reason)

    def _show(self, message: str) -> None:
        self.messages.append((time.time(), message))
        self._on_change()

    def _show_reading(self, line: str) -> None:
        self.last_reading = line
