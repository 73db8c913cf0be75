"""The instrument links: how close the drivers come to what their links allow.

* ``dmm_link_efficiency``: voltmeter readings per second through `drivers.scpi_dmm.ScpiDmm` over a
  simulated 115200-baud RS-232 link (a pty whose far end, `PtyScpiServer`, paces both directions at
  10 bits a byte), against the link's own limit. The limit counts the bytes the driver actually sends
  and receives per ``READ?`` of N samples: a command must arrive before its reply starts and the
  next command waits for the reply, so one exchange takes (sent + received) × 10 / 115200 s and the
  limit is N readings per exchange time. For N = 100 (``dmm_link_efficiency``, target ≥ 0.9) and
  N = 1 (``dmm_link_efficiency_1``). ``dmm_driver_vs_bare*`` compare the driver with a bare
  ``os.write``/``os.read`` loop on the same link, in alternating rounds: the driver's own share of
  what is lost, the median of the rounds' ratios. At N = 1 the target ≥ 0.9 is this ratio's, not the
  link's: an exchange there is 2.0 ms, and each costs two process wake-ups (the simulator's on the
  command, the driver's on the reply), which on an idle machine take some 100 µs and on a shared
  2-core one under a load of 8 up to milliseconds: the bare loop itself then reaches 0.4–0.7 of the
  limit (0.905 idle), so the link's ratio measures the machine's scheduling, which no driver can
  change, and the driver's is what the driver adds to it. At N = 100 (140 ms an exchange) the
  wake-ups vanish and the link's own ratio keeps its target.
* ``modbus_vs_bare``: platform polls per second through `drivers.modbus_platform.ModbusPlatform`
  (``status()``: the one-request poll `run_series` makes — input registers 0–71, status, 16 event
  slots, SAMPLE_COUNT and EVENT_SEQ) ÷ a bare pymodbus client making the same request in a loop, alternating rounds on the same
  simulated Modbus TCP server; the median of the rounds' ratios.
* ``modbus_rtu_link_efficiency``: the same poll over Modbus RTU on a pty paced at 19200 Bd 8N2
  (`PtyRtuLine` with ``paced``), against the line's own limit: the request (8 bytes) and the reply
  (149) at 11 bits a character, and the 3.5-character silence that ends each of the two frames.
  ``modbus_rtu_vs_bare``: against a bare pymodbus serial client on the same line (which leaves no
  silence before its next request, as the specification requires the driver to).
* ``dmm_lan_vs_bare``: voltmeter readings per second through the driver on the instrument's LAN
  socket (``host``/``port``, an unpaced simulated voltmeter) ÷ a bare socket loop sending ``READ?``
  and reading to the newline; ``dmm_visa_vs_lan``: the driver through VISA
  (``TCPIP::127.0.0.1::PORT::SOCKET``, pyvisa-py) ÷ the driver on the raw socket: what VISA costs.
  Neither has a target: with no link time at all they weigh the driver's few microseconds of checks
  per reading (a ~30 µs loopback exchange), where a LAN voltmeter's own ``READ?`` at 1 NPLC takes
  20 ms.

The simulators run in a process of their own, as the instruments are on the bench: in the driver's
process they would hold the interpreter lock while the driver wants it (the paced voltmeter spins
for the last 200 µs before a reply is due), which cost the driver about 5 % at N = 1.

What is left at N = 1 (an exchange is 23 bytes, 2.0 ms): about 50 µs of pty transfer and thread
wake-ups, which a bare loop pays too, and some 40–80 µs of pyserial (a ``select`` and a ``Timeout``
per ``read``: ~7 µs against ~1 µs for ``os.read``, three reads per reply) and of the driver's checks.
At N = 100 (1607 bytes, 140 ms) the fixed costs vanish.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import select
import socket
import statistics
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection
from typing import Any

from pymodbus.client import ModbusSerialClient, ModbusTcpClient

from benchmarks.common import Figure, at_least, calls_per_second
from drivers.modbus_platform import POLL_REGISTERS, ModbusPlatform
from drivers.scpi_dmm import BITS_PER_BYTE, ScpiDmm
from drivers.sim.modbus_server import RTU_LINE, SimModbusServer
from drivers.sim.model import DeviceModel
from drivers.sim.scpi_server import PtyScpiServer, TcpScpiServer

BAUDRATE = 115200
TARGET = 0.9
DMM_ROUNDS = {100: (6, 0.3), 1: (30, 0.05)}
"""Samples per READ? → rounds of each side and their length: at N = 1 many short rounds, so that the
driver's and the bare loop's of a pair share the machine's load of the moment."""
MODBUS_ROUNDS, MODBUS_ROUND_S = 24, 0.12
RTU_ROUNDS, RTU_ROUND_S = 4, 1.0
LAN_ROUNDS, LAN_ROUND_S = 12, 0.15
# one poll on RTU: unit, function, address, count, CRC; unit, function, byte count, the registers, CRC
RTU_REQUEST_BYTES, RTU_REPLY_BYTES = 8, 5 + 2 * POLL_REGISTERS
_SPAWN = multiprocessing.get_context("spawn")


class _Source:
    """A slowly changing voltage, so every reading has the full width of a real one."""

    def __init__(self) -> None:
        self.volts = -1.234567

    def __call__(self) -> float:
        self.volts += 1.1e-6
        return self.volts


def _serve_voltmeter(conn: Connection, baudrate: int) -> None:
    """In the server process: a paced simulated voltmeter on a pty; answers "bytes" and "stop"."""
    with PtyScpiServer(_Source(), baudrate=baudrate) as server:
        conn.send(server.url)
        while (request := conn.recv()) != "stop":
            if request == "bytes":
                conn.send((len(server.received), server.transmitted_bytes))


def _serve_modbus(conn: Connection) -> None:
    """In the server process: the simulated platform drive and relay on Modbus TCP; answers "stop"."""
    with SimModbusServer(DeviceModel(time_scale=1.0), port=0) as server:
        conn.send(server.port)
        conn.recv()


def _serve_modbus_rtu(conn: Connection) -> None:
    """In the server process: the drive and the relay on a Modbus RTU line paced at its baud rate."""
    with SimModbusServer(DeviceModel(time_scale=1.0), transport="rtu", control_unit=None, paced=True) as server:
        conn.send(server.device)
        conn.recv()


def _serve_voltmeters_lan(conn: Connection) -> None:
    """In the server process: three unpaced simulated voltmeters on TCP sockets (one client each: a
    voltmeter's socket serves one connection at a time)."""
    with contextlib.ExitStack() as stack:
        servers = [stack.enter_context(TcpScpiServer(_Source())) for _ in range(3)]
        conn.send([server.port for server in servers])
        conn.recv()


@contextlib.contextmanager
def server_process(target: Callable[..., None], *args: object) -> Iterator[tuple[Any, Connection]]:
    """Run a simulated instrument in its own process, as the real one is on the bench: the driver
    and the simulator then do not share an interpreter lock. Yields what the server sent first
    (its address) and the connection to it."""
    ours, theirs = _SPAWN.Pipe()
    process = _SPAWN.Process(target=target, args=(theirs, *args), daemon=True)
    process.start()
    try:
        if not ours.poll(30):
            raise RuntimeError(f"the simulator process ({target.__name__}) did not start")
        yield ours.recv(), ours
    finally:
        with contextlib.suppress(OSError):
            ours.send("stop")
        process.join(5)
        if process.is_alive():
            process.kill()


def dmm_link(samples: int) -> dict[str, float]:
    """Readings per second through the driver and through a bare loop on the same paced pty (raw
    ``os.write``/``os.read`` of the same command and reply), in alternating rounds: the medians of
    the rounds' rates and of the rounds' ratios, driver ÷ bare; bytes per exchange; the link's limit."""
    rounds, round_s = DMM_ROUNDS[samples]
    with server_process(_serve_voltmeter, BAUDRATE) as (url, server):
        dmm = ScpiDmm("voltmeter_x", url, baudrate=BAUDRATE, timeout_s=2.0)
        raw = os.open(url, os.O_RDWR | os.O_NOCTTY)
        command = b"READ?\n"

        def bare_read() -> None:
            os.write(raw, command)
            reply = b""
            while not reply.endswith(b"\n"):
                # the port is in pyserial's raw mode (VMIN = VTIME = 0): wait for data, then read it
                if not select.select([raw], [], [], 2.0)[0]:
                    raise RuntimeError("no reply from the simulated voltmeter within 2 s")
                reply += os.read(raw, 65536)

        def link_bytes() -> tuple[int, int]:
            server.send("bytes")
            return server.recv()

        try:
            dmm.read_volts(samples)  # sets the sample count: from here on, each read is one READ?
            bare_read()
            rates: dict[str, list[float]] = {"driver": [], "bare": []}
            exchanges = sent = received = 0
            for round_number in range(rounds):
                pair = [("driver", lambda: dmm.read_volts(samples)), ("bare", bare_read)]
                for name, call in pair if round_number % 2 == 0 else pair[::-1]:  # no order bias
                    sent0, received0 = link_bytes()
                    n, t = calls_per_second(call, round_s)
                    sent1, received1 = link_bytes()
                    rates[name].append(n * samples / t)
                    if name == "driver":
                        exchanges += n
                        sent += sent1 - sent0
                        received += received1 - received0
        finally:
            dmm.close()
            os.close(raw)
    per_sent, per_received = sent / exchanges, received / exchanges
    exchange_s = (per_sent + per_received) * BITS_PER_BYTE / BAUDRATE
    return {
        "rate": statistics.median(rates["driver"]),
        "bare": statistics.median(rates["bare"]),
        "ratio": statistics.median(d / b for d, b in zip(rates["driver"], rates["bare"], strict=True)),
        "limit": samples / exchange_s,
        "sent": per_sent,
        "received": per_received,
        "rounds": rounds,
    }


def modbus_polls() -> dict[str, float]:
    """Polls per second through the driver and through a bare client, alternating rounds on one server."""
    with server_process(_serve_modbus) as (port, _):
        platform = ModbusPlatform("platform", host="127.0.0.1", port=port)
        bare = ModbusTcpClient("127.0.0.1", port=port, timeout=1.0, retries=0)

        def bare_poll() -> None:
            response = bare.read_input_registers(0, count=POLL_REGISTERS, device_id=1)
            if response.isError() or len(response.registers) != POLL_REGISTERS:
                raise RuntimeError(f"bare poll failed: {response}")

        try:
            bare.connect()
            platform.status()
            bare_poll()
            counts, times = {"driver": 0, "bare": 0}, {"driver": 0.0, "bare": 0.0}
            ratios = []
            for round_number in range(MODBUS_ROUNDS):
                rates = {}
                pair = [("driver", platform.status), ("bare", bare_poll)]
                for name, call in pair if round_number % 2 == 0 else pair[::-1]:  # no order bias
                    n, t = calls_per_second(call, MODBUS_ROUND_S)
                    counts[name] += n
                    times[name] += t
                    rates[name] = n / t
                ratios.append(rates["driver"] / rates["bare"])
        finally:
            platform.close()
            bare.close()
    # the median of the rounds' ratios: a burst of load on the machine spoils one round, not the figure
    return {
        "driver": counts["driver"] / times["driver"],
        "bare": counts["bare"] / times["bare"],
        "ratio": statistics.median(ratios),
    }


def modbus_rtu_polls() -> dict[str, float]:
    """Polls per second over the paced RTU line through the driver and through a bare pymodbus serial
    client, alternating rounds (a serial port opens for one client at a time); the line's limit."""
    line = RTU_LINE
    settings = {"baudrate": line.baudrate, "parity": line.parity, "stopbits": line.stopbits}
    exchange_s = (RTU_REQUEST_BYTES + RTU_REPLY_BYTES) * line.character_s + 2 * line.frame_gap_s
    counts, times = {"driver": 0, "bare": 0}, {"driver": 0.0, "bare": 0.0}
    with server_process(_serve_modbus_rtu) as (device, _):
        for round_number in range(2 * RTU_ROUNDS):
            if round_number % 2 == 0:
                with ModbusPlatform(port=device, **settings) as platform:  # type: ignore[arg-type]
                    platform.status()
                    n, t = calls_per_second(platform.status, RTU_ROUND_S)
                name = "driver"
            else:
                bare = ModbusSerialClient(device, timeout=1.0, retries=0, **settings)  # type: ignore[arg-type]

                def bare_poll(client: ModbusSerialClient = bare) -> None:
                    response = client.read_input_registers(0, count=POLL_REGISTERS, device_id=1)
                    if response.isError() or len(response.registers) != POLL_REGISTERS:
                        raise RuntimeError(f"bare RTU poll failed: {response}")

                try:
                    bare.connect()
                    bare_poll()
                    n, t = calls_per_second(bare_poll, RTU_ROUND_S)
                finally:
                    bare.close()
                name = "bare"
            counts[name] += n
            times[name] += t
    rate = counts["driver"] / times["driver"]
    if rate * exchange_s > 1.05:
        raise RuntimeError(f"{rate:.1f} polls/s beat the line's limit {1 / exchange_s:.1f}: the pty is not paced")
    return {"driver": rate, "bare": counts["bare"] / times["bare"], "limit": 1 / exchange_s}


def dmm_lan() -> dict[str, float]:
    """Readings per second (1 per READ?) through the driver on the raw socket, through VISA, and from
    a bare socket loop, alternating rounds, each on a simulated voltmeter of its own."""
    with server_process(_serve_voltmeters_lan) as (ports, _):
        lan = ScpiDmm("voltmeter_x", ports[0], host="127.0.0.1", timeout_s=2.0)
        visa = ScpiDmm("voltmeter_x", resource=f"TCPIP::127.0.0.1::{ports[1]}::SOCKET", timeout_s=2.0)
        raw = socket.create_connection(("127.0.0.1", ports[2]), timeout=2.0)
        raw.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

        def bare_read() -> None:
            raw.sendall(b"READ?\n")
            reply = b""
            while not reply.endswith(b"\n"):
                chunk = raw.recv(65536)
                if not chunk:
                    raise RuntimeError("the simulated voltmeter closed the connection")
                reply += chunk

        calls = {"lan": lambda: lan.read_volts(1), "visa": lambda: visa.read_volts(1), "bare": bare_read}
        counts, times = dict.fromkeys(calls, 0), dict.fromkeys(calls, 0.0)
        try:
            for call in calls.values():
                call()
            for round_number in range(LAN_ROUNDS):
                order = list(calls.items())
                for name, call in order[round_number % 3 :] + order[: round_number % 3]:
                    n, t = calls_per_second(call, LAN_ROUND_S)
                    counts[name] += n
                    times[name] += t
        finally:
            lan.close()
            visa.close()
            raw.close()
    return {name: counts[name] / times[name] for name in calls}


def run() -> list[Figure]:
    figures = []
    for samples in (100, 1):
        r = dmm_link(samples)
        suffix = "" if samples == 100 else "_1"
        ratio = r["rate"] / r["limit"]
        what = f"voltmeter readings/s over a 115200-baud link ÷ the link's limit, {samples} samples per READ?"
        note = (
            f"{r['rate']:.1f} of {r['limit']:.1f} readings/s, the median of {r['rounds']} rounds; "
            f"{r['sent']:.0f} bytes sent and {r['received']:.0f} received per exchange"
        )
        if samples == 1:
            # the machine's two process wake-ups an exchange, not the driver: see the module doc
            figures.append(Figure(f"dmm_link_efficiency{suffix}", ratio, "", what, note=note))
        else:
            figures.append(at_least(f"dmm_link_efficiency{suffix}", ratio, TARGET, "", what, note=note))
        figures.append(
            Figure(
                f"dmm_readings_per_s{suffix}",
                r["rate"],
                "1/s",
                f"voltmeter readings per second at 115200 Bd, {samples} per READ?",
            )
        )
        figures.append(
            Figure(
                f"dmm_link_limit_per_s{suffix}",
                r["limit"],
                "1/s",
                f"the link's limit at 115200 Bd, 10 bits a byte, {samples} per READ?",
            )
        )
        what = (
            f"driver readings/s ÷ a bare os.write/os.read loop on the same paced pty, {samples} per READ? "
            f"(the driver's own share of the gap to the limit), the median of {r['rounds']} rounds' ratios"
        )
        note = f"bare: {r['bare']:.1f} readings/s, {r['bare'] / r['limit']:.3f} of the limit"
        if samples == 1:
            figures.append(at_least(f"dmm_driver_vs_bare{suffix}", r["ratio"], TARGET, "", what, note=note))
        else:
            figures.append(Figure(f"dmm_driver_vs_bare{suffix}", r["ratio"], "", what, note=note))
    polls = modbus_polls()
    figures.append(
        at_least(
            "modbus_vs_bare",
            polls["ratio"],
            TARGET,
            "",
            "platform polls/s through ModbusPlatform.status() ÷ a bare pymodbus loop, same request and server",
            note=f"{polls['driver']:.0f} vs {polls['bare']:.0f} polls/s of {POLL_REGISTERS} input registers",
        )
    )
    figures.append(
        Figure(
            "modbus_driver_polls_per_s",
            polls["driver"],
            "1/s",
            "platform polls per second through the driver (Modbus TCP, localhost simulator)",
        )
    )
    figures.append(
        Figure(
            "modbus_bare_polls_per_s", polls["bare"], "1/s", "the same request per second from a bare pymodbus client"
        )
    )
    rtu = modbus_rtu_polls()
    figures.append(
        at_least(
            "modbus_rtu_link_efficiency",
            rtu["driver"] / rtu["limit"],
            TARGET,
            "",
            f"platform polls/s over Modbus RTU at {RTU_LINE} ÷ the line's limit (characters and the two "
            "3.5-character silences of an exchange)",
            note=f"{rtu['driver']:.2f} of {rtu['limit']:.2f} polls/s",
        )
    )
    figures.append(
        Figure(
            "modbus_rtu_vs_bare",
            rtu["driver"] / rtu["bare"],
            "",
            "driver polls/s over RTU ÷ a bare pymodbus serial client on the same line (which keeps no silence "
            "before its next request)",
            note=f"bare: {rtu['bare']:.2f} polls/s",
        )
    )
    lan = dmm_lan()
    figures.append(
        Figure(
            "dmm_lan_vs_bare",
            lan["lan"] / lan["bare"],
            "",
            "voltmeter readings/s through the driver on a LAN socket ÷ a bare socket loop, 1 sample per READ?, "
            "an unpaced simulated voltmeter (the driver's checks per reading, against no link time at all)",
            note=f"{lan['lan']:.0f} vs {lan['bare']:.0f} readings/s",
        )
    )
    figures.append(
        Figure(
            "dmm_visa_vs_lan",
            lan["visa"] / lan["lan"],
            "",
            "voltmeter readings/s through VISA (TCPIP SOCKET, pyvisa-py) ÷ the driver on the raw socket",
            note=f"{lan['visa']:.0f} vs {lan['lan']:.0f} readings/s",
        )
    )
    return figures
