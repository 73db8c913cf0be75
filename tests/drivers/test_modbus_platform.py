"""The platform driver against the simulator's Modbus TCP server on 127.0.0.1 (real sockets, no mocks)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from pymodbus.client import ModbusTcpClient

from drivers.errors import DriverError
from drivers.modbus_platform import ModbusPlatform, SeriesError, pulse_angles_deg
from drivers.protocols import ComparatorEvent, Platform, SeriesProgress
from drivers.sim.modbus_server import (
    FaultPlan,
    SimModbusServer,
    float_registers,
    registers_float,
)
from drivers.sim.model import DeviceModel
from drivers.sim.sensors import RateChannel

SHIFT_DEG = {("fwd", "up"): 90.0, ("fwd", "down"): -90.0, ("rev", "up"): -90.0, ("rev", "down"): 90.0}
# float32 registers carry an angle near 360° to ±1.5e-5°
FLOAT32_ANGLE_DEG = 2e-5
TIMEOUT_S = 0.25


def circular_mean_deg(angles_deg: list[float]) -> float:
    a = np.radians(angles_deg)
    return math.degrees(math.atan2(np.mean(np.sin(a)), np.mean(np.cos(a)))) % 360.0


def eps_n_by_classes(events: list[ComparatorEvent]) -> float:
    """The ±90° rule per (direction, slope) class, then the mean of the four class means."""
    classes: dict[tuple[str, str], list[float]] = {}
    for e in events:
        classes.setdefault((e.direction, e.slope), []).append(e.angle_deg + SHIFT_DEG[(e.direction, e.slope)])
    assert len(classes) == 4, f"a series needs all four kinds of trip, got {sorted(classes)}"
    return circular_mean_deg([circular_mean_deg(v) for v in classes.values()])


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


def wait_until(condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


@pytest.fixture
def model() -> DeviceModel:
    m = DeviceModel(time_scale=100.0, dus_y=RateChannel(zero_v=0.2), dus_delay_s=0.05, comparator_hysteresis_v=0.1)
    m.set_attitude_euler(30.0, 5.0, -3.0)
    return m


@pytest.fixture
def server(model: DeviceModel) -> Iterator[SimModbusServer]:
    with SimModbusServer(model, port=0) as s:
        yield s


@pytest.fixture
def platform(server: SimModbusServer) -> Iterator[ModbusPlatform]:
    p = ModbusPlatform(
        "platform",
        host="127.0.0.1",
        port=server.port,
        timeout_s=TIMEOUT_S,
        poll_interval_s=0.02,
        stall_timeout_s=2.0,
        settle_s=0.05,
    )
    yield p
    p.close()


@pytest.fixture
def client(server: SimModbusServer) -> Iterator[ModbusTcpClient]:
    c = ModbusTcpClient("127.0.0.1", port=server.port, timeout=1.0, retries=0)
    yield c
    c.close()


def where(server: SimModbusServer) -> str:
    return f"127.0.0.1:{server.port} unit 1"


# ----------------------------------------------------------------------------- register map
def test_holding_registers_drive_the_model(model: DeviceModel, client: ModbusTcpClient) -> None:
    assert not client.write_registers(2, float_registers(12.5), device_id=1).isError()
    assert model.platform_state().speed_dps == 12.5
    assert not client.write_register(1, 1, device_id=1).isError()
    assert model.platform_state().direction == "rev"
    assert not client.write_register(0, 1, device_id=1).isError()
    assert model.platform_state().running
    assert client.read_holding_registers(0, count=9, device_id=1).registers == [
        1,
        1,
        *float_registers(12.5),
        0,
        *float_registers(0.0),
        *float_registers(0.0),
    ]
    assert not client.write_register(0, 0, device_id=1).isError()
    assert not model.platform_state().running
    assert not client.write_registers(7, float_registers(90.0), device_id=1).isError()
    assert model.platform_state().target_travel_deg == 90.0
    # refused: RUN 2, negative or NaN speed, a negative or NaN target, a register past TARGET
    assert client.write_register(0, 2, device_id=1).exception_code == 3
    assert client.write_registers(2, float_registers(-1.0), device_id=1).exception_code == 3
    assert client.write_registers(2, float_registers(math.nan), device_id=1).exception_code == 3
    assert client.write_registers(7, float_registers(-1.0), device_id=1).exception_code == 3
    assert client.write_registers(7, float_registers(math.nan), device_id=1).exception_code == 3
    assert client.write_register(9, 0, device_id=1).isError()
    assert model.platform_state().speed_dps == 12.5
    assert model.platform_state().target_travel_deg == 90.0


def test_the_drive_stops_by_itself_at_its_target(model: DeviceModel, client: ModbusTcpClient) -> None:
    """However late the next request comes, the platform has stopped at exactly TARGET degrees of
    TRAVEL, either way, and RUN reads 0."""
    model.set_angle_deg(10.0)
    client.write_registers(2, float_registers(30.0), device_id=1)
    client.write_registers(7, float_registers(400.0), device_id=1)
    for direction, travel_deg, angle_deg in ((0, 400.0, 50.0), (1, -400.0, 10.0)):
        client.write_register(1, direction, device_id=1)
        client.write_register(0, 1, device_id=1)
        assert wait_until(lambda: not model.platform_state().running)
        r = client.read_input_registers(0, count=5, device_id=1).registers
        assert (registers_float(r[2], r[3]), r[4]) == (travel_deg, 0)
        assert registers_float(r[0], r[1]) == pytest.approx(angle_deg, abs=FLOAT32_ANGLE_DEG)
        assert client.read_holding_registers(0, count=1, device_id=1).registers == [0]
    client.write_registers(7, float_registers(0.0), device_id=1)
    client.write_register(0, 1, device_id=1)
    assert wait_until(lambda: model.platform_state().travel_deg < -500.0), "no target: it turns on"
    client.write_register(0, 0, device_id=1)


def test_the_sampling_step_and_count(model: DeviceModel, server: SimModbusServer, client: ModbusTcpClient) -> None:
    """SAMPLE_STEP (holding 5–6) sets the sampling output; SAMPLE_COUNT (input 70) counts its pulses
    since RUN went to 1."""
    assert server.sampling is not None
    assert not client.write_registers(5, float_registers(1.5), device_id=1).isError()
    assert server.sampling.step_deg == 1.5
    assert client.read_holding_registers(5, count=2, device_id=1).registers == float_registers(1.5)
    for bad in (-0.5, math.inf, math.nan):
        assert client.write_registers(5, float_registers(bad), device_id=1).exception_code == 3
    assert server.sampling.step_deg == 1.5
    model.set_speed_dps(30.0)
    model.set_running(True)
    assert wait_until(lambda: client.read_input_registers(70, count=1, device_id=1).registers[0] >= 10)
    model.set_running(False)
    count = client.read_input_registers(70, count=1, device_id=1).registers[0]
    assert count == server.sampling.count == len(server.sampling.pulse_log)
    assert not client.write_register(0, 1, device_id=1).isError()
    assert client.read_input_registers(70, count=1, device_id=1).registers[0] < count


def test_input_registers_report_the_model(model: DeviceModel, client: ModbusTcpClient) -> None:
    model.set_speed_dps(30.0)
    model.set_running(True)
    assert wait_until(lambda: model.platform_state().events_waiting >= 3)
    model.set_running(False)
    r = client.read_input_registers(0, count=72, device_id=1).registers
    state = model.platform_state(n_events=16)
    assert registers_float(r[0], r[1]) == pytest.approx(state.angle_deg, abs=FLOAT32_ANGLE_DEG)
    assert registers_float(r[2], r[3]) == pytest.approx(state.travel_deg, rel=1e-6)
    assert state.travel_deg > 0
    assert r[4] == 0  # stopped, no fault, no overflow
    assert r[5] == state.events_waiting
    for j, trip in enumerate(state.events):
        base = 6 + 4 * j
        assert registers_float(r[base], r[base + 1]) == pytest.approx(trip.angle_deg, abs=FLOAT32_ANGLE_DEG)
        assert r[base + 2] == (trip.slope == "up") and r[base + 3] == (trip.direction == "rev")
    assert r[70] == 0  # SAMPLE_COUNT: the sampling output is off
    assert r[71] == 1  # EVENT_SEQ: the first trip the FIFO kept
    oldest = state.events
    assert not client.write_register(4, 2, device_id=1).isError()  # taken through event 2
    assert model.platform_state(n_events=16).events == oldest[2:]
    assert client.read_input_registers(71, count=1, device_id=1).registers == [3]
    assert not client.write_register(4, 2, device_id=1).isError()  # a repeat drops nothing more
    assert model.platform_state(n_events=16).events == oldest[2:]
    ahead = 2 + len(oldest) - 1
    assert client.write_register(4, ahead, device_id=1).exception_code == 3  # trips not yet recorded
    assert client.read_holding_registers(4, count=1, device_id=1).registers == [2]
    model.set_running(True)
    status = client.read_input_registers(4, count=1, device_id=1).registers[0]
    assert status == 0b0011  # rotating, at speed
    model.force_fifo_overflow()
    model.set_platform_fault(True)
    assert client.read_input_registers(4, count=1, device_id=1).registers[0] == 0b1100


def test_run_going_to_one_resets_travel(model: DeviceModel, client: ModbusTcpClient) -> None:
    client.write_registers(2, float_registers(30.0), device_id=1)
    client.write_register(0, 1, device_id=1)
    assert wait_until(lambda: model.platform_state().travel_deg > 100.0)
    client.write_register(0, 0, device_id=1)
    r = client.read_input_registers(2, count=2, device_id=1).registers
    assert registers_float(*r) > 100.0
    client.write_register(0, 1, device_id=1)
    r = client.read_input_registers(2, count=2, device_id=1).registers
    assert registers_float(*r) < 100.0


def test_identity_angle_and_status(model: DeviceModel, platform: ModbusPlatform) -> None:
    assert isinstance(platform, Platform)
    assert platform.identity() == "NPO-SIM platform drive v1"
    model.set_angle_deg(123.25)
    assert platform.angle_deg() == pytest.approx(123.25, abs=FLOAT32_ANGLE_DEG)
    status = platform.status()
    assert not status.rotating and not status.fault and status.events_waiting == 0


# ----------------------------------------------------------------------------------- series
def test_noise_free_series_recovers_eps_n(
    model: DeviceModel, platform: ModbusPlatform, server: SimModbusServer
) -> None:
    """Zero offset, delay and hysteresis cancel; what remains is the float32 rounding of the angles."""
    seen: list[ComparatorEvent] = []
    progress: list[SeriesProgress] = []
    events = platform.run_series(3, 30.0, progress=progress.append, on_event=seen.append)
    assert seen == events
    assert angle_diff_deg(eps_n_by_classes(events), model.eps_n_deg()) == pytest.approx(0.0, abs=FLOAT32_ANGLE_DEG)
    # nothing lost, nothing invented, in time order
    truth = model.trip_history()
    assert [(e.direction, e.slope) for e in events] == [(t.direction, t.slope) for t in truth]
    assert [e.angle_deg for e in events] == pytest.approx([t.angle_deg for t in truth], abs=FLOAT32_ANGLE_DEG)
    state = model.platform_state()
    assert not state.running and state.travel_deg == -(3 * 360.0 + platform.overrun_deg)
    # progress: both directions, travel toward the target, remaining time estimated from the motion
    assert {p.direction for p in progress} == {"fwd", "rev"}
    assert progress[-1].travel_deg == progress[-1].target_deg == 3 * 360.0 + platform.overrun_deg
    assert any(p.remaining_s is not None and p.remaining_s > 0 for p in progress)
    assert progress[-1].remaining_s == 0.0


def test_no_trip_is_lost_to_the_lag_and_the_hysteresis_at_the_end_of_the_turns(
    model: DeviceModel, server: SimModbusServer, platform: ModbusPlatform
) -> None:
    """A zero crossing c of the ДУС signal trips the comparator k = h + l past it going forward and k
    before it going back: l the lag τ·speed, h the angle the signal takes to get past the hysteresis.
    A direction of n turns plus an overrun o from A misses c when A + o − h < c < A + h + l: tripped
    after the stop, at the standstill angle (no reading), and not armed for c + 360° either. Started
    in the middle of that window, a one-turn series loses a pair with no overrun and with 10° (enough
    for the lag alone; this comparator's h is about 7°), and keeps every pair with the default."""
    lag_deg = model.dus_delay_s * 30.0
    first = platform.run_series(1, 30.0)
    forward_up = next(e.angle_deg for e in first if e.direction == "fwd" and e.slope == "up")
    back_down = min(
        (e.angle_deg for e in first if (e.direction, e.slope) == ("rev", "down")),
        key=lambda r: (forward_up - r) % 360.0,
    )
    split_deg = (forward_up - back_down) % 360.0 / 2.0
    crossing_deg = back_down + split_deg
    assert 2.0 * split_deg - lag_deg > 10.0, "the window exists for a 10° overrun"
    for overrun_deg, keeps_every_pair in ((0.0, False), (10.0, False), (platform.overrun_deg, True)):
        model.set_angle_deg((crossing_deg - (overrun_deg + lag_deg) / 2.0) % 360.0)
        with ModbusPlatform(host="127.0.0.1", port=server.port, timeout_s=TIMEOUT_S, overrun_deg=overrun_deg) as p:
            events = p.run_series(1, 30.0)
        kinds = {(e.direction, e.slope) for e in events}
        assert (len(kinds) == 4) == keeps_every_pair, (overrun_deg, events)
    with pytest.raises(ValueError, match="overrun_deg"):
        ModbusPlatform(host="127.0.0.1", port=server.port, overrun_deg=-1.0)


def test_noisy_series_recovers_eps_n_within_its_noise(server: SimModbusServer) -> None:
    model = server.model
    model.time_scale = 300.0
    model.dus_y.noise_v = 0.01
    model.comparator_hysteresis_v = 0.06
    platform = ModbusPlatform(host="127.0.0.1", port=server.port, timeout_s=TIMEOUT_S, poll_interval_s=0.02)
    events = platform.run_series(4, 12.0)
    platform.close()
    amplitude_v = 0.1 * math.hypot(*model.earth_rate_body_dph()[:2])
    sigma_event_deg = math.degrees(0.01 / amplitude_v)
    assert len(events) >= 16
    error_deg = angle_diff_deg(eps_n_by_classes(events), model.eps_n_deg())
    assert abs(error_deg) < 5 * sigma_event_deg / math.sqrt(len(events))


def test_fifo_keeps_up_at_30_dps(server: SimModbusServer) -> None:
    model = server.model
    platform = ModbusPlatform(host="127.0.0.1", port=server.port, timeout_s=TIMEOUT_S)  # default polling
    events = platform.run_series(5, 30.0)
    platform.close()
    assert model.events_lost() == 0 and not model.platform_state().overflow
    assert len(events) == len(model.trip_history()) >= 20


def test_stale_events_are_dropped_before_a_series(model: DeviceModel, platform: ModbusPlatform) -> None:
    model.set_speed_dps(30.0)
    model.set_running(True)
    assert wait_until(lambda: model.platform_state().events_waiting >= 6)
    model.set_running(False)
    stale = len(model.trip_history())
    events = platform.run_series(1, 30.0)
    assert len(events) == len(model.trip_history()) - stale


def test_separate_servers_share_one_model() -> None:
    model = DeviceModel(time_scale=100.0)
    with SimModbusServer(model, relay_unit=None) as drive, SimModbusServer(model, platform_unit=None) as relay:
        platform = ModbusPlatform(host="127.0.0.1", port=drive.port, timeout_s=TIMEOUT_S)
        assert platform.identity() == "NPO-SIM platform drive v1"
        assert len(platform.run_series(1, 30.0)) == 4
        platform.close()
        with ModbusTcpClient("127.0.0.1", port=relay.port, timeout=1.0, retries=0) as c:
            assert c.read_input_registers(0, count=1, device_id=1).isError()
            assert not c.write_coil(0, True, device_id=2).isError()
        assert model.sa1() == "omega"


# ------------------------------------------------------------------------ faults mid-series
def fail_midway(
    server: SimModbusServer, platform: ModbusPlatform, inject: Callable[[], None], after_events: int = 2
) -> tuple[SeriesError, list[ComparatorEvent]]:
    """Run a series, inject a fault once ``after_events`` events are in; return the error and the events."""
    seen: list[ComparatorEvent] = []
    injected: list[SeriesProgress] = []

    def progress(p: SeriesProgress) -> None:
        if not injected and p.events >= after_events:
            injected.append(p)
            inject()

    with pytest.raises(SeriesError) as caught:
        platform.run_series(20, 30.0, progress=progress, on_event=seen.append)
    assert injected, "the series failed before the fault was injected"
    return caught.value, seen


def assert_stopped(server: SimModbusServer, timeout_s: float = 10.0) -> None:
    """RUN=0 reached the drive (a delayed request may still be on its way)."""
    assert wait_until(lambda: not server.model.platform_state().running, timeout_s)


@pytest.mark.parametrize(
    ("plan", "reason"),
    [
        (FaultPlan("drop"), "no reply within 0.25 s"),
        (FaultPlan("delay", delay_s=0.6), "no reply within 0.25 s"),
        (FaultPlan("garble"), "garbled reply"),
        (FaultPlan("exception", function_codes=frozenset({4})), "exception reply 4 (DEVICE_FAILURE)"),
        (FaultPlan("close"), "connection lost"),
    ],
)
def test_communication_faults_end_in_a_clear_error_and_a_stopped_platform(
    server: SimModbusServer, platform: ModbusPlatform, plan: FaultPlan, reason: str
) -> None:
    error, seen = fail_midway(server, platform, lambda: server.set_fault(1, plan))
    message = str(error)
    assert message.startswith(f"platform on {where(server)}: ")
    assert reason in message and "after sending" in message
    assert isinstance(error, DriverError) and error.events == seen and len(seen) >= 2
    if plan.mode != "exception":  # the fault hits the stop request too; the first error stays the error
        assert any("stopping the platform afterwards failed too" in note for note in error.__notes__)
    assert_stopped(server)


def test_reconnect_recovers_from_one_lost_connection(server: SimModbusServer, platform: ModbusPlatform) -> None:
    events = platform.run_series(
        2, 30.0, progress=lambda p: server.set_fault(1, FaultPlan("close", count=1)) if p.events == 1 else None
    )
    assert len(events) == len(server.model.trip_history())


def test_overflow_is_an_error(server: SimModbusServer, platform: ModbusPlatform) -> None:
    error, seen = fail_midway(server, platform, server.model.force_fifo_overflow)
    assert "overflowed (STATUS bit 3)" in str(error) and where(server) in str(error)
    assert error.events == seen
    assert_stopped(server)


def test_a_real_overflow_when_polling_too_slowly() -> None:
    model = DeviceModel(time_scale=100.0, fifo_capacity=3)
    with SimModbusServer(model) as server:
        platform = ModbusPlatform(host="127.0.0.1", port=server.port, poll_interval_s=0.5)
        with pytest.raises(SeriesError, match="overflowed"):
            platform.run_series(10, 30.0)
        platform.close()
        assert model.events_lost() > 0
        assert_stopped(server)


def test_platform_fault_is_an_error(server: SimModbusServer, platform: ModbusPlatform) -> None:
    error, seen = fail_midway(server, platform, lambda: server.model.set_platform_fault(True))
    assert "reports a fault (STATUS bit 2)" in str(error)
    assert error.events == seen and len(seen) >= 2
    server.model.set_platform_fault(False)
    assert_stopped(server)


def test_keyboard_interrupt_stops_the_platform(server: SimModbusServer, platform: ModbusPlatform) -> None:
    def progress(p: SeriesProgress) -> None:
        if p.travel_deg > 200.0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        platform.run_series(20, 30.0, progress=progress)
    assert not server.model.platform_state().running


def test_a_drive_that_does_not_move_is_an_error() -> None:
    model = DeviceModel()  # manual clock: nobody advances it, so TRAVEL stays 0
    with SimModbusServer(model) as server:
        platform = ModbusPlatform(host="127.0.0.1", port=server.port, stall_timeout_s=0.3)
        with pytest.raises(SeriesError, match="TRAVEL stuck at 0.000°"):
            platform.run_series(1, 5.0)
        platform.close()
        assert not model.platform_state().running


def test_no_server_is_an_error_naming_the_port(server: SimModbusServer) -> None:
    port = server.port
    server.stop()
    platform = ModbusPlatform("drive", host="127.0.0.1", port=port, timeout_s=TIMEOUT_S)
    with pytest.raises(
        DriverError,
        match=rf"^drive on 127\.0\.0\.1:{port} unit 1: cannot connect after "
        r"sending 'read input registers 0-1'",
    ):
        platform.angle_deg()


def test_bad_arguments_are_refused(platform: ModbusPlatform) -> None:
    with pytest.raises(ValueError):
        platform.run_series(0, 10.0)
    with pytest.raises(ValueError):
        platform.run_series(1, -5.0)


def test_a_drive_turning_the_wrong_way_is_an_error() -> None:
    model = DeviceModel(time_scale=100.0, rev_speed_ratio=-1.0)  # "reverse" turns forward
    with SimModbusServer(model) as server:
        platform = ModbusPlatform(host="127.0.0.1", port=server.port, timeout_s=TIMEOUT_S)
        with pytest.raises(SeriesError, match="while rotating rev: the drive turns the wrong way") as caught:
            platform.run_series(1, 30.0)
        platform.close()
        events = caught.value.events
        assert len(events) >= 2 and {e.direction for e in events} == {"fwd"}
        assert not model.platform_state().running


def test_a_stop_from_elsewhere_ends_the_series(server: SimModbusServer, platform: ModbusPlatform) -> None:
    """E.g. an operator's stop button calling `stop()` from another thread while the series runs."""
    other = ModbusPlatform(host="127.0.0.1", port=server.port, timeout_s=TIMEOUT_S)

    def progress(p: SeriesProgress) -> None:
        if p.travel_deg > 100.0:
            other.stop()

    with pytest.raises(SeriesError, match="stopped at .* without being told to"):
        platform.run_series(5, 30.0, progress=progress)
    other.close()


# --------------------------------------------------------------- the pulses' angles
def test_pulse_angles_forward_back_and_across_zero() -> None:
    assert pulse_angles_deg("fwd", 10.3, 4.0, 3, 1.5) == pytest.approx([10.5, 12.0, 13.5])
    assert pulse_angles_deg("rev", 14.3, -4.0, 3, 1.5) == pytest.approx([13.5, 12.0, 10.5])
    assert pulse_angles_deg("fwd", 359.0, 2.0, 3, 0.75) == pytest.approx([359.25, 0.0, 0.75])
    assert pulse_angles_deg("rev", 0.5, -1.0, 2, 0.5) == pytest.approx([0.0, 359.5])


def test_a_start_float32_put_on_the_wrong_side_of_a_multiple_is_settled_by_the_stop() -> None:
    """A start read as 12.0° exactly may have been a hair before it (12.0 pulsed) or on it (not): the
    count decides, the stop (15.7°) being clear of any multiple."""
    assert pulse_angles_deg("fwd", 12.0, 3.7, 2, 1.5) == pytest.approx([13.5, 15.0])
    assert pulse_angles_deg("fwd", 11.9999999, 3.7, 3, 1.5) == pytest.approx([12.0, 13.5, 15.0])
    assert pulse_angles_deg("fwd", 12.0, 3.7, 3, 1.5) == pytest.approx([12.0, 13.5, 15.0])


def test_the_count_is_modulo_65536_and_a_count_that_fits_nowhere_is_refused() -> None:
    angles = pulse_angles_deg("fwd", 0.05, 7200.0, 72_000 % 65536, 0.1)
    assert len(angles) == 72_000 and angles[0] == pytest.approx(0.1)
    with pytest.raises(ValueError, match="SAMPLE_COUNT 5 does not match the 3 multiples of 1.5°"):
        pulse_angles_deg("fwd", 10.3, 4.0, 5, 1.5)
