"""The reference azimuth from the gyrocompass: it sights a mirror on the platform, not on the body.

The platform angle ε is counted from the device's X toward its Y (ε = 0 with the platform's X_П along
the device's X); the mirror normal lies at δ_m from X_П, counted the same way (nominally 90°, along
OY_П). With OZ vertical an angle counted from X toward Y adds to the azimuth of X, so the normal's
azimuth is A = Ψ + ε + δ_m and the device's azimuth is Ψ_ref = (A − ε − δ_m) mod 360°
(docs/conventions.md derives it).
"""

from __future__ import annotations

import math

from app.maths.angles import wrap_360

NOMINAL_MIRROR_OFFSET_DEG = 90.0
"""The mirror normal along the platform's Y axis, OY_П, as the method mounts it."""


def reference_azimuth_deg(
    gyrocompass_deg: float, platform_deg: float, mirror_offset_deg: float = NOMINAL_MIRROR_OFFSET_DEG
) -> float:
    """Ψ_ref = (A − ε − δ_m) mod 360°: the device's azimuth from the gyrocompass azimuth A of the
    mirror normal, the platform angle ε at the sighting and the mirror offset δ_m, all in degrees."""
    for name, value in (
        ("gyrocompass azimuth", gyrocompass_deg),
        ("platform angle", platform_deg),
        ("mirror offset", mirror_offset_deg),
    ):
        if not math.isfinite(value):
            raise ValueError(f"{name} {value} is not a finite number")
    return wrap_360(gyrocompass_deg - platform_deg - mirror_offset_deg)


DUS_CHANNEL_AXIS_DEG = {"x": -90.0, "y": 0.0}
"""Where each ДУС channel's sensitive axis lies on the platform, from X_П toward Y_П: channel Y (the
comparator's) along X_П, channel X at −90° (docs/conventions.md, «The platform, the ДУС and the
comparator»)."""

EAST_DEG, NORTH_DEG = 90.0, 0.0


def head_setting_deg(
    x_azimuth_deg: float, platform_deg: float, head_deg: float, channel: str, target_azimuth_deg: float
) -> float:
    """The dividing head's reading that turns ДУС ``channel``'s axis to ``target_azimuth_deg``, with
    the spindle vertical and the platform standing at ``platform_deg``.

    ``x_azimuth_deg`` is the device's azimuth Ψ_ref when the head read ``head_deg`` (the sighting);
    the head turns the device about its Z, adding to its azimuth the change of its reading, so the
    axis at β = ε + (the channel's place) lies at Ψ_ref + β and needs the head turned by the target
    minus that: h = (h₀ + target − Ψ_ref − ε − β_channel) mod 360°."""
    if channel not in DUS_CHANNEL_AXIS_DEG:
        raise ValueError(f"the ДУС channel is {' or '.join(DUS_CHANNEL_AXIS_DEG)}, not {channel!r}")
    for name, value in (
        ("device azimuth", x_azimuth_deg),
        ("platform angle", platform_deg),
        ("head reading", head_deg),
        ("target azimuth", target_azimuth_deg),
    ):
        if not math.isfinite(value):
            raise ValueError(f"{name} {value} is not a finite number")
    axis_azimuth_deg = x_azimuth_deg + platform_deg + DUS_CHANNEL_AXIS_DEG[channel]
    return wrap_360(head_deg + target_azimuth_deg - axis_azimuth_deg)
