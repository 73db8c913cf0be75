"""The three ways a SCPI voltmeter is wired, behind one small interface: bytes out, bytes in.

* `SerialTransport`: RS-232 through pyserial, any URL ``serial.serial_for_url`` takes (a device
  path, a pty, ``socket://`` to a serial device server, ``rfc2217://``, ``loop://``).
* `SocketTransport`: the instrument's own LAN port, a raw TCP socket (SCPI sockets, port 5025 on
  Keysight instruments).
* `VisaTransport`: a VISA resource string (``TCPIP::host::5025::SOCKET``, ``ASRL/dev/ttyUSB0::INSTR``,
  ``GPIB0::22::INSTR``) through PyVISA, with pyvisa-py (``@py``) or the lab's own VISA library.

Every transport raises `LinkLost` when the connection fails under it (the driver then reopens it
once), `WriteTimeout` when a write cannot go out, and `OpenFailed` with the reason when it cannot
be opened. ``read_some`` returns what has arrived, at least one byte, or nothing after a silence of
the current timeout (the driver also resynchronises with it: reading until it returns nothing is
waiting until the line has been quiet that long). ``rs232`` says whether the instrument is on its
RS-232 port, where the 34401A needs ``SYSTem:REMote``.
"""

from __future__ import annotations

import contextlib
import socket
from typing import Any, Protocol

import serial

from drivers.texts import render, said, verbatim

SERIAL_BYTESIZE = {"N": 8, "E": 7, "O": 7}
"""The 34401A's RS-232 frames: no parity with 8 data bits, even or odd parity with 7."""
LAN_PORT = 5025
VISA_LIBRARY = "@py"
_READ_CHUNK = 65536


class LinkLost(Exception):
    """The port or socket failed under us; worth one reconnect."""


class WriteTimeout(Exception):
    """The bytes could not be written within the timeout (a handshake line held, a full buffer)."""


class OpenFailed(Exception):
    """The transport could not be opened; ``said``, why, as the catalogue says it (the message, in English)."""

    def __init__(self, key: str, cause: BaseException | str) -> None:
        self.said = said(key, error=verbatim(str(cause), "en"))
        super().__init__(render(self.said, "en"))


class Transport(Protocol):
    where: str
    rs232: bool

    def write(self, data: bytes) -> None: ...

    def read_some(self) -> bytes: ...

    def set_timeout(self, timeout_s: float) -> None: ...

    def close(self) -> None: ...


class SerialTransport:
    """RS-232 (or anything pyserial opens by URL) at ``baudrate``, ``parity`` (N with 8 data bits,
    E or O with 7) and ``stopbits`` (the 34401A's are fixed at 2)."""

    rs232 = True

    def __init__(self, url: str, *, baudrate: int, parity: str, stopbits: int, timeout_s: float) -> None:
        self.where = url
        try:
            self._port = serial.serial_for_url(
                url,
                baudrate=baudrate,
                bytesize=SERIAL_BYTESIZE[parity],
                parity=parity,
                stopbits=stopbits,
                timeout=timeout_s,
                write_timeout=timeout_s,
            )
        except (serial.SerialException, OSError, ValueError) as error:
            raise OpenFailed("driver.cannot_open_port", error) from error

    def write(self, data: bytes) -> None:
        try:
            self._port.write(data)
        except serial.SerialTimeoutException as error:
            raise WriteTimeout(str(error)) from error
        except (serial.SerialException, OSError) as error:
            raise LinkLost(str(error)) from error

    def read_some(self) -> bytes:
        try:
            return self._port.read(self._port.in_waiting or 1)
        except (serial.SerialException, OSError) as error:
            raise LinkLost(str(error)) from error

    def set_timeout(self, timeout_s: float) -> None:
        try:
            self._port.timeout = timeout_s
        except (serial.SerialException, OSError) as error:
            raise LinkLost(str(error)) from error

    def close(self) -> None:
        with contextlib.suppress(serial.SerialException, OSError):
            self._port.close()


class SocketTransport:
    """A raw TCP socket to the instrument's LAN port; Nagle off, since every command is a small
    write that waits for its answer."""

    rs232 = False

    def __init__(self, host: str, port: int, *, timeout_s: float) -> None:
        self.where = f"{host}:{port}"
        try:
            self._socket = socket.create_connection((host, port), timeout=timeout_s)
        except OSError as error:
            raise OpenFailed("driver.cannot_connect_because", error.strerror or error) from error
        self._socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def write(self, data: bytes) -> None:
        try:
            self._socket.sendall(data)
        except TimeoutError as error:
            raise WriteTimeout(str(error)) from error
        except OSError as error:
            raise LinkLost(error.strerror or str(error)) from error

    def read_some(self) -> bytes:
        try:
            data = self._socket.recv(_READ_CHUNK)
        except TimeoutError:
            return b""
        except OSError as error:
            raise LinkLost(error.strerror or str(error)) from error
        if not data:
            raise LinkLost("the instrument closed the connection")
        return data

    def set_timeout(self, timeout_s: float) -> None:
        self._socket.settimeout(timeout_s)

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._socket.close()


class VisaTransport:
    """A VISA resource through PyVISA. Reads end at LF (VISA's termination character), so each
    read returns a whole reply line; ``library`` is ``@py`` (pyvisa-py) or the path of the lab's
    VISA library (empty: PyVISA's default)."""

    def __init__(
        self,
        resource: str,
        *,
        library: str,
        baudrate: int,
        parity: str,
        stopbits: int,
        timeout_s: float,
    ) -> None:
        import pyvisa  # only a station with a VISA resource needs it
        from pyvisa import constants

        self.where, self._pyvisa = resource, pyvisa
        self.rs232 = resource.upper().startswith("ASRL")
        try:
            self._manager = pyvisa.ResourceManager(library)
            self._resource: Any = self._manager.open_resource(
                resource, read_termination="\n", write_termination="", timeout=_visa_ms(timeout_s)
            )
        except (pyvisa.Error, OSError, ValueError) as error:
            raise OpenFailed("driver.cannot_open_visa", error) from error
        if self.rs232:
            try:
                self._resource.baud_rate = baudrate
                self._resource.data_bits = SERIAL_BYTESIZE[parity]
                self._resource.parity = {"N": constants.Parity.none, "E": constants.Parity.even}.get(
                    parity, constants.Parity.odd
                )
                self._resource.stop_bits = constants.StopBits.two if stopbits == 2 else constants.StopBits.one
            except (pyvisa.Error, OSError, ValueError) as error:
                self.close()
                raise OpenFailed("driver.cannot_set_visa_serial", error) from error

    def write(self, data: bytes) -> None:
        try:
            self._resource.write_raw(data)
        except self._pyvisa.VisaIOError as error:
            if error.error_code == self._pyvisa.constants.StatusCode.error_timeout:
                raise WriteTimeout(str(error)) from error
            raise LinkLost(str(error)) from error
        except (self._pyvisa.Error, OSError) as error:
            raise LinkLost(str(error)) from error

    def read_some(self) -> bytes:
        try:
            return bytes(self._resource.read_raw())
        except self._pyvisa.VisaIOError as error:
            if error.error_code == self._pyvisa.constants.StatusCode.error_timeout:
                return b""
            raise LinkLost(str(error)) from error
        except (self._pyvisa.Error, OSError) as error:
            raise LinkLost(str(error)) from error

    def set_timeout(self, timeout_s: float) -> None:
        self._resource.timeout = _visa_ms(timeout_s)

    def close(self) -> None:
        """Close the resource; the resource manager stays (PyVISA shares one per library, and closing
        it would close the other voltmeter's resource too)."""
        with contextlib.suppress(Exception):  # PyVISA's backends raise their own kinds on a dead session
            self._resource.close()


def _visa_ms(timeout_s: float) -> int:
    return max(1, round(timeout_s * 1000))
