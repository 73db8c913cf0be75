"""The GUM budgets of the errors a run judges and its protocol reports: one home, called by the run's
compute steps (`app.engine.functions`: the U its checks are judged with) and by the protocol's sections
(the budget it prints), so that the verdict the run made and the U the protocol shows cannot differ.

The stage-2 model is `app.maths.uncertainty`'s and Ψ's `app.maths.psi_uncertainty`'s; here are the
pieces of both stages — the inputs of a computed Θ or Φ (voltmeters, readings, stage 1's zero and K_a
residuals) through `tilt_sensitivities`, the εN type-A term chosen from what the series gave (the
harmonic fit's u, the comparator's trip noise pooled over series, or its pairs), the Monte Carlo check
of each Ψ budget — on plain figures: the εN series', the voltmeter readings' dispersion, the
calibration the run converted with, the stand's vernier resolutions, the dividing head's and the
gyrocompass's stated accuracy (`StationInputs`, app.station.budget_inputs). A budget that lacks an
input (a series with fewer than two pairs, a position whose readings were skipped) is None: the
protocol prints "—" and the check finds its U not known.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from app.maths.angles import wrap_180
from app.maths.attitude import AttitudeError
from app.maths.monte_carlo import Validation
from app.maths.psi_uncertainty import PsiBudget, PsiInputs, PsiMonteCarlo, psi_budget, psi_monte_carlo, validate_psi
from app.maths.uncertainty import (
    HP34401A_10V_1YEAR,
    STAND_VERNIER_ARCMIN,
    Budget,
    Contribution,
    VoltmeterSpec,
    budget_for_stage2_azimuth,
    combine,
    tilt_sensitivities,
    type_a,
    type_b,
)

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
    horizontal_arcsec: float | None = None
    """The dividing head's accuracy: how well stage 1 set an axis horizontal for its zero."""


CALIBRATED = ("accel_x_zero_v", "accel_x_scale_v_per_ms2", "accel_y_zero_v", "accel_y_scale_v_per_ms2")
"""The ``$calibration`` fields whose standard uncertainties (and ν) a stage-3 budget carries."""
UNCERTAINTY_FIELDS = frozenset(
    {
        "gyro_accuracy_arcsec",
        "gyro_normal",
        "psi_vernier_arcmin",
        "tilt_vernier_arcmin",
        "horizontal_arcsec",
        "latitude_half_width_deg",
        *(f"u_{name}" for name in CALIBRATED),
        *(f"dof_{name}" for name in CALIBRATED),
    }
)
"""``$uncertainty``, a run's figures for its budgets: the station's (`StationInputs`), the site's φ0
half-width, and the standard uncertainty ``u_<field>`` and ν ``dof_<field>`` of each calibration value
it converts with (absent: not known; ν absent: infinite)."""


def uncertainty_values(
    inputs: StationInputs,
    lat_half_width_deg: float | None,
    calibration_u: Mapping[str, float],
    calibration_dof: Mapping[str, float],
) -> dict[str, float]:
    """``$uncertainty`` as a session gives it to a run (the figures that are known)."""
    found: dict[str, float | None] = {
        "gyro_accuracy_arcsec": inputs.gyro_accuracy_arcsec,
        "gyro_normal": 1.0 if inputs.gyro_distribution == "normal" else 0.0,
        "psi_vernier_arcmin": inputs.psi_vernier_arcmin,
        "tilt_vernier_arcmin": inputs.tilt_vernier_arcmin,
        "horizontal_arcsec": inputs.horizontal_arcsec,
        "latitude_half_width_deg": lat_half_width_deg,
    }
    for name in CALIBRATED:
        found[f"u_{name}"] = calibration_u.get(name)
        dof = calibration_dof.get(name, math.inf)
        found[f"dof_{name}"] = None if math.isinf(dof) else dof
    return {name: float(value) for name, value in found.items() if value is not None}


def station_inputs(values: Mapping[str, Any]) -> StationInputs:
    """The inverse of `uncertainty_values`: the station's figures a run's budget step was given."""
    gyro, horizontal = values.get("gyro_accuracy_arcsec"), values.get("horizontal_arcsec")
    return StationInputs(
        None if gyro is None else float(gyro),
        float(values.get("psi_vernier_arcmin", STAND_VERNIER_ARCMIN["psi"])),
        float(values.get("tilt_vernier_arcmin", STAND_VERNIER_ARCMIN["theta"])),
        gyro_distribution="normal" if values.get("gyro_normal") else "rectangular",
        horizontal_arcsec=None if horizontal is None else float(horizontal),
    )


def accelerometer(
    values: Mapping[str, Any], axis: str, zero_v: float, scale_v_per_ms2: float
) -> AccelerometerCalibration:
    """An accelerometer's calibration as a run converted with it, with the uncertainties ``$uncertainty`` gives."""
    zero_u, scale_u = values.get(f"u_accel_{axis}_zero_v"), values.get(f"u_accel_{axis}_scale_v_per_ms2")
    dof = values.get(f"dof_accel_{axis}_scale_v_per_ms2")
    return AccelerometerCalibration(
        zero_v,
        scale_v_per_ms2,
        None if zero_u is None else float(zero_u),
        None if scale_u is None else float(scale_u),
        math.inf if dof is None else float(dof),
    )


@dataclass(frozen=True)
class Reading:
    """A voltmeter mean with its dispersion: the stored ``u_x``, ``u_x.std``, ``u_x.n``."""

    mean_v: float
    std_v: float | None
    n: int


@dataclass(frozen=True)
class AccelerometerCalibration:
    """One accelerometer's stage-1 calibration as stage 3 converted its voltage with, a = (U − zero)/K_a,
    with the standard uncertainties stage 1 stored and their degrees of freedom (`stage1_dof`); None
    where the run took a nominal value, which then carries no term."""

    zero_v: float
    scale_v_per_ms2: float
    zero_u_v: float | None = None
    scale_u_v_per_ms2: float | None = None
    dof: float = math.inf


def tilt_terms(
    angle: Literal["theta", "phi"],
    x: Reading,
    y: Reading,
    calibration_x: AccelerometerCalibration,
    calibration_y: AccelerometerCalibration,
    g_ms2: float,
    voltmeter: VoltmeterSpec = HP34401A_10V_1YEAR,
) -> list[Contribution]:
    """The inputs of a computed Θ or Φ: per accelerometer channel it depends on, the voltmeter's
    accuracy (type B), the readings' dispersion (type A, the mean of n) and stage 1's residuals of its
    zero and scale K_a (type A, ν of the stage-1 readings), each carried by ∂angle/∂input.

    With a = (U − z)/K: ∂a/∂U = 1/K, ∂a/∂z = −1/K, ∂a/∂K = −a/K; ∂angle/∂a from tilt_sensitivities.
    """
    a_x = (x.mean_v - calibration_x.zero_v) / calibration_x.scale_v_per_ms2
    a_y = (y.mean_v - calibration_y.zero_v) / calibration_y.scale_v_per_ms2
    partials = tilt_sensitivities(a_x, a_y, g_ms2)
    channels = [("x", x, calibration_x, a_x, partials.dtheta_dax if angle == "theta" else partials.dphi_dax)]
    if angle == "phi":
        channels.append(("y", y, calibration_y, a_y, partials.dphi_day))
    terms: list[Contribution] = []
    for axis, reading, calibration, a, partial in channels:
        per_ms2 = math.degrees(partial)
        per_volt = per_ms2 / calibration.scale_v_per_ms2
        terms.append(
            type_b(
                f"voltmeter_{axis}",
                voltmeter.half_width_v(reading.mean_v),
                "V",
                "rectangular",
                sensitivity=per_volt,
                note=f"{voltmeter.label}: ±{voltmeter.of_reading_pct:g} % of reading + {voltmeter.of_range_pct:g} % of range",
            )
        )
        if reading.std_v is not None and reading.n >= 2:
            terms.append(type_a(f"readings_{axis}", reading.std_v, reading.n, "V", sensitivity=per_volt))
        if calibration.zero_u_v is not None:
            terms.append(
                Contribution(
                    f"zero_{axis}",
                    "A",
                    calibration.zero_u_v,
                    "V",
                    -per_volt,
                    calibration.dof,
                    note="stage 1: the zero's residual",
                )
            )
        if calibration.scale_u_v_per_ms2 is not None:
            terms.append(
                Contribution(
                    f"scale_{axis}",
                    "A",
                    calibration.scale_u_v_per_ms2,
                    "V/(m/s²)",
                    -per_ms2 * a / calibration.scale_v_per_ms2,
                    calibration.dof,
                    note="stage 1: the scale K_a's residual",
                )
            )
    return terms


def verticality_term(horizontal_arcsec: float | None) -> Contribution | None:
    """The tilt the accelerometers cannot see: their zeros were read in stage 1 with the axis set
    horizontal by the dividing head, so its accuracy (a rectangular half-width) is a tilt of the
    device's Z that Θ and Φ carry unseen, per plane (psi_uncertainty's ``verticality``)."""
    if horizontal_arcsec is None:
        return None
    return type_b(
        "verticality",
        horizontal_arcsec / 3600.0,
        "deg",
        "rectangular",
        note=f"the horizontal of the stage-1 zeros: the dividing head's ±{horizontal_arcsec:g}″",
    )


def tilt_error_budget(
    angle: Literal["theta", "phi"],
    inputs: StationInputs,
    terms: Sequence[Contribution],
    verticality: Contribution | None,
) -> Budget | None:
    """The budget of a position's error of Θ or Φ, computed − set: its inputs, the unseen tilt in its
    plane and the stand's vernier (the reference)."""
    vernier = inputs.tilt_vernier_arcmin
    items = list(terms)
    if verticality is not None:
        items.append(dataclasses.replace(verticality, name="verticality_xz" if angle == "theta" else "verticality_yz"))
    items.append(
        type_b(f"stand_vernier_{angle}", vernier / 60.0, "deg", "rectangular", note=f"KPA-5 vernier ±{vernier:g}′")
    )
    try:
        return combine(items, measurand=f"error of {angle}", unit="deg", k=COVERAGE)
    except ValueError:
        return None


@dataclass(frozen=True)
class SeriesFigures:
    """What a series stored that its εN type-A term is evaluated from (app.steps.series)."""

    u_deg: float | None
    pairs: int | None
    std_deg: float | None = None
    """The dispersion of its pairs' εN (u_deg = std_deg/√pairs for the comparator's)."""
    estimator: str | None = None
    harmonic_u_deg: float | None = None
    harmonic_samples: int | None = None
    amplitude_v: float | None = None

    @classmethod
    def of(cls, fields: Mapping[str, Any]) -> SeriesFigures:
        """From a series' fields as it produced them (``u_deg``, ``pairs``, …; absent: not given)."""

        def number(name: str) -> float | None:
            value = fields.get(name)
            return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None

        pairs, readings = number("pairs"), number("harmonic_samples")
        estimator = fields.get("estimator")
        return cls(
            u_deg=number("u_deg"),
            pairs=int(pairs) if pairs else None,
            std_deg=number("std_deg"),
            estimator=estimator if isinstance(estimator, str) else None,
            harmonic_u_deg=number("harmonic_u_deg"),
            harmonic_samples=int(readings) if readings else None,
            amplitude_v=number("amplitude_v"),
        )


EPS_N_BASES = ("eps_n_harmonic", "eps_n_pooled", "eps_n_pairs")
"""The εN type-A term's names, by what it is evaluated from; the budget's row says which."""


@dataclass(frozen=True)
class PooledNoise:
    """The comparator's trip noise pooled over the series of a run (GUM 4.2.4, H.1.3.2: a pooled s).

    A trip errs by the noise over the signal's slope, so a series' pair dispersion s_i times the
    amplitude A_i it saw is the same noise figure at every position; pooled, s_p² = Σ ν_i·(s_i·A_i)² / Σ ν_i
    on ν = Σ ν_i = Σ (n_i − 1), and a series of amplitude A and n pairs has u(εN) = s_p/(A·√n): the
    noise model σ/(A·√(4n)) with σ = 2·s_p per trip, measured by the comparator itself.
    """

    scaled_std_deg_v: float
    """s_p, in degrees × volts."""
    dof: float
    series: int


def pooled_noise(series: Sequence[SeriesFigures]) -> PooledNoise | None:
    """The pooled trip noise of a run's comparator series; None with fewer than two that have pairs."""
    usable = [
        s
        for s in series
        if s.std_deg is not None and s.pairs is not None and s.pairs >= 2 and s.amplitude_v and s.amplitude_v > 0.0
    ]
    if len(usable) < 2:
        return None
    dof = sum(s.pairs - 1 for s in usable if s.pairs is not None)
    variance = math.fsum((s.pairs - 1) * (s.std_deg * s.amplitude_v) ** 2 for s in usable)  # type: ignore[operator]
    return PooledNoise(math.sqrt(variance / dof), float(dof), len(usable))


def eps_n_term(
    series: SeriesFigures, sensitivity: float = 1.0, pooled: PooledNoise | None = None
) -> Contribution | None:
    """The εN type-A term, from the series' noise where it can be, not a two-value deviation:

    - ``eps_n_harmonic``: the series reports the harmonic fit's εN: the fit's u, ν = N − 6 (three
      parameters fitted in each direction);
    - ``eps_n_pooled``: the comparator's εN where the run's series of one condition pool their trip
      noise (`PooledNoise`): the noise model σ/(A·√(4n)) with the noise measured by the comparator itself;
    - ``eps_n_pairs``: otherwise the dispersion of its own n pairs, ν = n − 1.

    Not the white-noise model σ̂/(Â·√(4n)) with σ̂ from the fit's residuals (app.maths.bounds): on the
    simulated bench it is not the comparator's — with the clock's pairing the residuals hold its timing
    errors (σ̂ = 17.6 mV where the trips show about 0.7 mV), and on the triggers it exceeds the
    comparator's own scatter ten to fifty times (the noise the fit sees is not the noise at the trips).
    None when the series gives none of these (a single pair, no u).
    """
    readings = series.harmonic_samples
    if series.estimator == "harmonic" and series.harmonic_u_deg is not None and readings is not None and readings > 6:
        return Contribution(
            "eps_n_harmonic",
            "A",
            series.harmonic_u_deg,
            "deg",
            sensitivity,
            float(readings - 6),
            note=f"εN from the harmonic fit of {readings} readings",
        )
    amplitude = series.amplitude_v if series.amplitude_v is not None and series.amplitude_v > 0.0 else None
    if pooled is not None and amplitude is not None and series.pairs:
        return Contribution(
            "eps_n_pooled",
            "A",
            pooled.scaled_std_deg_v / (amplitude * math.sqrt(series.pairs)),
            "deg",
            sensitivity,
            pooled.dof,
            note=f"s_p/(A·√n): s_p pooled over {pooled.series} series, A = {amplitude:.4g} V, n = {series.pairs}",
        )
    if series.u_deg is not None and series.pairs is not None and series.pairs >= 2:
        return Contribution(
            "eps_n_pairs",
            "A",
            series.u_deg,
            "deg",
            sensitivity,
            float(series.pairs - 1),
            note=f"εN over {series.pairs} pairs each way",
        )
    return None


PSI_TRIALS = 20_000
"""The Monte Carlo's trials per position in a protocol. The validation's endpoints are then known to
about 0.02·u (the standard error of a 2.3 % quantile, √(p(1 − p)/M)/f), enough to judge them to one
significant digit of u (δ ≥ 0.05·u) as JCGM 101 §7.9.2 allows, and the 72 positions of stage 3 take
a few tenths of a second; two digits (δ down to 0.005·u) would take 10⁶ trials a position."""
PSI_SIGNIFICANT_DIGITS = 1
PSI_SEED = 20081
"""Fixed, with the position's number added, so that a protocol rendered again is the same byte for byte."""


@dataclass(frozen=True)
class PsiEvaluation:
    """A position's Ψ-error budget (app.maths.psi_uncertainty.psi_budget), the Monte Carlo that checks
    it and the U a protocol reports."""

    linear: PsiBudget
    monte_carlo: PsiMonteCarlo | None
    validation: Validation | None
    """None where the Monte Carlo could not run (trials beyond the model's domain): the GUM's U stands."""
    expanded_u_deg: float
    """The GUM's U where the validation holds (or could not run), else the larger half-width of the
    Monte Carlo's interval about the estimate: what the check is judged with."""
    method: Literal["gum", "mc"]
    seed: int
    low_deg: float | None = None
    """The Monte Carlo's interval as offsets from the estimate (negative, positive)."""
    high_deg: float | None = None

    @property
    def budget(self) -> Budget:
        return self.linear.budget


def psi_inputs(
    inputs: StationInputs,
    *,
    theta_deg: float,
    phi_deg: float,
    eps_n_deg: float,
    lat_deg: float,
    theta_terms: Sequence[Contribution],
    phi_terms: Sequence[Contribution],
    series: SeriesFigures,
    lat_half_width_deg: float | None,
    verticality: Contribution | None,
    axis_tilt_deg: float | None,
    pooled: PooledNoise | None = None,
) -> PsiInputs | None:
    """The inputs of the Ψ error's budget: u(Θ) and u(Φ) (each the combined u of its inputs, on its
    ν_eff), the εN type-A term (`eps_n_term`), u(φ0), the unseen tilt, the rotation axis's tilt and
    the stand's Ψ vernier. None where an input is missing.

    Θ and Φ share the X channel's inputs; the rows treat them as independent. Their correlation
    enters through ∂Φ/∂a_X = tanΘ·tanΦ/(g·cosΘ), tanΘ·tanΦ ≤ 0.07 times ∂Θ/∂a_X within ±15°, so the
    neglected covariance is a few per cent of the X channel's share.
    """
    eps_n = eps_n_term(series, pooled=pooled)
    if eps_n is None or not theta_terms or not phi_terms:
        return None
    vernier = inputs.psi_vernier_arcmin
    try:
        rows = {}
        for angle, terms in (("theta", theta_terms), ("phi", phi_terms)):
            own = combine(terms, measurand=angle, unit="deg", k=COVERAGE)
            rows[angle] = Contribution(
                angle,
                "A" if math.isfinite(own.dof_eff) else "B",
                own.combined_u,
                "deg",
                dof=own.dof_eff,
                note=f"u_c of the computed {angle} from its {len(terms)} inputs",
            )
        return PsiInputs(
            theta_deg,
            phi_deg,
            eps_n_deg,
            lat_deg,
            theta=rows["theta"],
            phi=rows["phi"],
            eps_n=eps_n,
            lat=None if lat_half_width_deg is None else type_b("lat", lat_half_width_deg, "deg", "rectangular"),
            verticality=verticality,
            axis_tilt=None if axis_tilt_deg is None else type_b("axis_tilt", axis_tilt_deg, "deg", "rectangular"),
            extra=(
                type_b("stand_vernier_psi", vernier / 60.0, "deg", "rectangular", note=f"KPA-5 vernier ±{vernier:g}′"),
            ),
        )
    except ValueError:
        return None


def psi_linear(psi: PsiInputs | None) -> PsiBudget | None:
    """The GUM's linear budget of the Ψ error (`psi_budget`); None where the solver refuses the position."""
    if psi is None:
        return None
    try:
        return psi_budget(psi)
    except (AttitudeError, ValueError):
        return None


def psi_evaluation(psi: PsiInputs | None, seed: int, trials: int = PSI_TRIALS) -> PsiEvaluation | None:
    """The Ψ error's linear budget (`psi_linear`, the U the run judged its check with), validated
    against the Monte Carlo after JCGM 101 §8. None where an input is missing or the solver refuses
    the position."""
    linear = psi_linear(psi)
    if psi is None or linear is None:
        return None
    try:
        monte_carlo = psi_monte_carlo(psi, trials, seed)
    except AttitudeError:
        monte_carlo = None
    return validated_evaluation(linear, monte_carlo, seed)


def validated_evaluation(linear: PsiBudget, monte_carlo: PsiMonteCarlo | None, seed: int) -> PsiEvaluation:
    """The linear budget validated against the Monte Carlo run with ``seed`` (None: it could not run, and
    the GUM's U stands) after JCGM 101 §8, and the U that follows: the run's budget step evaluates it
    with `psi_evaluation`, and its protocol again from the Monte Carlo's figures the step stored."""
    if monte_carlo is None:
        return PsiEvaluation(linear, None, None, linear.budget.expanded_u, "gum", seed)
    validation = validate_psi(linear, monte_carlo, PSI_SIGNIFICANT_DIGITS)
    low = wrap_180(monte_carlo.interval_deg[0] - linear.psi_deg)
    high = wrap_180(monte_carlo.interval_deg[1] - linear.psi_deg)
    if validation.validated:
        return PsiEvaluation(linear, monte_carlo, validation, linear.budget.expanded_u, "gum", seed, low, high)
    return PsiEvaluation(linear, monte_carlo, validation, max(-low, high), "mc", seed, low, high)


@dataclass(frozen=True)
class PositionBudgets:
    """A stage-3 position's budgets of its errors of Ψ, Θ and Φ, as the run judged its checks with them."""

    psi_inputs: PsiInputs | None
    psi: PsiBudget | None
    """The GUM's linear budget (the protocol validates it against the Monte Carlo, `psi_evaluation`)."""
    theta: Budget | None
    phi: Budget | None
    verticality: Contribution | None


def position_budgets(
    inputs: StationInputs,
    *,
    x: Reading | None,
    y: Reading | None,
    calibration_x: AccelerometerCalibration,
    calibration_y: AccelerometerCalibration,
    g_ms2: float,
    theta_deg: float | None,
    phi_deg: float | None,
    eps_n_deg: float | None,
    lat_deg: float | None,
    lat_half_width_deg: float | None,
    axis_tilt_deg: float | None,
    series: SeriesFigures,
    pooled: PooledNoise | None,
) -> PositionBudgets:
    """The budgets of a position: Θ and Φ from their inputs (`tilt_terms`) with the unseen tilt
    (``inputs.horizontal_arcsec``: the dividing head's accuracy where stage 1 read its zeros) and
    the stand's vernier; Ψ through the solver (`psi_inputs`, `psi_linear`). A budget whose inputs
    are missing is None."""
    verticality = verticality_term(inputs.horizontal_arcsec)
    terms: dict[str, list[Contribution]] = {"theta": [], "phi": []}
    if x is not None and y is not None:
        try:
            terms = {
                angle: tilt_terms(angle, x, y, calibration_x, calibration_y, g_ms2, inputs.voltmeter)
                for angle in ("theta", "phi")
            }
        except (ValueError, ZeroDivisionError):
            pass
    psi = None
    if theta_deg is not None and phi_deg is not None and eps_n_deg is not None and lat_deg is not None:
        psi = psi_inputs(
            inputs,
            theta_deg=theta_deg,
            phi_deg=phi_deg,
            eps_n_deg=eps_n_deg,
            lat_deg=lat_deg,
            theta_terms=terms["theta"],
            phi_terms=terms["phi"],
            series=series,
            pooled=pooled,
            lat_half_width_deg=lat_half_width_deg,
            verticality=verticality,
            axis_tilt_deg=axis_tilt_deg,
        )
    tilts = {
        angle: tilt_error_budget(angle, inputs, terms[angle], verticality) if terms[angle] else None
        for angle in ("theta", "phi")
    }
    return PositionBudgets(psi, psi_linear(psi), tilts["theta"], tilts["phi"], verticality)


def stage2_error_budget(inputs: StationInputs, series: SeriesFigures, pooled: PooledNoise | None) -> Budget | None:
    """One series' azimuth error, Ψ = 360° − εN against the gyrocompass: the εN type-A term as
    `eps_n_term` chooses it (the harmonic fit's u, the comparator's trip noise pooled over the series
    of its condition, or its own pairs), carried by dΨ/dεN = −1, and the gyrocompass (type B, as its
    certificate states it). None where the series gives no εN term."""
    eps_n = eps_n_term(series, -1.0, pooled)
    if eps_n is None:
        return None
    try:
        return budget_for_stage2_azimuth(
            eps_n.u,
            series.pairs or 0,
            inputs.gyro_accuracy_arcsec or 0.0,
            eps_n=eps_n,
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
