"""A 34401A-compatible SCPI voltmeter (the В7-78/1 speaks the same dialect), on any of three
transports (`drivers.scpi_transport`): RS-232 through pyserial (``port``: a device path, a pty, any
``serial.serial_for_url`` URL), the instrument's LAN port (``host``, ``port`` 5025), or a VISA
resource (``resource``). The command set, the replies accepted and the error checks are the same on
all three; what differs is only what the manuals say differs:

* RS-232 (a serial port, or VISA ``ASRL``): ``SYSTem:REMote`` after the reset, as the 34401A's
  manual asks ("Make sure to execute the SYSTem:REMote command to place the multimeter in the
  REMOTE mode", its RS-232 troubleshooting); 2 stop bits ("1 start bit and 2 stop bits (these
  values are fixed on the multimeter)"); 8 data bits without parity, 7 with.
* after ``*RST`` the instrument answers slowly: the reply to the error query behind it is allowed
  ``reset_s`` more.

Commands go out LF-terminated; replies end at LF (a CR before it, as the 34401A sends on RS-232, is
dropped). Every configuration command is followed by ``SYST:ERR?``, read until ``+0``, so an
instrument that refused a setting stops the run at once instead of measuring on the wrong range. A
reading of ±9.9E+37 is the overload value: it is refused, never averaged with the others.

Failures and recovery, in one place (the same on every transport):

* no reply, an incomplete reply, a garbled reply, an instrument error: DriverError at once. The
  rest of a garbled reply, or a reply arriving late, must not be taken for the answer to a later
  query, so before the next command the driver resynchronises: it reads and discards the input
  until the line has been quiet for ``quiet_s`` (default ``timeout_s``: the silence that says "no
  reply" also says the instrument has finished talking). An instrument that is still sending after
  `RESYNC_QUIETS` × ``quiet_s`` of this is a DriverError, not an endless wait.
* a lost connection (the port, socket or VISA session fails): it is reopened once and the
  operation, which is always idempotent (identify, configure, set the sample count and read), is
  repeated once; the configuration is restored first, since the instrument may have been
  power-cycled. A second loss, or a failed reopen, is a DriverError.

Replies are read in chunks as they arrive (what is waiting, at least one byte), with no sleeps.

Readings on external triggers (the platform's sampling output on the rear-panel Ext Trig), in the
34401A's own commands: `arm_external` sends ``TRIG:SOUR EXT``, ``TRIG:COUN n``, ``SAMP:COUN 1`` (each
only when it changes) and ``INIT``, which puts the meter in wait-for-trigger with its readings going
to its memory (512 readings on the 34401A: ``reading_memory``); `fetch_readings` sends ``FETC?``,
which the meter answers once it has taken all n. A lost link then is not retried: the readings were
in the instrument's memory. `read_volts` afterwards puts the trigger source and count back.

A meter armed and not read to the end (its series failed, was retried or interrupted before all the
triggers came) is still in wait-for-trigger, where it ignores another ``INIT`` (``-213,"Init
ignored"``: a measurement initiation refused while one is in progress) and goes on filling its
memory for the old count. The 34401A has no ``ABORt``; what returns it to idle is a device clear
(a bus message, Ctrl-C on RS-232, a VISA clear: a different thing on each transport) or ``*RST``. So
its next use, an ``arm_external`` or a `read_volts`, starts with the reset and the configuration
(``*CLS``, ``*RST``, …), the same on every transport, as after a lost link.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from typing import TypeVar

from drivers.errors import DriverError
from drivers.scpi_transport import (
    LAN_PORT,
    SERIAL_BYTESIZE,
    VISA_LIBRARY,
    LinkLost,
    OpenFailed,
    SerialTransport,
    SocketTransport,
    Transport,
    VisaTransport,
    WriteTimeout,
)
from drivers.texts import Said, said, said_significant, verbatim

T = TypeVar("T")

MAINS_HZ = 50.0
READING_MEMORY = 512
"""The 34401A's: "up to 512 readings can be stored" (its INITiate command)."""
TRIGGER_OVERHEAD_S = 0.01
TRIGGER_MARGIN = 2.0
OVERLOAD_V = 9.9e37
BITS_PER_BYTE = 10
_MAX_QUEUED_ERRORS = 25
_MAX_LINE_BYTES = 1024
_READING_BYTES = 16
_WAIT_WORTH_ADDING = 0.1
RESYNC_QUIETS = 10
"""How many quiet periods' worth of discarding a resynchronisation may take before it gives up."""
_NUMBER = re.compile(r"\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*")
_ERROR_REPLY = re.compile(r'([+-]?\d+),"(.*)"')


class _LinkLost(Exception):
    """The transport failed under us during ``sent``; worth one reconnect."""

    def __init__(self, sent: str | None, cause: BaseException) -> None:
        super().__init__(str(cause))
        self.sent, self.cause = sent, cause


class ScpiDmm:
    """A digital voltmeter answering ``READ?`` with comma-separated readings in volts.

    Give exactly one of: ``port`` alone (RS-232: a device path or pyserial URL, with ``baudrate``,
    ``parity``, ``stopbits``), ``host`` (the LAN port, ``port`` 5025 unless given), or ``resource``
    (VISA; an ``ASRL`` one takes the serial settings too; ``visa_library`` ``@py`` is pyvisa-py).

    ``timeout_s`` is the longest silence accepted from the instrument; a ``READ?`` whose integration
    time (samples × NPLC / 50 Hz) is more than a tenth of it gets that time on top, the error query
    after ``*RST`` gets ``reset_s``. ``quiet_s`` (default ``timeout_s``) is the silence awaited
    after a failed exchange before the next command (module doc). With ``configure=False`` nothing
    is sent at opening (the instrument is used as set up).
    """

    def __init__(
        self,
        name: str,
        port: str | int | None = None,
        *,
        host: str | None = None,
        resource: str | None = None,
        baudrate: int = 9600,
        parity: str = "N",
        stopbits: int = 2,
        visa_library: str = VISA_LIBRARY,
        timeout_s: float = 2.0,
        reset_s: float = 1.0,
        quiet_s: float | None = None,
        range_v: float = 10.0,
        nplc: float = 1.0,
        reading_memory: int = READING_MEMORY,
        configure: bool = True,
    ) -> None:
        self.name, self.timeout_s, self.reset_s = name, timeout_s, reset_s
        self.quiet_s = timeout_s if quiet_s is None else quiet_s
        self.range_v, self.nplc, self.reading_memory = range_v, nplc, reading_memory
        self._trigger: tuple[str, int] = ("IMM", 1)
        self._open_transport = self._opener(port, host, resource, baudrate, parity, stopbits, visa_library)
        self._rx = bytearray()
        self._stale = False
        self._samples: int | None = None
        self._configured = False
        self._restore_pending = False
        self._port: Transport | None = None
        self._closed_why: Said = said("driver.never_opened")
        self._open()
        if configure:
            try:
                self.configure()
            except DriverError:
                self.close()
                raise

    def identity(self) -> str:
        """The ``*IDN?`` reply: maker, model, serial number, firmware."""
        reply = self._with_reconnect(lambda: self._query("*IDN?"))
        if not reply.strip():
            raise self._error(said("driver.empty_reply"), "*IDN?")
        return reply

    def configure(self) -> None:
        """Reset the instrument and set DC volts on ``range_v`` with ``nplc`` integration."""
        self._with_reconnect(self._configure)

    def read_volts(self, samples: int = 1) -> list[float]:
        """``samples`` readings in volts taken on one ``READ?``."""
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ValueError(f"{self.name}: samples must be a positive integer, not {samples!r}")
        return self._with_reconnect(lambda: self._read(samples))

    def trigger_interval_s(self) -> float:
        """The shortest interval between external triggers this meter is given: twice a reading
        with auto-zero (on after *RST: the zero is measured after each reading, another
        integration) and 10 ms of overhead, so no trigger comes while a reading is under way (the
        34401A buffers one such trigger and measures it late, at the wrong angle)."""
        return self.trigger_interval_for(self.nplc)

    @staticmethod
    def trigger_interval_for(nplc: float) -> float:
        """`trigger_interval_s` at an integration of ``nplc``."""
        return TRIGGER_MARGIN * (2.0 * nplc / MAINS_HZ + TRIGGER_OVERHEAD_S)

    def arm_external(self, count: int) -> None:
        """Wait for ``count`` external triggers, one reading each into the meter's memory."""
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= self.reading_memory:
            raise ValueError(f"{self.name}: the trigger count is 1 … {self.reading_memory} (its memory), not {count!r}")
        self._with_reconnect(lambda: self._arm(count))

    def fetch_readings(self, count: int) -> list[float]:
        """The ``count`` readings the triggers took since `arm_external` (``FETC?``)."""
        wait_s = 2.0 * self.nplc / MAINS_HZ + TRIGGER_OVERHEAD_S
        try:
            reply = self._query("FETC?", wait_s=wait_s, max_bytes=count * _READING_BYTES + _MAX_LINE_BYTES)
        except _LinkLost as lost:
            raise self._error(said("driver.readings_lost", cause=_cause(lost.cause)), "FETC?") from None
        readings = self._parse_readings(reply, count, "FETC?")
        self._restore_pending = False  # the trigger count is complete: the meter is idle again
        return readings

    def close(self) -> None:
        """Release the port; reading afterwards raises DriverError."""
        self._close_port()
        self._closed_why = said("driver.closed_by_program")

    def __enter__(self) -> ScpiDmm:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def _opener(
        self,
        port: str | int | None,
        host: str | None,
        resource: str | None,
        baudrate: int,
        parity: str,
        stopbits: int,
        visa_library: str,
    ) -> Callable[[], Transport]:
        """How to (re)open the transport the options name; sets ``where`` and ``rs232``."""
        if parity not in SERIAL_BYTESIZE or stopbits not in (1, 2):
            raise ValueError(f"{self.name}: parity is N, E or O and stop bits 1 or 2, not {parity!r} and {stopbits!r}")
        if resource is not None:
            if port is not None or host is not None:
                raise ValueError(f"{self.name}: a VISA resource names the whole connection; no host or port with it")
            self.where, self.rs232 = resource, resource.upper().startswith("ASRL")
            return lambda: VisaTransport(
                resource,
                library=visa_library,
                baudrate=baudrate,
                parity=parity,
                stopbits=stopbits,
                timeout_s=self.timeout_s,
            )
        if host is not None:
            lan_port = LAN_PORT if port is None else port
            if isinstance(lan_port, bool) or not isinstance(lan_port, int):
                raise ValueError(f"{self.name}: with a host, port is the TCP port (a number), not {lan_port!r}")
            self.where, self.rs232 = f"{host}:{lan_port}", False
            return lambda: SocketTransport(host, lan_port, timeout_s=self.timeout_s)
        if not isinstance(port, str) or not port:
            raise ValueError(f"{self.name}: give the serial port, a host (LAN) or a VISA resource")
        self.where, self.rs232 = port, True
        return lambda: SerialTransport(
            port, baudrate=baudrate, parity=parity, stopbits=stopbits, timeout_s=self.timeout_s
        )

    def _configure(self) -> None:
        self._samples = None
        self._trigger = ("IMM", 1)
        self._command("*CLS", "*RST", wait_s=self.reset_s)
        if self.rs232:
            self._command("SYST:REM")
        self._command(f"CONF:VOLT:DC {self.range_v:g}")
        self._command(f"VOLT:DC:NPLC {self.nplc:g}")
        self._configured, self._restore_pending = True, False

    def _read(self, samples: int) -> list[float]:
        if self._restore_pending:
            self._configure()
        self._set_trigger("IMM", 1)
        self._set_samples(samples)
        reply = self._query(
            "READ?", wait_s=samples * self.nplc / MAINS_HZ, max_bytes=samples * _READING_BYTES + _MAX_LINE_BYTES
        )
        return self._parse_readings(reply, samples, "READ?")

    def _arm(self, count: int) -> None:
        if self._restore_pending:
            self._configure()
        self._set_trigger("EXT", count)
        self._set_samples(1)
        self._restore_pending = self._configured  # waiting for triggers until a FETC? has them all
        self._command("INIT")

    def _set_trigger(self, source: str, count: int) -> None:
        """The trigger source and count, each sent only when it changes."""
        current_source, current_count = self._trigger
        if source != current_source:
            self._trigger = ("", current_count)
            self._command(f"TRIG:SOUR {source}")
            self._trigger = (source, current_count)
        if count != current_count:
            self._trigger = (source, 0)
            self._command(f"TRIG:COUN {count:d}")
            self._trigger = (source, count)

    def _set_samples(self, samples: int) -> None:
        if self._samples != samples:
            self._samples = None
            self._command(f"SAMP:COUN {samples:d}")
            self._samples = samples

    def _parse_readings(self, reply: str, samples: int, command: str) -> list[float]:
        fields = reply.split(",")
        if len(fields) != samples:
            raise self._error(
                said("driver.garbled_count", reply=_clip(reply), count=len(fields), samples=samples), command
            )
        for field in fields:
            if not _NUMBER.fullmatch(field):
                raise self._error(said("driver.garbled_number", reply=_clip(reply), field=repr(field.strip())), command)
        volts = [float(field) for field in fields]
        if any(abs(value) >= OVERLOAD_V for value in volts):
            raise self._error(said("driver.overload", range_v=said_significant(self.range_v)), command)
        return volts

    def _command(self, *commands: str, wait_s: float = 0.0) -> None:
        """Settings, then ``SYST:ERR?`` until the queue is empty; any error raises DriverError.

        The settings and the first error query go out in one write: one system call, and on TCP
        no small segment left waiting for a delayed acknowledgement (Nagle). The first reply may
        take ``wait_s`` more (the settings are executed before it).
        """
        command = "; ".join(commands)
        self._send(*commands, "SYST:ERR?")
        errors = []
        for attempt in range(_MAX_QUEUED_ERRORS):
            if attempt:
                self._send("SYST:ERR?")
            reply = self._read_line("SYST:ERR?", 0.0 if attempt else wait_s, _MAX_LINE_BYTES)
            match = _ERROR_REPLY.fullmatch(reply.strip())
            if match is None:
                raise self._error(said("driver.garbled_error_query", reply=_clip(reply)), "SYST:ERR?")
            if int(match[1]) == 0:
                break
            errors.append(f'{int(match[1]):+d} "{match[2]}"')
        else:
            raise self._error(said("driver.queue_not_empty", errors="; ".join(errors[:3])), command)
        if errors:
            raise self._error(said("driver.instrument_error", errors="; ".join(errors)), command)

    def _query(self, command: str, *, wait_s: float = 0.0, max_bytes: int = _MAX_LINE_BYTES) -> str:
        self._send(command)
        return self._read_line(command, wait_s, max_bytes)

    def _send(self, *commands: str) -> None:
        """Write the commands, each LF-terminated, in one write; first resynchronise if the last
        exchange failed or left bytes behind."""
        port, sent = self._live_port(), "; ".join(commands)
        try:
            if self._stale or self._rx:
                self._resynchronise(port, sent)
            port.write("".join(f"{command}\n" for command in commands).encode("ascii"))
        except WriteTimeout:
            self._stale = True
            raise self._error(said("driver.write_timeout", seconds=said_significant(self.timeout_s)), sent) from None
        except LinkLost as error:
            raise _LinkLost(sent, error) from error

    def _resynchronise(self, port: Transport, sent: str) -> None:
        """Discard the input until the line has been quiet for ``quiet_s``: what is still on its
        way (the rest of a garbled reply, a late one) would otherwise be read as the next answer.
        Discarding only what has already arrived is not enough: a reply keeps arriving while the
        driver sends its next command, at 9600 Bd for a second per kilobyte."""
        self._rx.clear()
        limit_s = RESYNC_QUIETS * self.quiet_s
        deadline = time.monotonic() + limit_s
        port.set_timeout(self.quiet_s)
        try:
            while port.read_some():
                if time.monotonic() > deadline:
                    raise self._error(
                        said(
                            "driver.still_sending",
                            seconds=said_significant(limit_s),
                            quiet=said_significant(self.quiet_s),
                        ),
                        sent,
                    )
        finally:
            port.set_timeout(self.timeout_s)
        self._stale = False

    def _read_line(self, command: str, wait_s: float, max_bytes: int) -> str:
        """One reply line without its CR LF: chunks as they arrive until LF; a silence ends it.

        The silence allowed is ``timeout_s``, plus ``wait_s`` when that is a noticeable part of it
        (changing a serial port's timeout costs a tcsetattr, not worth it for a few milliseconds).
        """
        port = self._live_port()
        self._stale = True  # until a whole line is in: whatever is still on its way is unwanted
        extended = wait_s > _WAIT_WORTH_ADDING * self.timeout_s
        silence_s = self.timeout_s + wait_s if extended else self.timeout_s
        try:
            if extended:
                port.set_timeout(silence_s)
            try:
                end = self._read_until_lf(port, command, silence_s, max_bytes)
            finally:
                if extended:
                    port.set_timeout(self.timeout_s)
        except LinkLost as error:
            raise _LinkLost(command, error) from error
        line = bytes(self._rx[:end])
        del self._rx[: end + 1]
        self._stale = False
        try:
            return line.decode("ascii").removesuffix("\r")
        except UnicodeDecodeError:
            raise self._error(said("driver.garbled_ascii", reply=repr(line)), command) from None

    def _read_until_lf(self, port: Transport, command: str, silence_s: float, max_bytes: int) -> int:
        """Read into the receive buffer until it holds a LF; its index."""
        rx, searched = self._rx, 0
        while (end := rx.find(b"\n", searched)) < 0:
            searched = len(rx)
            if searched > max_bytes:
                raise self._error(said("driver.garbled_no_end", count=searched), command)
            chunk = port.read_some()
            if not chunk:
                if rx:
                    raise self._error(
                        said("driver.incomplete", reply=repr(bytes(rx)), seconds=said_significant(silence_s)), command
                    )
                raise self._error(said("driver.no_reply", seconds=said_significant(silence_s)), command)
            rx += chunk
        return end

    def _with_reconnect(self, operation: Callable[[], T]) -> T:
        """Run ``operation``; if the link is lost, reopen the port and run it once more."""
        try:
            return operation()
        except _LinkLost as lost:
            self._reopen(lost)
        try:
            return operation()
        except _LinkLost as again:
            raise self._error(said("driver.lost_again", cause=_cause(again.cause)), again.sent) from again.cause

    def _reopen(self, lost: _LinkLost) -> None:
        self._close_port()
        try:
            self._open()
        except DriverError as error:
            self._closed_why = said("driver.reopen_failed_after_loss", reason=error.reason_said)
            raise self._error(
                said("driver.reopen_failed", cause=_cause(lost.cause), reason=error.reason_said), lost.sent
            ) from lost.cause
        self._restore_pending = self._configured

    def _open(self) -> None:
        try:
            self._port = self._open_transport()
        except OpenFailed as error:
            raise self._error(error.said) from error
        self._rx.clear()
        self._stale = False

    def _close_port(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            port.close()

    def _live_port(self) -> Transport:
        if self._port is None:
            raise self._error(said("driver.port_closed", why=self._closed_why))
        return self._port

    def _error(self, message: str | Said, sent: str | None = None) -> DriverError:
        return DriverError(self.name, self.where, message, sent=sent)


def _cause(error: BaseException) -> Said:
    """Why the link failed, in the transport's own words (the operating system's, in English)."""
    return verbatim(str(error), "en")


def _clip(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "…")
