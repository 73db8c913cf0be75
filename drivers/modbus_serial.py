"""One Modbus RTU line (RS-485, or RS-232 to a single unit): the serial client every unit on it shares.

Several units may hang on one line (SA1's relay module and the platform drive on one RS-485 pair,
one USB adapter): a serial port opens once, so the drivers of those units share one `SerialLine`,
found by the port's path, and take turns on it under its lock. The line's settings (baud rate,
parity, stop bits) are those of every unit on it; a second driver asking for other settings is an
error, not a silent change.

Timing, as the Modbus over Serial Line specification (V1.02, §2.5.1.1) requires: frames are
separated by a silence of at least 3.5 character times, and above 19200 Bd by the fixed 1.750 ms
the specification prescribes there. The line keeps when it last carried a byte (the end of our
request on the wire, or the last byte of a reply as it was read) and holds each request back
until that silence has passed; pymodbus's client ends a reply on a silence of four character
times (at least 1 ms) and checks the CRC.

A slave stays silent on a frame it cannot use — a bad CRC, another unit's address — so pymodbus
reports all of these as "no response". The line keeps the bytes that did arrive during the
exchange, and `silence_reason` turns them into what went wrong: nothing at all (the unit is
silent), a frame failing its CRC, or a reply from another unit.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass

from pymodbus.client import ModbusSerialClient
from pymodbus.framer import FramerRTU, FramerType

from drivers.texts import Said, render, said, said_significant

PARITIES = {"N": "no parity", "E": "even parity", "O": "odd parity"}
DATA_BITS = 8
FAST_BAUDRATE = 19200
FAST_FRAME_GAP_S = 0.00175


@dataclass(frozen=True)
class LineSettings:
    baudrate: int
    parity: str
    stopbits: int

    def __post_init__(self) -> None:
        if isinstance(self.baudrate, bool) or not isinstance(self.baudrate, int) or self.baudrate <= 0:
            raise ValueError(f"the baud rate must be a positive whole number, not {self.baudrate!r}")
        if self.parity not in PARITIES:
            raise ValueError(f"parity is N, E or O, not {self.parity!r}")
        if self.stopbits not in (1, 2):
            raise ValueError(f"stop bits are 1 or 2, not {self.stopbits!r}")

    @property
    def character_s(self) -> float:
        """One character on the wire: start bit, 8 data bits, parity bit if any, stop bits."""
        return (1 + DATA_BITS + (self.parity != "N") + self.stopbits) / self.baudrate

    @property
    def frame_gap_s(self) -> float:
        """The silence that separates two frames (t3.5)."""
        return 3.5 * self.character_s if self.baudrate <= FAST_BAUDRATE else FAST_FRAME_GAP_S

    def __str__(self) -> str:
        return render(self.said, "en")

    @property
    def said(self) -> Said:
        """The settings as an error says them (`drivers.texts.said`): ``19200 Bd 8E1``."""
        return said("driver.line", baudrate=self.baudrate, frame=f"{DATA_BITS}{self.parity}{self.stopbits}")


_LINES: dict[str, SerialLine] = {}
_REGISTRY = threading.Lock()


class SerialLine:
    """The shared pymodbus serial client of one port; get it with `SerialLine.attach`."""

    def __init__(self, port: str, settings: LineSettings) -> None:
        self.port, self.settings = port, settings
        self.lock = threading.RLock()
        self._users = 0
        self._quiet_from_s = 0.0
        self._arrived: list[bytes] = []
        self.client = ModbusSerialClient(
            port,
            framer=FramerType.RTU,
            baudrate=settings.baudrate,
            bytesize=DATA_BITS,
            parity=settings.parity,
            stopbits=settings.stopbits,
            timeout=1.0,
            retries=0,
            trace_packet=self._trace,
        )

    @classmethod
    def attach(cls, port: str, settings: LineSettings) -> SerialLine:
        """The line on ``port``, opened for one more user; ValueError if it runs at other settings."""
        with _REGISTRY:
            line = _LINES.get(port)
            if line is None:
                line = _LINES[port] = SerialLine(port, settings)
            elif line.settings != settings:
                raise ValueError(
                    f"{port} is already in use at {line.settings}; every unit on one line needs the same "
                    f"settings, not {settings}"
                )
            line._users += 1
            return line

    def detach(self) -> None:
        """One user fewer; the last one closes the port."""
        with _REGISTRY:
            self._users -= 1
            if self._users > 0:
                return
            if _LINES.get(self.port) is self:
                del _LINES[self.port]
        with self.lock:
            self.client.close()

    def begin(self, timeout_s: float) -> None:
        """Before an exchange (under ``lock``): this unit's reply timeout, and nothing arrived yet."""
        self.client.comm_params.timeout_connect = timeout_s
        self._arrived = []

    def _trace(self, sending: bool, data: bytes) -> bytes:
        """pymodbus's hook on every frame sent and every buffer received: keep the silence between
        frames and what arrived."""
        now = time.monotonic()
        if sending:
            wait_s = self._quiet_from_s - now
            if wait_s > 0:
                time.sleep(wait_s)
                now = time.monotonic()
            self._quiet_from_s = now + len(data) * self.settings.character_s + self.settings.frame_gap_s
        elif data:
            self._arrived.append(bytes(data))
            self._quiet_from_s = max(self._quiet_from_s, now + self.settings.frame_gap_s)
        return data

    def cannot_open(self) -> Said:
        """Why the port did not open (pymodbus only logs the reason)."""
        if not os.path.exists(self.port):
            return said("driver.no_serial_port")
        return said("driver.serial_port_busy")

    def silence_reason(self, unit: int, function_code: int, timeout_s: float) -> Said:
        """Why no usable reply came, from the bytes that did arrive during the exchange."""
        frames = [frame for frame in self._arrived if frame]
        if not frames:
            return said(
                "driver.silent_unit", seconds=said_significant(timeout_s), unit=unit, settings=self.settings.said
            )
        frame = max(frames, key=len)
        shown = frame[:24].hex(" ") + (" …" if len(frame) > 24 else "")
        if len(frame) < 4 or FramerRTU.compute_CRC(frame[:-2]) != int.from_bytes(frame[-2:], "big"):
            return said("driver.crc", frame=shown)
        if frame[0] != unit:
            return said("driver.foreign_unit", got=frame[0], unit=unit, frame=shown)
        if frame[1] & 0x7F != function_code:
            return said("driver.garbled_function_frame", got=frame[1], expected=function_code, frame=shown)
        return said("driver.garbled", detail=shown)
