"""One εN series with the ДУС signal sampled meanwhile, and the choice of the εN to report: what the
series step and `npo series --sampling` share.

``sampling`` says how the readings get their platform angles: ``clock`` pairs them with the drive's
progress reports by the PC's clock (`app.engine.sampling`); ``triggered`` has the drive's sampling
output trigger the voltmeter at the multiples of a step and pairs them by their order
(`app.engine.triggered_sampling`). The comparator's trips come from the same series either way.

The εN reported is the estimate with the smaller u: the harmonic fit's when its readings were taken
on the triggers and its u is the smaller (or the comparator has no u, with a single pair), else the
comparator's; the other is the independent check, with their difference and its combined u
√(u_fit² + u_comparator²). A fit of clock-paired readings is never reported: its u, from its
residuals, knows nothing of the pairing's timing errors, which through the bench's links make it
scatter 8 to 12 times its u (docs/accuracy.md) — it stays beside the comparator as it always has.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from app.engine.sampling import SeriesSampler
from app.engine.triggered_sampling import SamplingStepError, TriggeredSampler, sampling_step_deg
from app.maths.angles import wrap_180
from app.maths.eps_n import EpsNResult
from app.maths.harmonic import HarmonicFitError, HarmonicResult, harmonic_fit_arrays
from drivers.errors import said_of
from drivers.protocols import (
    ComparatorEvent,
    Platform,
    SamplingPlatform,
    SeriesProgress,
    TriggeredVoltmeter,
    Voltmeter,
)
from drivers.texts import Said, render, said, said_quantity, said_term, verbatim

Sampling = Literal["clock", "triggered"]
SAMPLINGS: tuple[Sampling, ...] = ("clock", "triggered")


class CannotSample(Exception):
    """The instruments cannot sample as asked, or no step of the sampling output suits the series; ``said``,
    why, as the catalogue says it (the message is its English)."""

    def __init__(self, what: Said) -> None:
        super().__init__(render(what, "en"))
        self.said = what


@dataclass
class SampledSeries:
    events: list[ComparatorEvent]
    sampling: Sampling | None
    step_deg: float | None = None
    """The sampling output's step (triggered)."""
    directions: list[str] = field(default_factory=list)
    angles_deg: list[float] = field(default_factory=list)
    volts: list[float] = field(default_factory=list)
    fit: HarmonicResult | None = None
    problem: str | None = None
    """Why there is no fit, or what went wrong with the sampling voltmeter."""
    problem_said: Said | None = None
    """What ``problem`` says (`drivers.texts.said`): the step's note in either language."""


@dataclass(frozen=True)
class Reported:
    """The εN a series reports and the check beside it (degrees)."""

    estimator: Literal["comparator", "harmonic"]
    eps_n_deg: float
    u_deg: float | None
    difference_deg: float | None
    """Fit − comparator, when there is a fit."""
    difference_u_deg: float | None


def run_sampled_series(
    platform: Platform,
    turns: int | float,
    speed_dps: float,
    *,
    voltmeter: Voltmeter | None = None,
    sampling: Sampling | None = None,
    voltmeter_name: str = "voltmeter",
    progress: Callable[[SeriesProgress], None] | None = None,
    on_event: Callable[[ComparatorEvent], None] | None = None,
    lang: str = "en",
) -> SampledSeries:
    """The series, sampled with ``voltmeter`` as ``sampling`` says (nothing sampled without them);
    `CannotSample` before the platform turns if it cannot be sampled so. Its ``problem`` is in ``lang``
    (the run's: it is the step's note in the protocol)."""
    if voltmeter is None or sampling is None:
        return SampledSeries(platform.run_series(turns, speed_dps, progress, on_event=on_event), None)
    if sampling == "triggered":
        triggered = _triggered_sampler(platform, voltmeter, voltmeter_name, turns, speed_dps, lang)
        assert isinstance(platform, SamplingPlatform)
        events = platform.run_series(turns, speed_dps, progress, on_event=on_event, sampling=triggered)
        sampled = SampledSeries(events, sampling, triggered.step_deg)
        failure: Said | None = said_of(triggered.error) if triggered.error is not None else triggered.problem_said
        paired = triggered.paired()
    else:
        clocked = SeriesSampler(voltmeter.read_volts)

        def report(state: SeriesProgress) -> None:
            clocked.report(state)
            if progress is not None:
                progress(state)

        with clocked:
            events = platform.run_series(turns, speed_dps, report, on_event=on_event)
        sampled = SampledSeries(events, sampling)
        failure = said_of(clocked.error) if clocked.error is not None else None
        paired = clocked.paired()
    sampled.directions, sampled.angles_deg, sampled.volts = paired
    try:
        sampled.fit = harmonic_fit_arrays(*paired)
    except HarmonicFitError as error:
        sampled.problem_said = harmonic_problem(error)
    if failure is not None:
        sampled.problem_said = said("harmonic.voltmeter_failed", error=failure)
    if sampled.problem_said is not None:
        sampled.problem = render(sampled.problem_said, lang)
    return sampled


def harmonic_problem(error: HarmonicFitError) -> Said:
    """Why the harmonic fit gave no εN (`drivers.texts.said`)."""
    if error.problem == "input":
        return said("harmonic.failed", detail=verbatim(str(error)))
    values = {
        key: said_term("direction", str(value))
        if key == "direction"
        else said_quantity(float(str(value)), "V")
        if key.endswith("_v")
        else value
        for key, value in error.values.items()
    }
    return said("harmonic.failed", detail=said(f"harmonic.{error.problem}", **values))


def _triggered_sampler(
    platform: Platform, voltmeter: Voltmeter, name: str, turns: int | float, speed_dps: float, lang: str
) -> TriggeredSampler:
    if not isinstance(voltmeter, TriggeredVoltmeter):
        raise CannotSample(said("series.cannot_sample_triggers", instrument=name))
    if not isinstance(platform, SamplingPlatform):
        raise CannotSample(said("series.no_sampling_output"))
    try:
        step_deg = sampling_step_deg(speed_dps, turns, voltmeter.trigger_interval_s(), voltmeter.reading_memory)
    except SamplingStepError as error:
        raise CannotSample(said("engine.of", what=name, reason=said_of(error))) from None
    return TriggeredSampler(voltmeter, step_deg, lang=lang)


def reported(comparator: EpsNResult, fit: HarmonicResult | None, sampling: Sampling | None) -> Reported:
    """The harmonic fit's εN when it was sampled on the triggers and its u is the smaller (or the
    comparator has none), else the comparator's."""
    if fit is None:
        return Reported("comparator", comparator.eps_n_deg, comparator.u_deg, None, None)
    difference = wrap_180(fit.eps_n_deg - comparator.eps_n_deg)
    combined = math.hypot(fit.u_deg, comparator.u_deg) if comparator.u_deg is not None else None
    if sampling == "triggered" and (comparator.u_deg is None or fit.u_deg < comparator.u_deg):
        return Reported("harmonic", fit.eps_n_deg, fit.u_deg, difference, combined)
    return Reported("comparator", comparator.eps_n_deg, comparator.u_deg, difference, combined)
