"""An independent forward model for the maths tests: rotation matrices built with numpy.

It shares nothing with app/ but the conventions of docs/conventions.md, written out again here.
"""

from __future__ import annotations

import math

import numpy as np

EARTH_RATE_RAD_S = 7.2921159e-5


def rot_x(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def body_to_level(psi_deg: float, theta_deg: float, phi_deg: float) -> np.ndarray:
    return rot_z(psi_deg) @ rot_y(theta_deg) @ rot_x(phi_deg)


def earth_rate_body(psi_deg: float, theta_deg: float, phi_deg: float, lat_deg: float) -> np.ndarray:
    """Body components of the Earth rate, in units of Ω_E."""
    lat = math.radians(lat_deg)
    level = np.array([math.cos(lat), 0.0, -math.sin(lat)])
    return body_to_level(psi_deg, theta_deg, phi_deg).T @ level


def accelerations(theta_deg: float, phi_deg: float, g_ms2: float, psi_deg: float = 0.0) -> tuple[float, float]:
    """a_X = g·sinΘ, a_Y = g·cosΘ·sinΦ, taken from the matrix: −g and +g times the body
    components of the level frame's down axis."""
    down_body = body_to_level(psi_deg, theta_deg, phi_deg).T @ np.array([0.0, 0.0, 1.0])
    return float(-g_ms2 * down_body[0]), float(g_ms2 * down_body[1])


def eps_n_deg(psi_deg: float, theta_deg: float, phi_deg: float, lat_deg: float) -> float:
    omega = earth_rate_body(psi_deg, theta_deg, phi_deg, lat_deg)
    return math.degrees(math.atan2(omega[1], omega[0])) % 360.0


def azimuth_roots(
    theta_deg: float, phi_deg: float, eps_deg: float, lat_deg: float, step_deg: float = 0.25
) -> list[tuple[float, float, float]]:
    """Every Ψ whose Earth-rate projection lies on the εN line, found by scanning and bisection,
    with its signed projection along εN and the gain dΨ/dεN there (finite differences)."""
    eps = math.radians(eps_deg)

    def line(psi: float, e: float = eps) -> float:
        omega = earth_rate_body(psi, theta_deg, phi_deg, lat_deg)
        return omega[1] * math.cos(e) - omega[0] * math.sin(e)

    def along(psi: float) -> float:
        omega = earth_rate_body(psi, theta_deg, phi_deg, lat_deg)
        return omega[0] * math.cos(eps) + omega[1] * math.sin(eps)

    # An odd start keeps the round azimuths a test likes off the grid points.
    grid = np.arange(0.0, 360.0 + step_deg, step_deg) - 0.0917
    values = [line(psi) for psi in grid]
    roots = []
    for low, high, f_low, f_high in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if f_low == 0.0 or f_low * f_high < 0.0:
            a, b, fa = low, high, f_low
            for _ in range(60):
                mid = (a + b) / 2.0
                f_mid = line(mid)
                if fa * f_mid <= 0.0:
                    b = mid
                else:
                    a, fa = mid, f_mid
            root = (a + b) / 2.0 % 360.0
            h = 1e-6
            d_psi = (line(root + h) - line(root - h)) / (2 * h)
            d_eps = (line(root, eps + math.radians(h)) - line(root, eps - math.radians(h))) / (2 * h)
            gain = abs(d_eps / d_psi) if d_psi else math.inf
            if not any(abs((root - r + 180) % 360 - 180) < 1e-6 for r, _, _ in roots):
                roots.append((root, along(root), gain))
    return roots


def tilted_platform_eps_n_deg(psi: float, theta: float, phi: float, lat: float, a_x: float, a_y: float) -> float:
    """εN as the ДУС sees it when the platform turns about Z + a_X·X + a_Y·Y (a in radians): the
    phase of ω's projection on the plane normal to that axis, from the projection of X on it."""
    omega = earth_rate_body(psi, theta, phi, lat)
    axis = np.array([a_x, a_y, 1.0])
    axis /= np.linalg.norm(axis)
    first = np.array([1.0, 0.0, 0.0]) - axis[0] * axis
    first /= np.linalg.norm(first)
    second = np.cross(axis, first)
    return math.degrees(math.atan2(omega @ second, omega @ first))
