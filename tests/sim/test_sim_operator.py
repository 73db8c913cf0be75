"""The simulated operator against the simulator's sim-control unit over real Modbus TCP."""

from __future__ import annotations

import io
import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from app.maths.reference import reference_azimuth_deg
from drivers.manual import ManualGyrocompass, ManualQuadrant, ManualStand
from drivers.sim.control import SimControl
from drivers.sim.modbus_server import SimModbusServer
from drivers.sim.model import DeviceModel
from drivers.sim.sim_operator import SimulatedOperator

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def model() -> DeviceModel:
    return DeviceModel(latitude_deg=55.75, seed=3, time_scale=None)


@pytest.fixture
def server(model: DeviceModel) -> Iterator[SimModbusServer]:
    with SimModbusServer(model, port=0) as srv:
        yield srv


@pytest.fixture
def operator(server: SimModbusServer) -> Iterator[SimulatedOperator]:
    op = SimulatedOperator(port=server.port, seed=21)
    yield op
    op.close()


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


def test_gyrocompass_reading_is_the_truth_within_its_normal_accuracy(
    server: SimModbusServer, model: DeviceModel
) -> None:
    model.set_attitude_euler(300.0, 0.0, 0.0)  # the mirror normal at 300° + 0° + 90° = 30°
    operator = SimulatedOperator(port=server.port, seed=21, accuracy_distribution="normal")
    gyro = ManualGyrocompass("gyrocompass", operator)
    readings = np.array([gyro.read_azimuth_deg() for _ in range(300)])
    operator.close()
    errors_arcsec = np.array([angle_diff_deg(r, 30.0) for r in readings]) * 3600.0
    assert np.all((readings >= 0.0) & (readings < 360.0))
    assert np.all(np.abs(errors_arcsec) < 5 * 10.0)
    assert abs(np.mean(errors_arcsec)) < 4 * 10.0 / math.sqrt(len(readings))
    assert np.std(errors_arcsec) == pytest.approx(10.0, rel=0.2)
    assert operator.transcript[0].key == "gyrocompass.azimuth"


def test_gyrocompass_error_is_rectangular_when_the_certificate_states_a_limit(
    server: SimModbusServer, model: DeviceModel
) -> None:
    model.set_attitude_euler(300.0, 0.0, 0.0)
    operator = SimulatedOperator(port=server.port, seed=22, accuracy_arcsec=10.0)
    readings = [operator.ask_angle("azimuth", 0.0, 360.0, key="gyrocompass.azimuth") for _ in range(400)]
    operator.close()
    errors_arcsec = np.array([angle_diff_deg(r, 30.0) for r in readings]) * 3600.0
    assert np.all(np.abs(errors_arcsec) <= 10.0 + 1e-6)  # never beyond the half-width
    assert np.std(errors_arcsec) == pytest.approx(10.0 / math.sqrt(3.0), rel=0.15)
    assert np.max(np.abs(errors_arcsec)) > 9.0  # and spread to its edges


@pytest.mark.parametrize(
    ("attitude_deg", "platform_deg", "offset_deg"),
    [
        ((300.0, 0.0, 0.0), 0.0, 90.0),
        ((300.0, 0.0, 0.0), 137.25, 90.0),
        ((12.5, 0.0, 0.0), 351.0, 90.0),
        ((200.0, 0.0, 0.0), 45.0, 87.5),
        ((75.0, 0.0, 0.0), 270.0, 0.0),
        ((123.0, 0.3, -0.2), 61.0, 90.0),
    ],
)
def test_the_reference_formula_against_the_simulators_mirror(
    server: SimModbusServer,
    model: DeviceModel,
    attitude_deg: tuple[float, float, float],
    platform_deg: float,
    offset_deg: float,
) -> None:
    """The simulated operator sights the mirror on the simulated platform (the simulator's own
    geometry); app.maths.reference turns the reading back into the device's azimuth."""
    model.set_attitude_euler(*attitude_deg)
    model.set_angle_deg(platform_deg)
    model.mirror_offset_deg = offset_deg
    operator = SimulatedOperator(port=server.port, seed=5, accuracy_arcsec=0.0)
    reading = operator.ask_angle("azimuth", 0.0, 360.0, key="gyrocompass.azimuth")
    operator.close()
    psi_ref = reference_azimuth_deg(reading, model.angle_deg(), offset_deg)
    tilt_rad = math.radians(math.hypot(attitude_deg[1], attitude_deg[2]))
    # float32 registers carry the angles to about 1e-5°; a tilt moves the sighted azimuth by O(α²)
    assert abs(angle_diff_deg(psi_ref, attitude_deg[0])) < 2e-4 + math.degrees(tilt_rad**2)
    if platform_deg:
        # the formula used before this convention, A − 90°, is off by the platform angle
        assert abs(angle_diff_deg((reading - 90.0) % 360.0, attitude_deg[0])) > 0.5


def test_gyrocompass_wraps_near_north(server: SimModbusServer, model: DeviceModel) -> None:
    model.set_attitude_euler(270.0, 0.0, 0.0)  # the mirror normal due North
    operator = SimulatedOperator(port=server.port, seed=2, accuracy_arcsec=60.0)
    readings = [operator.ask_angle("azimuth", 0.0, 360.0, key="gyrocompass.azimuth") for _ in range(100)]
    assert all(0.0 <= r < 360.0 for r in readings)
    assert any(r > 359.0 for r in readings) and any(r < 1.0 for r in readings)
    assert all(abs(angle_diff_deg(r, 0.0)) < 5 * 60 / 3600 for r in readings)


def test_quadrant_reads_the_deviation_from_vertical_or_horizontal(
    operator: SimulatedOperator, model: DeviceModel
) -> None:
    quadrant = ManualQuadrant("quadrant", operator)
    assert abs(quadrant.read_angle_deg("spindle")) < 5 * 5 / 3600
    model.set_attitude_euler(10.0, 0.0, 4.0)
    assert quadrant.read_angle_deg() == pytest.approx(4.0, abs=5 * 5 / 3600)
    model.mount("accel_x", "up")  # the spindle horizontal: Z lies level
    assert abs(quadrant.read_angle_deg("spindle")) < 5 * 5 / 3600


def test_stand_verniers_read_the_truth_to_their_resolution(operator: SimulatedOperator, model: DeviceModel) -> None:
    model.set_attitude_euler(45.02, 10.07, -4.96)
    assert operator.ask_angle("Ψ", 0, 360, key="stand.psi") == pytest.approx(45.0)
    assert operator.ask_angle("Θ", -40, 40, key="stand.theta") == pytest.approx(10.1)
    assert operator.ask_angle("Φ", -50, 50, key="stand.read.phi") == pytest.approx(-5.0)
    stand = ManualStand("stand", operator)
    assert not stand.set_position(45.0, 10.0, -5.0).from_verniers  # it confirms what it is told


def test_trim_turns_undershoot_or_overshoot_within_the_human_factor(
    server: SimModbusServer, model: DeviceModel
) -> None:
    model.accel_x.zero_v = 0.04  # target −4 turns
    model.set_knob("ptna_x_zero", 1.0)
    operator = SimulatedOperator(port=server.port, seed=8)
    turns = [operator.ask_number("turns?", "turn", -100, 100, key="trim.ptna_x_zero") for _ in range(200)]
    assert all(-5.0 * 1.05 - 1e-9 <= t <= -5.0 * 0.7 + 1e-9 for t in turns)
    assert all(round(t, 2) == t for t in turns)
    assert min(turns) < -5.0 and max(turns) > -4.0
    assert operator.ask_number("turns?", "turn", -2, 2, key="trim.ptna_x_zero") == -2  # clamped to the limits
    assert operator.ask_number("turns?", "turn", key="trim.no_such") == 0.0


def test_engine_questions_and_defaults(operator: SimulatedOperator, server: SimModbusServer) -> None:
    assert operator.confirm("ready?") is True
    assert operator.ask_choice("error", ["retry", "skip", "abort"], key="engine.on_error") == "abort"
    assert operator.ask_choice("paused", ["abort", "skip", "retry"], key="engine.paused") == "retry"
    assert operator.ask_choice("failed", ["abort", "retry", "next"], key="engine.on_fail") == "next"
    assert operator.ask_choice("pick", ["b", "a"]) == "b"
    assert operator.ask_choice("error", ["retry"], key="engine.on_error") == "retry"
    with pytest.raises(ValueError):
        operator.ask_choice("nothing", [])
    assert operator.ask_text("why?", key="engine.skip_reason") == "simulated operator"
    assert operator.ask_number("t", "°C", 15, 25) == 20.0
    assert operator.ask_number("p", "kPa", 90) == 90.0
    assert operator.ask_number("h", "%", None, 80) == 80.0
    assert operator.ask_number("x", "") == 0.0
    assert operator.ask_angle("head", 0, 360, key="dividing_head.reading") == 180.0
    with SimControl(port=server.port) as control:
        control.set_conditions(0.5, 0.02)
    assert operator.ask_number("delay", "s", 0, key="dus_conditions.delay_s") == pytest.approx(0.5)
    assert operator.ask_number("noise", "V", 0, key="dus_conditions.noise_v") == pytest.approx(0.02)
    keys = [entry.key for entry in operator.transcript]
    assert keys[:3] == [None, "engine.on_error", "engine.paused"]


def test_messages_are_kept_and_echoed(server: SimModbusServer) -> None:
    stream = io.StringIO()
    operator = SimulatedOperator(port=server.port, seed=1, verbose=True, stream=stream)
    operator.show("mount the device")
    operator.show_reading("ПТНА_X (zero)", 0.0123, "V", -0.002, 0.002)
    operator.confirm("done?", key="dividing_head.mount")
    assert operator.shown == ["mount the device"]
    assert [entry.kind for entry in operator.transcript] == ["show", "reading", "confirm"]
    assert operator.transcript[1].value == 0.0123
    echoed = stream.getvalue()
    assert "mount the device" in echoed and "0.0123 V [-0.002 … 0.002]" in echoed and "done? → True" in echoed


def test_answers_are_reproducible_from_the_seed(server: SimModbusServer, model: DeviceModel) -> None:
    def answers(seed: int | None) -> list[float]:
        operator = SimulatedOperator(port=server.port, seed=seed)
        values = [operator.ask_angle("az", 0, 360, key="gyrocompass.azimuth") for _ in range(3)]
        operator.close()
        return values

    assert answers(4) == answers(4)
    assert answers(4) != answers(5)
    assert answers(None) == answers(model.seed)  # by default the simulator's seed


def test_works_from_another_process(server: SimModbusServer, model: DeviceModel) -> None:
    model.set_attitude_euler(100.0, 0.0, 0.0)
    code = (
        "from drivers.sim.sim_operator import SimulatedOperator\n"
        f"op = SimulatedOperator(port={server.port}, accuracy_arcsec=0.0)\n"
        "print(op.ask_angle('az', 0, 360, key='gyrocompass.azimuth'))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], check=False, cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) == pytest.approx(190.0, abs=1e-4)
