"""A Modbus simulator of the platform drive and the SA1 relay module, backed by a `DeviceModel`:
Modbus TCP, or Modbus RTU on a pseudo-terminal (``transport="rtu"``, `drivers.sim.modbus_rtu`).

Built on the pymodbus 3.16 ``SimDevice``/``SimData`` server (the ``ModbusDeviceContext`` datastore is
deprecated there). It runs in a background thread with its own asyncio loop::

    model = DeviceModel(time_scale=50)
    with SimModbusServer(model, port=0) as server:   # platform unit 1, SA1 unit 2, sim-control 9
        ModbusPlatform(host="127.0.0.1", port=server.port, unit=1)

Two separate servers sharing one model are made with ``platform_unit=None`` on one and
``relay_unit=None`` on the other; the simulated bench on RTU puts the drive and the relay module on
one RTU line (``control_unit=None``) and the control unit alone on TCP::

    with SimModbusServer(model, transport="rtu", control_unit=None) as line:
        ModbusPlatform(port=line.device, parity="N", stopbits=2, unit=1)

Platform register map (unit ``platform_unit``, default 1; float32 big-endian, high word first):

* holding 0 RUN (0 stop, 1 rotate; going to 1 resets TRAVEL, the overflow flag and SAMPLE_COUNT;
  reads 0 once the drive has stopped by itself), 1 DIRECTION (0 forward, ε increasing; 1 reverse),
  2–3 SPEED float32 °/s > 0, 4 EVENT_ACK (write s: every event up to and including sequence number s
  has been taken, drop them; a number already dropped drops nothing, so a repeated write is
  harmless; one ahead of the events waiting is refused; reads back the last s written), 5–6
  SAMPLE_STEP float32 degrees ≥ 0 (the sampling output: a trigger pulse each time ε crosses a
  multiple of it while rotating; 0 off, `drivers.sim.sampling_output`), 7–8 TARGET float32 degrees
  ≥ 0 (while RUN=1 the drive stops by itself when |TRAVEL| reaches TARGET; 0: no target, it turns
  until RUN=0). Invalid values are refused with ILLEGAL_VALUE.
* input 0–1 ANGLE float32 ε in [0, 360), 2–3 TRAVEL float32 signed degrees since RUN went to 1,
  4 STATUS (bit0 rotating, bit1 at speed, bit2 fault, bit3 FIFO overflowed), 5 EVENT_COUNT,
  6+4j … 9+4j EVENT j for j = 0…15, oldest first: float32 angle, slope (1 rising, 0 falling),
  direction (0 fwd, 1 rev); unused event slots read 0; 70 SAMPLE_COUNT, the sampling output's pulses
  since RUN last went to 1 (modulo 65536); 71 EVENT_SEQ, the sequence number of EVENT 0 (the trips
  the FIFO keeps are numbered 1, 2, … modulo 65536; EVENT j is EVENT_SEQ + j; with no event
  waiting, the number the next one will get).

SA1 relay module (unit ``relay_unit``, default 2): one coil at ``coil_address`` (default 0); coil on
means «ω» and off «a» (``omega_when_coil_on=False`` swaps them). Writing the coil switches the model's
SA1; the FC5 reply echoes the request, as a real module does.

Sim-control unit (unit ``control_unit``, default 9): the simulator's back door, through which the
simulated manual instruments (`drivers.sim.control`) apply what the operator does by hand and a
simulated operator reads the truth. Its register map is documented in `drivers.sim.control`.

Identity, both ways a unit may report it: Read Device Identification (function 43, MEI type 14;
`drivers.sim.identification`) with VendorName, ProductCode and MajorMinorRevision taken from the
identity text (its first word, its middle, its last word: ``NPO-SIM`` / ``platform drive`` / ``v1``),
and input registers 100–115 (``IDENTITY_ADDRESS``, ``IDENTITY_REGISTERS``) with the whole text in
32 ASCII characters, space padded.

Fault injection, per unit, for tests (`set_fault`): ``drop`` (the request is executed, the reply is not
sent), ``delay`` (the reply, and the execution, come ``delay_s`` late), ``garble`` (a reply with an
unknown function code), ``exception`` (DEVICE_FAILURE instead of executing), ``close`` (the request is
executed, then every connection of this server is closed instead of replying; TCP only),
``foreign_unit`` (the reply carries the next unit's address), ``crc`` (the reply's CRC is wrong; RTU
only). Also
``relay_stuck`` (coil writes are acknowledged but the relay stays where it was), and the model's own
`DeviceModel.set_platform_fault` / `DeviceModel.force_fifo_overflow`. The faults assume one client
talks to a unit at a time (a request and its reply are matched per unit).

The model is brought up to wall-clock time (if it has a ``time_scale``) on every request: the
platform turns and the comparator trips between requests as if in real time. On the stepped clock
(`drivers.sim.bench`) ``on_request`` moves the model's time on instead, before each request to the
platform or the relay is served; sim-control's requests, the operator's hand and the truth, take no
time.
"""

from __future__ import annotations

import asyncio
import functools
import math
import struct
import threading
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any, Literal, Self, cast

from pymodbus.constants import ExcCodes
from pymodbus.pdu.device import ModbusDeviceIdentification
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from drivers.modbus_serial import LineSettings
from drivers.sim.drive import PlatformState
from drivers.sim.geometry import MOUNT_AXES, POINTINGS
from drivers.sim.identification import device_identity, identification_request
from drivers.sim.modbus_rtu import PtyRtuLine, crc16_modbus
from drivers.sim.model import DeviceModel
from drivers.sim.sampling_output import SamplingOutput
from drivers.sim.sensors import KNOBS

# holding registers
RUN, DIRECTION, SPEED, EVENT_ACK, SAMPLE_STEP, TARGET = 0, 1, 2, 4, 5, 7
HOLDING_COUNT = 9
# input registers
ANGLE, TRAVEL, STATUS, EVENT_COUNT, EVENTS = 0, 2, 4, 5, 6
EVENT_REGISTERS, EVENT_SLOTS = 4, 16
SAMPLE_COUNT = EVENTS + EVENT_REGISTERS * EVENT_SLOTS
EVENT_SEQ = SAMPLE_COUNT + 1
INPUT_COUNT = EVENT_SEQ + 1
SEQ_MODULUS = 0x10000
STATUS_ROTATING, STATUS_AT_SPEED, STATUS_FAULT, STATUS_OVERFLOW = 1, 2, 4, 8
IDENTITY_ADDRESS, IDENTITY_REGISTERS = 100, 16

FaultMode = Literal["drop", "delay", "garble", "exception", "close", "foreign_unit", "crc"]
Transport = Literal["tcp", "rtu"]
RTU_LINE = LineSettings(19200, "N", 2)
"""The simulator's RTU line: 19200 Bd, no parity and so two stop bits (a pty refuses even parity)."""
_TCP_ONLY, _RTU_ONLY = frozenset({"close"}), frozenset({"crc"})
_GARBLE_FUNCTION_CODE = 0x5A
_MBAP_UNIT, _MBAP_FUNCTION = 6, 7


@dataclass(frozen=True)
class FaultPlan:
    """A fault on one unit: ``mode`` hits requests with the given function codes (all if None), after
    the first ``after_requests`` of them have been served normally, ``count`` times (None: for ever)."""

    mode: FaultMode
    function_codes: frozenset[int] | None = None
    after_requests: int = 0
    count: int | None = None
    delay_s: float = 1.0


class _UnitFaults:
    """The fault plan of a unit and which request it currently hits."""

    def __init__(self) -> None:
        self.plan: FaultPlan | None = None
        self.seen = 0
        self.current: FaultMode | None = None
        self.delay_pending = False

    def on_request(self, function_code: int) -> None:
        plan = self.plan
        self.current, self.delay_pending = None, False
        if plan is None or (plan.function_codes is not None and function_code not in plan.function_codes):
            return
        self.seen += 1
        hit = self.seen - plan.after_requests
        if hit > 0 and (plan.count is None or hit <= plan.count):
            self.current = plan.mode
            self.delay_pending = plan.mode == "delay"


def float_registers(value: float) -> list[int]:
    """A float32 as two registers, high word first."""
    hi, lo = struct.unpack(">HH", struct.pack(">f", value))
    return [hi, lo]


def registers_float(hi: int, lo: int) -> float:
    value: float = struct.unpack(">f", struct.pack(">HH", hi, lo))[0]
    return value


def _identity_data(text: str) -> SimData:
    size = 2 * IDENTITY_REGISTERS
    if len(text.encode("ascii")) > size:
        raise ValueError(f"identity {text!r} is longer than {size} characters")
    return SimData(IDENTITY_ADDRESS, values=text.ljust(size), datatype=DataType.STRING, readonly=True)


def _identification(text: str) -> ModbusDeviceIdentification:
    """Read Device Identification's basic objects from an identity text: vendor, product, revision."""
    words = text.split()
    if len(words) < 3:
        return device_identity(text, "", "")
    return device_identity(words[0], " ".join(words[1:-1]), words[-1])


def _other_unit(unit: int) -> int:
    return unit % 247 + 1


def _fill(registers: list[int], start: int, address: int, count: int, image: list[int]) -> None:
    """Copy the part of ``image`` (registers from address 0) a request reads into pymodbus's block."""
    for a in range(address, min(address + count, len(image))):
        registers[a - start] = image[a]


ActionResult = Coroutine[Any, Any, ExcCodes | None]


async def _serve_registers(
    unit: Any, function_code: int, start: int, address: int, count: int, registers: list[int], values: list[int] | None
) -> ExcCodes | None:
    """A register unit's answer (as its ``serve`` method): input registers read from its input
    image; holding registers written through its ``write`` or read from its holding image."""
    if function_code == 4:
        _fill(registers, start, address, count, unit.input_image())
        return None
    if values is not None:
        answer: ExcCodes | None = unit.write(address, values)
        return answer
    _fill(registers, start, address, count, unit.holding_image())
    return None


class _PlatformUnit:
    """The platform drive's registers, computed from the model and its sampling output at each request."""

    def __init__(self, model: DeviceModel, sampling: SamplingOutput) -> None:
        self.model, self.sampling = model, sampling
        self.last_ack = 0

    def device(self, unit: int, identity: str, action: Callable[..., ActionResult]) -> SimDevice:
        return SimDevice(
            id=unit,
            action=action,
            simdata=(
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, count=HOLDING_COUNT, values=0, datatype=DataType.REGISTERS)],
                [
                    SimData(0, count=INPUT_COUNT, values=0, datatype=DataType.REGISTERS, readonly=True),
                    _identity_data(identity),
                ],
            ),
        )

    def holding_image(self) -> list[int]:
        st = self.model.platform_state()
        return [
            int(st.running),
            int(st.direction == "rev"),
            *float_registers(st.speed_dps),
            self.last_ack,
            *float_registers(self.sampling.step_deg),
            *float_registers(st.target_travel_deg or 0.0),
        ]

    def input_image(self) -> list[int]:
        st: PlatformState = self.model.platform_state(n_events=EVENT_SLOTS)
        status = (
            (STATUS_ROTATING if st.rotating else 0)
            | (STATUS_AT_SPEED if st.at_speed else 0)
            | (STATUS_FAULT if st.fault else 0)
            | (STATUS_OVERFLOW if st.overflow else 0)
        )
        image = [
            *float_registers(st.angle_deg),
            *float_registers(st.travel_deg),
            status,
            min(st.events_waiting, 0xFFFF),
        ]
        for trip in st.events:
            image += [*float_registers(trip.angle_deg), int(trip.slope == "up"), int(trip.direction == "rev")]
        return image + [0] * (SAMPLE_COUNT - len(image)) + [self.sampling.count, st.first_event_seq % SEQ_MODULUS]

    def write(self, address: int, values: list[int]) -> ExcCodes | None:
        """Apply a holding-register write to the model, all or nothing."""
        new = self.holding_image()
        for i, value in enumerate(values):
            if not 0 <= address + i < HOLDING_COUNT:
                return ExcCodes.ILLEGAL_ADDRESS
            new[address + i] = int(value)
        touched = set(range(address, address + len(values)))
        speed_dps = registers_float(new[SPEED], new[SPEED + 1])
        target_deg = registers_float(new[TARGET], new[TARGET + 1])
        if new[RUN] not in (0, 1) or new[DIRECTION] not in (0, 1):
            return ExcCodes.ILLEGAL_VALUE
        if touched & {SPEED, SPEED + 1} and not (math.isfinite(speed_dps) and speed_dps > 0):
            return ExcCodes.ILLEGAL_VALUE
        step_deg = registers_float(new[SAMPLE_STEP], new[SAMPLE_STEP + 1])
        if touched & {SAMPLE_STEP, SAMPLE_STEP + 1} and not (math.isfinite(step_deg) and step_deg >= 0):
            return ExcCodes.ILLEGAL_VALUE
        if touched & {TARGET, TARGET + 1} and not (math.isfinite(target_deg) and target_deg >= 0):
            return ExcCodes.ILLEGAL_VALUE
        with self.model._lock:  # the acknowledgement counts from the oldest event: one consistent state
            if EVENT_ACK in touched:
                taken = self._taken_through(new[EVENT_ACK])
                if taken is None:
                    return ExcCodes.ILLEGAL_VALUE
                self.last_ack = new[EVENT_ACK]
                self.model.ack_events(taken)
            if touched & {SAMPLE_STEP, SAMPLE_STEP + 1}:
                self.sampling.set_step_deg(step_deg)
            if touched & {SPEED, SPEED + 1}:
                self.model.set_speed_dps(speed_dps)
            if touched & {TARGET, TARGET + 1}:
                self.model.set_target_travel_deg(target_deg)
            if DIRECTION in touched:
                self.model.set_direction("rev" if new[DIRECTION] else "fwd")
            if RUN in touched:
                self.model.set_running(bool(new[RUN]))
        return None

    def _taken_through(self, seq: int) -> int | None:
        """How many of the waiting events an acknowledgement through sequence number ``seq`` drops:
        0 for a number already dropped (a repeat), None for one ahead of every event waiting."""
        st = self.model.platform_state()
        k = (seq - st.first_event_seq + 1) % SEQ_MODULUS
        if k <= st.events_waiting:
            return k
        return 0 if k > SEQ_MODULUS // 2 else None

    serve = _serve_registers


class _RelayUnit:
    """SA1: one coil mirroring the model's switch position."""

    def __init__(self, model: DeviceModel, coil_address: int, omega_when_coil_on: bool) -> None:
        self.model = model
        self.coil_address = coil_address
        self.omega_when_coil_on = omega_when_coil_on
        self.stuck = False
        self.last_written = False

    def device(self, unit: int, identity: str, action: Callable[..., ActionResult]) -> SimDevice:
        first_bit = self.coil_address - self.coil_address % 16
        return SimDevice(
            id=unit,
            action=action,
            simdata=(
                [SimData(first_bit, count=16, values=False, datatype=DataType.BITS)],
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, datatype=DataType.INVALID)],
                [_identity_data(identity)],
            ),
        )

    def coil_state(self) -> bool:
        return (self.model.sa1() == "omega") == self.omega_when_coil_on

    def _set_bit(self, registers: list[int], start: int, state: bool) -> None:
        word, bit = self.coil_address // 16 - start, self.coil_address % 16
        registers[word] = registers[word] | (1 << bit) if state else registers[word] & ~(1 << bit)

    async def serve(
        self, function_code: int, start: int, address: int, count: int, registers: list[int], values: list[bool] | None
    ) -> ExcCodes | None:
        if values is not None:
            if address <= self.coil_address < address + len(values):
                i = self.coil_address - address
                self.last_written = bool(values[i])
                if self.stuck:
                    values[i] = self.coil_state()
                else:
                    self.model.set_sa1("omega" if self.last_written == self.omega_when_coil_on else "a")
            return None
        if address <= self.coil_address < address + count:
            self._set_bit(registers, start, self.last_written if function_code == 5 else self.coil_state())
        return None


# sim-control unit (see drivers.sim.control for the documented map)
C_ATTITUDE, C_MOUNT, C_DELAY, C_NOISE, C_KNOBS = 0, 6, 8, 10, 12
C_HEAD_ANGLE = C_KNOBS + 2 * len(KNOBS)
C_HOLDING_COUNT = C_HEAD_ANGLE + 2
(
    T_EPS_N,
    T_X_AZIMUTH,
    T_PLATFORM_ANGLE,
    T_ACCEL_X,
    T_ACCEL_Y,
    T_OMEGA_X,
    T_OMEGA_Y,
    T_OMEGA_Z,
    T_TILT,
    T_G,
    T_LATITUDE,
    T_DELAY,
    T_NOISE,
    T_KNOB_ZERO,
    T_KNOB_SCALE,
) = range(0, 30, 2)
T_KNOB_TARGETS = 30
T_SEED = T_KNOB_TARGETS + 2 * len(KNOBS)
T_TIME, T_ACCEL_VOLTS_X, T_ACCEL_VOLTS_Y, T_DUS_VOLTS_X, T_DUS_VOLTS_Y = range(T_SEED + 2, T_SEED + 12, 2)
T_MIRROR_AZIMUTH = T_DUS_VOLTS_Y + 2
T_AIR_TEMPERATURE, T_PRESSURE, T_HUMIDITY, T_SPINDLE_TILT_XZ, T_SPINDLE_TILT_YZ = range(
    T_MIRROR_AZIMUTH + 2, T_MIRROR_AZIMUTH + 12, 2
)
T_INPUT_COUNT = T_SPINDLE_TILT_YZ + 2


class _ControlUnit:
    """The sim-control unit: attitude, mounting, ДУС conditions and trim knobs in; the truth out.

    The ДУС conditions written here are *introduced* on top of the model's own (intrinsic) delay and
    noise, as the stage 2 experiments introduce them: total delay = intrinsic + introduced, total
    noise rms = √(intrinsic² + introduced²) per channel.
    """

    def __init__(self, model: DeviceModel) -> None:
        self.model = model
        self.intrinsic_delay_s = model.dus_delay_s
        self.intrinsic_noise_v = (model.dus_x.noise_v, model.dus_y.noise_v)
        self.introduced = (0.0, 0.0)
        self.last_mount = (0, 0)

    def device(self, unit: int, identity: str, action: Callable[..., ActionResult]) -> SimDevice:
        return SimDevice(
            id=unit,
            action=action,
            simdata=(
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, values=False, datatype=DataType.BITS)],
                [SimData(0, count=C_HOLDING_COUNT, values=0, datatype=DataType.REGISTERS)],
                [
                    SimData(0, count=T_INPUT_COUNT, values=0, datatype=DataType.REGISTERS, readonly=True),
                    _identity_data(identity),
                ],
            ),
        )

    def holding_image(self) -> list[int]:
        m = self.model
        image = [r for angle in m.attitude_euler_deg() for r in float_registers(angle)]
        image += [*self.last_mount, *float_registers(self.introduced[0]), *float_registers(self.introduced[1])]
        for name in KNOBS:
            image += float_registers(m.knob(name))
        image += float_registers(m.head_angle_deg())
        return image

    def input_image(self) -> list[int]:
        m = self.model
        with m._lock:  # one consistent snapshot
            omega = m.earth_rate_body_dph()
            a_x, a_y = m.accelerations_ms2()
            u_ax, u_ay = m.accel_volts_clean()
            values = [
                m.eps_n_deg(),
                m.x_axis_azimuth_deg(),
                m.angle_deg(),
                a_x,
                a_y,
                *omega,
                m.z_tilt_deg(),
                m.gravity_ms2,
                m.latitude_deg,
                m.dus_delay_s,
                m.dus_y.noise_v,
                m.knob_zero_v_per_unit,
                m.knob_scale_per_unit,
                *(m.knob_target(name) for name in KNOBS),
            ]
            seed = m.seed & 0xFFFFFFFF
            tail = [m.t_s, u_ax, u_ay, m.dus_volts_clean("x"), m.dus_volts_clean("y"), m.mirror_azimuth_deg()]
            tail += [m.air_temperature_c, m.pressure_kpa, m.humidity_pct, m.spindle_tilt_xz_deg, m.spindle_tilt_yz_deg]
        image = [r for v in values for r in float_registers(float(v))]
        image += [seed >> 16, seed & 0xFFFF]
        image += [r for v in tail for r in float_registers(float(v))]
        return image

    def write(self, address: int, values: list[int]) -> ExcCodes | None:
        """Apply a holding-register write, all or nothing; a group (the attitude, the mount) must be
        written whole, a float32 both of its registers."""
        end = address + len(values)
        if address < 0 or end > C_HOLDING_COUNT:
            return ExcCodes.ILLEGAL_ADDRESS
        new = self.holding_image()
        new[address:end] = [int(v) for v in values]
        touched = set(range(address, end))
        groups = [(C_ATTITUDE, 6), (C_MOUNT, 2), (C_DELAY, 2), (C_NOISE, 2)]
        groups += [(C_KNOBS + 2 * i, 2) for i in range(len(KNOBS))] + [(C_HEAD_ANGLE, 2)]
        hit = [(start, size) for start, size in groups if touched & set(range(start, start + size))]
        if any(not set(range(start, start + size)) <= touched for start, size in hit):
            return ExcCodes.ILLEGAL_VALUE
        floats = {start: registers_float(new[start], new[start + 1]) for start in range(0, C_HOLDING_COUNT, 2)}
        starts = {start for start, _ in hit}
        if any(not math.isfinite(floats[s]) for s in starts if s != C_MOUNT) or (
            C_ATTITUDE in starts and not all(math.isfinite(floats[a]) for a in (0, 2, 4))
        ):
            return ExcCodes.ILLEGAL_VALUE
        if starts & {C_DELAY, C_NOISE} and (floats[C_DELAY] < 0 or floats[C_NOISE] < 0):
            return ExcCodes.ILLEGAL_VALUE
        mount = None
        if C_MOUNT in starts:
            axis_code, pointing_code = new[C_MOUNT], new[C_MOUNT + 1]
            if not (1 <= axis_code <= len(MOUNT_AXES) and 1 <= pointing_code <= len(POINTINGS)):
                return ExcCodes.ILLEGAL_VALUE
            axis, pointing = MOUNT_AXES[axis_code - 1], POINTINGS[pointing_code - 1]
            if axis.startswith("accel") != (pointing in ("horizontal", "up", "down")):
                return ExcCodes.ILLEGAL_VALUE
            mount = (axis_code, pointing_code)
        m = self.model
        if C_ATTITUDE in starts:
            m.set_attitude_euler(floats[0], floats[2], floats[4])
        if mount is not None:
            m.mount(MOUNT_AXES[mount[0] - 1], POINTINGS[mount[1] - 1])
            self.last_mount = mount
        if starts & {C_DELAY, C_NOISE}:
            self.introduced = (floats[C_DELAY], floats[C_NOISE])
            noise = [math.hypot(n, floats[C_NOISE]) for n in self.intrinsic_noise_v]
            m.set_dus_conditions(self.intrinsic_delay_s + floats[C_DELAY], noise[0], noise[1])
        for i, name in enumerate(KNOBS):
            if C_KNOBS + 2 * i in starts:
                m.set_knob(name, floats[C_KNOBS + 2 * i])
        if C_HEAD_ANGLE in starts:
            m.set_head_angle_deg(floats[C_HEAD_ANGLE])
        return None

    serve = _serve_registers


class SimModbusServer:
    """The simulated platform drive, SA1 relay and control unit (any of them) on one Modbus TCP port,
    or on one RTU line on a pty (``transport="rtu"``; ``line`` its settings, which set the silence
    that ends a frame: the station file must give the same; ``paced``: at its baud rate).
    ``sampling`` is the drive's sampling output, already attached to the model (by default one is
    made and attached here). ``on_request`` is called as each request to the platform or the relay
    arrives, before it is served (the stepped clock, module doc)."""

    def __init__(
        self,
        model: DeviceModel,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        platform_unit: int | None = 1,
        relay_unit: int | None = 2,
        coil_address: int = 0,
        omega_when_coil_on: bool = True,
        control_unit: int | None = 9,
        platform_identity: str = "NPO-SIM platform drive v1",
        relay_identity: str = "NPO-SIM SA1 relay module v1",
        control_identity: str = "NPO-SIM control unit v1",
        transport: Transport = "tcp",
        line: LineSettings = RTU_LINE,
        paced: bool = False,
        sampling: SamplingOutput | None = None,
        on_request: Callable[[], None] | None = None,
    ) -> None:
        if transport not in ("tcp", "rtu"):
            raise ValueError(f"the transport is 'tcp' or 'rtu', not {transport!r}")
        units = [u for u in (platform_unit, relay_unit, control_unit) if u is not None]
        if not units:
            raise ValueError("a server must host the platform, the relay or the control unit")
        if len(set(units)) != len(units):
            raise ValueError(f"the platform, the relay and the control unit need distinct unit ids, not {units}")
        self.model, self.on_request = model, on_request
        self.host, self.transport, self.line, self.paced = host, transport, line, paced
        self._requested_port = port
        self._port: int | None = None
        self.platform_unit, self.relay_unit, self.control_unit = platform_unit, relay_unit, control_unit
        if sampling is None and platform_unit is not None:
            sampling = SamplingOutput()
            model.attach(sampling)
        self.sampling = sampling
        """The drive's sampling output (attached to the model); None without a platform unit."""
        self._platform = _PlatformUnit(model, sampling) if platform_unit is not None and sampling is not None else None
        self._relay = _RelayUnit(model, coil_address, omega_when_coil_on) if relay_unit is not None else None
        self._control = _ControlUnit(model) if control_unit is not None else None
        self._handlers: dict[int, _PlatformUnit | _RelayUnit | _ControlUnit] = {}
        self._identities: dict[int, str] = {}
        for unit, handler, identity in (
            (platform_unit, self._platform, platform_identity),
            (relay_unit, self._relay, relay_identity),
            (control_unit, self._control, control_identity),
        ):
            if unit is not None and handler is not None:
                self._handlers[unit], self._identities[unit] = handler, identity
        self._faults = {u: _UnitFaults() for u in self._handlers}
        self.requests: dict[int, int] = dict.fromkeys(self._faults, 0)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server: ModbusTcpServer | None = None
        self._rtu: PtyRtuLine | None = None

    # ------------------------------------------------------------ lifecycle
    @property
    def port(self) -> int:
        """The bound TCP port (known once started; port 0 asks the system for a free one)."""
        if self._port is None:
            raise RuntimeError("the simulator server has not been started" if self._rtu is None else "RTU has no port")
        return self._port

    @property
    def device(self) -> str:
        """The pty's path, which the driver opens as its serial port (RTU)."""
        if self._rtu is None:
            raise RuntimeError("the simulator's RTU line is not running")
        return self._rtu.device

    @property
    def rtu_line(self) -> PtyRtuLine:
        if self._rtu is None:
            raise RuntimeError("the simulator's RTU line is not running")
        return self._rtu

    @property
    def address(self) -> str:
        return self.device if self.transport == "rtu" else f"{self.host}:{self.port}"

    def start(self) -> int:
        """Start serving in a background thread; returns the bound port."""
        if self._thread is not None:
            raise RuntimeError("the simulator server is already running")
        started = threading.Event()
        failure: list[OSError | RuntimeError] = []
        loop = asyncio.new_event_loop()

        def run() -> None:
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self._listen())
            except (OSError, RuntimeError) as exc:  # reported to start()'s caller
                failure.append(exc)
                started.set()
                return
            started.set()
            loop.run_forever()

        self._loop = loop
        self._thread = threading.Thread(target=run, name=f"sim-modbus-{self.host}:{self._requested_port}", daemon=True)
        self._thread.start()
        started.wait()
        if failure:
            self._thread.join()
            loop.close()
            self._thread = self._loop = None
            raise RuntimeError(
                f"simulator server could not listen on {self.host}:{self._requested_port}: {failure[0]}"
            ) from failure[0]
        if self._rtu is not None:
            return 0
        assert self._port is not None, "a TCP server that started has its port"
        return self._port

    async def _listen(self) -> None:
        devices = [
            handler.device(unit, self._identities[unit], functools.partial(self._action, unit))
            for unit, handler in self._handlers.items()
        ]
        identification = identification_request(
            {unit: _identification(identity) for unit, identity in self._identities.items()}
        )
        if self.transport == "rtu":
            self._rtu = PtyRtuLine(
                devices,
                self.line,
                custom_pdu=[identification],
                on_request=self._on_request,
                shape_reply=self._rtu_reply,
                paced=self.paced,
            )
            self._rtu.start(asyncio.get_running_loop())
            return
        server = ModbusTcpServer(
            devices,
            address=(self.host, self._requested_port),
            trace_packet=self._trace,
            custom_pdu=[identification],
        )
        await server.serve_forever(background=True)
        self._server = server
        listener = cast(asyncio.Server, server.transport)
        self._port = int(listener.sockets[0].getsockname()[1])

    def stop(self) -> None:
        """Stop serving, close all connections and end the thread."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None:
            return
        asyncio.run_coroutine_threadsafe(self._shutdown(), loop).result(timeout=5)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=5)
        loop.close()
        self._loop = self._thread = self._server = self._rtu = None

    async def _shutdown(self) -> None:
        if self._server is not None:
            await self._server.shutdown()
        if self._rtu is not None:
            self._rtu.close()
        current = asyncio.current_task()
        pending = [t for t in asyncio.all_tasks() if t is not current]
        for task in pending:
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------- fault injection
    def set_fault(self, unit: int, plan: FaultPlan | None) -> None:
        """Inject (or with None clear) a fault on ``unit``."""
        if plan is not None and plan.mode in (_TCP_ONLY if self.transport == "rtu" else _RTU_ONLY):
            raise ValueError(f"the fault {plan.mode!r} does not exist on Modbus {self.transport.upper()}")
        faults = self._faults[unit]
        faults.plan, faults.seen, faults.current, faults.delay_pending = plan, 0, None, False

    @property
    def relay_stuck(self) -> bool:
        return self._relay is not None and self._relay.stuck

    @relay_stuck.setter
    def relay_stuck(self, stuck: bool) -> None:
        if self._relay is None:
            raise RuntimeError("this server does not host the relay")
        self._relay.stuck = stuck

    # ------------------------------------------------------------- handlers
    def _trace(self, sending: bool, data: bytes) -> bytes:
        """Count requests, pick the faulted ones, and drop, garble or close instead of replying."""
        if len(data) <= _MBAP_FUNCTION or data[_MBAP_UNIT] not in self._faults:
            return data
        unit = data[_MBAP_UNIT]
        faults = self._faults[unit]
        if not sending:
            self._on_request(unit, data[_MBAP_FUNCTION])
            return data
        if faults.current == "drop":
            return b""
        if faults.current == "garble":
            return data[:_MBAP_FUNCTION] + bytes([_GARBLE_FUNCTION_CODE]) + bytes(b ^ 0xA5 for b in data[8:])
        if faults.current == "foreign_unit":
            return data[:_MBAP_UNIT] + bytes([_other_unit(unit)]) + data[_MBAP_FUNCTION:]
        if faults.current == "close":
            assert self._loop is not None
            self._loop.call_soon(self._close_connections)
            return b""
        return data

    def _on_request(self, unit: int, function_code: int) -> None:
        self.requests[unit] += 1
        self._faults[unit].on_request(function_code)
        if self.on_request is not None and unit != self.control_unit:
            self.on_request()

    def _rtu_reply(self, unit: int, frame: bytes) -> bytes:
        """The reply frame as the faults of ``unit`` leave it (empty: none)."""
        mode = self._faults[unit].current
        if mode == "drop":
            return b""
        if mode == "crc":
            return frame[:-2] + bytes([frame[-2] ^ 0xFF, frame[-1]])
        body = frame[:-2]
        if mode == "garble":
            body = body[:1] + bytes([_GARBLE_FUNCTION_CODE]) + bytes(b ^ 0xA5 for b in body[2:])
        elif mode == "foreign_unit":
            body = bytes([_other_unit(unit)]) + body[1:]
        else:
            return frame
        return body + crc16_modbus(body)

    def _close_connections(self) -> None:
        if self._server is not None:
            for connection in list(self._server.active_connections.values()):
                connection.close()

    async def _action(
        self,
        unit: int,
        function_code: int,
        start: int,
        address: int,
        count: int,
        registers: list[int],
        values: list[Any] | None,
    ) -> ExcCodes | None:
        faults = self._faults[unit]
        if faults.current == "exception":
            return ExcCodes.DEVICE_FAILURE
        if faults.delay_pending and faults.plan is not None:
            faults.delay_pending = False
            await asyncio.sleep(faults.plan.delay_s)
        return await self._handlers[unit].serve(function_code, start, address, count, registers, values)
