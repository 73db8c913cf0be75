"""Stage 2's error over the dividing head's azimuths: the part that stays and the part that turns, on
constructed cases, and a rotation-axis tilt recovered from errors an independent tilted platform gives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import forward

from app.maths.angles import wrap_180
from app.maths.azimuth_separation import separate
from app.maths.uncertainty import coverage_factor

FOUR = (30.0, 120.0, 210.0, 300.0)


def harmonic(azimuths: tuple[float, ...], c: float, a: float, b: float) -> list[float]:
    return [c + a * math.cos(math.radians(p)) + b * math.sin(math.radians(p)) for p in azimuths]


def test_four_azimuths_90_degrees_apart_give_the_constant_as_the_mean_and_the_turning_part() -> None:
    errors = harmonic(FOUR, c=-0.3, a=0.02, b=-0.05)
    result = separate(FOUR, errors, [0.01] * 4)
    assert result.separated
    assert result.constant is not None and result.cos_part is not None and result.sin_part is not None
    assert result.constant.value_deg == pytest.approx(-0.3, abs=1e-12)
    assert result.mean.value_deg == pytest.approx(-0.3, abs=1e-12)
    assert (result.cos_part.value_deg, result.sin_part.value_deg) == pytest.approx((0.02, -0.05), abs=1e-12)
    assert result.amplitude_deg == pytest.approx(math.hypot(0.02, 0.05))
    assert result.peak_azimuth_deg == pytest.approx(math.degrees(math.atan2(-0.05, 0.02)) % 360.0)
    assert max(abs(r) for r in result.residuals_deg) < 1e-12
    # the plain Fourier coefficients: u(c) = u/√N, u(a) = u(b) = u·√(2/N)
    assert result.constant.u_deg == pytest.approx(0.01 / 2)
    assert result.cos_part.u_deg == pytest.approx(0.01 / math.sqrt(2))
    assert result.turning_deg(FOUR[0]) == pytest.approx(errors[0] + 0.3)


def test_unequal_azimuths_separate_a_constant_the_mean_does_not_show() -> None:
    azimuths = (10.0, 100.0, 130.0, 160.0)
    errors = harmonic(azimuths, c=0.1, a=0.0, b=0.2)
    result = separate(azimuths, errors, [0.02, 0.01, 0.01, 0.03])
    assert result.constant is not None and result.sin_part is not None
    assert result.constant.value_deg == pytest.approx(0.1, abs=1e-12)
    assert result.sin_part.value_deg == pytest.approx(0.2, abs=1e-12)
    assert abs(result.mean.value_deg - 0.1) > 0.1, "the turning part leaks into the mean of unequal azimuths"


def test_three_azimuths_fit_exactly_and_fewer_give_the_mean_only() -> None:
    exact = separate((0.0, 120.0, 240.0), harmonic((0.0, 120.0, 240.0), 0.05, -0.01, 0.03), [0.01] * 3)
    assert exact.constant is not None and exact.constant.value_deg == pytest.approx(0.05)
    for azimuths in ((0.0,), (0.0, 180.0), (0.0, 90.0, 90.4)):
        only = separate(azimuths, [0.1] * len(azimuths), [0.01] * len(azimuths))
        assert not only.separated and only.amplitude_deg is None and only.axis_tilt(55.0) is None
        assert only.mean.value_deg == pytest.approx(0.1)
        assert only.mean.u_deg == pytest.approx(0.01 / math.sqrt(len(azimuths)))


def test_degrees_of_freedom_follow_welch_satterthwaite_over_the_combination() -> None:
    result = separate((0.0, 90.0, 180.0, 270.0), [0.0] * 4, [0.01] * 4, [3.0] * 4)
    assert result.constant is not None and result.cos_part is not None
    # equal weights of 1/4: ν_eff = (4·(u/4)²)² / (4·(u/4)⁴/3) = 12
    assert result.constant.dof == pytest.approx(12.0)
    assert result.constant.k == pytest.approx(coverage_factor(12.0))
    # at 0°, 90°, 180°, 270°: a = ½(e1 − e3), two terms of u/2, ν_eff = 6
    assert result.cos_part.dof == pytest.approx(6.0)
    assert result.cos_part.expanded_u_deg == pytest.approx(coverage_factor(6.0) * 0.01 / math.sqrt(2))
    assert math.isinf(separate(FOUR, [0.0] * 4, [0.01] * 4).constant.dof)  # type: ignore[union-attr]


@pytest.mark.parametrize("latitude", [55.75, -33.0, 70.0])
@pytest.mark.parametrize("tilt_deg, direction_deg", [(0.1, 0.0), (0.2, 135.0), (0.05, 250.0)])
def test_a_rotation_axis_tilt_is_recovered_from_the_part_that_turns(
    latitude: float, tilt_deg: float, direction_deg: float
) -> None:
    """The errors a tilted platform gives (the independent forward model: εN as the ДУС sweeping the
    plane normal to the tilted axis sees it, Ψ = 360° − εN), plus a constant bias, at four azimuths."""
    tilt = math.radians(tilt_deg)
    a_x, a_y = tilt * math.cos(math.radians(direction_deg)), tilt * math.sin(math.radians(direction_deg))
    bias = -0.25
    errors = []
    for psi in FOUR:
        seen = forward.tilted_platform_eps_n_deg(psi, 0.0, 0.0, latitude, a_x, a_y)
        errors.append(wrap_180((360.0 - seen) - psi) + bias)
    result = separate(FOUR, errors, [0.001] * 4)
    tilt_found = result.axis_tilt(latitude)
    assert tilt_found is not None and result.constant is not None
    # first order in the tilt: the second-order rest is below tilt² in radians, tan φ0 times
    second_order = math.degrees(tilt**2) * 3.0
    assert result.constant.value_deg == pytest.approx(bias, abs=second_order)
    assert tilt_found.toward_x.value_deg == pytest.approx(math.degrees(a_x), abs=1e-3 * tilt_deg + second_order)
    assert tilt_found.toward_y.value_deg == pytest.approx(math.degrees(a_y), abs=1e-3 * tilt_deg + second_order)
    assert tilt_found.magnitude_deg == pytest.approx(tilt_deg, rel=2e-3)
    assert abs(wrap_180(tilt_found.direction_deg - direction_deg)) < 0.5


def test_noise_alone_scatters_the_turning_part_as_its_uncertainty_says() -> None:
    rng = np.random.default_rng(12)
    u = 0.01
    fits = [separate(FOUR, list(rng.normal(0.0, u, 4)), [u] * 4) for _ in range(4000)]
    cos_parts = np.array([f.cos_part.value_deg for f in fits])  # type: ignore[union-attr]
    constants = np.array([f.constant.value_deg for f in fits])  # type: ignore[union-attr]
    assert np.std(cos_parts) == pytest.approx(u / math.sqrt(2), rel=0.05)
    assert np.std(constants) == pytest.approx(u / 2, rel=0.05)


@pytest.mark.parametrize(
    "azimuths, errors, u, dof, words",
    [
        ((), (), (), None, "no azimuth"),
        ((0.0, 90.0), (0.1,), (0.01, 0.01), None, "2 azimuths need 2 errors"),
        ((0.0, 90.0), (0.1, math.nan), (0.01, 0.01), None, "finite"),
        ((0.0, 90.0), (0.1, 0.1), (0.01, 0.0), None, "positive standard uncertainty"),
        ((0.0, 90.0), (0.1, 0.1), (0.01, 0.01), (0.5, 3.0), "at least 1"),
    ],
)
def test_bad_input_is_refused_with_the_reason(azimuths, errors, u, dof, words) -> None:
    with pytest.raises(ValueError, match=words):
        separate(azimuths, errors, u, dof)
