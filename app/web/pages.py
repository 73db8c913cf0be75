"""The console's pages as the templates see them: the Jinja2 environment, its time and angle filters,
and the number and time formats the console's context gives them in the page's language."""

from __future__ import annotations

import datetime as dt
import math
from importlib import resources
from pathlib import Path
from typing import Any

import jinja2

from app import __version__
from app.web import i18n
from drivers.angles import format_dms
from drivers.texts import decimal, significant

TEMPLATES = Path(str(resources.files("app.web") / "templates"))
PANELS = ("status", "question", "messages", "live", "matrix", "results")
"""The live panels of a run's page, each sent as one event of its stream."""


def fmt(value: Any, lang: str, digits: int = 6) -> str:
    """A value of no known unit (an operator's answer) in ``lang``'s decimal sign."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return str(value)
        return significant(value, digits, lang).replace("-", "−")
    return str(value)


def fmt_seconds(seconds: float | None, lang: str) -> str:
    if seconds is None:
        return "—"
    seconds = max(0.0, seconds)
    if seconds < 90:
        return i18n.text("time.s", lang, value=f"{seconds:.0f}")
    minutes = seconds / 60
    if minutes < 90:
        return i18n.text("time.min", lang, value=f"{minutes:.0f}")
    return i18n.text("time.h", lang, value=decimal(minutes / 60, 1, lang))


def fmt_when(iso: str | None) -> str:
    if not iso:
        return "—"
    try:
        moment = dt.datetime.fromisoformat(iso).astimezone()
    except ValueError:
        return iso
    return moment.strftime("%Y-%m-%d %H:%M:%S")


def fmt_angle(value: float | None) -> str:
    return "—" if value is None else format_dms(value, 0)


def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=jinja2.select_autoescape(("html",)),
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
    )
    env.filters.update(when=fmt_when, dms=fmt_angle)
    env.globals.update(version=__version__, panels=PANELS)
    return env
