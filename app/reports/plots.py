"""What the protocol's plots share, and the plot of the calibration history (a stage-1 section's
trend, and `npo history plot`). Each section draws its own plots (`app.reports.sections`) with
matplotlib as SVG to embed in the HTML (and so in the PDF).

Text stays text, in the document's font, so it is selectable and the PDF embeds one font; the style
and the reproducible saving are `app.figures`'.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Sequence

from matplotlib.axes import Axes
from matplotlib.dates import AutoDateLocator, ConciseDateFormatter
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter

from app.figures import WIDTH_IN, style, to_svg
from app.reports.budgets import Stage1Coverage
from app.reports.labels import Labels
from app.storage.history import CalibrationEntry

DATE_FORMATS = {
    "formats": ["%Y", "%Y-%m", "%m-%d", "%H:%M", "%H:%M", "%S.%f"],
    "zero_formats": ["", "%Y", "%Y-%m", "%m-%d", "%H:%M", "%H:%M"],
    "offset_formats": ["", "%Y", "%Y-%m", "%Y-%m-%d", "%Y-%m-%d", "%Y-%m-%d %H:%M"],
}
"""Date ticks in numbers (ISO 8601 order), the same in both languages: no month names of one locale."""


def decimal_comma(axes: Axes, labels: Labels, *, x: bool = True) -> None:
    """Russian ticks with a decimal comma, as the protocol's tables print numbers."""
    if labels.lang != "ru":
        return
    formatter = FuncFormatter(lambda value, _: f"{value:g}".replace(".", ",").replace("-", "−"))
    axes.yaxis.set_major_formatter(formatter)
    if x:
        axes.xaxis.set_major_formatter(formatter)


def format_number(value: float, labels: Labels) -> str:
    text = f"{value:g}"
    return text.replace(".", ",") if labels.lang == "ru" else text


def trend_figure(
    entries: Sequence[CalibrationEntry], labels: Labels, coverage: Stage1Coverage | None = None
) -> Figure | None:
    """Calibration results in time: one panel per sensor and quantity, one line per device; the
    value after trimming with its U = k·u, k = t_p(ν) of that run's readings from ``coverage``
    (`app.reports.budgets.stage1_coverage`; k = 2 where it is not known, ν infinite), the value as
    found hollow, a limit exceeded in red."""
    coverage = coverage or {}
    panels_of: dict[tuple[str, str], list[CalibrationEntry]] = {}
    for entry in entries:
        panels_of.setdefault((entry.sensor, entry.quantity), []).append(entry)
    if not panels_of:
        return None
    keys = sorted(panels_of)
    columns = 2 if len(keys) > 1 else 1
    rows = math.ceil(len(keys) / columns)
    with style():
        figure = Figure(figsize=(WIDTH_IN, 1.7 * rows + 0.7), layout="constrained")
        grid = figure.subplots(rows, columns, squeeze=False)
        for index, key in enumerate(keys):
            axes = grid[index // columns][index % columns]
            devices: dict[str, list[CalibrationEntry]] = {}
            for entry in panels_of[key]:
                devices.setdefault(entry.device, []).append(entry)
            for device, points in sorted(devices.items()):
                when = [dt.datetime.fromisoformat(e.date) for e in points if e.after is not None]
                after = [e.after for e in points if e.after is not None]
                errors = [
                    coverage.get((e.run_id, e.sensor, e.quantity, "after"), (2.0, math.inf))[0] * (e.after_u or 0.0)
                    for e in points
                    if e.after is not None
                ]
                line = axes.errorbar(
                    when, after, yerr=errors, marker="o", markersize=3, linewidth=0.8, capsize=2, label=device
                )
                found = [(dt.datetime.fromisoformat(e.date), e.before) for e in points if e.before is not None]
                if found:
                    axes.plot(
                        [w for w, _ in found],
                        [v for _, v in found],
                        linestyle="none",
                        marker="o",
                        markersize=3,
                        markerfacecolor="none",
                        color=line.lines[0].get_color(),
                    )
                flagged = [(dt.datetime.fromisoformat(e.date), e.after) for e in points if e.exceeded and e.after]
                if flagged:
                    axes.plot(
                        [w for w, _ in flagged],
                        [v for _, v in flagged],
                        linestyle="none",
                        marker="o",
                        markersize=7,
                        markerfacecolor="none",
                        color="#c00000",
                    )
            sensor, quantity = key
            unit = labels.term("unit", panels_of[key][0].unit)
            axes.set_title(f"{labels.term('sensor', sensor)}: {labels.term('quantity', quantity).lower()}, {unit}")
            moments = [dt.datetime.fromisoformat(e.date) for e in panels_of[key]]
            pad = max((max(moments) - min(moments)) * 0.08, dt.timedelta(days=1))
            axes.set_xlim(min(moments) - pad, max(moments) + pad)  # one day's calibrations: the days around it
            locator = AutoDateLocator(minticks=3, maxticks=6)
            axes.xaxis.set_major_locator(locator)
            axes.xaxis.set_major_formatter(ConciseDateFormatter(locator, **DATE_FORMATS))
            decimal_comma(axes, labels, x=False)
            if len(devices) > 1 and index == 0:
                axes.legend(frameon=False, title=labels.device_serial)
        for index in range(len(keys), rows * columns):
            grid[index // columns][index % columns].set_visible(False)
        figure.legend(handles=_marker_key(labels), loc="outside lower center", ncols=3, frameon=False)
    return figure


def _marker_key(labels: Labels) -> list[Line2D]:
    """What the markers mean: the value as left with its U, as found, and a drift beyond its limit."""
    return [
        Line2D([], [], color="#555", marker="o", markersize=3, linewidth=0.8, label=labels.trend_after),
        Line2D(
            [],
            [],
            color="#555",
            marker="o",
            markersize=3,
            markerfacecolor="none",
            linestyle="none",
            label=labels.trend_before,
        ),
        Line2D(
            [],
            [],
            color="#c00000",
            marker="o",
            markersize=7,
            markerfacecolor="none",
            linestyle="none",
            label=labels.trend_exceeded,
        ),
    ]


def trend_plot(
    entries: Sequence[CalibrationEntry], labels: Labels, coverage: Stage1Coverage | None = None
) -> str | None:
    figure = trend_figure(entries, labels, coverage)
    return None if figure is None else to_svg(figure)
