"""The method over every link a bench may have: a stage-2 series and a stage-3 position with the
platform and SA1 on Modbus RTU (one line on a pty) and the voltmeters on RS-232 ptys, on Modbus TCP
with the voltmeters on their LAN sockets, and with the voltmeters through VISA
(``TCPIP::127.0.0.1::PORT::SOCKET``, pyvisa-py). Then what the RTU line does when it goes wrong."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.errors import DriverError
from drivers.modbus_platform import ModbusPlatform, SeriesError
from drivers.modbus_serial import LineSettings
from drivers.sim.bench import SimulatedBench
from drivers.sim.modbus_server import RTU_LINE, FaultPlan, SimModbusServer
from drivers.sim.model import DeviceModel

NO_STAGE1 = "a test of the engine, not of the device: the nominal K_a and no zero"
LINKS = [
    pytest.param("rtu", "pty", id="modbus-rtu+rs232"),
    pytest.param("tcp", "lan", id="modbus-tcp+scpi-socket"),
    pytest.param("tcp", "visa", id="modbus-tcp+visa"),
]


@pytest.fixture
def store(tmp_path: Path) -> Iterator[Store]:
    with Store(tmp_path / "npo.sqlite") as opened:
        yield opened


STAGE2 = {"speeds_dps": [6.0], "delays_s": [0.0], "noise_levels_v": [0.002], "repeats": 1, "azimuths_deg": [0]}
ONE_POSITION = {"psi_values": [135], "theta_values": [15], "phi_values": [0]}


@pytest.mark.parametrize(("modbus", "voltmeters"), LINKS)
def test_a_series_and_a_position_over_the_link(tmp_path: Path, store: Store, modbus: str, voltmeters: str) -> None:
    with SimulatedBench(seed=7, trimmed=True, modbus=modbus, voltmeters=voltmeters) as simulator:  # type: ignore[arg-type]
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        platform, voltmeter = station.instruments["platform"].options, station.instruments["voltmeter_y"].options
        if modbus == "rtu":
            assert str(platform["port"]).startswith("/dev/") and "host" not in platform
            assert str(voltmeter["port"]).startswith("/dev/")
        elif voltmeters == "visa":
            assert str(voltmeter["resource"]).startswith("TCPIP::127.0.0.1::")
        else:
            assert voltmeter["host"] == "127.0.0.1" and isinstance(voltmeter["port"], int)
        session = Session(store, Bench(station, simulator.simulated_operator(), "en"), calibration_override=NO_STAGE1)
        results = {}
        for name, parameters in (("stage2_eps_n", STAGE2), ("stage3_kpa5", ONE_POSITION)):
            procedure = load(procedure_path(name))
            run_id = session.start(procedure, "SN-7", "Simulated", parameters)
            results[name] = (run_id, session.run(procedure, run_id))
        session.bench.close()
        if modbus == "rtu":
            gaps = simulator.modbus.rtu_line.frame_gaps_s if simulator.modbus else []
            assert len(gaps) > 50 and min(gaps) >= RTU_LINE.frame_gap_s, "3.5 characters between frames"
    for name, (_, result) in results.items():
        assert result.status == "passed", (name, result.counts)
    measured = store.show_run(results["stage2_eps_n"][0])["measurements"]
    errors = [m["value"] for m in measured if m["name"].endswith("error.error_deg") and m["verdict"]]
    assert len(errors) == 1 and abs(errors[0]) < 0.5
    series = {m["name"]: m["value"] if m["value"] is not None else m["text"] for m in measured}
    assert series["eps_n.sampling"] == "triggered" and series["eps_n.harmonic_samples"] == 2 * (512 - 26)
    assert series["eps_n.difference_u_deg"] >= series["eps_n.harmonic_u_deg"] > 0, "their combined u"
    shown = store.show_run(results["stage3_kpa5"][0])
    series = [s for s in shown["steps"] if s["kind"] == "series"]
    assert series and all(len(store.series_events(s["id"])) >= 7 for s in series)


# ------------------------------------------------------------- the RTU line failing
@pytest.fixture
def rtu() -> Iterator[tuple[DeviceModel, SimModbusServer]]:
    model = DeviceModel(time_scale=200.0)
    with SimModbusServer(model, transport="rtu", control_unit=None) as line:
        yield model, line


def open_platform(line: SimModbusServer, **options: object) -> ModbusPlatform:
    settings = {"baudrate": RTU_LINE.baudrate, "parity": RTU_LINE.parity, "stopbits": RTU_LINE.stopbits}
    return ModbusPlatform(port=line.device, timeout_s=0.25, settle_s=0.0, **settings, **options)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("mode", "reason"),
    [
        ("crc", "a reply failing its CRC check"),
        ("drop", "no reply within 0.25 s: unit 1 is silent"),
        ("foreign_unit", "the reply names unit 2, not unit 1"),
    ],
    ids=["crc-error", "silent-unit", "wrong-unit-id"],
)
def test_a_broken_line_mid_series_is_a_clear_error_and_a_stopped_platform(
    rtu: tuple[DeviceModel, SimModbusServer], mode: str, reason: str
) -> None:
    model, line = rtu
    # the polls fail, the attempt and its one retry, after the series has been turning a while
    line.set_fault(1, FaultPlan(mode, function_codes=frozenset({4}), after_requests=6, count=2))  # type: ignore[arg-type]
    with open_platform(line) as platform, pytest.raises(SeriesError) as caught:
        platform.run_series(1, 60.0)
    message = str(caught.value)
    assert message.startswith(f"platform on {line.device} at 19200 Bd 8N2 unit 1: ")
    assert reason in message and message.endswith("after sending 'read input registers 0-71'")
    assert model.platform_state().running is False, "the platform is stopped after the failure"


def test_a_wrong_unit_id_in_the_station_is_a_silent_unit(rtu: tuple[DeviceModel, SimModbusServer]) -> None:
    _, line = rtu
    with open_platform(line, unit=5) as platform, pytest.raises(DriverError, match="unit 5 is silent"):
        platform.run_series(1, 60.0)


def test_two_units_share_one_line_at_one_setting(rtu: tuple[DeviceModel, SimModbusServer]) -> None:
    _, line = rtu
    with open_platform(line) as platform, open_platform(line) as second:
        with pytest.raises(ValueError, match="already in use at 19200 Bd 8N2"):
            ModbusPlatform(port=line.device, baudrate=9600, parity="N", stopbits=2)
        second.close()
        assert platform.angle_deg() >= 0.0, "the line stays open for the unit still on it"
        with pytest.raises(DriverError, match="the serial port is closed"):
            second.angle_deg()
    assert LineSettings(115200, "E", 1).frame_gap_s == 0.00175
    assert LineSettings(9600, "E", 1).frame_gap_s == pytest.approx(3.5 * 11 / 9600)


def test_a_paced_line_takes_the_time_its_characters_take() -> None:
    """The link benchmark's line: a poll (8 characters out, 149 back) and the two 3.5-character
    silences of the exchange, at 19200 Bd 8N2, are never quicker than the wire would carry them."""
    with SimModbusServer(DeviceModel(time_scale=None), transport="rtu", control_unit=None, paced=True) as line:
        with open_platform(line) as platform:
            platform.status()
            started = time.monotonic()
            platform.status()
            took_s = time.monotonic() - started
    assert took_s >= (8 + 149) * RTU_LINE.character_s + 2 * RTU_LINE.frame_gap_s
