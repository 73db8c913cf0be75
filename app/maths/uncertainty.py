"""Uncertainty budgets after the GUM (JCGM 100:2008) for the errors the protocols report.

A budget lists uncorrelated contributions, each a standard uncertainty u_i of an input in its own
unit with a sensitivity coefficient c_i into the output. The combined standard uncertainty is
u_c = √Σ(c_i·u_i)² (GUM 5.1.2), the effective degrees of freedom follow Welch–Satterthwaite
(G.4.1) and the expanded uncertainty is U = k·u_c, with k = 2 by default or, on request, the
Student-t factor t_p(ν_eff) for a 95.45 % coverage (GUM G.3, G.4; computed, not read from table G.2).

Type A inputs come from the dispersion of repeated observations (ν = n − 1); type B inputs from a
stated limit or certificate: a rectangular half-width a gives u = a/√3, a triangular one a/√6, a
normal expanded uncertainty U with its k gives U/k; their degrees of freedom are infinite unless
given (GUM G.4.2).

The stage-2 helper builds the budget of the azimuth error (computed − gyrocompass), angles in degrees
with the arc-minute figures beside them; stage 3's budgets are app.maths.error_budgets' (the computed tilt's
inputs through `tilt_sensitivities`, Ψ through app.maths.psi_uncertainty).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

from app.maths import student

ContributionType = Literal["A", "B"]
Distribution = Literal["normal", "rectangular", "triangular"]

COVERAGE_PCT = 95.45
"""The coverage k = 2 gives for a normal distribution, and the one the Student-t factors are for."""
COVERAGE_PROBABILITY = math.erf(math.sqrt(2.0))
"""0.9544997…: the fraction of a normal distribution within ±2σ, GUM table G.2's "95.45 %" exactly."""

_DIVISORS: dict[str, float] = {"rectangular": math.sqrt(3.0), "triangular": math.sqrt(6.0)}

STAND_VERNIER_ARCMIN: dict[str, float] = {"psi": 3.0, "theta": 6.0, "phi": 6.0}
"""The KPA-5 stand's vernier reading limits: ±3′ for Ψ, ±6′ for Θ and Φ (rectangular half-widths)."""


def coverage_factor(dof: float, coverage: float = COVERAGE_PROBABILITY) -> float:
    """k = t_p(ν_eff), Student's t for a two-sided coverage p at ν_eff degrees of freedom (GUM G.3, G.4).

    t is computed from the distribution itself (app.maths.student), not read from table G.2. A
    non-integer ν_eff is truncated to the integer below, as GUM G.4.1 allows and its example H.1
    does (the conservative choice: t falls as ν grows); ν = ∞ gives the normal factor, 2 at 95.45 %.
    """
    if math.isnan(dof) or dof < 1.0:
        raise ValueError(f"degrees of freedom {dof} must be at least 1")
    return _quantile(coverage, dof if math.isinf(dof) else float(math.floor(dof)))


# a protocol asks for a few hundred factors of a few dozen whole ν; each costs the continued fraction
_quantile = functools.lru_cache(maxsize=1024)(student.quantile)


@dataclass(frozen=True)
class Contribution:
    """One input of a budget: what was quoted, how it became a standard uncertainty, and its weight."""

    name: str
    type: ContributionType
    u: float
    """The input's standard uncertainty, in ``unit``."""
    unit: str
    sensitivity: float = 1.0
    """c_i: the output's change per unit of the input."""
    dof: float = math.inf
    distribution: Distribution | None = None
    quoted: float | None = None
    """The figure the u came from: a half-width, an expanded uncertainty, a standard deviation."""
    divisor: float = 1.0
    """quoted / divisor = u: √3 rectangular, √6 triangular, k normal, √n for a type-A mean."""
    note: str = ""

    @property
    def contribution(self) -> float:
        """|c_i|·u_i, in the output's unit."""
        return abs(self.sensitivity) * self.u


def type_a(
    name: str, std: float, n: int, unit: str, *, sensitivity: float = 1.0, of_mean: bool = True, note: str = ""
) -> Contribution:
    """A type-A input from the standard deviation ``std`` of n observations, ν = n − 1.

    ``of_mean``: the input is the mean of the n observations, u = std/√n; otherwise a single one
    with the dispersion the series showed, u = std.
    """
    if n < 2:
        raise ValueError(f"{name}: a type-A evaluation needs at least 2 observations, not {n}")
    _check_non_negative(name, std)
    divisor = math.sqrt(n) if of_mean else 1.0
    return Contribution(name, "A", std / divisor, unit, sensitivity, float(n - 1), None, std, divisor, note)


def type_a_from_values(
    name: str, values: Sequence[float], unit: str, *, sensitivity: float = 1.0, note: str = ""
) -> Contribution:
    """A type-A input from the observations themselves: the uncertainty of their mean."""
    n = len(values)
    if n < 2:
        raise ValueError(f"{name}: a type-A evaluation needs at least 2 observations, not {n}")
    mean = math.fsum(values) / n
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    return type_a(name, std, n, unit, sensitivity=sensitivity, note=note)


def type_b(
    name: str,
    quoted: float,
    unit: str,
    distribution: Distribution,
    *,
    k: float | None = None,
    sensitivity: float = 1.0,
    dof: float = math.inf,
    note: str = "",
) -> Contribution:
    """A type-B input: a half-width (rectangular, triangular) or an expanded uncertainty with its k."""
    _check_non_negative(name, quoted)
    if distribution == "normal":
        if k is None or not (math.isfinite(k) and k > 0.0):
            raise ValueError(f"{name}: a normal type-B input needs its coverage factor k > 0")
        divisor = k
    elif distribution in _DIVISORS:
        if k is not None:
            raise ValueError(f"{name}: a {distribution} half-width takes no coverage factor")
        divisor = _DIVISORS[distribution]
    else:
        raise ValueError(f"{name}: distribution {distribution!r} is not normal, rectangular or triangular")
    if not (dof > 0.0):
        raise ValueError(f"{name}: degrees of freedom {dof} must be positive")
    return Contribution(name, "B", quoted / divisor, unit, sensitivity, dof, distribution, quoted, divisor, note)


def _check_non_negative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name}: {value} must be a non-negative number")


@dataclass(frozen=True)
class BudgetRow:
    """A contribution as the report's table shows it."""

    name: str
    type: ContributionType
    distribution: Distribution | None
    quoted: float | None
    divisor: float
    u: float
    unit: str
    sensitivity: float
    contribution: float
    """|c_i|·u_i in the budget's unit."""
    contribution_arcmin: float | None
    """The same in arc-minutes when the budget is in degrees."""
    dof: float
    share_pct: float
    """(c_i·u_i)² / u_c², in percent."""
    note: str


@dataclass(frozen=True)
class Budget:
    measurand: str
    unit: str
    rows: tuple[BudgetRow, ...]
    combined_u: float
    dof_eff: float
    """Welch–Satterthwaite: u_c⁴ / Σ (c_i·u_i)⁴/ν_i; infinite when every input's ν is."""
    k: float
    k_method: Literal["fixed", "student"]
    expanded_u: float
    coverage_pct: float
    combined_u_arcmin: float | None
    expanded_u_arcmin: float | None

    def row(self, name: str) -> BudgetRow:
        for row in self.rows:
            if row.name == name:
                return row
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for a template or JSON: infinite degrees of freedom become None."""

        def finite(value: float) -> float | None:
            return None if math.isinf(value) else value

        data = asdict(self)
        data["dof_eff"] = finite(self.dof_eff)
        data["rows"] = [{**row, "dof": finite(row["dof"])} for row in data["rows"]]
        return data


def _arcmin(value: float, unit: str) -> float | None:
    return value * 60.0 if unit == "deg" else None


def welch_satterthwaite(contributions: Iterable[tuple[float, float]]) -> float:
    """ν_eff = (Σ x_i²)² / Σ x_i⁴/ν_i over (x_i = c_i·u_i, ν_i); infinite ν_i add nothing below."""
    pairs = list(contributions)
    variance = math.fsum(x * x for x, _ in pairs)
    denominator = math.fsum(x**4 / nu for x, nu in pairs if not math.isinf(nu))
    if denominator == 0.0:
        return math.inf
    return variance**2 / denominator


def combine(
    contributions: Iterable[Contribution], *, measurand: str, unit: str, k: float | Literal["student"] = 2.0
) -> Budget:
    """The budget of uncorrelated contributions: u_c, ν_eff, U = k·u_c and each input's share.

    ``k`` is a fixed coverage factor (2 by default) or "student" for t_95.45(ν_eff) (coverage_factor).
    """
    items = list(contributions)
    if not items:
        raise ValueError("a budget needs at least one contribution")
    names = [c.name for c in items]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"contributions named more than once: {', '.join(duplicates)}")
    for item in items:
        if not math.isfinite(item.sensitivity):
            raise ValueError(f"{item.name}: sensitivity {item.sensitivity} is not a finite number")
        _check_non_negative(item.name, item.u)
    variance = math.fsum(c.contribution**2 for c in items)
    combined = math.sqrt(variance)
    dof_eff = welch_satterthwaite((c.contribution, c.dof) for c in items)
    if k == "student":
        method: Literal["fixed", "student"]
        factor, method = coverage_factor(dof_eff), "student"
    elif isinstance(k, (int, float)) and math.isfinite(k) and k > 0.0:
        factor, method = float(k), "fixed"
    else:
        raise ValueError(f"coverage factor {k!r} must be a positive number or 'student'")
    rows = tuple(
        BudgetRow(
            name=c.name,
            type=c.type,
            distribution=c.distribution,
            quoted=c.quoted,
            divisor=c.divisor,
            u=c.u,
            unit=c.unit,
            sensitivity=c.sensitivity,
            contribution=c.contribution,
            contribution_arcmin=_arcmin(c.contribution, unit),
            dof=c.dof,
            share_pct=100.0 * c.contribution**2 / variance if variance > 0.0 else 0.0,
            note=c.note,
        )
        for c in items
    )
    return Budget(
        measurand=measurand,
        unit=unit,
        rows=rows,
        combined_u=combined,
        dof_eff=dof_eff,
        k=factor,
        k_method=method,
        expanded_u=factor * combined,
        coverage_pct=COVERAGE_PCT,
        combined_u_arcmin=_arcmin(combined, unit),
        expanded_u_arcmin=_arcmin(factor * combined, unit),
    )


# --- the instruments -------------------------------------------------------------------------


@dataclass(frozen=True)
class VoltmeterSpec:
    """A DC voltmeter's accuracy: ±(of_reading_pct % of the reading + of_range_pct % of the range)."""

    of_reading_pct: float
    of_range_pct: float
    range_v: float
    label: str = ""

    def half_width_v(self, reading_v: float) -> float:
        """The limit of error at ``reading_v``, taken as a rectangular half-width."""
        if not math.isfinite(reading_v) or abs(reading_v) > 1.2 * self.range_v:
            raise ValueError(f"reading {reading_v} V is outside the {self.range_v:g} V range")
        return (self.of_reading_pct * abs(reading_v) + self.of_range_pct * self.range_v) / 100.0


HP34401A_10V_1YEAR = VoltmeterSpec(0.0035, 0.0005, 10.0, "34401A, 10 V range, 1 year")


@dataclass(frozen=True)
class TiltSensitivities:
    """Partial derivatives of Θ and Φ by the accelerations, in rad per m/s²."""

    dtheta_dax: float
    dphi_dax: float
    dphi_day: float


def tilt_sensitivities(a_x_ms2: float, a_y_ms2: float, g_ms2: float) -> TiltSensitivities:
    """∂Θ/∂a_X, ∂Φ/∂a_X, ∂Φ/∂a_Y for Θ = asin(a_X/g), Φ = atan(a_Y/√(g² − a_X² − a_Y²)).

    With h = √(g² − a_X²) = g·cosΘ and r = √(h² − a_Y²) = g·cosΘ·cosΦ, Φ = asin(a_Y/h), so
        ∂Θ/∂a_X = 1/h,   ∂Φ/∂a_Y = 1/r,   ∂Φ/∂a_X = a_X·a_Y/(r·h²) = tanΘ·tanΦ/(g·cosΘ).
    Θ does not depend on a_Y.
    """
    for value in (a_x_ms2, a_y_ms2, g_ms2):
        if not math.isfinite(value):
            raise ValueError(f"{value} is not a finite number")
    if g_ms2 <= 0.0:
        raise ValueError(f"g = {g_ms2} m/s² must be positive")
    h_sq = g_ms2**2 - a_x_ms2**2
    r_sq = h_sq - a_y_ms2**2
    if h_sq <= 0.0 or r_sq <= 0.0:
        raise ValueError("the accelerations are not below g: no tilt produces them")
    h, r = math.sqrt(h_sq), math.sqrt(r_sq)
    return TiltSensitivities(dtheta_dax=1.0 / h, dphi_dax=a_x_ms2 * a_y_ms2 / (r * h_sq), dphi_day=1.0 / r)


# --- the protocols' budgets --------------------------------------------------------------------


def _eps_n_term(u_eps_n_deg: float, n_pairs: int, gain: float, harmonic_readings: int | None = None) -> Contribution:
    """The εN series' standard uncertainty of the mean (std/√n from app.maths.eps_n), ν = n − 1; or,
    with ``harmonic_readings``, the harmonic fit's u (app.maths.harmonic), ν = N − 6 (three parameters
    fitted in each direction)."""
    if harmonic_readings is not None:
        if harmonic_readings < 2 * 4:
            raise ValueError(f"the harmonic fit needs at least 8 readings, not {harmonic_readings}")
        _check_non_negative("series_dispersion", u_eps_n_deg)
        return Contribution(
            "series_dispersion",
            "A",
            u_eps_n_deg,
            "deg",
            gain,
            float(harmonic_readings - 6),
            note=f"εN from the harmonic fit of {harmonic_readings} readings, dΨ/dεN = {gain:.4g}",
        )
    if n_pairs < 2:
        raise ValueError(f"the εN series' dispersion needs at least 2 pairs, not {n_pairs}")
    _check_non_negative("series_dispersion", u_eps_n_deg)
    return Contribution(
        "series_dispersion",
        "A",
        u_eps_n_deg,
        "deg",
        gain,
        float(n_pairs - 1),
        note=f"εN over {n_pairs} pairs each way, dΨ/dεN = {gain:.4g}",
    )


def _gyrocompass_term(accuracy_arcsec: float, distribution: str) -> Contribution:
    if distribution == "normal":
        return type_b(
            "gyrocompass",
            accuracy_arcsec / 3600.0,
            "deg",
            "normal",
            k=1.0,
            note=f"1Г17 stated accuracy σ = {accuracy_arcsec:g}″ (normal, as its certificate states it)",
        )
    if distribution != "rectangular":
        raise ValueError(f"gyrocompass: distribution {distribution!r} is not rectangular or normal")
    return type_b(
        "gyrocompass",
        accuracy_arcsec / 3600.0,
        "deg",
        "rectangular",
        note=f"1Г17 stated accuracy ±{accuracy_arcsec:g}″ taken as a rectangular limit",
    )


def budget_for_stage2_azimuth(
    u_eps_n_deg: float,
    n_pairs: int,
    gyro_accuracy_arcsec: float,
    n_repeats: int | None = None,
    repeat_std_deg: float | None = None,
    *,
    mirror_u_arcsec: float | None = None,
    harmonic_readings: int | None = None,
    eps_n: Contribution | None = None,
    gyro_distribution: Literal["rectangular", "normal"] = "rectangular",
    k: float | Literal["student"] = 2.0,
) -> Budget:
    """The uncertainty of the stage-2 azimuth error, Ψ = 360° − εN against the gyrocompass.

    - ``series_dispersion`` (type A): the εN series' u (std/√n), ν = n_pairs − 1, c = −1 (at level
      Ψ = 360° − εN); for an εN from the harmonic fit (``harmonic_readings``), the fit's u with
      ν = readings − 6.
    - ``gyrocompass`` (type B): the 1Г17's stated accuracy from the station file, as its certificate
      states it (``gyro_distribution``, the station's ``accuracy_distribution``, which the simulator
      draws from too): a limit of error is a rectangular half-width, u = a/√3, as GUM 4.3.7 does for
      bounds with nothing known of the distribution inside them (the default); a standard deviation
      is a normal u = σ (k = 1). The budget's note records which reading was taken.
    - ``repeatability`` (type A, optional): the dispersion of ``n_repeats`` repeated series, for
      their mean (u = s/√n, ν = n − 1). It already holds the εN noise, so with it the budget counts
      that noise twice (conservative).
    - ``mirror`` (type B, optional): the autocollimation reading of the mirror, a standard
      uncertainty in arc-seconds.

    ``eps_n``, given, is the εN term as the caller evaluated it (app.maths.error_budgets.eps_n_term,
    which may pool the series' noise), in place of ``series_dispersion``.
    """
    items = [
        eps_n if eps_n is not None else _eps_n_term(u_eps_n_deg, n_pairs, -1.0, harmonic_readings),
        _gyrocompass_term(gyro_accuracy_arcsec, gyro_distribution),
    ]
    if (n_repeats is None) != (repeat_std_deg is None):
        raise ValueError("give both n_repeats and repeat_std_deg, or neither")
    if n_repeats is not None and repeat_std_deg is not None:
        items.append(
            type_a("repeatability", repeat_std_deg, n_repeats, "deg", note=f"dispersion of {n_repeats} repeated series")
        )
    if mirror_u_arcsec is not None:
        items.append(
            type_b(
                "mirror", mirror_u_arcsec / 3600.0, "deg", "normal", k=1.0, note="autocollimation reading of the mirror"
            )
        )
    return combine(items, measurand="error of the azimuth", unit="deg", k=k)
