"""The bench's vocabulary: the names the station file, the procedures, the drivers, the database and
the protocols share, each defined once.

It lives at the bottom of the import graph (it imports nothing of the project), in `drivers` because
both the drivers (the hand-read instruments name the sensors and the trims) and the whole of `app`
may import it, and `app` → `drivers` is the direction of dependence. `drivers/sim/` keeps a copy of
its own on purpose: the simulator is the independent truth the executive is tested against, so it
must not learn the bench's words from the code under test.
"""

from __future__ import annotations

from typing import Literal, get_args

InstrumentName = Literal[
    "voltmeter_x",
    "voltmeter_y",
    "sa1",
    "platform",
    "gyrocompass",
    "stand",
    "quadrant",
    "dividing_head",
    "dus_conditions",
    "trims",
]
INSTRUMENTS: tuple[InstrumentName, ...] = get_args(InstrumentName)
"""The station names of the bench's instruments, in the order a station file lists them."""

VOLTMETERS: tuple[InstrumentName, ...] = ("voltmeter_x", "voltmeter_y")
"""ЦВX and ЦВY: they read the accelerometers through SA1 «a» and the ДУС channels through «ω»."""

Sa1Position = Literal["a", "omega"]
SA1_POSITIONS: tuple[Sa1Position, ...] = get_args(Sa1Position)
"""«a» routes the accelerometers to the voltmeters, «ω» the ДУС channels."""

Sensor = Literal["accel_x", "accel_y", "dus_x", "dus_y"]
SENSORS: tuple[Sensor, ...] = get_args(Sensor)
"""The sensor axes: the two accelerometers and the two ДУС channels (calibrated, mounted, trimmed)."""

Pointing = Literal["horizontal", "up", "down", "north", "south", "east", "west"]
POINTINGS: tuple[Pointing, ...] = get_args(Pointing)
"""Where a sensor axis is pointed on the dividing head: an accelerometer level, up or down; a ДУС
channel to a cardinal direction."""

Spindle = Literal["vertical", "horizontal"]
SPINDLES: tuple[Spindle, ...] = get_args(Spindle)

QuadrantPlane = Literal["xz", "yz"]
QUADRANT_PLANES: tuple[QuadrantPlane, ...] = get_args(QuadrantPlane)
"""The device's planes a verticality is checked in, two orthogonal ones: XZ (a tilt about Y, as a
pitch) and YZ (about X, as a roll)."""

Quantity = Literal["zero", "scale"]
QUANTITIES: tuple[Quantity, ...] = get_args(Quantity)
"""What a calibration determines of a sensor: its zero offset and its scale factor."""

Resistor = Literal[
    "ptna_x_zero", "ptna_x_scale", "ptna_y_zero", "ptna_y_scale", "updus_x", "updus_y", "ptnd_x", "ptnd_y"
]
RESISTORS: tuple[Resistor, ...] = get_args(Resistor)
"""The trim resistors of stage 1, by the names procedures use (their words: `drivers.texts`)."""
