"""The simulated voltmeter: its SCPI subset line by line, and byte for byte on a real pty and socket."""

from __future__ import annotations

import os
import select
import socket
import time
from collections.abc import Iterator

import pytest

from drivers.sim.scpi_server import DEFAULT_IDN, ERROR_QUEUE_DEPTH, PtyScpiServer, ScpiVoltmeter, TcpScpiServer

IDN_REPLY = DEFAULT_IDN.encode() + b"\r\n"


def constant(volts: float):
    return lambda: volts


class Ramp:
    """A source whose every sample is 1 mV above the last: replies tell which sample they carry."""

    def __init__(self) -> None:
        self.volts = 0.0

    def __call__(self) -> float:
        self.volts += 0.001
        return self.volts


# ---- the instrument alone -------------------------------------------------------------------------


def test_identity_and_reading_format() -> None:
    meter = ScpiVoltmeter(constant(1.234567))
    assert meter.handle("*IDN?") == DEFAULT_IDN
    assert meter.handle("READ?") == "+1.23456700E+00"
    meter.source = constant(-0.000123)
    assert meter.handle("READ?") == "-1.23000000E-04"


def test_sample_count_and_conf_resets_it() -> None:
    meter = ScpiVoltmeter(Ramp())
    assert meter.handle("SAMP:COUN 3") is None
    assert meter.handle("READ?") == "+1.00000000E-03,+2.00000000E-03,+3.00000000E-03"
    meter.handle("CONF:VOLT:DC 10")
    assert meter.sample_count == 1


def test_ranges_and_nplc_are_rounded_up_to_a_step() -> None:
    meter = ScpiVoltmeter(constant(0.0))
    ranges = [("0.05", 0.1), ("1", 1.0), ("2.5", 10.0), ("MAX", 1000.0), ("MIN", 0.1), ("", None)]
    for text, range_v in ranges:
        meter.handle(f"CONF:VOLT:DC {text}".strip())
        assert meter.range_v == range_v
    for text, nplc in [("0.02", 0.02), ("0.5", 1.0), ("10", 10.0), ("MAX", 100.0)]:
        meter.handle(f"VOLT:DC:NPLC {text}")
        assert meter.nplc == nplc
    assert not meter.errors


def test_long_forms_and_lower_case_are_understood() -> None:
    meter = ScpiVoltmeter(constant(0.5))
    meter.handle("configure:voltage:dc 1,0.0001")
    meter.handle("SENSe:VOLTage:DC:NPLCycles 0.2")
    meter.handle("sample:count 2")
    meter.handle("SYSTem:REMote")
    assert (meter.range_v, meter.nplc, meter.sample_count, meter.remote) == (1.0, 0.2, 2, True)
    assert meter.handle("system:error:next?") == '+0,"No error"'


def test_rst_restores_the_power_on_state() -> None:
    meter = ScpiVoltmeter(constant(0.0))
    meter.handle("CONF:VOLT:DC 1")
    meter.handle("VOLT:DC:NPLC 1")
    meter.handle("SAMP:COUN 5")
    meter.handle("*RST")
    assert (meter.range_v, meter.nplc, meter.sample_count) == (10.0, 10.0, 1)


@pytest.mark.parametrize(
    ("line", "error"),
    [
        ("FOO", '-113,"Undefined header"'),
        ("READ", '-113,"Undefined header"'),
        ("SAMP:COUN 0", '-222,"Data out of range"'),
        ("SAMP:COUN 50001", '-222,"Data out of range"'),
        ("SAMP:COUN 2.5", '-222,"Data out of range"'),
        ("CONF:VOLT:DC 2000", '-222,"Data out of range"'),
        ("VOLT:DC:NPLC 1000", '-222,"Data out of range"'),
        ("VOLT:DC:NPLC -1", '-222,"Data out of range"'),
        ("SAMP:COUN", '-109,"Missing parameter"'),
        ("SAMP:COUN many", '-104,"Data type error"'),
    ],
)
def test_errors_are_queued_and_the_setting_is_kept(line: str, error: str) -> None:
    meter = ScpiVoltmeter(constant(0.0))
    assert meter.handle(line) is None
    assert (meter.sample_count, meter.range_v, meter.nplc) == (1, 10.0, 10.0)
    assert meter.handle("SYST:ERR?") == error
    assert meter.handle("SYST:ERR?") == '+0,"No error"'


def test_error_queue_is_fifo_overflows_to_350_and_cls_clears_it() -> None:
    meter = ScpiVoltmeter(constant(0.0))
    meter.handle("FOO")
    meter.handle("SAMP:COUN 0")
    assert meter.handle("SYST:ERR?") == '-113,"Undefined header"'
    assert meter.handle("SYST:ERR?") == '-222,"Data out of range"'
    for _ in range(ERROR_QUEUE_DEPTH + 5):
        meter.handle("FOO")
    replies = [meter.handle("SYST:ERR?") for _ in range(ERROR_QUEUE_DEPTH + 1)]
    assert replies[ERROR_QUEUE_DEPTH - 2] == '-113,"Undefined header"'
    assert replies[ERROR_QUEUE_DEPTH - 1] == '-350,"Queue overflow"'
    assert replies[ERROR_QUEUE_DEPTH] == '+0,"No error"'
    meter.handle("FOO")
    meter.handle("*CLS")
    assert meter.handle("SYST:ERR?") == '+0,"No error"'


def test_overload_reads_as_9_9e37_with_the_sign() -> None:
    meter = ScpiVoltmeter(constant(12.5))
    assert meter.handle("READ?") == "+9.90000000E+37"
    meter.source = constant(-12.5)
    assert meter.handle("READ?") == "-9.90000000E+37"
    meter.source = constant(11.9)
    assert meter.handle("READ?") == "+1.19000000E+01"
    meter.handle("CONF:VOLT:DC")
    meter.source = constant(150.0)
    assert meter.handle("READ?") == "+1.50000000E+02"


def test_fail_next_command_refuses_one_matching_command() -> None:
    meter = ScpiVoltmeter(constant(0.0))
    meter.fail_next_command(-113, "Undefined header", header="SAMP")
    meter.handle("*IDN?")
    meter.handle("CONF:VOLT:DC 1")
    meter.handle("SAMP:COUN 4")
    meter.handle("SAMP:COUN 5")
    assert (meter.range_v, meter.sample_count) == (1.0, 5)
    assert meter.handle("SYST:ERR?") == '-113,"Undefined header"'
    assert meter.handle("SYST:ERR?") == '+0,"No error"'


# ---- on real transports -----------------------------------------------------------------------------


@pytest.fixture
def tcp_server() -> Iterator[TcpScpiServer]:
    with TcpScpiServer(Ramp()) as server:
        yield server


@pytest.fixture
def pty_server() -> Iterator[PtyScpiServer]:
    with PtyScpiServer(Ramp()) as server:
        yield server


def connect(server: TcpScpiServer) -> socket.socket:
    client = socket.create_connection((server.host, server.port), timeout=2)
    client.settimeout(2)
    return client


def receive_lines(client: socket.socket, lines: int) -> bytes:
    data = b""
    while data.count(b"\n") < lines:
        chunk = client.recv(4096)
        if not chunk:
            break
        data += chunk
    return data


def nothing_arrives(client: socket.socket, wait_s: float = 0.15) -> bool:
    ready, _, _ = select.select([client], [], [], wait_s)
    return not ready


def test_tcp_replies_byte_for_byte(tcp_server: TcpScpiServer) -> None:
    with connect(tcp_server) as client:
        client.sendall(b"*IDN?\n")
        assert receive_lines(client, 1) == IDN_REPLY
        client.sendall(b"SAMP:COUN 2\nREAD?\n")
        assert receive_lines(client, 1) == b"+1.00000000E-03,+2.00000000E-03\r\n"
        client.sendall(b"BAD\r\nSYST:ERR?\r\nSYST:ERR?\n")
        assert receive_lines(client, 2) == b'-113,"Undefined header"\r\n+0,"No error"\r\n'
    assert bytes(tcp_server.received) == b"*IDN?\nSAMP:COUN 2\nREAD?\nBAD\r\nSYST:ERR?\r\nSYST:ERR?\n"


def test_a_line_split_across_packets_is_one_line(tcp_server: TcpScpiServer) -> None:
    with connect(tcp_server) as client:
        client.sendall(b"*ID")
        assert nothing_arrives(client, 0.05)
        client.sendall(b"N?\n")
        assert receive_lines(client, 1) == IDN_REPLY


def test_pty_replies_byte_for_byte_and_serves_again_after_a_reopen(pty_server: PtyScpiServer) -> None:
    for _ in range(2):
        fd = os.open(pty_server.port, os.O_RDWR | os.O_NOCTTY)
        try:
            os.write(fd, b"*IDN?\n")
            data = b""
            while not data.endswith(b"\n"):
                data += os.read(fd, 4096)
            assert data == IDN_REPLY
        finally:
            os.close(fd)
    assert pty_server.url == pty_server.port


def test_dropped_reply_then_normal_service(tcp_server: TcpScpiServer) -> None:
    tcp_server.drop_next_reply()
    with connect(tcp_server) as client:
        client.sendall(b"READ?\n")
        assert nothing_arrives(client)
        client.sendall(b"READ?\n")
        assert receive_lines(client, 1) == b"+2.00000000E-03\r\n"


def test_garbled_replies(tcp_server: TcpScpiServer) -> None:
    tcp_server.garble_next_reply()
    tcp_server.garble_next_reply(b"+1.0E+0")
    with connect(tcp_server) as client:
        client.sendall(b"READ?\n")
        assert receive_lines(client, 1) == b"+#.########E-##\r\n"
        client.sendall(b"READ?\n")
        assert client.recv(100) == b"+1.0E+0"


def test_delayed_reply(tcp_server: TcpScpiServer) -> None:
    tcp_server.delay_next_reply(0.2)
    with connect(tcp_server) as client:
        started = time.monotonic()
        client.sendall(b"*IDN?\n")
        assert receive_lines(client, 1) == IDN_REPLY
        assert time.monotonic() - started >= 0.2


def test_close_on_next_line_drops_the_client_and_accepts_a_new_one(tcp_server: TcpScpiServer) -> None:
    tcp_server.close_on_next_line()
    with connect(tcp_server) as client:
        client.sendall(b"*IDN?\n")
        assert client.recv(100) == b""
    with connect(tcp_server) as client:
        client.sendall(b"*IDN?\n")
        assert receive_lines(client, 1) == IDN_REPLY
    assert tcp_server.connections == 2


def test_a_new_connection_replaces_the_current_one(tcp_server: TcpScpiServer) -> None:
    with connect(tcp_server) as first, connect(tcp_server) as second:
        second.sendall(b"*IDN?\n")
        assert receive_lines(second, 1) == IDN_REPLY
        assert first.recv(100) == b""


def test_pty_close_on_next_line_unplugs_the_instrument(pty_server: PtyScpiServer) -> None:
    pty_server.close_on_next_line()
    fd = os.open(pty_server.port, os.O_RDWR | os.O_NOCTTY)
    try:
        os.write(fd, b"*IDN?\n")
        deadline = time.monotonic() + 2
        while os.path.exists(pty_server.port) and time.monotonic() < deadline:
            time.sleep(0.01)
        try:
            hung_up = os.read(fd, 100) == b""
        except OSError:
            hung_up = True
        assert hung_up
    finally:
        os.close(fd)
    assert not os.path.exists(pty_server.port)


def test_pacing_takes_the_link_time_of_command_and_reply() -> None:
    with TcpScpiServer(constant(1.0), baudrate=9600) as server, connect(server) as client:
        started = time.monotonic()
        client.sendall(b"SAMP:COUN 4\nREAD?\n")
        assert receive_lines(client, 1) == b",".join([b"+1.00000000E+00"] * 4) + b"\r\n"
        elapsed_s = time.monotonic() - started
    link_s = (len(b"SAMP:COUN 4\nREAD?\n") + 4 * 16 + 1) * 10 / 9600
    assert elapsed_s >= link_s  # how close to it the pacing comes is the link benchmark's to measure


def test_stop_is_prompt_during_a_delay_and_idempotent() -> None:
    server = TcpScpiServer(constant(0.0)).start()
    server.delay_next_reply(30)
    client = connect(server)
    client.sendall(b"READ?\n")
    time.sleep(0.05)
    started = time.monotonic()
    server.stop()
    server.stop()
    client.close()
    assert time.monotonic() - started < 10, "the 30 s delay was waited out"
