"""The Modbus drivers byte for byte, against frames written by hand from the specifications and the
register map of docs/instruments.md — not from our simulator, so a misreading the driver and the
simulator share is caught here (the sampling output's SAMPLE_STEP, holding 5–6, and SAMPLE_COUNT,
input 70, the drive's TARGET, holding 7–8, and EVENT_SEQ, input 71, included).

Sources: MODBUS Application Protocol Specification V1.1b3 (function codes, PDU layouts, exception
replies, Read Device Identification §6.21, its example of function 3: read registers 108–110 of
unit 0x11); MODBUS over Serial Line V1.02 (RTU framing, the CRC sent low byte first, its worked
example 02 07 → 41 12); the TC038D temperature controller's manual, whose function-3 exchange
01 03 00 00 00 02 C4 0B → 01 03 04 00 00 03 E8 FA 8D pymeasure's tests quote. Every frame's CRC is
written out and checked against `crc16_modbus` below, an implementation of the specification's
bitwise algorithm that shares no code with pymodbus.

The drivers run their real code over a real pty with a scripted peer at the far end
(tests/support/scripted_peer.py); the TCP tests check the MBAP header the same way.
"""

from __future__ import annotations

import struct

import pytest
from support.scripted_peer import ScriptedPeer

from drivers.errors import DriverError
from drivers.modbus_link import ModbusLink
from drivers.modbus_platform import ModbusPlatform
from drivers.modbus_relay import ModbusRelay
from drivers.protocols import ComparatorEvent, Direction

LINE = {"baudrate": 19200, "parity": "N", "stopbits": 2, "timeout_s": 0.3}


def crc16_modbus(data: bytes) -> bytes:
    """CRC-16/MODBUS as the serial-line specification describes it: preset FFFF, for each byte XOR
    it in, then eight shifts right, XOR A001 after each shift that drops a 1; sent low byte first."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return bytes([crc & 0xFF, crc >> 8])


def frame(text: str) -> bytes:
    """A frame written out in hex, its last two bytes the CRC; the CRC is checked here."""
    data = bytes.fromhex(text)
    assert crc16_modbus(data[:-2]) == data[-2:], f"the CRC written for {text} is wrong"
    return data


def with_crc(data: bytes) -> bytes:
    """For the long frames built from the register map: the CRC appended."""
    return data + crc16_modbus(data)


def test_the_crc_implementation_against_the_specifications_example() -> None:
    assert crc16_modbus(bytes([0x02, 0x07])) == bytes([0x41, 0x12])


# -------------------------------------------------------------------- frames
FC3_TC038D = (frame("01 03 00 00 00 02 C4 0B"), frame("01 03 04 00 00 03 E8 FA 8D"))
FC3_SPEC = (frame("11 03 00 6B 00 03 76 87"), frame("11 03 06 02 2B 00 00 00 64 C8 BA"))
READ_ANGLE = frame("01 04 00 00 00 02 71 CB")
ILLEGAL_ADDRESS_REPLY = frame("01 84 02 C2 C1")
IDENTIFY_PLATFORM = frame("01 2B 0E 01 00 70 77")
IDENTIFY_RELAY = frame("02 2B 0E 01 00 34 77")
RELAY_REFUSES_43 = frame("02 AB 01 6E F0")
RELAY_PRIVATE_BLOCK = frame("02 04 00 64 00 10 B0 2A")
RELAY_NO_PRIVATE_BLOCK = frame("02 84 02 32 C1")
READ_COIL = frame("02 01 00 00 00 01 FD F9")
COIL_ON, COIL_OFF = frame("02 01 01 01 90 0C"), frame("02 01 01 00 51 CC")
WRITE_COIL_ON = frame("02 05 00 00 FF 00 8C 09")
RUN_0, RUN_1 = frame("01 06 00 00 00 00 89 CA"), frame("01 06 00 00 00 01 48 0A")
DIRECTION_FWD, DIRECTION_REV = frame("01 06 00 01 00 00 D8 0A"), frame("01 06 00 01 00 01 19 CA")
ACK_1 = frame("01 06 00 04 00 01 09 CB")  # taken through event number 1
SPEED_6 = (frame("01 10 00 02 00 02 04 40 C0 00 00 67 8A"), frame("01 10 00 02 00 02 E0 08"))
TARGET_1 = (frame("01 10 00 07 00 02 04 3F 80 00 00 BF B5"), frame("01 10 00 07 00 02 F0 09"))
TARGET_1_75 = (frame("01 10 00 07 00 02 04 3F E0 00 00 BF AB"), frame("01 10 00 07 00 02 F0 09"))
POLL = frame("01 04 00 00 00 48 F0 3C")


def identification_reply(unit: int, vendor: bytes, product: bytes, revision: bytes) -> bytes:
    """§6.21: MEI 0E, read code 01, conformity 01 (basic, stream), more follows 00, next object
    00, 3 objects, each id, length, value."""
    objects = b"".join(bytes([i, len(v)]) + v for i, v in enumerate((vendor, product, revision)))
    return with_crc(bytes([unit, 0x2B, 0x0E, 0x01, 0x01, 0x00, 0x00, 0x03]) + objects)


def poll_reply(
    angle_deg: float,
    travel_deg: float,
    status: int,
    events: list[tuple[float, int, int]] = (),  # type: ignore[assignment]
    *,
    first_seq: int,
    sample_count: int = 0,
) -> bytes:
    """Input registers 0–71 of the drive as docs/instruments.md lays them out: ANGLE, TRAVEL (float32,
    high word first), STATUS, EVENT_COUNT, 16 slots of angle (float32), slope, direction, then
    SAMPLE_COUNT and EVENT_SEQ, the number of the first slot's event."""
    registers = [
        *struct.unpack(">HH", struct.pack(">f", angle_deg)),
        *struct.unpack(">HH", struct.pack(">f", travel_deg)),
    ]
    registers += [status, len(events)]
    for angle, slope, direction in events:
        registers += [*struct.unpack(">HH", struct.pack(">f", angle)), slope, direction]
    registers += [0] * (70 - len(registers)) + [sample_count, first_seq]
    return with_crc(bytes([0x01, 0x04, 144]) + struct.pack(">72H", *registers))


# --------------------------------------------------------------------- tests
def test_function_3_as_the_tc038d_manual_gives_it() -> None:
    with ScriptedPeer([FC3_TC038D]) as peer:
        with ModbusLink("controller", port=str(peer.address), unit=1, **LINE) as link:
            assert link.read_holding_registers(0, 2) == [0, 1000]
        peer.check()


def test_function_3_as_the_application_protocol_specification_gives_it() -> None:
    with ScriptedPeer([FC3_SPEC]) as peer:
        with ModbusLink("spec", port=str(peer.address), unit=0x11, **LINE) as link:
            assert link.read_holding_registers(0x6B, 3) == [0x022B, 0x0000, 0x0064]
        peer.check()


def test_an_exception_reply_is_the_drivers_error_at_once() -> None:
    with ScriptedPeer([(READ_ANGLE, ILLEGAL_ADDRESS_REPLY)]) as peer:
        with (
            ModbusPlatform(port=str(peer.address), **LINE) as platform,
            pytest.raises(DriverError, match=r"exception reply 2 \(ILLEGAL_ADDRESS\) after sending 'read input"),
        ):
            platform.angle_deg()
        peer.check()


def test_read_device_identification_exchange() -> None:
    reply = identification_reply(1, b"NPO-SIM", b"platform drive", b"v1")
    assert reply[-2:] == crc16_modbus(reply[:-2])
    with ScriptedPeer([(IDENTIFY_PLATFORM, reply)]) as peer:
        with ModbusPlatform(port=str(peer.address), **LINE) as platform:
            assert platform.identity() == "NPO-SIM platform drive v1"
        peer.check()


def test_a_relay_without_identity_is_proven_by_its_coil() -> None:
    script = [
        (IDENTIFY_RELAY, RELAY_REFUSES_43),
        (RELAY_PRIVATE_BLOCK, RELAY_NO_PRIVATE_BLOCK),
        (READ_COIL, COIL_OFF),
    ]
    with ScriptedPeer(script) as peer:
        with ModbusRelay(port=str(peer.address), **LINE) as relay:
            assert relay.identity() == (
                "identity not reported (Read Device Identification: exception reply 1 (ILLEGAL_FUNCTION); "
                "registers 100-115: exception reply 2 (ILLEGAL_ADDRESS))"
            )
        peer.check()


def test_switching_sa1_writes_the_coil_and_reads_it_back() -> None:
    with ScriptedPeer([(WRITE_COIL_ON, WRITE_COIL_ON), (READ_COIL, COIL_ON)]) as peer:
        with ModbusRelay(port=str(peer.address), **LINE) as relay:
            relay.set_position("omega")
        peer.check()


def test_a_relay_that_does_not_follow_is_an_error() -> None:
    with ScriptedPeer([(WRITE_COIL_ON, WRITE_COIL_ON), (READ_COIL, COIL_OFF)]) as peer:
        with (
            ModbusRelay(port=str(peer.address), **LINE) as relay,
            pytest.raises(DriverError, match="coil 0 reads back 0: the relay did not switch to «omega»"),
        ):
            relay.set_position("omega")
        peer.check()


def test_a_series_frame_by_frame() -> None:
    """One series of 1/360 turn (1°) each way at 6 °/s, no overrun, on a drive that gets there at
    once and stops itself at TARGET: every request the driver makes, in order, and the one trip it
    reports acknowledged by its number."""
    script = [
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, 0.0, 0, first_seq=1)),  # nothing stale in the FIFO
        SPEED_6,
        TARGET_1,
        (DIRECTION_FWD, DIRECTION_FWD),
        (RUN_1, RUN_1),
        (POLL, poll_reply(11.0, 1.0, 0, [(10.5, 1, 0)], first_seq=1)),  # stopped at 1°, trip number 1
        (ACK_1, ACK_1),
        (RUN_0, RUN_0),
        (POLL, poll_reply(11.0, 1.0, 0, first_seq=2)),
        (POLL, poll_reply(11.0, 1.0, 0, first_seq=2)),  # after settle_s: no late trips before reversing
        (DIRECTION_REV, DIRECTION_REV),
        (RUN_1, RUN_1),
        (POLL, poll_reply(10.0, -1.0, 0, first_seq=2)),
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, -1.0, 0, first_seq=2)),
        (POLL, poll_reply(10.0, -1.0, 0, first_seq=2)),  # after settle_s: no late trips
    ]
    with ScriptedPeer(script) as peer:
        with ModbusPlatform(port=str(peer.address), settle_s=0.0, overrun_deg=0.0, **LINE) as platform:
            events = platform.run_series(1 / 360, 6.0)
        peer.check()
    assert events == [ComparatorEvent("fwd", "up", 10.5)]


def test_a_lost_acknowledgement_is_repeated_and_a_trip_shown_again_is_taken_once() -> None:
    """The reply to EVENT_ACK is lost: the driver sends the same number again, which drops nothing
    more however often the drive executes it. The drive then still shows trip number 1 (it drops
    acknowledged trips a poll late): taken already, it is not handed over twice."""
    script = [
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, 0.0, 0, first_seq=1)),
        SPEED_6,
        TARGET_1,
        (DIRECTION_FWD, DIRECTION_FWD),
        (RUN_1, RUN_1),
        (POLL, poll_reply(11.0, 1.0, 0, [(10.5, 1, 0)], first_seq=1)),
        (ACK_1, b""),
        (ACK_1, ACK_1),
        (RUN_0, RUN_0),
        (POLL, poll_reply(11.0, 1.0, 0, [(10.5, 1, 0)], first_seq=1)),
        (ACK_1, ACK_1),
        (POLL, poll_reply(11.0, 1.0, 0, first_seq=2)),
        (DIRECTION_REV, DIRECTION_REV),
        (RUN_1, RUN_1),
        (POLL, poll_reply(10.0, -1.0, 0, first_seq=2)),
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, -1.0, 0, first_seq=2)),
        (POLL, poll_reply(10.0, -1.0, 0, first_seq=2)),
    ]
    with ScriptedPeer(script) as peer:
        with ModbusPlatform(port=str(peer.address), settle_s=0.0, overrun_deg=0.0, **LINE) as platform:
            events = platform.run_series(1 / 360, 6.0)
        peer.check()
    assert events == [ComparatorEvent("fwd", "up", 10.5)]


@pytest.mark.parametrize(
    ("reply", "reason"),
    [
        (b"", r"no reply within 0\.3 s: unit 1 is silent"),
        (
            bytes(b ^ 0xFF if i == 8 else b for i, b in enumerate(with_crc(bytes.fromhex("01 04 04 42 F7 00 00")))),
            "a reply failing its CRC check",
        ),
        (with_crc(bytes.fromhex("02 04 04 42 F7 00 00")), "the reply names unit 2, not unit 1"),
    ],
    ids=["silent", "crc", "foreign-unit"],
)
def test_what_a_silent_line_means_is_said(reply: bytes, reason: str) -> None:
    """A slave stays silent on what it cannot use; the driver says what did arrive. The read is
    retried once, so the script plays the failure twice."""
    with ScriptedPeer([(READ_ANGLE, reply), (READ_ANGLE, reply)]) as peer:
        with (
            ModbusPlatform(port=str(peer.address), **LINE) as platform,
            pytest.raises(DriverError, match=reason),
        ):
            platform.angle_deg()
        peer.check()


def test_the_mbap_header_on_modbus_tcp() -> None:
    """Modbus TCP (Messaging on TCP/IP Implementation Guide V1.0b): transaction id, protocol 0,
    length of what follows, unit id, then the PDU — no CRC."""
    request = bytes.fromhex("00 01 00 00 00 06 01 04 00 00 00 02")
    reply = bytes.fromhex("00 01 00 00 00 07 01 04 04 42 F7 00 00")
    with ScriptedPeer([(request, reply)], kind="tcp") as peer:
        with ModbusPlatform(host="127.0.0.1", port=int(peer.address), timeout_s=0.5) as platform:
            assert platform.angle_deg() == 123.5
        peer.check()


# ------------------------------------------------------------- the sampling output
def write_step(step_deg: float) -> tuple[bytes, bytes]:
    """Function 16 to holding 5–6 (SAMPLE_STEP, float32 high word first) and its echo."""
    request = with_crc(bytes.fromhex("01 10 00 05 00 02 04") + struct.pack(">f", step_deg))
    return request, frame("01 10 00 05 00 02 51 C9")


READ_SAMPLE_COUNT = frame("01 04 00 46 00 01 D0 1F")


def sample_count_reply(count: int) -> bytes:
    return with_crc(bytes.fromhex("01 04 02") + struct.pack(">H", count))


class Recorder:
    """The sampler's side of the series, as the driver calls it."""

    step_deg = 0.5

    def __init__(self) -> None:
        self.calls: list[tuple[str, Direction, object]] = []

    def leg_starting(self, direction: Direction, target_deg: float) -> None:
        self.calls.append(("starting", direction, target_deg))

    def leg_stopped(self, direction: Direction, pulse_angles_deg: list[float]) -> None:
        self.calls.append(("stopped", direction, pulse_angles_deg))


def test_a_sampled_series_frame_by_frame() -> None:
    """A 1° series each way from 10° with a 0.5° step and 0.5° of overrun: TARGET 1.75° (the overrun
    taken to half a step past a multiple, so that the two ends of a direction are never both on a
    multiple), the step written after it, the start angle read before each direction, the voltmeter
    armed for the 1° alone (the overrun's pulses come after those), SAMPLE_COUNT read after each
    stop, the pulses' angles handed over, the output off."""
    script = [
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, 0.0, 0, first_seq=1)),
        SPEED_6,
        TARGET_1_75,
        write_step(0.5),
        (READ_ANGLE, with_crc(bytes.fromhex("01 04 04") + struct.pack(">f", 10.0))),
        (DIRECTION_FWD, DIRECTION_FWD),
        (RUN_1, RUN_1),
        (POLL, poll_reply(11.0, 1.0, 0b11, first_seq=1, sample_count=2)),
        (POLL, poll_reply(11.75, 1.75, 0, first_seq=1, sample_count=3)),  # stopped itself at TARGET
        (RUN_0, RUN_0),
        (POLL, poll_reply(11.75, 1.75, 0, first_seq=1, sample_count=3)),
        (READ_SAMPLE_COUNT, sample_count_reply(3)),
        (POLL, poll_reply(11.75, 1.75, 0, first_seq=1, sample_count=3)),  # after settle_s
        (READ_ANGLE, with_crc(bytes.fromhex("01 04 04") + struct.pack(">f", 11.75))),
        (DIRECTION_REV, DIRECTION_REV),
        (RUN_1, RUN_1),
        (POLL, poll_reply(10.0, -1.75, 0, first_seq=1, sample_count=4)),
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, -1.75, 0, first_seq=1, sample_count=4)),
        (READ_SAMPLE_COUNT, sample_count_reply(4)),
        (POLL, poll_reply(10.0, -1.75, 0, first_seq=1, sample_count=4)),
        write_step(0.0),
    ]
    recorder = Recorder()
    with ScriptedPeer(script) as peer:
        with ModbusPlatform(port=str(peer.address), settle_s=0.0, overrun_deg=0.5, **LINE) as platform:
            platform.run_series(1 / 360, 6.0, sampling=recorder)
        peer.check()
    assert recorder.calls == [
        ("starting", "fwd", pytest.approx(1.0)),
        ("stopped", "fwd", [10.5, 11.0, 11.5]),
        ("starting", "rev", pytest.approx(1.0)),
        ("stopped", "rev", [11.5, 11.0, 10.5, 10.0]),
    ]


def test_a_drive_without_the_sampling_output_is_named() -> None:
    refused = frame("01 90 02 CD C1")
    script = [
        (RUN_0, RUN_0),
        (POLL, poll_reply(10.0, 0.0, 0, first_seq=1)),
        SPEED_6,
        (frame("01 10 00 07 00 02 04 3F A0 00 00 BE 7F"), TARGET_1[1]),  # 1.25°: no overrun, half a step
        (write_step(0.5)[0], refused),
        (RUN_0, RUN_0),
    ]
    with ScriptedPeer(script) as peer:
        with (
            ModbusPlatform(port=str(peer.address), settle_s=0.0, overrun_deg=0.0, **LINE) as platform,
            pytest.raises(DriverError, match=r"exception reply 2 \(ILLEGAL_ADDRESS\) after sending 'write SAMPLE_STEP"),
        ):
            platform.run_series(1 / 360, 6.0, sampling=Recorder())
        peer.check()
