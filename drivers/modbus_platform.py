"""The rotating platform's drive over Modbus: runs an εN series and collects the comparator trips.

Register map: see `drivers.sim.modbus_server` (the simulator implements the same map).

Why it is built this way:

* A direction is done when TRAVEL reaches the target, never by the clock: a real drive's speed is
  not exact, and the simulator may run faster than real time. The drive itself stops there (TARGET):
  a stop decided by the driver's polling would come a poll and a reply late, more on a slow line or
  after a retry, and the platform would turn past its turns and trip the comparator again (in the
  simulator at 1000×, a millisecond of scheduling is a second of turning). The target is the n
  turns and ``overrun_deg`` more: the comparator trips k = h + l past a zero crossing of the ДУС
  signal (l = τ·speed, its lag; h the angle the signal takes to get past the hysteresis), so a
  crossing near where the series started would trip only after the drive had stopped, at the
  standstill angle, which is no reading; a direction would lose that trip, and a one-turn series
  its only pair, unless the overrun is at least 2h + l (docs/instruments.md).
* The drive's FIFO holds only 64 trips; each poll reads the whole status and up to 16 events in one
  request, then acknowledges what it read by the sequence number of the newest event taken
  (EVENT_ACK: "everything up to s is taken"). Reads and acknowledgements are both idempotent, so
  both are retried after a timeout: a retried read shows the same events under the same numbers,
  and an event already taken (by number) is never handed over again; a repeated acknowledgement
  drops nothing more. An overflow (STATUS bit 3) means lost trips: the series fails.
* Whatever happens (a DriverError, KeyboardInterrupt, an exception in a callback) the platform is
  stopped before `run_series` returns.
* Trips reach ``on_event`` as they are read, so a caller storing them loses nothing when a series
  fails midway; the failure is a `SeriesError` (a `DriverError`) carrying the events read so far.
* With ``sampling`` (`drivers.protocols.SamplingLegs`) the drive's sampling output is set to its step
  (SAMPLE_STEP) for the series and off after it. Before each direction the angle is read and the
  sampler told (it arms the voltmeter); once the drive has stopped, SAMPLE_COUNT is read and the
  angle of every pulse given: the multiples of the step beyond the start angle, as many as were
  counted, checked against where the platform stopped (`pulse_angles_deg`). No clock is involved.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Self

from drivers.errors import DriverError
from drivers.modbus_link import ModbusLink, float_to_registers, identify, registers_to_float
from drivers.protocols import ComparatorEvent, Direction, SamplingLegs, SeriesProgress
from drivers.texts import said, said_significant

RUN, DIRECTION, SPEED, EVENT_ACK, SAMPLE_STEP, TARGET = 0, 1, 2, 4, 5, 7
ANGLE, TRAVEL, STATUS, EVENT_COUNT, EVENTS = 0, 2, 4, 5, 6
EVENT_REGISTERS, EVENT_SLOTS = 4, 16
SAMPLE_COUNT = EVENTS + EVENT_REGISTERS * EVENT_SLOTS
SAMPLE_COUNT_MODULUS = 65536
EVENT_SEQ = SAMPLE_COUNT + 1
POLL_REGISTERS = EVENT_SEQ + 1
SEQ_MODULUS = 0x10000
STATUS_ROTATING, STATUS_AT_SPEED, STATUS_FAULT, STATUS_OVERFLOW = 1, 2, 4, 8


@dataclass(frozen=True)
class PlatformStatus:
    """The drive's status registers in engineering units."""

    angle_deg: float
    travel_deg: float
    rotating: bool
    at_speed: bool
    fault: bool
    overflow: bool
    events_waiting: int
    first_event_seq: int = 0
    """EVENT_SEQ: the sequence number of the oldest waiting event (modulo 65536)."""
    read_at_s: float | None = None
    """time.monotonic() at the middle of the request that read these registers."""


class SeriesError(DriverError):
    """A series failed; ``events`` holds the comparator events read before the failure."""

    def __init__(self, cause: DriverError, events: Iterable[ComparatorEvent]) -> None:
        super().__init__(cause.instrument, cause.port_said, cause.reason_said, sent=cause.sent_said)
        self.events = list(events)


class ModbusPlatform:
    """The platform drive as a `drivers.protocols.Platform`, over Modbus TCP or RTU.

    ``poll_interval_s``: the longest pause between polls while rotating (shorter near the target).
    ``stall_timeout_s``: how long TRAVEL may stand still while RUN=1, or the drive take to stop.
    ``settle_s``: after the final stop, how long to wait for trips of the lagging ДУС signal.
    ``overrun_deg``: how far past its n turns each direction goes (module doc): at least 2h + l, h the
    hysteresis as an angle of the signal, l the ДУС's lag as travel (the simulated bench needs 18°
    in stage 3's most tilted positions, 11° in stage 2; 30° by default).
    Made safe (`drivers.protocols.SafeState`) by stopping, before anything else.
    """

    safe_priority = 0

    def __init__(
        self,
        name: str = "platform",
        *,
        host: str | None = None,
        port: int | str | None = None,
        baudrate: int = 19200,
        parity: str = "E",
        stopbits: int = 1,
        unit: int = 1,
        timeout_s: float = 1.0,
        poll_interval_s: float = 0.05,
        stall_timeout_s: float = 10.0,
        settle_s: float = 0.2,
        overrun_deg: float = 30.0,
        on_event: Callable[[ComparatorEvent], None] | None = None,
    ) -> None:
        if not (math.isfinite(overrun_deg) and overrun_deg >= 0):
            raise ValueError(f"{name}: overrun_deg is a number of degrees ≥ 0, not {overrun_deg!r}")
        self.name = name
        self.poll_interval_s = poll_interval_s
        self.stall_timeout_s = stall_timeout_s
        self.settle_s = settle_s
        self.overrun_deg = overrun_deg
        self.on_event = on_event
        self._link = ModbusLink(
            name,
            host=host,
            port=port,
            baudrate=baudrate,
            parity=parity,
            stopbits=stopbits,
            unit=unit,
            timeout_s=timeout_s,
        )

    @property
    def where(self) -> str:
        return self._link.where

    # -------------------------------------------------------------- simple
    def identity(self) -> str:
        """See `drivers.modbus_link.identify`; the link is proven by the status poll a series makes."""
        return identify(self._link, self._poll)

    def angle_deg(self) -> float:
        registers = self._link.read_input_registers(ANGLE, 2)
        return self._checked_angle(registers_to_float(*registers), "ANGLE")

    def status(self) -> PlatformStatus:
        return self._poll()[0]

    def stop(self) -> None:
        self._link.write_register(
            RUN, 0, idempotent=True, sent=said("modbus.write_named", name="RUN", address=RUN, value=0)
        )

    def make_safe(self) -> None:
        self.stop()

    def close(self) -> None:
        self._link.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    # -------------------------------------------------------------- series
    def run_series(
        self,
        turns: float,
        speed_dps: float,
        progress: Callable[[SeriesProgress], None] | None = None,
        *,
        on_event: Callable[[ComparatorEvent], None] | None = None,
        sampling: SamplingLegs | None = None,
    ) -> list[ComparatorEvent]:
        """``turns`` turns forward then as many back at ``speed_dps`` (each ``overrun_deg`` more);
        the events in time order.

        ``on_event`` (default: the constructor's) is called with each event as it is read. The
        progress reports give ``travel_deg`` along the current direction (0 → ``target_deg``).
        ``sampling`` takes the readings on the drive's trigger pulses (module doc).
        """
        if not (math.isfinite(turns) and turns > 0):
            raise ValueError(f"turns must be a positive number, not {turns!r}")
        if not (math.isfinite(speed_dps) and speed_dps > 0):
            raise ValueError(f"speed must be a positive number of °/s, not {speed_dps!r}")
        if sampling is not None and not (math.isfinite(sampling.step_deg) and sampling.step_deg > 0):
            raise ValueError(f"the sampling step must be a positive number of degrees, not {sampling.step_deg!r}")
        target = float_to_registers(360.0 * turns + self._overrun_deg(sampling))
        series = _Series(registers_to_float(*target), 360.0 * turns, progress, on_event or self.on_event)
        try:
            self.stop()
            self._discard_stale_events()
            self._write_float_pair(
                "SPEED", SPEED, float_to_registers(speed_dps), said("modbus.speed", speed=said_significant(speed_dps))
            )
            self._write_float_pair("TARGET", TARGET, target, f"{series.target_deg:g}°")
            step_deg = self._set_sample_step(sampling.step_deg) if sampling is not None else 0.0
            for direction in ("fwd", "rev"):
                if sampling is None:
                    self._turn(series, direction)
                else:
                    self._sampled_turn(series, direction, sampling, step_deg)
                self._settle(series)
            if sampling is not None:
                self._set_sample_step(0.0)
        except DriverError as exc:
            error = SeriesError(exc, series.events)
            self._stop_noting_failure(error)
            raise error from exc
        except BaseException as exc:
            self._stop_noting_failure(exc)
            raise
        return series.events

    def _overrun_deg(self, sampling: SamplingLegs | None) -> float:
        """``overrun_deg``; for a sampled series, up to half a step past a multiple of the step.

        A direction runs from one end to the other by 360°·turns plus the overrun, and the step
        divides the turn: with an overrun that is a whole number of steps, both ends of a direction
        lie on multiples whenever one does (a series started at 0°, the simulator's rest), and the
        pulse count cannot tell the float32 ends apart: the angles of a whole direction came out
        one step off (`pulse_angles_deg`). Half a step off, at most one end is ever near a multiple.
        """
        if sampling is None:
            return self.overrun_deg
        step_deg = registers_to_float(*float_to_registers(sampling.step_deg))
        return (math.ceil(self.overrun_deg / step_deg) + 0.5) * step_deg

    def _set_sample_step(self, step_deg: float) -> float:
        """SAMPLE_STEP; the step as the drive holds it (float32), which sets where its pulses fall."""
        registers = float_to_registers(step_deg)
        self._write_float_pair("SAMPLE_STEP", SAMPLE_STEP, registers, f"{step_deg:g}°")
        return registers_to_float(*registers)

    def _write_float_pair(self, name: str, address: int, registers: list[int], value: object) -> None:
        """A float32 setting in its two holding registers, said by the register's name and its value."""
        self._link.write_registers(
            address,
            registers,
            idempotent=True,
            sent=said("modbus.write_named_pair", name=name, first=address, last=address + 1, value=value),
        )

    def _sampled_turn(self, series: _Series, direction: Direction, sampling: SamplingLegs, step_deg: float) -> None:
        """One direction with the sampling output on: the sampler armed before, the pulses' angles after."""
        start_deg = self.angle_deg()
        sampling.leg_starting(direction, series.turns_deg)
        self._turn(series, direction)
        count = self._link.read_input_registers(SAMPLE_COUNT, 1)[0]
        travel_deg = series.stop_travel_deg
        try:
            angles = pulse_angles_deg(direction, start_deg, travel_deg, count, step_deg)
        except ValueError as error:
            raise self._link.error(str(error), sent=said("modbus.read_input_one", address=SAMPLE_COUNT)) from None
        sampling.leg_stopped(direction, angles)

    def _turn(self, series: _Series, direction: Direction) -> None:
        """One direction: start, follow TRAVEL to the target (where the drive stops by itself) while
        draining events, then RUN=0 and wait for the drive to report it has stopped (so a successful
        series ends with the platform stopped, whatever the drive made of TARGET)."""
        self._link.write_register(
            DIRECTION,
            int(direction == "rev"),
            idempotent=True,
            sent=said("modbus.write_named", name="DIRECTION", address=DIRECTION, value=int(direction == "rev")),
        )
        self._link.write_register(
            RUN, 1, idempotent=True, sent=said("modbus.write_named", name="RUN", address=RUN, value=1)
        )
        started = last_moved = time.monotonic()
        best_deg = 0.0
        while True:
            status, waiting = self._poll_and_take(series)
            now = time.monotonic()
            travel_deg = status.travel_deg if direction == "fwd" else -status.travel_deg
            rate_dps = travel_deg / (now - started) if travel_deg > 0 and now > started else None
            series.report(status, direction, travel_deg, rate_dps)
            if travel_deg >= series.target_deg:
                break
            if travel_deg < -_WRONG_WAY_DEG:
                raise self._link.error(
                    f"TRAVEL {status.travel_deg:.3f}° while rotating {direction}: the drive turns the wrong way",
                    sent=_POLL_SENT,
                )
            if not status.rotating and travel_deg > 0:
                raise self._link.error(
                    f"the platform stopped at {travel_deg:.3f}° of {series.target_deg:g}° "
                    f"{direction} without being told to",
                    sent=_POLL_SENT,
                )
            if travel_deg > best_deg:
                best_deg, last_moved = travel_deg, now
            elif now - last_moved > self.stall_timeout_s:
                raise self._link.error(
                    f"TRAVEL stuck at {status.travel_deg:.3f}° for {self.stall_timeout_s:g} s "
                    f"while rotating {direction} (target {series.target_deg:g}°)",
                    sent=said("modbus.write_named", name="RUN", address=RUN, value=1),
                )
            if not waiting:
                ahead_s = (series.target_deg - travel_deg) / rate_dps if rate_dps else self.poll_interval_s
                time.sleep(min(self.poll_interval_s, max(ahead_s, 0.0)))
        self.stop()
        self._wait_stopped(series, direction)

    def _wait_stopped(self, series: _Series, direction: Direction) -> None:
        deadline = time.monotonic() + self.stall_timeout_s
        while True:
            status, waiting = self._poll_and_take(series)
            if not status.rotating:
                series.stopped(direction, status.angle_deg)
                series.stop_travel_deg = status.travel_deg
                return
            if time.monotonic() > deadline:
                raise self._link.error(
                    f"still rotating {self.stall_timeout_s:g} s after RUN=0",
                    sent=said("modbus.write_named", name="RUN", address=RUN, value=0),
                )
            if not waiting:
                time.sleep(self.poll_interval_s)

    def _settle(self, series: _Series) -> None:
        """Collect the trips still due after a stop (the ДУС signal lags the platform), before the
        reverse direction starts too: a trip due after the stop then comes at the standstill angle and
        is dropped, never taken, late, for a trip of the reverse direction at an angle it turned to."""
        time.sleep(self.settle_s)
        for _ in range(_DRAIN_POLLS):
            if not self._poll_and_take(series)[1]:
                return
        raise self._fifo_does_not_drain()

    def _stop_noting_failure(self, pending: BaseException) -> None:
        """Stop after a failure; if even that fails, say so on the first error instead of hiding it."""
        try:
            self.stop()
        except DriverError as exc:
            pending.add_note(f"stopping the platform afterwards failed too: {exc}")

    def _discard_stale_events(self) -> None:
        """Drop trips left in the FIFO by whatever ran before, read or not: they belong to no series."""
        for _ in range(_DRAIN_POLLS):
            status, _events = self._poll()
            if not status.events_waiting:
                return
            self._acknowledge((status.first_event_seq + status.events_waiting - 1) % SEQ_MODULUS)
        raise self._fifo_does_not_drain()

    def _fifo_does_not_drain(self) -> DriverError:
        return self._link.error(
            f"EVENT_COUNT still not 0 after {_DRAIN_POLLS} reads and acknowledgements of a stopped platform",
            sent=_POLL_SENT,
        )

    # ------------------------------------------------------------- polling
    def _poll(self) -> tuple[PlatformStatus, list[ComparatorEvent]]:
        """Status and the oldest waiting events (up to 16), in one request."""
        before_s = time.monotonic()
        r = self._link.read_input_registers(0, POLL_REGISTERS)
        read_at_s = (before_s + time.monotonic()) / 2.0
        status = PlatformStatus(
            angle_deg=self._checked_angle(registers_to_float(r[ANGLE], r[ANGLE + 1]), "ANGLE"),
            travel_deg=registers_to_float(r[TRAVEL], r[TRAVEL + 1]),
            rotating=bool(r[STATUS] & STATUS_ROTATING),
            at_speed=bool(r[STATUS] & STATUS_AT_SPEED),
            fault=bool(r[STATUS] & STATUS_FAULT),
            overflow=bool(r[STATUS] & STATUS_OVERFLOW),
            events_waiting=r[EVENT_COUNT],
            first_event_seq=r[EVENT_SEQ],
            read_at_s=read_at_s,
        )
        if not math.isfinite(status.travel_deg):
            raise self._link.error(f"garbled reply: TRAVEL = {status.travel_deg}", sent=_POLL_SENT)
        events = []
        for j in range(min(status.events_waiting, EVENT_SLOTS)):
            base = EVENTS + EVENT_REGISTERS * j
            slope, rev = r[base + 2], r[base + 3]
            if slope not in (0, 1) or rev not in (0, 1):
                raise self._link.error(f"garbled reply: event {j} has slope {slope}, direction {rev}", sent=_POLL_SENT)
            angle = self._checked_angle(registers_to_float(r[base], r[base + 1]), f"event {j} angle")
            events.append(
                ComparatorEvent(direction="rev" if rev else "fwd", slope="up" if slope else "down", angle_deg=angle)
            )
        return status, events

    def _poll_and_take(self, series: _Series) -> tuple[PlatformStatus, bool]:
        """Poll, check the alarms, hand over the events not taken before, acknowledge them.

        Returns the status and whether more events are waiting than one poll could read.
        """
        status, events = self._poll()
        if status.fault:
            raise self._link.error(said("driver.drive_fault"), sent=_POLL_SENT)
        if status.overflow:
            raise self._link.error(said("driver.fifo_overflow"), sent=_POLL_SENT)
        if events:
            numbered = [((status.first_event_seq + j) % SEQ_MODULUS, event) for j, event in enumerate(events)]
            fresh = [(seq, event) for seq, event in numbered if series.is_new(seq)]
            series.take([event for _, event in fresh])
            if fresh:
                series.taken_through = fresh[-1][0]
            if series.taken_through is not None:
                self._acknowledge(series.taken_through)
        return status, status.events_waiting > len(events)

    def _acknowledge(self, seq: int) -> None:
        self._link.write_register(
            EVENT_ACK,
            seq,
            idempotent=True,
            sent=said("modbus.write_named", name="EVENT_ACK", address=EVENT_ACK, value=seq),
        )

    def _checked_angle(self, angle_deg: float, what: str) -> float:
        # float32 rounds angles just below 360° up to 360.0
        if not (math.isfinite(angle_deg) and 0.0 <= angle_deg <= 360.0):
            raise self._link.error(f"garbled reply: {what} = {angle_deg}", sent=_POLL_SENT)
        return angle_deg % 360.0


_POLL_SENT = said("modbus.read_input", first=0, last=POLL_REGISTERS - 1)
# acknowledging everything waiting empties a stopped platform's FIFO at once; trips of the lagging
# ДУС signal may follow, but more polls than this mean acknowledging does not work
_DRAIN_POLLS = 8
# a trip this close to where the platform stood still was recorded at the standstill (float32 angles)
_STANDSTILL_DEG = 1e-3
# TRAVEL this far against the commanded direction is not jitter
_WRONG_WAY_DEG = 1.0
# how near an angle or a travel of a few turns, carried as float32, can be to a multiple and be on either side
_FLOAT32_ANGLE_DEG = 1e-3


def pulse_angles_deg(
    direction: Direction, start_deg: float, travel_deg: float, count: int, step_deg: float
) -> list[float]:
    """The angles of the ``count`` pulses of one direction, in order, from where it started and the
    travel at its stop (the registers, float32) and SAMPLE_COUNT (modulo 65536).

    The drive pulses at the multiples of the step beyond the start: in (start, stop] turning
    forward, [stop, start) turning back. Counted from the start or from the stop the multiples
    agree with ``count`` unless float32 has put one end on the wrong side of a multiple it lies on;
    then the other end decides. A count neither end explains (pulses lost or made up) is an error.
    """
    sign = 1.0 if direction == "fwd" else -1.0
    stop_deg = start_deg + travel_deg
    if sign * travel_deg < 0.0:
        raise ValueError(f"TRAVEL {travel_deg:.3f}° is against the direction {direction}")
    if direction == "fwd":
        first, last = math.floor(start_deg / step_deg) + 1, math.floor(stop_deg / step_deg)
    else:
        first, last = math.ceil(start_deg / step_deg) - 1, math.ceil(stop_deg / step_deg)
    crossed = int(sign * (last - first)) + 1
    candidates = [(first, crossed)]
    if _on_a_multiple(start_deg, step_deg):
        candidates += [(first + int(sign), crossed - 1), (first - int(sign), crossed + 1)]
    if _on_a_multiple(stop_deg, step_deg):
        candidates += [(first, crossed - 1), (first, crossed + 1)]
    for first_multiple, pulses in candidates:
        if pulses >= 0 and (pulses - count) % SAMPLE_COUNT_MODULUS == 0:
            return [((first_multiple + sign * k) * step_deg) % 360.0 for k in range(pulses)]
    raise ValueError(
        f"SAMPLE_COUNT {count} does not match the {max(crossed, 0)} multiples of {step_deg:g}° between "
        f"the start at {start_deg:.4f}° and the stop {travel_deg:+.4f}° on: pulses were lost or added"
    )


def _on_a_multiple(angle_deg: float, step_deg: float) -> bool:
    """Within what float32 can tell of a multiple of the step."""
    ratio = angle_deg / step_deg
    return abs(ratio - round(ratio)) * step_deg < _FLOAT32_ANGLE_DEG


class _Series:
    """The bookkeeping of one running series: events so far and progress reports."""

    def __init__(
        self,
        target_deg: float,
        turns_deg: float,
        progress: Callable[[SeriesProgress], None] | None,
        on_event: Callable[[ComparatorEvent], None] | None,
    ) -> None:
        self.target_deg = target_deg
        """Where each direction stops (TARGET): the turns and the overrun."""
        self.turns_deg = turns_deg
        """The n turns alone: what a sampled direction reads (the overrun's pulses come after)."""
        self.progress, self.on_event = progress, on_event
        self.events: list[ComparatorEvent] = []
        self.standstills: list[tuple[Direction, float]] = []
        self.dropped_after_stop = 0
        self.stop_travel_deg = 0.0
        """TRAVEL once the current direction had stopped."""
        self.taken_through: int | None = None
        """The sequence number of the newest event taken (None before the first)."""

    def is_new(self, seq: int) -> bool:
        """Whether the event numbered ``seq`` comes after the newest taken (modulo 65536: the FIFO's
        64 events are never half the numbers apart)."""
        if self.taken_through is None:
            return True
        return 0 < (seq - self.taken_through) % SEQ_MODULUS < SEQ_MODULUS // 2

    def stopped(self, direction: Direction, angle_deg: float) -> None:
        """The platform stands at ``angle_deg``: trips at that angle, taken or to come, are dropped."""
        self.standstills.append((direction, angle_deg))
        kept = [event for event in self.events if not self._after_stop(event)]
        self.dropped_after_stop += len(self.events) - len(kept)
        self.events = kept

    def _after_stop(self, event: ComparatorEvent) -> bool:
        """A trip recorded at a standstill angle: the ДУС signal, delayed by τ, still crossed after the
        platform stopped. Its angle is the stop's, not the crossing's: no reading of the method."""
        return any(
            event.direction == direction and abs(event.angle_deg - angle_deg) < _STANDSTILL_DEG
            for direction, angle_deg in self.standstills
        )

    def take(self, events: list[ComparatorEvent]) -> None:
        for event in events:
            if self._after_stop(event):
                self.dropped_after_stop += 1
                continue
            self.events.append(event)
            if self.on_event is not None:
                self.on_event(event)

    def report(self, status: PlatformStatus, direction: Direction, travel_deg: float, rate_dps: float | None) -> None:
        """Progress along this direction; remaining_s from the travel rate actually observed."""
        if self.progress is None:
            return
        left_deg = max(self.target_deg - travel_deg, 0.0) + (self.target_deg if direction == "fwd" else 0.0)
        self.progress(
            SeriesProgress(
                direction=direction,
                travel_deg=travel_deg,
                target_deg=self.target_deg,
                angle_deg=status.angle_deg,
                events=len(self.events),
                remaining_s=left_deg / rate_dps if rate_dps else None,
                read_at_s=status.read_at_s,
            )
        )
