"""The uncertainty of the azimuth Ψ from the seed's solver: the GUM's linear budget (JCGM 100 §5, G)
and the Monte Carlo that checks it (JCGM 101 §7, §8).

The measurand is Ψ = f(Θ, Φ, εN, φ0), f the seed's system as app.maths.attitude solves it. Each
input is a budget row (app.maths.uncertainty.Contribution) in degrees: its standard uncertainty, its
degrees of freedom and its distribution; the row's sensitivity is set here, from the solver's
implicit derivative at the estimate. Two small tilts the inputs do not see enter as well:

- ``verticality``: the residual tilt of the device's Z from the vertical, per plane (the quadrant
  checks it in two orthogonal planes), entering as a change of Θ (the XZ plane) and of Φ (the YZ
  plane); stage 2 takes Θ = Φ = 0 as known, so its tilt is all verticality;
- ``axis_tilt``: the tilt of the platform's rotation axis from the device's Z, per component
  (toward X, toward Y), which shifts the measured εN by δ (attitude.axis_tilt_eps_n_shift).

``extra`` rows enter Ψ (or the error a protocol reports) linearly with their own sensitivities:
the gyrocompass, a stand's vernier. All rows are taken as uncorrelated.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.maths.angles import wrap_180, wrap_360
from app.maths.attitude import (
    MIN_PROJECTION,
    AttitudeError,
    Sensitivities,
    axis_tilt_eps_n_shift,
    azimuth_arrays,
    azimuth_from,
    psi_sensitivities,
)
from app.maths.monte_carlo import Validation, coverage_interval, draw, validate_gum
from app.maths.uncertainty import COVERAGE_PROBABILITY, Budget, Contribution, combine

DEFAULT_TRIALS = 1_000_000
"""JCGM 101 §7.2.2: 10⁶ trials can be expected to give a 95 % interval to one or two digits."""


@dataclass(frozen=True)
class PsiInputs:
    """The estimates Θ, Φ, εN, φ0 in degrees and the rows of their uncertainties (None: taken as exact)."""

    theta_deg: float
    phi_deg: float
    eps_n_deg: float
    lat_deg: float
    theta: Contribution | None = None
    phi: Contribution | None = None
    eps_n: Contribution | None = None
    lat: Contribution | None = None
    verticality: Contribution | None = None
    """The standard uncertainty of the residual tilt in each of the two planes, in degrees."""
    axis_tilt: Contribution | None = None
    """The standard uncertainty of each component of the rotation axis's tilt, in degrees."""
    extra: Sequence[Contribution] = ()
    min_projection: float = MIN_PROJECTION


@dataclass(frozen=True)
class PsiBudget:
    psi_deg: float
    sensitivities: Sensitivities
    budget: Budget
    """Rows theta, phi, eps_n, lat, verticality_xz, verticality_yz, axis_tilt_x, axis_tilt_y (those
    given), then the extra rows; k = t_95.45(ν_eff)."""


def _rows(inputs: PsiInputs, c: Sensitivities) -> list[Contribution]:
    roles = [
        ("theta", inputs.theta, c.theta),
        ("phi", inputs.phi, c.phi),
        ("eps_n", inputs.eps_n, c.eps_n),
        ("lat", inputs.lat, c.lat),
        ("verticality_xz", inputs.verticality, c.theta),
        ("verticality_yz", inputs.verticality, c.phi),
        ("axis_tilt_x", inputs.axis_tilt, c.axis_tilt_x),
        ("axis_tilt_y", inputs.axis_tilt, c.axis_tilt_y),
    ]
    # a row keeps a name that says more than its role (eps_n_harmonic: which evaluation of εN)
    rows = [
        dataclasses.replace(row, name=row.name if row.name.startswith(role) else role, sensitivity=s)
        for role, row, s in roles
        if row is not None
    ]
    return rows + list(inputs.extra)


def _solve(inputs: PsiInputs) -> tuple[float, Sensitivities]:
    """The estimate, refused as the solver refuses it, and its sensitivities."""
    psi = azimuth_from(
        inputs.theta_deg, inputs.phi_deg, inputs.eps_n_deg, inputs.lat_deg, min_projection=inputs.min_projection
    ).psi_deg
    return psi, psi_sensitivities(psi, inputs.theta_deg, inputs.phi_deg, inputs.eps_n_deg, inputs.lat_deg)


def psi_budget(inputs: PsiInputs) -> PsiBudget:
    """The GUM's linear budget of Ψ: u_c, ν_eff (Welch–Satterthwaite), k = t_95.45(ν_eff), U.

    Raises AttitudeError where the solver refuses the estimate.
    """
    psi, sensitivities = _solve(inputs)
    budget = combine(_rows(inputs, sensitivities), measurand="psi", unit="deg", k="student")
    return PsiBudget(psi, sensitivities, budget)


@dataclass(frozen=True)
class PsiMonteCarlo:
    psi_deg: float
    """The mean of the trials (JCGM 101 §7.6), taken round the circle from the solver's estimate."""
    u_deg: float
    """The standard deviation of the trials."""
    interval_deg: tuple[float, float]
    """The probabilistically symmetric interval (§7.7), on psi_deg's branch: it may pass below 0° or
    above 360° so that low < psi_deg < high always reads as an interval."""
    coverage: float
    trials: int


def psi_monte_carlo(
    inputs: PsiInputs,
    trials: int = DEFAULT_TRIALS,
    seed: int | None = None,
    coverage: float = COVERAGE_PROBABILITY,
) -> PsiMonteCarlo:
    """Propagate the inputs' distributions through the solver itself, ``trials`` times.

    Each trial draws every row (monte_carlo.draw): Θ, Φ, εN, φ0 shifted by their draws, the
    verticality added to Θ and Φ, the axis tilt taken off εN through its shift δ at the estimate;
    Ψ is the seed's root for them (attitude.azimuth_arrays) plus the extra rows times their
    sensitivities. Ψ is circular: each trial is taken as its signed difference from the estimate,
    so trials either side of 0°/360° average and sort as neighbours. Raises AttitudeError where the
    solver refuses the estimate, or where some trials fall where the system has no valid root (the
    inputs' spread then reaches outside the model's domain and no distribution of Ψ exists).
    """
    if trials < 2:
        raise ValueError(f"a Monte Carlo needs at least 2 trials, not {trials}")
    psi, _ = _solve(inputs)
    rng = np.random.default_rng(seed)

    def deviation(row: Contribution | None) -> np.ndarray | float:
        return 0.0 if row is None else draw(row, trials, rng)

    theta = inputs.theta_deg + deviation(inputs.theta) + deviation(inputs.verticality)
    phi = inputs.phi_deg + deviation(inputs.phi) + deviation(inputs.verticality)
    eps_n = inputs.eps_n_deg + deviation(inputs.eps_n)
    if inputs.axis_tilt is not None:
        shift_x, shift_y = axis_tilt_eps_n_shift(psi, inputs.theta_deg, inputs.phi_deg, inputs.lat_deg)
        eps_n = eps_n - shift_x * deviation(inputs.axis_tilt) - shift_y * deviation(inputs.axis_tilt)
    lat = inputs.lat_deg + deviation(inputs.lat)
    # an input given as exact stays a number: spread it over the trials all the same
    solved, valid = azimuth_arrays(*(np.broadcast_to(value, trials) for value in (theta, phi, eps_n, lat)))
    invalid = int(trials - np.count_nonzero(valid))
    if invalid:
        raise AttitudeError(
            f"in {invalid} of {trials} Monte Carlo trials the inputs reach values where the seed's system has no "
            "valid root: their uncertainties are too wide for this position",
            code="monte_carlo_invalid",
            values={"invalid": invalid, "trials": trials},
        )
    offsets = (solved - psi + 180.0) % 360.0 - 180.0
    for row in inputs.extra:
        offsets = offsets + row.sensitivity * draw(row, trials, rng)
    mean_offset = float(np.mean(offsets))
    low, high = coverage_interval(offsets, coverage)
    centre = wrap_360(psi + mean_offset)
    return PsiMonteCarlo(
        psi_deg=centre,
        u_deg=float(np.std(offsets, ddof=1)),
        interval_deg=(centre + low - mean_offset, centre + high - mean_offset),
        coverage=coverage,
        trials=trials,
    )


def validate_psi(budget: PsiBudget, monte_carlo: PsiMonteCarlo, significant_digits: int = 2) -> Validation:
    """JCGM 101 §8 for Ψ: the GUM's Ψ ± U against the Monte Carlo's interval, brought to the GUM
    estimate's branch. ``validated`` False means the protocol should report the Monte Carlo's."""
    if not math.isclose(monte_carlo.coverage, budget.budget.coverage_pct / 100.0, abs_tol=1e-4):
        raise ValueError(
            f"the Monte Carlo's coverage {monte_carlo.coverage} is not the budget's {budget.budget.coverage_pct} %"
        )
    low, high = monte_carlo.interval_deg
    estimate = budget.psi_deg
    interval = (estimate + wrap_180(low - estimate), estimate + wrap_180(high - estimate))
    return validate_gum(estimate, budget.budget.expanded_u, interval, budget.budget.combined_u, significant_digits)
