"""HTML from the Jinja2 templates of app/reports/templates/ (package data), and the PDF from that same
HTML (WeasyPrint).

Both are reproducible byte for byte: the HTML holds no time but the stored ones, its plots carry no
date, and the PDF's only clock readings — its metadata dates and the ``modified`` stamp fontTools
writes into each embedded font subset — are pinned to the protocol's date of issue (the metadata
through ``dcterms`` meta tags, the fonts through ``SOURCE_DATE_EPOCH``, which fontTools honours).
"""

from __future__ import annotations

import base64
import datetime as dt
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
from markupsafe import Markup

from app import __version__
from app.maths.uncertainty import HP34401A_10V_1YEAR
from app.reports.labels import Labels
from app.reports.protocol import Protocol
from drivers import texts
from drivers.texts import decimal

if TYPE_CHECKING:
    from app.study.runner import StudyResult

TEMPLATES_DIR = Path(str(resources.files("app.reports") / "templates"))


def number(value: float | int | None, digits: int, lang: str) -> str:
    """A number as the protocol prints it: fixed decimals, a decimal comma in Russian, — for none."""
    return "—" if value is None else decimal(float(value), digits, lang)


def short(value: Any, lang: str) -> str:
    """A parameter as written: the shortest form of a number, anything else as it is."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    text = f"{value:g}"
    return text.replace(".", ",") if lang == "ru" else text


def value_of(value: float | None, unit: str, lang: str) -> str:
    """In the decimals of its unit, as every display prints it (`drivers.texts.DIGITS`)."""
    return texts.number(value, unit, lang)


def with_uncertainty(value: float | None, expanded_u: float | None, unit: str, lang: str) -> str:
    """``value ± U`` in the unit's decimals; the value alone where it has no U."""
    if value is None or expanded_u is None:
        return value_of(value, unit, lang)
    return f"{value_of(value, unit, lang)} ±\u00a0{value_of(expanded_u, unit, lang)}"  # wraps before ±, not after


def unit_symbol(unit: str, lang: str) -> Markup:
    """A unit's symbol kept whole on its line (a table cell breaks before it, never inside it)."""
    symbol = texts.term("unit", unit, lang)
    return Markup('<span class="u">{}</span>').format(symbol) if symbol else Markup("")


def when(iso: str | None) -> str:
    """A stored UTC timestamp to the minute."""
    if not iso:
        return "—"
    return dt.datetime.fromisoformat(iso).astimezone(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")


def embed_svg(svg: str | None) -> Markup:
    """An SVG plot as an ``<img>`` with a data URI: still vector, its text still text, the HTML still
    one self-contained file; WeasyPrint draws it through its SVG renderer without cascading the
    page's CSS over every element, six times faster than an inline ``<svg>`` of the same plot."""
    if not svg:
        return Markup("")
    encoded = base64.b64encode(svg.encode("utf-8")).decode("ascii")
    return Markup(f'<img class="plot-image" alt="" src="data:image/svg+xml;base64,{encoded}">')


@lru_cache(maxsize=2)
def environment(lang: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES_DIR),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["num"] = lambda value, digits=4: number(value, digits, lang)
    env.filters["val"] = lambda value, unit: value_of(value, unit, lang)
    env.filters["arcmin"] = lambda value_deg, digits=2: number(
        None if value_deg is None else value_deg * 60.0, digits, lang
    )
    env.filters["pm"] = lambda value, u, unit: with_uncertainty(value, u, unit, lang)
    env.filters["dof"] = lambda value: "> 1000" if value > 1000 else number(value, 1, lang)
    env.filters["g"] = lambda value: short(value, lang)
    env.filters["when"] = when
    env.filters["unit"] = lambda unit: unit_symbol(unit, lang)
    env.filters["identity"] = lambda stored: texts.identity(stored, lang)
    env.filters["said"] = lambda stored, stored_said: texts.rendered(stored, stored_said, lang)
    env.globals["inf"] = math.inf
    env.filters["svg"] = embed_svg
    return env


def _plots(protocol: Protocol, labels: Labels) -> dict[int, dict[str, str | None]]:
    """Run id → its section's plots, drawn in the protocol's language."""
    return {part.run.run_id: part.section.plots(part.data, labels) for part in protocol.parts}


def study_html(study: StudyResult | None, lang: str) -> Markup:
    """The εN accuracy study as the last part of the results (app.study.section), or nothing."""
    if study is None:
        return Markup("")
    # matplotlib: only a protocol with a study pays for it
    from app.study.section import study_section_html

    return Markup(study_section_html(study, lang))  # type: ignore[arg-type]


def render_html(protocol: Protocol, lang: str, study: StudyResult | None = None) -> bytes:
    """The protocol in ``lang``; with ``study`` (a saved `npo study eps-n`), its section ends the results."""
    labels = Labels(lang)
    context: dict[str, Any] = {
        "p": protocol,
        "L": labels,
        "lang": lang,
        "plots": _plots(protocol, labels),
        "study_html": study_html(study, lang),
        "software_version": __version__,
        "voltmeter_spec": HP34401A_10V_1YEAR,
        "css": (TEMPLATES_DIR / "protocol.css").read_text(encoding="utf-8"),
    }
    return environment(lang).get_template("protocol.html.j2").render(context).encode("utf-8")


@contextmanager
def _source_date(issued: str) -> Iterator[None]:
    """SOURCE_DATE_EPOCH at the date of issue while a PDF is written, then as it was."""
    epoch = int(dt.datetime.fromisoformat(issued).replace(tzinfo=dt.UTC).timestamp())
    saved = os.environ.get("SOURCE_DATE_EPOCH")
    os.environ["SOURCE_DATE_EPOCH"] = str(epoch)
    try:
        yield
    finally:
        if saved is None:
            del os.environ["SOURCE_DATE_EPOCH"]
        else:
            os.environ["SOURCE_DATE_EPOCH"] = saved


def render_pdf(html: bytes, issued: str, identifier: str) -> bytes:
    """The PDF of the protocol's HTML, with its fonts embedded (subsets) and its text selectable;
    ``identifier`` (the number and language) is the PDF's file identifier, the same at every rendering."""
    import weasyprint  # slow to import; the HTML alone does not need it

    with _source_date(issued):
        document = weasyprint.HTML(string=html.decode("utf-8"), base_url=str(TEMPLATES_DIR))
        return bytes(document.write_pdf(pdf_identifier=identifier.encode("utf-8")))
