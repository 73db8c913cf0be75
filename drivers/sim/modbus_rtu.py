"""Modbus RTU on a pseudo-terminal: the simulated units on a serial line, as a real RS-485 bus.

`PtyRtuLine` serves pymodbus ``SimDevice`` units on a pty in the simulator's asyncio loop: the
driver opens the pty's path as it would ``/dev/ttyUSB0`` and goes through pyserial, the kernel's
tty layer and pymodbus's RTU client exactly as with a USB–RS-485 adapter.

It behaves as a slave on a shared line does (Modbus over Serial Line V1.02, §2.5.1.1): a frame ends
at a silence of 3.5 character times, so bytes left from a broken frame are dropped when the next
frame begins after such a silence; a frame failing its CRC and a frame addressed to a unit not on
the line are ignored without a reply (address 0, broadcast, is not served). The frame's requests
are executed by pymodbus's own PDU classes against its ``SimCore``, the replies framed by its
``FramerRTU``; `shape_reply` lets the server replace a reply by a faulty one (a bad CRC, another
unit's address) or by none.

``frame_gaps_s`` keeps, for each request that followed a reply, the silence between the last byte
of that reply written here and the first byte of the request: what the master left on the wire.
Both ends are taken so that scheduling can only lengthen it, never shorten it: the reply's end is
the moment before it is written (the master cannot have read it earlier), the request's start the
moment it is read (it cannot have come later). A reply's end stamped after the write returned
would be late by however long this thread then waited for the interpreter — on a loaded machine,
longer than the master's 3.5 characters — and the gap measured too short.

``paced``: the line runs at its baud rate, as a real one does (for the link benchmark): a request
takes its characters' time to arrive, the unit answers once the 3.5-character silence has ended the
frame, and its reply is complete when the line would have carried its last character.
"""

from __future__ import annotations

import asyncio
import os
import time
import tty
from collections.abc import Callable

from pymodbus.constants import ExcCodes
from pymodbus.exceptions import ModbusIOException
from pymodbus.framer import FramerRTU
from pymodbus.pdu import DecodePDU, ExceptionResponse, ModbusPDU
from pymodbus.simulator import SimDevice
from pymodbus.simulator.simcore import SimCore

from drivers.modbus_serial import LineSettings

ShapeReply = Callable[[int, bytes], bytes]
OnRequest = Callable[[int, int], None]
MAX_FRAME_BYTES = 256


def crc16_modbus(data: bytes) -> bytes:
    """The frame check of an RTU frame, low byte first, as it goes on the wire."""
    return FramerRTU.compute_CRC(data).to_bytes(2, "big")


class PtyRtuLine:
    """The units ``devices`` on a pty at ``settings`` (which set the silence that ends a frame)."""

    def __init__(
        self,
        devices: list[SimDevice],
        settings: LineSettings,
        *,
        custom_pdu: list[type[ModbusPDU]],
        on_request: OnRequest,
        shape_reply: ShapeReply,
        paced: bool = False,
    ) -> None:
        self.settings, self.paced = settings, paced
        self.units = frozenset(device.id for device in devices)
        self._core = SimCore(devices)
        decoder = DecodePDU(True)
        for pdu in custom_pdu:
            decoder.register(pdu)
        self._framer = FramerRTU(decoder)
        self._on_request, self._shape_reply = on_request, shape_reply
        self._master, self._slave = os.openpty()
        # raw before anyone opens the slave (opening it would flush what a cooked tty echoed)
        tty.setraw(self._master)
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self.frame_gaps_s: list[float] = []
        self.received = bytearray()
        self.transmitted = bytearray()
        self._buffer = bytearray()
        self._frame_start_s = 0.0
        self._last_byte_s = 0.0
        self._reply_end_s: float | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._open = True

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        """Serve in ``loop`` (call from the loop's thread)."""
        self._loop = loop
        loop.add_reader(self._master, self._readable)

    def close(self) -> None:
        """Stop serving and release the pty (call from the loop's thread)."""
        if not self._open:
            return
        self._open = False
        if self._loop is not None:
            self._loop.remove_reader(self._master)
        os.close(self._master)
        os.close(self._slave)

    def _readable(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return
        now = time.monotonic()
        if self._buffer and now - self._last_byte_s > self.settings.frame_gap_s:
            self._buffer.clear()  # the silence ended that frame: it was broken, as a slave drops it
        if not self._buffer:
            self._frame_start_s = now
            if self._reply_end_s is not None:
                self.frame_gaps_s.append(now - self._reply_end_s)
                self._reply_end_s = None
        self._last_byte_s = now
        self._buffer += data
        self.received += data
        self._take_frames()

    def _take_frames(self) -> None:
        while self._buffer:
            try:
                used, pdu = self._framer.handleFrame(bytes(self._buffer), 0, 0)
            except ModbusIOException as error:  # a sound frame with a function pymodbus cannot decode
                self._buffer.clear()
                unit = error.dev_id or 0
                if unit in self.units:
                    assert self._loop is not None
                    refusal = ExceptionResponse(error.fcode or 0, ExcCodes.ILLEGAL_FUNCTION, unit)
                    self._loop.create_task(self._reply(unit, refusal))
                return
            if used:
                del self._buffer[:used]
            if pdu is None:
                if len(self._buffer) > MAX_FRAME_BYTES:
                    self._buffer.clear()
                return
            if pdu.dev_id in self.units:
                assert self._loop is not None
                # when the request's last character would have arrived, and its frame been ended
                ended_s = self._frame_start_s + used * self.settings.character_s + self.settings.frame_gap_s
                self._loop.create_task(self._execute(pdu, ended_s))

    async def _execute(self, request: ModbusPDU, ended_s: float) -> None:
        unit = request.dev_id
        self._on_request(unit, request.function_code)
        try:
            response = await request.datastore_update(self._core, unit)
        except Exception:  # the simulated unit's own failure: a real one answers DEVICE_FAILURE
            response = ExceptionResponse(request.function_code, ExcCodes.DEVICE_FAILURE)
        response.dev_id, response.transaction_id = unit, 0
        await self._reply(unit, response, ended_s)

    async def _reply(self, unit: int, response: ModbusPDU, ended_s: float | None = None) -> None:
        frame = self._shape_reply(unit, self._framer.buildFrame(response))
        if not frame or not self._open:
            return
        if self.paced and ended_s is not None:
            delay_s = ended_s + len(frame) * self.settings.character_s - time.monotonic()
            if delay_s > 0:
                await asyncio.sleep(delay_s)
            if not self._open:
                return
        written_s = time.monotonic()
        try:
            os.write(self._master, frame)
        except OSError:
            return
        self.transmitted += frame
        self._reply_end_s = written_s
