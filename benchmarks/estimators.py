"""The εN estimators' efficiency on the simulator: bound² ÷ measured variance at a stated noise level.

The condition is the simulator's default engineering model (zero −55 mV, delay 0.2 s, comparator hysteresis
±50 mV, 6 °/s, 2 turns each way, the voltmeter at 10 readings/s) with the ДУС noise at 0.1 mV rms:
there the noise's own slope is 0.16 of the signal's at a crossing, the regime where a comparator trip
errs by the noise over the slope and the method's expected spread σ/(A·√4n) holds (docs/accuracy.md).
The comparator's reference is that spread (σ the rms of the noise the comparator sees, A the slope at
its thresholds); the harmonic fit's is the Cramér–Rao bound for its readings. 2,000 series estimate
each variance to ±3 % (one standard error).
"""

from __future__ import annotations

import os

from app.study.conditions import Case, Condition, Plan
from app.study.runner import EstimatorSummary, run_study
from benchmarks.common import Figure, at_least

NOISE_V = 1e-4
TRIALS = 2000
TARGET = 0.9


def _figure(key: str, what: str, summary: EstimatorSummary, reference: str, ratio: float) -> Figure:
    if summary.efficiency is None or summary.std_deg is None or summary.reference_deg is None:
        raise RuntimeError(f"{key}: no efficiency ({summary.failures} of the series failed: {summary.first_failure})")
    note = (
        f"σ = {NOISE_V * 1e3:g} mV at 6 °/s, 2 turns (r = {ratio:.2f}); {summary.trials} series, "
        f"{summary.failures} refused; std {summary.std_deg * 3600:.3g}″ vs {reference} "
        f"{summary.reference_deg * 3600:.3g}″; ±{summary.efficiency_u or 0:.2f}"
    )
    return at_least(key, summary.efficiency, TARGET, "", what, note)


def run() -> list[Figure]:
    condition = Condition(noise_v=NOISE_V)
    study = run_study(Plan(condition, (Case(condition, ("nominal",)),)), TRIALS, seed=2026, jobs=os.cpu_count() or 1)
    result = study.results[0]
    return [
        _figure(
            "comparator_efficiency",
            "comparator εN: expected spread² ÷ measured variance",
            result.comparator,
            "σ/(A·√4n)",
            result.noise_slope_ratio,
        ),
        _figure(
            "harmonic_fit_efficiency",
            "harmonic-fit εN: Cramér–Rao bound² ÷ measured variance",
            result.harmonic,
            "CRB",
            result.noise_slope_ratio,
        ),
    ]
