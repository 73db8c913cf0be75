"""The sim-control unit and the simulated hand-set instruments, over real Modbus TCP on 127.0.0.1."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from drivers.errors import DriverError
from drivers.modbus_link import ModbusLink, float_to_registers
from drivers.operator import OperatorAbort, Question, ScriptedOperator
from drivers.protocols import StandPosition
from drivers.sim.control import (
    SimConditions,
    SimControl,
    SimDividingHead,
    SimStand,
    SimTrims,
)
from drivers.sim.geometry import euler_matrix, plane_tilts_deg
from drivers.sim.modbus_server import SimModbusServer
from drivers.sim.model import OMEGA_E_DPH, DeviceModel
from drivers.sim.sensors import KNOBS, AccelChannel, RateChannel
from drivers.sim.sim_operator import SimulatedOperator

LAT = 55.75
G = 9.780318 + 0.0517 * math.sin(math.radians(LAT)) ** 2
HORIZONTAL_RATE_DPH = OMEGA_E_DPH * math.cos(math.radians(LAT))
F32 = 2e-5  # float32 registers carry angles near 360° to about 1.5e-5°, volts to 1e-7 relative


def defective_model(seed: int = 7) -> DeviceModel:
    """A model with every defect the trims and the mounts deal with; no clock (time stands still)."""
    return DeviceModel(
        latitude_deg=LAT,
        seed=seed,
        time_scale=None,
        accel_x=AccelChannel(zero_v=0.035, scale_error=0.012),
        accel_y=AccelChannel(zero_v=-0.022, scale_error=-0.009),
        dus_x=RateChannel(zero_v=0.048, scale_error=0.010, noise_v=0.001),
        dus_y=RateChannel(zero_v=-0.055, scale_error=-0.008, noise_v=0.001),
        dus_delay_s=0.2,
        comparator_hysteresis_v=0.05,
    )


@pytest.fixture
def model() -> DeviceModel:
    return defective_model()


@pytest.fixture
def server(model: DeviceModel) -> Iterator[SimModbusServer]:
    with SimModbusServer(model, port=0) as srv:
        yield srv


@pytest.fixture
def control(server: SimModbusServer) -> Iterator[SimControl]:
    with SimControl("127.0.0.1", server.port, 9, timeout_s=0.5) as client:
        yield client


def raw(server: SimModbusServer) -> ModbusLink:
    return ModbusLink("raw", host="127.0.0.1", port=server.port, unit=9, timeout_s=0.5)


def yes(question: Question) -> object:
    return True


# ------------------------------------------------------------------ registers
def test_identity_of_the_control_unit(control: SimControl) -> None:
    assert control.identity() == "NPO-SIM control unit v1"


def test_attitude_written_in_one_request_and_read_back(control: SimControl, model: DeviceModel) -> None:
    control.set_attitude(123.25, -12.5, 7.75)
    assert model.attitude_euler_deg() == pytest.approx((123.25, -12.5, 7.75), abs=F32)
    assert control.attitude() == pytest.approx((123.25, -12.5, 7.75), abs=F32)
    assert np.allclose(model.attitude_matrix(), euler_matrix(123.25, -12.5, 7.75), atol=1e-6)


def test_part_of_a_group_is_refused(server: SimModbusServer, model: DeviceModel) -> None:
    link = raw(server)
    try:
        with pytest.raises(DriverError, match="ILLEGAL_VALUE"):
            link.write_registers(0, float_to_registers(45.0), idempotent=True)  # Ψ alone
        with pytest.raises(DriverError, match="ILLEGAL_VALUE"):
            link.write_registers(6, [1], idempotent=True)  # the axis without the pointing
        with pytest.raises(DriverError, match="ILLEGAL_ADDRESS"):
            link.write_registers(28, [0, 0, 0, 0], idempotent=True)  # past the head's angle, the last group
    finally:
        link.close()
    assert model.attitude_euler_deg() == (0.0, 0.0, 0.0)


def test_truth_registers_match_the_model(control: SimControl, model: DeviceModel) -> None:
    model.set_attitude_euler(200.0, 8.0, -11.0)
    model.set_angle_deg(33.0)
    model.set_knob("ptna_x_zero", -1.5)
    truth = control.truth()
    assert truth.eps_n_deg == pytest.approx(model.eps_n_deg(), abs=F32)
    assert truth.x_azimuth_deg == pytest.approx(200.0, abs=F32)
    assert truth.platform_angle_deg == pytest.approx(33.0, abs=F32)
    assert truth.accel_ms2 == pytest.approx(model.accelerations_ms2(), rel=1e-6)
    assert truth.earth_rate_dph == pytest.approx(tuple(model.earth_rate_body_dph()), rel=1e-6, abs=1e-6)
    assert truth.z_tilt_deg == pytest.approx(
        math.degrees(math.acos(math.cos(math.radians(8.0)) * math.cos(math.radians(11.0)))), abs=1e-4
    )
    assert truth.g_ms2 == pytest.approx(G, rel=1e-7)
    assert truth.latitude_deg == pytest.approx(LAT, rel=1e-7)
    assert truth.seed == 7
    assert truth.knob_zero_v_per_turn == pytest.approx(0.01) and truth.knob_scale_per_turn == pytest.approx(0.001)
    assert truth.knobs["ptna_x_zero"] == -1.5
    for name in KNOBS:
        assert truth.knob_targets[name] == pytest.approx(model.knob_target(name), rel=1e-6)
    assert truth.accel_volts == pytest.approx(model.accel_volts_clean(), rel=1e-6)
    assert truth.dus_volts == pytest.approx((model.dus_volts_clean("x"), model.dus_volts_clean("y")), rel=1e-6)
    assert truth.attitude_deg == pytest.approx((200.0, 8.0, -11.0), abs=F32)
    assert truth.mount is None


def test_euler_angles_of_a_matrix_round_trip_even_with_x_vertical() -> None:
    from drivers.sim.geometry import dividing_head_matrix, euler_from_matrix

    for angles in ((10.0, 20.0, -30.0), (350.0, -45.0, 80.0), (123.0, 90.0, 0.0), (200.0, -90.0, 0.0)):
        assert np.allclose(euler_matrix(*euler_from_matrix(euler_matrix(*angles))), euler_matrix(*angles), atol=1e-12)
    head = dividing_head_matrix("horizontal", 0.0, azimuth_deg=40.0)  # X up, the spindle at 40°
    assert euler_from_matrix(head)[1] == pytest.approx(90.0)
    assert np.allclose(euler_matrix(*euler_from_matrix(head)), head, atol=1e-12)


def test_x_azimuth_is_the_heading_of_the_x_axis_projection(control: SimControl, model: DeviceModel) -> None:
    model.set_attitude_euler(300.0, 25.0, 40.0)  # roll does not move the X axis
    assert control.truth().x_azimuth_deg == pytest.approx(300.0, abs=F32)


# -------------------------------------------------------------- mount geometry
def test_accelerometer_mounts(control: SimControl, model: DeviceModel) -> None:
    model.set_attitude_euler(70.0, 3.0, -2.0)
    scale_x, scale_y = 0.5 * 1.012, 0.5 * (1 - 0.009)
    control.mount("accel_x", "horizontal")
    assert model.accelerations_ms2() == pytest.approx((0.0, 0.0), abs=1e-12)
    assert model.accel_volts_clean()[0] == pytest.approx(0.035, abs=1e-12)
    assert model.x_axis_azimuth_deg() == pytest.approx(70.0)  # the azimuth is kept
    control.mount("accel_x", "up")
    assert model.accelerations_ms2()[0] == pytest.approx(G, rel=1e-12)
    assert model.accel_volts_clean()[0] == pytest.approx(0.035 + scale_x * G, rel=1e-12)
    assert model.accelerations_ms2()[1] == pytest.approx(0.0, abs=1e-12)
    control.mount("accel_x", "down")
    assert model.accel_volts_clean()[0] == pytest.approx(0.035 - scale_x * G, rel=1e-12)
    control.mount("accel_y", "up")
    assert model.accelerations_ms2() == pytest.approx((0.0, G), abs=1e-12)
    assert model.accel_volts_clean()[1] == pytest.approx(-0.022 + scale_y * G, rel=1e-12)
    control.mount("accel_y", "down")
    assert model.accel_volts_clean()[1] == pytest.approx(-0.022 - scale_y * G, rel=1e-12)
    control.mount("accel_y", "horizontal")
    assert model.attitude_euler_deg() == pytest.approx((70.0, 0.0, 0.0))
    assert control.truth().mount == ("accel_y", "horizontal")


@pytest.mark.parametrize("platform_deg", [0.0, 37.0, 251.5])
def test_dus_mounts_follow_the_platform_angle(control: SimControl, model: DeviceModel, platform_deg: float) -> None:
    model.set_angle_deg(platform_deg)
    scale = {"x": 0.1 * 1.010, "y": 0.1 * (1 - 0.008)}
    zero = {"x": 0.048, "y": -0.055}
    expected_rate = {"north": HORIZONTAL_RATE_DPH, "south": -HORIZONTAL_RATE_DPH, "east": 0.0, "west": 0.0}
    for channel in ("x", "y"):
        for pointing, rate in expected_rate.items():
            control.mount(f"dus_{channel}", pointing)
            assert model.z_tilt_deg() == pytest.approx(0.0, abs=1e-9)
            assert model.dus_volts_clean(channel) == pytest.approx(zero[channel] + scale[channel] * rate, abs=1e-12), (
                channel,
                pointing,
            )
    control.mount("dus_y", "north")
    # the channel Y axis is along the Earth rate's horizontal component: εN equals the platform angle
    assert (model.eps_n_deg() - platform_deg + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-9)


def test_impossible_mounts_are_refused(control: SimControl, server: SimModbusServer, model: DeviceModel) -> None:
    for axis, pointing in (
        ("dus_y", "horizontal"),
        ("dus_x", "up"),
        ("accel_x", "north"),
        ("gyro", "up"),
        ("accel_y", "sideways"),
    ):
        with pytest.raises(ValueError):
            control.mount(axis, pointing)
    link = raw(server)
    try:
        with pytest.raises(DriverError, match="ILLEGAL_VALUE"):
            link.write_registers(6, [4, 1], idempotent=True)  # dus_y horizontal
        with pytest.raises(DriverError, match="ILLEGAL_VALUE"):
            link.write_registers(6, [5, 1], idempotent=True)  # no axis 5
    finally:
        link.close()
    assert model.attitude_euler_deg() == (0.0, 0.0, 0.0)


# ----------------------------------------------------------- conditions, knobs
def test_conditions_are_introduced_on_top_of_the_intrinsic_ones(control: SimControl, model: DeviceModel) -> None:
    control.set_conditions(0.5, 0.02)
    assert model.dus_delay_s == pytest.approx(0.7, rel=1e-6)
    assert model.dus_y.noise_v == pytest.approx(math.hypot(0.001, 0.02), rel=1e-6)
    assert model.dus_x.noise_v == pytest.approx(math.hypot(0.001, 0.02), rel=1e-6)
    assert control.conditions() == pytest.approx((0.5, 0.02), rel=1e-6)
    truth = control.truth()
    assert (truth.dus_delay_s, truth.introduced_delay_s) == pytest.approx((0.7, 0.5), rel=1e-6)
    control.set_conditions(0.0, 0.0)
    assert (model.dus_delay_s, model.dus_y.noise_v) == pytest.approx((0.2, 0.001))
    with pytest.raises(ValueError):
        control.set_conditions(-0.1, 0.0)
    with pytest.raises(ValueError):
        control.set_conditions(0.1, math.nan)


def test_knobs(control: SimControl, model: DeviceModel) -> None:
    control.set_knob("ptnd_y", 2.5)
    assert model.knob("ptnd_y") == 2.5 and control.knob("ptnd_y") == 2.5
    assert control.turn_knob("ptnd_y", -1.25) == 1.25
    assert model.knob("ptnd_y") == 1.25
    assert all(model.knob(name) == 0.0 for name in KNOBS if name != "ptnd_y")
    with pytest.raises(ValueError, match="ptna_x_zero"):
        control.set_knob("ptna_z_zero", 1.0)


def test_link_failure_is_a_driver_error_naming_instrument_and_port() -> None:
    with SimModbusServer(defective_model(), port=0) as srv:
        port = srv.port
    stand = SimStand("stand", ScriptedOperator(yes), port=port, timeout_s=0.2)
    with pytest.raises(DriverError, match=rf"stand on 127\.0\.0\.1:{port} unit 9"):
        stand.identity()
    with pytest.raises(DriverError, match="stand"):
        stand.set_position(10.0, 0.0, 0.0)


# ------------------------------------------------------------------ SimStand
def test_stand_applies_the_reported_angles_plus_a_vernier_error(server: SimModbusServer, model: DeviceModel) -> None:
    operator = ScriptedOperator(yes)
    stand = SimStand("stand", operator, port=server.port, seed=11, serial="K-1")
    assert stand.identity() == "simulator: KPA-5 stand, s/n K-1"
    errors = []
    for k in range(150):
        nominal = (float(k * 7 % 360), float(k % 31 - 15), float(k % 41 - 20))
        reported = stand.set_position(*nominal)
        assert reported == StandPosition(nominal[0], nominal[1], nominal[2], from_verniers=False)
        actual = model.attitude_euler_deg()
        assert stand.last_actual == pytest.approx(actual, abs=F32)
        errors.append(
            [
                ((actual[0] - nominal[0] + 180) % 360 - 180) * 60,
                (actual[1] - nominal[1]) * 60,
                (actual[2] - nominal[2]) * 60,
            ]
        )
    arcmin = np.array(errors)
    limits = np.array([3.0, 6.0, 6.0])
    assert np.all(np.abs(arcmin) <= limits + 1e-3)
    # uniform within ±r: the spread is r/√3, not zero, and the errors reach well out toward ±r
    assert np.std(arcmin, axis=0) == pytest.approx(limits / math.sqrt(3), rel=0.25)
    assert np.all(np.max(np.abs(arcmin), axis=0) > 0.8 * limits)
    assert np.all(np.abs(np.mean(arcmin, axis=0)) < 0.25 * limits)
    assert all(entry.key == "stand.set" for entry in operator.transcript)


def test_stand_read_on_the_verniers(server: SimModbusServer, model: DeviceModel) -> None:
    operator = ScriptedOperator([False, "45 1′", "10", "-5 3′"])
    stand = SimStand("stand", operator, port=server.port, seed=1)
    reported = stand.set_position(45.0, 10.0, -5.0)
    assert reported.from_verniers
    assert (reported.psi_deg, reported.theta_deg, reported.phi_deg) == pytest.approx((45 + 1 / 60, 10.0, -5.05))
    psi, theta, phi = model.attitude_euler_deg()
    assert abs(psi - reported.psi_deg) <= 3 / 60 + F32 and abs(theta - 10.0) <= 0.1 + F32
    assert abs(phi - reported.phi_deg) <= 0.1 + F32


def test_stand_errors_are_seeded_by_the_simulator(server: SimModbusServer, model: DeviceModel) -> None:
    runs = []
    for _ in range(2):
        stand = SimStand("stand", ScriptedOperator(yes), port=server.port)
        actuals = []
        for _ in range(3):
            stand.set_position(30.0, 5.0, 5.0)
            actuals.append(stand.last_actual)
        runs.append(actuals)
        stand.close()
    assert runs[0] == runs[1]
    assert len(set(runs[0])) == 3


# ------------------------------------------------------------- dividing head
def test_dividing_head_asks_then_mounts(server: SimModbusServer, model: DeviceModel) -> None:
    operator = ScriptedOperator(yes)
    head = SimDividingHead("dividing_head", operator, port=server.port)
    assert head.identity() == "simulator: optical dividing head"
    head.mount("accel_x", "up")
    assert model.accelerations_ms2()[0] == pytest.approx(G)
    assert operator.transcript[-1].key == "dividing_head.mount"
    model.set_attitude_euler(80.0, 12.0, -4.0)
    head.set_spindle("vertical")
    assert model.attitude_euler_deg() == pytest.approx((80.0, 0.0, 0.0), abs=F32)
    assert head.set_angle(45.0) == 45.0
    assert model.attitude_euler_deg() == pytest.approx((125.0, 0.0, 0.0), abs=F32)  # turned about the spindle
    assert operator.transcript[-1].key == "dividing_head.angle"


def test_the_dividing_head_turns_the_device_with_its_tilted_axis_and_mirror(
    server: SimModbusServer, model: DeviceModel
) -> None:
    """Each setting turns the device by the difference from the last; what is fixed in the device (the
    platform's tilted axis, the mirror on the platform) turns with it, so the sighted normal turns by
    the same angle; a resumed run's head comes back at its angle and the device at its attitude."""
    model.axis_tilt_deg, model.axis_tilt_azimuth_deg, model.mirror_offset_deg = 0.3, 40.0, 90.5
    model.set_attitude_euler(10.0, 0.0, 0.0)
    model.set_angle_deg(25.0)
    head = SimDividingHead("dividing_head", ScriptedOperator(yes), port=server.port)
    sighted = []
    for angle in (0.0, 90.0, 180.0, 270.0):
        head.set_angle(angle)
        truth = head.control.truth()
        assert truth.head_angle_deg == pytest.approx(angle)
        assert model.x_axis_azimuth_deg() == pytest.approx((10.0 + angle) % 360.0, abs=F32)
        sighted.append(truth.mirror_azimuth_deg)
    # the normal at δ_m = 90.5° from the platform's X_П, ε = 25° in the device: Ψ + 115.5° up to the tilt's O(α²)
    for angle, azimuth in zip((0.0, 90.0, 180.0, 270.0), sighted):
        assert (azimuth - (10.0 + angle + 115.5) + 180.0) % 360.0 - 180.0 == pytest.approx(
            0.0, abs=math.radians(0.3) ** 2 * 57.3 + F32
        )
    state = head.established()
    assert state["head_angle_deg"] == pytest.approx(270.0)
    model.set_head_angle_deg(0.0)
    model.set_attitude_euler(200.0, 0.0, 0.0)
    head.reestablish(state)
    assert model.head_angle_deg() == pytest.approx(270.0)
    assert model.x_axis_azimuth_deg() == pytest.approx(280.0, abs=F32)
    head.close()


def test_a_tilted_spindle_stays_tilted_as_the_head_turns(server: SimModbusServer, model: DeviceModel) -> None:
    """The spindle's own tilt shows in the quadrant's planes once it is set vertical; turning the head
    turns the device about the tilted spindle, which stays where it is (its tilt from the vertical
    unchanged, the device's azimuth moved by the turn)."""
    model.spindle_tilt_xz_deg, model.spindle_tilt_yz_deg = 0.03, -0.2
    head = SimDividingHead("dividing_head", ScriptedOperator(yes), port=server.port)
    model.set_attitude_euler(80.0, 12.0, -4.0)
    head.set_spindle("vertical")
    assert plane_tilts_deg(model.attitude_euler_deg()) == pytest.approx((0.03, -0.2), abs=1e-4)
    tilt = model.z_tilt_deg()
    head.set_angle(90.0)
    assert model.z_tilt_deg() == pytest.approx(tilt, abs=1e-4)
    assert model.attitude_euler_deg()[0] == pytest.approx(170.0, abs=0.01)
    # a quarter turn of the device about the spindle turns the fixed vertical, seen in the device, a
    # quarter turn back: (u_X, u_Y) → (u_Y, −u_X), so the YZ tilt of −0.2° is now +0.2° in XZ
    assert plane_tilts_deg(model.attitude_euler_deg()) == pytest.approx((0.2, 0.03), abs=1e-3)


def test_dividing_head_mount_not_confirmed_leaves_the_device(server: SimModbusServer, model: DeviceModel) -> None:
    head = SimDividingHead("dividing_head", ScriptedOperator([False]), port=server.port)
    with pytest.raises(OperatorAbort):
        head.mount("accel_y", "up")
    assert model.accelerations_ms2() == pytest.approx((0.0, 0.0), abs=1e-12)
    with pytest.raises(ValueError):
        SimDividingHead("dividing_head", ScriptedOperator(yes), port=server.port).mount("dus_y", "up")


# ------------------------------------------------------- conditions and trims
def test_conditions_applied_and_shown(server: SimModbusServer, model: DeviceModel) -> None:
    operator = ScriptedOperator([])
    conditions = SimConditions("dus_conditions", operator, port=server.port, lang="ru")
    assert conditions.apply(delay_s=0.5, noise_v=0.005) == {"delay_s": 0.5, "noise_v": 0.005}
    assert model.dus_delay_s == pytest.approx(0.7, rel=1e-6)
    assert "задержка 0,500 с, шум 0,00500 В" in operator.shown[-1]
    assert conditions.identity() == "simulator: ДУС signal conditions"


@pytest.mark.parametrize(
    "resistor, channel, kind",
    [
        ("ptna_x_zero", "accel_x", "zero"),
        ("ptna_y_scale", "accel_y", "scale"),
        ("updus_y", "dus_y", "zero"),
        ("ptnd_x", "dus_x", "scale"),
    ],
)
def test_trims_and_simulated_operator_converge(
    server: SimModbusServer, model: DeviceModel, resistor: str, channel: str, kind: str
) -> None:
    """An adjust loop as the engine runs it: read, trim while out of tolerance."""
    control = SimControl(port=server.port)
    operator = SimulatedOperator(control, seed=5)
    trims = SimTrims("trims", operator, port=server.port)
    if channel.startswith("dus"):
        control.mount(channel, "east" if kind == "zero" else "north")
    else:
        control.mount(channel, "horizontal" if kind == "zero" else "up")
    scale = {
        "accel_x": 0.5 * G,
        "accel_y": 0.5 * G,
        "dus_x": 0.1 * HORIZONTAL_RATE_DPH,
        "dus_y": 0.1 * HORIZONTAL_RATE_DPH,
    }[channel]
    zero = {"accel_x": 0.035, "accel_y": -0.022, "dus_x": 0.048, "dus_y": -0.055}[channel]
    nominal, tolerance = (0.0, 0.002) if kind == "zero" else (scale + zero, 0.002 * scale)

    def reading() -> float:
        if channel.startswith("accel"):
            return model.accel_volts_clean()[0 if channel == "accel_x" else 1]
        return model.dus_volts_clean(channel[-1])  # type: ignore[arg-type]

    tries = 0
    while abs(reading() - nominal) > tolerance:
        assert tries < 8, f"{resistor} did not converge: {reading()} V"
        trims.trim(resistor, reading(), nominal - tolerance, nominal + tolerance, "V")
        tries += 1
    assert tries >= 1
    asked = [entry for entry in operator.transcript if entry.key == f"trim.{resistor}"]
    assert len(asked) == tries and "turns" in asked[0].prompt
    control.close()
    trims.close()
