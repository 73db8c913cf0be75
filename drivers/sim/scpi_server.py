"""A simulated 34401A-compatible voltmeter (the В7-78/1 dialect), served on a pty or a TCP socket.

`ScpiVoltmeter` is the instrument alone: the SCPI subset the bench uses, its state and its error
queue, with no I/O, so its behaviour can be tested line by line. `PtyScpiServer` and `TcpScpiServer`
put it on a real transport in a background thread, so the driver under test goes through pyserial
and the operating system exactly as it would with the instrument on a cable. Both can pace their
replies at a baud rate and inject the faults a real link has: lost, garbled and late replies, a
dropped connection, an instrument error.
"""

from __future__ import annotations

import math
import os
import re
import select
import socket
import threading
import time
import tty
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Self, TypeVar, cast

from drivers.sim.dmm_trigger import INFINITE_TRIGGERS, MAX_TRIGGERS, Source, TriggerError, TriggerSystem

DEFAULT_IDN = "NPO-BENCH,SIM-34401A,0,1.0"
RANGES_V = (0.1, 1.0, 10.0, 100.0, 1000.0)
NPLC_STEPS = (0.02, 0.2, 1.0, 10.0, 100.0)
MAX_SAMPLES = 50_000
ERROR_QUEUE_DEPTH = 20
OVERLOAD_V = 9.9e37
OVERRANGE = 1.2
BITS_PER_BYTE = 10

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_T = TypeVar("_T")


class _ScpiError(Exception):
    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code, self.message = code, message


@dataclass(frozen=True)
class Pending:
    """A query whose reply the instrument holds back until it is ready (FETCh? before the last
    reading): ``poll()`` is the reply, or None while it is not ready."""

    poll: Callable[[], str | None]


class ScpiVoltmeter:
    """The instrument state and its answers to one SCPI line each; thread-safe.

    ``source`` gives the voltage of one sample taken now (``READ?``); ``trigger`` is the trigger
    system and reading memory (`drivers.sim.dmm_trigger`) that ``INIT`` and ``FETCh?`` use, wired to
    the bench's sampling output for external triggers. ``on_request``, if given, is called before
    each line is handled and at each look at a held reply: a bench on the stepped clock moves its
    time on by a request there (`drivers.sim.bench`), so a held FETCh? is answered once the
    simulated time has come to its readings. After ``*RST`` the range is 10 V, the
    integration 10 NPLC, the sample count 1, the trigger source IMMediate and the trigger count 1, as
    on the 34401A; ``CONF`` also sets the sample count, the trigger source and count back. A reading
    beyond 120 % of the range reads as the overload value ±9.9E+37.
    """

    def __init__(
        self,
        source: Callable[[], float],
        *,
        idn: str = DEFAULT_IDN,
        trigger: TriggerSystem | None = None,
        on_request: Callable[[], None] | None = None,
    ) -> None:
        self.source, self.idn, self.on_request = source, idn, on_request
        self.trigger = trigger if trigger is not None else TriggerSystem()
        self.errors: deque[tuple[int, str]] = deque()
        self._lock = threading.Lock()
        self._injected: tuple[str, int, str] | None = None
        self._commands: list[tuple[re.Pattern[str], Callable[[str], str | Pending | None]]] = [
            (re.compile(r"\*IDN\?"), lambda _: self.idn),
            (re.compile(r"\*RST"), self._reset),
            (re.compile(r"\*CLS"), lambda _: self.errors.clear()),
            (re.compile(r"SYST(?:EM)?:REM(?:OTE)?"), lambda _: self._set_remote(True)),
            (re.compile(r"SYST(?:EM)?:LOC(?:AL)?"), lambda _: self._set_remote(False)),
            (re.compile(r"SYST(?:EM)?:ERR(?:OR)?(?::NEXT)?\?"), self._next_error),
            (re.compile(r"CONF(?:IGURE)?:VOLT(?:AGE)?:DC"), self._configure),
            (re.compile(r"(?:SENS(?:E)?:)?VOLT(?:AGE)?:DC:NPLC(?:YCLES)?"), self._set_nplc),
            (re.compile(r"SAMP(?:LE)?:COUN(?:T)?"), self._set_sample_count),
            (re.compile(r"TRIG(?:GER)?:SOUR(?:CE)?"), self._set_trigger_source),
            (re.compile(r"TRIG(?:GER)?:COUN(?:T)?"), self._set_trigger_count),
            (re.compile(r"INIT(?:IATE)?(?::IMM(?:EDIATE)?)?"), self._initiate),
            (re.compile(r"FETC(?:H)?\?"), self._fetch),
            (re.compile(r"READ\?"), self._read),
        ]
        self._reset("")

    def handle(self, line: str) -> str | Pending | None:
        """The reply to one line (without its terminator), `Pending` for one the instrument holds
        back, or None for a command or a failed query."""
        header, _, parameters = line.strip().partition(" ")
        header = header.upper()
        if self.on_request is not None:
            self.on_request()
        with self._lock:
            injected = self._injected
            if injected is not None and not header.endswith("?") and header.startswith(injected[0]):
                (_, code, message), self._injected = injected, None
                self._push_error(code, message)
                return None
            for pattern, action in self._commands:
                if pattern.fullmatch(header):
                    try:
                        return action(parameters.strip())
                    except _ScpiError as error:
                        self._push_error(error.code, error.message)
                        return None
            self._push_error(-113, "Undefined header")
            return None

    def push_error(self, code: int, message: str) -> None:
        """Queue an error as the instrument would: past the depth, the last one becomes -350."""
        with self._lock:
            self._push_error(code, message)

    def fail_next_command(self, code: int = -222, message: str = "Data out of range", *, header: str = "") -> None:
        """Refuse the next command (not a query) whose header starts with ``header`` (any command by
        default) with this error, instead of executing it."""
        with self._lock:
            self._injected = (header.upper(), code, message)

    def _push_error(self, code: int, message: str) -> None:
        if len(self.errors) < ERROR_QUEUE_DEPTH:
            self.errors.append((code, message))
        else:
            self.errors[-1] = (-350, "Queue overflow")

    def _reset(self, _: str) -> None:
        self.range_v: float | None = 10.0
        self.nplc, self.sample_count, self.remote = 10.0, 1, False
        self.trigger.reset()

    def _set_remote(self, remote: bool) -> None:
        self.remote = remote

    def _next_error(self, _: str) -> str:
        code, message = self.errors.popleft() if self.errors else (0, "No error")
        return f'{code:+d},"{message}"'

    def _configure(self, parameters: str) -> None:
        range_text = parameters.split(",")[0].strip().upper()
        if range_text in ("", "DEF", "AUTO"):
            self.range_v = None
        else:
            wanted_v = {"MIN": RANGES_V[0], "MAX": RANGES_V[-1]}.get(range_text) or abs(_number(range_text))
            self.range_v = _step_at_least(wanted_v, RANGES_V)
        self.sample_count = 1
        self.trigger.reset()

    def _set_nplc(self, parameters: str) -> None:
        text = _required(parameters).upper()
        wanted = {"MIN": NPLC_STEPS[0], "MAX": NPLC_STEPS[-1], "DEF": 10.0}.get(text) or _number(text)
        self.nplc = _step_at_least(wanted, NPLC_STEPS)

    def _set_sample_count(self, parameters: str) -> None:
        text = _required(parameters).upper()
        count = {"MIN": 1, "MAX": MAX_SAMPLES}.get(text) or _number(text)
        if count != int(count) or not 1 <= count <= MAX_SAMPLES:
            raise _ScpiError(-222, "Data out of range")
        self.sample_count = int(count)

    def _set_trigger_source(self, parameters: str) -> None:
        text = _required(parameters).upper()
        sources = {"BUS": "BUS", "IMM": "IMM", "IMMEDIATE": "IMM", "EXT": "EXT", "EXTERNAL": "EXT"}
        if text not in sources:
            raise _ScpiError(-224, "Illegal parameter value")
        self.trigger.set_source(cast(Source, sources[text]))

    def _set_trigger_count(self, parameters: str) -> None:
        text = _required(parameters).upper()
        named = {"MIN": 1, "MAX": MAX_TRIGGERS, "INF": INFINITE_TRIGGERS, "INFINITE": INFINITE_TRIGGERS}
        count = named.get(text) or _number(text)
        if count != int(count):
            raise _ScpiError(-222, "Data out of range")
        self._trigger_call(self.trigger.set_count, int(count))

    def _initiate(self, _: str) -> None:
        self._trigger_call(self.trigger.initiate, self.sample_count, self.nplc, lambda: float(self.source()))

    def _fetch(self, _: str) -> str | Pending:
        reply = self._fetched()
        return reply if reply is not None else Pending(self._poll_fetch)

    def _poll_fetch(self) -> str | None:
        if self.on_request is not None:
            self.on_request()
        with self._lock:
            return self._fetched()

    def _fetched(self) -> str | None:
        volts = self._trigger_call(self.trigger.fetch)
        return None if volts is None else ",".join(f"{self._checked(v):+.8E}" for v in volts)

    def _trigger_call(self, action: Callable[..., _T], *arguments: object) -> _T:
        try:
            return action(*arguments)
        except TriggerError as error:
            raise _ScpiError(error.code, error.message) from None

    def _read(self, _: str) -> str:
        if self.trigger.source != "IMM":
            raise _ScpiError(-221, "Settings conflict")
        readings = self.trigger.count * self.sample_count
        if readings > MAX_SAMPLES:
            raise _ScpiError(-222, "Data out of range")
        return ",".join(f"{self._sample():+.8E}" for _ in range(readings))

    def _sample(self) -> float:
        return self._checked(float(self.source()))

    def _checked(self, volts: float) -> float:
        if not math.isfinite(volts) or (self.range_v is not None and abs(volts) > OVERRANGE * self.range_v):
            return math.copysign(OVERLOAD_V, volts)
        return volts


def _required(parameters: str) -> str:
    if not parameters:
        raise _ScpiError(-109, "Missing parameter")
    return parameters


def _number(text: str) -> float:
    if not _NUMBER.fullmatch(text):
        raise _ScpiError(-104, "Data type error")
    return float(text)


def _step_at_least(wanted: float, steps: tuple[float, ...]) -> float:
    """The smallest of ``steps`` that is at least ``wanted``, as the instrument picks a range."""
    if wanted < 0:
        raise _ScpiError(-222, "Data out of range")
    for step in steps:
        if wanted <= step * (1 + 1e-9):
            return step
    raise _ScpiError(-222, "Data out of range")


class _ScpiServer(ABC):
    """The serving thread, the pacing and the fault injection shared by both transports.

    Faults are one-shot: each applies to the next reply (drop, garble, delay) or the next line
    received (close); ``received`` keeps every byte the server got, for byte-exact tests, and
    ``transmitted_bytes`` counts the bytes of the replies it sent (for the link benchmarks).
    """

    def __init__(
        self,
        source: Callable[[], float],
        *,
        idn: str = DEFAULT_IDN,
        baudrate: int | None = None,
        trigger: TriggerSystem | None = None,
        on_request: Callable[[], None] | None = None,
    ) -> None:
        self.instrument = ScpiVoltmeter(source, idn=idn, trigger=trigger, on_request=on_request)
        self.baudrate = baudrate
        self.received = bytearray()
        self.transmitted_bytes = 0
        self._reply_faults: deque[tuple[str, bytes | float | None]] = deque()
        self._rx_busy_until = self._tx_busy_until = 0.0
        self._close_pending = False
        self._faults_lock = threading.Lock()
        self._stopping = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        self._thread: threading.Thread | None = None

    @property
    @abstractmethod
    def url(self) -> str:
        """What to give pyserial's ``serial_for_url`` to reach this instrument."""

    def start(self) -> Self:
        self._thread = threading.Thread(target=self._serve, name=f"scpi-sim {self.url}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and release the transport; safe to call more than once."""
        if not self._stopping.is_set():
            self._stopping.set()
            os.write(self._wake_w, b"x")
            if self._thread is not None:
                self._thread.join(timeout=5)
            self._release()
            os.close(self._wake_r)
            os.close(self._wake_w)

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *_: object) -> None:
        self.stop()

    def drop_next_reply(self) -> None:
        self._add_reply_fault("drop", None)

    def garble_next_reply(self, replacement: bytes | None = None) -> None:
        """Send ``replacement`` (sent as is, terminator included) or, by default, the reply with its
        digits replaced by ``#``."""
        self._add_reply_fault("garble", replacement)

    def delay_next_reply(self, delay_s: float) -> None:
        self._add_reply_fault("delay", float(delay_s))

    def close_on_next_line(self) -> None:
        """Drop the connection when the next line arrives, before executing it."""
        with self._faults_lock:
            self._close_pending = True

    def fail_next_command(self, code: int = -222, message: str = "Data out of range", *, header: str = "") -> None:
        self.instrument.fail_next_command(code, message, header=header)

    def _add_reply_fault(self, kind: str, argument: bytes | float | None) -> None:
        with self._faults_lock:
            self._reply_faults.append((kind, argument))

    @abstractmethod
    def _serve(self) -> None:
        """The thread's loop: read lines and answer them until the wake-up pipe is written."""

    @abstractmethod
    def _release(self) -> None:
        """Close the transport's descriptors."""

    def _serve_lines(self, buffer: bytearray, fd: int) -> bool:
        """Answer every complete line in ``buffer`` on ``fd``; False when the connection must close."""
        while (end := buffer.find(b"\n")) >= 0:
            line = bytes(buffer[: end + 1])
            del buffer[: end + 1]
            self.received += line
            arrived_at = self._arrival(len(line))
            with self._faults_lock:
                close, self._close_pending = self._close_pending, False
            if close:
                return False
            reply = self.instrument.handle(line.decode("ascii", errors="replace").rstrip("\r\n"))
            if isinstance(reply, Pending):
                try:
                    reply = self._wait_for(reply, buffer, fd)
                except _PeerGone:
                    return False
            if isinstance(reply, str):
                data = self._apply_reply_fault((reply + "\r\n").encode("ascii"))
                self.transmitted_bytes += len(data or b"")
                if data and not self._send(fd, data, arrived_at):
                    return False
        return True

    def _wait_for(self, pending: Pending, buffer: bytearray, fd: int) -> str | None:
        """The held reply once it is ready; None if a new line came first (the query is interrupted,
        -410, as IEEE 488.2 has it); `_PeerGone` if the peer left or the server stops."""
        while (reply := pending.poll()) is None:
            if b"\n" in buffer:
                self.instrument.push_error(-410, "Query INTERRUPTED")
                return None
            ready, _, _ = select.select([fd, self._wake_r], [], [], _PENDING_POLL_S)
            if self._wake_r in ready:
                raise _PeerGone
            if fd in ready:
                try:
                    data = os.read(fd, 65536)
                except BlockingIOError:
                    continue
                except OSError:
                    raise _PeerGone from None
                if not data:
                    raise _PeerGone
                buffer += data
        return reply

    def _apply_reply_fault(self, data: bytes) -> bytes | None:
        with self._faults_lock:
            kind, argument = self._reply_faults.popleft() if self._reply_faults else ("", None)
        if kind == "drop":
            return None
        if kind == "garble":
            return argument if isinstance(argument, bytes) else data.translate(_GARBLE)
        if kind == "delay" and isinstance(argument, float):
            self._stopping.wait(argument)
        return data

    def _arrival(self, line_bytes: int) -> float:
        """When a line just read would have finished arriving over the paced link (each direction
        carries one byte per 10 bit times, one byte after another)."""
        if self.baudrate is None:
            return 0.0
        self._rx_busy_until = max(time.monotonic(), self._rx_busy_until) + line_bytes * self._byte_s
        return self._rx_busy_until

    def _send(self, fd: int, data: bytes, arrived_at: float) -> bool:
        """Write ``data``, paced at the baud rate if one is set; False if the peer is gone or we stop.

        Paced, the reply starts once its command has arrived and the previous reply has gone, and
        its chunks are released when the link would have carried their last byte, never earlier.
        A timed wait wakes some 50–150 µs late, which at 115200 Bd is more than a byte; the chunks
        due in the reply's last `_TAIL_S`, which complete the line the driver waits for, are
        therefore waited for until `_SPIN_S` before they are due and then released by a short spin,
        so the reply is complete when the wire would have completed it and the link benchmark
        measures the driver, not the simulator's timer slack.
        """
        if self.baudrate is None:
            return self._write_all(fd, data)
        start = max(arrived_at, self._tx_busy_until, time.monotonic())
        end = self._tx_busy_until = start + len(data) * self._byte_s
        for offset in range(0, len(data), _PACING_CHUNK):
            chunk = data[offset : offset + _PACING_CHUNK]
            due = start + (offset + len(chunk)) * self._byte_s
            if not self._wait_until(due, _SPIN_S if end - due < _TAIL_S else 0.0):
                return False
            if not self._write_all(fd, chunk):
                return False
        return True

    def _wait_until(self, due: float, spin_s: float) -> bool:
        """Wait until the monotonic time ``due``, the last ``spin_s`` of it by spinning; False if
        the server stops meanwhile."""
        wait_s = due - spin_s - time.monotonic()
        if wait_s > 0 and self._stopping.wait(wait_s):
            return False
        while time.monotonic() < due:
            if self._stopping.is_set():
                return False
        return True

    @property
    def _byte_s(self) -> float:
        return BITS_PER_BYTE / self.baudrate if self.baudrate else 0.0

    def _write_all(self, fd: int, data: bytes) -> bool:
        view = memoryview(data)
        while view:
            try:
                view = view[os.write(fd, view) :]
            except BlockingIOError:
                ready, _, _ = select.select([self._wake_r], [fd], [])
                if self._wake_r in ready:
                    return False
            except OSError:
                return False
        return True


_GARBLE = bytes.maketrans(b"0123456789", b"##########")
_PENDING_POLL_S = 0.001


class _PeerGone(Exception):
    """The connection closed, or the server stops, while a reply was held."""


_PACING_CHUNK = 16
_SPIN_S = 0.0002
_TAIL_S = 0.0005


class PtyScpiServer(_ScpiServer):
    """The voltmeter on a pseudo-terminal: give ``port`` (the slave's path) to the driver.

    The slave is put in raw mode before anyone opens it, and the server keeps a descriptor of the
    slave open itself, so the master never reads EIO when the driver closes and reopens the port:
    the instrument stays "on the cable" between connections. ``close_on_next_line`` unplugs it for
    good: the pty is closed and its path disappears.
    """

    def __init__(
        self,
        source: Callable[[], float],
        *,
        idn: str = DEFAULT_IDN,
        baudrate: int | None = None,
        trigger: TriggerSystem | None = None,
        on_request: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(source, idn=idn, baudrate=baudrate, trigger=trigger, on_request=on_request)
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        self._open = True

    @property
    def url(self) -> str:
        return self.port

    def _serve(self) -> None:
        buffer = bytearray()
        while True:
            ready, _, _ = select.select([self._master, self._wake_r], [], [])
            if self._wake_r in ready:
                return
            try:
                buffer += os.read(self._master, 65536)
            except BlockingIOError:
                continue
            if not self._serve_lines(buffer, self._master):
                self._release()
                return

    def _release(self) -> None:
        if self._open:
            self._open = False
            os.close(self._master)
            os.close(self._slave)


class TcpScpiServer(_ScpiServer):
    """The voltmeter on a TCP socket (``socket://host:port`` for pyserial), one client at a time.

    A new connection replaces the current one, as after a client's reconnect the old one is dead.
    ``close_on_next_line`` closes the client's connection; the server keeps listening.
    """

    def __init__(
        self,
        source: Callable[[], float],
        *,
        idn: str = DEFAULT_IDN,
        host: str = "127.0.0.1",
        port: int = 0,
        baudrate: int | None = None,
        trigger: TriggerSystem | None = None,
        on_request: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(source, idn=idn, baudrate=baudrate, trigger=trigger, on_request=on_request)
        self._listener = socket.create_server((host, port))
        self.host, self.port = self._listener.getsockname()[:2]
        self.connections = 0
        self._client: socket.socket | None = None

    @property
    def url(self) -> str:
        return f"socket://{self.host}:{self.port}"

    def _serve(self) -> None:
        buffer = bytearray()
        while True:
            client = self._client
            watched: list[socket.socket | int] = [self._listener, self._wake_r]
            ready, _, _ = select.select(watched + ([client] if client else []), [], [])
            if self._wake_r in ready:
                return
            if self._listener in ready:
                self._drop_client()
                self._client, _ = self._listener.accept()
                self._client.setblocking(False)
                self._client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self.connections += 1
                buffer.clear()
            elif client is not None and client in ready:
                try:
                    data = client.recv(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    data = b""
                buffer += data
                if not data or not self._serve_lines(buffer, client.fileno()):
                    self._drop_client()
                    buffer.clear()

    def _drop_client(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def _release(self) -> None:
        self._drop_client()
        self._listener.close()
