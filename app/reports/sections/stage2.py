"""Stage 2 (εN series): per series the conditions, εN, the dispersion of its per-pair values, Ψ, the
reference azimuth and the error with U (k = t_p(ν_eff)); per condition the mean, the standard deviation over
the repeats and the worst error; per azimuth of the dividing head its sighting and the mean error of its
series, and over the azimuths the part of the error that stays and the part that turns with the azimuth
(`app.maths.azimuth_separation`).

The series run inside ``azimuths[j].conditions[k]``: the dividing head's setting ``head_deg`` is the
variable of ``azimuths[j]``, which sights its own reference; the conditions are the loop variables of
``conditions[k]`` (speed, delay, noise, repeat), re-derived from the stored procedure and parameters; the
delay and noise as applied are the stored ``dus.delay_s``/``dus.noise_v``. Names as in
app/procedures/library/stage2_eps_n.yaml (`Stage2Section.reads`): ``head`` (the head's angle as set),
``reference`` (the X axis azimuth from the gyrocompass, + ``.reading_deg``), ``eps_n`` (+ ``.std_deg``,
``.u_deg``, ``.pairs``, ``.pair_<i>_deg``; the two estimates, ``.estimator``, ``.comparator_deg``,
``.harmonic_deg`` with their u, ``.difference_deg`` and ``.difference_u_deg``; ``.sampling`` and
``.sample_step_deg``), ``azimuth.psi_deg``, ``error.error_deg`` and the check of it.

The εN of a series is the estimate with the smaller u (the series step chooses): its budget's type-A
term is the comparator's over its pairs or the harmonic fit's over its readings accordingly. The
section states how the ДУС readings got their angles and shows both estimates with their difference
against their combined uncertainty.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import ClassVar

from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from app.figures import WIDTH_IN, style, to_svg
from app.maths.azimuth_separation import AxisTilt, AzimuthSeparation, separate
from app.maths.uncertainty import Budget
from app.procedures.decision import combined
from app.procedures.model import Procedure
from app.reports.budgets import (
    EPS_N_BASES,
    SeriesFigures,
    StationInputs,
    budget_inputs,
    largest,
    pooled_noise,
    stage2_error_budget,
    stage2_mean_budget,
)
from app.reports.labels import Labels
from app.reports.plots import decimal_comma, format_number
from app.reports.runs import StageRun
from app.reports.sections.section import Reads, Section
from app.storage.store import Store

VERTICALITY = Reads("verticality", "entry", "verticality")
AZIMUTHS = Reads("azimuths", "loop", fields=("head_deg",))
HEAD = Reads("azimuths.head", "set", "head")
REFERENCE = Reads("azimuths.reference", "entry", "reference", ("reading_deg", "platform_deg", "mirror_offset_deg"))
CONDITIONS = Reads("azimuths.conditions", "loop", fields=("speed_dps", "delay_s", "noise_v"))
DUS = Reads("azimuths.conditions.dus", "set", "dus", ("delay_s", "noise_v"))
SERIES = Reads(
    "azimuths.conditions.series",
    "series",
    "eps_n",
    (
        "pairs",
        "u_deg",
        "std_deg",
        "pair_N_deg",
        "estimator",
        "comparator_deg",
        "comparator_u_deg",
        "harmonic_deg",
        "harmonic_u_deg",
        "harmonic_samples",
        "difference_deg",
        "difference_u_deg",
        "sampling",
        "sample_step_deg",
        "amplitude_v",
    ),
)
AZIMUTH = Reads("azimuths.conditions.azimuth", "compute", "azimuth", ("psi_deg",))
ERROR = Reads("azimuths.conditions.error", "compute", "error", ("error_deg",))
CHECK = Reads("azimuths.conditions.check_azimuth", "check", "error.error_deg")
FLAT_REFERENCE = Reads("reference", "entry", "reference", REFERENCE.fields)
"""The flat layout of before the head's azimuths (procedure 1.0 of 2026 before its session 4): one
sighting, then ``conditions`` at the top."""


def _flat(procedure: Procedure | None) -> bool:
    """Stage 2 recorded before its series were repeated at the head's azimuths: no ``azimuths`` loop."""
    return procedure is not None and not any(s.id == AZIMUTHS.path for s in procedure.steps)


def _flat_reads(reads: list[Reads]) -> list[Reads]:
    """The reads of the azimuths' layout at the flat layout's paths (no azimuth, no head)."""
    flat = []
    for read in reads:
        if read in (AZIMUTHS, HEAD):
            continue
        flat.append(FLAT_REFERENCE if read is REFERENCE else replace(read, path=read.path.removeprefix("azimuths.")))
    return flat


@dataclass(frozen=True)
class Series:
    index: int
    scope: str
    speed_dps: float | None
    delay_s: float | None
    noise_v: float | None
    repeat: int
    eps_n_deg: float | None
    pair_std_deg: float | None
    pairs: int | None
    per_pair_deg: list[float]
    psi_deg: float | None
    reference_deg: float | None
    error_deg: float | None
    expanded_u_deg: float | None
    low_deg: float | None
    high_deg: float | None
    verdict: str | None
    budget: Budget | None
    eps_u_deg: float | None
    condition: tuple[object, ...]
    """The loop's variables but the repeat: the series of one condition share it."""
    turns: float | None = None
    estimates: Estimates | None = None
    azimuth: int = 1
    """The number of the dividing head's setting it ran at."""
    judged_u_deg: float | None = None
    """The U the run judged its check with (None: not known to it, or a run of before it was)."""
    rule: str | None = None
    """The decision rule its check was judged under."""
    figures: SeriesFigures | None = None


@dataclass(frozen=True)
class Estimates:
    """A series' two εN estimates (degrees), which one it reports, and how its readings got their angles."""

    reported: str
    """``harmonic`` or ``comparator``."""
    comparator_deg: float | None
    comparator_u_deg: float | None
    harmonic_deg: float | None
    harmonic_u_deg: float | None
    readings: int | None
    difference_deg: float | None
    difference_u_deg: float | None
    sampling: str | None
    """``triggered``, ``clock``, or None (the series sampled nothing)."""
    step_deg: float | None

    @property
    def agreement(self) -> float | None:
        """|difference| over the combined u: up to 2 the two agree."""
        if self.difference_deg is None or not self.difference_u_deg:
            return None
        return abs(self.difference_deg) / self.difference_u_deg


@dataclass(frozen=True)
class Condition:
    speed_dps: float | None
    delay_s: float | None
    noise_v: float | None
    n: int
    mean_error_deg: float | None
    std_error_deg: float | None
    worst_error_deg: float | None
    expanded_u_deg: float | None
    """Of the mean error."""
    budget: Budget | None


@dataclass(frozen=True)
class Azimuth:
    """One setting of the dividing head: its sighting, and the mean error of the series run there."""

    index: int
    head_deg: float | None
    """The head's angle as set (the operator's confirmation or reading)."""
    reference_deg: float | None
    mirror_reading_deg: float | None
    sighting_platform_deg: float | None
    """The platform angle ε at the sighting."""
    mirror_offset_deg: float | None
    n: int
    mean_error_deg: float | None
    std_error_deg: float | None
    budget: Budget | None
    """Of the mean error: its series' εN, the one sighting, the series' dispersion."""
    turning_deg: float | None = None
    """The fitted part that turns, at this azimuth."""
    residual_deg: float | None = None

    @property
    def expanded_u_deg(self) -> float | None:
        return self.budget.expanded_u if self.budget is not None else None


@dataclass(frozen=True)
class Stage2:
    run: StageRun
    verticality_deg: float | None
    azimuths: list[Azimuth]
    separation: AzimuthSeparation | None
    """Over the azimuths' mean errors; None when no azimuth has one with its budget."""
    axis_tilt: AxisTilt | None
    """The rotation-axis tilt the part that turns implies at the run's latitude."""
    series: list[Series]
    conditions: list[Condition]
    verdict: str
    largest_series_budget: Budget | None
    largest_mean_budget: Budget | None
    gyro_accuracy_arcsec: float | None
    """As the station file states it; None: not stated, and left out of the budgets."""
    samplings: tuple[tuple[str, float | None], ...] = ()
    """How the series' ДУС readings got their angles: (``triggered`` or ``clock``, the step), each once."""
    flat: bool = False
    """Recorded before the head's azimuths (`_flat`): one sighting, nothing to separate."""

    @property
    def compared(self) -> bool:
        """Some series has both estimates to show."""
        return any(s.estimates is not None and s.estimates.harmonic_deg is not None for s in self.series)


def _per_pair(run: StageRun, path: str) -> list[float]:
    rows = run.measured.get(path, {})
    head, _, tail = SERIES.value("pair_N_deg").partition("N")
    numbered = []
    for name, row in rows.items():
        if name.startswith(head) and name.endswith(tail) and row["value"] is not None:
            numbered.append((int(name[len(head) : -len(tail)]), row["value"]))
    return [value for _, value in sorted(numbered)]


def series_figures(run: StageRun, scope: str) -> SeriesFigures:
    """A series' figures as the run's budget step took them (`SeriesFigures.of` its stored fields)."""
    path = SERIES.at(scope)
    fields = {
        name: run.value(path, SERIES.value(name))
        for name in ("u_deg", "pairs", "std_deg", "harmonic_u_deg", "harmonic_samples", "amplitude_v")
    }
    return SeriesFigures.of({**fields, "estimator": run.text(path, SERIES.value("estimator"))})


def _series(
    run: StageRun,
    index: int,
    scope: str,
    reference: float | None,
    inputs: StationInputs,
    azimuth: int,
    earlier: list[SeriesFigures],
) -> Series:
    """``earlier``: the figures of the series of its condition run before it, whose trip noise its
    εN term pools with its own, as the run's budget step did."""
    bindings = run.bindings[scope]
    path = SERIES.at(scope)
    pairs = run.value(path, SERIES.value("pairs"))
    check = run.row(CHECK.at(scope), CHECK.value())
    estimates = _estimates(run, path)
    figures = series_figures(run, scope)
    budget = stage2_error_budget(inputs, figures, pooled_noise([*earlier, figures]))
    eps_n_row = next((row for row in budget.rows if row.name in EPS_N_BASES), None) if budget else None
    eps_u = eps_n_row.u if eps_n_row is not None else run.value(path, SERIES.value("u_deg"))
    delay = run.value(DUS.at(scope), DUS.value("delay_s"))
    noise = run.value(DUS.at(scope), DUS.value("noise_v"))
    return Series(
        index=index,
        scope=scope,
        speed_dps=bindings.get("speed_dps"),
        delay_s=delay if delay is not None else bindings.get("delay_s"),
        noise_v=noise if noise is not None else bindings.get("noise_v"),
        repeat=int(bindings.get("repeat", 1)),
        eps_n_deg=run.value(path, SERIES.value()),
        pair_std_deg=run.value(path, SERIES.value("std_deg")),
        pairs=int(pairs) if pairs else None,
        per_pair_deg=_per_pair(run, path),
        psi_deg=run.value(AZIMUTH.at(scope), AZIMUTH.value("psi_deg")),
        reference_deg=reference,
        error_deg=run.value(ERROR.at(scope), ERROR.value("error_deg")),
        expanded_u_deg=budget.expanded_u if budget else None,
        low_deg=check["low"] if check else None,
        high_deg=check["high"] if check else None,
        verdict=check["verdict"] if check else None,
        judged_u_deg=check["expanded_uncertainty"] if check else None,
        rule=check["decision_rule"] if check else None,
        budget=budget,
        eps_u_deg=eps_u,
        condition=_condition_of(bindings),
        turns=bindings.get("turns_each_way"),
        estimates=estimates,
        azimuth=azimuth,
        figures=figures,
    )


def _condition_of(bindings: Mapping[str, object]) -> tuple[object, ...]:
    """The loop's variables but the repeat's number: the series of one condition share it."""
    return tuple(sorted((k, v) for k, v in bindings.items() if k != "repeat"))


def _estimates(run: StageRun, path: str) -> Estimates | None:
    """The two estimates as the series stored them; None for a series of before they were stored."""
    reported = run.text(path, SERIES.value("estimator"))
    if reported is None:
        return None
    readings = run.value(path, SERIES.value("harmonic_samples"))
    return Estimates(
        reported=reported,
        comparator_deg=run.value(path, SERIES.value("comparator_deg")),
        comparator_u_deg=run.value(path, SERIES.value("comparator_u_deg")),
        harmonic_deg=run.value(path, SERIES.value("harmonic_deg")),
        harmonic_u_deg=run.value(path, SERIES.value("harmonic_u_deg")),
        readings=int(readings) if readings is not None else None,
        difference_deg=run.value(path, SERIES.value("difference_deg")),
        difference_u_deg=run.value(path, SERIES.value("difference_u_deg")),
        sampling=run.text(path, SERIES.value("sampling")),
        step_deg=run.value(path, SERIES.value("sample_step_deg")),
    )


def _mean_budget(done: list[Series], inputs: StationInputs) -> Budget | None:
    """The budget of the mean error of series that all have their εN u."""
    if not done or not all(s.eps_u_deg is not None for s in done):
        return None
    errors = [s.error_deg for s in done if s.error_deg is not None]
    pairs = min(s.pairs or 0 for s in done)
    harmonic = [s.estimates.readings for s in done if s.estimates is not None and s.estimates.reported == "harmonic"]
    readings = min(r for r in harmonic if r is not None) if len(harmonic) == len(done) and all(harmonic) else None
    return stage2_mean_budget(inputs, [s.eps_u_deg for s in done if s.eps_u_deg is not None], pairs, errors, readings)


def _condition(members: list[Series], inputs: StationInputs) -> Condition:
    done = [s for s in members if s.error_deg is not None]
    errors = [s.error_deg for s in done if s.error_deg is not None]
    budget = _mean_budget(done, inputs)
    first = members[0]
    return Condition(
        first.speed_dps,
        first.delay_s,
        first.noise_v,
        len(errors),
        math.fsum(errors) / len(errors) if errors else None,
        statistics.stdev(errors) if len(errors) >= 2 else None,
        max(errors, key=abs) if errors else None,
        budget.expanded_u if budget else None,
        budget,
    )


def _azimuth(run: StageRun, index: int, scope: str, members: list[Series], inputs: StationInputs) -> Azimuth:
    """The azimuth of iteration ``scope`` of the azimuths' loop; "": the one sighting of a flat run."""
    done = [s for s in members if s.error_deg is not None]
    errors = [s.error_deg for s in done if s.error_deg is not None]
    reference = REFERENCE.at(scope) if scope else FLAT_REFERENCE.at()
    return Azimuth(
        index,
        run.value(HEAD.at(scope), HEAD.value()) if scope else None,
        run.value(reference, REFERENCE.value()),
        run.value(reference, REFERENCE.value("reading_deg")),
        run.value(reference, REFERENCE.value("platform_deg")),
        run.value(reference, REFERENCE.value("mirror_offset_deg")),
        len(errors),
        math.fsum(errors) / len(errors) if errors else None,
        statistics.stdev(errors) if len(errors) >= 2 else None,
        _mean_budget(done, inputs),
    )


def _separated(azimuths: list[Azimuth]) -> tuple[list[Azimuth], AzimuthSeparation | None]:
    """The fit over the azimuths whose mean error, reference and budget are known, each at its device
    azimuth Ψ_ref; the azimuths again with the turning part and the residual at each."""
    known = [
        a
        for a in azimuths
        if a.mean_error_deg is not None and a.reference_deg is not None and a.budget and a.budget.combined_u > 0
    ]
    if not known:
        return azimuths, None
    separation = separate(
        [a.reference_deg for a in known if a.reference_deg is not None],
        [a.mean_error_deg for a in known if a.mean_error_deg is not None],
        [a.budget.combined_u for a in known if a.budget is not None],
        [max(a.budget.dof_eff, 1.0) for a in known if a.budget is not None],
    )
    if not separation.separated:
        return azimuths, separation
    residuals = dict(zip((a.index for a in known), separation.residuals_deg, strict=True))
    return [
        replace(
            a,
            turning_deg=separation.turning_deg(a.reference_deg)
            if a.index in residuals and a.reference_deg is not None
            else None,
            residual_deg=residuals.get(a.index),
        )
        for a in azimuths
    ], separation


def stage2(run: StageRun) -> Stage2:
    inputs = budget_inputs(run.station)
    series: list[Series] = []
    members: dict[int, list[Series]] = {}
    flat = _flat(run.procedure)
    scopes = [""] if flat else run.loop_scopes(AZIMUTHS.path)
    for number, azimuth_scope in enumerate(scopes, start=1):
        reference = run.value(REFERENCE.at(azimuth_scope) if azimuth_scope else FLAT_REFERENCE.at(), REFERENCE.value())
        for scope in run.loop_scopes(CONDITIONS.path.rsplit(".", 1)[-1], within=azimuth_scope):
            condition = _condition_of(run.bindings[scope])
            earlier = [s.figures for s in series if s.condition == condition]
            series.append(_series(run, len(series) + 1, scope, reference, inputs, number, earlier))
            members.setdefault(number, []).append(series[-1])
    azimuths = [
        _azimuth(run, number, scope, members.get(number, []), inputs) for number, scope in enumerate(scopes, start=1)
    ]
    separation = None
    if not flat:
        azimuths, separation = _separated(azimuths)
    grouped: dict[tuple[object, ...], list[Series]] = {}
    for s in series:
        grouped.setdefault(s.condition, []).append(s)
    conditions = [_condition(members, inputs) for members in grouped.values()]
    verdict = combined([s.verdict for s in series], bool(series) and run.info["status"] == "passed")
    samplings = {
        (s.estimates.sampling, s.estimates.step_deg): None
        for s in series
        if s.estimates is not None and s.estimates.sampling is not None
    }
    latitude = run.info.get("latitude_deg")
    return Stage2(
        run,
        run.value(VERTICALITY.at(), VERTICALITY.value()),
        azimuths,
        separation,
        separation.axis_tilt(float(latitude)) if separation is not None and latitude is not None else None,
        series,
        conditions,
        verdict,
        largest([s.budget for s in series]),
        largest([c.budget for c in conditions]),
        inputs.gyro_accuracy_arcsec,
        tuple(samplings),
        flat,
    )


def series_plot(stage: Stage2, labels: Labels) -> str | None:
    """Each series' azimuth error against the gyrocompass's reference (the zero line), in arcminutes
    with its U (k = 2) as an error bar, by series number; a colour per condition, the tolerance as
    dashed lines, the legend outside the data."""
    series = [s for s in stage.series if s.error_deg is not None]
    if not series:
        return None
    with style():
        figure = Figure(figsize=(WIDTH_IN, 2.7), layout="constrained")
        axes = figure.add_subplot()
        by_condition: dict[tuple[object, ...], list[Series]] = {}
        for s in series:
            by_condition.setdefault(s.condition, []).append(s)
        for members in by_condition.values():
            first = members[0]
            label = (
                f"{format_number(first.speed_dps or 0, labels)} {labels.term('unit', 'deg/s')}, "
                f"{format_number(first.delay_s or 0, labels)} {labels.term('unit', 's')}, "
                f"{format_number(first.noise_v or 0, labels)} {labels.term('unit', 'V')}"
            )
            axes.errorbar(
                [s.index for s in members],
                [(s.error_deg or 0.0) * 60.0 for s in members],
                yerr=[(s.expanded_u_deg or 0.0) * 60.0 for s in members],
                marker="o",
                markersize=3,
                linestyle="none",
                capsize=2,
                label=label,
            )
        axes.axhline(0.0, color="#111", linewidth=0.9, label=labels.plot_reference)
        tolerance = [s.high_deg for s in series if s.high_deg is not None]
        if tolerance:
            for sign in (1, -1):
                axes.axhline(
                    sign * max(tolerance) * 60.0,
                    color="#c00000",
                    linewidth=0.8,
                    linestyle="--",
                    label=labels.plot_tolerance if sign == 1 else None,
                )
        axes.xaxis.set_major_locator(MaxNLocator(integer=True))
        axes.set_xlim(0.4, len(stage.series) + 0.6)
        decimal_comma(axes, labels)
        axes.set_xlabel(labels.series_number)
        axes.set_ylabel(labels.plot_series_axis)
        axes.set_title(labels.plot_series)
        axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, title=labels.plot_conditions)
    return to_svg(figure)


class Stage2Section(Section):
    procedure: ClassVar[str | None] = "stage2_eps_n"
    template = "_stage2.html.j2"
    title = "stage 2 section"

    def reads(self, procedure: Procedure) -> list[Reads]:
        reads = [VERTICALITY, AZIMUTHS, HEAD, REFERENCE, CONDITIONS, DUS, SERIES, AZIMUTH, ERROR, CHECK]
        return _flat_reads(reads) if _flat(procedure) else reads

    def build(self, store: Store, run: StageRun) -> Stage2:
        return stage2(run)

    def plots(self, data: Stage2, labels: Labels) -> dict[str, str | None]:
        return {"series": series_plot(data, labels)}

    def budgets(self, data: Stage2, labels: Labels) -> list[tuple[Budget | None, str]]:
        return [
            (data.largest_series_budget, labels.term("measurand", "azimuth")),
            (data.largest_mean_budget, labels.term("measurand", "azimuth_mean")),
        ]


SECTION = Stage2Section()
