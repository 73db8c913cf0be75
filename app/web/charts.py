"""The trend chart of the calibration history: an inline SVG, drawn here, no script needed.

One line per device: the value as left (``after``, filled dots with their standard uncertainty as
bars) and the value as found (``before``, hollow dots), against the date of the calibration.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Sequence
from html import escape
from typing import Any

from app.web import i18n
from drivers.texts import quantity, term

WIDTH, HEIGHT = 860, 310
LEFT, RIGHT, TOP, BOTTOM = 78, 210, 16, 50
COLOURS = ("#1f4e8c", "#b05a00", "#1d6b2c", "#7a2a8c", "#8c1f2a", "#2a7a7a")


def _moment(iso: str) -> float:
    return dt.datetime.fromisoformat(iso).timestamp()


def _ticks(low: float, high: float, count: int = 5) -> list[float]:
    if high <= low:
        return [low]
    raw = (high - low) / count
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw)
    first = math.ceil(low / step) * step
    ticks = []
    value = first
    while value <= high + step * 1e-9:
        ticks.append(round(value, 12))
        value += step
    return ticks


def trend_svg(entries: Sequence[Any], lang: str) -> str:
    """The chart of ``entries`` (`app.storage.history.CalibrationEntry`, one sensor and quantity)."""
    points = [(e, _moment(e.date)) for e in entries if e.after is not None or e.before is not None]
    if not points:
        return ""
    values: list[float] = []
    for entry, _ in points:
        for value, u in ((entry.after, entry.after_u), (entry.before, None)):
            if value is not None and math.isfinite(value):
                values += [value - (u or 0.0), value + (u or 0.0)]
    low, high = min(values), max(values)
    if high - low < 1e-12:
        pad = abs(high) * 0.01 or 1e-6
        low, high = low - pad, high + pad
    pad = (high - low) * 0.08
    low, high = low - pad, high + pad
    t0, t1 = min(t for _, t in points), max(t for _, t in points)
    if t1 - t0 < 1:
        t0, t1 = t0 - 43200, t1 + 43200
    plot_w, plot_h = WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM

    def x(t: float) -> float:
        return LEFT + (t - t0) / (t1 - t0) * plot_w

    def y(v: float) -> float:
        return TOP + (high - v) / (high - low) * plot_h

    unit_code = points[0][0].unit
    unit = escape(term("unit", unit_code, lang))

    def shown(value: float) -> str:
        return quantity(value, unit_code, lang)

    parts = [
        f'<svg class="trend" viewBox="0 0 {WIDTH} {HEIGHT}" role="img" xmlns="http://www.w3.org/2000/svg">',
        f'<rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h}" fill="#fff" stroke="#888"/>',
    ]
    for tick in _ticks(low, high):
        parts.append(f'<line x1="{LEFT}" x2="{LEFT + plot_w}" y1="{y(tick):.1f}" y2="{y(tick):.1f}" stroke="#e3e7ec"/>')
        parts.append(f'<text x="{LEFT - 6}" y="{y(tick) + 4:.1f}" text-anchor="end" class="tick">{tick:.6g}</text>')
    days = sorted({dt.datetime.fromtimestamp(t).date() for _, t in points})
    labelled = days if len(days) <= 6 else [days[round(i * (len(days) - 1) / 5)] for i in range(6)]
    for day in dict.fromkeys(labelled):
        t = dt.datetime.combine(day, dt.time(12)).timestamp()
        if t0 <= t <= t1:
            parts.append(
                f'<text x="{x(t):.1f}" y="{TOP + plot_h + 16}" text-anchor="middle" class="tick">'
                f"{day.isoformat()}</text>"
            )
    parts.append(
        f'<text x="14" y="{TOP + plot_h / 2:.0f}" transform="rotate(-90 14 {TOP + plot_h / 2:.0f})" '
        f'text-anchor="middle" class="axis">{unit}</text>'
    )
    parts.append(
        f'<text x="{LEFT + plot_w / 2:.0f}" y="{HEIGHT - 6}" text-anchor="middle" class="axis">'
        f"{escape(i18n.text('history.axis_time', lang))}</text>"
    )
    devices = list(dict.fromkeys(entry.device for entry, _ in points))
    for number, device in enumerate(devices):
        colour = COLOURS[number % len(COLOURS)]
        mine = [(e, t) for e, t in points if e.device == device]
        line = " ".join(f"{x(t):.1f},{y(e.after):.1f}" for e, t in mine if e.after is not None)
        if line:
            parts.append(f'<polyline points="{line}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
        for entry, t in mine:
            if entry.before is not None:
                parts.append(
                    f'<circle cx="{x(t):.1f}" cy="{y(entry.before):.1f}" r="3.5" fill="#fff" '
                    f'stroke="{colour}" stroke-width="1.2"><title>{escape(device)}, '
                    f"{escape(i18n.text('history.point_before', lang, run=entry.run_id, value=shown(entry.before)))}"
                    "</title></circle>"
                )
            if entry.after is not None:
                if entry.after_u:
                    parts.append(
                        f'<line x1="{x(t):.1f}" x2="{x(t):.1f}" y1="{y(entry.after - entry.after_u):.1f}" '
                        f'y2="{y(entry.after + entry.after_u):.1f}" stroke="{colour}"/>'
                    )
                ring = ' stroke="#b00000" stroke-width="2"' if entry.exceeded else ""
                parts.append(
                    f'<circle cx="{x(t):.1f}" cy="{y(entry.after):.1f}" r="4" fill="{colour}"{ring}>'
                    f"<title>{escape(device)}, "
                    f"{escape(i18n.text('history.point_after', lang, run=entry.run_id, value=shown(entry.after)))}"
                    "</title></circle>"
                )
        legend_y = TOP + 14 + number * 18
        parts.append(
            f'<circle cx="{LEFT + plot_w + 16}" cy="{legend_y - 4}" r="4" fill="{colour}"/>'
            f'<text x="{LEFT + plot_w + 26}" y="{legend_y}" class="legend">{escape(device)}</text>'
        )
    base = TOP + 14 + len(devices) * 18 + 8
    for number, (marker, key) in enumerate(
        (
            ('r="4" fill="#555"', "history.legend_after"),
            ('r="3.5" fill="#fff" stroke="#555"', "history.legend_before"),
            ('r="4" fill="#fff" stroke="#b00000" stroke-width="2"', "history.legend_exceeded"),
        )
    ):
        y_legend = base + 18 * number
        parts.append(
            f'<circle cx="{LEFT + plot_w + 16}" cy="{y_legend - 4}" {marker}/>'
            f'<text x="{LEFT + plot_w + 26}" y="{y_legend}" class="legend">{escape(i18n.text(key, lang))}</text>'
        )
    parts.append("</svg>")
    return "".join(parts)
