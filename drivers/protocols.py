"""What the executive needs of an instrument, as small structural protocols: one per role of the
bench (`ROLES`, by station name), and `SafeState` for what the teardown makes safe.

A driver is anything that satisfies its role's protocol (a protocol restates the signatures its
drivers implement: that is the contract, not a copy to merge); the station checks that it does when it
opens it, and the engine depends on the protocol, never on a concrete driver class (the style of
bluesky's `protocols.py`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, runtime_checkable

from drivers.vocabulary import Pointing, QuadrantPlane, Sa1Position, Sensor, Spindle

Direction = Literal["fwd", "rev"]
Slope = Literal["up", "down"]


@dataclass(frozen=True)
class ComparatorEvent:
    """One comparator trip: the platform angle ε at the trip, the signal's slope and the rotation."""

    direction: Direction
    slope: Slope
    angle_deg: float


@dataclass(frozen=True)
class SeriesProgress:
    """Where a running series is: for progress displays and the time it still needs."""

    direction: Direction
    travel_deg: float
    target_deg: float
    angle_deg: float
    events: int
    remaining_s: float | None
    read_at_s: float | None = None
    """time.monotonic() when the angle was read (the middle of the exchange), where the driver knows."""


@dataclass(frozen=True)
class StandPosition:
    """Where the KPA-5 stand was set: the nominal angles if the operator confirmed them, else the
    vernier readings (``from_verniers``)."""

    psi_deg: float
    theta_deg: float
    phi_deg: float
    from_verniers: bool
    remarks: tuple[dict[str, Any], ...] = ()
    """What the record must say about the setting (`drivers.texts.said`): a vernier reading far from it
    that the operator confirmed (a deviation)."""


@runtime_checkable
class Identified(Protocol):
    def identity(self) -> str:
        """The instrument's own identity (``*IDN?`` reply, module id) for the records."""


@runtime_checkable
class Closable(Protocol):
    def close(self) -> None: ...


@runtime_checkable
class Instrument(Identified, Closable, Protocol):
    """What every instrument of a station is: it names itself for the records, and it closes."""


@runtime_checkable
class SafeState(Protocol):
    """An instrument the teardown puts in a safe state, whatever ended the run or the step.

    ``safe_priority`` orders the teardown, lowest first: 0 for what moves (the platform stops
    before anything else is touched), 1 for what routes signals (SA1 back to «a», the
    accelerometers). A failure of one is told and the others are still made safe."""

    safe_priority: int

    def make_safe(self) -> None: ...


@runtime_checkable
class Restorable(Protocol):
    """An instrument that reports the physical state it has established and can set that state back
    exactly: a simulated one, whose world a fresh simulator does not have (the device's attitude, its
    trim knobs). A resumed run then goes on in the state an uninterrupted one would be in. Without
    it, resume calls the action that set the state again (a manual instrument asks the operator)."""

    def established(self) -> dict[str, Any]:
        """The state now, as JSON-able data for `reestablish`."""

    def reestablish(self, state: Mapping[str, Any]) -> None: ...


@runtime_checkable
class Voltmeter(Identified, Closable, Protocol):
    def read_volts(self, samples: int = 1) -> list[float]:
        """``samples`` readings in volts, taken by the instrument in one trigger."""


@runtime_checkable
class Switch(Identified, Closable, Protocol):
    """SA1: position ``"a"`` routes the accelerometers to the voltmeters, ``"omega"`` the ДУС."""

    def set_position(self, position: Sa1Position) -> None: ...

    def position(self) -> Sa1Position: ...


@runtime_checkable
class Platform(Identified, Closable, Protocol):
    def angle_deg(self) -> float: ...

    def stop(self) -> None: ...

    def run_series(
        self,
        turns: float,
        speed_dps: float,
        progress: Callable[[SeriesProgress], None] | None = None,
        *,
        on_event: Callable[[ComparatorEvent], None] | None = None,
    ) -> list[ComparatorEvent]:
        """``turns`` turns forward then as many back at ``speed_dps``; the events in time order, each
        also given to ``on_event`` as it is read."""


@runtime_checkable
class Gyrocompass(Identified, Closable, Protocol):
    """The 1Г17 gyrocompass, sighted on the mirror fixed on the platform."""

    mirror_offset_deg: float
    """δ_m: the mirror normal's angle from the platform's X_П, counted from X toward Y."""

    def read_azimuth_deg(self) -> float:
        """The mirror normal's azimuth as read on the gyrocompass."""


@runtime_checkable
class Stand(Identified, Closable, Protocol):
    """The KPA-5 stand that sets the device's Euler–Krylov angles."""

    def set_position(self, psi_deg: float, theta_deg: float, phi_deg: float) -> StandPosition: ...


@runtime_checkable
class Quadrant(Identified, Closable, Protocol):
    """The optical quadrant: a deviation from the vertical or the level."""

    def read_angle_deg(self, subject: str | None = None, plane: QuadrantPlane | None = None) -> float:
        """The reading; ``plane`` (the device's XZ or YZ) where the quadrant is laid in one."""


@runtime_checkable
class DividingHead(Identified, Closable, Protocol):
    """The optical dividing head the device is mounted on for stages 1 and 2."""

    def set_spindle(self, orientation: Spindle) -> None: ...

    def mount(self, axis: Sensor, pointing: Pointing) -> None:
        """The device mounted with a sensor's axis pointing ``pointing``."""

    def set_angle(self, angle_deg: float) -> float:
        """The head turned to ``angle_deg``; the angle it was actually set to."""


@runtime_checkable
class Conditions(Identified, Closable, Protocol):
    """What introduces the ДУС signal's conditions of stage 2: a delay and a noise."""

    def apply(self, *, delay_s: float, noise_v: float) -> dict[str, float]:
        """The conditions as applied: ``delay_s``, ``noise_v``."""


@runtime_checkable
class Trims(Identified, Closable, Protocol):
    """The trim resistors of stage 1, turned in an adjust loop."""

    def trim(self, resistor: str, value: float, low: float | None, high: float | None, unit: str) -> None:
        """One trim of ``resistor`` toward the limits, from the reading ``value``; the caller reads again."""


ROLES: Mapping[str, type] = {
    "voltmeter_x": Voltmeter,
    "voltmeter_y": Voltmeter,
    "sa1": Switch,
    "platform": Platform,
    "gyrocompass": Gyrocompass,
    "stand": Stand,
    "quadrant": Quadrant,
    "dividing_head": DividingHead,
    "dus_conditions": Conditions,
    "trims": Trims,
}
"""Station name → the protocol its driver must satisfy."""


def lacks(driver: object, role: type) -> list[str]:
    """The methods of ``role`` that ``driver`` does not have (none: it fills the role)."""
    return [name for name in dir(role) if not name.startswith("_") and not callable(getattr(driver, name, None))]


@runtime_checkable
class TriggeredVoltmeter(Voltmeter, Protocol):
    """A voltmeter that takes readings on external trigger pulses into its memory (the 34401A's Ext
    Trig input, wired to the platform's sampling output)."""

    reading_memory: int
    """How many readings its memory holds (512 on the 34401A)."""

    def trigger_interval_s(self) -> float:
        """The shortest interval between triggers it is given."""

    def arm_external(self, count: int) -> None:
        """Wait for ``count`` triggers, one reading each."""

    def fetch_readings(self, count: int) -> list[float]:
        """The ``count`` readings taken since it was armed, in the order of the triggers."""

    def configure(self) -> None:
        """Reset it and set it up again (it no longer waits for triggers)."""


class SamplingLegs(Protocol):
    """What takes the readings of a series sampled on the platform's trigger pulses: told before
    each direction starts and, once it has stopped, at which angles the pulses fell (in order)."""

    step_deg: float

    def leg_starting(self, direction: Direction, target_deg: float) -> None: ...

    def leg_stopped(self, direction: Direction, pulse_angles_deg: list[float]) -> None: ...


@runtime_checkable
class SamplingPlatform(Platform, Protocol):
    """A platform drive with a sampling output: a trigger pulse each time ε crosses a multiple of a step."""

    def run_series(
        self,
        turns: float,
        speed_dps: float,
        progress: Callable[[SeriesProgress], None] | None = None,
        *,
        on_event: Callable[[ComparatorEvent], None] | None = None,
        sampling: SamplingLegs | None = None,
    ) -> list[ComparatorEvent]: ...


@runtime_checkable
class Operator(Protocol):
    """The one small interface through which instruments and the engine talk to the operator.

    ``key`` names what is asked in a machine-readable way (``"gyrocompass.azimuth"``,
    ``"stand.set"``, ``"trim.ptna_x_zero"``, ``"engine.on_error"``): a person never sees it, but a
    simulated operator answers by it and the web console picks its widget by it.
    """

    def confirm(self, prompt: str, *, key: str | None = None) -> bool:
        """Show ``prompt`` and wait for the operator; False means the operator declined."""

    def ask_number(
        self, prompt: str, unit: str, low: float | None = None, high: float | None = None, *, key: str | None = None
    ) -> float: ...

    def ask_angle(
        self, prompt: str, low_deg: float | None = None, high_deg: float | None = None, *, key: str | None = None
    ) -> float:
        """An angle in degrees, typed as decimal degrees or as ``° ′ ″``."""

    def ask_choice(self, prompt: str, choices: Sequence[str], *, key: str | None = None) -> str: ...

    def ask_text(self, prompt: str, *, key: str | None = None) -> str:
        """Free text (a reason, a note); may be empty."""

    def show(self, message: str) -> None: ...

    def show_reading(
        self, label: str, value: float, unit: str, low: float | None = None, high: float | None = None
    ) -> None:
        """Show a live reading (an adjust loop, the platform angle) with its limits."""
