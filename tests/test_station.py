"""The station file: the shape of issue 3 loads as it stands, every fault names file:line:column, and
the drivers it names open against real simulated servers (Modbus TCP, a pty, a TCP socket)."""

from __future__ import annotations

import datetime as dt
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Self

import pytest

from app.cli.main import main
from app.maths import earth
from app.procedures.nodes import ProcedureError
from app.station import DRIVERS, load_station, open_instruments, parse_station
from drivers import vocabulary
from drivers.errors import DriverError
from drivers.modbus_platform import ModbusPlatform
from drivers.modbus_relay import ModbusRelay
from drivers.operator import ScriptedOperator
from drivers.scpi_dmm import ScpiDmm
from drivers.sim.modbus_server import SimModbusServer
from drivers.sim.model import DeviceModel
from drivers.sim.scpi_server import DEFAULT_IDN, PtyScpiServer, TcpScpiServer

SAMPLES = Path(__file__).resolve().parents[1] / "docs" / "sample-stations"

ISSUE_3 = """\
site:
  name: Laboratory 12
  latitude_deg: 55.75
  height_m: 150
  gravity: seed          # seed | wgs84 | a value in m/s²
  lang: ru
instruments:
  voltmeter_x: {driver: scpi_dmm, port: /dev/ttyUSB0, baudrate: 9600}
  voltmeter_y: {driver: scpi_dmm, port: "socket://127.0.0.1:5026"}
  sa1: {driver: modbus_relay, host: 127.0.0.1, port: 5020, unit: 2, coil: 0}
  platform: {driver: modbus_platform, host: 127.0.0.1, port: 5020, unit: 1}
  gyrocompass: {driver: manual_gyrocompass, mirror_offset_deg: 90, accuracy_arcsec: 10}
  stand: {driver: manual_stand}
  quadrant: {driver: manual_quadrant}
  dividing_head: {driver: manual_dividing_head}
"""

SITE = "site:\n  name: Lab\n  latitude_deg: 55.75\n"


def test_the_station_of_issue_3_loads_as_it_stands() -> None:
    station = parse_station(ISSUE_3, "station.yaml")
    site = station.site
    assert (site.name, site.latitude_deg, site.height_m, site.gravity_model, site.lang) == (
        "Laboratory 12",
        55.75,
        150.0,
        "seed",
        "ru",
    )
    assert site.g_ms2 == pytest.approx(earth.gravity_ms2(55.75))
    assert list(station.instruments) == list(vocabulary.INSTRUMENTS[:8])
    i = station.instruments
    assert (i["voltmeter_x"].driver, dict(i["voltmeter_x"].options)) == (
        "scpi_dmm",
        {"port": "/dev/ttyUSB0", "baudrate": 9600},
    )
    assert i["voltmeter_y"].options == {"port": "socket://127.0.0.1:5026"}
    assert i["voltmeter_y"].connection == "socket://127.0.0.1:5026"
    assert i["sa1"].options == {"host": "127.0.0.1", "port": 5020, "unit": 2, "coil": 0}
    assert i["sa1"].connection == "127.0.0.1:5020 unit 2"
    assert i["platform"].options == {"host": "127.0.0.1", "port": 5020, "unit": 1}
    assert i["gyrocompass"].options == {"mirror_offset_deg": 90.0, "accuracy_arcsec": 10.0}
    assert isinstance(i["gyrocompass"].options["mirror_offset_deg"], float)
    assert i["stand"].options == {} and i["stand"].connection == "operator"
    assert (i["quadrant"].driver, i["dividing_head"].driver) == ("manual_quadrant", "manual_dividing_head")
    assert all(c.serial == "" and c.calibration_due is None for c in i.values())
    assert (i["sa1"].where.line, i["sa1"].where.column) == (10, 8)


def test_serial_and_calibration_due_are_kept(tmp_path: Path) -> None:
    text = SITE + (
        "instruments:\n"
        "  voltmeter_x: {driver: scpi_dmm, port: /dev/ttyUSB0, serial: 'В7-78/1 №1234', "
        "calibration_due: 2027-03-31}\n"
        "  voltmeter_y:\n    driver: scpi_dmm\n    port: /dev/ttyUSB1\n    serial: 5678\n"
        "    calibration_due: '2026-11-30'\n"
    )
    path = tmp_path / "station.yaml"
    path.write_text(text, encoding="utf-8")
    station = load_station(path)
    x, y = station.instruments["voltmeter_x"], station.instruments["voltmeter_y"]
    assert (x.serial, x.calibration_due) == ("В7-78/1 №1234", dt.date(2027, 3, 31))
    assert (y.serial, y.calibration_due) == ("5678", dt.date(2026, 11, 30))
    assert "serial" not in x.options and "calibration_due" not in x.options
    assert station.source == str(path) and station.text == text


@pytest.mark.parametrize(
    ("gravity", "model", "expected"),
    [
        ("seed", "seed", earth.gravity_ms2(55.75)),
        ("wgs84", "wgs84", earth.gravity_ms2(55.75, 150.0, "wgs84")),
        ("9.8156", "given", 9.8156),
    ],
)
def test_gravity_is_the_seed_formula_wgs84_or_a_value(gravity: str, model: str, expected: float) -> None:
    text = f"site:\n  latitude_deg: 55.75\n  height_m: 150\n  gravity: {gravity}\ninstruments: {{}}\n"
    site = parse_station(text, "s.yaml").site
    assert site.gravity_model == model
    assert site.g_ms2 == pytest.approx(expected, rel=1e-12)


def test_defaults_without_gravity_lang_or_height() -> None:
    site = parse_station("site: {latitude_deg: -33.9}\ninstruments: {}\n", "s.yaml").site
    assert (site.gravity_model, site.lang, site.height_m) == ("seed", "ru", 0.0)
    assert site.g_ms2 == pytest.approx(earth.gravity_ms2(-33.9))


@pytest.mark.parametrize(
    ("site", "half_width"),
    [
        ("latitude_deg: 55.75", 0.005),
        ("latitude_deg: 56", 0.5),
        ("latitude_deg: -33.8688", 0.00005),
        ("latitude_deg: 55.75, latitude_half_width_deg: 0.0001", 0.0001),
    ],
)
def test_how_well_the_latitude_is_known(site: str, half_width: float) -> None:
    """Half a unit of the last digit written (GUM F.2.2.1), unless the site states it: the u(φ0) of Ψ's budgets."""
    parsed = parse_station(f"site: {{{site}}}\ninstruments: {{}}\n", "s.yaml").site
    assert parsed.latitude_half_width_deg == pytest.approx(half_width)


INSTRUMENTS = "instruments:\n"
# Each file text marks with » the place its fault must be reported at.
FAULTS = [
    (SITE + INSTRUMENTS + "  voltmeter_x: {driver: »keithley, port: /dev/ttyUSB0}\n", "unknown driver 'keithley'"),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: /dev/ttyUSB0, flow: »rtscts}\n",
        "has no option 'flow'",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: /dev/ttyUSB0, parity: »even}\n",
        "parity is N, E or O, not 'even'",
    ),
    (SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: »5026}\n", "'port' 5026 without 'host'"),
    (SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: »[1]}\n", "port must be int or str"),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, host: h, port: »/dev/ttyUSB0}\n",
        "with 'host', 'port' is the TCP port",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, host: h, port: 5025, baudrate: »9600}\n",
        "'baudrate' is a setting of a serial line",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, resource: 'GPIB0::22::INSTR', host: »h}\n",
        "a VISA resource names the whole connection",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, resource: 'GPIB0::22::INSTR', parity: »E}\n",
        "'parity' is for a serial (ASRL) VISA resource",
    ),
    (
        SITE + INSTRUMENTS + "  sa1: {driver: modbus_relay, port: /dev/ttyUSB3, stopbits: »3}\n",
        "stopbits is 1 or 2",
    ),
    (
        SITE + INSTRUMENTS + "  sa1: {driver: modbus_relay, host: h, serial_port: »/dev/ttyUSB3}\n",
        "no option 'serial_port' (it is now written 'port')",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: /dev/ttyUSB0, baudrate: »fast}\n",
        "baudrate must be int",
    ),
    (SITE + INSTRUMENTS + "  sa1: {driver: modbus_relay, host: h, unit: »2.5}\n", "unit must be int"),
    (
        SITE + INSTRUMENTS + "  sa1: {driver: modbus_relay, host: h, omega_when_coil_on: »1}\n",
        "omega_when_coil_on must be bool",
    ),
    (
        SITE + INSTRUMENTS + "  platform: {driver: modbus_platform, host: h, poll_interval_s: »soon}\n",
        "poll_interval_s must be float",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: p, calibration_due: »2027-13-01}\n",
        "calibration_due must be a date",
    ),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: p, calibration_due: »soon}\n",
        "calibration_due must be a date",
    ),
    (
        SITE + INSTRUMENTS + "  gyrocompass: {driver: manual_gyrocompass, accuracy_distribution: »triangular}\n",
        "gyrocompass.accuracy_distribution is normal or rectangular, not 'triangular'",
    ),
    ("site:\n  latitude_deg: »95\ninstruments: {}\n", "latitude 95.0° is outside ±90°"),
    ("site:\n  latitude_deg: »north\ninstruments: {}\n", "latitude_deg must be a number"),
    ("site:\n  »name: Lab\ninstruments: {}\n", "lacks 'latitude_deg'"),
    ("site:\n  latitude_deg: 55\n  gravity: »10.5\ninstruments: {}\n", "not a value of gravity"),
    ("site:\n  latitude_deg: 55\n  gravity: »moon\ninstruments: {}\n", "gravity is seed, wgs84"),
    ("site:\n  latitude_deg: 55\n  lang: »de\ninstruments: {}\n", "lang is ru or en"),
    ("site:\n  latitude_deg: 55\n  altitude: »3\ninstruments: {}\n", "unknown site key 'altitude'"),
    (
        SITE + INSTRUMENTS + "  voltmeter_z: »{driver: scpi_dmm, port: /dev/ttyUSB2}\n",
        "unknown instrument name 'voltmeter_z'",
    ),
    ("»" + INSTRUMENTS + "  stand: {driver: manual_stand}\n", "lacks 'site'"),
    ("»" + SITE, "lacks 'instruments'"),
    (SITE + INSTRUMENTS + "  stand: »manual_stand\n", "must be a mapping with a driver"),
    (SITE + "bench: »3\n" + INSTRUMENTS, "unknown key 'bench'"),
    (SITE + INSTRUMENTS + "  voltmeter_x: {driver: scpi_dmm, port: /dev/ttyUSB0\n»", "not valid YAML"),
    (
        SITE + INSTRUMENTS + "  voltmeter_x: »{driver: scpi_dmm, baudrate: 9600}\n",
        "needs 'host' (TCP) or 'port' (the serial device, e.g. /dev/ttyUSB0), or a VISA 'resource'",
    ),
    (
        SITE + INSTRUMENTS + "  platform: »{driver: modbus_platform, unit: 1}\n",
        "needs 'host' (TCP) or 'port' (the serial device",
    ),
    (
        SITE + INSTRUMENTS + "  sa1: {driver: modbus_relay, host: h, port: »/dev/ttyUSB3}\n",
        "with 'host', 'port' is the TCP port (a number)",
    ),
    (SITE + INSTRUMENTS + "  stand: {driver: manual_stand}\n  »stand: {driver: manual_stand}\n", "stand"),
    ("site: {latitude_deg: 55.75, latitude_half_width_deg: »-0.01}\n" + INSTRUMENTS, "must be ≥ 0, not -0.01"),
    ("»- site\n", "a station file is a mapping"),
    ("»", "empty"),
]


def marked(text: str) -> tuple[str, int, int]:
    """The text without its » mark, and the mark's line and column (1-based)."""
    before = text[: text.index("»")]
    return text.replace("»", "", 1), before.count("\n") + 1, len(before) - (before.rfind("\n") + 1) + 1


@pytest.mark.parametrize(("text", "words"), FAULTS)
def test_each_fault_names_file_line_and_column(tmp_path: Path, text: str, words: str) -> None:
    content, line, column = marked(text)
    path = tmp_path / "station.yaml"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(ProcedureError) as caught:
        load_station(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:{line}:{column}: "), message
    assert words in message


def test_every_fault_of_a_file_is_reported_at_once() -> None:
    text = (
        "site:\n  latitude_deg: 95\ninstruments:\n  voltmeter_z: {driver: scpi_dmm, port: p}\n"
        "  sa1: {driver: relay9000}\n"
    )
    with pytest.raises(ProcedureError) as caught:
        parse_station(text, "s.yaml")
    lines = str(caught.value).splitlines()
    assert [re.match(r"s\.yaml:(\d+):\d+: ", line)[1] for line in lines] == ["2", "4", "5"]  # type: ignore[index]


def test_a_missing_station_file_is_named_as_a_station_file(tmp_path: Path) -> None:
    with pytest.raises(ProcedureError, match=r"nowhere\.yaml:1:1: no such station file"):
        load_station(tmp_path / "nowhere.yaml")


@pytest.mark.parametrize("name", ["bench.yaml", "simulator.yaml"])
def test_the_sample_station_files_load(name: str) -> None:
    station = load_station(SAMPLES / name)
    assert station.site.latitude_deg == pytest.approx(55.75)
    assert set(vocabulary.INSTRUMENTS) <= set(station.instruments)
    assert all(config.driver in DRIVERS for config in station.instruments.values())


def test_the_bench_sample_has_serials_and_calibration_dates() -> None:
    station = load_station(SAMPLES / "bench.yaml")
    electronic = [c for c in station.instruments.values() if not DRIVERS[c.driver].operator]
    assert electronic and all(c.serial and c.calibration_due for c in electronic)
    assert station.instruments["voltmeter_x"].options["port"].startswith("/dev/ttyUSB")


def test_the_sample_files_validate_through_npo_instruments_loading(capsys: pytest.CaptureFixture[str]) -> None:
    # a station that cannot be read is exit status 2 with the file:line:column message
    assert main(["instruments", "check", "--station", str(SAMPLES / "missing.yaml")]) == 2
    assert "missing.yaml:1:1: no such station file" in capsys.readouterr().err


# ---------------------------------------------------------------- drivers on real simulated servers
class Bench:
    """A model, its Modbus server (platform unit 1, SA1 unit 2) and two voltmeters: X on a pty,
    Y on TCP; the station file is written by `station`."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp_path = tmp_path
        self.model = DeviceModel(time_scale=100.0)
        self.modbus = SimModbusServer(self.model, port=0)
        self.vx = PtyScpiServer(lambda: self.model.voltmeter_volts("x"), idn="SIM,VX,1,1")
        self.vy = TcpScpiServer(lambda: self.model.voltmeter_volts("y"), idn="SIM,VY,2,1")

    def __enter__(self) -> Self:
        self.modbus.start()
        self.vx.start()
        self.vy.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.vx.stop()
        self.vy.stop()
        self.modbus.stop()

    def station(self, voltmeter_y: str | None = None, extra: str = "") -> Path:
        vy = voltmeter_y or f'{{driver: scpi_dmm, port: "{self.vy.url}", timeout_s: 0.5}}'
        text = (
            f"site: {{name: Sim, latitude_deg: 55.75, lang: en}}\n"
            f"instruments:\n"
            f"  voltmeter_x: {{driver: scpi_dmm, port: {self.vx.url}, timeout_s: 0.5, serial: VX-1}}\n"
            f"  voltmeter_y: {vy}\n"
            f"  sa1: {{driver: modbus_relay, host: 127.0.0.1, port: {self.modbus.port}, unit: 2, coil: 0,"
            f" timeout_s: 0.5}}\n"
            f"  platform: {{driver: modbus_platform, host: 127.0.0.1, port: {self.modbus.port}, unit: 1,"
            f" timeout_s: 0.5}}\n"
            f"  gyrocompass: {{driver: manual_gyrocompass, mirror_offset_deg: 90}}\n"
            f"  quadrant: {{driver: manual_quadrant, accuracy_arcsec: 5}}\n" + extra
        )
        path = self.tmp_path / "station.yaml"
        path.write_text(text, encoding="utf-8")
        return path


@pytest.fixture
def bench(tmp_path: Path) -> Iterator[Bench]:
    with Bench(tmp_path) as running:
        yield running


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_open_instruments_gives_drivers_that_answer(bench: Bench) -> None:
    station = load_station(bench.station())
    names = ("voltmeter_x", "voltmeter_y", "sa1", "platform", "gyrocompass", "quadrant")
    opened = open_instruments(station, names, ScriptedOperator([]), "en")
    try:
        assert isinstance(opened["voltmeter_x"], ScpiDmm) and isinstance(opened["voltmeter_y"], ScpiDmm)
        assert isinstance(opened["sa1"], ModbusRelay) and isinstance(opened["platform"], ModbusPlatform)
        assert opened["voltmeter_x"].identity() == "SIM,VX,1,1"
        assert opened["voltmeter_y"].identity() == "SIM,VY,2,1"
        assert opened["sa1"].identity() == "NPO-SIM SA1 relay module v1"
        assert opened["platform"].identity() == "NPO-SIM platform drive v1"
        assert opened["gyrocompass"].identity() == "manual: 1Г17 gyrocompass"
        assert opened["quadrant"].accuracy_arcsec == 5.0
        # the options reached the drivers
        assert opened["voltmeter_x"].timeout_s == 0.5
        opened["sa1"].set_position("omega")
        assert bench.model.sa1() == "omega"
        assert opened["voltmeter_x"].read_volts(1)[0] == pytest.approx(bench.model.voltmeter_volts("x"), abs=1e-6)
    finally:
        assert opened.close() == []


def test_an_instrument_that_cannot_connect_fails_clearly_and_the_opened_ones_are_closed(bench: Bench) -> None:
    station = load_station(bench.station(voltmeter_y="{driver: scpi_dmm, port: /dev/npo-no-such-port}"))
    before = open_fds()
    with pytest.raises(DriverError) as caught:
        open_instruments(station, ("voltmeter_x", "voltmeter_y"), ScriptedOperator([]), "en")
    message = str(caught.value)
    assert message.startswith("voltmeter_y on /dev/npo-no-such-port: cannot open the port")
    assert "\n" not in message
    assert open_fds() == before  # voltmeter_x's port, opened first, was closed again


def test_a_voltmeter_that_does_not_answer_fails_at_opening(bench: Bench) -> None:
    master, slave = os.openpty()
    try:
        station = load_station(
            bench.station(voltmeter_y=f"{{driver: scpi_dmm, port: {os.ttyname(slave)}, timeout_s: 0.2, reset_s: 0}}")
        )
        before = open_fds()
        with pytest.raises(
            DriverError,
            match=r"voltmeter_y on /dev/pts/\d+: no reply within 0.2 s after sending "
            r"'SYST:ERR\?'",
        ):
            open_instruments(station, ("voltmeter_x", "voltmeter_y"), ScriptedOperator([]), "en")
        assert open_fds() == before
    finally:
        os.close(master)
        os.close(slave)


def test_an_instrument_the_station_lacks_is_named(bench: Bench) -> None:
    station = load_station(bench.station())
    with pytest.raises(ProcedureError, match="the station has no instrument stand"):
        open_instruments(station, ("voltmeter_x", "stand"), ScriptedOperator([]), "en")


def test_the_default_identity_of_the_simulated_voltmeter() -> None:
    with PtyScpiServer(lambda: 1.0) as server:
        station = parse_station(
            f"site: {{latitude_deg: 10}}\ninstruments:\n  voltmeter_x: {{driver: scpi_dmm, port: {server.url}}}\n",
            "s.yaml",
        )
        opened = open_instruments(station, ("voltmeter_x",), ScriptedOperator([]), "ru")
        try:
            assert opened["voltmeter_x"].identity() == DEFAULT_IDN
        finally:
            opened.close()


def test_the_signing_section_names_the_key_beside_the_station_file(tmp_path: Path) -> None:
    source = str(tmp_path / "station.yaml")
    station = parse_station(
        SITE + "instruments: {}\nsigning:\n  key: keys/lab.key\n  certificate: /etc/npo/lab.pem\n", source
    )
    assert station.signing is not None
    assert station.signing.key == tmp_path / "keys" / "lab.key"
    assert station.signing.certificate == Path("/etc/npo/lab.pem")
    assert station.signing.passphrase_env is None
    assert parse_station(SITE + "instruments: {}\n", source).signing is None
    with pytest.raises(ProcedureError) as raised:
        parse_station(
            SITE + "instruments: {}\nsigning:\n  key: [a]\n  passphrase_env: 'not a name'\n  pin: 1\n", source
        )
    message = str(raised.value)
    assert f"{source}:6:3: the signing section lacks 'certificate'" in message
    assert f"{source}:6:8: expected a string" in message
    assert f"{source}:7:19: passphrase_env names an environment variable, not 'not a name'" in message
    assert f"{source}:8:8: unknown signing key 'pin'; allowed: key, certificate, passphrase_env" in message
