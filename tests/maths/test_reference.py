"""Ψ_ref = (A − ε − δ_m) mod 360° against a forward model: the mirror normal turned by matrices."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import forward

from app.maths.angles import wrap_180
from app.maths.reference import NOMINAL_MIRROR_OFFSET_DEG, head_setting_deg, reference_azimuth_deg


def sighted_azimuth_deg(psi_deg: float, platform_deg: float, mirror_offset_deg: float) -> float:
    """What the gyrocompass reads: the azimuth of the mirror normal, built frame by frame.

    The normal is the platform's X_П turned by δ_m about the platform's Z; the platform is the
    device turned by ε about the device's Z; the level device is the level frame turned by Ψ about
    the vertical. The azimuth is that of the normal's horizontal (North, East) components.
    """
    normal_in_platform = forward.rot_z(mirror_offset_deg) @ np.array([1.0, 0.0, 0.0])
    normal_in_device = forward.rot_z(platform_deg) @ normal_in_platform
    north, east, _ = forward.body_to_level(psi_deg, 0.0, 0.0) @ normal_in_device
    return math.degrees(math.atan2(east, north)) % 360.0


@settings(max_examples=300, deadline=None)
@given(
    psi=st.floats(0.0, 360.0, exclude_max=True),
    platform=st.floats(-720.0, 720.0),
    offset=st.floats(80.0, 100.0),
)
def test_the_reference_is_the_device_azimuth_the_mirror_implies(psi: float, platform: float, offset: float) -> None:
    reading = sighted_azimuth_deg(psi, platform, offset)
    reference = reference_azimuth_deg(reading, platform, offset)
    assert abs(wrap_180(reference - psi)) < 1e-9
    assert 0.0 <= reference < 360.0


def test_with_the_platform_at_zero_it_is_the_old_reading_minus_90() -> None:
    for reading in (0.0, 45.5, 90.0, 271.25, 359.99):
        assert reference_azimuth_deg(reading, 0.0) == pytest.approx((reading - 90.0) % 360.0, abs=1e-12)
    assert NOMINAL_MIRROR_OFFSET_DEG == 90.0


def test_a_platform_angle_moves_the_reference_the_other_way() -> None:
    # The platform turned 30° toward Y carries the normal 30° further east: the same reading then
    # means a device 30° further west.
    assert reference_azimuth_deg(120.0, 30.0) == pytest.approx(0.0, abs=1e-12)
    assert reference_azimuth_deg(100.0, 30.0, 89.5) == pytest.approx(340.5, abs=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("position", [0, 1, 2])
def test_non_finite_inputs_are_refused(bad: float, position: int) -> None:
    values = [100.0, 10.0, 90.0]
    values[position] = bad
    with pytest.raises(ValueError, match="not a finite number"):
        reference_azimuth_deg(*values)


@settings(max_examples=200, deadline=None)
@given(
    psi=st.floats(0.0, 360.0, exclude_max=True),
    platform=st.floats(0.0, 360.0),
    theta=st.floats(-1.0, 1.0),
    phi=st.floats(-1.0, 1.0),
)
def test_a_small_tilt_errs_by_second_order_only(psi: float, platform: float, theta: float, phi: float) -> None:
    normal_in_device = forward.rot_z(platform) @ forward.rot_z(NOMINAL_MIRROR_OFFSET_DEG) @ np.array([1.0, 0.0, 0.0])
    north, east, _ = forward.body_to_level(psi, theta, phi) @ normal_in_device
    reading = math.degrees(math.atan2(east, north))
    tilt_rad = math.radians(math.hypot(theta, phi))
    error_deg = abs(wrap_180(reference_azimuth_deg(reading, platform) - psi))
    assert error_deg <= math.degrees(tilt_rad**2) + 1e-9


def channel_axis_azimuth_deg(psi_deg: float, platform_deg: float, channel: str) -> float:
    """The azimuth of a ДУС channel's sensitive axis, built frame by frame as the normal above: channel Y
    along the platform's X_П, channel X at X_П turned by −90° (docs/conventions.md)."""
    in_platform = forward.rot_z(0.0 if channel == "y" else -90.0) @ np.array([1.0, 0.0, 0.0])
    north, east, _ = forward.body_to_level(psi_deg, 0.0, 0.0) @ forward.rot_z(platform_deg) @ in_platform
    return math.degrees(math.atan2(east, north)) % 360.0


@settings(max_examples=200, deadline=None)
@given(
    psi=st.floats(0.0, 360.0, exclude_max=True),
    platform=st.floats(0.0, 360.0, exclude_max=True),
    head=st.floats(0.0, 360.0, exclude_max=True),
    offset=st.floats(80.0, 100.0),
    channel=st.sampled_from(["x", "y"]),
    target=st.sampled_from([0.0, 90.0]),
)
def test_the_head_setting_points_the_channel_where_it_is_asked(
    psi: float, platform: float, head: float, offset: float, channel: str, target: float
) -> None:
    """From the gyrocompass's reading of the mirror at the sighting (the head reading ``head``), the
    setting turns the device by its difference from ``head``: the channel's axis, built by matrices
    at the device's new azimuth, points to the target (North 0°, East 90°)."""
    reference = reference_azimuth_deg(sighted_azimuth_deg(psi, platform, offset), platform, offset)
    setting = head_setting_deg(reference, platform, head, channel, target)
    assert 0.0 <= setting < 360.0
    turned_psi = psi + (setting - head)
    assert abs(wrap_180(channel_axis_azimuth_deg(turned_psi, platform, channel) - target)) < 1e-8


def test_east_west_then_the_meridian_is_a_turn_of_90_degrees() -> None:
    # Channel Y along X_П: with the device at Ψ_ref = 10°, the platform at 20°, its axis is at 30°;
    # East is 60° further (the head from 5° to 65°), North then 90° back (to 335°).
    assert head_setting_deg(10.0, 20.0, 5.0, "y", 90.0) == pytest.approx(65.0, abs=1e-12)
    assert head_setting_deg(10.0, 20.0, 5.0, "y", 0.0) == pytest.approx(335.0, abs=1e-12)
    # Channel X is 90° behind channel Y, so it needs the head 90° further on.
    assert head_setting_deg(10.0, 20.0, 5.0, "x", 90.0) == pytest.approx(155.0, abs=1e-12)
    with pytest.raises(ValueError, match="channel is x or y"):
        head_setting_deg(10.0, 20.0, 5.0, "z", 90.0)
    with pytest.raises(ValueError, match="head reading nan"):
        head_setting_deg(10.0, 20.0, math.nan, "y", 90.0)
