"""The instruments read and set by hand: the 1Г17 gyrocompass, the KPA-5 stand, the optical quadrant,
the dividing head, the ДУС signal conditions and the trim resistors.

Each wraps an `Operator`: the procedure calls a method as it would on an electronic instrument, and
the operator is told what to do and types what they read. The accuracy of each reading is kept as an
attribute so the uncertainty budget can use it.

The questions carry these keys, by which a simulated operator answers: ``gyrocompass.azimuth``;
``stand.set`` (confirm), then ``stand.psi``, ``stand.theta``, ``stand.phi`` (vernier readings);
``quadrant.angle`` (``quadrant.angle.xz``, ``quadrant.angle.yz`` in a plane); ``dividing_head.spindle``, ``dividing_head.mount``, ``dividing_head.angle``
(confirm), then ``dividing_head.reading``; ``dus_conditions.set`` (confirm), then
``dus_conditions.delay_s``, ``dus_conditions.noise_v``; ``trim.<resistor>`` (confirm).
"""

from __future__ import annotations

import math

from drivers.angles import format_dms
from drivers.operator import OperatorAbort, limits_text, shown_number
from drivers.protocols import Operator, StandPosition
from drivers.texts import LANGS, Lang, Said, quantity, said, term, text
from drivers.vocabulary import (
    POINTINGS,
    QUADRANT_PLANES,
    SENSORS,
    SPINDLES,
    Pointing,
    QuadrantPlane,
    Sensor,
    Spindle,
)

PSI_RANGE_DEG = (0.0, 360.0)
THETA_RANGE_DEG = (-40.0, 40.0)
PHI_RANGE_DEG = (-50.0, 50.0)
ACCURACY_DISTRIBUTIONS = ("normal", "rectangular")
"""How a certificate states an accuracy: a standard deviation, or the half-width of a limit."""

VERNIER_PLAUSIBLE = 5.0
"""A vernier reading more than this many times the vernier's accuracy from the setting is asked again."""


def _wrap_360(angle_deg: float) -> float:
    """The angle in [0°, 360°); a tiny negative angle maps to 0, never to 360."""
    wrapped = math.fmod(angle_deg, 360.0)
    wrapped = wrapped + 360.0 if wrapped < 0.0 else wrapped
    return 0.0 if wrapped >= 360.0 else wrapped


def _check_range(name: str, what: str, value_deg: float, limits_deg: tuple[float, float]) -> None:
    low, high = limits_deg
    if not low <= value_deg <= high:
        raise ValueError(f"{name}: {what} = {value_deg:g}° is outside the range {low:g}° … {high:g}°")


def trim_target(low: float | None, high: float | None, unit: str, lang: str) -> str:
    """The limits a trim aims at, as the operator is told them."""
    if low is not None and high is not None:
        return limits_text(low, high, unit, lang)
    if low is not None:
        return f"≥ {shown_number(low, unit, lang)}"
    return f"≤ {shown_number(high, unit, lang)}" if high is not None else "—"


class _ManualInstrument:
    """What every hand-read instrument has: a station name, an operator, a kind and a serial number."""

    kind = "instrument"

    def __init__(self, name: str, operator: Operator, *, serial: str | None = None, lang: Lang = "en") -> None:
        if lang not in LANGS:
            raise ValueError(f"lang must be one of {sorted(LANGS)}, not {lang!r}")
        self.name, self.operator, self.serial, self.lang = name, operator, serial, lang

    def identity(self) -> str:
        return f"manual: {self.kind}" + (f", s/n {self.serial}" if self.serial else "")

    def close(self) -> None:
        """Nothing to release: the instrument is the operator's eyes and hands."""

    def _text(self, key: str, **values: object) -> str:
        """The prompt ``manual.<key>`` in the instrument's language; the prompts name the instrument in
        words, so they carry no station name."""
        return text(f"manual.{key}", self.lang, **values)

    def _confirm_or_abort(self, prompt: str, key: str) -> None:
        """For a step the run cannot do without: not confirming it stops the run."""
        if not self.operator.confirm(prompt, key=key):
            raise OperatorAbort(f"{self.name}: {self._text('declined', prompt=prompt)}")


class ManualGyrocompass(_ManualInstrument):
    """The 1Г17 gyrocompass sighting the mirror on the platform: the azimuth of the mirror's normal,
    entered by hand.

    The normal lies ``mirror_offset_deg`` (δ_m, nominally 90°: along OY_П) from the platform's X_П,
    counted from X toward Y; the device's azimuth follows from the reading and the platform angle at
    the sighting (`app.maths.reference`, docs/conventions.md). ``accuracy_arcsec`` is the certificate's
    figure: a standard deviation σ when ``accuracy_distribution`` is ``normal``, the half-width of a
    rectangular distribution when it is ``rectangular`` (the default: a limit of error with nothing
    known inside it).
    """

    kind = "1Г17 gyrocompass"

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        mirror_offset_deg: float = 90.0,
        accuracy_arcsec: float = 10.0,
        accuracy_distribution: str = "rectangular",
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        super().__init__(name, operator, serial=serial, lang=lang)
        if accuracy_distribution not in ACCURACY_DISTRIBUTIONS:
            raise ValueError(
                f"{name}: accuracy_distribution is {' or '.join(ACCURACY_DISTRIBUTIONS)}, not {accuracy_distribution!r}"
            )
        self.mirror_offset_deg, self.accuracy_arcsec = mirror_offset_deg, accuracy_arcsec
        self.accuracy_distribution = accuracy_distribution

    def read_azimuth_deg(self) -> float:
        """The azimuth of the mirror normal as read on the gyrocompass, in [0°, 360°)."""
        return _wrap_360(self.operator.ask_angle(self._text("azimuth"), *PSI_RANGE_DEG, key="gyrocompass.azimuth"))


class ManualStand(_ManualInstrument):
    """The KPA-5 stand, set and read on its verniers by the operator.

    ``psi_resolution_arcmin`` and ``tilt_resolution_arcmin`` (Θ and Φ) are the vernier resolutions,
    ±3′ and ±6′ by the method.
    """

    kind = "KPA-5 stand"

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        psi_resolution_arcmin: float = 3.0,
        tilt_resolution_arcmin: float = 6.0,
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        super().__init__(name, operator, serial=serial, lang=lang)
        self.psi_resolution_arcmin = psi_resolution_arcmin
        self.tilt_resolution_arcmin = tilt_resolution_arcmin

    @property
    def psi_resolution_deg(self) -> float:
        return self.psi_resolution_arcmin / 60.0

    @property
    def theta_resolution_deg(self) -> float:
        return self.tilt_resolution_arcmin / 60.0

    @property
    def phi_resolution_deg(self) -> float:
        return self.tilt_resolution_arcmin / 60.0

    def set_position(self, psi_deg: float, theta_deg: float, phi_deg: float) -> StandPosition:
        """Have the operator set the stand; the nominal angles if confirmed, else the vernier readings.

        A reading more than `VERNIER_PLAUSIBLE` times its vernier's accuracy from the setting is asked
        again with the difference shown; one the operator confirms is kept, and the difference is
        given in the position's ``remarks`` (a deviation the protocol reports)."""
        _check_range(self.name, "Ψ", psi_deg, PSI_RANGE_DEG)
        _check_range(self.name, "Θ", theta_deg, THETA_RANGE_DEG)
        _check_range(self.name, "Φ", phi_deg, PHI_RANGE_DEG)
        prompt = self._text(
            "stand_set", psi=format_dms(psi_deg, 0), theta=format_dms(theta_deg, 0), phi=format_dms(phi_deg, 0)
        )
        if self.operator.confirm(prompt, key="stand.set"):
            return StandPosition(_wrap_360(psi_deg), theta_deg, phi_deg, from_verniers=False)
        remarks: list[Said] = []
        psi = _wrap_360(self._vernier("Ψ", "psi", psi_deg, PSI_RANGE_DEG, self.psi_resolution_deg, remarks))
        theta = self._vernier("Θ", "theta", theta_deg, THETA_RANGE_DEG, self.theta_resolution_deg, remarks)
        phi = self._vernier("Φ", "phi", phi_deg, PHI_RANGE_DEG, self.phi_resolution_deg, remarks)
        return StandPosition(psi, theta, phi, from_verniers=True, remarks=tuple(remarks))

    def _vernier(
        self,
        symbol: str,
        angle: str,
        set_deg: float,
        range_deg: tuple[float, float],
        accuracy_deg: float,
        remarks: list[Said],
    ) -> float:
        """One vernier reading, asked again while it is implausibly far from the setting and the
        operator does not confirm it."""
        limit_deg = VERNIER_PLAUSIBLE * accuracy_deg
        while True:
            read_deg = self.operator.ask_angle(self._text("stand_read", angle=symbol), *range_deg, key=f"stand.{angle}")
            difference_deg = read_deg - set_deg
            if angle == "psi":
                difference_deg = (difference_deg + 180.0) % 360.0 - 180.0
            if abs(difference_deg) <= limit_deg:
                return read_deg
            shown = {
                "angle": symbol,
                "read": format_dms(read_deg, 0),
                "set": format_dms(set_deg, 0),
                "difference": format_dms(difference_deg, 0),
                "limit": format_dms(limit_deg, 0),
            }
            if self.operator.confirm(self._text("stand_far", **shown), key=f"stand.far.{angle}"):
                remarks.append(said("manual.stand_deviation", **shown))
                return read_deg


class ManualQuadrant(_ManualInstrument):
    """The optical quadrant: an angle read by eye, used to check verticality and level.

    ``accuracy_arcsec`` is the certificate value from the station file (None when not given).
    """

    kind = "optical quadrant"

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        accuracy_arcsec: float | None = None,
        range_deg: tuple[float, float] = (-180.0, 180.0),
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        super().__init__(name, operator, serial=serial, lang=lang)
        self.accuracy_arcsec, self.range_deg = accuracy_arcsec, range_deg

    def read_angle_deg(self, subject: str | None = None, plane: QuadrantPlane | None = None) -> float:
        """The quadrant reading; ``subject`` names what is measured (e.g. "the spindle") in the prompt,
        ``plane`` the device's plane the quadrant is laid in (``xz``, ``yz``), asked by its own key
        (``quadrant.angle.xz``) so the two readings of a verticality are told apart."""
        if plane is not None and plane not in QUADRANT_PLANES:
            raise ValueError(
                f"{self.name}: the quadrant is laid in the plane {' or '.join(QUADRANT_PLANES)}, not {plane!r}"
            )
        shown = term("subject", subject, self.lang) if subject else None
        prompt = self._text("quadrant_of", subject=shown) if shown else self._text("quadrant")
        if plane is None:
            return self.operator.ask_angle(prompt, *self.range_deg, key="quadrant.angle")
        prompt = self._text("quadrant_plane", reading=prompt, plane=plane.upper())
        return self.operator.ask_angle(prompt, *self.range_deg, key=f"quadrant.angle.{plane}")


class ManualDividingHead(_ManualInstrument):
    """The two-axis optical dividing head: spindle vertical or horizontal, and a spindle angle.

    ``accuracy_arcsec`` is the certificate value from the station file (None when not given).
    """

    kind = "optical dividing head"

    def __init__(
        self,
        name: str,
        operator: Operator,
        *,
        accuracy_arcsec: float | None = None,
        serial: str | None = None,
        lang: Lang = "en",
    ) -> None:
        super().__init__(name, operator, serial=serial, lang=lang)
        self.accuracy_arcsec = accuracy_arcsec

    def set_spindle(self, orientation: Spindle) -> None:
        """Have the operator set the spindle; raises OperatorAbort if they do not confirm it."""
        if orientation not in SPINDLES:
            raise ValueError(f"{self.name}: the spindle is vertical or horizontal, not {orientation!r}")
        orientation_words = term("spindle", orientation, self.lang)
        self._confirm_or_abort(self._text("spindle", orientation=orientation_words), "dividing_head.spindle")

    def mount(
        self,
        axis: Sensor,
        pointing: Pointing,
    ) -> None:
        """Have the operator mount the device with a sensitive axis pointing a given way (stage 1)."""
        if axis not in SENSORS or pointing not in POINTINGS:
            raise ValueError(
                f"{self.name}: mount takes an axis of {SENSORS} and a pointing of "
                f"{POINTINGS}, not {axis!r}, {pointing!r}"
            )
        prompt = self._text("mount", axis=term("axis", axis, self.lang), pointing=term("pointing", pointing, self.lang))
        self._confirm_or_abort(prompt, "dividing_head.mount")

    def set_angle(self, angle_deg: float) -> float:
        """Have the operator turn the head; the nominal angle if confirmed, else the angle read."""
        if self.operator.confirm(self._text("head_set", angle=format_dms(angle_deg, 0)), key="dividing_head.angle"):
            return _wrap_360(angle_deg)
        return _wrap_360(self.operator.ask_angle(self._text("head_read"), 0.0, 360.0, key="dividing_head.reading"))


class ManualConditions(_ManualInstrument):
    """The ДУС signal conditions of the stage 2 experiments (delay, noise), introduced by hand."""

    kind = "ДУС signal conditions"

    def apply(self, *, delay_s: float, noise_v: float) -> dict[str, float]:
        """Have the operator introduce the conditions; the nominal values if confirmed, else those set."""
        if self.operator.confirm(
            self._text(
                "conditions_set", delay=quantity(delay_s, "s", self.lang), noise=quantity(noise_v, "V", self.lang)
            ),
            key="dus_conditions.set",
        ):
            return {"delay_s": delay_s, "noise_v": noise_v}
        delay = self.operator.ask_number(self._text("delay"), "s", 0.0, key="dus_conditions.delay_s")
        noise = self.operator.ask_number(self._text("noise"), "V", 0.0, key="dus_conditions.noise_v")
        return {"delay_s": delay, "noise_v": noise}


class ManualTrims(_ManualInstrument):
    """The trim resistors of stage 1 (ПТНА, УПДУС, ПТНД), turned by the operator in an adjust loop."""

    kind = "trim resistors"

    def trim(self, resistor: str, value: float, low: float | None, high: float | None, unit: str) -> None:
        """Tell the operator which way to trim ``resistor`` and wait until they have; the caller reads
        again. Not confirming stops the run (OperatorAbort)."""
        label = term("resistor", resistor, self.lang)
        direction = (
            "raise" if low is not None and value < low else "lower" if high is not None and value > high else "hold"
        )
        self.operator.show(
            self._text(
                "trim",
                resistor=label,
                value=quantity(value, unit, self.lang),
                direction=self._text(direction),
                target=trim_target(low, high, unit, self.lang),
            )
        )
        self._confirm_or_abort(self._text("trimmed", resistor=label), f"trim.{resistor}")
