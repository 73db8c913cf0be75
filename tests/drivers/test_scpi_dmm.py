"""The SCPI voltmeter driver against the simulated instrument, through pyserial on a real pty and TCP.

No mocks: every test opens the port the way the bench does, so what is checked here (the bytes on
the wire, the errors and the recovery) is what happens with the instrument on a cable.
"""

from __future__ import annotations

import re
import time
from collections import deque
from collections.abc import Callable, Iterator

import pytest

from drivers.errors import DriverError
from drivers.protocols import Voltmeter
from drivers.scpi_dmm import ScpiDmm
from drivers.sim.scpi_server import DEFAULT_IDN, PtyScpiServer, TcpScpiServer
from drivers.texts import render

TIMEOUT_S = 1.0
"""Long enough for a loaded machine, where a simulated instrument may be a few hundred milliseconds
late with a reply it does send; the tests of a reply that never comes pay it in full."""
CONFIGURE_BYTES = b"*CLS\n*RST\nSYST:ERR?\nSYST:REM\nSYST:ERR?\nCONF:VOLT:DC 10\nSYST:ERR?\nVOLT:DC:NPLC 1\nSYST:ERR?\n"

Server = PtyScpiServer | TcpScpiServer


class Ramp:
    """Each sample 1 mV above the last, so a reading tells which sample it is."""

    def __init__(self) -> None:
        self.volts = 0.0

    def __call__(self) -> float:
        self.volts += 0.001
        return self.volts


def said_ru(error: DriverError) -> str:
    """The error as a Russian protocol prints it (an operating system's words marked untranslated)."""
    return render(error.said, "ru", marked=True)


@pytest.fixture(params=["pty", "tcp"])
def server(request: pytest.FixtureRequest) -> Iterator[Server]:
    kind = PtyScpiServer if request.param == "pty" else TcpScpiServer
    with kind(Ramp()) as running:
        yield running


@pytest.fixture
def tcp_server() -> Iterator[TcpScpiServer]:
    with TcpScpiServer(Ramp()) as running:
        yield running


@pytest.fixture
def pty_server() -> Iterator[PtyScpiServer]:
    """Most tests use the pty: closing a pyserial ``socket://`` port sleeps 0.3 s."""
    with PtyScpiServer(Ramp()) as running:
        yield running


def wait_until(condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def open_dmm(server: Server, **options: object) -> ScpiDmm:
    return ScpiDmm("voltmeter_x", server.url, timeout_s=TIMEOUT_S, **options)  # type: ignore[arg-type]


def sent_after_configure(server: Server) -> bytes:
    received = bytes(server.received)
    assert received.startswith(CONFIGURE_BYTES)
    return received[len(CONFIGURE_BYTES) :]


def assert_names_the_instrument(error: DriverError, server: Server, sent: str) -> None:
    assert (error.instrument, error.port, error.sent) == ("voltmeter_x", server.url, sent)
    assert str(error).startswith(f"voltmeter_x on {server.url}: ")
    assert str(error).endswith(f"after sending {sent!r}")


def test_configure_identity_and_read_byte_for_byte(server: Server) -> None:
    with open_dmm(server) as dmm:
        assert isinstance(dmm, Voltmeter)
        assert bytes(server.received) == CONFIGURE_BYTES
        assert dmm.identity() == DEFAULT_IDN
        assert dmm.read_volts() == [0.001]
        assert dmm.read_volts() == [0.002]
        assert dmm.read_volts(3) == pytest.approx([0.003, 0.004, 0.005])
        assert dmm.read_volts(3) == pytest.approx([0.006, 0.007, 0.008])
        assert dmm.read_volts() == [0.009]
    assert sent_after_configure(server) == (
        b"*IDN?\nSAMP:COUN 1\nSYST:ERR?\nREAD?\nREAD?\n"
        b"SAMP:COUN 3\nSYST:ERR?\nREAD?\nREAD?\n"
        b"SAMP:COUN 1\nSYST:ERR?\nREAD?\n"
    )


def test_range_and_nplc_options_reach_the_instrument(pty_server: PtyScpiServer) -> None:
    with open_dmm(pty_server, range_v=0.1, nplc=10, baudrate=115200):
        assert b"CONF:VOLT:DC 0.1\nSYST:ERR?\nVOLT:DC:NPLC 10\nSYST:ERR?\n" in bytes(pty_server.received)
        assert (pty_server.instrument.range_v, pty_server.instrument.nplc) == (0.1, 10.0)


def test_configure_false_sends_nothing(pty_server: PtyScpiServer) -> None:
    with ScpiDmm("voltmeter_x", pty_server.url, timeout_s=TIMEOUT_S, configure=False) as dmm:
        assert dmm.identity() == DEFAULT_IDN
    assert bytes(pty_server.received) == b"*IDN?\n"


def test_a_refused_setting_is_a_driver_error(server: Server) -> None:
    with pytest.raises(DriverError, match='instrument error -222 "Data out of range"') as caught:
        open_dmm(server, range_v=2000)
    assert_names_the_instrument(caught.value, server, "CONF:VOLT:DC 2000")


def test_an_instrument_error_on_the_sample_count_then_a_clean_retry(pty_server: PtyScpiServer) -> None:
    with open_dmm(pty_server) as dmm:
        pty_server.fail_next_command(-113, "Undefined header", header="SAMP:COUN")
        with pytest.raises(DriverError, match='instrument error -113 "Undefined header"') as caught:
            dmm.read_volts(5)
        assert_names_the_instrument(caught.value, pty_server, "SAMP:COUN 5")
        assert dmm.read_volts(5) == pytest.approx([0.001, 0.002, 0.003, 0.004, 0.005])
    assert sent_after_configure(pty_server) == (b"SAMP:COUN 5\nSYST:ERR?\nSYST:ERR?\nSAMP:COUN 5\nSYST:ERR?\nREAD?\n")


def test_every_queued_error_is_reported_and_the_queue_left_empty(pty_server: PtyScpiServer) -> None:
    with open_dmm(pty_server) as dmm:
        pty_server.instrument.push_error(-410, "Query INTERRUPTED")
        with pytest.raises(DriverError, match='-410 "Query INTERRUPTED"; -222 "Data out of range"'):
            dmm.read_volts(60000)
        assert not pty_server.instrument.errors


def test_overload_is_a_driver_error(pty_server: PtyScpiServer) -> None:
    pty_server.instrument.source = lambda: 15.0
    with open_dmm(pty_server) as dmm, pytest.raises(DriverError, match="overload.*10 V range") as caught:
        dmm.read_volts()
    assert_names_the_instrument(caught.value, pty_server, "READ?")


def test_a_dropped_reply_is_a_driver_error_and_the_next_read_works(server: Server) -> None:
    with open_dmm(server) as dmm:
        dmm.read_volts()
        server.drop_next_reply()
        started = time.monotonic()
        with pytest.raises(DriverError, match=f"no reply within {TIMEOUT_S:g} s") as caught:
            dmm.read_volts()
        assert time.monotonic() - started >= TIMEOUT_S
        assert sent_after_configure(server).endswith(b"READ?\nREAD?\n"), "asked once, not again"
        assert_names_the_instrument(caught.value, server, "READ?")
        assert dmm.read_volts() == [0.003]


def test_a_late_reply_is_discarded_not_taken_for_the_next_answer(server: Server) -> None:
    """The late reply (0.002) arrives while the driver waits for the line to fall quiet before its
    next command, however soon that command comes; taken for the next answer, it would read 0.002."""
    with open_dmm(server, quiet_s=2.0) as dmm:
        dmm.read_volts()
        server.delay_next_reply(TIMEOUT_S + 0.1)
        with pytest.raises(DriverError, match="no reply") as caught:
            dmm.read_volts()
        assert_names_the_instrument(caught.value, server, "READ?")
        assert dmm.read_volts() == [0.003]
        assert dmm.identity() == DEFAULT_IDN


def test_a_reply_already_waiting_is_discarded_without_waiting_for_it_again(server: Server) -> None:
    with open_dmm(server) as dmm:
        dmm.read_volts()
        sent = server.transmitted_bytes
        server.delay_next_reply(TIMEOUT_S + 0.1)
        with pytest.raises(DriverError, match="no reply"):
            dmm.read_volts()
        assert wait_until(lambda: server.transmitted_bytes > sent), "the late reply was never sent"
        assert dmm.read_volts() == [0.003]


def test_the_rest_of_a_long_garbled_reply_still_arriving_is_discarded() -> None:
    """Paced at 115200 Bd, 4000 bytes of garbage take 0.35 s; the driver gives up on them after
    about a thousand, while the rest is still on the wire. Its next command waits for them to end
    (the line quiet for quiet_s) instead of reading them as the next reply."""
    with PtyScpiServer(Ramp(), baudrate=115200) as paced, open_dmm(paced, baudrate=115200) as dmm:
        dmm.read_volts(3)
        paced.garble_next_reply(b"+1" * 2000)
        with pytest.raises(DriverError, match="bytes without a line end"):
            dmm.read_volts(3)
        assert dmm.read_volts(3) == pytest.approx([0.007, 0.008, 0.009])


def test_an_instrument_that_never_falls_silent_is_an_error_not_a_hang() -> None:
    """8000 bytes at 9600 Bd (8.3 s): after the first thousand, resynchronising gives up at ten
    quiet periods (3 s) instead of waiting for the end. The line is never quiet for 0.3 s meanwhile:
    a chunk of the paced reply comes every 17 ms."""
    with PtyScpiServer(Ramp(), baudrate=9600) as paced, open_dmm(paced, quiet_s=0.3) as dmm:
        paced.garble_next_reply(b"+1" * 4000)
        with pytest.raises(DriverError, match="bytes without a line end"):
            dmm.read_volts()
        with pytest.raises(DriverError, match=r"still sending after 3 s of discarding") as caught:
            dmm.read_volts()
        assert_names_the_instrument(caught.value, paced, "SAMP:COUN 1; SYST:ERR?")
        assert "прибор всё ещё передаёт после 3 с отбрасывания" in render(caught.value.said, "ru")
        assert "ресинхронизация ждёт 0,3 с тишины" in render(caught.value.said, "ru")


def test_the_timeout_allows_for_the_integration_time(pty_server: PtyScpiServer) -> None:
    """Two readings at 100 NPLC integrate for 4 s: a reply 2 s late is in time."""
    with open_dmm(pty_server, nplc=100) as dmm:
        dmm.read_volts(2)
        pty_server.delay_next_reply(2 * TIMEOUT_S)
        assert dmm.read_volts(2) == pytest.approx([0.003, 0.004])


def test_a_garbled_reading_on_either_transport(server: Server) -> None:
    with open_dmm(server) as dmm:
        dmm.read_volts()
        server.garble_next_reply()
        with pytest.raises(DriverError, match=r"garbled reply '\+#\.#+E-##': '\+#\.#+E-##' is not a number"):
            dmm.read_volts()
        assert dmm.read_volts() == [0.003]


@pytest.mark.parametrize(
    ("replacement", "reason"),
    [
        (None, r"garbled reply '\+#\.########E-##,\+#.*': '\+#\.########E-##' is not a number"),
        (b"+1.0E+00,+2.0E+00\r\n", "garbled reply '\\+1.0E\\+00,\\+2.0E\\+00': 2 values instead of 3"),
        (b"+1.0E+00,,+2.0E+00\r\n", "'' is not a number"),
        (b"1_0,2,3\r\n", "'1_0' is not a number"),
        (b"\xff\xfe\r\n", "not ASCII"),
        (b"+1.23", r"incomplete reply b'\+1.23': no line end within 1 s"),
        (b"+1" * 2000, "bytes without a line end"),
    ],
)
def test_garbled_short_and_wrong_count_replies(
    pty_server: PtyScpiServer, replacement: bytes | None, reason: str
) -> None:
    with open_dmm(pty_server) as dmm:
        dmm.read_volts(3)
        pty_server.garble_next_reply(replacement)
        with pytest.raises(DriverError, match=reason) as caught:
            dmm.read_volts(3)
        assert_names_the_instrument(caught.value, pty_server, "READ?")
        assert dmm.read_volts(3) == pytest.approx([0.007, 0.008, 0.009])


def test_a_garbled_error_query_reply(pty_server: PtyScpiServer) -> None:
    with open_dmm(pty_server) as dmm:
        pty_server.garble_next_reply(b"OK\r\n")
        with pytest.raises(DriverError, match="garbled reply 'OK' to the error query") as caught:
            dmm.read_volts(2)
        assert_names_the_instrument(caught.value, pty_server, "SYST:ERR?")


def test_a_closed_connection_is_recovered_by_one_reconnect(tcp_server: TcpScpiServer) -> None:
    with open_dmm(tcp_server) as dmm:
        assert dmm.read_volts() == [0.001]
        tcp_server.close_on_next_line()
        assert dmm.read_volts() == [0.002]
        assert tcp_server.connections == 2
    assert sent_after_configure(tcp_server) == (
        b"SAMP:COUN 1\nSYST:ERR?\nREAD?\nREAD?\n" + CONFIGURE_BYTES + b"SAMP:COUN 1\nSYST:ERR?\nREAD?\n"
    )


def test_identity_after_a_reconnect_and_the_configuration_restored_on_the_next_read(tcp_server: TcpScpiServer) -> None:
    with open_dmm(tcp_server) as dmm:
        tcp_server.close_on_next_line()
        assert dmm.identity() == DEFAULT_IDN
        tcp_server.instrument.handle("CONF:VOLT:DC 1000")
        dmm.read_volts()
        assert tcp_server.instrument.range_v == 10.0


def test_a_second_loss_after_the_reconnect_is_a_driver_error(tcp_server: TcpScpiServer) -> None:
    with open_dmm(tcp_server) as dmm:
        tcp_server.close_on_next_line()
        original = tcp_server._serve_lines

        def close_again(buffer: bytearray, fd: int) -> bool:
            tcp_server.close_on_next_line()
            return original(buffer, fd)

        tcp_server._serve_lines = close_again  # type: ignore[method-assign]
        with pytest.raises(DriverError, match="connection lost .*again after one reconnect") as caught:
            dmm.read_volts()
        assert caught.value.port == tcp_server.url
        assert re.search(r": соединение потеряно \(.+\), и снова после повторного подключения", said_ru(caught.value))
        assert caught.value.sent in ("*CLS; *RST; SYST:ERR?", "SYST:ERR?")


def test_an_unplugged_pty_is_a_driver_error_naming_the_port() -> None:
    server = PtyScpiServer(Ramp()).start()
    try:
        dmm = ScpiDmm("voltmeter_y", server.port, timeout_s=TIMEOUT_S)
        server.close_on_next_line()
        with pytest.raises(DriverError, match="connection lost .*reopening failed: cannot open") as caught:
            dmm.read_volts()
        assert "; открыть порт снова не удалось: порт не открывается: «" in said_ru(caught.value)
        assert (caught.value.instrument, caught.value.port) == ("voltmeter_y", server.port)
        assert caught.value.sent in ("SAMP:COUN 1; SYST:ERR?", "SYST:ERR?")
        with pytest.raises(DriverError, match=r"the port is closed \(reopening failed") as closed:
            dmm.read_volts()
        assert "порт закрыт (после потери соединения открыть порт снова не удалось: порт не открывается" in said_ru(
            closed.value
        )
    finally:
        server.stop()


def test_a_second_driver_on_the_same_pty_after_the_first_closed() -> None:
    with PtyScpiServer(Ramp()) as server:
        ScpiDmm("voltmeter_x", server.port, timeout_s=TIMEOUT_S).close()
        with ScpiDmm("voltmeter_x", server.port, timeout_s=TIMEOUT_S) as dmm:
            assert dmm.read_volts() == [0.001]


def test_loop_url_echoes_exactly_what_the_driver_writes() -> None:
    with ScpiDmm("voltmeter_x", "loop://", timeout_s=TIMEOUT_S, configure=False) as dmm:
        assert dmm.identity() == "*IDN?"
        with pytest.raises(DriverError, match="garbled reply 'SAMP:COUN 4' to the error query") as caught:
            dmm.read_volts(4)
        assert (caught.value.port, caught.value.sent) == ("loop://", "SYST:ERR?")


def test_configuring_on_loop_fails_cleanly_on_the_first_check() -> None:
    with pytest.raises(DriverError, match=r"on loop://: garbled reply '\*CLS' to the error query"):
        ScpiDmm("voltmeter_x", "loop://", timeout_s=TIMEOUT_S)


def test_a_port_that_does_not_exist() -> None:
    with pytest.raises(DriverError, match="voltmeter_x on /dev/nonexistent-npo-port: cannot open the port"):
        ScpiDmm("voltmeter_x", "/dev/nonexistent-npo-port")


def test_closed_driver_and_bad_sample_counts(pty_server: PtyScpiServer) -> None:
    dmm = open_dmm(pty_server)
    for samples in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="samples must be a positive integer"):
            dmm.read_volts(samples)  # type: ignore[arg-type]
    dmm.close()
    dmm.close()
    with pytest.raises(DriverError, match=r"the port is closed \(closed by the program\)") as caught:
        dmm.read_volts()
    assert said_ru(caught.value).endswith(": порт закрыт (закрыт программой)")


def test_readings_at_115200_baud_never_beat_the_link() -> None:
    """How near the link's limit the driver comes is measured by the link benchmark
    (``dmm_link_efficiency``), not here: a loaded machine only slows it."""
    with (
        PtyScpiServer(lambda: 1.0, baudrate=115200) as server,
        ScpiDmm("voltmeter_x", server.port, baudrate=115200, timeout_s=1.0) as dmm,
    ):
        started = time.monotonic()
        for _ in range(5):
            assert dmm.read_volts(100) == [1.0] * 100
        readings_per_s = 500 / (time.monotonic() - started)
    link_limit = 115200 / 10 / 16
    assert readings_per_s <= 1.01 * link_limit


def test_a_meter_left_waiting_for_triggers_is_reset_before_it_is_armed_again(server: Server) -> None:
    """A series armed the meter and failed before its triggers came (the platform stopped): the meter
    is still in wait-for-trigger, where another INIT is ignored with -213 "Init ignored". The retried
    series' arming therefore starts with *CLS *RST and the configuration, then arms afresh; without
    it the retry failed with the -213 and the series lost its ДУС amplitude. No clock is wired to
    the simulated trigger system, so no trigger ever comes."""
    with open_dmm(server) as dmm:
        dmm.arm_external(4)
        assert server.instrument.trigger.waiting
        dmm.arm_external(3)
        assert server.instrument.trigger.waiting and server.instrument.trigger.count == 3
        assert server.instrument.errors == deque()
    arm_4 = b"TRIG:SOUR EXT\nSYST:ERR?\nTRIG:COUN 4\nSYST:ERR?\nSAMP:COUN 1\nSYST:ERR?\nINIT\nSYST:ERR?\n"
    arm_3 = arm_4.replace(b"TRIG:COUN 4", b"TRIG:COUN 3")
    assert bytes(server.received) == CONFIGURE_BYTES + arm_4 + CONFIGURE_BYTES + arm_3
