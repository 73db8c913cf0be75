"""The GUM budgets of the reported errors, from a run's stored values and its station file.

The models are those of `app.maths.uncertainty`; this module only gathers their inputs: the εN
series' standard uncertainty and pair count, the voltmeter readings' dispersion, the stand's vernier
resolutions and the gyrocompass's stated accuracy from the station file the run used. A budget
that lacks an input (a series with fewer than two pairs, a position whose readings were skipped)
is None, and the protocol prints "—" rather than a number it cannot stand behind.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from app.maths.uncertainty import (
    HP34401A_10V_1YEAR,
    STAND_VERNIER_ARCMIN,
    AccelerometerReadings,
    AngleName,
    Budget,
    Contribution,
    VoltmeterSpec,
    budget_for_stage2_azimuth,
    budget_for_stage3_angle,
    tilt_sensitivities,
    type_a,
)
from app.station import Station

COVERAGE: Literal["student"] = "student"
"""The protocols' coverage factor: k = t_p(ν_eff) at p = 95.45 % (GUM G.3, G.4), never a fixed 2 — with
two εN pairs ν = 1 and k is about 14."""


@dataclass(frozen=True)
class StationInputs:
    """The type-B figures a station file states, with the method's defaults where it states none."""

    gyro_accuracy_arcsec: float | None
    psi_vernier_arcmin: float
    tilt_vernier_arcmin: float
    voltmeter: VoltmeterSpec = HP34401A_10V_1YEAR
    gyro_distribution: Literal["rectangular", "normal"] = "rectangular"
    """How the gyrocompass's certificate states ``gyro_accuracy_arcsec`` (``accuracy_distribution``)."""

    @classmethod
    def of(cls, station: Station | None) -> StationInputs:
        gyro = stand = None
        if station is not None:
            gyro = station.instruments.get("gyrocompass")
            stand = station.instruments.get("stand")
        accuracy = gyro.options.get("accuracy_arcsec") if gyro is not None else None
        psi = stand.options.get("psi_resolution_arcmin") if stand is not None else None
        tilt = stand.options.get("tilt_resolution_arcmin") if stand is not None else None
        distribution = gyro.options.get("accuracy_distribution") if gyro is not None else None
        return cls(
            None if accuracy is None else float(accuracy),
            STAND_VERNIER_ARCMIN["psi"] if psi is None else float(psi),
            STAND_VERNIER_ARCMIN["theta"] if tilt is None else float(tilt),
            gyro_distribution="normal" if distribution == "normal" else "rectangular",
        )


@dataclass(frozen=True)
class Reading:
    """A voltmeter mean with its dispersion: the stored ``u_x``, ``u_x.std``, ``u_x.n``."""

    mean_v: float
    std_v: float | None
    n: int


def _reading_terms(angle: AngleName, x: Reading, y: Reading, k_a: float, g: float) -> list[Contribution]:
    """The readings' own dispersion (type A, the mean of n) carried into Θ or Φ."""
    partials = tilt_sensitivities(x.mean_v / k_a, y.mean_v / k_a, g)
    per_volt = math.degrees(1.0) / k_a
    channels = [("readings_x", x, partials.dtheta_dax if angle == "theta" else partials.dphi_dax)]
    if angle == "phi":
        channels.append(("readings_y", y, partials.dphi_day))
    return [
        type_a(name, reading.std_v, reading.n, "V", sensitivity=partial * per_volt)
        for name, reading, partial in channels
        if reading.std_v is not None and reading.n >= 2
    ]


def stage3_budget(
    angle: AngleName,
    inputs: StationInputs,
    *,
    eps_u_deg: float | None = None,
    eps_pairs: int | None = None,
    gain: float | None = None,
    x: Reading | None = None,
    y: Reading | None = None,
    k_a_v_per_ms2: float | None = None,
    g_ms2: float | None = None,
) -> Budget | None:
    """The budget of one position's error of Ψ (from the εN series) or of Θ, Φ (from the readings)."""
    vernier = inputs.psi_vernier_arcmin if angle == "psi" else inputs.tilt_vernier_arcmin
    try:
        if angle == "psi":
            if eps_u_deg is None or eps_pairs is None or gain is None:
                return None
            return budget_for_stage3_angle(
                "psi",
                u_eps_n_deg=eps_u_deg,
                eps_n_pairs=eps_pairs,
                psi_gain=gain,
                vernier_arcmin=vernier,
                k=COVERAGE,
            )
        if x is None or y is None or k_a_v_per_ms2 is None or g_ms2 is None:
            return None
        readings = AccelerometerReadings(x.mean_v, y.mean_v, k_a_v_per_ms2, g_ms2)
        return budget_for_stage3_angle(
            angle,
            readings=readings,
            voltmeter=inputs.voltmeter,
            vernier_arcmin=vernier,
            extra=_reading_terms(angle, x, y, k_a_v_per_ms2, g_ms2),
            k=COVERAGE,
        )
    except ValueError:
        return None


def stage2_series_budget(
    inputs: StationInputs, eps_u_deg: float | None, eps_pairs: int | None, harmonic_readings: int | None = None
) -> Budget | None:
    """One series' azimuth error: its εN dispersion (the comparator's over its pairs, or the harmonic
    fit's over its ``harmonic_readings`` when that is the εN reported) and the gyrocompass."""
    if eps_u_deg is None or (eps_pairs is None and harmonic_readings is None):
        return None
    try:
        return budget_for_stage2_azimuth(
            eps_u_deg,
            eps_pairs or 0,
            inputs.gyro_accuracy_arcsec or 0.0,
            harmonic_readings=harmonic_readings,
            gyro_distribution=inputs.gyro_distribution,
            k=COVERAGE,
        )
    except ValueError:
        return None


def stage2_mean_budget(
    inputs: StationInputs,
    eps_u_deg: Sequence[float],
    eps_pairs: int,
    errors_deg: Sequence[float],
    harmonic_readings: int | None = None,
) -> Budget | None:
    """The mean error over the repeats of one condition: the mean's εN uncertainty √Σu²/n, the
    gyrocompass (one reference for all the repeats, so not reduced), and the repeats' dispersion."""
    n = len(errors_deg)
    if n == 0 or len(eps_u_deg) != n:
        return None
    u_mean = math.sqrt(math.fsum(u * u for u in eps_u_deg)) / n
    repeat_std = None
    if n >= 2:
        mean = math.fsum(errors_deg) / n
        repeat_std = math.sqrt(math.fsum((e - mean) ** 2 for e in errors_deg) / (n - 1))
    try:
        return budget_for_stage2_azimuth(
            u_mean,
            eps_pairs,
            inputs.gyro_accuracy_arcsec or 0.0,
            n if repeat_std is not None else None,
            repeat_std,
            harmonic_readings=harmonic_readings,
            gyro_distribution=inputs.gyro_distribution,
            k=COVERAGE,
        )
    except ValueError:
        return None


def largest(budgets: Sequence[Budget | None]) -> Budget | None:
    """The budget with the largest expanded uncertainty: the one a protocol lists in full."""
    present = [b for b in budgets if b is not None]
    return max(present, key=lambda b: b.expanded_u) if present else None
