"""The operator as an instrument: a terminal for the real bench, a script for tests and the demo.

Both implementations share one validation function, `parse_answer`, so a scripted operator fed a
bad answer goes through exactly the refusal and re-ask a person at the terminal would see. Every
prompt, answer and refusal is kept in a transcript, which a run record can store as the audit trail
of what was entered by hand.
"""

from __future__ import annotations

import math
import re
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Literal, TextIO

from drivers.angles import AngleFormatError, parse_angle
from drivers.texts import DIGITS, LANGS, Lang, decimal, quantity, term, text

Kind = Literal["confirm", "number", "angle", "choice", "text"]
__all__ = ["Lang", "OperatorAbort", "Question", "ScriptedOperator", "TerminalOperator", "parse_answer"]


class OperatorAbort(Exception):
    """The operator cannot or will not answer: input ended, the script ran out, too many bad answers."""


class InvalidAnswer(ValueError):
    """An answer that does not fit the question; ``reason`` is the text shown to the operator."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class Question:
    """What is asked: the kind of answer wanted, the prompt, the limits it must satisfy, and the
    machine-readable ``key`` a simulated operator answers by (see `drivers.protocols.Operator`)."""

    kind: Kind
    prompt: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    key: str | None = None


@dataclass(frozen=True)
class TranscriptEntry:
    """One line of the transcript: a question with the raw answer, or a message shown (no answer).

    ``kind`` is a question kind, ``"show"`` or ``"reading"``; ``value`` is the accepted value,
    ``refused`` the reason the answer was refused (then ``value`` is None).
    """

    kind: str
    prompt: str
    answer: object = None
    value: object = None
    refused: str | None = None
    key: str | None = None


_YES = {"", "y", "yes", "ok", "+", "д", "да"}
_NO = {"n", "no", "-", "н", "нет"}
_NUMBER = re.compile(r"[+\-−]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+\-−]?\d+)?")


def shown_number(value: float, unit: str, lang: str) -> str:
    """A limit or an entered value as a prompt or a refusal shows it: to the decimals of its unit
    (`drivers.texts.DIGITS`), without the trailing zeros, with the unit in ``lang`` (``360°``,
    ``4,89801 В``)."""
    digits = DIGITS.get("deg" if unit == "°" else unit, 4)
    shown = decimal(value, digits, lang)
    if "." in shown or "," in shown:
        shown = shown.rstrip("0").rstrip(".,")
    symbol = term("unit", unit, lang)
    if not symbol:
        return shown
    return f"{shown}{symbol}" if symbol in ("°", "′", "″") else f"{shown} {symbol}"


def parse_answer(question: Question, answer: object, lang: Lang = "en") -> bool | float | str:
    """The value of ``answer`` to ``question``, or InvalidAnswer with the reason in ``lang``.

    Text is what a terminal delivers; a script may also answer a confirmation with a bool and a
    number or an angle with an int or a float.
    """
    if question.kind == "text":
        if not isinstance(answer, str):
            raise InvalidAnswer(text("answer.wrong_type", lang, answer=answer))
        return answer.strip()
    if question.kind == "confirm":
        return _parse_confirm(answer, lang)
    if question.kind == "choice":
        return _parse_choice(question.choices, answer, lang)
    if isinstance(answer, bool) or not isinstance(answer, (str, int, float)):
        raise InvalidAnswer(text("answer.wrong_type", lang, answer=answer))
    if question.kind == "angle":
        value, unit = _parse_angle_answer(answer, lang), "°"
    else:
        value, unit = _parse_number(answer, lang), question.unit
    if question.low is not None and value < question.low:
        raise InvalidAnswer(_outside("answer.below", value, question.low, unit, lang))
    if question.high is not None and value > question.high:
        raise InvalidAnswer(_outside("answer.above", value, question.high, unit, lang))
    return value


def _outside(key: str, value: float, limit: float, unit: str, lang: Lang) -> str:
    return text(key, lang, value=shown_number(value, unit, lang), limit=shown_number(limit, unit, lang))


def _parse_confirm(answer: object, lang: Lang) -> bool:
    if isinstance(answer, bool):
        return answer
    word = str(answer).strip().casefold()
    if word in _YES:
        return True
    if word in _NO:
        return False
    raise InvalidAnswer(text("answer.not_yes_no", lang, answer=answer))


def choice_label(choice: str, lang: str) -> str:
    """How a choice is shown: the engine's words (next, retry, skip, abort) by what they do, any other
    choice (a procedure's) as written."""
    return term("choice", choice, lang)


def _parse_choice(choices: Sequence[str], answer: object, lang: Lang) -> str:
    """A choice by its word, its number or the label it is shown with."""
    word = str(answer).strip().casefold()
    for choice in choices:
        if word in (choice.casefold(), choice_label(choice, lang).casefold()):
            return choice
    if word.isdigit() and 1 <= int(word) <= len(choices):
        return choices[int(word) - 1]
    listed = ", ".join(f"{number}) {choice_label(choice, lang)}" for number, choice in enumerate(choices, 1))
    raise InvalidAnswer(text("answer.not_choice", lang, answer=answer, choices=listed))


def _parse_number(answer: str | int | float, lang: Lang) -> float:
    if isinstance(answer, str):
        typed = answer.strip()
        if not _NUMBER.fullmatch(typed):
            raise InvalidAnswer(text("answer.not_number", lang, answer=answer))
        return float(typed.replace(",", ".").replace("−", "-"))
    if not math.isfinite(answer):
        raise InvalidAnswer(text("answer.not_finite", lang, answer=answer))
    return float(answer)


def _parse_angle_answer(answer: str | int | float, lang: Lang) -> float:
    if not isinstance(answer, str):
        return _parse_number(answer, lang)
    try:
        return parse_angle(answer)
    except AngleFormatError as bad:
        part = term("angle_part", bad.part, lang) if bad.part else ""
        value = f"{bad.value:g}" if bad.value is not None else ""
        detail = text(f"angle.{bad.problem}", lang, rest=bad.rest or "", part=part, value=value)
        raise InvalidAnswer(text("answer.angle", lang, answer=answer, detail=detail)) from None


def limits_text(low: float | None, high: float | None, unit: str, lang: str) -> str:
    """``low … high`` with the unit on each limit; an open side is left blank."""
    if low is None and high is None:
        return ""
    shown_low = "" if low is None else shown_number(low, unit, lang)
    shown_high = "" if high is None else shown_number(high, unit, lang)
    return f"{shown_low} … {shown_high}"


class _DialogueOperator(ABC):
    """The ask / validate / re-ask loop and the transcript, common to both operators."""

    def __init__(self, lang: Lang, max_attempts: int | None) -> None:
        if lang not in LANGS:
            raise ValueError(f"lang must be one of {sorted(LANGS)}, not {lang!r}")
        self.lang, self.max_attempts = lang, max_attempts
        self.transcript: list[TranscriptEntry] = []

    def confirm(self, prompt: str, *, key: str | None = None) -> bool:
        return bool(self._ask(Question("confirm", prompt, key=key)))

    def ask_number(
        self, prompt: str, unit: str, low: float | None = None, high: float | None = None, *, key: str | None = None
    ) -> float:
        return float(self._ask(Question("number", prompt, unit, low, high, key=key)))

    def ask_angle(
        self, prompt: str, low_deg: float | None = None, high_deg: float | None = None, *, key: str | None = None
    ) -> float:
        return float(self._ask(Question("angle", prompt, "°", low_deg, high_deg, key=key)))

    def ask_choice(self, prompt: str, choices: Sequence[str], *, key: str | None = None) -> str:
        if not choices:
            raise ValueError("ask_choice needs at least one choice")
        return str(self._ask(Question("choice", prompt, choices=tuple(choices), key=key)))

    def ask_text(self, prompt: str, *, key: str | None = None) -> str:
        """Free text (a reason, a note); may be empty, surrounding blanks removed."""
        return str(self._ask(Question("text", prompt, key=key)))

    def show(self, message: str) -> None:
        self.transcript.append(TranscriptEntry("show", message))
        self._show(message)

    def show_reading(
        self, label: str, value: float, unit: str, low: float | None = None, high: float | None = None
    ) -> None:
        line = self._reading_line(label, value, unit, low, high)
        self.transcript.append(TranscriptEntry("reading", line, value=value))
        self._show_reading(line)

    def _ask(self, question: Question) -> bool | float | str:
        attempt = 0
        while True:
            attempt += 1
            answer = self._answer(question)
            try:
                value = parse_answer(question, answer, self.lang)
            except InvalidAnswer as bad:
                self.transcript.append(
                    TranscriptEntry(question.kind, question.prompt, answer, refused=bad.reason, key=question.key)
                )
                self._refuse(bad.reason)
                if self.max_attempts is not None and attempt >= self.max_attempts:
                    raise OperatorAbort(
                        text("answer.attempts", self.lang, prompt=question.prompt, attempts=attempt)
                    ) from None
                continue
            self.transcript.append(TranscriptEntry(question.kind, question.prompt, answer, value, key=question.key))
            return value

    def _reading_line(self, label: str, value: float, unit: str, low: float | None, high: float | None) -> str:
        status = "low" if low is not None and value < low else "high" if high is not None and value > high else "ok"
        limits = limits_text(low, high, unit, self.lang)
        shown = quantity(value, unit, self.lang)
        return f"{label}: {shown}{f' [{limits}]' if limits else ''} {text(f'reading.{status}', self.lang)}"

    @abstractmethod
    def _answer(self, question: Question) -> object:
        """The operator's raw answer to ``question``; raises OperatorAbort when there is none."""

    @abstractmethod
    def _refuse(self, reason: str) -> None:
        """Tell the operator why the last answer was refused."""

    @abstractmethod
    def _show(self, message: str) -> None: ...

    @abstractmethod
    def _show_reading(self, line: str) -> None: ...


class TerminalLine:
    """One terminal's output, shared by what writes to it (the operator's dialogue, the run's progress):
    a live line (a reading, a series' progress) is rewritten in place with ``\r`` on a tty, and
    whatever is written next starts on a line of its own, so a reading and the check after it never
    share a line."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stdout
        self.tty = self.stream.isatty()
        self._open = False

    def live(self, line: str, width: int | None = None) -> None:
        """Show ``line`` as the live line: rewritten in place on a tty, a line of its own otherwise."""
        if self.tty:
            shown = line if width is None else line[:width]
            self.stream.write(f"\r{shown}\x1b[K")
            self._open = True
        else:
            self.stream.write(f"{line}\n")
        self.stream.flush()

    def write(self, text: str) -> None:
        """Write ``text``, first ending a live line."""
        if self._open:
            self.stream.write("\n")
            self._open = False
        self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


class TerminalOperator(_DialogueOperator):
    """A person at a terminal. Bad input is refused with the reason and asked again, forever by default.

    Answers read from something other than a tty (a pipe, a file) are echoed, so the output reads
    as a dialogue. End of input (Ctrl-D, a closed pipe) raises OperatorAbort, so an unattended run
    cannot spin on an empty stdin. Live readings rewrite one line with ``\r`` on a tty and print
    one line each otherwise; ``line`` is the output, which the run's progress display shares.
    """

    def __init__(
        self,
        input_stream: TextIO | None = None,
        output_stream: TextIO | None = None,
        lang: Lang = "en",
        max_attempts: int | None = None,
    ) -> None:
        super().__init__(lang, max_attempts)
        self._input = input_stream if input_stream is not None else sys.stdin
        self.line = TerminalLine(output_stream)

    def _answer(self, question: Question) -> str:
        self._write(self._prompt_text(question))
        self.line.flush()
        line = self._input.readline()
        if not line:
            self._write("\n")
            raise OperatorAbort(text("answer.eof", self.lang, prompt=question.prompt))
        answer = line.rstrip("\r\n")
        if not self._input.isatty():
            self._write(f"{answer}\n")
        return answer

    def _prompt_text(self, question: Question) -> str:
        if question.kind == "text":
            return f"{question.prompt}: "
        if question.kind == "confirm":
            return f"{question.prompt} {text('answer.confirm_hint', self.lang)}: "
        if question.kind == "choice":
            listed = "".join(
                f"  {number}) {choice_label(choice, self.lang)}\n" for number, choice in enumerate(question.choices, 1)
            )
            return f"{question.prompt}\n{listed}> "
        if question.kind == "angle":
            limits = limits_text(question.low, question.high, "°", self.lang)
            angle_hint = text("answer.angle_hint", self.lang)
            hint = f"{angle_hint}, {limits}" if limits else angle_hint
        else:
            hint = limits_text(question.low, question.high, question.unit, self.lang)
            hint = hint or term("unit", question.unit, self.lang)
        return f"{question.prompt} [{hint}]: " if hint else f"{question.prompt}: "

    def _refuse(self, reason: str) -> None:
        self._write(f"  ✗ {reason}; {text('answer.try_again', self.lang)}\n")

    def _show(self, message: str) -> None:
        self._write(f"{message}\n")

    def _show_reading(self, line: str) -> None:
        self.line.live(line)

    def _write(self, text: str) -> None:
        self.line.write(text)


Script = Iterable[object] | Callable[[Question], object]
_NO_ANSWER = object()


class ScriptedOperator(_DialogueOperator):
    """An operator that answers from a list of answers or from a function of the question.

    Answers go through the same validation as typed ones: a bad answer is refused (the refusal is in
    the transcript) and the next answer is taken, up to ``max_attempts`` per question. Running out of
    answers raises OperatorAbort.
    """

    def __init__(self, answers: Script, lang: Lang = "en", max_attempts: int | None = 10) -> None:
        super().__init__(lang, max_attempts)
        if callable(answers):
            self._respond = answers
        else:
            queue = iter(answers)
            self._respond = lambda _: next(queue, _NO_ANSWER)

    def _answer(self, question: Question) -> object:
        answer = self._respond(question)
        if answer is _NO_ANSWER:
            raise OperatorAbort(text("answer.exhausted", self.lang, prompt=question.prompt))
        return answer

    def _refuse(self, reason: str) -> None:
        """A script has no one to tell: the refusal is already in the transcript."""

    def _show(self, message: str) -> None:
        """Shown messages are kept in the transcript only."""

    def _show_reading(self, line: str) -> None:
        """Readings are kept in the transcript only."""

    @property
    def shown(self) -> list[str]:
        """The messages shown so far, in order (the transcript's ``show`` entries)."""
        return [entry.prompt for entry in self.transcript if entry.kind == "show"]
