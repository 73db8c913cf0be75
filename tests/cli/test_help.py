"""`--help` of every command says what each argument is and, where it has one, its default."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Iterator

from app.cli.main import build_parser

QUIET = (argparse._HelpAction, argparse._VersionAction)


def commands(parser: argparse.ArgumentParser, path: str = "npo") -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from commands(sub, f"{path} {name}")


def test_every_command_and_argument_says_what_it_is_and_its_default() -> None:
    silent, no_default = [], []
    for path, parser in commands(build_parser()):
        for action in parser._actions:
            if isinstance(action, (*QUIET, argparse._SubParsersAction)):
                continue
            name = f"{path} {'/'.join(action.option_strings) or action.dest}"
            if not action.help:
                silent.append(name)
                continue
            has_default = action.default not in (None, False, [], argparse.SUPPRESS)
            if has_default and "default" not in action.help:
                no_default.append(f"{name} (default {action.default!r})")
    assert not silent, f"arguments without a help text: {silent}"
    assert not no_default, f"arguments whose help does not give their default: {no_default}"


def test_every_subcommand_has_a_help_line() -> None:
    missing = []
    for path, parser in commands(build_parser()):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                named = {choice.dest for choice in action._choices_actions}
                missing += [f"{path} {name}" for name in action.choices if name not in named]
    assert not missing


def test_the_help_reads_from_the_command_line() -> None:
    shown = subprocess.run(
        [sys.executable, "-m", "app.cli.main", "report", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "html, pdf or both (default both)" in " ".join(shown.split())
    assert "it must exist" in shown
