"""The device's attitude on its mounts: the rotations, Euler–Krylov angles, the dividing head's
mountings (the simulator's own, on the conventions of `drivers.sim.model`)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_matrix(psi_deg: float, theta_deg: float, phi_deg: float) -> np.ndarray:
    """Body → level matrix ``Rz(Ψ)·Ry(Θ)·Rx(Φ)`` for Euler–Krylov angles in degrees."""
    matrix: np.ndarray = rz(math.radians(psi_deg)) @ ry(math.radians(theta_deg)) @ rx(math.radians(phi_deg))
    return matrix


def dividing_head_matrix(
    spindle: Literal["vertical", "horizontal"], spindle_angle_deg: float, azimuth_deg: float = 0.0
) -> np.ndarray:
    """Body → level matrix of the device on the dividing head, its Z along the spindle.

    ``vertical``: Z points down, the device turned by ``azimuth_deg + spindle_angle_deg`` about it.
    ``horizontal``: the spindle is level and points at ``azimuth_deg`` (from North toward East); Z
    points along it, and the device turns about it by ``spindle_angle_deg``. At spindle angle 0 the X
    axis points up (a_X = +g), at 90° X is level and Y points down (a_Y = +g), at 180° X points down.
    """
    if spindle == "vertical":
        return rz(math.radians(azimuth_deg + spindle_angle_deg))
    if spindle == "horizontal":
        matrix: np.ndarray = rz(math.radians(azimuth_deg)) @ ry(math.pi / 2) @ rz(math.radians(spindle_angle_deg))
        return matrix
    raise ValueError(f"spindle must be 'vertical' or 'horizontal', not {spindle!r}")


# The simulator's own words for the sensor axes and pointings, a copy of drivers.vocabulary's on purpose:
# the simulator is the independent truth, and a word the executive misspells must not pass unseen.
MountAxis = Literal["accel_x", "accel_y", "dus_x", "dus_y"]
Pointing = Literal["horizontal", "up", "down", "north", "south", "east", "west"]
MOUNT_AXES: tuple[MountAxis, ...] = ("accel_x", "accel_y", "dus_x", "dus_y")
POINTINGS: tuple[Pointing, ...] = ("horizontal", "up", "down", "north", "south", "east", "west")
_CARDINAL_DEG = {"north": 0.0, "east": 90.0, "south": 180.0, "west": 270.0}


def mount_euler(axis: str, pointing: str, psi_deg: float, platform_angle_deg: float) -> tuple[float, float, float]:
    """The Euler–Krylov angles (Ψ, Θ, Φ) of the device mounted with a sensor's axis pointing a given way.

    Accelerometers: ``horizontal`` is the device level (Z down) at the current azimuth ``psi_deg``;
    ``up`` puts the axis vertical up (accel_x: Θ = +90°, a_X = +g; accel_y: Φ = +90°, Θ = 0, a_Y = +g),
    ``down`` the opposite. ДУС channels: the device level and turned in azimuth so that the channel's
    axis (dus_y at the platform angle ε from X toward Y, dus_x at ε − 90°) points to the cardinal
    direction: the axis azimuth is Ψ + ε (dus_y) or Ψ + ε − 90° (dus_x), so Ψ = target − ε (+ 90°).
    """
    if axis not in MOUNT_AXES:
        raise ValueError(f"the mounted axis is one of {', '.join(MOUNT_AXES)}, not {axis!r}")
    if pointing not in POINTINGS:
        raise ValueError(f"the pointing is one of {', '.join(POINTINGS)}, not {pointing!r}")
    psi = psi_deg % 360.0
    if axis.startswith("accel"):
        if pointing == "horizontal":
            return psi, 0.0, 0.0
        if pointing not in ("up", "down"):
            raise ValueError(f"an accelerometer axis is mounted horizontal, up or down, not {pointing}")
        sign = 1.0 if pointing == "up" else -1.0
        return (psi, 90.0 * sign, 0.0) if axis == "accel_x" else (psi, 0.0, 90.0 * sign)
    if pointing not in _CARDINAL_DEG:
        raise ValueError(f"a ДУС channel axis is pointed north, south, east or west, not {pointing}")
    offset = 0.0 if axis == "dus_y" else 90.0
    return (_CARDINAL_DEG[pointing] - platform_angle_deg + offset) % 360.0, 0.0, 0.0


def mirror_normal_azimuth_deg(
    platform_to_level: np.ndarray, platform_angle_deg: float, mirror_offset_deg: float
) -> float:
    """The azimuth (from North toward East, [0, 360)) of the normal of the mirror fixed on the platform.

    The normal lies in the platform's plane at ``mirror_offset_deg`` from the platform's X_П, and the
    platform is turned by ``platform_angle_deg`` about its axis, from X toward Y, so in the platform's
    frame at ε = 0 it is (cos β, sin β, 0) with β = ε + δ_m; ``platform_to_level`` (the device's
    attitude matrix, times the platform's tilt in the device when its axis is tilted) carries it into
    the level frame, where the gyrocompass sights its horizontal projection.
    """
    beta = math.radians(platform_angle_deg + mirror_offset_deg)
    normal = np.asarray(platform_to_level, dtype=float) @ np.array([math.cos(beta), math.sin(beta), 0.0])
    return math.degrees(math.atan2(float(normal[1]), float(normal[0]))) % 360.0


def plane_tilts_deg(attitude_deg: tuple[float, float, float]) -> tuple[float, float]:
    """The Z axis' deviation from the downward vertical in the device's XZ and YZ planes (degrees), as a
    quadrant laid on the device's faces reads it: the vertical's direction in the body, ``u = Cᵀ·(0, 0, 1)``,
    seen in each plane, ``atan2(−u_X, u_Z)`` (Θ for a level Φ) and ``atan2(u_Y, u_Z)`` (Φ)."""
    u = euler_matrix(*attitude_deg).T @ np.array([0.0, 0.0, 1.0])
    return (
        math.degrees(math.atan2(-float(u[0]), float(u[2]))),
        math.degrees(math.atan2(float(u[1]), float(u[2]))),
    )


def euler_from_matrix(c: np.ndarray) -> tuple[float, float, float]:
    """Ψ in [0, 360), Θ, Φ (degrees) of a body → level matrix; at Θ = ±90° Φ is taken as 0."""
    theta = math.degrees(math.asin(max(-1.0, min(1.0, -float(c[2, 0])))))
    if math.hypot(float(c[0, 0]), float(c[1, 0])) < 1e-12:
        return math.degrees(math.atan2(-float(c[0, 1]), float(c[1, 1]))) % 360.0, theta, 0.0
    psi = math.degrees(math.atan2(float(c[1, 0]), float(c[0, 0]))) % 360.0
    phi = math.degrees(math.atan2(float(c[2, 1]), float(c[2, 2])))
    return psi, theta, phi
