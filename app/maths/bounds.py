"""The theoretical limits of the εN estimators, to judge how close the measured spread comes.

- The Cramér–Rao bound (CRB) on the phase of a sinusoid of known frequency in white Gaussian noise,
  amplitude, phase and offset unknown: the least spread any unbiased estimator from the samples
  can reach, the reference for the harmonic fit (app.maths.harmonic).
- The comparator method's expected spread (app.maths.eps_n), under its model of independent trips,
  and that spread evaluated from a series' own harmonic fit: the εN type-A term of a budget with
  the degrees of freedom of the fit's residuals, not those of a two-value standard deviation.
- The efficiency of an estimator: bound² / measured².

Standard deviations in degrees at the boundary, radians inside.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from app.maths.harmonic import HarmonicResult


def _check_signal(amplitude_v: float, noise_v: float) -> None:
    if not (math.isfinite(amplitude_v) and amplitude_v > 0.0):
        raise ValueError(f"amplitude {amplitude_v} V must be a positive number")
    if not (math.isfinite(noise_v) and noise_v >= 0.0):
        raise ValueError(f"noise rms {noise_v} V must be a non-negative number")


def phase_crb_deg(angles_deg: Iterable[float], amplitude_v: float, noise_v: float, phase_deg: float = 0.0) -> float:
    """The CRB (standard deviation, degrees) on φ of U_k = A·cos(ε_k − φ) + b + w_k, w_k ~ N(0, σ²).

    From the Fisher information over (A, φ, b) for the given angles,
    F = (1/σ²)·Σ g_k·g_kᵀ with g_k = (cos(ε_k − φ), A·sin(ε_k − φ), 1), the bound is √[F⁻¹]_φφ.
    For angles that do not cover the circle evenly it depends on the true phase φ; for even
    coverage it reduces to phase_crb_uniform_deg.
    """
    _check_signal(amplitude_v, noise_v)
    if not math.isfinite(phase_deg):
        raise ValueError(f"phase {phase_deg}° is not a finite number")
    angles = np.radians(np.asarray(angles_deg if isinstance(angles_deg, np.ndarray) else list(angles_deg), dtype=float))
    if angles.ndim != 1 or angles.size < 3 or not np.all(np.isfinite(angles)):
        raise ValueError("the bound needs at least three finite sample angles")
    offset = angles - math.radians(phase_deg)
    # With unit amplitude in the φ column, F = D·F₁·D/σ², D = diag(1, A, 1), so [F⁻¹]_φφ = σ²·[F₁⁻¹]_φφ/A².
    unit_gradients = np.column_stack((np.cos(offset), np.sin(offset), np.ones(angles.size)))
    information = unit_gradients.T @ unit_gradients
    if np.linalg.cond(information) > 1e12:
        raise ValueError("the sample angles do not determine amplitude, phase and offset apart")
    return math.degrees(noise_v / amplitude_v * math.sqrt(np.linalg.inv(information)[1, 1]))


def phase_crb_uniform_deg(n_samples: int, amplitude_v: float, noise_v: float) -> float:
    """The CRB on the phase for N angles spread evenly round the circle: σ / (A·√(N/2)).

    Even spread (N ≥ 3 equally spaced angles over whole turns) makes Σcos, Σsin and Σcos·sin
    vanish and Σcos² = Σsin² = N/2, so the Fisher information is diagonal and var(φ̂) ≥ σ²/(A²·N/2).
    """
    _check_signal(amplitude_v, noise_v)
    if n_samples < 3:
        raise ValueError(f"{n_samples} samples cannot determine amplitude, phase and offset")
    return math.degrees(noise_v / (amplitude_v * math.sqrt(n_samples / 2.0)))


def eps_n_crb_deg(phase_fwd_crb_deg: float, phase_rev_crb_deg: float) -> float:
    """The bound on εN = (φ_fwd + φ_rev)/2 from the two directions' (independent) phase bounds.

    var(εN) = var(φ_fwd)/4 + var(φ_rev)/4.
    """
    for value in (phase_fwd_crb_deg, phase_rev_crb_deg):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"phase bound {value}° must be a non-negative number")
    return math.hypot(phase_fwd_crb_deg, phase_rev_crb_deg) / 2.0


def eps_n_crb_uniform_deg(n_fwd: int, n_rev: int, amplitude_v: float, noise_v: float) -> float:
    """The bound on εN for n_fwd and n_rev samples spread evenly round the circle in each direction."""
    return eps_n_crb_deg(
        phase_crb_uniform_deg(n_fwd, amplitude_v, noise_v), phase_crb_uniform_deg(n_rev, amplitude_v, noise_v)
    )


def comparator_std_deg(noise_v: float, amplitude_v: float, pairs_per_direction: int) -> float:
    """The expected spread of the comparator's εN: σ / (A·√(4n)), in degrees.

    Assumes what docs/conventions.md does: each of the 4n trips errs independently by σ/A radians,
    the noise σ at the comparator divided by the signal's slope A per radian at the crossing; so
    the noise at one trip is uncorrelated with the next (white noise, trips a half turn apart), and
    the slope is A (the threshold and bias are small beside A). The mean of 4n such errors spreads by
    σ/(A·√(4n)). Noise that the comparator filters, or that stays correlated over a half turn
    (drift), breaks the assumption.
    """
    _check_signal(amplitude_v, noise_v)
    if pairs_per_direction < 1:
        raise ValueError(f"pairs per direction must be at least 1, not {pairs_per_direction}")
    return math.degrees(noise_v / (amplitude_v * math.sqrt(4.0 * pairs_per_direction)))


@dataclass(frozen=True)
class NoiseModelEstimate:
    """The comparator's εN standard uncertainty σ̂/(Â·√(4n)) from a series' own noise and amplitude."""

    u_deg: float
    dof: float
    """GUM G.4.2's ν ≈ ½·(u/Δu)², Δu/u from those of σ̂ and Â."""
    noise_v: float
    """σ̂, pooled over both directions' residuals."""
    amplitude_v: float
    """Â, the mean of both directions' fitted amplitudes."""
    pairs_per_direction: int


def eps_n_noise_model(fit: HarmonicResult, pairs_per_direction: int) -> NoiseModelEstimate:
    """The comparator's εN uncertainty from the series' noise model, σ̂/(Â·√(4n)) (comparator_std_deg).

    σ̂² pools the two directions' residual variances, Σ RSS / Σ (N_d − 3), on ν_σ = Σ (N_d − 3)
    degrees of freedom; Â is the mean of the two fits' amplitudes, u(Â)² the mean of their
    variances, halved (noise_model_from_figures does the rest).
    """
    directions = (fit.fwd, fit.rev)
    noise_dof = sum(d.n_samples - 3 for d in directions)
    rss = sum(d.noise_v**2 * (d.n_samples - 3) for d in directions)
    return noise_model_from_figures(
        math.sqrt(rss / noise_dof),
        noise_dof,
        (fit.fwd.amplitude_v + fit.rev.amplitude_v) / 2.0,
        pairs_per_direction,
        math.hypot(fit.fwd.u_amplitude_v, fit.rev.u_amplitude_v) / 2.0,
    )


def noise_model_from_figures(
    noise_v: float, noise_dof: float, amplitude_v: float, pairs_per_direction: int, u_amplitude_v: float = 0.0
) -> NoiseModelEstimate:
    """σ̂/(Â·√(4n)) from a noise σ̂ estimated on ``noise_dof`` degrees of freedom and an amplitude Â
    known to ``u_amplitude_v`` (the figures a series stores, where the fit itself is not kept).

    σ̂'s relative standard uncertainty is about 1/√(2ν_σ), Â's u(Â)/Â; the two add in quadrature
    into Δu/u, and GUM G.4.2 gives ν ≈ ½·(Δu/u)⁻². Hundreds of samples give ν in the hundreds where
    two εN pairs give ν = 1. The model assumes what comparator_std_deg does: white noise, trips that
    err independently.
    """
    if pairs_per_direction < 1:
        raise ValueError(f"pairs per direction must be at least 1, not {pairs_per_direction}")
    if not (math.isfinite(noise_dof) and noise_dof >= 1.0):
        raise ValueError(f"the noise's degrees of freedom {noise_dof} must be at least 1")
    if not (math.isfinite(u_amplitude_v) and u_amplitude_v >= 0.0):
        raise ValueError(f"the amplitude's uncertainty {u_amplitude_v} V must be a non-negative number")
    u_deg = comparator_std_deg(noise_v, amplitude_v, pairs_per_direction)
    relative_sq = 1.0 / (2.0 * noise_dof) + (u_amplitude_v / amplitude_v) ** 2
    return NoiseModelEstimate(
        u_deg=u_deg,
        dof=0.5 / relative_sq,
        noise_v=noise_v,
        amplitude_v=amplitude_v,
        pairs_per_direction=pairs_per_direction,
    )


def efficiency(bound_std_deg: float, measured_std_deg: float) -> float:
    """bound² / measured²: 1 for an estimator that reaches the bound, below 1 for one that wastes data."""
    if not (math.isfinite(bound_std_deg) and bound_std_deg >= 0.0):
        raise ValueError(f"bound {bound_std_deg}° must be a non-negative number")
    if not (math.isfinite(measured_std_deg) and measured_std_deg > 0.0):
        raise ValueError(f"measured spread {measured_std_deg}° must be a positive number")
    return (bound_std_deg / measured_std_deg) ** 2
