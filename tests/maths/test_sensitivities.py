"""dΨ/dΘ, dΦ, dεN, dφ0 and the rotation-axis tilt: implicit differentiation against finite differences
of the solver and against an independent forward model of a tilted platform."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from support import forward

from app.maths.angles import wrap_180
from app.maths.attitude import (
    AttitudeError,
    azimuth_arrays,
    azimuth_from,
    earth_rate_body,
    psi_sensitivities,
)

positions = {
    "psi": st.floats(0.0, 360.0, exclude_max=True),
    "theta": st.floats(-20.0, 20.0),
    "phi": st.floats(-20.0, 20.0),
    "lat": st.floats(-60.0, 60.0),
}


def _solve(theta: float, phi: float, eps: float, lat: float) -> float:
    return azimuth_from(theta, phi, eps, lat).psi_deg


@settings(max_examples=200, deadline=None)
@given(**positions)
def test_sensitivities_match_central_differences_of_the_solver(
    psi: float, theta: float, phi: float, lat: float
) -> None:
    eps = forward.eps_n_deg(psi, theta, phi, lat)
    solved = azimuth_from(theta, phi, eps, lat)
    c = psi_sensitivities(solved.psi_deg, theta, phi, eps, lat)
    h = 1e-4
    args = {"theta": theta, "phi": phi, "eps": eps, "lat": lat}
    for name, key in (("theta", "theta"), ("phi", "phi"), ("eps_n", "eps"), ("lat", "lat")):
        up, down = dict(args), dict(args)
        up[key] += h
        down[key] -= h
        difference = wrap_180(_solve(**up) - _solve(**down)) / (2.0 * h)
        assert getattr(c, name) == pytest.approx(difference, rel=1e-5, abs=1e-6), name
    assert abs(c.eps_n) == pytest.approx(solved.gain, rel=1e-9)


def test_at_level_the_tilts_enter_through_tan_latitude() -> None:
    # Θ = Φ = 0: Ψ = −εN, dΨ/dΘ = −tanφ0·sin εN, dΨ/dΦ = −tanφ0·cos εN, dΨ/dφ0 = 0, dΨ/dεN = −1,
    # and the rotation-axis tilt moves εN by −tanφ0·(a_X·sin εN − a_Y·cos εN)
    lat, eps = 55.75, 30.0
    tan_lat, s, co = math.tan(math.radians(lat)), math.sin(math.radians(eps)), math.cos(math.radians(eps))
    c = psi_sensitivities(330.0, 0.0, 0.0, eps, lat)
    assert (c.theta, c.phi) == pytest.approx((-tan_lat * s, -tan_lat * co), abs=1e-12)
    assert (c.eps_n, c.lat) == pytest.approx((-1.0, 0.0), abs=1e-12)
    assert (c.axis_tilt_x, c.axis_tilt_y) == pytest.approx((-tan_lat * s, tan_lat * co), abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(**positions, direction=st.floats(0.0, 360.0))
def test_the_axis_tilt_sensitivity_against_a_tilted_platform(
    psi: float, theta: float, phi: float, lat: float, direction: float
) -> None:
    tilt = math.radians(0.01)
    a_x, a_y = tilt * math.cos(math.radians(direction)), tilt * math.sin(math.radians(direction))
    true_eps = forward.eps_n_deg(psi, theta, phi, lat)
    seen_eps = forward.tilted_platform_eps_n_deg(psi, theta, phi, lat, a_x, a_y)
    solved = azimuth_from(theta, phi, seen_eps, lat).psi_deg
    c = psi_sensitivities(psi, theta, phi, true_eps, lat)
    # Ψ_true = Ψ_solved + c_x·a_X + c_y·a_Y to first order in the tilt (a in degrees here)
    predicted = c.axis_tilt_x * math.degrees(a_x) + c.axis_tilt_y * math.degrees(a_y)
    assert wrap_180(psi - solved) == pytest.approx(predicted, abs=2e-6 + 1e-3 * abs(predicted))


def test_earth_rate_body_matches_the_matrices() -> None:
    rng = np.random.default_rng(5)
    for psi, theta, phi, lat in zip(*(rng.uniform(-90, 360, 20) for _ in range(3)), rng.uniform(-89, 89, 20)):
        assert earth_rate_body(psi, theta, phi, lat) == pytest.approx(
            tuple(forward.earth_rate_body(psi, theta, phi, lat)), abs=1e-14
        )


def test_a_double_root_has_no_sensitivity() -> None:
    # at the tangency of the two roots ∂F/∂Ψ vanishes
    with pytest.raises(AttitudeError, match="simple root"):
        psi_sensitivities(90.0, 0.0, 0.0, 0.0, 0.0)


@settings(max_examples=100, deadline=None)
@given(**positions)
def test_the_array_solver_picks_the_scalar_solvers_root(psi: float, theta: float, phi: float, lat: float) -> None:
    eps = forward.eps_n_deg(psi, theta, phi, lat)
    try:
        expected = azimuth_from(theta, phi, eps, lat).psi_deg
    except AttitudeError:
        assume(False)
    solved, valid = azimuth_arrays(np.array([theta]), np.array([phi]), np.array([eps]), np.array([lat]))
    assert bool(valid[0]) and abs(wrap_180(float(solved[0]) - expected)) < 1e-9


def test_the_array_solver_marks_positions_without_a_root() -> None:
    # Θ = 35° at 60° N, εN = 90°: |C1/R| = sin φ0·sin Θ/(cos φ0·cos Θ) = 1.21 > 1, no real root
    with pytest.raises(AttitudeError, match="no azimuth"):
        azimuth_from(35.0, 0.0, 90.0, 60.0)
    solved, valid = azimuth_arrays(np.array([35.0, 0.0]), np.array([0.0, 0.0]), np.array([90.0, 30.0]), 60.0)
    assert list(valid) == [False, True]
    assert float(solved[1]) == pytest.approx(330.0)
