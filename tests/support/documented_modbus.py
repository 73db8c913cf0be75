"""A Modbus TCP server written from docs/instruments.md alone, not from this project's simulator.

It holds exactly the registers the document gives the platform drive (unit 1: holding 0–8, input
0–71: the sampling output's SAMPLE_STEP and SAMPLE_COUNT, the drive's TARGET and EVENT_SEQ included) and
the SA1 relay module (unit 2: coil 0, with 15 more coils as the module's bank has), plain
pymodbus data with no behaviour, and no identity: no registers 100–115, and Read Device
Identification refused with ILLEGAL_FUNCTION as a module that does not implement function 43
answers (``identification="empty"``: answered with no objects; ``"standard"``: with vendor,
product code and revision, as a module that does implement it).
"""

from __future__ import annotations

import asyncio
import contextlib
import struct
import threading
from collections.abc import Iterator
from typing import Literal, cast

from pymodbus.constants import DeviceInformation, ExcCodes
from pymodbus.pdu import ExceptionResponse, ModbusPDU
from pymodbus.pdu.mei_message import ReadDeviceInformationResponse
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

Identification = Literal["refused", "empty", "standard"]
ANGLE_DEG = 123.5
STANDARD_OBJECTS = {0: b"Acme Drives", 1: b"AD-200", 2: b"2.07"}


def float_registers(value: float) -> list[int]:
    return list(struct.unpack(">HH", struct.pack(">f", value)))


def documented_devices() -> list[SimDevice]:
    """The drive stopped at ε = 123.5° with no trips waiting (the next to be number 1), and the relay
    module de-energised."""
    inputs = [*float_registers(ANGLE_DEG), 0, 0, 0, 0] + [0] * 64 + [0, 1]
    return [
        SimDevice(
            id=1,
            simdata=(
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, count=9, values=0, datatype=DataType.REGISTERS)],
                [SimData(0, values=inputs, datatype=DataType.REGISTERS, readonly=True)],
            ),
        ),
        SimDevice(
            id=2,
            simdata=(
                [SimData(0, count=16, values=False, datatype=DataType.BITS)],
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, datatype=DataType.INVALID)],
                [SimData(0, datatype=DataType.INVALID)],
            ),
        ),
    ]


def _function_43(identification: Identification) -> type[ModbusPDU]:
    class Function43(ModbusPDU):
        function_code = 0x2B
        sub_function_code = -1
        rtu_frame_size = 7

        def decode(self, data: bytes) -> None:
            self.request = bytes(data[:3])

        def encode(self) -> bytes:
            return self.request

        async def datastore_update(self, context: object, device_id: int) -> ModbusPDU:
            if identification == "refused":
                return ExceptionResponse(0x2B, ExcCodes.ILLEGAL_FUNCTION)
            objects = STANDARD_OBJECTS if identification == "standard" else {}
            return ReadDeviceInformationResponse(read_code=DeviceInformation.BASIC, information=dict(objects))

    return Function43


@contextlib.contextmanager
def documented_server(identification: Identification = "refused") -> Iterator[int]:
    """Serve `documented_devices` on a free localhost port (yielded) in a thread of its own."""
    loop = asyncio.new_event_loop()
    ready = threading.Event()
    holder: dict[str, object] = {}

    async def listen() -> None:
        server = ModbusTcpServer(
            documented_devices(), address=("127.0.0.1", 0), custom_pdu=[_function_43(identification)]
        )
        await server.serve_forever(background=True)
        holder["server"] = server
        holder["port"] = cast(asyncio.Server, server.transport).sockets[0].getsockname()[1]

    def run() -> None:
        asyncio.set_event_loop(loop)
        loop.run_until_complete(listen())
        ready.set()
        loop.run_forever()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    ready.wait(10)
    try:
        yield cast(int, holder["port"])
    finally:
        server = cast(ModbusTcpServer, holder["server"])
        asyncio.run_coroutine_threadsafe(server.shutdown(), loop).result(5)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        loop.close()
