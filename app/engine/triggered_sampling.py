"""The ДУС signal sampled at known platform angles: the drive's sampling output triggers the voltmeter
each time ε crosses a multiple of a step, and readings and angles are paired by their order.

The PC's clock plays no part: the voltmeter takes reading k on pulse k, the drive counts its pulses
and knows where it started and stopped, so reading k belongs to the k-th multiple of the step beyond
the start (`drivers.modbus_platform.pulse_angles_deg`). What stays between the pulse and the reading
— the drive's output latency, the voltmeter's integration window, the ДУС delay τ — shifts every
reading of a direction along the rotation by one angle, opposite in the two directions: the
bidirectional fit cancels it with the delay (`app.maths.harmonic`).

Per direction the voltmeter is armed for the pulses certain to come while the platform covers its
target travel (any stretch of L degrees holds at least ⌊L/step⌋ multiples), and read once the
platform has stopped: a 34401A holds 512 readings, and its FETCh? waits until all of them are taken,
so one direction is one batch. The step is the finest the voltmeter follows at the speed and its
memory holds for one direction, and divides the turn, so every turn samples the same angles.
"""

from __future__ import annotations

import math

from app.engine.sampling import LEAD_FRACTION
from drivers.errors import DriverError
from drivers.protocols import Direction, TriggeredVoltmeter
from drivers.texts import Said, render, said, said_term


class SamplingStepError(ValueError):
    """No step of the sampling output suits the series and the voltmeter."""


def sampling_step_deg(speed_dps: float, turns: float, trigger_interval_s: float, reading_memory: int) -> float:
    """360°/m for the largest whole m with a step at least the angle turned in one trigger interval and
    a direction's pulses (360°·turns / step) no more than the memory holds."""
    least_deg = max(speed_dps * trigger_interval_s, 360.0 * turns / reading_memory)
    divisions = math.floor(360.0 / least_deg * (1.0 + 1e-12))
    if divisions < 1:
        raise SamplingStepError(
            f"at {speed_dps:g} °/s the voltmeter needs {least_deg:.4g}° between triggers, more than a turn: "
            "turn slower or integrate for less (nplc)"
        )
    return 360.0 / divisions


class TriggeredSampler:
    """The readings of one series, direction by direction (a `drivers.protocols.SamplingLegs`).

    A failing voltmeter does not stop the series (the comparator's εN stands without it): its error
    is kept in ``error`` and the sampling ends there.
    """

    def __init__(
        self, voltmeter: TriggeredVoltmeter, step_deg: float, lead_fraction: float = LEAD_FRACTION, lang: str = "en"
    ) -> None:
        self.voltmeter, self.step_deg, self.lead_fraction, self.lang = voltmeter, step_deg, lead_fraction, lang
        self.error: DriverError | None = None
        self.problem: str | None = None
        """A mismatch between pulses and readings (not an instrument error)."""
        self.problem_said: Said | None = None
        """What ``problem`` says (`drivers.texts.said`)."""
        self._armed: dict[Direction, tuple[int, float]] = {}
        self._readings: list[tuple[Direction, float, float]] = []

    def leg_starting(self, direction: Direction, target_deg: float) -> None:
        if self.error is not None or self.problem is not None:
            return
        count = math.floor(target_deg / self.step_deg * (1.0 + 1e-12))
        try:
            self.voltmeter.arm_external(count)
        except DriverError as error:
            self.error = error
            return
        self._armed[direction] = (count, target_deg)

    def leg_stopped(self, direction: Direction, pulse_angles_deg: list[float]) -> None:
        armed = self._armed.pop(direction, None)
        if armed is None or self.error is not None:
            return
        count, target_deg = armed
        if len(pulse_angles_deg) < count:
            self.problem_said = said(
                "sampling.too_few_pulses",
                pulses=len(pulse_angles_deg),
                direction=said_term("direction", direction),
                count=count,
            )
            self.problem = render(self.problem_said, self.lang)
            self._reset_voltmeter()
            return
        try:
            volts = self.voltmeter.fetch_readings(count)
        except DriverError as error:
            self.error = error
            return
        lead_deg = self.lead_fraction * target_deg
        for k, (angle_deg, value) in enumerate(zip(pulse_angles_deg, volts)):
            if k * self.step_deg >= lead_deg:
                self._readings.append((direction, angle_deg, value))

    def _reset_voltmeter(self) -> None:
        try:
            self.voltmeter.configure()
        except DriverError as error:
            self.error = error

    def paired(self) -> tuple[list[str], list[float], list[float]]:
        """(direction, angle_deg, volts) of every reading kept, forward then reverse."""
        return (
            [d for d, _, _ in self._readings],
            [a for _, a, _ in self._readings],
            [v for _, _, v in self._readings],
        )
