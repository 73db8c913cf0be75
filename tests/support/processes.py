"""The processes a command started, read from /proc: to kill a command and find what it left behind."""

from __future__ import annotations

import os
import time
from pathlib import Path


def children(pid: int) -> list[int]:
    """The live children of ``pid``."""
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(child) for child in (task / "children").read_text().split()]
        except OSError:
            continue
    return found


def descendants(pid: int) -> list[int]:
    """Every process under ``pid``: its children, theirs, …"""
    found = []
    for child in children(pid):
        found += [child, *descendants(child)]
    return found


def alive(pid: int) -> bool:
    """The process exists and is not a zombie waiting to be reaped."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def left_alive(pids: list[int], within_s: float = 10.0) -> list[int]:
    """Those of ``pids`` still alive after ``within_s`` (a simulator stops within a fraction of that)."""
    deadline = time.monotonic() + within_s
    while any(alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [pid for pid in pids if alive(pid)]


def command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def simulators_under(pid: int) -> list[int]:
    """The `npo sim` processes ``pid`` started."""
    return [child for child in descendants(pid) if " sim " in f" {command_line(child)} "]


def kill_all(pids: list[int]) -> None:
    """Tidy up after a failed test: nothing it started is left running."""
    for pid in pids:
        try:
            os.kill(pid, 9)
        except ProcessLookupError:
            pass
