"""Θ, Φ from the accelerometers and Ψ from Θ, Φ, εN and φ0: the seed's stage-3 algorithm.

The derivation of every formula from the conventions is in docs/conventions.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from app.maths.angles import wrap_360
from app.maths.earth import EARTH_RATE_DPH, check_latitude

# Below this fraction of Ω_E the Earth-rate projection on the XY plane carries no usable direction.
MIN_PROJECTION = 0.05
# Largest accepted dΨ/dεN: beyond it a 0.01° error in εN costs more than 0.1° of azimuth.
MAX_GAIN = 10.0
# How far, as a fraction of the measured projection, the chosen root's projection may lie from what the
# ДУС amplitude shows: the ДУС scale is known to a fraction of a per cent, so a root 20 % off is not the
# device's position.
PROJECTION_AGREEMENT = 0.2


class AttitudeError(ValueError):
    """The inputs admit no well-conditioned, unique attitude; ``candidates_deg`` where ambiguous.

    ``code`` names the refusal and ``values`` the figures its message gives, so that a caller which
    speaks the operator's language says it in its own (this package depends on nothing)."""

    def __init__(
        self, message: str, candidates_deg: tuple[float, ...] = (), *, code: str, values: dict[str, float] | None = None
    ) -> None:
        super().__init__(message)
        self.candidates_deg = candidates_deg
        self.code, self.values = code, dict(values or {})


class ReadingError(ValueError):
    """An accelerometer reading no tilt can produce; ``field`` names it (``a_x``, ``a_y``, ``g``);
    ``code`` and ``values`` as `AttitudeError`'s."""

    def __init__(self, message: str, field: str, *, code: str, values: dict[str, float | str] | None = None) -> None:
        super().__init__(message)
        self.field = field
        self.code, self.values = code, dict(values or {})


@dataclass(frozen=True)
class Tilt:
    theta_deg: float
    phi_deg: float


@dataclass(frozen=True)
class Azimuth:
    psi_deg: float
    gain: float
    """dΨ/dεN at the solution: how an error of εN propagates into Ψ."""
    projection: float
    """|ω_XY| / Ω_E at the solution."""


@dataclass(frozen=True)
class Attitude:
    psi_deg: float
    theta_deg: float
    phi_deg: float
    gain: float
    projection: float


def tilt_from_accelerations(a_x_ms2: float, a_y_ms2: float, g_ms2: float) -> Tilt:
    """Θ* = arctan(a_X / √(g² − a_X²)), Φ* = arctan(a_Y / √(g² − a_X² − a_Y²)).

    The square roots are positive, so Θ and Φ fall in the first quadrant for a positive reading and
    in the fourth for a negative one, as the seed's quadrant rule says.
    """
    for name, value in (("a_x", a_x_ms2), ("a_y", a_y_ms2), ("g", g_ms2)):
        if not math.isfinite(value):
            raise ReadingError(
                f"{name} = {value} is not a finite number", name, code="not_finite", values={"name": name}
            )
    if g_ms2 <= 0.0:
        raise ReadingError(f"g = {g_ms2} m/s² must be positive", "g", code="g_not_positive", values={"g": g_ms2})
    horizontal_sq = g_ms2**2 - a_x_ms2**2
    if horizontal_sq <= 0.0:
        raise ReadingError(
            f"|a_x| = {abs(a_x_ms2)} m/s² is not below g = {g_ms2} m/s²",
            "a_x",
            code="a_x_beyond_g",
            values={"a_x": abs(a_x_ms2), "g": g_ms2},
        )
    vertical_sq = horizontal_sq - a_y_ms2**2
    if vertical_sq <= 0.0:
        total = math.hypot(a_x_ms2, a_y_ms2)
        raise ReadingError(
            f"a_x and a_y together (√(a_x² + a_y²) = {total:.6g} m/s²) are not below g = {g_ms2} m/s²",
            "a_y",
            code="tilt_beyond_g",
            values={"total": total, "g": g_ms2},
        )
    theta = math.atan(a_x_ms2 / math.sqrt(horizontal_sq))
    phi = math.atan(a_y_ms2 / math.sqrt(vertical_sq))
    return Tilt(math.degrees(theta), math.degrees(phi))


Angles = float | np.ndarray
"""One angle, or an array of them (the Monte Carlo's trials), in radians inside the kernels."""


def _coefficients(theta: Angles, phi: Angles, eps: Angles, lat: Angles, xp: ModuleType = math) -> tuple[Any, ...]:
    """A1…C2 of the seed, exactly as printed (radians in, dimensionless out, in units of Ω_E).

    ``xp`` is ``math`` for one position or ``numpy`` for arrays of them (the Monte Carlo's trials).
    """
    s_t, c_t = xp.sin(theta), xp.cos(theta)
    s_f, c_f = xp.sin(phi), xp.cos(phi)
    s_e, c_e = xp.sin(eps), xp.cos(eps)
    s_l, c_l = xp.sin(lat), xp.cos(lat)
    a1 = c_l * s_t * s_f * c_e - c_l * c_t * s_e
    b1 = -c_l * c_f * c_e
    c1 = -s_l * s_t * s_e - s_l * c_t * s_f * c_e
    a2 = c_l * s_t * s_f * s_e + c_l * c_t * c_e
    b2 = -c_l * c_f * s_e
    c2 = s_l * s_t * c_e - s_l * c_t * s_f * s_e
    return a1, b1, c1, a2, b2, c2


def azimuth_from(
    theta_deg: float,
    phi_deg: float,
    eps_n_deg: float,
    lat_deg: float,
    *,
    min_projection: float = MIN_PROJECTION,
    measured_projection: float | None = None,
) -> Azimuth:
    """Solve A1·cosΨ + B1·sinΨ + C1 = 0, sin²Ψ + cos²Ψ = 1, A2·cosΨ + B2·sinΨ + C2 > 0.

    Writing A1·cosΨ + B1·sinΨ = R·cos(Ψ − α) gives the two roots Ψ = α ± arccos(−C1/R). The
    inequality is the signed projection of the Earth rate on the εN direction; a root whose
    projection is positive is a valid azimuth. The solution is refused, never guessed, when no root
    is valid, when both are (the seed's system cannot tell them apart), when the projection implied
    by the chosen root is below ``min_projection``·Ω_E (a station or procedure may state its own
    threshold), or when a small error of εN would move Ψ by more than ``MAX_GAIN`` times as much.

    ``measured_projection`` is |ω_XY|/Ω_E as the series saw it: the ДУС signal's amplitude times the
    channel's scale. The equations fix εN's line and its sense but not the projection's size, so on
    their own they cannot tell a true root whose projection is tiny (the device really sees almost no
    Earth rate) from the other root with a large one; the amplitude can. With it, the solution is
    refused when the measured projection is below the threshold, and when the chosen root's
    projection differs from it by more than ``PROJECTION_AGREEMENT`` of it. Without it, the caller
    answers for the series' signal (`app.maths.dus_signal`).
    """
    check_latitude(lat_deg)
    if not (math.isfinite(min_projection) and 0.0 < min_projection < 1.0):
        raise ValueError(f"the projection threshold {min_projection} must lie between 0 and 1 (in units of Ω_E)")
    for name, value in (("theta", theta_deg), ("phi", phi_deg), ("eps_n", eps_n_deg)):
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value} is not a finite number")
    if measured_projection is not None:
        if not (math.isfinite(measured_projection) and measured_projection >= 0.0):
            raise ValueError(f"the measured projection {measured_projection} must be a finite number ≥ 0")
        if measured_projection < min_projection:
            raise AttitudeError(
                f"the ДУС amplitude shows an Earth-rate projection on the XY plane of only "
                f"{measured_projection:.4f}·Ω_E = {measured_projection * EARTH_RATE_DPH:.4f} °/h, below the "
                f"threshold {min_projection:g}·Ω_E = {min_projection * EARTH_RATE_DPH:.4f} °/h: εN carries no azimuth",
                code="measured_projection_low",
                values={"measured": measured_projection, "threshold": min_projection},
            )
    a1, b1, c1, a2, b2, c2 = _coefficients(
        math.radians(theta_deg), math.radians(phi_deg), math.radians(eps_n_deg), math.radians(lat_deg)
    )
    radius = math.hypot(a1, b1)
    if radius < 1e-9:
        raise AttitudeError("the equation for Ψ degenerates (at the pole the Earth rate gives no azimuth)", code="pole")
    cosine = -c1 / radius
    if abs(cosine) > 1.0:
        raise AttitudeError(
            f"no azimuth is consistent with Θ = {theta_deg:.4f}°, Φ = {phi_deg:.4f}°, "
            f"εN = {eps_n_deg:.4f}° at φ0 = {lat_deg:.4f}°",
            code="no_root",
            values={"theta_deg": theta_deg, "phi_deg": phi_deg, "eps_n_deg": eps_n_deg, "lat_deg": lat_deg},
        )
    alpha = math.atan2(b1, a1)
    spread = math.acos(cosine)
    roots = (alpha + spread, alpha - spread)
    projections = tuple(a2 * math.cos(psi) + b2 * math.sin(psi) + c2 for psi in roots)
    best = 0 if projections[0] >= projections[1] else 1
    other = 1 - best
    if projections[best] <= 0.0:
        raise AttitudeError(
            "no azimuth is consistent with these inputs: the Earth-rate projection would point "
            "opposite to εN for both roots",
            code="opposite",
        )
    slope = radius * math.sin(spread)
    gain = projections[best] / slope if slope > 0.0 else math.inf
    if gain > MAX_GAIN:
        raise AttitudeError(
            f"Ψ is ill-conditioned here: dΨ/dεN = {gain:.3g} exceeds {MAX_GAIN:g} "
            "(the two roots of the seed's equation nearly coincide)",
            code="ill_conditioned",
            values={"gain": gain, "max_gain": MAX_GAIN},
        )
    candidates = tuple(sorted(wrap_360(math.degrees(psi)) for psi in roots))
    if projections[other] >= min_projection:
        raise AttitudeError(
            f"ambiguous azimuth: both {candidates[0]:.6f}° and {candidates[1]:.6f}° satisfy the "
            "seed's system; keep Θ and Φ within ±(15…20)°",
            candidates,
            code="ambiguous",
            values={"first_deg": candidates[0], "second_deg": candidates[1]},
        )
    if projections[best] < min_projection:
        raise AttitudeError(
            f"the Earth-rate projection on the XY plane implied by Ψ = {wrap_360(math.degrees(roots[best])):.4f}° is only "
            f"{projections[best]:.4f}·Ω_E = {projections[best] * EARTH_RATE_DPH:.4f} °/h, below the threshold "
            f"{min_projection:g}·Ω_E = {min_projection * EARTH_RATE_DPH:.4f} °/h: εN carries no azimuth",
            code="root_projection_low",
            values={
                "psi_deg": wrap_360(math.degrees(roots[best])),
                "projection": projections[best],
                "threshold": min_projection,
            },
        )
    if (
        measured_projection is not None
        and abs(projections[best] - measured_projection) > PROJECTION_AGREEMENT * measured_projection
    ):
        raise AttitudeError(
            f"Ψ = {wrap_360(math.degrees(roots[best])):.4f}° implies an Earth-rate projection of "
            f"{projections[best]:.4f}·Ω_E, but the ДУС amplitude shows {measured_projection:.4f}·Ω_E: the "
            "inputs are not of one position (check Θ, Φ and the ДУС scale)",
            code="projection_mismatch",
            values={
                "psi_deg": wrap_360(math.degrees(roots[best])),
                "projection": projections[best],
                "measured": measured_projection,
            },
        )
    return Azimuth(wrap_360(math.degrees(roots[best])), gain, projections[best])


def attitude_from(
    a_x_ms2: float,
    a_y_ms2: float,
    eps_n_deg: float,
    lat_deg: float,
    g_ms2: float,
    *,
    measured_projection: float | None = None,
) -> Attitude:
    """The whole of stage 3's computation: accelerations and εN (and, where the series measured it,
    the projection its ДУС amplitude shows) to Ψ, Θ, Φ."""
    tilt = tilt_from_accelerations(a_x_ms2, a_y_ms2, g_ms2)
    azimuth = azimuth_from(tilt.theta_deg, tilt.phi_deg, eps_n_deg, lat_deg, measured_projection=measured_projection)
    return Attitude(azimuth.psi_deg, tilt.theta_deg, tilt.phi_deg, azimuth.gain, azimuth.projection)


@dataclass(frozen=True)
class Sensitivities:
    """dΨ/dx at a solution, in degrees of Ψ per degree of x (the GUM's sensitivity coefficients c_i)."""

    theta: float
    phi: float
    eps_n: float
    lat: float
    axis_tilt_x: float
    """Per degree of tilt of the platform's rotation axis from the device's Z toward its X."""
    axis_tilt_y: float
    """Per degree of tilt of the rotation axis toward the device's Y."""


def _coefficient_partials(theta: float, phi: float, eps: float, lat: float) -> dict[str, tuple[float, float, float]]:
    """∂(A1, B1, C1)/∂x for x = Θ, Φ, εN, φ0, term by term from the seed's printed A1, B1, C1."""
    s_t, c_t = math.sin(theta), math.cos(theta)
    s_f, c_f = math.sin(phi), math.cos(phi)
    s_e, c_e = math.sin(eps), math.cos(eps)
    s_l, c_l = math.sin(lat), math.cos(lat)
    return {
        "theta": (c_l * c_t * s_f * c_e + c_l * s_t * s_e, 0.0, -s_l * c_t * s_e + s_l * s_t * s_f * c_e),
        "phi": (c_l * s_t * c_f * c_e, c_l * s_f * c_e, -s_l * c_t * c_f * c_e),
        "eps_n": (-c_l * s_t * s_f * s_e - c_l * c_t * c_e, c_l * c_f * s_e, -s_l * s_t * c_e + s_l * c_t * s_f * s_e),
        "lat": (-s_l * s_t * s_f * c_e + s_l * c_t * s_e, s_l * c_f * c_e, -c_l * s_t * s_e - c_l * c_t * s_f * c_e),
    }


def earth_rate_body(psi_deg: float, theta_deg: float, phi_deg: float, lat_deg: float) -> tuple[float, float, float]:
    """(ω_X, ω_Y, ω_Z) in units of Ω_E, as docs/conventions.md expands Cᵀ·ω_level."""
    psi, theta, phi, lat = map(math.radians, (psi_deg, theta_deg, phi_deg, lat_deg))
    horizontal, vertical = math.cos(lat), math.sin(lat)
    omega_x = math.cos(theta) * math.cos(psi) * horizontal + math.sin(theta) * vertical
    level_z = math.sin(theta) * math.cos(psi) * horizontal - math.cos(theta) * vertical
    omega_y = -math.cos(phi) * math.sin(psi) * horizontal + math.sin(phi) * level_z
    omega_z = math.sin(phi) * math.sin(psi) * horizontal + math.cos(phi) * level_z
    return omega_x, omega_y, omega_z


def psi_sensitivities(
    psi_deg: float, theta_deg: float, phi_deg: float, eps_n_deg: float, lat_deg: float
) -> Sensitivities:
    """The sensitivity coefficients of Ψ at a solution ``psi_deg`` of the seed's system.

    Implicit differentiation of F = A1·cosΨ + B1·sinΨ + C1 = 0 gives dΨ/dx = −(∂F/∂x)/(∂F/∂Ψ), with
    ∂F/∂Ψ = −A1·sinΨ + B1·cosΨ and ∂F/∂x = ∂A1/∂x·cosΨ + ∂B1/∂x·sinΨ + ∂C1/∂x.

    A tilt (a_X, a_Y) of the platform's rotation axis toward the device's X and Y makes the ДУС sweep
    the plane normal to Z + a_X·X + a_Y·Y, spanned to first order by X − a_X·Z and Y − a_Y·Z; the
    signal's phase there is atan2(ω_Y − a_Y·ω_Z, ω_X − a_X·ω_Z), so the measured εN exceeds the
    true one by δ = ω_Z·(a_X·ω_Y − a_Y·ω_X)/(ω_X² + ω_Y²). The solver takes the measured εN for the
    true one, so dΨ/da = −dΨ/dεN·∂δ/∂a (docs/conventions.md).
    """
    psi, theta, phi, eps, lat = map(math.radians, (psi_deg, theta_deg, phi_deg, eps_n_deg, lat_deg))
    a1, b1, _, _, _, _ = _coefficients(theta, phi, eps, lat)
    slope = -a1 * math.sin(psi) + b1 * math.cos(psi)
    if abs(slope) < 1e-12:
        raise AttitudeError("Ψ is not a simple root here: its sensitivities are unbounded", code="not_simple_root")
    c_psi, s_psi = math.cos(psi), math.sin(psi)
    partials = {
        name: -(d_a1 * c_psi + d_b1 * s_psi + d_c1) / slope
        for name, (d_a1, d_b1, d_c1) in _coefficient_partials(theta, phi, eps, lat).items()
    }
    shift_x, shift_y = axis_tilt_eps_n_shift(psi_deg, theta_deg, phi_deg, lat_deg)
    return Sensitivities(
        theta=partials["theta"],
        phi=partials["phi"],
        eps_n=partials["eps_n"],
        lat=partials["lat"],
        axis_tilt_x=-partials["eps_n"] * shift_x,
        axis_tilt_y=-partials["eps_n"] * shift_y,
    )


def axis_tilt_eps_n_shift(psi_deg: float, theta_deg: float, phi_deg: float, lat_deg: float) -> tuple[float, float]:
    """(∂δ/∂a_X, ∂δ/∂a_Y): how far the measured εN moves per unit tilt of the rotation axis toward X, Y.

    δ = ω_Z·(a_X·ω_Y − a_Y·ω_X)/(ω_X² + ω_Y²) (psi_sensitivities derives it); at level this is
    −tan φ0·(a_X·sin εN − a_Y·cos εN), the worst case α·tan φ0 of docs/accuracy.md.
    """
    omega_x, omega_y, omega_z = earth_rate_body(psi_deg, theta_deg, phi_deg, lat_deg)
    horizontal_sq = omega_x**2 + omega_y**2
    if horizontal_sq < 1e-18:
        raise AttitudeError(
            "the Earth rate has no projection on the XY plane: εN and its shifts are undefined", code="no_xy_projection"
        )
    return omega_z * omega_y / horizontal_sq, -omega_z * omega_x / horizontal_sq


def azimuth_arrays(
    theta_deg: np.ndarray, phi_deg: np.ndarray, eps_n_deg: np.ndarray, lat_deg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The seed's root for arrays of positions: (Ψ in degrees, True where a valid root exists).

    The root is chosen as ``azimuth_from`` chooses it, the one with the larger Earth-rate projection
    along εN; a position is invalid where no real root exists or neither projection is positive. The
    guards of ``azimuth_from`` that judge whether an estimate can be justified (the thresholds, the
    ambiguity, the gain) are not applied: the Monte Carlo propagates the model itself and its caller
    has already refused an estimate that fails them.
    """
    theta, phi, eps, lat = (np.radians(np.asarray(v, dtype=float)) for v in (theta_deg, phi_deg, eps_n_deg, lat_deg))
    a1, b1, c1, a2, b2, c2 = _coefficients(theta, phi, eps, lat, xp=np)
    radius = np.hypot(a1, b1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cosine = -c1 / radius
    solvable = (radius >= 1e-9) & (np.abs(cosine) <= 1.0)
    alpha = np.arctan2(b1, a1)
    spread = np.arccos(np.clip(cosine, -1.0, 1.0))
    plus, minus = alpha + spread, alpha - spread
    along_plus = a2 * np.cos(plus) + b2 * np.sin(plus) + c2
    along_minus = a2 * np.cos(minus) + b2 * np.sin(minus) + c2
    take_plus = along_plus >= along_minus
    psi = np.where(take_plus, plus, minus)
    valid = solvable & (np.where(take_plus, along_plus, along_minus) > 0.0)
    return np.degrees(psi) % 360.0, valid
