"""The station file: the site, and per instrument name its driver and connection.

Errors name the file and line. Drivers are opened here and nowhere else, so the engine only ever
sees objects that satisfy the protocols of `drivers.protocols`.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import importlib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from app.errors import NpoError
from app.maths import earth
from app.maths.error_budgets import StationInputs
from app.maths.uncertainty import STAND_VERNIER_ARCMIN
from app.procedures import decision
from app.procedures import fields as f
from app.procedures.model import Where
from app.procedures.nodes import (
    Problems,
    ProcedureError,
    items,
    kind_name,
    mapping_document,
    read_text,
    scalar,
    where,
)
from drivers.errors import DriverError
from drivers.protocols import ROLES, Instrument, Operator, lacks
from drivers.texts import DEFAULT_LANG
from drivers.vocabulary import INSTRUMENTS

COMMON = {"driver", "serial", "calibration_due"}
PORT = (int, str)
"""``port``: a TCP port (a number) beside ``host``, else the serial device or URL (text)."""
SERIAL_SETTINGS = ("baudrate", "parity", "stopbits")
OptionType = type | tuple[type, ...]
_SERIAL: dict[str, OptionType] = {"baudrate": int, "parity": str, "stopbits": int}
_MODBUS: dict[str, OptionType] = {"host": str, "port": PORT, **_SERIAL, "unit": int, "timeout_s": float}
_SIM_CONTROL = {"host": str, "port": int, "unit": int, "timeout_s": float}
RENAMED = {"serial_port": "port"}
"""Options of earlier station files, now written otherwise: named in the error."""


@dataclass(frozen=True)
class DriverSpec:
    module: str
    cls: str
    options: Mapping[str, type | tuple[type, ...]]
    renames: Mapping[str, str] = field(default_factory=dict)
    """Station-file key → constructor argument, where the two differ."""
    operator: bool = False
    """The driver talks to the operator (a manual instrument)."""
    choices: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Text options that take one of a few words."""
    connection: str = ""
    """How the connection options combine: ``modbus`` (TCP ``host``/``port`` or RTU serial
    ``port``), ``scpi`` (the same, or a VISA ``resource``), or nothing to check."""


DRIVERS: dict[str, DriverSpec] = {
    "scpi_dmm": DriverSpec(
        "drivers.scpi_dmm",
        "ScpiDmm",
        {
            "port": PORT,
            "host": str,
            "resource": str,
            "visa_library": str,
            **_SERIAL,
            "timeout_s": float,
            "reset_s": float,
            "quiet_s": float,
            "range_v": float,
            "nplc": float,
            "reading_memory": int,
        },
        connection="scpi",
    ),
    "modbus_relay": DriverSpec(
        "drivers.modbus_relay",
        "ModbusRelay",
        {**_MODBUS, "coil": int, "omega_when_coil_on": bool},
        renames={"coil": "coil_address"},
        connection="modbus",
    ),
    "modbus_platform": DriverSpec(
        "drivers.modbus_platform",
        "ModbusPlatform",
        {**_MODBUS, "poll_interval_s": float, "stall_timeout_s": float, "settle_s": float, "overrun_deg": float},
        connection="modbus",
    ),
    "manual_gyrocompass": DriverSpec(
        "drivers.manual",
        "ManualGyrocompass",
        {"mirror_offset_deg": float, "accuracy_arcsec": float, "accuracy_distribution": str},
        choices={"accuracy_distribution": ("normal", "rectangular")},
        operator=True,
    ),
    "manual_stand": DriverSpec(
        "drivers.manual",
        "ManualStand",
        {"psi_resolution_arcmin": float, "tilt_resolution_arcmin": float},
        operator=True,
    ),
    "manual_quadrant": DriverSpec("drivers.manual", "ManualQuadrant", {"accuracy_arcsec": float}, operator=True),
    "manual_dividing_head": DriverSpec(
        "drivers.manual", "ManualDividingHead", {"accuracy_arcsec": float}, operator=True
    ),
    "manual_conditions": DriverSpec("drivers.manual", "ManualConditions", {}, operator=True),
    "manual_trims": DriverSpec("drivers.manual", "ManualTrims", {}, operator=True),
    "sim_stand": DriverSpec(
        "drivers.sim.control",
        "SimStand",
        {**_SIM_CONTROL, "psi_resolution_arcmin": float, "tilt_resolution_arcmin": float, "seed": int},
        operator=True,
    ),
    "sim_dividing_head": DriverSpec(
        "drivers.sim.control", "SimDividingHead", {**_SIM_CONTROL, "accuracy_arcsec": float}, operator=True
    ),
    "sim_conditions": DriverSpec("drivers.sim.control", "SimConditions", _SIM_CONTROL, operator=True),
    "sim_trims": DriverSpec("drivers.sim.control", "SimTrims", _SIM_CONTROL, operator=True),
}


ACCURACY_FIELDS = {name: f"{name}_u_deg" for name in ("gyrocompass", "quadrant", "dividing_head")}
"""The hand-read instruments whose station entry may state an ``accuracy_arcsec``, and the field of
``$accuracy`` (a procedure's reference) that gives the standard uncertainty of their reading."""


def budget_inputs(station: Station | None) -> StationInputs:
    """The type-B figures of the budgets (`app.maths.error_budgets`) the station file states, with
    the method's defaults where it states none: the gyrocompass's accuracy and how its certificate
    states it, the stand's vernier resolutions, the dividing head's accuracy."""
    gyro = stand = head = None
    if station is not None:
        gyro = station.instruments.get("gyrocompass")
        stand = station.instruments.get("stand")
        head = station.instruments.get("dividing_head")
    accuracy = gyro.options.get("accuracy_arcsec") if gyro is not None else None
    psi = stand.options.get("psi_resolution_arcmin") if stand is not None else None
    tilt = stand.options.get("tilt_resolution_arcmin") if stand is not None else None
    distribution = gyro.options.get("accuracy_distribution") if gyro is not None else None
    horizontal = head.options.get("accuracy_arcsec") if head is not None else None
    return StationInputs(
        None if accuracy is None else float(accuracy),
        STAND_VERNIER_ARCMIN["psi"] if psi is None else float(psi),
        STAND_VERNIER_ARCMIN["theta"] if tilt is None else float(tilt),
        gyro_distribution="normal" if distribution == "normal" else "rectangular",
        horizontal_arcsec=None if horizontal is None else float(horizontal),
    )


def accuracy_u_deg(station: Station) -> dict[str, float]:
    """``$accuracy``: the standard uncertainty of each hand-read instrument's reading, in degrees, from
    the accuracy its station entry states — a limit of error (rectangular, u = a/√3) unless its
    ``accuracy_distribution`` says it is a standard deviation (normal, u = a). An instrument whose
    entry states none is absent: a check that needs it finds its U not known."""
    found = {}
    for name, field_name in ACCURACY_FIELDS.items():
        config = station.instruments.get(name)
        accuracy = config.options.get("accuracy_arcsec") if config is not None else None
        if config is None or accuracy is None:
            continue
        normal = config.options.get("accuracy_distribution", "rectangular") == "normal"
        found[field_name] = float(accuracy) / 3600.0 / (1.0 if normal else math.sqrt(3.0))
    return found


@dataclass(frozen=True)
class Site:
    name: str
    latitude_deg: float
    height_m: float
    gravity_model: str
    g_ms2: float
    lang: str
    drift_limits: Mapping[str, float] = field(default_factory=dict)
    calibration_validity_days: float | None = None
    """How old the device's stage-1 calibration may be for a run that takes it (app.calibration_chain);
    None: no limit of age."""
    latitude_half_width_deg: float | None = None
    """φ0 is known within ± this (a rectangular half-width for the budgets of Ψ): the site's
    ``latitude_half_width_deg``, else half a unit of the last digit ``latitude_deg`` is written to
    (GUM F.2.2.1: 55.75 is known to ±0.005°); None for a site not read from a file."""


@dataclass(frozen=True)
class InstrumentConfig:
    name: str
    driver: str
    options: Mapping[str, Any]
    serial: str
    calibration_due: dt.date | None
    where: Where

    @property
    def connection(self) -> str:
        """Where the instrument is connected, as its driver names it in errors."""
        options, connection = self.options, DRIVERS[self.driver].connection
        unit = f" unit {options['unit']}" if "unit" in options else ""
        if connection == "scpi":
            if "resource" in options:
                return str(options["resource"])
            if "host" in options:
                return f"{options['host']}:{options.get('port', 5025)}"
            return str(options.get("port", ""))
        if "host" in options:
            return f"{options['host']}:{options.get('port', 502)}{unit}"
        if connection == "modbus":
            line = f"{options.get('baudrate', 19200)} Bd 8{options.get('parity', 'E')}{options.get('stopbits', 1)}"
            return f"{options.get('port', '')} at {line}{unit}"
        return "operator"


@dataclass(frozen=True)
class SigningFiles:
    """The laboratory's signing key and certificate (`signing:` in the station file), for the protocols
    (app.reports.signing); paths relative to the station file's folder are taken from there."""

    key: Path
    certificate: Path
    passphrase_env: str | None
    """The environment variable that holds the key's passphrase, if the key is encrypted."""
    where: Where


@dataclass(frozen=True)
class Station:
    source: str
    text: str
    site: Site
    instruments: Mapping[str, InstrumentConfig]
    signing: SigningFiles | None = None
    station_id: str | None = None
    """The bench's name in a laboratory (``station_id:``, or ``--station-id``): recorded with every run."""
    decision_rule: str | None = None
    """The laboratory's decision rule for checks whose procedure chooses none (`app.procedures.decision`)."""


STATION_ID = re.compile(r"^[^\W_][\w.\-]{0,63}$")


def check_station_id(name: str, where: str) -> str:
    if not STATION_ID.match(name):
        raise NpoError(
            f"{where}: station id {name!r}: use 1 to 64 letters, digits, '.', '_' or '-', a letter or digit first"
        )
    return name


def named(station: Station, station_id: str | None) -> Station:
    """The station with the name ``--station-id`` gives it; the file's own name stands, and another refused."""
    if station_id is None:
        return station
    check_station_id(station_id, "--station-id")
    if station.station_id is not None and station.station_id != station_id:
        raise NpoError(
            f"{station.source}: the station file names its station {station.station_id!r}; "
            f"--station-id {station_id} would rename it (leave --station-id out)"
        )
    return dataclasses.replace(station, station_id=station_id)


def _scalar(node: yaml.Node) -> Any:
    """A node's value; a scalar YAML cannot construct (a date such as 2027-13-01) as its text."""
    try:
        return scalar(node)
    except ValueError:
        return node.value if isinstance(node, yaml.ScalarNode) else None


def _number(node: yaml.Node, reader: f.Reader, what: str) -> float | None:
    value = _scalar(node) if isinstance(node, yaml.ScalarNode) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        reader.bad(node, f"{what} must be a number, found {kind_name(node)}")
        return None
    return float(value)


def _site(node: yaml.Node, reader: f.Reader) -> Site | None:
    if not isinstance(node, yaml.MappingNode):
        reader.bad(node, f"'site' must be a mapping, found {kind_name(node)}")
        return None
    raw = dict(items(node, reader.source, reader.problems))
    allowed = {
        "name",
        "latitude_deg",
        "latitude_half_width_deg",
        "height_m",
        "gravity",
        "lang",
        "drift_limits",
        "calibration_validity_days",
    }
    for key, value in raw.items():
        if key not in allowed:
            reader.bad(value, f"unknown site key '{key}'; allowed: {', '.join(sorted(allowed))}")
    if "latitude_deg" not in raw:
        reader.bad(node, "the site lacks 'latitude_deg'")
        return None
    latitude = _number(raw["latitude_deg"], reader, "latitude_deg")
    if latitude is not None and abs(latitude) > 90:
        reader.bad(raw["latitude_deg"], f"latitude {latitude}° is outside ±90°")
        latitude = None
    height = _number(raw["height_m"], reader, "height_m") if "height_m" in raw else 0.0
    gravity = _scalar(raw["gravity"]) if "gravity" in raw and isinstance(raw["gravity"], yaml.ScalarNode) else "seed"
    lang = _scalar(raw["lang"]) if "lang" in raw and isinstance(raw["lang"], yaml.ScalarNode) else DEFAULT_LANG
    if lang not in ("ru", "en"):
        reader.bad(raw["lang"], f"lang is ru or en, not {lang!r}")
    name = _scalar(raw["name"]) if "name" in raw and isinstance(raw["name"], yaml.ScalarNode) else "laboratory"
    drift = {}
    if "drift_limits" in raw:
        limits = f.mapping_of(f.number)(reader, raw["drift_limits"])
        drift = limits if isinstance(limits, dict) else {}
    validity = None
    if "calibration_validity_days" in raw:
        validity = _number(raw["calibration_validity_days"], reader, "calibration_validity_days")
        if validity is not None and not validity > 0:
            reader.bad(
                raw["calibration_validity_days"], f"calibration_validity_days must be positive, not {validity:g}"
            )
            validity = None
    half_width = _written_half_width(raw["latitude_deg"])
    if "latitude_half_width_deg" in raw:
        half_width = _number(raw["latitude_half_width_deg"], reader, "latitude_half_width_deg")
        if half_width is not None and not half_width >= 0:
            reader.bad(raw["latitude_half_width_deg"], f"latitude_half_width_deg must be ≥ 0, not {half_width:g}")
            half_width = None
    if latitude is None or height is None:
        return None
    if isinstance(gravity, (int, float)) and not isinstance(gravity, bool):
        if not 9.7 < gravity < 9.9:
            reader.bad(raw["gravity"], f"g = {gravity} m/s² is not a value of gravity on the Earth's surface")
            return None
        model, g = "given", float(gravity)
    elif gravity in earth.GRAVITY_MODELS:
        model, g = gravity, earth.gravity_ms2(latitude, height, gravity)
    else:
        reader.bad(raw.get("gravity", node), f"gravity is seed, wgs84 or a value in m/s², not {gravity!r}")
        return None
    return Site(str(name), latitude, height, model, g, lang, drift, validity, half_width)


def _written_half_width(node: yaml.Node) -> float | None:
    """Half a unit of the last digit of a number as the file writes it: 55.75 → 0.005, 56 → 0.5."""
    text = node.value.strip().lower() if isinstance(node, yaml.ScalarNode) else ""
    match = re.fullmatch(r"[+-]?\d+(?:\.(\d*))?", text)
    if match is None:
        return None
    return 0.5 * 10.0 ** -len(match.group(1) or "")


def _option(node: yaml.Node, kind: type | tuple[type, ...], reader: f.Reader, what: str) -> Any:
    value = _scalar(node) if isinstance(node, yaml.ScalarNode) else None
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
        value = None
    if not isinstance(value, kind):
        names = " or ".join(k.__name__ for k in kind) if isinstance(kind, tuple) else kind.__name__
        return reader.bad(node, f"{what} must be {names}, found {kind_name(node)}")
    return value


def _check_connection(
    name: str, driver: str, spec: DriverSpec, node: yaml.Node, raw: dict[str, yaml.Node], reader: f.Reader
) -> None:
    """The connection options make one connection: TCP/LAN (``host``, a numeric ``port``), a serial
    line (a text ``port`` with its settings) or, for a voltmeter, a VISA ``resource``."""
    what = f"the instrument '{name}' ({driver})"
    port = _scalar(raw["port"]) if isinstance(raw.get("port"), yaml.ScalarNode) else None
    serial_given = [key for key in SERIAL_SETTINGS if key in raw]
    if spec.connection == "scpi" and "resource" in raw:
        for key in ("host", "port"):
            if key in raw:
                reader.bad(raw[key], f"{what}: a VISA resource names the whole connection; '{key}' goes with it")
        resource = _scalar(raw["resource"])
        if serial_given and not (isinstance(resource, str) and resource.upper().startswith("ASRL")):
            reader.bad(raw[serial_given[0]], f"{what}: '{serial_given[0]}' is for a serial (ASRL) VISA resource")
    elif "host" in raw:
        if "port" in raw and (isinstance(port, bool) or not isinstance(port, int)):
            reader.bad(raw["port"], f"{what}: with 'host', 'port' is the TCP port (a number), not {port!r}")
        for key in serial_given:
            reader.bad(raw[key], f"{what}: '{key}' is a setting of a serial line; with 'host' the link is TCP")
    elif "port" not in raw:
        visa = ", or a VISA 'resource'" if spec.connection == "scpi" else ""
        reader.bad(node, f"{what} needs 'host' (TCP) or 'port' (the serial device, e.g. /dev/ttyUSB0){visa}")
    elif not isinstance(port, str):
        reader.bad(
            raw["port"],
            f"{what}: 'port' {port!r} without 'host': give 'host' for TCP, or the serial device as 'port'",
        )
    if "parity" in raw and _scalar(raw["parity"]) not in ("N", "E", "O"):
        reader.bad(raw["parity"], f"{what}: parity is N, E or O, not {_scalar(raw['parity'])!r}")
    if "stopbits" in raw and _scalar(raw["stopbits"]) not in (1, 2):
        reader.bad(raw["stopbits"], f"{what}: stopbits is 1 or 2, not {_scalar(raw['stopbits'])!r}")


def _instrument(name: str, node: yaml.Node, reader: f.Reader) -> InstrumentConfig | None:
    if not isinstance(node, yaml.MappingNode):
        reader.bad(node, f"the instrument '{name}' must be a mapping with a driver, found {kind_name(node)}")
        return None
    raw = dict(items(node, reader.source, reader.problems))
    driver = _scalar(raw["driver"]) if "driver" in raw and isinstance(raw["driver"], yaml.ScalarNode) else None
    if driver not in DRIVERS:
        reader.bad(
            raw.get("driver", node),
            f"the instrument '{name}' has an unknown driver {driver!r}; the drivers are {', '.join(DRIVERS)}",
        )
        return None
    spec = DRIVERS[driver]
    options: dict[str, Any] = {}
    for key, value_node in raw.items():
        if key in COMMON:
            continue
        if key not in spec.options:
            hint = f" (it is now written '{RENAMED[key]}')" if RENAMED.get(key) in spec.options else ""
            reader.bad(
                value_node,
                f"the driver {driver} has no option '{key}'{hint}; it takes "
                f"{', '.join(sorted(set(spec.options) | COMMON))}",
            )
            continue
        options[key] = _option(value_node, spec.options[key], reader, f"{name}.{key}")
        allowed = spec.choices.get(key)
        if allowed is not None and isinstance(options[key], str) and options[key] not in allowed:
            reader.bad(value_node, f"{name}.{key} is {' or '.join(allowed)}, not {options[key]!r}")
    if spec.connection:
        _check_connection(name, driver, spec, node, raw, reader)
    due = None
    if "calibration_due" in raw:
        due_value = _scalar(raw["calibration_due"])
        if isinstance(due_value, dt.date):
            due = due_value
        else:
            try:
                due = dt.date.fromisoformat(str(due_value))
            except ValueError:
                reader.bad(
                    raw["calibration_due"], f"calibration_due must be a date such as 2027-03-31, not {due_value!r}"
                )
    serial = str(_scalar(raw["serial"])) if "serial" in raw and isinstance(raw["serial"], yaml.ScalarNode) else ""
    return InstrumentConfig(name, driver, options, serial, due, where(node, reader.source))


_ENV_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _signing(node: yaml.Node, reader: f.Reader) -> SigningFiles | None:
    if not isinstance(node, yaml.MappingNode):
        reader.bad(node, f"'signing' must be a mapping with key and certificate, found {kind_name(node)}")
        return None
    raw = dict(items(node, reader.source, reader.problems))
    allowed = ("key", "certificate", "passphrase_env")
    for key, value in raw.items():
        if key not in allowed:
            reader.bad(value, f"unknown signing key '{key}'; allowed: {', '.join(allowed)}")
    for key in ("key", "certificate"):
        if key not in raw:
            reader.bad(node, f"the signing section lacks '{key}' (a file path)")
    paths = {key: f.string(reader, raw[key]) for key in ("key", "certificate") if key in raw}
    passphrase_env = f.string(reader, raw["passphrase_env"]) if "passphrase_env" in raw else None
    if isinstance(passphrase_env, str) and not _ENV_NAME.fullmatch(passphrase_env):
        reader.bad(raw["passphrase_env"], f"passphrase_env names an environment variable, not {passphrase_env!r}")
    if len(paths) != 2 or not all(isinstance(value, str) for value in paths.values()):
        return None
    folder = Path(reader.source).parent
    return SigningFiles(
        folder / paths["key"],
        folder / paths["certificate"],
        passphrase_env if isinstance(passphrase_env, str) else None,
        where(node, reader.source),
    )


def parse_station(text: str, source: str) -> Station:
    problems = Problems()
    reader = f.Reader(source, problems)
    root, raw = mapping_document(text, source, "a station file", problems)
    for key, node in raw.items():
        if key not in ("station_id", "site", "instruments", "signing", "decision_rule"):
            reader.bad(
                node,
                f"unknown key '{key}'; a station file has 'station_id', 'site', 'instruments', 'signing' "
                "and 'decision_rule'",
            )
    station_id = None
    if "station_id" in raw:
        value = _scalar(raw["station_id"]) if isinstance(raw["station_id"], yaml.ScalarNode) else None
        if not isinstance(value, str) or not STATION_ID.match(value):
            reader.bad(
                raw["station_id"], "station_id: 1 to 64 letters, digits, '.', '_' or '-', a letter or digit first"
            )
        else:
            station_id = value
    site = _site(raw["site"], reader) if "site" in raw else reader.bad(root, "the station file lacks 'site'")
    instruments: dict[str, InstrumentConfig] = {}
    if "instruments" not in raw:
        reader.bad(root, "the station file lacks 'instruments'")
    elif not isinstance(raw["instruments"], yaml.MappingNode):
        reader.bad(raw["instruments"], "'instruments' must be a mapping of instrument names")
    else:
        for name, node in items(raw["instruments"], source, problems):
            if name not in INSTRUMENTS:
                reader.bad(node, f"unknown instrument name '{name}'; the names are {', '.join(INSTRUMENTS)}")
                continue
            config = _instrument(name, node, reader)
            if config is not None:
                instruments[name] = config
    signing = _signing(raw["signing"], reader) if "signing" in raw else None
    rule = decision.rule(reader, raw["decision_rule"]) if "decision_rule" in raw else None
    problems.raise_if_any()
    assert isinstance(site, Site)
    return Station(source, text, site, instruments, signing, station_id, rule if isinstance(rule, str) else None)


def load_station(path: str | Path) -> Station:
    path = Path(path)
    return parse_station(read_text(path, "station file"), str(path))


def open_instrument(config: InstrumentConfig, operator: Operator, lang: str) -> Instrument:
    """The instrument's driver, open; refused (closed again) if it cannot fill the instrument's role
    (`drivers.protocols.ROLES`): a platform must turn, a voltmeter read."""
    spec = DRIVERS[config.driver]
    cls = getattr(importlib.import_module(spec.module), spec.cls)
    kwargs = {spec.renames.get(key, key): value for key, value in config.options.items()}
    if spec.operator:
        driver = cls(config.name, operator, serial=config.serial or None, lang=lang, **kwargs)
    else:
        driver = cls(config.name, **kwargs)
    missing = lacks(driver, ROLES[config.name]) if config.name in ROLES else []
    if missing or not isinstance(driver, Instrument):
        driver.close()
        raise ProcedureError(
            [
                (
                    config.where,
                    f"the driver {config.driver} cannot serve as {config.name}: "
                    f"it has no {', '.join(missing or lacks(driver, Instrument))}",
                )
            ]
        )
    return driver


class Instruments(dict[str, Instrument]):
    """The open drivers of a station, by name; closing closes them all, whatever fails."""

    def close(self) -> list[str]:
        problems = []
        for name, driver in self.items():
            try:
                driver.close()
            except (DriverError, OSError) as error:
                problems.append(f"{name}: {error}")
        return problems


def open_instruments(
    station: Station, names: list[str] | tuple[str, ...], operator: Operator, lang: str
) -> Instruments:
    """Open the instruments a procedure needs; on any failure the ones already open are closed."""
    opened = Instruments()
    missing = [name for name in names if name not in station.instruments]
    if missing:
        raise ProcedureError(
            [
                (
                    Where(station.source, 1, 1),
                    f"the station has no instrument {', '.join(missing)}, which the procedure needs",
                )
            ]
        )
    try:
        for name in names:
            opened[name] = open_instrument(station.instruments[name], operator, lang)
    except BaseException:
        opened.close()
        raise
    return opened
