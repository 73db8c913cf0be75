"""εN from the sampled ДУС signal: a least-squares fit of its first harmonic in the platform angle.

The second estimator beside the comparator's (app.maths.eps_n). The voltmeter samples the ДУС
channel while the platform turns; each sample is paired with the platform angle ε at which it was
taken and the direction of rotation. The channel's output, delayed by τ, is

    U = A·cos(ε − δ_d − εN) + b + noise,   δ_d = s_d·speed·τ,  s_fwd = +1, s_rev = −1,

so in each direction U = c_d·cos ε + s_d·sin ε + b_d, a model linear in (c_d, s_d, b_d), with the
phase φ_d = atan2(s_d, c_d) = εN + δ_d. The delay shifts the two phases by the same angle in
opposite senses, so their mean on one branch is εN exactly, as the comparator's mean of 4n readings
is; the bias never enters a phase at all.

Each direction is fitted on its own (three parameters each, not a joint fit with a shared bias):
the bias and the scale factor may then differ between the runs (a zero that drifted while the
platform reversed, a warmer amplifier) and still cancel, as they do for the comparator method; and
each direction's phase variance is then the Cramér–Rao bound of app.maths.bounds for its samples,
which the LS estimate reaches (it is the maximum-likelihood estimate under white Gaussian noise).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from app.maths.angles import circular_mean_deg, wrap_180, wrap_360

DIRECTIONS = ("fwd", "rev")
MIN_SAMPLES = 4
"""Three parameters per direction, plus one degree of freedom to estimate the noise."""
MAX_CONDITION = 100.0
"""Largest accepted condition number of a direction's design matrix [cos ε, sin ε, 1].

Uniform coverage of the circle gives √2; samples spread over a 45° arc give about 85, over 30°
about 190: there cos ε, sin ε and the constant are nearly collinear and the fit cannot tell the
harmonic from the bias.
"""
MIN_SNR = 3.0
"""A fitted amplitude below this many of its standard uncertainties is noise: it has no phase."""
_AMPLITUDE_FLOOR = 1e-9
"""An amplitude below this fraction of the largest |U| is zero to rounding."""


class HarmonicFitError(ValueError):
    """The samples do not determine εN: too few, badly spread, non-finite, or no harmonic in them.

    ``problem`` says why, as a key a caller can put in words of its own (``too_few``, ``coverage``,
    ``no_harmonic``, ``noise``; ``input`` for arrays that are not samples at all), with ``values``
    (the direction, the numbers) for them."""

    def __init__(self, message: str, problem: str = "input", **values: object) -> None:
        super().__init__(message)
        self.problem, self.values = problem, values


@dataclass(frozen=True)
class Sample:
    direction: str
    angle_deg: float
    volts: float


@dataclass(frozen=True)
class DirectionFit:
    """The first-harmonic fit of one direction's samples."""

    direction: str
    n_samples: int
    phase_deg: float
    """φ_d = atan2(s_d, c_d) = εN + δ_d, in [0°, 360°)."""
    u_phase_deg: float
    """Standard uncertainty of φ_d from σ̂²·(XᵀX)⁻¹ propagated through atan2."""
    amplitude_v: float
    u_amplitude_v: float
    bias_v: float
    residual_rms_v: float
    """√(RSS/n): the plain rms of the residuals."""
    noise_v: float
    """σ̂ = √(RSS/(n − 3)): the unbiased estimate of the noise rms the covariance uses."""
    condition: float
    """Condition number of the design matrix [cos ε, sin ε, 1] (√2 for uniform coverage)."""


@dataclass(frozen=True)
class HarmonicResult:
    eps_n_deg: float
    """The mean of the two directions' phases on one branch, in [0°, 360°)."""
    u_deg: float
    """Standard uncertainty of εN: √(u_fwd² + u_rev²)/2, the two fits being independent."""
    lag_deg: float
    """Half the forward-minus-reverse phase difference: speed·τ, what the delay shifted each way."""
    amplitude_v: float
    """Mean of the two directions' amplitudes."""
    bias_v: float
    """Mean of the two directions' biases."""
    residual_rms_v: float
    """√(ΣRSS/Σn) over both directions."""
    fwd: DirectionFit
    rev: DirectionFit


def _direction_mask(direction: np.ndarray) -> np.ndarray:
    """True for forward samples, from booleans (True = fwd) or the words fwd/rev."""
    if direction.dtype == np.bool_:
        return direction
    if direction.dtype.kind not in "USO":
        raise HarmonicFitError(f"directions must be booleans (True = fwd) or fwd/rev, not {direction.dtype}")
    words = direction.astype(str)
    forward: np.ndarray = words == "fwd"
    unknown = ~(forward | (words == "rev"))
    if unknown.any():
        index = int(np.flatnonzero(unknown)[0])
        raise HarmonicFitError(f"sample {index + 1}: direction {str(words[index])!r} is not one of fwd, rev")
    return forward


def _fit_direction(name: str, angle_rad: np.ndarray, volts: np.ndarray) -> DirectionFit:
    n = angle_rad.size
    if n < MIN_SAMPLES:
        raise HarmonicFitError(
            f"direction {name} has {n} samples; the fit needs at least {MIN_SAMPLES}",
            "too_few",
            direction=name,
            samples=n,
            needed=MIN_SAMPLES,
        )
    columns = np.empty((3, n))
    np.cos(angle_rad, out=columns[0])
    np.sin(angle_rad, out=columns[1])
    columns[2] = 1.0
    design = columns.T
    coef, _, _, singular = np.linalg.lstsq(design, volts, rcond=None)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0.0 else math.inf
    if condition > MAX_CONDITION:
        raise HarmonicFitError(
            f"direction {name}: the samples do not cover enough of the circle to separate the "
            f"harmonic from the bias (condition number {condition:.3g} > {MAX_CONDITION:g}); "
            "sample over at least a half turn",
            "coverage",
            direction=name,
        )
    c, s, bias = (float(v) for v in coef)
    amplitude = math.hypot(c, s)
    if amplitude <= _AMPLITUDE_FLOOR * float(np.max(np.abs(volts))):
        raise HarmonicFitError(
            f"direction {name}: the signal has no first harmonic (zero amplitude)", "no_harmonic", direction=name
        )
    residual = volts - design @ coef
    rss = float(residual @ residual)
    noise_var = rss / (n - 3)
    covariance = noise_var * np.linalg.inv(design.T @ design)
    # φ = atan2(s, c), A = √(c² + s²): gradients with respect to (c, s, b)
    grad_phase = np.array([-s, c, 0.0]) / amplitude**2
    grad_amplitude = np.array([c, s, 0.0]) / amplitude
    u_phase = math.sqrt(max(float(grad_phase @ covariance @ grad_phase), 0.0))
    u_amplitude = math.sqrt(max(float(grad_amplitude @ covariance @ grad_amplitude), 0.0))
    if amplitude < MIN_SNR * u_amplitude:
        raise HarmonicFitError(
            f"direction {name}: the amplitude {amplitude:.3g} V is within {MIN_SNR:g} standard "
            f"uncertainties ({u_amplitude:.3g} V) of zero: the signal is lost in the noise",
            "noise",
            direction=name,
            amplitude_v=amplitude,
            u_amplitude_v=u_amplitude,
        )
    return DirectionFit(
        direction=name,
        n_samples=n,
        phase_deg=wrap_360(math.degrees(math.atan2(s, c))),
        u_phase_deg=math.degrees(u_phase),
        amplitude_v=amplitude,
        u_amplitude_v=u_amplitude,
        bias_v=bias,
        residual_rms_v=math.sqrt(rss / n),
        noise_v=math.sqrt(noise_var),
        condition=condition,
    )


def harmonic_fit_arrays(
    direction: np.ndarray | Iterable[bool | str],
    angle_deg: np.ndarray | Iterable[float],
    volts: np.ndarray | Iterable[float],
) -> HarmonicResult:
    """Fit both directions' first harmonics and combine their phases into εN.

    ``direction`` holds booleans (True = fwd) or the words fwd/rev; ``angle_deg`` any platform
    angles (cos and sin wrap them); ``volts`` the ДУС channel's readings. The directions may have
    different numbers of samples.
    """
    directions = np.asarray(direction)
    angles = np.asarray(angle_deg, dtype=float)
    readings = np.asarray(volts, dtype=float)
    if not (directions.ndim == angles.ndim == readings.ndim == 1):
        raise HarmonicFitError("direction, angle_deg and volts must be one-dimensional")
    if not (directions.size == angles.size == readings.size):
        raise HarmonicFitError(
            f"direction, angle_deg and volts differ in length ({directions.size}, {angles.size}, {readings.size})"
        )
    for name, values in (("angle", angles), ("volts", readings)):
        bad = ~np.isfinite(values)
        if bad.any():
            index = int(np.flatnonzero(bad)[0])
            raise HarmonicFitError(f"sample {index + 1}: {name} {values[index]} is not a finite number")
    forward = _direction_mask(directions)
    angle_rad = np.radians(angles)
    fits = {
        name: _fit_direction(name, angle_rad[mask], readings[mask])
        for name, mask in (("fwd", forward), ("rev", ~forward))
    }
    fwd, rev = fits["fwd"], fits["rev"]
    try:
        reference = circular_mean_deg((fwd.phase_deg, rev.phase_deg))
    except ValueError:
        raise HarmonicFitError(
            f"the forward and reverse phases ({fwd.phase_deg:.6f}°, {rev.phase_deg:.6f}°) are opposite: "
            "a 90° lag leaves εN ambiguous by 180°"
        ) from None
    mean = reference + (wrap_180(fwd.phase_deg - reference) + wrap_180(rev.phase_deg - reference)) / 2.0
    rss = fwd.residual_rms_v**2 * fwd.n_samples + rev.residual_rms_v**2 * rev.n_samples
    return HarmonicResult(
        eps_n_deg=wrap_360(mean),
        u_deg=math.hypot(fwd.u_phase_deg, rev.u_phase_deg) / 2.0,
        lag_deg=wrap_180(fwd.phase_deg - rev.phase_deg) / 2.0,
        amplitude_v=(fwd.amplitude_v + rev.amplitude_v) / 2.0,
        bias_v=(fwd.bias_v + rev.bias_v) / 2.0,
        residual_rms_v=math.sqrt(rss / (fwd.n_samples + rev.n_samples)),
        fwd=fwd,
        rev=rev,
    )


def harmonic_fit(samples: Iterable[Sample]) -> HarmonicResult:
    """The same fit from a sequence of samples (see harmonic_fit_arrays)."""
    rows = list(samples)
    for index, sample in enumerate(rows, start=1):
        if sample.direction not in DIRECTIONS:
            raise HarmonicFitError(f"sample {index}: direction {sample.direction!r} is not one of fwd, rev")
    return harmonic_fit_arrays(
        np.array([s.direction == "fwd" for s in rows], dtype=bool),
        np.array([s.angle_deg for s in rows], dtype=float),
        np.array([s.volts for s in rows], dtype=float),
    )
