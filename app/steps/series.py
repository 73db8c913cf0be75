"""`series`: the platform turns ``turns`` turns forward and as many back; εN from the comparator's
trips (`app.maths.eps_n`: ``.comparator_deg``, ``.comparator_u_deg``, ``.std_deg``, ``.pairs``,
``.lag_deg`` and each pair's ``.pair_N_deg``); with ``sample``, a voltmeter samples the ДУС signal
meanwhile and the harmonic fit (`app.maths.harmonic`) gives ``.harmonic_deg``, ``.harmonic_u_deg``
beside it. ``sampling`` says how the readings get their angles: ``clock`` (the default) pairs them
with the drive's progress reports by the PC's clock (`app.engine.sampling`); ``triggered`` has the
drive's sampling output trigger the voltmeter at multiples of a step and pairs them by their order
(`app.engine.triggered_sampling`), with ``.sample_step_deg``.

The series' value is the estimate with the smaller u — the harmonic fit's, when it was sampled on
the triggers and its u is the smaller (`app.engine.sampled_series.reported`) — named in
``.estimator``, its u in ``.u_deg``; the other stays beside it as the independent check, with
``.difference_deg`` (fit − comparator) and ``.difference_u_deg``, their combined u. Sampled, the
ДУС amplitude A it saw is ``.amplitude_v`` (``.amplitude_estimator``: the fit's, ``harmonic``, on the
triggers; ``peak_to_peak`` of the readings with clock pairing), beside the fit's own
``.harmonic_amplitude_v`` and residual rms ``.harmonic_noise_v``. The events and samples are stored."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise
from typing import Any

from app.engine.events import SeriesProgressed, TripSeen
from app.engine.plan import Occurrence
from app.engine.refusals import reason_of
from app.engine.sampled_series import SAMPLINGS, CannotSample, SampledSeries, reported, run_sampled_series
from app.engine.values import Values
from app.maths.eps_n import EpsNError, Event, eps_n_from_events
from app.maths.harmonic import MIN_SAMPLES
from app.procedures import fields as f
from app.procedures.model import Step
from app.steps.kind import Checker, Context, LiveView, Outcome, Produced, Scope, StepKind, ended_on
from app.storage.store import StepRecord
from drivers.errors import said_of
from drivers.protocols import ComparatorEvent, SeriesProgress
from drivers.texts import said, said_in
from drivers.vocabulary import VOLTMETERS

FIELDS = frozenset(
    {
        "u_deg",
        "std_deg",
        "pairs",
        "lag_deg",
        "estimator",
        "comparator_deg",
        "comparator_u_deg",
        "harmonic_deg",
        "harmonic_u_deg",
        "harmonic_lag_deg",
        "harmonic_samples",
        "harmonic_amplitude_v",
        "harmonic_noise_v",
        "amplitude_v",
        "amplitude_estimator",
        "difference_deg",
        "difference_u_deg",
        "sampling",
        "sample_step_deg",
    }
)


def produces(step: Step) -> Produced:
    return Produced(True, FIELDS, frozenset({"pair_{}_deg"}))


def check(checker: Checker, step: Step, scope: Scope) -> None:
    checker.instrument(step, ("platform",))
    sampled = step.spec.get("sample")
    if sampled is not None and sampled not in VOLTMETERS:
        checker.bad(step.where, f"a series samples the ДУС with a voltmeter ({', '.join(VOLTMETERS)}), not '{sampled}'")
    elif sampled is not None and sampled not in checker.procedure.instruments:
        checker.bad(
            step.where,
            f"step '{step.id}' samples with '{sampled}', which the procedure's 'instruments' list does not declare",
        )
    if step.spec.get("sampling") == "triggered" and sampled is None:
        checker.bad(
            step.where,
            f"step '{step.id}' samples on the drive's triggers but names no voltmeter: add 'sample: voltmeter_y'",
        )


def run(occurrence: Occurrence, ctx: Context) -> Outcome:
    spec = occurrence.step.spec
    turns = int(ctx.values.resolve(occurrence, spec["turns"]))
    speed_dps = float(ctx.values.resolve(occurrence, spec["speed_dps"]))
    sampled: str | None = spec.get("sample")

    def progress(state: SeriesProgress) -> None:
        ctx.emit(SeriesProgressed(ctx.run_id, state))
        ctx.checkpoint()

    def trip(event: ComparatorEvent) -> None:
        ctx.emit(TripSeen(ctx.run_id, event.direction, event.slope, event.angle_deg))

    try:
        series = run_sampled_series(
            ctx.platform(spec["instrument"]),
            turns,
            speed_dps,
            voltmeter=ctx.voltmeter(sampled) if sampled else None,
            sampling=spec["sampling"] if sampled else None,
            voltmeter_name=sampled or "",
            progress=progress,
            on_event=trip,
            lang=ctx.lang,
        )
    except CannotSample as refusal:
        return ended_on("failed", said_of(refusal), ctx.lang)
    rows = [(e.direction, e.slope, e.angle_deg) for e in series.events]
    try:
        result = eps_n_from_events(Event(*row) for row in rows)
    except EpsNError as error:
        return ended_on("failed", reason_of(error), ctx.lang, events=rows)
    chosen = reported(result, series.fit, series.sampling)
    produced: dict[str, Any] = {
        "": chosen.eps_n_deg,
        "u_deg": chosen.u_deg,
        "estimator": chosen.estimator,
        "std_deg": result.std_deg,
        "pairs": result.pairs_used,
        "lag_deg": result.lag_deg,
        "comparator_deg": result.eps_n_deg,
        "comparator_u_deg": result.u_deg,
        "difference_deg": chosen.difference_deg,
        "difference_u_deg": chosen.difference_u_deg,
    }
    for number, value in enumerate(result.per_pair_deg, start=1):
        produced[f"pair_{number}_deg"] = value
    readings: dict[str, Sequence[float]] = {}
    if sampled is not None and series.sampling is not None:
        readings = {
            sampled: series.volts,
            f"{sampled}.angle_deg": series.angles_deg,
            f"{sampled}.direction": [1.0 if d == "fwd" else -1.0 for d in series.directions],
        }
        produced.update(sampling=series.sampling, sample_step_deg=series.step_deg)
    if series.fit is not None:
        produced.update(
            harmonic_deg=series.fit.eps_n_deg,
            harmonic_u_deg=series.fit.u_deg,
            harmonic_lag_deg=series.fit.lag_deg,
            harmonic_samples=len(series.volts),
            harmonic_amplitude_v=series.fit.amplitude_v,
            harmonic_noise_v=series.fit.residual_rms_v,
        )
    amplitude = signal_amplitude(series) if series.sampling is not None else None
    if amplitude is not None:
        produced.update(amplitude_v=amplitude[1], amplitude_estimator=amplitude[0])
    units = {key: "deg" for key in produced if key.endswith("_deg") or key == ""}
    units.update({key: "V" for key in produced if key.endswith("_v")})
    noted = [series.problem_said] if series.problem_said is not None else []
    if series.sampling is not None and amplitude is None:
        noted.append(said("harmonic.no_amplitude", gap=f"{COVERAGE_GAP_DEG:g}°"))
    note, note_said = said_in(noted, ctx.lang) if noted else ("", "")
    record = StepRecord("passed", events=rows, readings=readings, note=note, note_said=note_said)
    return Outcome(record, produced, units)


COVERAGE_GAP_DEG = 60.0
"""The widest gap in a direction's sampled angles for its peak-to-peak to stand for the amplitude: a
sinusoid sampled with gaps of g at most reaches cos(g/2) of its peaks, 87 % at 60°, well inside the
solver's 20 % agreement (a clock-paired series on the loaded simulator leaves gaps of 10…47°)."""


def signal_amplitude(series: SampledSeries) -> tuple[str, float] | None:
    """The ДУС amplitude A the series saw, for the guards of stage 3 (docs/conventions.md): the
    harmonic fit's when sampled on the triggers; with clock pairing half the readings' peak-to-peak,
    which needs no exact angle (the fit of clock-paired readings takes the pairing's timing errors into
    its amplitude, 50 % too large on a loaded machine): the larger of the two directions' whose
    readings cover the circle without a gap wider than `COVERAGE_GAP_DEG` (gaps only lower it; a
    starved sampler may leave one direction a short arc); None when neither does."""
    if series.fit is not None and series.sampling == "triggered":
        return "harmonic", series.fit.amplitude_v
    halves = []
    for direction in ("fwd", "rev"):
        rows = [
            (a % 360.0, v)
            for a, v, d in zip(series.angles_deg, series.volts, series.directions, strict=True)
            if d == direction
        ]
        if len(rows) < MIN_SAMPLES:
            continue
        angles = sorted(a for a, _ in rows)
        gaps = [b - a for a, b in pairwise(angles)] + [angles[0] + 360.0 - angles[-1]]
        if max(gaps) <= COVERAGE_GAP_DEG:
            volts = [v for _, v in rows]
            halves.append((max(volts) - min(volts)) / 2.0)
    return ("peak_to_peak", max(halves)) if halves else None


def rotation_s(occurrence: Occurrence, values: Values) -> float:
    """Both directions' turning: 2 × 360° × turns ÷ speed (the stands after each stop are small)."""
    spec = occurrence.step.spec
    turns = float(values.resolve(occurrence, spec["turns"]))
    return 2.0 * 360.0 * turns / float(values.resolve(occurrence, spec["speed_dps"]))


KIND = StepKind(
    "series",
    {
        "instrument": f.ident,
        "turns": f.count,
        "speed_dps": f.number,
        "name": f.ident,
        "sample": f.ident,
        "sampling": f.choice(*SAMPLINGS),
    },
    required=("turns", "speed_dps", "name"),
    defaults={"instrument": "platform", "sampling": "clock"},
    produces=produces,
    check=check,
    run=run,
    live=LiveView("series.html", SeriesProgressed, TripSeen, remaining_s=lambda event: event.progress.remaining_s),
    shows_value=True,
    rotation_s=rotation_s,
)
