"""The named functions a `compute` step may call: the app's maths on named inputs, nothing else.

Each declares its inputs and outputs with units so a procedure is checked before it runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from app.engine import psi_record
from app.maths import attitude, calibration, earth, error_budgets, reference
from app.maths.angles import angle_error_deg, wrap_360
from app.maths.dus_signal import check_dus_signal
from app.maths.uncertainty import Budget
from drivers.texts import Said, render, said, said_significant


class Refused(ValueError):
    """A guard refused the result; ``said``, the reason as the catalogue says it (`drivers.texts.said`)."""

    def __init__(self, what: Said) -> None:
        super().__init__(render(what, "en"))
        self.said = what


@dataclass(frozen=True)
class Function:
    name: str
    run: Callable[..., dict[str, Any]]
    inputs: dict[str, str]
    outputs: dict[str, str]
    optional: frozenset[str] = frozenset()
    together: frozenset[str] = frozenset()
    """Optional inputs given all or none."""
    calibration: dict[str, str] = field(default_factory=dict)
    """Output → the calibration quantity it records for the history (zero, scale)."""
    uncertainty: dict[str, str] = field(default_factory=dict)
    """Output → the output that holds its standard uncertainty."""
    whole: frozenset[str] = frozenset()
    """Inputs that take a step's every field (``series: $eps_n``: the series' u, pairs, …), a mapping."""
    pools: tuple[str, str] | None = None
    """(a whole input, ``condition`` or ``run``): the function also gets, as ``<input>_earlier``, what
    that input's step produced in the earlier iterations of its loop — of the same condition (the loop's
    variables but the repeat) or all of them."""
    numbered: bool = False
    """It also gets, as ``iteration``, the number of its innermost loop's iteration (a Monte Carlo's seed)."""


def _gravity(lat_deg: float, height_m: float = 0.0, model: str = "seed") -> dict[str, Any]:
    return {"g_ms2": earth.gravity_ms2(lat_deg, height_m, model)}  # type: ignore[arg-type]


def _tilt(
    u_x_v: float,
    u_y_v: float,
    scale_x_v_per_ms2: float,
    scale_y_v_per_ms2: float,
    g_ms2: float,
    zero_x_v: float = 0.0,
    zero_y_v: float = 0.0,
) -> dict[str, Any]:
    """The seed's step 1 and 2: a = (U − zero)/K_a, then Θ*, Φ*."""
    a_x, a_y = (u_x_v - zero_x_v) / scale_x_v_per_ms2, (u_y_v - zero_y_v) / scale_y_v_per_ms2
    tilt = attitude.tilt_from_accelerations(a_x, a_y, g_ms2)
    return {"a_x_ms2": a_x, "a_y_ms2": a_y, "theta_deg": tilt.theta_deg, "phi_deg": tilt.phi_deg}


DUS_GUARD = frozenset(
    {"dus_amplitude_v", "dus_scale_dph_per_v", "comparator_hysteresis_v", "dus_noise_v", "dus_signal_multiple"}
)
"""The inputs of the ДУС amplitude guard (docs/conventions.md, «Solving for Ψ»)."""


def _azimuth(
    theta_deg: float,
    phi_deg: float,
    eps_n_deg: float,
    lat_deg: float,
    dus_amplitude_v: float | None = None,
    dus_scale_dph_per_v: float | None = None,
    comparator_hysteresis_v: float | None = None,
    dus_noise_v: float | None = None,
    dus_signal_multiple: float | None = None,
) -> dict[str, Any]:
    """Ψ from Θ, Φ, εN; given the series' ДУС amplitude (with the channel's scale, the comparator's
    hysteresis, the noise and the multiple), the guards first: the signal must stand m·(h + σ) clear,
    and the root's Earth-rate projection must agree with the one the amplitude shows."""
    if dus_amplitude_v is None:
        solved = attitude.azimuth_from(theta_deg, phi_deg, eps_n_deg, lat_deg)
        return {"psi_deg": solved.psi_deg, "gain": solved.gain, "projection": solved.projection}
    assert dus_scale_dph_per_v is not None and comparator_hysteresis_v is not None  # the check: all or none
    assert dus_noise_v is not None and dus_signal_multiple is not None
    signal = check_dus_signal(dus_amplitude_v, comparator_hysteresis_v, dus_noise_v, dus_signal_multiple)
    if not signal.resolved:
        raise Refused(
            said(
                "solver.dus_signal_low",
                amplitude=said_significant(dus_amplitude_v, 4),
                multiple=said_significant(dus_signal_multiple),
                hysteresis=said_significant(comparator_hysteresis_v, 4),
                noise=said_significant(dus_noise_v, 4),
                floor=said_significant(signal.floor_v, 4),
            )
        )
    measured = dus_amplitude_v * abs(dus_scale_dph_per_v) / earth.EARTH_RATE_DPH
    solved = attitude.azimuth_from(theta_deg, phi_deg, eps_n_deg, lat_deg, measured_projection=measured)
    return {
        "psi_deg": solved.psi_deg,
        "gain": solved.gain,
        "projection": solved.projection,
        "measured_projection": measured,
        "signal_ratio": signal.ratio,
    }


def _level_azimuth(eps_n_deg: float) -> dict[str, Any]:
    """OZ vertical: Ψ = 360° − εN (docs/conventions.md)."""
    return {"psi_deg": wrap_360(360.0 - eps_n_deg)}


def _angle_error(computed_deg: float, reference_deg: float) -> dict[str, Any]:
    return {"error_deg": angle_error_deg(computed_deg, reference_deg)}


def _attitude_errors(
    psi_deg: float, theta_deg: float, phi_deg: float, psi_set_deg: float, theta_set_deg: float, phi_set_deg: float
) -> dict[str, Any]:
    return {
        "psi_error_deg": angle_error_deg(psi_deg, psi_set_deg),
        "theta_error_deg": theta_deg - theta_set_deg,
        "phi_error_deg": phi_deg - phi_set_deg,
    }


def _accelerometer(
    u_horizontal_v: float, u_up_v: float, g_ms2: float, u_down_v: float | None = None, reading_u_v: float | None = None
) -> dict[str, Any]:
    cal = calibration.accelerometer_calibration(u_horizontal_v, u_up_v, u_down_v, g_ms2)
    span = 2.0 * g_ms2 if u_down_v is not None else g_ms2
    u_scale = None if reading_u_v is None else math.sqrt(2.0) * reading_u_v / span
    return {
        "zero_v": cal.zero_v,
        "scale_v_per_ms2": cal.scale_v_per_ms2,
        "scale_v_per_g": cal.scale_v_per_g,
        "zero_u_v": reading_u_v,
        "scale_u_v_per_ms2": u_scale,
    }


def _dus(
    u_east_west_v: float,
    u_meridian_v: float,
    lat_deg: float,
    reading_u_v: float | None = None,
    u_zero_at_meridian_v: float | None = None,
) -> dict[str, Any]:
    """``u_zero_at_meridian_v``: the zero in force when the meridian was read, where a trim came
    between (the recorded zero is still the East–West reading)."""
    zero_for_scale = u_east_west_v if u_zero_at_meridian_v is None else u_zero_at_meridian_v
    cal = calibration.dus_calibration(zero_for_scale, u_meridian_v, lat_deg)
    u_scale = (
        None
        if reading_u_v is None
        else (abs(cal.scale_dph_per_v) * math.sqrt(2.0) * reading_u_v / abs(u_meridian_v - zero_for_scale))
    )
    return {
        "zero_v": u_east_west_v,
        "scale_dph_per_v": cal.scale_dph_per_v,
        "zero_u_v": reading_u_v,
        "scale_u_dph_per_v": u_scale,
    }


def _accel_target(
    scale_v_per_ms2: float, g_ms2: float, relative_tolerance: float, trim_tolerance: float | None = None
) -> dict[str, Any]:
    """What the accelerometer must read with its axis up once its scale is trimmed to nominal (within
    ``trim_tolerance``, else ``relative_tolerance``, of the target), and the tolerance of the scale found
    afterwards (``relative_tolerance`` of the nominal)."""
    target = scale_v_per_ms2 * g_ms2
    return {
        "u_up_v": target,
        "tolerance_v": abs(target) * (relative_tolerance if trim_tolerance is None else trim_tolerance),
        "scale_tolerance_v_per_ms2": abs(scale_v_per_ms2) * relative_tolerance,
    }


def _dus_target(
    lat_deg: float,
    scale_dph_per_v: float,
    relative_tolerance: float,
    trim_tolerance: float | None = None,
    zero_v: float = 0.0,
) -> dict[str, Any]:
    """What the ДУС channel must read in the meridian once its scale is trimmed: its zero (as read east
    or west) plus Ω_E·cos φ0 / K, within ``trim_tolerance``, else ``relative_tolerance``, of the signal;
    and the tolerance of the scale found afterwards (``relative_tolerance`` of the nominal). The zero
    counts: at 0.85 V of signal, 1 mV left by the zero trim is 0.12 % of the scale."""
    signal_v = earth.horizontal_earth_rate_dph(lat_deg) / scale_dph_per_v
    return {
        "u_meridian_v": zero_v + signal_v,
        "tolerance_v": abs(signal_v) * (relative_tolerance if trim_tolerance is None else trim_tolerance),
        "scale_tolerance_dph_per_v": abs(scale_dph_per_v) * relative_tolerance,
    }


def _dus_head_settings(x_azimuth_deg: float, platform_deg: float, head_deg: float) -> dict[str, Any]:
    """The dividing head's readings that put each ДУС channel's axis East–West (to the East) and then in
    the meridian (to the North), from the device's azimuth at the sighting and the head's reading then
    (`app.maths.reference.head_setting_deg`)."""
    return {
        f"dus_{channel}_{target}_deg": reference.head_setting_deg(
            x_azimuth_deg, platform_deg, head_deg, channel, azimuth_deg
        )
        for channel in reference.DUS_CHANNEL_AXIS_DEG
        for target, azimuth_deg in (("east", reference.EAST_DEG), ("north", reference.NORTH_DEG))
    }


def _budget_figures(budget: Budget | None, angle: str = "") -> dict[str, Any]:
    """A budget's u, k, ν_eff and U as a check takes them (``standard_uncertainty:``,
    ``coverage_factor:``); None (not known) where there is no budget, ν_eff None where infinite."""
    prefix = f"{angle}_" if angle else ""
    if budget is None:
        return {f"{prefix}u_deg": None, f"{prefix}k": None, f"{prefix}nu_eff": None, f"{prefix}expanded_u_deg": None}
    return {
        f"{prefix}u_deg": budget.combined_u,
        f"{prefix}k": budget.k,
        f"{prefix}nu_eff": budget.dof_eff if math.isfinite(budget.dof_eff) else None,
        f"{prefix}expanded_u_deg": budget.expanded_u,
    }


def _stage2_error_budget(
    series: Mapping[str, Any], uncertainty: Mapping[str, Any], series_earlier: list[Mapping[str, Any]]
) -> dict[str, Any]:
    """The budget of a stage-2 series' azimuth error as its protocol prints it
    (`error_budgets.stage2_error_budget`), the εN noise pooled over the series of its condition so far."""
    figures = error_budgets.SeriesFigures.of(series)
    pooled = error_budgets.pooled_noise([*map(error_budgets.SeriesFigures.of, series_earlier), figures])
    budget = error_budgets.stage2_error_budget(error_budgets.station_inputs(uncertainty), figures, pooled)
    basis = next((row.name for row in budget.rows if row.name in error_budgets.EPS_N_BASES), None) if budget else None
    return {**_budget_figures(budget), "eps_n_basis": basis}


def _stage3_error_budgets(
    series: Mapping[str, Any],
    uncertainty: Mapping[str, Any],
    series_earlier: list[Mapping[str, Any]],
    u_x: Mapping[str, Any],
    u_y: Mapping[str, Any],
    theta_deg: float,
    phi_deg: float,
    lat_deg: float,
    g_ms2: float,
    scale_x_v_per_ms2: float,
    scale_y_v_per_ms2: float,
    zero_x_v: float = 0.0,
    zero_y_v: float = 0.0,
    axis_tilt_deg: float | None = None,
    iteration: int = 1,
) -> dict[str, Any]:
    """The budgets of a stage-3 position's errors of Ψ, Θ and Φ as its protocol prints them
    (`error_budgets.position_budgets`), the εN noise pooled over the run's series so far. Ψ's U is the
    one the protocol reports: the GUM's where the Monte Carlo (seeded with the position's number, as
    the protocol seeds it) validates it, else the Monte Carlo's (``psi_method``); its u is then U/k. The
    Monte Carlo's figures are stored with it for the protocol (`psi_record`)."""

    def reading(fields: Mapping[str, Any]) -> error_budgets.Reading:
        n = fields.get("n")
        return error_budgets.Reading(float(fields[""]), fields.get("std"), int(n) if n else 1)

    figures = error_budgets.SeriesFigures.of(series)
    found = error_budgets.position_budgets(
        error_budgets.station_inputs(uncertainty),
        x=reading(u_x),
        y=reading(u_y),
        calibration_x=error_budgets.accelerometer(uncertainty, "x", zero_x_v, scale_x_v_per_ms2),
        calibration_y=error_budgets.accelerometer(uncertainty, "y", zero_y_v, scale_y_v_per_ms2),
        g_ms2=g_ms2,
        theta_deg=theta_deg,
        phi_deg=phi_deg,
        eps_n_deg=float(series[""]),
        lat_deg=lat_deg,
        lat_half_width_deg=uncertainty.get("latitude_half_width_deg"),
        axis_tilt_deg=axis_tilt_deg,
        series=figures,
        pooled=error_budgets.pooled_noise([*map(error_budgets.SeriesFigures.of, series_earlier), figures]),
    )
    psi = error_budgets.psi_evaluation(found.psi_inputs, error_budgets.PSI_SEED + iteration)
    return {
        **_budget_figures(psi.budget if psi is not None else None, "psi"),
        **(psi_record.figures(psi) if psi is not None else {}),
        **_budget_figures(found.theta, "theta"),
        **_budget_figures(found.phi, "phi"),
    }


def _figures(prefix: str = "") -> dict[str, str]:
    return {f"{prefix}u_deg": "deg", f"{prefix}k": "", f"{prefix}nu_eff": "", f"{prefix}expanded_u_deg": "deg"}


FUNCTIONS: dict[str, Function] = {
    f.name: f
    for f in (
        Function(
            "accel_target",
            _accel_target,
            {"scale_v_per_ms2": "V/(m/s²)", "g_ms2": "m/s²", "relative_tolerance": "", "trim_tolerance": ""},
            {"u_up_v": "V", "tolerance_v": "V", "scale_tolerance_v_per_ms2": "V/(m/s²)"},
            frozenset({"trim_tolerance"}),
        ),
        Function(
            "dus_target",
            _dus_target,
            {
                "lat_deg": "deg",
                "scale_dph_per_v": "(°/h)/V",
                "relative_tolerance": "",
                "trim_tolerance": "",
                "zero_v": "V",
            },
            {"u_meridian_v": "V", "tolerance_v": "V", "scale_tolerance_dph_per_v": "(°/h)/V"},
            frozenset({"trim_tolerance", "zero_v"}),
        ),
        Function(
            "dus_head_settings",
            _dus_head_settings,
            {"x_azimuth_deg": "deg", "platform_deg": "deg", "head_deg": "deg"},
            {
                "dus_x_east_deg": "deg",
                "dus_x_north_deg": "deg",
                "dus_y_east_deg": "deg",
                "dus_y_north_deg": "deg",
            },
        ),
        Function(
            "gravity",
            _gravity,
            {"lat_deg": "deg", "height_m": "m", "model": ""},
            {"g_ms2": "m/s²"},
            frozenset({"height_m", "model"}),
        ),
        Function(
            "tilt",
            _tilt,
            {
                "u_x_v": "V",
                "u_y_v": "V",
                "scale_x_v_per_ms2": "V/(m/s²)",
                "scale_y_v_per_ms2": "V/(m/s²)",
                "g_ms2": "m/s²",
                "zero_x_v": "V",
                "zero_y_v": "V",
            },
            {"a_x_ms2": "m/s²", "a_y_ms2": "m/s²", "theta_deg": "deg", "phi_deg": "deg"},
            frozenset({"zero_x_v", "zero_y_v"}),
        ),
        Function(
            "azimuth",
            _azimuth,
            {
                "theta_deg": "deg",
                "phi_deg": "deg",
                "eps_n_deg": "deg",
                "lat_deg": "deg",
                "dus_amplitude_v": "V",
                "dus_scale_dph_per_v": "(°/h)/V",
                "comparator_hysteresis_v": "V",
                "dus_noise_v": "V",
                "dus_signal_multiple": "",
            },
            {"psi_deg": "deg", "gain": "", "projection": "", "measured_projection": "", "signal_ratio": ""},
            DUS_GUARD,
            together=DUS_GUARD,
        ),
        Function(
            "stage2_error_budget",
            _stage2_error_budget,
            {"series": "", "uncertainty": ""},
            {**_figures(), "eps_n_basis": ""},
            whole=frozenset({"series", "uncertainty"}),
            pools=("series", "condition"),
        ),
        Function(
            "stage3_error_budgets",
            _stage3_error_budgets,
            {
                "series": "",
                "uncertainty": "",
                "u_x": "V",
                "u_y": "V",
                "theta_deg": "deg",
                "phi_deg": "deg",
                "lat_deg": "deg",
                "g_ms2": "m/s²",
                "scale_x_v_per_ms2": "V/(m/s²)",
                "scale_y_v_per_ms2": "V/(m/s²)",
                "zero_x_v": "V",
                "zero_y_v": "V",
                "axis_tilt_deg": "deg",
            },
            {**_figures("psi_"), **psi_record.UNITS, **_figures("theta_"), **_figures("phi_")},
            frozenset({"zero_x_v", "zero_y_v", "axis_tilt_deg"}),
            whole=frozenset({"series", "uncertainty", "u_x", "u_y"}),
            pools=("series", "run"),
            numbered=True,
        ),
        Function("level_azimuth", _level_azimuth, {"eps_n_deg": "deg"}, {"psi_deg": "deg"}),
        Function("angle_error", _angle_error, {"computed_deg": "deg", "reference_deg": "deg"}, {"error_deg": "deg"}),
        Function(
            "attitude_errors",
            _attitude_errors,
            {
                "psi_deg": "deg",
                "theta_deg": "deg",
                "phi_deg": "deg",
                "psi_set_deg": "deg",
                "theta_set_deg": "deg",
                "phi_set_deg": "deg",
            },
            {"psi_error_deg": "deg", "theta_error_deg": "deg", "phi_error_deg": "deg"},
        ),
        Function(
            "accelerometer_calibration",
            _accelerometer,
            {"u_horizontal_v": "V", "u_up_v": "V", "g_ms2": "m/s²", "u_down_v": "V", "reading_u_v": "V"},
            {
                "zero_v": "V",
                "scale_v_per_ms2": "V/(m/s²)",
                "scale_v_per_g": "V/g",
                "zero_u_v": "V",
                "scale_u_v_per_ms2": "V/(m/s²)",
            },
            frozenset({"u_down_v", "reading_u_v"}),
            calibration={"zero_v": "zero", "scale_v_per_ms2": "scale"},
            uncertainty={"zero_v": "zero_u_v", "scale_v_per_ms2": "scale_u_v_per_ms2"},
        ),
        Function(
            "dus_calibration",
            _dus,
            {
                "u_east_west_v": "V",
                "u_meridian_v": "V",
                "lat_deg": "deg",
                "reading_u_v": "V",
                "u_zero_at_meridian_v": "V",
            },
            {"zero_v": "V", "scale_dph_per_v": "(°/h)/V", "zero_u_v": "V", "scale_u_dph_per_v": "(°/h)/V"},
            frozenset({"reading_u_v", "u_zero_at_meridian_v"}),
            calibration={"zero_v": "zero", "scale_dph_per_v": "scale"},
            uncertainty={"zero_v": "zero_u_v", "scale_dph_per_v": "scale_u_dph_per_v"},
        ),
    )
}
