"""Angle-triggered sampling through the simulator's real transports: the harmonic fit's efficiency
against its Cramér–Rao bound, and the rotation time it needs beside the comparator's (app.study.transports).

Two conditions, 1 mV of ДУС noise (the simulator's), the voltmeter a 34461A's 10,000 readings, 512
series each on `BENCHES` benches side by side:

* 1 turn each way at 24 °/s (the transport study's real-time condition);
* 2 turns each way at the stage's own 6 °/s.

The efficiency reported is the lower of the two (±√(2/N) each); the rotation times to 10″ and 3″ are
those at the stage's speed: the comparator's spread scaled as 1/√n from the measured one, the fit's
as 1/√(its readings).

On the stepped clock (`npo sim`'s, 50 s a request): what is measured is the statistics of the readings,
not how fast they come, and the readings are taken on the sampling output's pulses, at their exact
simulated instants, so they do not depend on the step (one series gives the same error to the 0.01″
at 5 s and 50 s a request). They then do not depend on the machine either: the figures are the same
on every run. On the wall clock (1× and 100×, as before) they did: sixteen benches in one process
under a load of 11 on 2 cores gave 0.78 ± 0.10 at 1× and 0.87 ± 0.08 at 100×, where an idler machine
had given 0.97 and 1.12, the run took 6.5 min, and one run ended in a platform's "no reply within
1 s". That the pipeline keeps up in real time is the test suite's to show
(tests/study/test_triggered_scatter.py, 1× and 100×), not a figure's.
"""

from __future__ import annotations

from dataclasses import replace

from app.study.labels import ARCSEC_PER_DEG
from app.study.transports import TransportCondition, TransportSummary, default_condition, run_transport_study
from benchmarks.common import Figure, at_least, format_value
from drivers.sim.bench import DEFAULT_REQUEST_STEP_S

SERIES = 512
BENCHES = 4
"""Few: on the stepped clock a series waits for nothing but the driver's short pauses between polls,
and more benches would only contend for the interpreter."""
EFFICIENCY_TARGET = 0.8
RATIO_TARGET = 0.1


def at_most(key: str, value: float, maximum: float, unit: str, what: str, note: str = "") -> Figure:
    return Figure(key, value, unit, what, target=f"≤ {format_value(maximum)}", met=value <= maximum, note=note)


def _describe(summary: TransportSummary) -> str:
    c = summary.condition
    std, crb = summary.std_deg("harmonic") or 0.0, summary.crb_deg or 0.0
    return (
        f"{c.speed_dps:g} °/s, {c.turns} turn(s): {len(summary.series)} series, "
        f"std {std * ARCSEC_PER_DEG:.3g}″ vs CRB {crb * ARCSEC_PER_DEG:.3g}″, "
        f"efficiency {summary.harmonic_efficiency or 0:.2f} ± {summary.efficiency_u or 0:.2f}, "
        f"scatter ÷ reported u {summary.scatter_ratio or 0:.3f}"
    )


def _time_figure(summary: TransportSummary, target_arcsec: float, target: float | None) -> Figure:
    target_deg = target_arcsec / ARCSEC_PER_DEG
    harmonic, comparator = summary.harmonic_turns_for(target_deg), summary.comparator_turns_for(target_deg)
    ratio = summary.time_ratio(target_deg)
    if ratio is None:
        raise RuntimeError(f"{target_arcsec:g}″ out of reach: harmonic {harmonic} turns, comparator {comparator}")
    c = summary.condition
    note = (
        f"{target_arcsec:g}″ at σ = {c.noise_v * 1e3:g} mV, {c.speed_dps:g} °/s: harmonic {harmonic} turn(s) each way "
        f"({c.rotation_s(harmonic or 0) / 60:.0f} min), comparator {comparator} ({c.rotation_s(comparator or 0) / 3600:.1f} h)"
    )
    key = f"time_to_{target_arcsec:g}arcsec_ratio"
    what = f"rotation time to u(εN) = {target_arcsec:g}″, harmonic fit ÷ comparator, through the transports"
    if target is None:
        return Figure(key, ratio, "", what, note=note)
    return at_most(key, ratio, target, "", what, note)


def stepped(time_scale: float) -> TransportCondition:
    """The transport study's condition for ``time_scale`` (its speed and turns), on the stepped clock."""
    return replace(default_condition(time_scale), request_step_s=DEFAULT_REQUEST_STEP_S)


def run() -> list[Figure]:
    conditions = {"24dps": stepped(1.0), "6dps": stepped(100.0)}
    summaries = {
        name: run_transport_study(condition, SERIES, seed=2026, benches=BENCHES)
        for name, condition in conditions.items()
    }
    efficiencies = {name: s.harmonic_efficiency for name, s in summaries.items()}
    if any(value is None for value in efficiencies.values()):
        raise RuntimeError(f"no efficiency: {[s.failures[:1] for s in summaries.values()]}")
    worst = min(efficiencies, key=lambda name: efficiencies[name] or 0.0)
    figures = [
        at_least(
            "harmonic_triggered_efficiency",
            efficiencies[worst] or 0.0,
            EFFICIENCY_TARGET,
            "",
            "harmonic-fit εN with angle-triggered sampling through the transports: CRB² ÷ measured variance, "
            f"the lower of 24 °/s and 6 °/s (stepped clock, {DEFAULT_REQUEST_STEP_S:g} s a request)",
            "; ".join(_describe(s) for s in summaries.values()),
        )
    ]
    for name, summary in summaries.items():
        c = summary.condition
        figures.append(
            Figure(
                f"harmonic_triggered_scatter_ratio_{name}",
                summary.scatter_ratio or 0.0,
                "",
                f"εN scatter over repeated series ÷ the u the fit reports, {c.speed_dps:g} °/s, {c.turns} turn(s)",
                note=f"{len(summary.series)} series; 1 when the fit states its own accuracy",
            )
        )
    stage_speed = summaries["6dps"]
    figures.append(_time_figure(stage_speed, 10.0, RATIO_TARGET))
    figures.append(_time_figure(stage_speed, 3.0, None))
    return figures
