"""Ψ, Θ, Φ: the seed's formulas against an independent forward model and the shared vectors."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from support import forward

from app.maths.angles import wrap_180
from app.maths.attitude import (
    MAX_GAIN,
    MIN_PROJECTION,
    PROJECTION_AGREEMENT,
    AttitudeError,
    ReadingError,
    attitude_from,
    azimuth_from,
    tilt_from_accelerations,
)

VECTORS = Path(__file__).resolve().parents[3] / "shared" / "vectors"
G = 9.81


def _inputs(psi: float, theta: float, phi: float, lat: float) -> tuple[float, float, float]:
    a_x, a_y = forward.accelerations(theta, phi, G, psi)
    return a_x, a_y, forward.eps_n_deg(psi, theta, phi, lat)


def _seen_projection(psi: float, theta: float, phi: float, lat: float) -> float:
    """|ω_XY|/Ω_E at the true position: what the series' ДУС amplitude (times its scale) shows."""
    omega = forward.earth_rate_body(psi, theta, phi, lat)
    return float(math.hypot(omega[0], omega[1]))


def _same_azimuth(a: float, b: float, tol: float = 1e-6) -> bool:
    return abs(wrap_180(a - b)) < tol


stand_range = {
    "psi": st.floats(0.0, 360.0, exclude_max=True),
    "theta": st.floats(-40.0, 40.0),
    "phi": st.floats(-50.0, 50.0),
    "lat": st.floats(-70.0, 70.0),
}


@settings(max_examples=400, deadline=None)
@given(**stand_range)
@example(psi=0.0, theta=27.0, phi=0.0, lat=-64.0)
def test_round_trip_over_the_stand_range(psi: float, theta: float, phi: float, lat: float) -> None:
    """Solved wherever the forward model says the answer is unique and well-conditioned; refused,
    naming both roots, wherever both roots satisfy the inequality; either in the margins between.
    The solver is given the projection the series' ДУС amplitude shows, as stage 3 gives it: without
    it a true root of tiny projection cannot be told from the other (Ψ = 0°, Θ = 27°, Φ = 0° at
    φ0 = −64°: 0.017·Ω_E against the other root's 0.9·Ω_E)."""
    a_x, a_y, eps = _inputs(psi, theta, phi, lat)
    roots = forward.azimuth_roots(theta, phi, eps, lat)
    true_root = [r for r in roots if _same_azimuth(r[0], psi, 1e-5)]
    assert true_root, "the oracle must find the true azimuth among the roots"
    _, _, true_gain = true_root[0]
    others = [r for r in roots if not _same_azimuth(r[0], psi, 1e-5)]
    clearly_valid_other = [r for r in others if r[1] > MIN_PROJECTION * 1.05 and r[2] < MAX_GAIN * 0.95]
    clearly_unique = (
        all(r[1] < MIN_PROJECTION * 0.95 for r in others)
        and true_gain < MAX_GAIN * 0.95
        and true_root[0][1] > MIN_PROJECTION * 1.05
    )
    try:
        result = attitude_from(a_x, a_y, eps, lat, G, measured_projection=_seen_projection(psi, theta, phi, lat))
    except AttitudeError as error:
        assert not clearly_unique, f"refused a unique, well-conditioned case: {error}"
        if error.candidates_deg:
            assert any(_same_azimuth(c, psi, 1e-5) for c in error.candidates_deg)
            assert "ambiguous" in str(error)
        return
    assert not clearly_valid_other or true_gain >= MAX_GAIN * 0.95, f"solved an ambiguous case silently: roots {roots}"
    assert _same_azimuth(result.psi_deg, psi, 1e-6)
    assert result.theta_deg == pytest.approx(theta, abs=1e-9)
    assert result.phi_deg == pytest.approx(phi, abs=1e-9)
    assert 0.0 <= result.psi_deg < 360.0


def test_a_true_root_of_tiny_projection_is_refused_by_the_amplitude_not_mistaken() -> None:
    """The case hypothesis found: the true position sees 0.017·Ω_E, the other root would see 0.9·Ω_E.
    The equations alone give the other root, 180° off; the amplitude the series saw refuses it."""
    psi, theta, phi, lat = 0.0, 27.0, 0.0, -64.0
    a_x, a_y, eps = _inputs(psi, theta, phi, lat)
    seen = _seen_projection(psi, theta, phi, lat)
    assert seen == pytest.approx(0.0167, abs=1e-3)
    blind = attitude_from(a_x, a_y, eps, lat, G)
    assert _same_azimuth(blind.psi_deg, 180.0, 1e-6), "what the equations alone give"
    with pytest.raises(AttitudeError, match=r"ДУС amplitude shows .* only 0\.01\d\d·Ω_E .* below the threshold"):
        attitude_from(a_x, a_y, eps, lat, G, measured_projection=seen)


def test_the_measured_projection_at_the_threshold_both_ways() -> None:
    """At level the projection is cos φ0: at φ0 = arccos(0.05) it sits on the threshold. Exactly at it
    the solution stands; a hair below, the amplitude refuses it."""
    lat = math.degrees(math.acos(MIN_PROJECTION))
    eps = forward.eps_n_deg(30.0, 0.0, 0.0, lat)
    at = azimuth_from(0.0, 0.0, eps, lat, measured_projection=MIN_PROJECTION)
    assert _same_azimuth(at.psi_deg, 30.0, 1e-9)
    with pytest.raises(AttitudeError, match="ДУС amplitude shows"):
        azimuth_from(0.0, 0.0, eps, lat, measured_projection=MIN_PROJECTION * (1 - 1e-9))


def test_a_projection_the_root_disagrees_with_is_refused_at_the_stated_agreement() -> None:
    """At level, φ0 = 55.75°: the root's projection is cos φ0 = 0.5628. The amplitude may differ from it
    by PROJECTION_AGREEMENT of itself and no more."""
    lat = 55.75
    eps = forward.eps_n_deg(100.0, 0.0, 0.0, lat)
    true = math.cos(math.radians(lat))
    within = true / (1.0 + PROJECTION_AGREEMENT) * (1 + 1e-9)
    assert _same_azimuth(azimuth_from(0.0, 0.0, eps, lat, measured_projection=within).psi_deg, 100.0, 1e-9)
    beyond = true / (1.0 + PROJECTION_AGREEMENT) * (1 - 1e-6)
    with pytest.raises(AttitudeError, match="implies an Earth-rate projection of 0.5628·Ω_E, but the ДУС amplitude"):
        azimuth_from(0.0, 0.0, eps, lat, measured_projection=beyond)
    with pytest.raises(ValueError, match="must be a finite number"):
        azimuth_from(0.0, 0.0, eps, lat, measured_projection=-0.1)


@settings(max_examples=300, deadline=None)
@given(
    psi=st.floats(0.0, 360.0, exclude_max=True),
    theta=st.floats(-20.0, 20.0),
    phi=st.floats(-20.0, 20.0),
    lat=st.floats(-55.0, 55.0),
)
def test_within_the_methods_limits_every_position_solves(psi: float, theta: float, phi: float, lat: float) -> None:
    result = attitude_from(*_inputs(psi, theta, phi, lat), lat, G)
    assert _same_azimuth(result.psi_deg, psi)


def test_ambiguous_refusals_name_two_true_roots() -> None:
    """About 4 % of random stand positions within ±40° at |φ0| ≤ 55° are ambiguous; each refusal
    names two azimuths that both satisfy the system, one of them the true one."""
    rng = np.random.default_rng(20261213)
    trials, ambiguous = 2000, 0
    for psi, theta, phi, lat in zip(
        rng.uniform(0, 360, trials),
        rng.uniform(-40, 40, trials),
        rng.uniform(-40, 40, trials),
        rng.uniform(-55, 55, trials),
    ):
        a_x, a_y, eps = _inputs(psi, theta, phi, lat)
        try:
            attitude_from(a_x, a_y, eps, lat, G)
        except AttitudeError as error:
            if not error.candidates_deg:
                continue
            ambiguous += 1
            assert any(_same_azimuth(c, psi, 1e-5) for c in error.candidates_deg)
            roots = forward.azimuth_roots(theta, phi, eps, lat)
            for candidate in error.candidates_deg:
                match = [r for r in roots if _same_azimuth(r[0], candidate, 1e-5)]
                assert match and match[0][1] > 0.0, f"candidate {candidate} does not satisfy the system"
    assert 0.02 < ambiguous / trials < 0.07


def test_level_device_gives_psi_equal_to_minus_eps_n() -> None:
    for eps in (0.0, 10.0, 90.0, 200.5, 359.0):
        assert _same_azimuth(azimuth_from(0.0, 0.0, eps, 55.75).psi_deg, (360.0 - eps) % 360.0)


def test_shared_vectors_attitude() -> None:
    path = VECTORS / "attitude.csv"
    if not path.exists():
        pytest.skip(f"{path} is not beside this checkout")
    rows = list(csv.DictReader(path.open()))
    assert rows
    for row in rows:
        result = attitude_from(
            float(row["a_x"]), float(row["a_y"]), float(row["eps_n_deg"]), float(row["lat_deg"]), float(row["g"])
        )
        assert _same_azimuth(result.psi_deg, float(row["psi_deg"]), 1e-5)
        assert result.theta_deg == pytest.approx(float(row["theta_deg"]), abs=1e-5)
        assert result.phi_deg == pytest.approx(float(row["phi_deg"]), abs=1e-5)


def test_shared_vectors_ambiguous() -> None:
    path = VECTORS / "attitude_ambiguous.csv"
    if not path.exists():
        pytest.skip(f"{path} is not beside this checkout")
    for row in csv.DictReader(path.open()):
        with pytest.raises(AttitudeError) as refused:
            attitude_from(
                float(row["a_x"]), float(row["a_y"]), float(row["eps_n_deg"]), float(row["lat_deg"]), float(row["g"])
            )
        expected = sorted(float(row[k]) for k in ("candidate1_deg", "candidate2_deg"))
        assert refused.value.candidates_deg == pytest.approx(expected, abs=1e-6)


def test_tilt_quadrants_follow_the_sign_of_the_reading() -> None:
    a_x, a_y = forward.accelerations(12.0, -7.0, G)
    tilt = tilt_from_accelerations(a_x, a_y, G)
    assert tilt.theta_deg == pytest.approx(12.0) and tilt.phi_deg == pytest.approx(-7.0)
    tilt = tilt_from_accelerations(-a_x, -a_y, G)
    assert tilt.theta_deg == pytest.approx(-12.0) and tilt.phi_deg == pytest.approx(7.0)


@pytest.mark.parametrize(
    "a_x, a_y, field", [(9.81, 0.0, "a_x"), (-10.0, 0.0, "a_x"), (7.0, 7.0, "a_y"), (math.nan, 0.0, "a_x")]
)
def test_readings_beyond_g_are_refused_naming_the_field(a_x: float, a_y: float, field: str) -> None:
    with pytest.raises(ReadingError) as refused:
        tilt_from_accelerations(a_x, a_y, G)
    assert refused.value.field == field


def test_vanishing_projection_is_refused() -> None:
    """Near the pole the Earth rate is almost along Z: its XY projection carries no direction."""
    with pytest.raises(AttitudeError, match="projection|degenerates"):
        azimuth_from(0.0, 0.0, 30.0, 89.5)


def test_pole_and_inconsistent_inputs_are_refused() -> None:
    with pytest.raises(AttitudeError):
        azimuth_from(0.0, 0.0, 30.0, 90.0)
    # Tilted 30° about Y at 60° N: εN near ±90° needs a projection no azimuth can give.
    with pytest.raises(AttitudeError, match="no azimuth|ill-conditioned"):
        azimuth_from(30.0, 0.0, 90.0, 60.0)
    with pytest.raises(ValueError, match="latitude"):
        azimuth_from(0.0, 0.0, 30.0, 91.0)


def _latitude_at_projection(psi: float, theta: float, phi: float, projection: float) -> float:
    """The latitude where the true attitude's Earth-rate projection on XY is exactly ``projection``·Ω_E
    (bisection on the forward model: the projection falls as the latitude rises toward the pole)."""
    low, high = 0.0, 89.999
    for _ in range(80):
        middle = (low + high) / 2.0
        omega = forward.earth_rate_body(psi, theta, phi, middle)
        low, high = (middle, high) if math.hypot(omega[0], omega[1]) > projection else (low, middle)
    return (low + high) / 2.0


@pytest.mark.parametrize(
    "psi, theta, phi", [(330.0, 0.0, 0.0), (180.0, 10.0, 0.0), (0.0, -10.0, 0.0), (270.0, 0.0, 10.0), (180.0, 5.0, 0.0)]
)
@pytest.mark.parametrize("threshold", [MIN_PROJECTION, 0.2])
def test_the_projection_threshold_edge_both_ways(psi: float, theta: float, phi: float, threshold: float) -> None:
    """Just above the threshold the root is returned; just below it is refused with the figures.

    The positions are those whose projection does fall to the threshold on the way to the pole, tilted
    so that the latitude it takes differs from the level case's arccos(threshold)."""
    for margin, accepted in ((1.001, True), (0.999, False)):
        lat = _latitude_at_projection(psi, theta, phi, threshold * margin)
        eps = forward.eps_n_deg(psi, theta, phi, lat)
        if accepted:
            solved = azimuth_from(theta, phi, eps, lat, min_projection=threshold)
            assert _same_azimuth(solved.psi_deg, psi, 1e-6)
            assert solved.projection == pytest.approx(threshold * margin, rel=1e-6)
        else:
            with pytest.raises(AttitudeError, match="projection") as refused:
                azimuth_from(theta, phi, eps, lat, min_projection=threshold)
            message = str(refused.value)
            assert f"{threshold * margin:.4f}·Ω_E" in message and "°/h" in message and f"{threshold:g}·Ω_E" in message


def test_a_stated_threshold_refuses_what_the_default_accepts() -> None:
    # at 75° N, level: the projection is cos 75° = 0.259·Ω_E
    assert azimuth_from(0.0, 0.0, 30.0, 75.0).projection == pytest.approx(math.cos(math.radians(75.0)))
    with pytest.raises(AttitudeError, match="below the threshold 0.3"):
        azimuth_from(0.0, 0.0, 30.0, 75.0, min_projection=0.3)
    for bad in (0.0, 1.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="projection threshold"):
            azimuth_from(0.0, 0.0, 30.0, 55.0, min_projection=bad)
