"""The whole simulated bench in this process: the device model, its Modbus servers (platform, SA1,
sim-control), two SCPI voltmeters, and the station file that points the executive at them.

Every link the bench has can be had here, so the whole method runs over each of them:

* ``modbus="tcp"`` (default): the platform (unit 1), SA1 (unit 2) and sim-control (unit 9) on one
  Modbus TCP port; ``"rtu"``: the platform and SA1 on one Modbus RTU line on a pty (19200 Bd 8N2,
  as one RS-485 pair), sim-control alone on TCP (it is the simulator's back door, not the bench's).
* ``voltmeters``: ``"lan"`` (default: TCP servers, the station gives ``host``/``port`` as for an
  instrument's LAN port), ``"visa"`` (the same servers through ``TCPIP::127.0.0.1::PORT::SOCKET``),
  ``"tcp"`` (the same servers as ``socket://`` URLs, as an RS-232 device server), ``"pty"``
  (pseudo-terminals, as RS-232 cables).

    with SimulatedBench(seed=1) as bench:
        bench.write_station("sim-station.yaml")
        operator = bench.simulated_operator()

Default device (`default_model`): the defects a fresh engineering model has, so that stage 1 has trimming to
do and stage 2 has something to cancel:

* accelerometers: 0.5 V/(m/s²) nominal; zero offsets +35 mV (X), −22 mV (Y); scale errors +1.2 %
  (X), −0.9 % (Y); reading noise 0.3 mV rms;
* ДУС: 0.1 V/(°/h) nominal; zero offsets +48 mV (X), −55 mV (Y); scale errors +1.0 % (X), −0.8 %
  (Y); noise 1 mV rms; delay 0.2 s; comparator hysteresis ±50 mV (a comparator with less chatters
  at the stage 2 noise levels, 20 mV rms, and the εN series breaks down);
* trim knobs: 10 mV of zero or 0.1 % of scale per turn; the device starts level at Ψ = 30°.

The drive's sampling output (`drivers.sim.sampling_output`) is wired to both voltmeters' Ext Trig
inputs (a BNC tee), as docs/instruments.md wires the bench: ``trigger_latency_s`` is its delay from a
crossing to the edge; ``voltmeter_memory`` the readings a voltmeter's memory holds (512, the 34401A's;
10,000 for a 34461A) and its IDN names that model.

``trimmed=True`` starts with every knob at its target (as after stage 1), for a stage 3 run on a
fresh simulator: untrimmed, the accelerometer zeros alone put Θ and Φ off by about 0.2…0.4°.

Two clocks:

* the wall clock (``time_scale``): simulated time runs ``time_scale`` times real time (1000 is usual:
  a series of 2 turns each way at 6 °/s, 240 s simulated, takes about 0.3 s). The model itself
  sustains well over 10 000× (it samples the comparator in vectorised chunks); what a series costs in
  real time is then the drive driver's polling and settling, not the model. What the instruments
  read depends on when the requests come, so on the machine's scheduling;
* the stepped clock (``request_step_s``, the default): simulated time stands still
  between requests, and each request to the bench (a Modbus request to the platform or SA1, a line
  to a voltmeter, a look at a reply a voltmeter holds) moves it on by ``request_step_s`` before it is
  served; sim-control's requests take none. Simulated time is then a function of the requests alone,
  and so are the readings: one seed and one sequence of requests give the same results on every run
  (`npo sim`'s default, so `npo demo` and `npo run --sim` repeat, and the tests' benches are
  on it: what they read does not depend on the machine's load). The default step, 50 s, is what
  the drive driver's 50 ms poll cycle is at 1000×: a series takes as many requests as on the wall
  clock. The drive stops at its target travel at its exact simulated instant and the voltmeters take
  their readings on the sampling output's pulses, so neither depends on the step; a reading paired
  by the PC's clock (``sampling: clock``) does, and needs the wall clock.
"""

from __future__ import annotations

import datetime as dt
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, Self

from drivers.operator import Lang
from drivers.sim.control import DEFAULT_UNIT, SimControl
from drivers.sim.dmm_trigger import MEMORY_READINGS, TriggerSystem
from drivers.sim.modbus_server import RTU_LINE, SimModbusServer
from drivers.sim.model import DeviceModel
from drivers.sim.sampling_output import DEFAULT_LATENCY_S, SamplingOutput
from drivers.sim.scpi_server import PtyScpiServer, TcpScpiServer
from drivers.sim.sensors import KNOBS, AccelChannel, RateChannel
from drivers.sim.sim_operator import SimulatedOperator

DEFAULT_TIME_SCALE = 1000.0
DEFAULT_REQUEST_STEP_S = 50.0
"""The stepped clock's time per request (module doc)."""
DEFAULT_LATITUDE_DEG = 55.75
PLATFORM_UNIT, RELAY_UNIT, CONTROL_UNIT = 1, 2, DEFAULT_UNIT
VOLTMETER_IDN = "NPO-BENCH,SIM-{model},SIM-DMM-{channel},1.0"
VOLTMETER_MODELS = {MEMORY_READINGS: "34401A", 10_000: "34461A", 50_000: "34465A"}
ModbusLinkKind = Literal["tcp", "rtu"]
VoltmeterLinkKind = Literal["lan", "visa", "tcp", "pty"]
MODBUS_LINKS: tuple[ModbusLinkKind, ...] = ("tcp", "rtu")
VOLTMETER_LINKS: tuple[VoltmeterLinkKind, ...] = ("lan", "visa", "tcp", "pty")


SITE_NAMES = {"ru": "Имитатор стенда", "en": "Simulator"}
"""The site's name in the station file, in its language: it is printed on the protocols."""


def default_model(
    seed: int = 0,
    *,
    time_scale: float | None = DEFAULT_TIME_SCALE,
    latitude_deg: float = DEFAULT_LATITUDE_DEG,
    psi_deg: float = 30.0,
) -> DeviceModel:
    """The simulated engineering model with the defects listed in the module doc."""
    model = DeviceModel(
        latitude_deg=latitude_deg,
        seed=seed,
        time_scale=time_scale,
        accel_x=AccelChannel(zero_v=0.035, scale_v_per_ms2=0.5, scale_error=0.012, noise_v=0.0003),
        accel_y=AccelChannel(zero_v=-0.022, scale_v_per_ms2=0.5, scale_error=-0.009, noise_v=0.0003),
        dus_x=RateChannel(zero_v=0.048, scale_v_per_dph=0.1, scale_error=0.010, noise_v=0.001),
        dus_y=RateChannel(zero_v=-0.055, scale_v_per_dph=0.1, scale_error=-0.008, noise_v=0.001),
        dus_delay_s=0.2,
        comparator_hysteresis_v=0.05,
        knob_zero_v_per_unit=0.01,
        knob_scale_per_unit=0.001,
    )
    model.set_attitude_euler(psi_deg, 0.0, 0.0)
    return model


class SimulatedBench:
    """The simulator's servers, started and stopped together, and the station file for them.

    ``modbus_port`` 0 (the default) and ``voltmeter_ports`` 0 ask the system for free ports.
    ``modbus`` and ``voltmeters`` choose the links (module doc). The bench is on the stepped clock of
    ``request_step_s`` a request (module doc) unless a ``time_scale`` — given, or that of the ``model``
    given — puts it on the wall clock; with neither a time scale nor a step its time stands still (unit
    tests that move the model themselves). A ``model`` given replaces `default_model` (then ``seed``,
    ``time_scale``, ``latitude_deg`` are its own).
    """

    def __init__(
        self,
        seed: int = 0,
        *,
        time_scale: float | None = None,
        latitude_deg: float = DEFAULT_LATITUDE_DEG,
        host: str = "127.0.0.1",
        modbus_port: int = 0,
        voltmeter_ports: tuple[int, int] = (0, 0),
        voltmeters: VoltmeterLinkKind = "lan",
        modbus: ModbusLinkKind = "tcp",
        lang: Lang = "en",
        trimmed: bool = False,
        model: DeviceModel | None = None,
        trigger_latency_s: float = DEFAULT_LATENCY_S,
        voltmeter_memory: int = MEMORY_READINGS,
        request_step_s: float | None = DEFAULT_REQUEST_STEP_S,
    ) -> None:
        if request_step_s is not None and not (math.isfinite(request_step_s) and request_step_s > 0):
            raise ValueError(f"the stepped clock's step is a positive number of seconds, not {request_step_s!r}")
        if time_scale is not None or (model is not None and model.time_scale is not None):
            request_step_s = None
        if voltmeters not in VOLTMETER_LINKS:
            raise ValueError(f"voltmeters are on {', '.join(VOLTMETER_LINKS)}, not {voltmeters!r}")
        if modbus not in MODBUS_LINKS:
            raise ValueError(f"Modbus is on {' or '.join(MODBUS_LINKS)}, not {modbus!r}")
        if model is None:
            model = default_model(seed, time_scale=time_scale, latitude_deg=latitude_deg)
        self.model = model
        self.request_step_s = request_step_s
        self._on_request: Callable[[], None] | None = self._step_clock if request_step_s is not None else None
        self.seed = self.model.seed
        if trimmed:
            for name in KNOBS:
                self.model.set_knob(name, self.model.knob_target(name))
        self.host, self.lang = host, lang
        self._modbus_port, self._voltmeter_ports, self._transport = modbus_port, voltmeter_ports, voltmeters
        self._modbus_link = modbus
        self.voltmeter_memory = voltmeter_memory
        self.sampling = SamplingOutput(trigger_latency_s)
        """The drive's sampling output, wired to both voltmeters' Ext Trig."""
        self.model.attach(self.sampling)
        self.modbus: SimModbusServer | None = None
        """The server of the platform and SA1 (on RTU, the line); sim-control is on `control_server`."""
        self.control_server: SimModbusServer | None = None
        self.voltmeters: dict[str, TcpScpiServer | PtyScpiServer] = {}
        self._controls: list[SimControl] = []

    # ------------------------------------------------------------ lifecycle
    def start(self) -> Self:
        """Start the Modbus server and both voltmeters; on a failure what started is stopped again."""
        if self.modbus is not None:
            raise RuntimeError("the simulated bench is already running")
        try:
            if self._modbus_link == "rtu":
                self.modbus = SimModbusServer(
                    self.model,
                    platform_unit=PLATFORM_UNIT,
                    relay_unit=RELAY_UNIT,
                    control_unit=None,
                    transport="rtu",
                    sampling=self.sampling,
                    on_request=self._on_request,
                )
                self.modbus.start()
                self.control_server = SimModbusServer(
                    self.model,
                    host=self.host,
                    port=self._modbus_port,
                    platform_unit=None,
                    relay_unit=None,
                    control_unit=CONTROL_UNIT,
                )
            else:
                self.modbus = self.control_server = SimModbusServer(
                    self.model,
                    host=self.host,
                    port=self._modbus_port,
                    platform_unit=PLATFORM_UNIT,
                    relay_unit=RELAY_UNIT,
                    control_unit=CONTROL_UNIT,
                    sampling=self.sampling,
                    on_request=self._on_request,
                )
            self.control_server.start()
            channels: tuple[Literal["x", "y"], ...] = ("x", "y")
            for channel, port in zip(channels, self._voltmeter_ports, strict=True):
                self.voltmeters[channel] = self._voltmeter(channel, port).start()
        except BaseException:
            self.stop()
            raise
        return self

    def _voltmeter(self, channel: Literal["x", "y"], port: int) -> TcpScpiServer | PtyScpiServer:
        def source() -> float:
            return self.model.voltmeter_volts(channel)

        def measure(t_from_s: float, t_to_s: float) -> float:
            return self.model.voltmeter_reading_volts(channel, t_from_s, t_to_s)

        def clock() -> float:
            return self.model.t_s

        trigger = TriggerSystem(measure, clock, memory_readings=self.voltmeter_memory)
        self.sampling.connect(trigger)
        model_name = VOLTMETER_MODELS.get(self.voltmeter_memory, "DMM")
        idn = VOLTMETER_IDN.format(model=model_name, channel=channel.upper())
        if self._transport == "pty":
            return PtyScpiServer(source, idn=idn, trigger=trigger, on_request=self._on_request)
        try:
            return TcpScpiServer(
                source, idn=idn, host=self.host, port=port, trigger=trigger, on_request=self._on_request
            )
        except OSError as error:
            raise RuntimeError(
                f"the simulated voltmeter {channel.upper()} could not listen on {self.host}:{port}: {error}"
            ) from error

    def _step_clock(self) -> None:
        """A request to the bench on the stepped clock: simulated time moves on by one step."""
        assert self.request_step_s is not None
        self.model.advance(self.request_step_s)

    def stop(self) -> None:
        """Close the clients handed out, then stop every server (each with its own shutdown)."""
        for client in self._controls:
            client.close()
        self._controls = []
        for server in self.voltmeters.values():
            server.stop()
        self.voltmeters = {}
        for modbus in {id(s): s for s in (self.modbus, self.control_server) if s is not None}.values():
            modbus.stop()
        self.modbus = self.control_server = None

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *_: object) -> None:
        self.stop()

    @property
    def clock(self) -> str:
        """The clock, in words: ``stepped clock, 50 s a request`` or ``time scale 1000×``."""
        if self.request_step_s is not None:
            return f"stepped clock, {self.request_step_s:g} s a request"
        if self.model.time_scale is None:
            return "no clock of its own (the model is advanced by hand)"
        return f"time scale {self.model.time_scale:g}×"

    # ------------------------------------------------------------ addresses
    @property
    def modbus_port(self) -> int:
        """The Modbus TCP port (on RTU, sim-control's alone)."""
        if self.control_server is None:
            raise RuntimeError("the simulated bench is not running")
        return self.control_server.port

    def voltmeter_url(self, channel: Literal["x", "y"]) -> str:
        if channel not in self.voltmeters:
            raise RuntimeError("the simulated bench is not running")
        return self.voltmeters[channel].url

    def _voltmeter_connection(self, channel: Literal["x", "y"]) -> str:
        """The voltmeter's connection options in the station file."""
        server = self.voltmeters[channel]
        if isinstance(server, PtyScpiServer):
            return f"port: {server.port}"
        if self._transport == "lan":
            return f"host: {server.host}, port: {server.port}"
        if self._transport == "visa":
            return f'resource: "TCPIP::{server.host}::{server.port}::SOCKET"'
        return f'port: "{server.url}"'

    def _modbus_connection(self) -> str:
        """The platform's and SA1's connection options in the station file (their unit apart)."""
        assert self.modbus is not None
        if self._modbus_link == "rtu":
            line = RTU_LINE
            return f"port: {self.modbus.device}, baudrate: {line.baudrate}, parity: {line.parity}, stopbits: {line.stopbits}"
        return f"host: {self.host}, port: {self.modbus_port}"

    def addresses(self) -> dict[str, str]:
        """Where each simulated instrument listens, by station instrument name."""
        if self.modbus is None:
            raise RuntimeError("the simulated bench is not running")
        modbus = self.modbus.address if self._modbus_link == "rtu" else f"{self.host}:{self.modbus_port}"
        return {
            "voltmeter_x": self.voltmeter_url("x"),
            "voltmeter_y": self.voltmeter_url("y"),
            "platform": f"{modbus} unit {PLATFORM_UNIT}",
            "sa1": f"{modbus} unit {RELAY_UNIT}",
            "sim-control": f"{self.host}:{self.modbus_port} unit {CONTROL_UNIT}",
        }

    # -------------------------------------------------------------- clients
    def control(self, timeout_s: float = 1.0) -> SimControl:
        """A sim-control client of this bench (closed by `stop`)."""
        client = SimControl(self.host, self.modbus_port, CONTROL_UNIT, timeout_s, instrument="sim_control")
        self._controls.append(client)
        return client

    def simulated_operator(self, **options: Any) -> SimulatedOperator:
        """A simulated operator bound to this bench (closed by `stop`); ``options`` go to
        `SimulatedOperator` (``lang``, ``verbose``, ``seed``: default the bench's seed, …)."""
        options.setdefault("seed", self.seed)
        return SimulatedOperator(self.control(), **options)

    # -------------------------------------------------------------- station
    def station_text(self, *, today: dt.date | None = None) -> str:
        """The station file (YAML) of this running bench."""
        due = ((today or dt.date.today()) + dt.timedelta(days=365)).isoformat()
        host, port = self.host, self.modbus_port
        control = f"host: {host}, port: {port}, unit: {CONTROL_UNIT}"
        lines = [
            (f"# The simulated bench (seed {self.seed}, {self.clock}); written by drivers.sim.bench."),
            "# Valid only while the simulator that wrote it runs.",
            "site:",
            f"  name: {SITE_NAMES.get(self.lang, SITE_NAMES['en'])}",
            f"  latitude_deg: {self.model.latitude_deg!r}",
            "  height_m: 0.0",
            "  gravity: seed" if self.model.g_ms2 is None else f"  gravity: {self.model.g_ms2!r}",
            f"  lang: {self.lang}",
            "  calibration_validity_days: 30",
            "instruments:",
        ]
        modbus = self._modbus_connection()
        memory = "" if self.voltmeter_memory == MEMORY_READINGS else f", reading_memory: {self.voltmeter_memory}"
        instruments = [
            (
                "voltmeter_x",
                f"driver: scpi_dmm, {self._voltmeter_connection('x')}, timeout_s: 2.0{memory}",
                "SIM-DMM-X",
            ),
            (
                "voltmeter_y",
                f"driver: scpi_dmm, {self._voltmeter_connection('y')}, timeout_s: 2.0{memory}",
                "SIM-DMM-Y",
            ),
            ("sa1", f"driver: modbus_relay, {modbus}, unit: {RELAY_UNIT}, coil: 0", "SIM-SA1"),
            (
                "platform",
                f"driver: modbus_platform, {modbus}, unit: {PLATFORM_UNIT}, settle_s: 0.05",
                "SIM-PLATFORM",
            ),
            (
                "gyrocompass",
                "driver: manual_gyrocompass, mirror_offset_deg: 90.0, accuracy_arcsec: 10.0, accuracy_distribution: normal",
                "SIM-1G17",
            ),
            (
                "stand",
                f"driver: sim_stand, {control}, psi_resolution_arcmin: 3.0, tilt_resolution_arcmin: 6.0",
                "SIM-KPA5",
            ),
            ("quadrant", "driver: manual_quadrant, accuracy_arcsec: 5.0", "SIM-QUADRANT"),
            ("dividing_head", f"driver: sim_dividing_head, {control}, accuracy_arcsec: 5.0", "SIM-HEAD"),
            ("dus_conditions", f"driver: sim_conditions, {control}", "SIM-DUS-COND"),
            ("trims", f"driver: sim_trims, {control}", "SIM-TRIMS"),
        ]
        for name, options, serial in instruments:
            lines.append(f"  {name}: {{{options}, serial: {serial}, calibration_due: {due}}}")
        return "\n".join(lines) + "\n"

    def write_station(self, path: str | Path) -> Path:
        """Write `station_text` to ``path``; returns the path.

        Whole or not at all: the text goes to a temporary file beside it, which then replaces
        ``path`` in one rename. Whoever waits for the file to appear (`app.simulator` polls for
        it) would otherwise find it created but still empty, a window a loaded machine widens."""
        path = Path(path)
        partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
        try:
            partial.write_text(self.station_text(), encoding="utf-8")
            os.replace(partial, path)
        finally:
            partial.unlink(missing_ok=True)
        return path
