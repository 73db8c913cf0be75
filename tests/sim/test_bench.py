"""The simulated bench as the executive sees it: its station file, every instrument opened from it
over real sockets, a series on the platform, and `npo sim`'s serve loop."""

from __future__ import annotations

import argparse
import io
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.cli import sim as sim_cli
from app.errors import NpoError
from app.maths.eps_n import Event, eps_n_from_events
from app.station import load_station, open_instruments
from drivers.errors import DriverError
from drivers.modbus_platform import ModbusPlatform
from drivers.protocols import ComparatorEvent
from drivers.scpi_dmm import ScpiDmm
from drivers.sim.bench import DEFAULT_REQUEST_STEP_S, SimulatedBench, default_model
from drivers.sim.control import SimControl
from drivers.sim.sensors import KNOBS
from drivers.vocabulary import INSTRUMENTS


@pytest.fixture(scope="module")
def bench() -> Iterator[SimulatedBench]:
    with SimulatedBench(seed=4) as running:
        yield running


def test_station_file_loads_and_every_instrument_answers(bench: SimulatedBench, tmp_path: Path) -> None:
    path = bench.write_station(tmp_path / "sim-station.yaml")
    station = load_station(path)
    assert station.site.name == "Simulator"
    assert station.site.latitude_deg == bench.model.latitude_deg
    assert station.site.g_ms2 == pytest.approx(bench.model.gravity_ms2, rel=1e-9)
    assert set(station.instruments) == set(INSTRUMENTS)
    assert all(
        config.serial.startswith("SIM-") and config.calibration_due is not None
        for config in station.instruments.values()
    )
    operator = bench.simulated_operator()
    instruments = open_instruments(station, list(INSTRUMENTS), operator, station.site.lang)
    try:
        identities = {name: driver.identity() for name, driver in instruments.items()}
    finally:
        assert instruments.close() == []
    assert identities["voltmeter_x"].endswith("SIM-DMM-X,1.0")
    assert identities["platform"] == "NPO-SIM platform drive v1"
    assert identities["sa1"] == "NPO-SIM SA1 relay module v1"
    assert identities["stand"] == "simulator: KPA-5 stand, s/n SIM-KPA5"
    assert identities["gyrocompass"] == "manual: 1Г17 gyrocompass, s/n SIM-1G17"
    assert all(identities[name].startswith("simulator: ") for name in ("dividing_head", "dus_conditions", "trims"))


def test_the_station_file_is_replaced_whole_never_rewritten_in_place(bench: SimulatedBench, tmp_path: Path) -> None:
    """A reader that found the file (as `app.simulator` polls for it) never sees it empty or half
    written: the text arrives by a rename onto the name, so the file the reader opened is another
    one, whole, and never truncated under it."""
    path = bench.write_station(tmp_path / "sim-station.yaml")
    first = path.read_text(encoding="utf-8")
    with path.open(encoding="utf-8") as reader:
        bench.write_station(path)
        assert os.fstat(reader.fileno()).st_ino != path.stat().st_ino, "rewritten in place"
        assert reader.read() == first
    assert path.read_text(encoding="utf-8") == first
    assert [p.name for p in tmp_path.iterdir()] == ["sim-station.yaml"], "no partial file is left behind"


def test_voltmeters_follow_sa1(bench: SimulatedBench, tmp_path: Path) -> None:
    station = load_station(bench.write_station(tmp_path / "station.yaml"))
    instruments = open_instruments(
        station, ["voltmeter_x", "voltmeter_y", "sa1", "dividing_head"], bench.simulated_operator(), "en"
    )
    try:
        instruments["dividing_head"].mount("accel_x", "up")
        instruments["sa1"].set_position("a")
        accel = bench.model.accel_volts_clean()
        x, y = (
            sum(v) / 5 for v in (instruments["voltmeter_x"].read_volts(5), instruments["voltmeter_y"].read_volts(5))
        )
        assert x == pytest.approx(accel[0], abs=0.001) and x > 4.5  # a_X = +g at 0.5 V/(m/s²)
        assert y == pytest.approx(accel[1], abs=0.001)
        instruments["sa1"].set_position("omega")
        dus = bench.model.dus_volts_clean("x"), bench.model.dus_volts_clean("y")
        x, y = (
            sum(v) / 5 for v in (instruments["voltmeter_x"].read_volts(5), instruments["voltmeter_y"].read_volts(5))
        )
        assert x == pytest.approx(dus[0], abs=0.003) and abs(x) < 1.0
        assert y == pytest.approx(dus[1], abs=0.003)
    finally:
        instruments["sa1"].set_position("a")
        assert instruments.close() == []


def one_series(bench: SimulatedBench) -> list[ComparatorEvent]:
    """A series of one turn each way at 6 °/s with the device at Ψ 123°, Θ 5°, Φ −7°: its trips."""
    with SimControl(port=bench.modbus_port) as control:
        control.set_attitude(123.0, 5.0, -7.0)
    platform = ModbusPlatform(host=bench.host, port=bench.modbus_port, unit=1, settle_s=0.05)
    try:
        return platform.run_series(1.0, 6.0)
    finally:
        platform.close()


def test_a_series_on_the_bench(bench: SimulatedBench) -> None:
    events = one_series(bench)
    assert {(e.direction, e.slope) for e in events} == {("fwd", "up"), ("fwd", "down"), ("rev", "up"), ("rev", "down")}
    result = eps_n_from_events(Event(e.direction, e.slope, e.angle_deg) for e in events)
    error = (result.eps_n_deg - bench.model.eps_n_deg() + 180) % 360 - 180
    assert abs(error) < 0.2  # 1 mV of noise on a 0.8 V harmonic, one pair each way


def test_on_the_stepped_clock_time_moves_by_a_step_at_each_request_to_the_bench() -> None:
    with SimulatedBench(seed=3, request_step_s=10.0) as bench:
        model = bench.model
        assert model.time_scale is None and bench.clock == "stepped clock, 10 s a request"
        platform = ModbusPlatform(host=bench.host, port=bench.modbus_port, unit=1)
        try:
            start_s = model.t_s
            platform.angle_deg()
            assert model.t_s == start_s + 10.0, "one Modbus request, one step"
            time.sleep(0.05)
            with SimControl(port=bench.modbus_port) as control:
                assert control.truth().t_s == start_s + 10.0, "it stands still between requests"
            assert model.t_s == start_s + 10.0, "sim-control's requests take no time"
            host, port = bench.voltmeter_url("y").removeprefix("socket://").split(":")
            with socket.create_connection((host, int(port)), timeout=2.0) as voltmeter:
                voltmeter.sendall(b"*IDN?\n")
                assert voltmeter.makefile("rb").readline().startswith(b"NPO-BENCH,")
            assert model.t_s == start_s + 20.0, "a line to a voltmeter is a request too"
        finally:
            platform.close()


def stepped_series(seed: int) -> tuple[list[tuple[str, str, float]], float]:
    """A series of one turn each way on a fresh bench on the stepped clock: its trips, and the true εN."""
    with SimulatedBench(seed=seed, request_step_s=50.0) as bench:
        events = one_series(bench)
        return [(e.direction, e.slope, e.angle_deg) for e in events], bench.model.eps_n_deg()


def test_on_the_stepped_clock_a_seed_repeats_its_series_trip_for_trip() -> None:
    trips, true_eps_n_deg = stepped_series(5)
    assert {(direction, slope) for direction, slope, _ in trips} == {
        ("fwd", "up"),
        ("fwd", "down"),
        ("rev", "up"),
        ("rev", "down"),
    }
    result = eps_n_from_events(Event(*trip) for trip in trips)
    assert abs((result.eps_n_deg - true_eps_n_deg + 180) % 360 - 180) < 0.2
    assert stepped_series(5) == (trips, true_eps_n_deg)
    assert stepped_series(6)[0] != trips, "another seed, other noise"


def test_the_stepped_clock_is_the_default_takes_a_positive_step_and_gives_way_to_a_time_scale() -> None:
    for step_s in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="step"):
            SimulatedBench(request_step_s=step_s)
    assert SimulatedBench().clock == f"stepped clock, {DEFAULT_REQUEST_STEP_S:g} s a request"
    assert SimulatedBench(time_scale=500.0).clock == "time scale 500×"
    assert SimulatedBench(model=default_model(time_scale=1000.0)).clock == "time scale 1000×"
    frozen = SimulatedBench(request_step_s=None)  # time stands still: unit tests move the model
    assert frozen.model.time_scale is None and frozen.request_step_s is None


def test_defects_give_stage_1_work_and_trimmed_starts_at_target() -> None:
    raw = SimulatedBench(seed=1, time_scale=None)
    assert all(abs(raw.model.knob_target(name)) > 2.0 for name in KNOBS)  # every resistor needs turns
    trimmed = SimulatedBench(seed=1, time_scale=None, trimmed=True)
    assert all(trimmed.model.knob(name) == trimmed.model.knob_target(name) for name in KNOBS)
    assert trimmed.model.accel_volts_clean()[0] == pytest.approx(0.0, abs=1e-12)


def test_pty_voltmeters() -> None:
    with SimulatedBench(seed=2, voltmeters="pty") as bench:
        url = bench.voltmeter_url("y")
        assert url.startswith("/dev/")
        with ScpiDmm("voltmeter_y", url, timeout_s=1.0) as dmm:
            assert dmm.read_volts(1)[0] == pytest.approx(bench.model.accel_volts_clean()[1], abs=0.002)


def test_stop_stops_everything() -> None:
    bench = SimulatedBench(seed=2).start()
    port, url = bench.modbus_port, bench.voltmeter_url("x")
    control = bench.control(timeout_s=0.2)
    assert control.identity() == "NPO-SIM control unit v1"
    bench.stop()
    with pytest.raises(DriverError):
        SimControl(port=port, timeout_s=0.2).identity()
    host, tcp_port = url.removeprefix("socket://").split(":")
    with pytest.raises(OSError):
        socket.create_connection((host, int(tcp_port)), timeout=0.5).close()
    bench.stop()  # twice is harmless


# ------------------------------------------------------------------ npo sim
def sim_args(tmp_path: Path, **overrides: object) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    sim_cli.register(parser.add_subparsers())
    args = parser.parse_args(
        ["sim", "--station-out", str(tmp_path / "station.yaml"), "--port", "0", "--seed", "9", "--time-scale", "500"]
    )
    for key, value in overrides.items():
        setattr(args, key, value)
    return args


def test_serve_writes_the_station_and_stops_on_the_event(tmp_path: Path) -> None:
    args = sim_args(tmp_path)
    stop = threading.Event()
    running: list[SimulatedBench] = []
    out = _Lines()
    result: list[int] = []
    thread = threading.Thread(target=lambda: result.append(sim_cli.serve(args, stop, out, running.append)))
    thread.start()
    try:
        assert out.wait_for("Ctrl-C")
        station = load_station(args.station_out)
        platform = station.instruments["platform"].options
        with SimControl(port=platform["port"]) as control:
            assert control.truth().seed == 9
        assert running[0].model.time_scale == 500.0
        assert f"{platform['host']}:{platform['port']} unit 9" in out.text()
    finally:
        stop.set()
        thread.join(timeout=10)
    assert result == [0] and "simulator stopped" in out.text()
    with pytest.raises(DriverError):
        SimControl(port=platform["port"], timeout_s=0.2).identity()


def test_npo_sim_rtu_puts_the_platform_and_sa1_on_a_pty(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli.main import main

    args = sim_args(tmp_path, rtu=True, voltmeters="visa")
    stop = threading.Event()
    out = _Lines()
    thread = threading.Thread(target=lambda: sim_cli.serve(args, stop, out))
    thread.start()
    try:
        assert out.wait_for("Ctrl-C")
        station = load_station(args.station_out)
        platform, sa1 = station.instruments["platform"].options, station.instruments["sa1"].options
        assert platform["port"] == sa1["port"] and str(platform["port"]).startswith("/dev/")
        assert (platform["baudrate"], platform["parity"], platform["stopbits"]) == (19200, "N", 2)
        assert "host" not in platform and station.instruments["stand"].options["host"] == "127.0.0.1"
        assert str(station.instruments["voltmeter_x"].options["resource"]).endswith("::SOCKET")
        assert f"{platform['port']} unit 1" in out.text()
        assert main(["instruments", "check", "--station", args.station_out]) == 0
        assert "all 10 instruments answer" in capsys.readouterr().out
    finally:
        stop.set()
        thread.join(timeout=10)


def test_cli_defaults_are_the_bench_defaults(tmp_path: Path) -> None:
    from drivers.sim import bench

    assert sim_cli.DEFAULT_TIME_SCALE == bench.DEFAULT_TIME_SCALE
    assert sim_cli.DEFAULT_REQUEST_STEP_S == bench.DEFAULT_REQUEST_STEP_S
    assert sim_cli.DEFAULT_LATITUDE_DEG == bench.DEFAULT_LATITUDE_DEG
    parser = argparse.ArgumentParser()
    sim_cli.register(parser.add_subparsers())
    args = parser.parse_args(["sim", "--station-out", "s.yaml"])
    assert (args.port, args.seed, args.voltmeters, args.trimmed) == (sim_cli.DEFAULT_PORT, 1, "lan", False)
    assert (args.step, args.time_scale) == (None, None), "the stepped clock by default"
    with pytest.raises(SystemExit):
        parser.parse_args(["sim", "--station-out", "s.yaml", "--step", "5", "--time-scale", "100"])


def test_serve_errors_are_npo_errors(tmp_path: Path) -> None:
    stop = threading.Event()
    stop.set()
    with pytest.raises(NpoError, match="cannot write the station file"):
        sim_cli.serve(sim_args(tmp_path, station_out=str(tmp_path / "no" / "such" / "dir" / "s.yaml")), stop, _Lines())
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        with pytest.raises(NpoError, match=f"cannot start the simulator.*{port}"):
            sim_cli.serve(sim_args(tmp_path, port=port), stop, _Lines())
    with pytest.raises(NpoError, match="time-scale"):
        sim_cli.serve(sim_args(tmp_path, time_scale=0.0), stop, _Lines())
    with pytest.raises(NpoError, match="step"):
        sim_cli.serve(sim_args(tmp_path, time_scale=None, step=-5.0), stop, _Lines())
    with pytest.raises(NpoError, match="latitude"):
        sim_cli.serve(sim_args(tmp_path, latitude=95.0), stop, _Lines())


class _Lines(io.StringIO):
    """A text stream the serve thread writes to and the test waits on."""

    def __init__(self) -> None:
        super().__init__()
        self._parts: list[str] = []
        self._changed = threading.Condition()

    def write(self, text: str) -> int:
        with self._changed:
            self._parts.append(text)
            self._changed.notify_all()
        return len(text)

    def text(self) -> str:
        with self._changed:
            return "".join(self._parts)

    def wait_for(self, fragment: str, timeout_s: float = 10.0) -> bool:
        with self._changed:
            return self._changed.wait_for(lambda: fragment in "".join(self._parts), timeout=timeout_s)


def test_npo_sim_stops_cleanly_on_sigint_and_sigterm(tmp_path: Path) -> None:
    """The handler in a process of its own, stopped by a signal as Ctrl-C or a service manager would."""
    code = (
        "import argparse, sys\n"
        "from app.cli import sim\n"
        "parser = argparse.ArgumentParser()\n"
        "sim.register(parser.add_subparsers())\n"
        "args = parser.parse_args(['sim'] + sys.argv[1:])\n"
        "sys.exit(args.handler(args))\n"
    )
    root = Path(__file__).resolve().parents[2]
    for number, signum in enumerate((signal.SIGINT, signal.SIGTERM)):
        station = tmp_path / f"station-{number}.yaml"
        process = subprocess.Popen(
            [sys.executable, "-c", code, "--station-out", str(station), "--port", "0"],
            cwd=root,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            assert process.stdout is not None
            lines = []
            for line in process.stdout:
                lines.append(line)
                if line.startswith("Ctrl-C"):
                    break
            assert station.exists(), "".join(lines) + (process.stderr.read() if process.stderr else "")
            process.send_signal(signum)
            rest, errors = process.communicate(timeout=20)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        assert process.returncode == 0, errors
        assert "simulator stopped" in rest
