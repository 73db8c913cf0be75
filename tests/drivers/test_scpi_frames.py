"""The voltmeter driver byte for byte on each of its transports, against exchanges written from the
34401A's and the 34461A's manuals, not from our simulator (docs/instruments.md quotes the passages).

What the manuals say, and so what the scripts here hold:

* commands are terminated by a newline (LF); the 34401A's replies on RS-232 end in CR LF, a Keysight
  LAN socket's in a newline ("All query responses will also be terminated with a newline", the
  SCPI socket services of Keysight's LAN instruments);
* on RS-232 the 34401A must be put in remote with ``SYSTem:REMote``; on LAN and GPIB there is no such
  step;
* ``SYSTem:ERRor?`` returns one error a query, ``+0,"No error"`` once the queue is empty;
* a reading beyond the range is the overload value, ``+9.90000000E+37`` (``±9.9E+37``);
* on external trigger (the 34401A User's Guide, "Triggering Commands"): ``TRIGger:SOURce
  {BUS|IMMediate|EXTernal}`` ("a hardware trigger from the rear-panel Ext Trig (external trigger)
  terminal"); ``INITiate`` changes "the state of the triggering system from the "idle" state to the
  "wait-for-trigger" state … The readings are placed in the multimeter's internal memory (up to 512
  readings can be stored) … Use the FETCh? command to retrieve reading results"; ``TRIGger:COUNt``,
  the triggers accepted before returning to idle, and ``SAMPle:COUNt``, the readings per trigger.

Each test plays the exchange at the far end of a real pty or loopback socket (a scripted peer) and
runs the real driver over pyserial, a raw socket or PyVISA with pyvisa-py.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from support.scripted_peer import Late, ScriptedPeer

from drivers.errors import DriverError
from drivers.scpi_dmm import ScpiDmm

OK_RS232, OK_LAN = b'+0,"No error"\r\n', b'+0,"No error"\n'


def configure_script(ok: bytes, *, remote: bool) -> list[tuple[bytes, bytes | Late]]:
    script: list[tuple[bytes, bytes | Late]] = [(b"*CLS\n*RST\nSYST:ERR?\n", ok)]
    if remote:
        script.append((b"SYST:REM\nSYST:ERR?\n", ok))
    script += [(b"CONF:VOLT:DC 10\nSYST:ERR?\n", ok), (b"VOLT:DC:NPLC 1\nSYST:ERR?\n", ok)]
    return script


Opener = Callable[[ScriptedPeer], ScpiDmm]


def rs232(peer: ScriptedPeer) -> ScpiDmm:
    return ScpiDmm("voltmeter_x", str(peer.address), timeout_s=2.0)


def lan(peer: ScriptedPeer) -> ScpiDmm:
    return ScpiDmm("voltmeter_x", int(peer.address), host="127.0.0.1", timeout_s=2.0)


def visa_socket(peer: ScriptedPeer) -> ScpiDmm:
    return ScpiDmm("voltmeter_x", resource=f"TCPIP::127.0.0.1::{peer.address}::SOCKET", timeout_s=2.0)


def visa_serial(peer: ScriptedPeer) -> ScpiDmm:
    return ScpiDmm("voltmeter_x", resource=f"ASRL{peer.address}::INSTR", timeout_s=2.0)


# (peer kind, the reply terminator, SYST:REM expected, how the driver opens it)
TRANSPORTS = {
    "rs232": ("pty", OK_RS232, True, rs232),
    "lan": ("tcp", OK_LAN, False, lan),
    "visa-tcpip-socket": ("tcp", OK_LAN, False, visa_socket),
    "visa-asrl": ("pty", OK_RS232, True, visa_serial),
}


@pytest.fixture(params=list(TRANSPORTS))
def transport(request: pytest.FixtureRequest) -> tuple[str, bytes, bool, Opener]:
    return TRANSPORTS[request.param]


def test_configure_identify_and_read(transport: tuple[str, bytes, bool, Opener]) -> None:
    kind, ok, remote, opener = transport
    end = ok[len(b'+0,"No error"') :]
    script = configure_script(ok, remote=remote) + [
        (b"*IDN?\n", b"HEWLETT-PACKARD,34401A,0,11-5-2" + end),
        (b"SAMP:COUN 3\nSYST:ERR?\n", ok),
        (b"READ?\n", b"-1.23456789E-01,+2.00000000E-03,+9.87654321E+00" + end),
    ]
    with ScriptedPeer(script, kind=kind) as peer:
        with opener(peer) as dmm:
            assert dmm.identity() == "HEWLETT-PACKARD,34401A,0,11-5-2"
            assert dmm.read_volts(3) == [-0.123456789, 0.002, 9.87654321]
        peer.check()


def test_an_overload_among_the_samples_is_refused_not_averaged(transport: tuple[str, bytes, bool, Opener]) -> None:
    kind, ok, remote, opener = transport
    end = ok[len(b'+0,"No error"') :]
    script = configure_script(ok, remote=remote) + [
        (b"SAMP:COUN 3\nSYST:ERR?\n", ok),
        (b"READ?\n", b"+1.00000000E+00,+9.90000000E+37,+1.00000000E+00" + end),
    ]
    with ScriptedPeer(script, kind=kind) as peer:
        with opener(peer) as dmm, pytest.raises(DriverError, match="overload: the input is beyond the 10 V range"):
            dmm.read_volts(3)
        peer.check()


def test_the_error_queue_is_drained_until_plus_zero(transport: tuple[str, bytes, bool, Opener]) -> None:
    kind, ok, remote, opener = transport
    end = ok[len(b'+0,"No error"') :]
    script = configure_script(ok, remote=remote) + [
        (b"SAMP:COUN 60000\nSYST:ERR?\n", b'-222,"Data out of range"' + end),
        (b"SYST:ERR?\n", b'-410,"Query INTERRUPTED"' + end),
        (b"SYST:ERR?\n", ok),
    ]
    with ScriptedPeer(script, kind=kind) as peer:
        with (
            opener(peer) as dmm,
            pytest.raises(DriverError, match='instrument error -222 "Data out of range"; -410 "Query INTERRUPTED"'),
        ):
            dmm.read_volts(60000)
        peer.check()


def test_the_reset_may_answer_late() -> None:
    """The reply behind *RST comes after the reset: it is given reset_s more than the timeout. The
    margins are a second either way, for a loaded machine."""
    script = configure_script(OK_RS232, remote=True)
    script[0] = (script[0][0], Late(2.0, OK_RS232))
    with ScriptedPeer(script) as peer:
        with ScpiDmm("voltmeter_x", str(peer.address), timeout_s=1.0, reset_s=2.0):
            pass
        peer.check()
    script = configure_script(OK_RS232, remote=True)[:1]
    script[0] = (script[0][0], Late(2.0, OK_RS232))
    with (
        ScriptedPeer(script) as peer,
        pytest.raises(DriverError, match=r"no reply within 1 s after sending 'SYST:ERR\?'"),
    ):
        ScpiDmm("voltmeter_x", str(peer.address), timeout_s=1.0, reset_s=0.0)


def test_a_visa_resource_that_cannot_open_is_named() -> None:
    with pytest.raises(DriverError, match=r"^voltmeter_x on ASRL/dev/nonexistent-npo::INSTR: cannot open the VISA"):
        ScpiDmm("voltmeter_x", resource="ASRL/dev/nonexistent-npo::INSTR", timeout_s=0.3)
    with pytest.raises(ValueError, match="a VISA resource names the whole connection"):
        ScpiDmm("voltmeter_x", 5025, host="127.0.0.1", resource="GPIB0::22::INSTR")


# ------------------------------------------------------------------ external trigger
READINGS = b"+1.00000000E-01,+2.00000000E-01,+3.00000000E-01"
ARM_3 = [b"TRIG:SOUR EXT\nSYST:ERR?\n", b"TRIG:COUN 3\nSYST:ERR?\n", b"SAMP:COUN 1\nSYST:ERR?\n", b"INIT\nSYST:ERR?\n"]


@pytest.mark.parametrize(("kind", "ok"), [("pty", OK_RS232), ("tcp", OK_LAN)], ids=["rs232", "lan"])
def test_arm_fetch_and_back_to_immediate(kind: str, ok: bytes) -> None:
    """Armed for 3 triggers, fetched; armed again (only INIT: the source and counts stand); then a
    plain reading puts the trigger source and count back first."""
    end = ok[len(b'+0,"No error"') :]
    script = configure_script(ok, remote=kind == "pty")
    script += [(line, ok) for line in ARM_3]
    script += [(b"FETC?\n", READINGS + end), (b"INIT\nSYST:ERR?\n", ok), (b"FETC?\n", Late(0.2, READINGS + end))]
    script += [(b"TRIG:SOUR IMM\nSYST:ERR?\n", ok), (b"TRIG:COUN 1\nSYST:ERR?\n", ok)]
    script += [(b"READ?\n", b"+5.00000000E-03" + end)]
    with ScriptedPeer(script, kind=kind) as peer:
        port = str(peer.address) if kind == "pty" else int(peer.address)
        with ScpiDmm("voltmeter_y", port, host=None if kind == "pty" else "127.0.0.1", timeout_s=0.5) as dmm:
            dmm.arm_external(3)
            assert dmm.fetch_readings(3) == [0.1, 0.2, 0.3]
            dmm.arm_external(3)
            assert dmm.fetch_readings(3) == [0.1, 0.2, 0.3]
            assert dmm.read_volts(1) == [0.005]
        peer.check()


def test_a_fetch_that_never_comes_resets_the_meter_before_its_next_use() -> None:
    """The triggers did not all come: FETC? is not answered, and the next use starts with *CLS *RST."""
    script = configure_script(OK_RS232, remote=True) + [(line, OK_RS232) for line in ARM_3]
    script += [(b"FETC?\n", b"")] + configure_script(OK_RS232, remote=True)
    script += [(b"SAMP:COUN 2\nSYST:ERR?\n", OK_RS232), (b"READ?\n", b"+1.0E-03,+2.0E-03\r\n")]
    with ScriptedPeer(script) as peer:
        with ScpiDmm("voltmeter_y", str(peer.address), timeout_s=0.3) as dmm:
            dmm.arm_external(3)
            with pytest.raises(DriverError, match=r"no reply within 0\.3\d* s after sending 'FETC\?'"):
                dmm.fetch_readings(3)
            assert dmm.read_volts(2) == [0.001, 0.002]
        peer.check()


def test_the_trigger_count_is_held_to_the_memory() -> None:
    with ScriptedPeer(configure_script(OK_LAN, remote=False), kind="tcp") as peer:
        with ScpiDmm("voltmeter_y", int(peer.address), host="127.0.0.1", timeout_s=0.5) as dmm:
            with pytest.raises(ValueError, match=r"the trigger count is 1 … 512 \(its memory\), not 513"):
                dmm.arm_external(513)
            assert dmm.trigger_interval_s() == pytest.approx(2 * (2 * 1 / 50 + 0.01))
        peer.check()
