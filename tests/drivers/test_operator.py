"""The operator dialogue: validation and re-ask, end of input, transcripts, live readings, languages."""

from __future__ import annotations

import io
import math

import pytest

from drivers.operator import (
    InvalidAnswer,
    Lang,
    OperatorAbort,
    Question,
    ScriptedOperator,
    TerminalOperator,
    TranscriptEntry,
    parse_answer,
)
from drivers.protocols import Operator


class TtyStringIO(io.StringIO):
    """An output stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def terminal(typed: str, lang: Lang = "en") -> tuple[TerminalOperator, io.StringIO]:
    output = io.StringIO()
    return TerminalOperator(io.StringIO(typed), output, lang=lang), output


def test_both_operators_satisfy_the_protocol() -> None:
    assert isinstance(TerminalOperator(io.StringIO(), io.StringIO()), Operator)
    assert isinstance(ScriptedOperator([]), Operator)


@pytest.mark.parametrize(
    ("answer", "expected"),
    [
        ("2.5", 2.5),
        ("2,5", 2.5),
        (" -1.5 ", -1.5),
        ("−1,5", -1.5),
        ("1e-3", 0.001),
        (".5", 0.5),
        (3, 3.0),
        (0.25, 0.25),
    ],
)
def test_numbers_are_read_with_either_decimal_mark(answer: object, expected: float) -> None:
    assert parse_answer(Question("number", "U", "V"), answer) == expected


@pytest.mark.parametrize(
    ("answer", "reason"),
    [
        ("abc", "“abc” is not a number"),
        ("", "“” is not a number"),
        ("1_000", "not a number"),
        ("nan", "not a number"),
        ("inf", "not a number"),
        (math.nan, "not a finite number"),
        (math.inf, "not a finite number"),
        (True, "not an answer"),
        (None, "not an answer"),
        ("-0.5", "-0.5 V is below the lower limit 0 V"),
        ("10.5", "10.5 V is above the upper limit 10 V"),
    ],
)
def test_bad_numbers_are_refused_with_the_reason_and_the_unit(answer: object, reason: str) -> None:
    with pytest.raises(InvalidAnswer, match=reason):
        parse_answer(Question("number", "U", "V", 0.0, 10.0), answer)


def test_limits_are_inclusive() -> None:
    question = Question("number", "U", "V", 0.0, 10.0)
    assert parse_answer(question, "0") == 0.0
    assert parse_answer(question, "10") == 10.0


@pytest.mark.parametrize(
    ("answer", "reason"),
    [
        ("123 75", "minutes must be in \\[0, 60\\)"),
        ("north", "cannot read “north”"),
        ("361", "361° is above the upper limit 360°"),
        ("-1° 0′", "-1° is below the lower limit 0°"),
    ],
)
def test_bad_angles_are_refused_with_the_reason(answer: str, reason: str) -> None:
    with pytest.raises(InvalidAnswer, match=reason):
        parse_answer(Question("angle", "Az", "°", 0.0, 360.0), answer)


@pytest.mark.parametrize(
    ("answer", "expected"),
    [
        ("", True),
        ("y", True),
        ("Yes", True),
        ("да", True),
        ("Д", True),
        (True, True),
        ("n", False),
        ("NO", False),
        ("нет", False),
        (False, False),
    ],
)
def test_confirmations(answer: object, expected: bool) -> None:
    assert parse_answer(Question("confirm", "Ready?"), answer) is expected


def test_choice_by_text_or_number() -> None:
    question = Question("choice", "Position", choices=("vertical", "horizontal"))
    assert parse_answer(question, "Horizontal") == "horizontal"
    assert parse_answer(question, "1") == "vertical"
    with pytest.raises(InvalidAnswer, match="“3” is not one of the choices: 1\\) vertical, 2\\) horizontal"):
        parse_answer(question, "3")


def test_russian_reasons() -> None:
    with pytest.raises(InvalidAnswer, match="«abc» — не число"):
        parse_answer(Question("number", "U", "В"), "abc", lang="ru")
    with pytest.raises(InvalidAnswer, match="12 В больше верхнего предела 10 В"):
        parse_answer(Question("number", "U", "В", 0, 10), "12", lang="ru")
    with pytest.raises(InvalidAnswer, match="«1 2 75» — не угол: секунды должны быть в \\[0, 60\\), а не 75"):
        parse_answer(Question("angle", "Az", "°"), "1 2 75", lang="ru")
    with pytest.raises(InvalidAnswer, match="ответьте д \\(да\\) или н \\(нет\\)"):
        parse_answer(Question("confirm", "Готово?"), "может быть", lang="ru")


def test_terminal_reasks_until_the_answer_is_good_and_shows_each_reason() -> None:
    operator, output = terminal("abc\n-5\n12,5\n2,5\n")
    assert operator.ask_number("Accelerometer X output", "V", 0, 10) == 2.5
    assert output.getvalue() == (
        "Accelerometer X output [0 V … 10 V]: abc\n"
        "  ✗ “abc” is not a number; try again\n"
        "Accelerometer X output [0 V … 10 V]: -5\n"
        "  ✗ -5 V is below the lower limit 0 V; try again\n"
        "Accelerometer X output [0 V … 10 V]: 12,5\n"
        "  ✗ 12.5 V is above the upper limit 10 V; try again\n"
        "Accelerometer X output [0 V … 10 V]: 2,5\n"
    )


def test_terminal_angle_prompt_and_reask_on_a_bad_format() -> None:
    operator, output = terminal("123 75\n123° 27′ 21.6″\n")
    assert operator.ask_angle("Gyrocompass azimuth", 0, 360) == pytest.approx(123.456)
    lines = output.getvalue().splitlines()
    assert lines[0] == "Gyrocompass azimuth [° ′ ″ or decimal degrees, 0° … 360°]: 123 75"
    assert "minutes must be in [0, 60), not 75; try again" in lines[1]


def test_terminal_confirm_and_choice() -> None:
    operator, output = terminal("maybe\n\nx\n2\n")
    assert operator.confirm("Set SA1 to «a»") is True
    assert operator.ask_choice("Spindle", ["vertical", "horizontal"]) == "horizontal"
    text = output.getvalue()
    assert "Set SA1 to «a» [Enter = yes, n = no]: maybe\n  ✗ “maybe”: answer y (yes) or n (no)" in text
    assert "Spindle\n  1) vertical\n  2) horizontal\n> x\n" in text


def test_terminal_in_russian() -> None:
    operator, output = terminal("нет\n", lang="ru")
    assert operator.confirm("Стенд установлен?") is False
    assert output.getvalue() == "Стенд установлен? [Enter = да, н = нет]: нет\n"


@pytest.mark.parametrize(
    "ask",
    [
        lambda op: op.confirm("Ready?"),
        lambda op: op.ask_number("U", "V"),
        lambda op: op.ask_angle("Az"),
        lambda op: op.ask_choice("Pick", ["a"]),
    ],
)
def test_end_of_input_aborts_instead_of_looping(ask) -> None:
    operator, _ = terminal("bad\nworse\n")
    with pytest.raises(OperatorAbort, match="input ended while waiting for an answer"):
        ask(operator)


def test_terminal_max_attempts() -> None:
    operator = TerminalOperator(io.StringIO("a\nb\nc\n1\n"), io.StringIO(), max_attempts=2)
    with pytest.raises(OperatorAbort, match="no valid answer to “U” after 2 attempts"):
        operator.ask_number("U", "V")


def test_readings_print_lines_when_not_a_tty() -> None:
    operator, output = terminal("")
    operator.show_reading("U_X", 0.0012345678, "V", -0.001, 0.001)
    operator.show_reading("U_X", 0.0002, "V", -0.001, 0.001)
    operator.show_reading("ε", 12.5, "°")
    assert output.getvalue() == (
        "U_X: 0.00123 V [-0.001 V … 0.001 V] HIGH\nU_X: 0.00020 V [-0.001 V … 0.001 V] OK\nε: 12.5000° OK\n"
    )


def test_readings_rewrite_one_line_on_a_tty_and_a_prompt_starts_a_new_line() -> None:
    output = TtyStringIO()
    operator = TerminalOperator(io.StringIO("\n"), output)
    operator.show_reading("U_Y", -0.5, "V", low=0.0)
    operator.show_reading("U_Y", 0.5, "V", low=0.0)
    operator.confirm("Zero trimmed?")
    assert output.getvalue() == (
        "\rU_Y: -0.50000 V [0 V … ] LOW\x1b[K\rU_Y: 0.50000 V [0 V … ] OK\x1b[K\nZero trimmed? [Enter = yes, n = no]: \n"
    )


def test_terminal_show_and_transcript() -> None:
    operator, output = terminal("7\n")
    operator.show("Mount the device on the dividing head")
    assert operator.ask_number("n turns", "") == 7.0
    assert output.getvalue() == "Mount the device on the dividing head\nn turns: 7\n"
    assert operator.transcript == [
        TranscriptEntry("show", "Mount the device on the dividing head"),
        TranscriptEntry("number", "n turns", "7", 7.0),
    ]


def test_scripted_operator_answers_from_a_queue_and_reasks_on_bad_answers() -> None:
    operator = ScriptedOperator(["abc", 11, "2,5", "123 75", "123 27 21.6", "no"])
    assert operator.ask_number("U", "V", 0, 10) == 2.5
    assert operator.ask_angle("Az", 0, 360) == pytest.approx(123.456)
    assert operator.confirm("Ready?") is False
    assert [(entry.answer, entry.refused is None) for entry in operator.transcript] == [
        ("abc", False),
        (11, False),
        ("2,5", True),
        ("123 75", False),
        ("123 27 21.6", True),
        ("no", True),
    ]
    assert operator.transcript[1].refused == "11 V is above the upper limit 10 V"


def test_scripted_operator_runs_out_of_answers() -> None:
    operator = ScriptedOperator(["1"])
    operator.ask_number("first", "V")
    with pytest.raises(OperatorAbort, match="no answer left for “second”"):
        operator.ask_number("second", "V")


def test_scripted_operator_from_a_callable_sees_the_question() -> None:
    seen: list[Question] = []

    def respond(question: Question) -> object:
        seen.append(question)
        return {"confirm": True, "number": 0.5, "angle": "90° 0′", "choice": "2"}[question.kind]

    operator = ScriptedOperator(respond)
    assert operator.confirm("Go?") is True
    assert operator.ask_number("U", "V", 0, 1) == 0.5
    assert operator.ask_angle("Az", 0, 360) == 90.0
    assert operator.ask_choice("Pick", ["a", "b"]) == "b"
    assert seen == [
        Question("confirm", "Go?"),
        Question("number", "U", "V", 0, 1),
        Question("angle", "Az", "°", 0, 360),
        Question("choice", "Pick", choices=("a", "b")),
    ]


def test_a_callable_that_keeps_answering_badly_is_stopped() -> None:
    operator = ScriptedOperator(lambda question: "garbage", max_attempts=3)
    with pytest.raises(OperatorAbort, match="after 3 attempts"):
        operator.ask_number("U", "V")
    assert len(operator.transcript) == 3


def test_scripted_operator_keeps_what_was_shown() -> None:
    operator = ScriptedOperator([], lang="ru")
    operator.show("Установите переключатель SA1 в положение «a»")
    operator.show_reading("U_X", 1.0, "V", 0, 2)
    assert operator.shown == ["Установите переключатель SA1 в положение «a»"]
    assert operator.transcript[1] == TranscriptEntry("reading", "U_X: 1,00000 В [0 В … 2 В] НОРМА", value=1.0)


def test_unknown_language_and_empty_choices_are_refused() -> None:
    with pytest.raises(ValueError, match="lang"):
        ScriptedOperator([], lang="de")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one choice"):
        ScriptedOperator([]).ask_choice("Pick", [])


def test_text_answers_and_keys_reach_the_script_and_the_transcript() -> None:
    seen: list[Question] = []

    def respond(question: Question) -> object:
        seen.append(question)
        return {"engine.on_error": "2", "engine.note": "  cable reseated "}[question.key or ""]

    operator = ScriptedOperator(respond)
    assert operator.ask_choice("On error", ["retry", "abort"], key="engine.on_error") == "abort"
    assert operator.ask_text("Note", key="engine.note") == "cable reseated"
    assert [question.key for question in seen] == ["engine.on_error", "engine.note"]
    assert [entry.key for entry in operator.transcript] == ["engine.on_error", "engine.note"]


def test_text_may_be_empty_and_must_be_text() -> None:
    operator, output = terminal("\n")
    assert operator.ask_text("Reason") == ""
    assert output.getvalue() == "Reason: \n"
    scripted = ScriptedOperator([5, "five"])
    assert scripted.ask_text("Reason") == "five"
    assert scripted.transcript[0].refused == "“5” is not an answer to this question"
