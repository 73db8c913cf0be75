"""One Modbus connection (TCP or RTU) to one unit, with the project's error policy.

Every exchange has a timeout; a missing, garbled or mismatched reply or a lost connection becomes a
`DriverError` naming the instrument, its port (``127.0.0.1:5020 unit 2``, ``/dev/ttyUSB0 at
19200 Bd 8E1 unit 1``) and what was sent. Where a repeat is harmless (reads, idempotent writes) the
link reconnects and tries once more; a write that must not be repeated (e.g. "drop k events") is
never retried. An exception reply is an answer, not a transport failure: it is reported at once. The
link is safe to share between threads (one lock; on RTU the line's, which every unit on that line
shares), so ``stop()`` may be called while another thread runs a series.

Identity (`identify`): the protocol's own Read Device Identification (function 43, MEI type 14),
then the project's private block (input registers 100–115, 32 ASCII characters); a unit that
reports neither — most relay modules and drives — is still reachable when a register its driver
needs reads back, and is then "identity not reported", never a failure.
"""

from __future__ import annotations

import struct
import threading
from collections.abc import Callable
from typing import Self

from pymodbus.client import ModbusSerialClient, ModbusTcpClient
from pymodbus.constants import DeviceInformation, ExcCodes
from pymodbus.exceptions import ConnectionException, ModbusException, ModbusIOException
from pymodbus.pdu import ModbusPDU

from drivers.errors import DriverError
from drivers.modbus_serial import LineSettings, SerialLine
from drivers.texts import Said, render, said, said_significant, verbatim

_FC_READ_COILS, _FC_READ_HOLDING, _FC_READ_INPUT = 1, 3, 4
_FC_WRITE_COIL, _FC_WRITE_REGISTER, _FC_WRITE_REGISTERS = 5, 6, 16
_FC_DEVICE_IDENTIFICATION = 0x2B
TCP_PORT = 502
IDENTITY_ADDRESS, IDENTITY_REGISTERS = 100, 16
IDENTIFICATION_OBJECTS = (0, 1, 2)
"""VendorName, ProductCode, MajorMinorRevision: the basic objects every identifying unit has."""


class NoReply(DriverError):
    """The unit did not answer (or not usably: a CRC error, another unit's reply)."""


class ExceptionReply(DriverError):
    """The unit answered with a Modbus exception (``code``)."""

    def __init__(self, instrument: str, port: str | Said, code: int, *, sent: str | Said | None = None) -> None:
        super().__init__(
            instrument, port, said("driver.exception_reply", code=code, name=_exception_name(code)), sent=sent
        )
        self.code = code


def registers_to_float(hi: int, lo: int) -> float:
    """A float32 from two registers, high word first."""
    value: float = struct.unpack(">f", struct.pack(">HH", hi, lo))[0]
    return value


def float_to_registers(value: float) -> list[int]:
    hi, lo = struct.unpack(">HH", struct.pack(">f", value))
    return [hi, lo]


def _exception_name(code: int) -> str:
    try:
        return ExcCodes(code).name
    except ValueError:
        return "unknown exception code"


class ModbusLink:
    """A Modbus client for one unit: ``host`` and a TCP ``port`` (default 502) for Modbus TCP, or a
    serial ``port`` (``/dev/ttyUSB0``) with ``baudrate``, ``parity``, ``stopbits`` for Modbus RTU."""

    def __init__(
        self,
        instrument: str,
        *,
        host: str | None = None,
        port: int | str | None = None,
        baudrate: int = 19200,
        parity: str = "E",
        stopbits: int = 1,
        unit: int = 1,
        timeout_s: float = 1.0,
    ) -> None:
        if isinstance(unit, bool) or not isinstance(unit, int) or not 0 <= unit <= 255:
            raise ValueError(f"{instrument}: a Modbus unit identifier is 0 … 255, not {unit!r}")
        self.instrument, self.unit, self.timeout_s = instrument, unit, timeout_s
        self._line: SerialLine | None = None
        self._detached = False
        self._client: ModbusTcpClient | ModbusSerialClient
        if host is not None:
            tcp_port = TCP_PORT if port is None else port
            if isinstance(tcp_port, bool) or not isinstance(tcp_port, int):
                raise ValueError(f"{instrument}: with a host, port is the TCP port (a number), not {tcp_port!r}")
            self.where_said = said("driver.where_tcp", address=f"{host}:{tcp_port}", unit=unit)
            self.where = render(self.where_said, "en")
            self._lock = threading.RLock()
            self._client = ModbusTcpClient(host, port=tcp_port, timeout=timeout_s, retries=0)
            return
        if not isinstance(port, str) or not port:
            raise ValueError(
                f"{instrument}: give host (Modbus TCP) or the serial port (Modbus RTU, port: /dev/ttyUSB0)"
            )
        if not 1 <= unit <= 247:  # 0 is broadcast, which no unit answers; 248-255 are reserved
            raise ValueError(f"{instrument}: a unit's address on a serial line is 1 … 247, not {unit}")
        try:
            settings = LineSettings(baudrate, parity, stopbits)
            self._line = SerialLine.attach(port, settings)
        except ValueError as error:
            raise ValueError(f"{instrument}: {error}") from None
        self.where_said = said("driver.where_rtu", port=port, settings=settings.said, unit=unit)
        self.where = render(self.where_said, "en")
        self._lock = self._line.lock
        self._client = self._line.client

    def error(self, message: str | Said, sent: str | Said | None = None) -> DriverError:
        return DriverError(self.instrument, self.where_said, message, sent=sent)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        with self._lock:
            if self._line is not None:
                line, self._line, self._detached = self._line, None, True
                line.detach()
            else:
                self._client.close()

    # ---------------------------------------------------------------- reads
    def read_input_registers(self, address: int, count: int, *, retry: bool = True) -> list[int]:
        sent = said("modbus.read_input", first=address, last=address + count - 1)
        response = self._exchange(
            sent,
            _FC_READ_INPUT,
            lambda c: c.read_input_registers(address, count=count, device_id=self.unit),
            _register_count(count),
            retry=retry,
        )
        return list(response.registers)

    def read_holding_registers(self, address: int, count: int) -> list[int]:
        sent = said("modbus.read_holding", first=address, last=address + count - 1)
        response = self._exchange(
            sent,
            _FC_READ_HOLDING,
            lambda c: c.read_holding_registers(address, count=count, device_id=self.unit),
            _register_count(count),
            retry=True,
        )
        return list(response.registers)

    def read_coils(self, address: int, count: int = 1) -> list[bool]:
        sent = said("modbus.read_coils", first=address, last=address + count - 1)

        def check(response: ModbusPDU) -> Said | None:
            return (
                None
                if len(response.bits) >= count
                else said("driver.garbled_coils", count=len(response.bits), asked=count)
            )

        response = self._exchange(
            sent, _FC_READ_COILS, lambda c: c.read_coils(address, count=count, device_id=self.unit), check, retry=True
        )
        return [bool(b) for b in response.bits[:count]]

    def read_text(self, address: int, count: int, *, retry: bool = True) -> str:
        """ASCII text packed two characters a register (high byte first), trailing padding removed."""
        registers = self.read_input_registers(address, count, retry=retry)
        raw = b"".join(r.to_bytes(2, "big") for r in registers)
        return raw.decode("ascii", errors="replace").rstrip(" \x00")

    def read_device_identification(self) -> str:
        """The basic Read Device Identification objects (vendor, product code, revision), joined by
        spaces; empty when the unit answers with no objects. Asked once: a unit without it is
        usually silent or answers ILLEGAL_FUNCTION, and neither is worth a second try."""
        sent = said("modbus.read_identification")

        def check(response: ModbusPDU) -> Said | None:
            information = getattr(response, "information", None)
            return None if isinstance(information, dict) else said("driver.garbled_no_objects")

        response = self._exchange(
            sent,
            _FC_DEVICE_IDENTIFICATION,
            lambda c: c.read_device_information(read_code=DeviceInformation.BASIC, object_id=0, device_id=self.unit),
            check,
            retry=False,
        )
        texts = []
        for object_id in IDENTIFICATION_OBJECTS:
            value = response.information.get(object_id, b"")
            value = b" ".join(value) if isinstance(value, list) else value
            text = value.decode("ascii", errors="replace").strip() if isinstance(value, bytes) else str(value).strip()
            if text:
                texts.append(text)
        return " ".join(texts)

    # --------------------------------------------------------------- writes
    def write_register(self, address: int, value: int, *, idempotent: bool, sent: str | Said | None = None) -> None:
        sent = sent or said("modbus.write_register", address=address, value=value)

        def check(response: ModbusPDU) -> Said | None:
            echoed = list(response.registers)
            return None if echoed == [value] else said("driver.garbled_echo", echoed=str(echoed), value=value)

        self._exchange(
            sent,
            _FC_WRITE_REGISTER,
            lambda c: c.write_register(address, value, device_id=self.unit),
            check,
            retry=idempotent,
        )

    def write_registers(
        self, address: int, values: list[int], *, idempotent: bool, sent: str | Said | None = None
    ) -> None:
        sent = sent or said("modbus.write_registers", first=address, last=address + len(values) - 1, values=str(values))

        def check(response: ModbusPDU) -> Said | None:
            if (response.address, response.count) == (address, len(values)):
                return None
            return said("driver.garbled_ack", count=response.count, address=response.address)

        self._exchange(
            sent,
            _FC_WRITE_REGISTERS,
            lambda c: c.write_registers(address, values, device_id=self.unit),
            check,
            retry=idempotent,
        )

    def write_coil(self, address: int, value: bool, *, sent: str | Said | None = None) -> None:
        """Set one coil; setting a coil is idempotent, so it is retried once."""
        sent = sent or said("modbus.write_coil", address=address, value=int(value))

        def check(response: ModbusPDU) -> Said | None:
            echoed = bool(response.bits[0]) if response.bits else None
            return None if echoed == value else said("driver.garbled_echo", echoed=echoed, value=value)

        self._exchange(
            sent, _FC_WRITE_COIL, lambda c: c.write_coil(address, value, device_id=self.unit), check, retry=True
        )

    # ------------------------------------------------------------- exchange
    def _exchange(
        self,
        sent: str | Said,
        function_code: int,
        request: Callable[[ModbusTcpClient | ModbusSerialClient], ModbusPDU],
        check: Callable[[ModbusPDU], Said | None],
        *,
        retry: bool,
    ) -> ModbusPDU:
        """Send one request; on a transport failure reconnect and, if ``retry``, send it once more."""
        with self._lock:
            outcome: ModbusPDU | _Failure = _Failure("not sent")
            for _attempt in range(2 if retry else 1):
                outcome = self._attempt(function_code, request, check, sent)
                if not isinstance(outcome, _Failure):
                    return outcome
                if not self._detached:
                    self._client.close()
            assert isinstance(outcome, _Failure)  # every attempt failed, or the loop would have returned
            kind = NoReply if outcome.silent else DriverError
            raise kind(self.instrument, self.where_said, outcome.reason, sent=sent)

    def _attempt(
        self,
        function_code: int,
        request: Callable[[ModbusTcpClient | ModbusSerialClient], ModbusPDU],
        check: Callable[[ModbusPDU], Said | None],
        sent: str | Said,
    ) -> ModbusPDU | _Failure:
        """One try: the reply, or why there is none that can be used."""
        if self._detached:
            return _Failure("the serial port is closed (closed by the program)")
        if self._line is not None:
            self._line.begin(self.timeout_s)
        try:
            if not self._client.connect():
                return _Failure(self._line.cannot_open() if self._line is not None else said("driver.cannot_connect"))
            response = request(self._client)
        except ModbusIOException as exc:
            if "decode" in exc.string.lower():
                return _Failure(said("driver.garbled", detail=verbatim(exc.string, "en")))
            if self._line is not None:
                return _Failure(self._line.silence_reason(self.unit, function_code, self.timeout_s), silent=True)
            return _Failure(said("driver.no_reply", seconds=said_significant(self.timeout_s)), silent=True)
        except ConnectionException as exc:
            return _Failure(said("driver.connection_lost", detail=verbatim(exc.string, "en")))
        except ModbusException as exc:
            return _Failure(said("driver.communication_failed", detail=verbatim(exc.string, "en")))
        except OSError as exc:
            return _Failure(said("driver.communication_failed", detail=verbatim(str(exc), "en")))
        if response.isError():
            raise ExceptionReply(self.instrument, self.where_said, getattr(response, "exception_code", 0), sent=sent)
        if response.function_code != function_code:
            return _Failure(said("driver.garbled_function", got=response.function_code, expected=function_code))
        if problem := check(response):
            return _Failure(problem)
        return response


class _Failure:
    """Why an attempt has no usable reply; ``silent`` when nothing usable arrived at all."""

    def __init__(self, reason: str | Said, *, silent: bool = False) -> None:
        self.reason, self.silent = reason, silent


def _register_count(count: int) -> Callable[[ModbusPDU], Said | None]:
    def check(response: ModbusPDU) -> Said | None:
        n = len(response.registers)
        return None if n == count else said("driver.garbled_registers", count=n, asked=count)

    return check


def identify(link: ModbusLink, prove_link: Callable[[], object]) -> str:
    """The unit's identity by the standard, else by the private block, else "identity not reported"
    once ``prove_link`` (a read of a register the driver needs) has shown the unit answers; a unit
    that answers none of them is the DriverError of that read."""
    reasons = []
    for what, read in (
        ("Read Device Identification", link.read_device_identification),
        (
            f"registers {IDENTITY_ADDRESS}-{IDENTITY_ADDRESS + IDENTITY_REGISTERS - 1}",
            lambda: link.read_text(IDENTITY_ADDRESS, IDENTITY_REGISTERS, retry=False),
        ),
    ):
        try:
            text = read()
        except (ExceptionReply, NoReply) as error:
            reasons.append(f"{what}: {error.reason}")
            continue
        if text.strip():
            return text
        reasons.append(f"{what}: empty")
    prove_link()
    return f"identity not reported ({'; '.join(reasons)})"
