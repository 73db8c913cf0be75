"""Stage 2's azimuth error over the dividing head's settings: the part that stays and the part that turns.

With OZ vertical the dividing head turns the device about the vertical, so at its setting α_k the device
stands at the azimuth Ψ_k (the gyrocompass's reference there, Ψ_k = Ψ_0 + α_k) and its series give the
error e_k = Ψ − Ψ_ref (computed − reference). The error is modelled by its first harmonic in Ψ:

    e(Ψ) = c + a·cos Ψ + b·sin Ψ,

fitted by weighted least squares over the azimuths (weights 1/u_k²). Which physical error goes where
(docs/conventions.md, "Stage 2 over the dividing head's azimuths"):

* ``c``, **the part that stays**: the method's own error (what the comparator and the harmonic fit leave
  of the ДУС delay, bias, noise, the same at every azimuth) and every bias that does not turn with the
  device's azimuth — an error Δδ_m of the mirror offset the station states (Ψ_ref is off by +Δδ_m, so
  e by −Δδ_m), the spindle's residual tilt from the vertical (fixed in the room: its East component
  times tan φ0), an offset of the ДУС axis from the platform's angle zero, a bias of the gyrocompass.
  The azimuths cannot tell these apart; they only free c of the turning part.
* ``a``, ``b``, **the part that turns**: a tilt of the platform's rotation axis inside the device, by
  a_X toward X and a_Y toward Y (radians), turns with the device. At level it shifts εN by
  tan φ0·(a_X·sin Ψ + a_Y·cos Ψ) and Ψ = 360° − εN by the opposite, so

      a = −tan φ0·a_Y,   b = −tan φ0·a_X,

  and the tilt follows back from (a, b) with `AzimuthSeparation.axis_tilt`.

With N equally spaced azimuths (four, 90° apart, by default) c is the plain mean of the e_k and a, b are
their first Fourier coefficients, 2/N·Σ e_k·cos Ψ_k and 2/N·Σ e_k·sin Ψ_k. Three distinct azimuths
determine c, a, b exactly (no residual); fewer leave the turning part undetermined, and only the mean
is given. Each parameter is a linear combination Σ w_k·e_k of the errors, so its standard uncertainty
is √Σ (w_k·u_k)² and its degrees of freedom follow Welch–Satterthwaite over the same terms (GUM G.4),
the azimuths' errors taken as uncorrelated (each has its own sighting of the gyrocompass).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.maths.angles import wrap_180, wrap_360
from app.maths.uncertainty import coverage_factor

MIN_AZIMUTHS = 3
"""Distinct azimuths that determine the turning part (three unknowns)."""
DISTINCT_DEG = 1.0
"""Azimuths closer than this are one azimuth for the fit: the turning part needs them spread."""
MIN_LATITUDE_TAN = 1e-3
"""|tan φ0| below this (within 0.06° of the equator) leaves a rotation-axis tilt no trace to recover."""


@dataclass(frozen=True)
class Estimate:
    """One fitted parameter, in degrees: its value, standard uncertainty, ν_eff and U = k·u."""

    value_deg: float
    u_deg: float
    dof: float
    k: float

    @property
    def expanded_u_deg(self) -> float:
        return self.k * self.u_deg


@dataclass(frozen=True)
class AxisTilt:
    """A tilt of the platform's rotation axis in the device, recovered from the part that turns."""

    toward_x: Estimate
    """a_X, degrees: the axis tilted from Z toward X."""
    toward_y: Estimate
    """a_Y, degrees: toward Y."""

    @property
    def magnitude_deg(self) -> float:
        return math.hypot(self.toward_x.value_deg, self.toward_y.value_deg)

    @property
    def direction_deg(self) -> float:
        """The direction it leans to, in the device's XY plane from X toward Y, [0°, 360°)."""
        return wrap_360(math.degrees(math.atan2(self.toward_y.value_deg, self.toward_x.value_deg)))


@dataclass(frozen=True)
class AzimuthSeparation:
    azimuths_deg: tuple[float, ...]
    errors_deg: tuple[float, ...]
    mean: Estimate
    """The plain mean of the errors (with equally spaced azimuths, c itself)."""
    constant: Estimate | None
    """c, the part that stays; None with fewer than `MIN_AZIMUTHS` distinct azimuths."""
    cos_part: Estimate | None
    """a, the coefficient of cos Ψ."""
    sin_part: Estimate | None
    """b, the coefficient of sin Ψ."""
    residuals_deg: tuple[float, ...] = ()
    """e_k minus the fitted harmonic; empty when it is not fitted."""

    @property
    def separated(self) -> bool:
        return self.constant is not None

    @property
    def amplitude_deg(self) -> float | None:
        """√(a² + b²): the largest the turning part makes the error. Noise alone gives about
        √(u(a)² + u(b)²), so an amplitude within its U is no evidence of a tilt."""
        if self.cos_part is None or self.sin_part is None:
            return None
        return math.hypot(self.cos_part.value_deg, self.sin_part.value_deg)

    @property
    def peak_azimuth_deg(self) -> float | None:
        """The azimuth Ψ where the turning part is largest: a·cos Ψ + b·sin Ψ = r·cos(Ψ − this)."""
        if self.cos_part is None or self.sin_part is None:
            return None
        return wrap_360(math.degrees(math.atan2(self.sin_part.value_deg, self.cos_part.value_deg)))

    def turning_deg(self, azimuth_deg: float) -> float | None:
        """The turning part's value at an azimuth, degrees."""
        if self.cos_part is None or self.sin_part is None:
            return None
        psi = math.radians(azimuth_deg)
        return self.cos_part.value_deg * math.cos(psi) + self.sin_part.value_deg * math.sin(psi)

    def axis_tilt(self, latitude_deg: float) -> AxisTilt | None:
        """The rotation-axis tilt that would give the turning part at latitude φ0: a_X = −b/tan φ0,
        a_Y = −a/tan φ0 (None when not fitted, or at the equator, where a tilt leaves no trace)."""
        if self.cos_part is None or self.sin_part is None:
            return None
        tan_lat = math.tan(math.radians(latitude_deg))
        if abs(tan_lat) < MIN_LATITUDE_TAN:
            return None

        def scaled(estimate: Estimate) -> Estimate:
            return Estimate(-estimate.value_deg / tan_lat, estimate.u_deg / abs(tan_lat), estimate.dof, estimate.k)

        return AxisTilt(toward_x=scaled(self.sin_part), toward_y=scaled(self.cos_part))


def _estimate(weights: np.ndarray, errors: np.ndarray, u: np.ndarray, dof: np.ndarray) -> Estimate:
    terms = np.abs(weights) * u
    variance = float(np.sum(terms**2))
    finite = np.isfinite(dof)
    denominator = float(np.sum(terms[finite] ** 4 / dof[finite]))
    nu = math.inf if denominator == 0.0 else variance**2 / denominator
    k = coverage_factor(max(nu, 1.0))
    return Estimate(float(weights @ errors), math.sqrt(variance), nu, k)


def _distinct(azimuths_deg: Sequence[float]) -> int:
    kept: list[float] = []
    for azimuth in azimuths_deg:
        if all(abs(wrap_180(azimuth - other)) >= DISTINCT_DEG for other in kept):
            kept.append(azimuth)
    return len(kept)


def separate(
    azimuths_deg: Sequence[float],
    errors_deg: Sequence[float],
    u_deg: Sequence[float],
    dof: Sequence[float] | None = None,
) -> AzimuthSeparation:
    """Fit e(Ψ) = c + a·cos Ψ + b·sin Ψ to the errors at the device's azimuths (degrees; each error with
    its standard uncertainty u_k and its ν_k, infinite when not given). ValueError on bad input."""
    n = len(azimuths_deg)
    if n == 0:
        raise ValueError("no azimuth to separate the error over")
    if len(errors_deg) != n or len(u_deg) != n or (dof is not None and len(dof) != n):
        raise ValueError(f"{n} azimuths need {n} errors, {n} uncertainties and {n} degrees of freedom")
    psi = np.radians(np.asarray(azimuths_deg, dtype=float))
    errors = np.asarray(errors_deg, dtype=float)
    u = np.asarray(u_deg, dtype=float)
    nu = np.full(n, math.inf) if dof is None else np.asarray(dof, dtype=float)
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(errors)) and np.all(np.isfinite(u))):
        raise ValueError("the azimuths, errors and uncertainties must be finite numbers")
    if np.any(u <= 0.0):
        raise ValueError("every azimuth's error needs a positive standard uncertainty")
    if np.any(np.isnan(nu)) or np.any(nu < 1.0):
        raise ValueError("degrees of freedom must be at least 1")
    mean = _estimate(np.full(n, 1.0 / n), errors, u, nu)
    base = AzimuthSeparation(
        tuple(float(a) for a in azimuths_deg), tuple(float(e) for e in errors), mean, None, None, None
    )
    if _distinct(azimuths_deg) < MIN_AZIMUTHS:
        return base
    design = np.column_stack([np.ones(n), np.cos(psi), np.sin(psi)])
    weight = 1.0 / u**2
    normal = design.T @ (design * weight[:, None])
    # rows of (AᵀWA)⁻¹AᵀW: each parameter as a combination of the errors
    combination = np.linalg.solve(normal, design.T * weight[None, :])
    constant, cos_part, sin_part = (_estimate(row, errors, u, nu) for row in combination)
    fitted = design @ (combination @ errors)
    return AzimuthSeparation(
        base.azimuths_deg,
        base.errors_deg,
        mean,
        constant,
        cos_part,
        sin_part,
        tuple(float(r) for r in errors - fitted),
    )
