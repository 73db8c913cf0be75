"""The simulator's back door, and the simulated hand-set instruments that use it.

The simulated world must follow what the operator does by hand (set the KPA-5 stand, mount the
device on the dividing head, introduce the ДУС conditions, turn a trim resistor), and a simulated
operator needs the simulator's truth. Both go over one Modbus unit of the simulator's Modbus TCP
server (`drivers.sim.modbus_server`, unit 9 by default), so they work when the simulator runs in
another process (``npo sim``).

* `SimControl`: a small typed client of that unit.
* `SimStand`, `SimDividingHead`, `SimConditions`, `SimTrims`: the twins of the manual instruments of
  `drivers.manual` on the simulator. The stand and the dividing head hold the same conversation as
  the manual ones (a person at ``--sim`` is asked the same things), then apply its physical
  consequence to the simulator.

Sim-control register map (unit 9; float32 big-endian, high word first, two registers each)
-----------------------------------------------------------------------------------------

Holding registers (read/write). A group is written whole, in one request, else ILLEGAL_VALUE; a
request may write several groups, applied all or nothing in the order below.

====  ==================  =====================================================================
0–5   ATTITUDE            Ψ, Θ, Φ (float32 ×3, degrees, Euler–Krylov): the device's attitude.
                          Reads back the angles last set (after a mount: the mount's angles).
6–7   MOUNT               axis code, pointing code: mount the device with that sensor's axis
                          pointing that way (`drivers.sim.model.mount_euler`). Axis 1 accel_x,
                          2 accel_y, 3 dus_x, 4 dus_y; pointing 1 horizontal, 2 up, 3 down,
                          4 north, 5 south, 6 east, 7 west. accel_* take 1–3, dus_* 4–7 (the
                          ДУС axis is pointed given the current platform angle ε). Reads back the
                          last mount (0, 0 before any).
8–9   DELAY_S             introduced ДУС delay, s (≥ 0), added to the model's intrinsic delay.
10–11 NOISE_V             introduced ДУС noise rms, V (≥ 0), both channels; the total per channel
                          is √(intrinsic² + introduced²). Writing 8–11 in one request sets both.
12–27 KNOBS               the 8 trim knob positions (turns, float32 each), in the order of
                          `drivers.sim.model.KNOBS`: ptna_x_zero, ptna_x_scale, ptna_y_zero,
                          ptna_y_scale, updus_x, updus_y, ptnd_x, ptnd_y.
28–29 HEAD_ANGLE_DEG      the dividing head's angle, degrees: writing it turns the device about
                          its Z (the spindle) by the difference from the angle before (0 at the
                          start). Reads back the angle last set.
====  ==================  =====================================================================

Input registers (the truth, read only):

====  ==================  =====================================================================
0     EPS_N_DEG           true εN, [0, 360)
2     X_AZIMUTH_DEG       azimuth of the horizontal projection of the device's X axis (from North
                          toward East); with X vertical, the Ψ last set
4     PLATFORM_ANGLE_DEG  the platform angle ε, [0, 360)
6, 8  ACCEL_X/Y_MS2       true a_X, a_Y, m/s²
10–14 OMEGA_X/Y/Z_DPH     Earth rate in device axes, °/h
16    Z_TILT_DEG          angle between the Z axis and the downward vertical
18    G_MS2               gravity in use
20    LATITUDE_DEG        the model's latitude
22    DUS_DELAY_S         total ДУС delay (intrinsic + introduced)
24    DUS_NOISE_V         total ДУС noise rms of channel Y
26    KNOB_ZERO_V         volts one turn of a zero knob adds
28    KNOB_SCALE          relative scale change of one turn of a scale knob
30–45 KNOB_TARGETS        the 8 knob positions that trim each channel to nominal (KNOBS order)
46–47 SEED                the model's seed, uint32 (high word first)
48    SIM_TIME_S          simulated time, s
50,52 ACCEL_VOLTS_X/Y     accelerometer converter outputs without noise, V
54,56 DUS_VOLTS_X/Y       ДУС channel outputs without noise (at the delayed platform angle), V
58    MIRROR_AZIMUTH_DEG  azimuth of the normal of the mirror on the platform, what the
                          gyrocompass sights (`drivers.sim.model.DeviceModel.mirror_azimuth_deg`)
60    AIR_TEMPERATURE_C   the laboratory's air temperature, °C (it shifts the ДУС zeros by the
                          model's ``dus_zero_v_per_c`` per °C from 20 °C)
62    PRESSURE_KPA        its air pressure, kPa
64    HUMIDITY_PCT        its relative humidity, %
66,68 SPINDLE_TILT_XZ/YZ  the dividing head's spindle, set vertical, off the vertical in the
                          device's XZ and YZ planes, degrees
100   IDENTITY            32 ASCII characters, as on the other units
====  ==================  =====================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Self

import numpy as np

from drivers.manual import ManualDividingHead, ManualStand, trim_target
from drivers.modbus_link import ModbusLink, float_to_registers, registers_to_float
from drivers.operator import shown_number
from drivers.protocols import Operator, StandPosition
from drivers.sim.geometry import MOUNT_AXES, POINTINGS, MountAxis, Pointing
from drivers.sim.modbus_server import (
    C_ATTITUDE,
    C_DELAY,
    C_HEAD_ANGLE,
    C_HOLDING_COUNT,
    C_KNOBS,
    C_MOUNT,
    IDENTITY_ADDRESS,
    IDENTITY_REGISTERS,
    T_INPUT_COUNT,
    T_KNOB_TARGETS,
    T_SEED,
)
from drivers.sim.sensors import KNOBS
from drivers.texts import LANGS, Lang, decimal, quantity, term, text

DEFAULT_UNIT = 9
_SEED_TAGS = {"stand": 0x5354, "operator": 0x4F50}


@dataclass(frozen=True)
class SimTruth:
    """One snapshot of the simulator's truth and of its sim-control settings."""

    eps_n_deg: float
    x_azimuth_deg: float
    platform_angle_deg: float
    accel_ms2: tuple[float, float]
    earth_rate_dph: tuple[float, float, float]
    z_tilt_deg: float
    g_ms2: float
    latitude_deg: float
    dus_delay_s: float
    dus_noise_v: float
    knob_zero_v_per_turn: float
    knob_scale_per_turn: float
    knob_targets: Mapping[str, float]
    seed: int
    t_s: float
    accel_volts: tuple[float, float]
    dus_volts: tuple[float, float]
    attitude_deg: tuple[float, float, float]
    mount: tuple[str, str] | None
    introduced_delay_s: float
    introduced_noise_v: float
    air_temperature_c: float
    pressure_kpa: float
    humidity_pct: float
    spindle_tilt_deg: tuple[float, float]
    """In the device's XZ and YZ planes, as the head sets the spindle vertical."""
    knobs: Mapping[str, float]
    mirror_azimuth_deg: float
    head_angle_deg: float


def _floats(registers: list[int], start: int, count: int) -> list[float]:
    return [registers_to_float(registers[start + 2 * i], registers[start + 2 * i + 1]) for i in range(count)]


class SimControl:
    """A client of the simulator's sim-control unit. Link failures raise `DriverError` naming
    ``instrument`` and ``host:port unit``; bad arguments raise ValueError before anything is sent."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 502,
        unit: int = DEFAULT_UNIT,
        timeout_s: float = 1.0,
        *,
        instrument: str = "sim_control",
    ) -> None:
        self.host, self.port, self.unit = host, port, unit
        self._link = ModbusLink(instrument, host=host, port=port, unit=unit, timeout_s=timeout_s)

    @property
    def where(self) -> str:
        return self._link.where

    def identity(self) -> str:
        return self._link.read_text(IDENTITY_ADDRESS, IDENTITY_REGISTERS)

    def close(self) -> None:
        self._link.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    # ------------------------------------------------------------ settings
    def set_attitude(self, psi_deg: float, theta_deg: float, phi_deg: float) -> None:
        """Place the device at Euler–Krylov angles (degrees), in one write."""
        angles = (psi_deg, theta_deg, phi_deg)
        if not all(math.isfinite(a) for a in angles):
            raise ValueError(f"the attitude must be finite angles, not {angles}")
        registers = [r for a in angles for r in float_to_registers(a)]
        self._link.write_registers(
            C_ATTITUDE,
            registers,
            idempotent=True,
            sent=f"write ATTITUDE (registers 0-5) = {psi_deg:g}°, {theta_deg:g}°, {phi_deg:g}°",
        )

    def attitude(self) -> tuple[float, float, float]:
        psi, theta, phi = _floats(self._link.read_holding_registers(C_ATTITUDE, 6), 0, 3)
        return psi, theta, phi

    def mount(self, axis: str, pointing: str) -> None:
        """Mount the device with ``axis`` (accel_x, accel_y, dus_x, dus_y) pointing ``pointing``."""
        if axis not in MOUNT_AXES or pointing not in POINTINGS:
            raise ValueError(
                f"mount takes an axis of {MOUNT_AXES} and a pointing of {POINTINGS}, not {axis!r}, {pointing!r}"
            )
        if axis.startswith("accel") != (pointing in ("horizontal", "up", "down")):
            raise ValueError(
                f"{axis} cannot be pointed {pointing}: an accelerometer axis is horizontal, up or "
                "down, a ДУС axis north, south, east or west"
            )
        codes = [MOUNT_AXES.index(axis) + 1, POINTINGS.index(pointing) + 1]
        self._link.write_registers(
            C_MOUNT, codes, idempotent=True, sent=f"write MOUNT (registers 6-7) = {codes} ({axis} {pointing})"
        )

    def set_conditions(self, delay_s: float, noise_v: float) -> None:
        """The introduced ДУС delay (s) and noise rms (V, both channels), in one write."""
        for what, value in (("delay", delay_s), ("noise", noise_v)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"the introduced ДУС {what} must be a non-negative number, not {value!r}")
        registers = float_to_registers(delay_s) + float_to_registers(noise_v)
        self._link.write_registers(
            C_DELAY,
            registers,
            idempotent=True,
            sent=f"write DELAY_S, NOISE_V (registers 8-11) = {delay_s:g} s, {noise_v:g} V",
        )

    def conditions(self) -> tuple[float, float]:
        """The introduced ДУС delay (s) and noise (V)."""
        delay, noise = _floats(self._link.read_holding_registers(C_DELAY, 4), 0, 2)
        return delay, noise

    def set_head_angle(self, angle_deg: float) -> None:
        """Turn the dividing head to ``angle_deg`` (the device turns about its Z by the difference)."""
        if not math.isfinite(angle_deg):
            raise ValueError(f"the dividing head's angle must be a finite number of degrees, not {angle_deg!r}")
        self._link.write_registers(
            C_HEAD_ANGLE,
            float_to_registers(angle_deg),
            idempotent=True,
            sent=f"write HEAD_ANGLE_DEG (registers {C_HEAD_ANGLE}-{C_HEAD_ANGLE + 1}) = {angle_deg:g}°",
        )

    def head_angle(self) -> float:
        return _floats(self._link.read_holding_registers(C_HEAD_ANGLE, 2), 0, 1)[0]

    def knob(self, name: str) -> float:
        address = self._knob_address(name)
        return _floats(self._link.read_holding_registers(address, 2), 0, 1)[0]

    def set_knob(self, name: str, position: float) -> None:
        address = self._knob_address(name)
        if not math.isfinite(position):
            raise ValueError(f"a knob position must be a finite number of turns, not {position!r}")
        self._link.write_registers(
            address,
            float_to_registers(position),
            idempotent=True,
            sent=f"write KNOB {name} (registers {address}-{address + 1}) = {position:g}",
        )

    def turn_knob(self, name: str, turns: float) -> float:
        """Turn a knob by ``turns`` from where it is; returns the new position."""
        position = self.knob(name) + turns
        self.set_knob(name, position)
        return position

    @staticmethod
    def _knob_address(name: str) -> int:
        if name not in KNOBS:
            raise ValueError(f"no trim resistor {name!r}; the resistors are {', '.join(KNOBS)}")
        return C_KNOBS + 2 * list(KNOBS).index(name)

    # --------------------------------------------------------------- truth
    def truth(self) -> SimTruth:
        """The truth registers and the settings, in two reads."""
        t = self._link.read_input_registers(0, T_INPUT_COUNT)
        h = self._link.read_holding_registers(0, C_HOLDING_COUNT)
        f = _floats(t, 0, T_KNOB_TARGETS // 2)
        tail = _floats(t, T_SEED + 2, 11)
        names = list(KNOBS)
        targets = dict(zip(names, _floats(t, T_KNOB_TARGETS, len(names)), strict=True))
        knobs = dict(zip(names, _floats(h, C_KNOBS, len(names)), strict=True))
        axis_code, pointing_code = h[C_MOUNT], h[C_MOUNT + 1]
        mount = (
            (MOUNT_AXES[axis_code - 1], POINTINGS[pointing_code - 1])
            if 1 <= axis_code <= len(MOUNT_AXES) and 1 <= pointing_code <= len(POINTINGS)
            else None
        )
        psi, theta, phi, delay, noise = _floats(h, 0, 3) + _floats(h, C_DELAY, 2)
        return SimTruth(
            eps_n_deg=f[0],
            x_azimuth_deg=f[1],
            platform_angle_deg=f[2],
            accel_ms2=(f[3], f[4]),
            earth_rate_dph=(f[5], f[6], f[7]),
            z_tilt_deg=f[8],
            g_ms2=f[9],
            latitude_deg=f[10],
            dus_delay_s=f[11],
            dus_noise_v=f[12],
            knob_zero_v_per_turn=f[13],
            knob_scale_per_turn=f[14],
            knob_targets=targets,
            seed=(t[T_SEED] << 16) | t[T_SEED + 1],
            t_s=tail[0],
            accel_volts=(tail[1], tail[2]),
            dus_volts=(tail[3], tail[4]),
            attitude_deg=(psi, theta, phi),
            mount=mount,
            introduced_delay_s=delay,
            introduced_noise_v=noise,
            air_temperature_c=tail[6],
            pressure_kpa=tail[7],
            humidity_pct=tail[8],
            spindle_tilt_deg=(tail[9], tail[10]),
            knobs=knobs,
            mirror_azimuth_deg=tail[5],
            head_angle_deg=_floats(h, C_HEAD_ANGLE, 1)[0],
        )


def seeded_rng(seed: int, purpose: str) -> np.random.Generator:
    """A generator for one purpose (``stand``, ``operator``) of a simulator seeded with ``seed``."""
    return np.random.default_rng([seed & 0xFFFFFFFF, _SEED_TAGS[purpose]])


TRIM_TURNS_LIMIT = 100.0


def _check_lang(lang: str) -> None:
    if lang not in LANGS:
        raise ValueError(f"lang must be one of {sorted(LANGS)}, not {lang!r}")


def _identity(kind: str, serial: str | None, control: SimControl) -> str:
    """``simulator: <kind>``, after checking that the simulator answers (DriverError if not)."""
    control.identity()
    return f"simulator: {kind}" + (f", s/n {serial}" if serial else "")


class SimStand(ManualStand):
    """The KPA-5 stand on the simulator: the manual stand's conversation, then the attitude the stand
    was actually set to goes into the simulator.

    The operator sets the stand to the verniers' resolution, so the actual position is the angles
    reported (confirmed nominal, or read) plus an error uniform within ±``psi_resolution_arcmin``
    (Ψ) and ±``tilt_resolution_arcmin`` (Θ, Φ). `set_position` returns what the operator reported, not
    the truth: that error is part of what the test measures. The error generator is seeded with
    ``seed``, or by default from the simulator's own seed. ``last_actual`` keeps the angles applied.
    """

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        host: str = "127.0.0.1",
        port: int = 502,
        unit: int = DEFAULT_UNIT,
        timeout_s: float = 1.0,
        psi_resolution_arcmin: float = 3.0,
        tilt_resolution_arcmin: float = 6.0,
        seed: int | None = None,
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        super().__init__(
            name,
            operator,
            psi_resolution_arcmin=psi_resolution_arcmin,
            tilt_resolution_arcmin=tilt_resolution_arcmin,
            serial=serial,
            lang=lang,
        )
        self.control = SimControl(host, port, unit, timeout_s, instrument=name)
        self._seed = seed
        self._rng: np.random.Generator | None = None
        self.last_actual: tuple[float, float, float] | None = None

    def identity(self) -> str:
        return _identity(self.kind, self.serial, self.control)

    def close(self) -> None:
        self.control.close()

    def set_position(self, psi_deg: float, theta_deg: float, phi_deg: float) -> StandPosition:
        reported = super().set_position(psi_deg, theta_deg, phi_deg)
        rng = self._generator()
        actual = (
            reported.psi_deg + rng.uniform(-1.0, 1.0) * self.psi_resolution_deg,
            reported.theta_deg + rng.uniform(-1.0, 1.0) * self.theta_resolution_deg,
            reported.phi_deg + rng.uniform(-1.0, 1.0) * self.phi_resolution_deg,
        )
        self.control.set_attitude(actual[0] % 360.0, actual[1], actual[2])
        self.last_actual = (actual[0] % 360.0, actual[1], actual[2])
        return reported

    def _generator(self) -> np.random.Generator:
        if self._rng is None:
            seed = self._seed if self._seed is not None else self.control.truth().seed
            self._rng = seeded_rng(seed, "stand")
        return self._rng

    def established(self) -> dict[str, Any]:
        """The attitude the stand was actually set to (`drivers.protocols.Restorable`)."""
        return {"attitude_deg": list(self.last_actual if self.last_actual is not None else self.control.attitude())}

    def reestablish(self, state: Mapping[str, Any]) -> None:
        """The stand back where it was, its setting error included (a resumed run's simulator)."""
        psi, theta, phi = (float(angle) for angle in state["attitude_deg"])
        self.control.set_attitude(psi, theta, phi)
        self.last_actual = (psi, theta, phi)


class SimDividingHead(ManualDividingHead):
    """The dividing head on the simulator: the manual head's conversation, then the mounting applied.

    `mount` asks the operator as the manual head does, then sends the mount command. Setting the
    spindle vertical levels the device (Z down, its azimuth kept) but for the spindle's own residual
    tilt (the model's ``spindle_tilt_xz_deg``/``spindle_tilt_yz_deg``, which the quadrant then shows);
    the horizontal spindle leaves the
    attitude to the mounts that follow; `set_angle` asks as the manual head does, then turns the
    simulated head to the angle the operator reported, which turns the device about the spindle
    (`drivers.sim.model.DeviceModel.set_head_angle_deg`). The head's own reading error is not
    simulated: stage 2 sights the reference after each setting, so the error it measures does not
    depend on it.
    """

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        host: str = "127.0.0.1",
        port: int = 502,
        unit: int = DEFAULT_UNIT,
        timeout_s: float = 1.0,
        accuracy_arcsec: float | None = None,
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        super().__init__(name, operator, accuracy_arcsec=accuracy_arcsec, serial=serial, lang=lang)
        self.control = SimControl(host, port, unit, timeout_s, instrument=name)

    def identity(self) -> str:
        return _identity(self.kind, self.serial, self.control)

    def close(self) -> None:
        self.control.close()

    def set_spindle(self, orientation: Literal["vertical", "horizontal"]) -> None:
        super().set_spindle(orientation)
        if orientation == "vertical":
            truth = self.control.truth()
            self.control.set_attitude(truth.x_azimuth_deg, *truth.spindle_tilt_deg)

    def mount(
        self,
        axis: MountAxis,
        pointing: Pointing,
    ) -> None:
        manual_mount = getattr(super(), "mount", None)
        if manual_mount is not None:
            manual_mount(axis, pointing)
        self.control.mount(axis, pointing)

    def set_angle(self, angle_deg: float) -> float:
        reported = super().set_angle(angle_deg)
        self.control.set_head_angle(reported)
        return reported

    def established(self) -> dict[str, Any]:
        """The device's attitude on the head and the head's angle (`drivers.protocols.Restorable`):
        where a spindle setting, a mount or a turn left it depends on where it was before."""
        return {"attitude_deg": list(self.control.attitude()), "head_angle_deg": self.control.head_angle()}

    def reestablish(self, state: Mapping[str, Any]) -> None:
        """The head at its angle, then the device at its attitude (the turn of the head moves it)."""
        if "head_angle_deg" in state:
            self.control.set_head_angle(float(state["head_angle_deg"]))
        psi, theta, phi = (float(angle) for angle in state["attitude_deg"])
        self.control.set_attitude(psi, theta, phi)


class _SimInstrument:
    """A simulated instrument with no manual base: a station name, an operator and the control link."""

    kind = "instrument"

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        host: str = "127.0.0.1",
        port: int = 502,
        unit: int = DEFAULT_UNIT,
        timeout_s: float = 1.0,
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        _check_lang(lang)
        self.name, self.operator, self.serial, self.lang = name, operator, serial, lang
        self.control = SimControl(host, port, unit, timeout_s, instrument=name)

    def identity(self) -> str:
        return _identity(self.kind, self.serial, self.control)

    def close(self) -> None:
        self.control.close()

    def _text(self, key: str, **values: object) -> str:
        return text(f"sim.{key}", self.lang, **values)


class SimConditions(_SimInstrument):
    """The ДУС conditions of stage 2 on the simulator: set directly, the operator is told."""

    kind = "ДУС signal conditions"

    def apply(self, delay_s: float, noise_v: float) -> dict[str, float]:
        """Introduce ``delay_s`` and ``noise_v`` on the simulator; returns them as applied."""
        self.control.set_conditions(delay_s, noise_v)
        shown = {"delay": quantity(delay_s, "s", self.lang), "noise": quantity(noise_v, "V", self.lang)}
        self.operator.show(self._text("conditions", **shown))
        return {"delay_s": float(delay_s), "noise_v": float(noise_v)}


class SimTrims(_SimInstrument):
    """The trim resistors of stage 1 on the simulator: the operator is asked how many turns to turn
    (a person at ``--sim`` has no screwdriver), and the knob in the simulator is turned by that."""

    kind = "trim resistors"
    _sensitivity: tuple[float, float] | None = None
    """What one turn of a zero and of a scale knob does, read from the simulator once."""

    def trim(self, resistor: str, value: float, low: float | None, high: float | None, unit: str) -> None:
        """One trim action of an adjust loop; the caller reads again."""
        if resistor not in KNOBS:
            raise ValueError(f"{self.name}: no trim resistor {resistor!r}; the resistors are {', '.join(KNOBS)}")
        label = term("resistor", resistor, self.lang)
        target = trim_target(low, high, unit, self.lang)
        value_shown = quantity(value, unit, self.lang)
        self.operator.show(self._text("trim_reading", resistor=label, value=value_shown, target=target))
        zero_v, scale = self._knob_sensitivity()
        effect = (
            self._text("zero_effect", volts=shown_number(zero_v, "V", self.lang))
            if KNOBS[resistor][1] == "zero"
            else self._text("scale_effect", percent=decimal(100.0 * scale, 2, self.lang))
        )
        turns = self.operator.ask_number(
            self._text("trim_turns", resistor=label, effect=effect),
            "turn",
            -TRIM_TURNS_LIMIT,
            TRIM_TURNS_LIMIT,
            key=f"trim.{resistor}",
        )
        position = self.control.turn_knob(resistor, turns)
        self.operator.show(
            self._text(
                "turned", resistor=label, turns=decimal(turns, 2, self.lang), position=decimal(position, 2, self.lang)
            )
        )

    def established(self) -> dict[str, Any]:
        """Every knob's position, in turns (`drivers.protocols.Restorable`)."""
        return {"knobs": dict(self.control.truth().knobs)}

    def reestablish(self, state: Mapping[str, Any]) -> None:
        """The knobs back where the trims left them (a fresh simulator starts them elsewhere)."""
        for name, position in state["knobs"].items():
            self.control.set_knob(name, float(position))

    def _knob_sensitivity(self) -> tuple[float, float]:
        if self._sensitivity is None:
            truth = self.control.truth()
            self._sensitivity = (truth.knob_zero_v_per_turn, truth.knob_scale_per_turn)
        return self._sensitivity


__all__ = [
    "DEFAULT_UNIT",
    "SimConditions",
    "SimControl",
    "SimDividingHead",
    "SimStand",
    "SimTrims",
    "SimTruth",
    "seeded_rng",
]
