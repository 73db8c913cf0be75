"""The physics of the НПО engineering model on its bench: the independent truth the maths is tested against.

Nothing here imports ``app``: if the maths and this model shared code, a shared mistake would pass.

Conventions (fixed for the project):

* Level frame North–East–Down; device frame OXYZ with Z along the platform's rotation axis.
* Attitude ``C`` (body → level) ``= Rz(Ψ)·Ry(Θ)·Rx(Φ)``.
* Earth rate in the level frame ``Ω_E·(cos φ0, 0, −sin φ0)``; in the body ``ω_b = Cᵀ·ω_level``.
* Accelerometers: with ``u = Cᵀ·(0, 0, 1)``, ``a_X = −g·u_X`` and ``a_Y = +g·u_Y`` (``g·sinΘ`` and
  ``g·cosΘ·sinΦ`` for Euler angles; any mounting matrix works).
* ДУС channel Y has its sensitive axis at the platform angle ε (counted from X toward Y):
  ``U_Y = K·(ω_X cos ε + ω_Y sin ε) + b``; channel X at ε − 90°: ``U_X = K·(ω_X sin ε − ω_Y cos ε) + b_x``.

The comparator sees ``U_Y`` delayed by ``dus_delay_s`` (it is evaluated at the platform angle of
``t − τ``) plus noise, and has a hysteresis ``h``. Each trip records the platform angle at the trip
time (not the delayed one). Voltmeter readings get independent noise (``noise_v`` of the channel)
per reading.

The model is the device on its bench, made of its physical parts, each in a module of its own:
the attitude on the mounts (`drivers.sim.geometry`), the sensors and their trims
(`drivers.sim.sensors`), the platform's drive (`drivers.sim.drive`), its event FIFO
(`drivers.sim.fifo`) and the comparator with the ДУС signal's noise (`drivers.sim.comparator`).

Simplifications, documented because tests rely on them:

* the drive reaches its speed at once (the "at speed" status equals "rotating"), and stops at once;
* after the platform stops, the comparator keeps sampling only until the delayed signal has settled
  (``τ`` plus two samples); standing still, noise alone never trips it;
* the comparator's initial state (on the first start) is the sign of the first sample;
* the event FIFO refuses new trips when full (the newest are lost) and sets a sticky overflow flag,
  cleared when RUN next goes to 1; the trips it keeps are numbered in order from 1
  (``first_event_seq`` is the number of the oldest waiting, or of the next to come);
* with a target travel set (`set_target_travel_deg`), the drive stops by itself exactly when
  |TRAVEL| reaches it, at that simulated instant, however late the next call comes.

Clock: with ``time_scale=None`` the model only moves when ``advance(dt_s)`` is called (unit tests, and
the stepped clock of `drivers.sim.bench`, which advances it by a step at each request to the bench);
with a number, every public call first advances the model by the wall-clock time elapsed since the
previous call times ``time_scale`` (the servers, and anything else reading it from another thread).
All public methods hold one re-entrant lock, so servers in several threads see a consistent state.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, ParamSpec, TypeVar

import numpy as np

from drivers.sim.comparator import Comparator
from drivers.sim.drive import Direction, Drive, MotionListener, PlatformState
from drivers.sim.fifo import EventFifo, Trip
from drivers.sim.geometry import (
    MountAxis,
    Pointing,
    euler_from_matrix,
    euler_matrix,
    mirror_normal_azimuth_deg,
    mount_euler,
    rx,
    rz,
)
from drivers.sim.sensors import KNOBS, AccelChannel, RateChannel, Trims

OMEGA_E_RAD_S = 7.2921159e-5
OMEGA_E_DPH = math.degrees(OMEGA_E_RAD_S) * 3600.0

Sa1Position = Literal["a", "omega"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


DUS_ZERO_REFERENCE_C = 20.0
"""The air temperature at which ``dus_zero_v_per_c`` shifts the ДУС zeros by nothing."""


def seed_gravity_ms2(latitude_deg: float) -> float:
    """Gravity by the seed formula ``g = 9.780318 + 0.0517·sin²φ0`` (height ignored)."""
    return 9.780318 + 0.0517 * math.sin(math.radians(latitude_deg)) ** 2


def _locked(method: Callable[_P, _R]) -> Callable[_P, _R]:
    """Hold the model's lock and bring the clock up to date before a public call."""

    @functools.wraps(method)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        self = args[0]
        with self._lock:  # type: ignore[attr-defined]
            self._sync_wall_clock()  # type: ignore[attr-defined]
            return method(*args, **kwargs)

    return wrapper


@dataclass
class DeviceModel:
    """The device (sensors, trims, SA1) and the rotating platform with its comparator and FIFO.

    Units are in the names. ``g_ms2=None`` uses the seed formula (`gravity_ms2`). A trim knob at
    position p adds ``knob_zero_v_per_unit·p`` volts to its channel's zero, or multiplies its scale
    by ``1 + knob_scale_per_unit·p`` (`KNOBS` lists them; `knob_target` is the trimmed position).
    Defects for studies, all neutral by default: ``axis_tilt_deg`` tilts the platform's rotation
    axis from Z toward the direction ``axis_tilt_azimuth_deg`` in the XY plane (the ДУС axis then
    sweeps a tilted plane); ``rev_speed_ratio`` scales the reverse speed; ``dus_drift_v_per_s``
    ramps both ДУС zeros with time. ``mirror_offset_deg`` is where the mirror on the platform truly
    is, its normal's angle from the platform's X_П toward Y_П (a station states its nominal, 90°:
    a test that sets another sees the station's figure wrong by the difference).

    The dividing head turns the device about the spindle, its Z: `set_head_angle_deg` turns it
    from the head's last angle to the new one (the head's reading starts at 0 wherever the mount
    left the device). The rotation-axis tilt and the mirror are parts of the device, so they turn
    with it.

    The laboratory's air (``air_temperature_c``, ``pressure_kpa``, ``humidity_pct``: what the operator
    reads on the room's thermometer, barometer and hygrometer) and what it does: ``dus_zero_v_per_c``
    shifts both ДУС zeros by that many volts per °C away from `DUS_ZERO_REFERENCE_C` (0: the zero does not
    drift; a study sets it to show what a warmer room does to a calibration). The dividing head's
    spindle, set vertical, is off the vertical by ``spindle_tilt_xz_deg`` in the device's XZ plane (a
    tilt about Y, as a pitch Θ) and ``spindle_tilt_yz_deg`` in its YZ plane (about X, as a roll Φ).
    """

    latitude_deg: float = 55.75
    g_ms2: float | None = None
    seed: int = 0
    time_scale: float | None = None
    accel_x: AccelChannel = field(default_factory=AccelChannel)
    accel_y: AccelChannel = field(default_factory=AccelChannel)
    dus_x: RateChannel = field(default_factory=RateChannel)
    dus_y: RateChannel = field(default_factory=RateChannel)
    dus_delay_s: float = 0.0
    comparator_hysteresis_v: float = 0.0
    knob_zero_v_per_unit: float = 0.01
    knob_scale_per_unit: float = 0.001
    axis_tilt_deg: float = 0.0
    axis_tilt_azimuth_deg: float = 0.0
    rev_speed_ratio: float = 1.0
    dus_drift_v_per_s: float = 0.0
    mirror_offset_deg: float = 90.0
    air_temperature_c: float = 20.0
    pressure_kpa: float = 101.3
    humidity_pct: float = 50.0
    dus_zero_v_per_c: float = 0.0
    spindle_tilt_xz_deg: float = 0.0
    spindle_tilt_yz_deg: float = 0.0
    sample_period_s: float = 0.01
    max_step_deg: float = 0.05
    noise_period_s: float = 0.01
    fifo_capacity: int = 64
    trip_log_size: int = 100_000

    def __post_init__(self) -> None:
        self._lock = threading.RLock()
        self._rng = np.random.default_rng(self.seed)
        self._c = np.eye(3)
        self._euler = (0.0, 0.0, 0.0)
        self._head_angle_deg = 0.0
        self.trims = Trims()
        self._sa1: Sa1Position = "a"
        self._t_s = 0.0
        self._wall_ref: float | None = None
        self.drive = Drive()
        self.fifo = EventFifo(self.fifo_capacity, self.trip_log_size)
        self.comparator = Comparator(self._rng, self.drive, self.fifo)
        self._listeners: list[MotionListener] = []

    @property
    def gravity_ms2(self) -> float:
        """g in use: ``g_ms2`` if the station gave one, else the seed formula at ``latitude_deg``."""
        return seed_gravity_ms2(self.latitude_deg) if self.g_ms2 is None else self.g_ms2

    # ------------------------------------------------------------------ clock
    def _sync_wall_clock(self) -> None:
        if self.time_scale is None:
            return
        now = time.monotonic()
        if self._wall_ref is not None and now > self._wall_ref:
            self._advance((now - self._wall_ref) * self.time_scale)
        self._wall_ref = now

    @property
    def t_s(self) -> float:
        """Simulated time in seconds."""
        with self._lock:
            self._sync_wall_clock()
            return self._t_s

    @_locked
    def advance(self, dt_s: float) -> None:
        """Move simulated time on by ``dt_s`` seconds (the platform turns, the comparator trips)."""
        if dt_s < 0:
            raise ValueError(f"cannot advance by a negative time {dt_s} s")
        self._advance(dt_s)

    def _advance(self, dt_s: float) -> None:
        t_start, t_end = self._t_s, self._t_s + dt_s
        t_target = self.drive.target_reached_at(self._t_s)
        if t_target is not None and t_target <= t_end:
            self._run_comparator(t_target)
            self._t_s = t_target
            self.drive.stop_at_target(self._t_s, self.rev_speed_ratio)
        self._run_comparator(t_end)
        if self._listeners and t_end > t_start:
            pieces = self.drive.motion(t_start, t_end)
            for listener in self._listeners:
                listener.advanced(pieces)
        self._t_s = t_end
        needed = [t for t in (listener.history_needed_from_s() for listener in self._listeners) if t is not None]
        self.drive.forget_before(min(self._t_s, self.comparator.t_sample, *needed) - self.dus_delay_s - 1.0)

    def _run_comparator(self, t_end: float) -> None:
        self.comparator.run(
            t_end,
            self._comparator_signal,
            hysteresis_v=self.comparator_hysteresis_v,
            sample_period_s=self.sample_period_s,
            max_step_deg=self.max_step_deg,
            delay_s=self.dus_delay_s,
        )

    # --------------------------------------------------------------- attitude
    @_locked
    def set_attitude_euler(self, psi_deg: float, theta_deg: float, phi_deg: float) -> None:
        """Place the device at Euler–Krylov angles Ψ, Θ, Φ (degrees)."""
        self._c = euler_matrix(psi_deg, theta_deg, phi_deg)
        self._euler = (float(psi_deg) % 360.0, float(theta_deg), float(phi_deg))

    @_locked
    def set_attitude_matrix(self, c_body_to_level: np.ndarray) -> None:
        """Place the device by its body → level rotation matrix (e.g. a dividing-head mounting)."""
        c = np.asarray(c_body_to_level, dtype=float)
        if c.shape != (3, 3) or not np.allclose(c.T @ c, np.eye(3), atol=1e-9):
            raise ValueError("the attitude must be a 3×3 rotation matrix")
        self._c = c.copy()
        self._euler = euler_from_matrix(c)

    @_locked
    def set_head_angle_deg(self, angle_deg: float) -> None:
        """Turn the dividing head to ``angle_deg``: the device turns about its Z (the spindle) by the
        difference from the head's last angle, counted as the platform angle is (from X toward Y,
        so with the spindle vertical and Z down the device's azimuth grows by it)."""
        if not math.isfinite(angle_deg):
            raise ValueError(f"the dividing head's angle must be a finite number of degrees, not {angle_deg!r}")
        self.set_attitude_matrix(self._c @ rz(math.radians(angle_deg - self._head_angle_deg)))
        self._head_angle_deg = float(angle_deg)

    @_locked
    def head_angle_deg(self) -> float:
        """The dividing head's angle last set."""
        return self._head_angle_deg

    @_locked
    def attitude_matrix(self) -> np.ndarray:
        return self._c.copy()

    @_locked
    def attitude_euler_deg(self) -> tuple[float, float, float]:
        """Ψ, Θ, Φ as last set (from a matrix: decomposed, Φ = 0 at Θ = ±90°)."""
        return self._euler

    @_locked
    def x_axis_azimuth_deg(self) -> float:
        """Truth: the azimuth (from North toward East) of the horizontal projection of the X axis;
        with X vertical, the Ψ last set."""
        x = self._c[:, 0]
        if math.hypot(float(x[0]), float(x[1])) < 1e-9:
            return self._euler[0]
        return math.degrees(math.atan2(float(x[1]), float(x[0]))) % 360.0

    @_locked
    def z_tilt_deg(self) -> float:
        """Truth: the angle between the Z axis and the downward vertical (0 when the device is level)."""
        return math.degrees(math.acos(max(-1.0, min(1.0, float(self._c[2, 2])))))

    @_locked
    def mount(self, axis: MountAxis, pointing: Pointing) -> tuple[float, float, float]:
        """Mount the device so that a sensor's axis points a given way (`mount_euler`), keeping the
        current azimuth where the mounting leaves it free; returns the Ψ, Θ, Φ set."""
        angles = mount_euler(axis, pointing, self._euler[0], self.angle_deg())
        self.set_attitude_euler(*angles)
        return angles

    @_locked
    def set_dus_conditions(self, delay_s: float, noise_x_v: float, noise_y_v: float) -> None:
        """The ДУС delay (seconds) and the noise rms of each channel (volts)."""
        for name, value in (("delay", delay_s), ("noise", noise_x_v), ("noise", noise_y_v)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"the ДУС {name} must be a non-negative number, not {value!r}")
        self.dus_delay_s = float(delay_s)
        self.dus_x.noise_v, self.dus_y.noise_v = float(noise_x_v), float(noise_y_v)

    # ------------------------------------------------------------------ truth
    @_locked
    def earth_rate_body_dph(self) -> np.ndarray:
        """Earth rate in device axes, °/h."""
        return self._earth_rate_body_dph()

    def _earth_rate_body_dph(self) -> np.ndarray:
        lat = math.radians(self.latitude_deg)
        w_level = OMEGA_E_DPH * np.array([math.cos(lat), 0.0, -math.sin(lat)])
        return self._c.T @ w_level

    @_locked
    def eps_n_deg(self) -> float:
        """True εN: direction of the Earth-rate projection on the device XY plane, in [0, 360)."""
        w = self._earth_rate_body_dph()
        return math.degrees(math.atan2(w[1], w[0])) % 360.0

    @_locked
    def accelerations_ms2(self) -> tuple[float, float]:
        """True accelerometer inputs ``(a_X, a_Y)`` in m/s²."""
        return self._accelerations_ms2()

    def _accelerations_ms2(self) -> tuple[float, float]:
        u = self._c.T @ np.array([0.0, 0.0, 1.0])
        g = self.gravity_ms2
        return -g * float(u[0]), g * float(u[1])

    def _platform_tilt(self) -> np.ndarray:
        """``T``: the platform's frame at ε = 0 in device axes (its columns), Z tilted toward
        ``axis_tilt_azimuth_deg`` by ``axis_tilt_deg``."""
        hinge = math.radians(self.axis_tilt_azimuth_deg + 90.0)  # turning about it tilts Z toward the azimuth
        tilt: np.ndarray = rz(hinge) @ rx(math.radians(self.axis_tilt_deg)) @ rz(-hinge)
        return tilt

    def _platform_rate_vector(self) -> np.ndarray:
        """Earth rate seen in the (possibly tilted) platform plane, °/h: ``Tᵀ·ω_b``."""
        w = self._earth_rate_body_dph()
        if self.axis_tilt_deg == 0.0:
            return w
        tilted: np.ndarray = self._platform_tilt().T @ w
        return tilted

    @_locked
    def mirror_azimuth_deg(self) -> float:
        """Truth: the azimuth the gyrocompass sights, that of the normal of the mirror on the platform
        (`mirror_normal_azimuth_deg`: ``mirror_offset_deg`` in the platform, the platform at its angle ε
        about its own, possibly tilted, axis, the device at its attitude)."""
        return mirror_normal_azimuth_deg(self._c @ self._platform_tilt(), self.angle_deg(), self.mirror_offset_deg)

    # ------------------------------------------------------------------ knobs
    @_locked
    def set_knob(self, name: str, position: float) -> None:
        """Turn a trim resistor to ``position`` (unitless; 0 is the factory setting)."""
        self.trims[name] = position

    @_locked
    def knob(self, name: str) -> float:
        return self.trims[name]

    @_locked
    def knob_target(self, name: str) -> float:
        """Truth: the position that trims the channel to nominal (zero 0 V at the room's temperature, or
        the nominal scale)."""
        Trims.check(name)
        channel_name, kind = KNOBS[name]
        target = Trims.target(name, getattr(self, channel_name), self.knob_zero_v_per_unit, self.knob_scale_per_unit)
        if kind == "zero" and channel_name.startswith("dus"):
            target -= self._temperature_shift_v() / self.knob_zero_v_per_unit
        return target

    def _zero_v(self, channel_name: str) -> float:
        return self.trims.zero_v(channel_name, getattr(self, channel_name), self.knob_zero_v_per_unit)

    def _temperature_shift_v(self) -> float:
        """What the room's temperature adds to each ДУС zero."""
        return self.dus_zero_v_per_c * (self.air_temperature_c - DUS_ZERO_REFERENCE_C)

    def _dus_zero_v(self, channel_name: str) -> float:
        """A ДУС channel's zero, trimmed, at the room's temperature."""
        return self._zero_v(channel_name) + self._temperature_shift_v()

    def _scale(self, channel_name: str) -> float:
        return self.trims.scale(channel_name, getattr(self, channel_name), self.knob_scale_per_unit)

    # -------------------------------------------------------- SA1, voltmeters
    @_locked
    def set_sa1(self, position: Sa1Position) -> None:
        if position not in ("a", "omega"):
            raise ValueError(f"SA1 position must be 'a' or 'omega', not {position!r}")
        self._sa1 = position

    @_locked
    def sa1(self) -> Sa1Position:
        return self._sa1

    @_locked
    def accel_volts_clean(self) -> tuple[float, float]:
        """Truth: accelerometer converter outputs ``(U_X, U_Y)`` without noise."""
        a_x, a_y = self._accelerations_ms2()
        return (
            self._scale("accel_x") * a_x + self._zero_v("accel_x"),
            self._scale("accel_y") * a_y + self._zero_v("accel_y"),
        )

    @_locked
    def dus_volts_clean(self, channel: Literal["x", "y"], eps_deg: float | None = None) -> float:
        """Truth: ДУС channel output without noise at ``eps_deg`` (default: the delayed current angle)."""
        if eps_deg is None:
            eps_deg = self.drive.angle(self._t_s - self.dus_delay_s)
        return float(self._dus_clean_v(channel, np.array([eps_deg]), np.array([self._t_s]))[0])

    @_locked
    def voltmeter_volts(self, channel: Literal["x", "y"]) -> float:
        """What voltmeter X or Y reads now: accelerometers in SA1 «a», the ДУС in «ω», with noise."""
        if channel not in ("x", "y"):
            raise ValueError(f"voltmeter channel must be 'x' or 'y', not {channel!r}")
        if self._sa1 == "a":
            clean = self.accel_volts_clean()[0 if channel == "x" else 1]
            noise_v = (self.accel_x if channel == "x" else self.accel_y).noise_v
        else:
            clean = self.dus_volts_clean(channel)
            noise_v = (self.dus_x if channel == "x" else self.dus_y).noise_v
        return clean + (float(self._rng.normal(0.0, noise_v)) if noise_v > 0 else 0.0)

    # ---------------------------------- the sampling output and the triggered voltmeter
    @_locked
    def attach(self, listener: MotionListener) -> None:
        """Have ``listener`` follow the platform's motion from now on (`drivers.sim.sampling_output`)."""
        self._listeners.append(listener)

    @_locked
    def voltmeter_reading_volts(self, channel: Literal["x", "y"], t_from_s: float, t_to_s: float) -> float:
        """What voltmeter X or Y reads integrating over [``t_from_s``, ``t_to_s``] (its NPLC window, in
        the past): the mean of the noise-free signal over the window, plus the channel's noise once.

        In «ω» the ДУС signal at t shows the platform angle of t − τ, so the mean is taken over the
        motion of [t_from − τ, t_to − τ], exactly (the channel is harmonic in ε, the angle piecewise
        linear in time); the drift enters at the window's middle. In «a» the accelerometers are steady.
        """
        if channel not in ("x", "y"):
            raise ValueError(f"voltmeter channel must be 'x' or 'y', not {channel!r}")
        if not t_from_s <= t_to_s <= self._t_s:
            raise ValueError(f"the window [{t_from_s}, {t_to_s}] s is not an interval before now ({self._t_s} s)")
        if t_from_s - self.dus_delay_s < self.drive.history_from_s:
            raise ValueError(f"the window from {t_from_s} s is older than the motion history kept")
        if self._sa1 == "a":
            clean = self.accel_volts_clean()[0 if channel == "x" else 1]
            noise_v = (self.accel_x if channel == "x" else self.accel_y).noise_v
        else:
            clean = self._dus_mean_v(channel, t_from_s, t_to_s)
            noise_v = (self.dus_x if channel == "x" else self.dus_y).noise_v
        return clean + (float(self._rng.normal(0.0, noise_v)) if noise_v > 0 else 0.0)

    def _dus_mean_v(self, channel: Literal["x", "y"], t_from_s: float, t_to_s: float) -> float:
        delay = self.dus_delay_s
        if t_to_s == t_from_s:
            angle = np.array([self.drive.angle(t_from_s - delay)])
            return float(self._dus_clean_v(channel, angle, np.array([t_from_s]))[0])
        mean_cos = mean_sin = 0.0
        for piece in self.drive.motion(t_from_s - delay, t_to_s - delay):
            span_s = piece.t_to_s - piece.t_from_s
            a = math.radians(piece.angle_from_deg)
            if piece.rate_dps == 0.0:
                mean_cos += math.cos(a) * span_s
                mean_sin += math.sin(a) * span_s
            else:
                rate = math.radians(piece.rate_dps)
                b = a + rate * span_s
                mean_cos += (math.sin(b) - math.sin(a)) / rate
                mean_sin += (math.cos(a) - math.cos(b)) / rate
        window_s = t_to_s - t_from_s
        w = self._platform_rate_vector()
        mean_cos, mean_sin = mean_cos / window_s, mean_sin / window_s
        proj = w[0] * mean_cos + w[1] * mean_sin if channel == "y" else w[0] * mean_sin - w[1] * mean_cos
        name = "dus_y" if channel == "y" else "dus_x"
        middle_s = (t_from_s + t_to_s) / 2.0
        return float(self._scale(name) * proj + self._dus_zero_v(name) + self.dus_drift_v_per_s * middle_s)

    def _dus_clean_v(self, channel: Literal["x", "y"], eps_deg: np.ndarray, t_s: np.ndarray) -> np.ndarray:
        w = self._platform_rate_vector()
        e = np.radians(eps_deg)
        if channel == "y":
            proj = w[0] * np.cos(e) + w[1] * np.sin(e)
        else:
            proj = w[0] * np.sin(e) - w[1] * np.cos(e)
        name = "dus_y" if channel == "y" else "dus_x"
        volts: np.ndarray = self._scale(name) * proj + self._dus_zero_v(name) + self.dus_drift_v_per_s * t_s
        return volts

    # --------------------------------------------------------------- platform
    @_locked
    def set_running(self, running: bool) -> None:
        """RUN: going to True resets TRAVEL and the overflow flag; a faulted drive will not start."""
        drive = self.drive
        if running and drive.fault:
            return
        if running and not drive.running:
            drive.run_start_deg = drive.angle(self._t_s)
            self.fifo.overflow = False
            drive.running = True
            drive.new_piece(self._t_s, self.rev_speed_ratio)
            if self.comparator.idle:
                self.comparator.reseed(self._t_s, self._comparator_signal, self.comparator_hysteresis_v)
            for listener in self._listeners:
                listener.run_started()
            self._stop_at_target_if_reached()
        elif not running and drive.running:
            drive.stop(self._t_s, self.rev_speed_ratio)

    @_locked
    def set_target_travel_deg(self, target_deg: float | None) -> None:
        """The travel (degrees, either way) at which a run stops by itself; None or 0: none, the
        platform turns until told to stop. A target already reached stops the platform at once."""
        if target_deg is not None and not (math.isfinite(target_deg) and target_deg >= 0):
            raise ValueError(f"a target travel is a finite number of degrees ≥ 0, not {target_deg!r}")
        self.drive.target_travel_deg = float(target_deg) if target_deg else None
        self._stop_at_target_if_reached()

    def _stop_at_target_if_reached(self) -> None:
        if self.drive.target_reached_at(self._t_s) == self._t_s:
            self.drive.stop_at_target(self._t_s, self.rev_speed_ratio)

    @_locked
    def set_direction(self, direction: Direction) -> None:
        if direction not in ("fwd", "rev"):
            raise ValueError(f"direction must be 'fwd' or 'rev', not {direction!r}")
        self.drive.direction = direction
        self.drive.new_piece(self._t_s, self.rev_speed_ratio)

    @_locked
    def set_speed_dps(self, speed_dps: float) -> None:
        if not (math.isfinite(speed_dps) and speed_dps > 0):
            raise ValueError(f"speed must be a positive number of °/s, not {speed_dps!r}")
        self.drive.speed_dps = float(speed_dps)
        self.drive.new_piece(self._t_s, self.rev_speed_ratio)

    @_locked
    def set_platform_fault(self, fault: bool) -> None:
        """Fault injection: the drive reports a fault and stops."""
        self.drive.fault = bool(fault)
        if fault:
            self.set_running(False)

    @_locked
    def platform_state(self, n_events: int = 0) -> PlatformState:
        """One consistent snapshot of everything the drive reports, with the ``n_events`` oldest events."""
        drive = self.drive
        angle = drive.angle(self._t_s)
        return PlatformState(
            running=drive.running,
            direction=drive.direction,
            speed_dps=drive.speed_dps,
            angle_deg=angle % 360.0,
            travel_deg=angle - drive.run_start_deg,
            rotating=drive.running,
            at_speed=drive.running,
            fault=drive.fault,
            overflow=self.fifo.overflow,
            events_waiting=len(self.fifo.waiting),
            events=tuple(self.fifo.peek(n_events)),
            first_event_seq=self.fifo.first_seq,
            target_travel_deg=drive.target_travel_deg,
        )

    @_locked
    def angle_deg(self) -> float:
        return self.drive.angle(self._t_s) % 360.0

    @_locked
    def set_angle_deg(self, angle_deg: float) -> None:
        """Put the stopped platform at an angle (a test's starting point; a real drive cannot)."""
        if self.drive.running:
            raise RuntimeError("cannot place the platform while it rotates")
        self.drive.place(self._t_s, angle_deg)
        self.comparator.idle = True

    # ------------------------------------------------------------ event FIFO
    @_locked
    def peek_events(self, n: int) -> list[Trip]:
        """The ``n`` oldest events waiting in the FIFO (not removed)."""
        return self.fifo.peek(n)

    @_locked
    def ack_events(self, k: int) -> None:
        """Drop the ``k`` oldest events (all of them if fewer are waiting)."""
        self.fifo.ack(k)

    @_locked
    def trip_history(self) -> list[Trip]:
        """Truth: every trip the comparator made (the last ``trip_log_size``), lost ones included."""
        return list(self.fifo.log)

    @_locked
    def force_fifo_overflow(self) -> None:
        """Fault injection: raise the overflow flag as if events had been lost."""
        self.fifo.overflow = True

    @_locked
    def events_lost(self) -> int:
        return self.fifo.lost

    # ------------------------------------------------------------- comparator
    def _comparator_signal(self, t_s: np.ndarray) -> np.ndarray:
        """What the comparator sees: channel Y at the platform angle of ``t − τ``, with its noise."""
        clean = self._dus_clean_v("y", self.drive.angle_at(t_s - self.dus_delay_s), t_s)
        noisy: np.ndarray = clean + self.comparator.noise_v(t_s, self.dus_y.noise_v, self.noise_period_s)
        return noisy
