"""A simulated operator: answers every prompt from the simulator's truth, with a person's errors.

`SimulatedOperator` satisfies `drivers.protocols.Operator`. It talks to the simulator only through
the sim-control Modbus unit (`drivers.sim.control.SimControl`), so it works from another process
than the simulator's. It answers by the question's ``key``:

====================================  ======================================================
``gyrocompass.azimuth``               the true azimuth of the normal of the mirror on the platform
                                      (the simulator's ``MIRROR_AZIMUTH_DEG``: its attitude, the
                                      platform angle ε and tilt, its mirror's offset), with
                                      an error drawn as the station states the gyrocompass's accuracy:
                                      normal with σ = ``accuracy_arcsec``, or rectangular with that
                                      half-width (``accuracy_distribution``); in [0, 360)
``quadrant.angle``                    the Z axis' deviation from the vertical (or, with Z near
                                      horizontal, from the horizontal): 0 for a level mount, plus
                                      a normal error of σ = ``quadrant_accuracy_arcsec``
``quadrant.angle.xz`` / ``.yz``       the Z axis' deviation from the vertical in the device's XZ or
                                      YZ plane (`drivers.sim.geometry.plane_tilts_deg`), plus the
                                      same error
``ambient.air_temperature_c``         the simulated room's air temperature, pressure and humidity
(``.pressure_kpa``, ``.humidity_pct``) as its thermometer, barometer and hygrometer show them: to
                                      0.1 °C, 0.1 kPa and 1 %
``stand.psi`` / ``.theta`` / ``.phi``  the true stand angle read on its vernier: rounded to the
(also ``stand.read.*``)               vernier's resolution (3′ Ψ, 6′ Θ Φ)
``trim.<resistor>``                   turns = (knob target − knob) × a human factor uniform in
                                      ``human_factor`` (default 0.7 … 1.05), to 0.01 turn: the
                                      adjust loop takes a few tries and converges
``dus_conditions.delay_s/noise_v``    the conditions introduced on the simulator
``engine.on_error`` / ``engine.paused`` / ``engine.on_fail``  ``abort`` / ``retry`` / ``next``
anything else                         a confirmation: yes; a number or an angle: the midpoint of
                                      the limits, else the one limit given, else 0; a choice: the
                                      first; text: ``simulated operator``
====================================  ======================================================

Every answer is clamped into the question's limits. Questions, answers and messages are kept in
``transcript`` (the `drivers.operator.TranscriptEntry` records the other operators keep), and echoed
to ``stream`` when ``verbose``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import TextIO, TypeVar

import numpy as np

from drivers.operator import Lang, TranscriptEntry
from drivers.sim.control import DEFAULT_UNIT, SimControl, seeded_rng
from drivers.sim.geometry import plane_tilts_deg
from drivers.sim.sensors import KNOBS

_T = TypeVar("_T")
_STAND_RESOLUTION_ARCMIN = {"psi": 3.0, "theta": 6.0, "phi": 6.0}
_AMBIENT_DIGITS = {"air_temperature_c": 1, "pressure_kpa": 1, "humidity_pct": 0}
_QUADRANT_PLANES = {"quadrant.angle.xz": 0, "quadrant.angle.yz": 1}
"""The quadrant's key in a plane → which of `plane_tilts_deg` it reads."""
_CHOICES = {"engine.on_error": "abort", "engine.paused": "retry", "engine.on_fail": "next"}
# the simulator's own words for a certificate's distribution (drivers.manual has the executive's)
_ACCURACY_DISTRIBUTIONS = ("normal", "rectangular")


def _wrap_360(angle_deg: float) -> float:
    wrapped = math.fmod(angle_deg, 360.0)
    wrapped = wrapped + 360.0 if wrapped < 0.0 else wrapped
    return 0.0 if wrapped >= 360.0 else wrapped


def _clamp(value: float, low: float | None, high: float | None) -> float:
    if low is not None and value < low:
        return low
    if high is not None and value > high:
        return high
    return value


def _default_number(low: float | None, high: float | None) -> float:
    if low is not None and high is not None:
        return (low + high) / 2.0
    return low if low is not None else high if high is not None else 0.0


class SimulatedOperator:
    """An operator that does what it is told and reads the simulator's truth (see the module doc).

    Give a `SimControl` (``control``) or where the simulator listens (``host``, ``port``, ``unit``).
    ``seed`` (default: the simulator's seed) seeds the reading errors and the human factor.
    """

    def __init__(
        self,
        control: SimControl | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 502,
        unit: int = DEFAULT_UNIT,
        timeout_s: float = 1.0,
        seed: int | None = None,
        accuracy_arcsec: float = 10.0,
        accuracy_distribution: str = "rectangular",
        quadrant_accuracy_arcsec: float = 5.0,
        human_factor: tuple[float, float] = (0.7, 1.05),
        lang: Lang = "en",
        verbose: bool = False,
        stream: TextIO | None = None,
    ) -> None:
        self._owns_control = control is None
        self.control = (
            control if control is not None else SimControl(host, port, unit, timeout_s, instrument="simulated operator")
        )
        self.accuracy_arcsec = accuracy_arcsec
        if accuracy_distribution not in _ACCURACY_DISTRIBUTIONS:
            raise ValueError(
                f"the gyrocompass's accuracy is {' or '.join(_ACCURACY_DISTRIBUTIONS)}, not {accuracy_distribution!r}"
            )
        self.accuracy_distribution = accuracy_distribution
        self.quadrant_accuracy_arcsec = quadrant_accuracy_arcsec
        low, high = human_factor
        if not 0 < low <= high:
            raise ValueError(f"the human factor is a range 0 < low ≤ high, not {human_factor}")
        self.human_factor = human_factor
        self.lang, self.verbose = lang, verbose
        self._stream = stream
        self._seed = seed
        self._rng = seeded_rng(seed, "operator") if seed is not None else None
        self.transcript: list[TranscriptEntry] = []

    @property
    def shown(self) -> list[str]:
        """The messages shown so far, in order."""
        return [entry.prompt for entry in self.transcript if entry.kind == "show"]

    def close(self) -> None:
        if self._owns_control:
            self.control.close()

    # ------------------------------------------------------------ protocol
    def confirm(self, prompt: str, *, key: str | None = None) -> bool:
        return self._answer("confirm", prompt, True, key)

    def ask_number(
        self, prompt: str, unit: str, low: float | None = None, high: float | None = None, *, key: str | None = None
    ) -> float:
        if key is not None and key.startswith("trim."):
            value = self._trim_turns(key.removeprefix("trim."))
        elif key in ("dus_conditions.delay_s", "dus_conditions.noise_v"):
            delay, noise = self.control.conditions()
            value = delay if key.endswith("delay_s") else noise
        elif key is not None and key.startswith("ambient.") and key.removeprefix("ambient.") in _AMBIENT_DIGITS:
            quantity = key.removeprefix("ambient.")
            value = round(float(getattr(self.control.truth(), quantity)), _AMBIENT_DIGITS[quantity])
        else:
            value = _default_number(low, high)
        return self._answer("number", prompt, _clamp(value, low, high), key)

    def ask_angle(
        self, prompt: str, low_deg: float | None = None, high_deg: float | None = None, *, key: str | None = None
    ) -> float:
        if key == "gyrocompass.azimuth":
            value = _wrap_360(self.control.truth().mirror_azimuth_deg + self._gyrocompass_error_deg())
        elif key == "quadrant.angle":
            tilt = self.control.truth().z_tilt_deg
            deviation = tilt if tilt <= 45.0 else abs(90.0 - tilt) if tilt <= 135.0 else 180.0 - tilt
            value = deviation + self._normal(self.quadrant_accuracy_arcsec / 3600.0)
        elif (key or "") in _QUADRANT_PLANES:
            tilts = plane_tilts_deg(self.control.truth().attitude_deg)
            value = tilts[_QUADRANT_PLANES[key or ""]] + self._normal(self.quadrant_accuracy_arcsec / 3600.0)
        elif key is not None and key.removeprefix("stand.").removeprefix("read.") in _STAND_RESOLUTION_ARCMIN:
            value = self._vernier(key.removeprefix("stand.").removeprefix("read."))
        else:
            value = _default_number(low_deg, high_deg)
        return self._answer("angle", prompt, _clamp(value, low_deg, high_deg), key)

    def ask_choice(self, prompt: str, choices: Sequence[str], *, key: str | None = None) -> str:
        if not choices:
            raise ValueError("ask_choice needs at least one choice")
        wanted = _CHOICES.get(key or "")
        return self._answer("choice", prompt, wanted if wanted is not None and wanted in choices else choices[0], key)

    def ask_text(self, prompt: str, *, key: str | None = None) -> str:
        return self._answer("text", prompt, "simulated operator", key)

    def show(self, message: str) -> None:
        self.transcript.append(TranscriptEntry("show", message))
        self._echo(message)

    def show_reading(
        self, label: str, value: float, unit: str, low: float | None = None, high: float | None = None
    ) -> None:
        limits = (
            ""
            if low is None and high is None
            else (f" [{'' if low is None else f'{low:g}'} … {'' if high is None else f'{high:g}'}]")
        )
        line = f"{label}: {value:.6g} {unit}{limits}"
        self.transcript.append(TranscriptEntry("reading", line, value=value))
        self._echo(line)

    # ------------------------------------------------------------- answers
    def _answer(self, kind: str, prompt: str, value: _T, key: str | None) -> _T:
        self.transcript.append(TranscriptEntry(kind, prompt, answer=value, value=value, key=key))
        self._echo(f"{prompt} → {value}")
        return value

    def _echo(self, line: str) -> None:
        if self.verbose:
            stream = self._stream if self._stream is not None else sys.stdout
            stream.write(f"[simulated operator] {line}\n")
            stream.flush()

    def _generator(self) -> np.random.Generator:
        if self._rng is None:
            self._rng = seeded_rng(self.control.truth().seed, "operator")
        return self._rng

    def _normal(self, sigma: float) -> float:
        return float(self._generator().normal(0.0, sigma)) if sigma > 0 else 0.0

    def _gyrocompass_error_deg(self) -> float:
        """One error of the gyrocompass, as its certificate states the distribution."""
        limit_deg = self.accuracy_arcsec / 3600.0
        if self.accuracy_distribution == "rectangular":
            return float(self._generator().uniform(-limit_deg, limit_deg)) if limit_deg > 0 else 0.0
        return self._normal(limit_deg)

    def _trim_turns(self, resistor: str) -> float:
        if resistor not in KNOBS:
            return 0.0
        truth = self.control.truth()
        factor = float(self._generator().uniform(*self.human_factor))
        return round((truth.knob_targets[resistor] - truth.knobs[resistor]) * factor, 2)

    def _vernier(self, angle: str) -> float:
        psi, theta, phi = self.control.truth().attitude_deg
        true_deg = {"psi": psi, "theta": theta, "phi": phi}[angle]
        step = _STAND_RESOLUTION_ARCMIN[angle] / 60.0
        read = round(true_deg / step) * step
        return _wrap_360(read) if angle == "psi" else read
