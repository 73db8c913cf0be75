"""`npo instruments check`, `npo measure`, `npo switch`, `npo series` against simulated instruments on
real transports (Modbus TCP, a pty, a TCP socket): the outputs, the JSON forms and the error paths."""

from __future__ import annotations

import json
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
from typing import Self

import pytest

from app.cli.main import main
from drivers.sim.bench import SimulatedBench
from drivers.sim.modbus_server import SimModbusServer
from drivers.sim.model import DeviceModel
from drivers.sim.scpi_server import PtyScpiServer
from drivers.sim.sensors import RateChannel

NPO = Path(sys.executable).with_name("npo")


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


class Bench:
    """A model with a ДУС offset, delay and comparator hysteresis; its Modbus server (platform unit 1,
    SA1 unit 2); two voltmeters on ptys. `station` writes the station file (a part may be replaced)."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp_path = tmp_path
        self.model = DeviceModel(
            time_scale=100.0, dus_y=RateChannel(zero_v=0.2), dus_delay_s=0.05, comparator_hysteresis_v=0.1
        )
        self.model.set_attitude_euler(30.0, 5.0, -3.0)
        self.modbus = SimModbusServer(self.model, port=0)
        self.vx = PtyScpiServer(lambda: self.model.voltmeter_volts("x"), idn="SIM,VX,1,1")
        self.vy = PtyScpiServer(lambda: self.model.voltmeter_volts("y"), idn="SIM,VY,2,1")

    def __enter__(self) -> Self:
        self.modbus.start()
        self.vx.start()
        self.vy.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.vx.stop()
        self.vy.stop()
        self.modbus.stop()

    def station(self, **replace: str) -> str:
        """Timeouts long enough for a loaded machine where the instrument answers (they cost nothing
        then); the tests of a silent instrument give their own, short ones."""
        parts = {
            "voltmeter_x": f"{{driver: scpi_dmm, port: {self.vx.url}, timeout_s: 2, serial: VX-1}}",
            "voltmeter_y": f"{{driver: scpi_dmm, port: {self.vy.url}, timeout_s: 2}}",
            "sa1": f"{{driver: modbus_relay, host: 127.0.0.1, port: {self.modbus.port}, unit: 2, timeout_s: 0.3}}",
            "platform": f"{{driver: modbus_platform, host: 127.0.0.1, port: {self.modbus.port}, unit: 1, "
            f"timeout_s: 0.3, poll_interval_s: 0.02, settle_s: 0.05, stall_timeout_s: 2}}",
            "gyrocompass": "{driver: manual_gyrocompass, mirror_offset_deg: 90, serial: '1Г17 №1'}",
            "stand": "{driver: manual_stand}",
        } | replace
        lines = [f"  {name}: {value}\n" for name, value in parts.items() if value]
        path = self.tmp_path / "station.yaml"
        path.write_text(
            "site: {name: Sim, latitude_deg: 55.75, lang: en}\ninstruments:\n" + "".join(lines), encoding="utf-8"
        )
        return str(path)


@pytest.fixture
def bench(tmp_path: Path) -> Iterator[Bench]:
    with Bench(tmp_path) as running:
        yield running


@pytest.fixture
def silent_pty() -> Iterator[str]:
    """A pty nobody answers on: a voltmeter that is connected but does not answer."""
    master, slave = os.openpty()
    yield os.ttyname(slave)
    os.close(master)
    os.close(slave)


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return status, out, err


def one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("npo: ")]
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------- instruments check
def test_check_lists_every_instrument_with_identity_and_reading(
    bench: Bench, capsys: pytest.CaptureFixture[str]
) -> None:
    bench.model.set_sa1("omega")
    status, out, err = run(capsys, "instruments", "check", "--station", bench.station())
    assert status == 0, err
    for name, identity in (
        ("voltmeter_x", "SIM,VX,1,1"),
        ("voltmeter_y", "SIM,VY,2,1"),
        ("sa1", "NPO-SIM SA1 relay module v1"),
        ("platform", "NPO-SIM platform drive v1"),
        ("gyrocompass", "manual: 1Г17 gyrocompass, s/n 1Г17 №1"),
        ("stand", "manual: KPA-5 stand"),
    ):
        assert f"ok   {name}" in out
        assert f"identity: {identity}" in out
    assert "SA1 at «ω»" in out
    assert "stopped" in out
    assert out.count("operated by hand (not asked here)") == 2
    assert "all 6 instruments answer" in out


def test_check_json(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "instruments", "check", "--station", bench.station(), "--json")
    assert status == 0
    results = {r["name"]: r for r in json.loads(out)}
    assert list(results) == ["voltmeter_x", "voltmeter_y", "sa1", "platform", "gyrocompass", "stand"]
    for r in results.values():
        assert {"name", "driver", "connection", "ok", "identity", "reading", "error"} <= set(r)
        assert r["ok"] is True and r["error"] is None
    x = results["voltmeter_x"]
    assert (x["driver"], x["connection"], x["serial"]) == ("scpi_dmm", bench.vx.url, "VX-1")
    assert x["reading"]["volts"] == pytest.approx(bench.model.voltmeter_volts("x"), abs=1e-6)
    assert results["sa1"]["reading"] == {"position": "a"}
    assert results["sa1"]["connection"] == f"127.0.0.1:{bench.modbus.port} unit 2"
    platform = results["platform"]["reading"]
    assert platform["angle_deg"] == pytest.approx(0.0, abs=1e-3)
    assert (platform["rotating"], platform["fault"], platform["events_waiting"]) == (False, False, 0)
    assert results["stand"]["reading"] == {"read_by": "operator"}
    assert results["stand"]["connection"] == "operator"


def test_check_names_each_instrument_that_failed(
    bench: Bench, silent_pty: str, capsys: pytest.CaptureFixture[str]
) -> None:
    station = bench.station(
        voltmeter_y=f"{{driver: scpi_dmm, port: {silent_pty}, timeout_s: 0.2}}",
        platform=f"{{driver: modbus_platform, host: 127.0.0.1, port: {closed_port()}, unit: 1, timeout_s: 0.2}}",
    )
    status, out, err = run(capsys, "instruments", "check", "--station", station, "--json")
    assert status == 1
    assert one_line_error(err) == "npo: 2 of 6 instruments failed: voltmeter_y, platform"
    results = {r["name"]: r for r in json.loads(out)}
    assert results["voltmeter_y"]["ok"] is False
    # the first reply the voltmeter owes follows *RST, which gets reset_s (1 s) on top of the timeout
    assert results["voltmeter_y"]["error"].startswith(f"voltmeter_y on {silent_pty}: no reply within 1.2 s")
    assert results["platform"]["ok"] is False and "cannot connect" in results["platform"]["error"]
    assert results["voltmeter_x"]["ok"] is True and results["sa1"]["ok"] is True


def test_check_flags_a_drive_in_fault(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    bench.model.set_platform_fault(True)
    status, out, err = run(capsys, "instruments", "check", "--station", bench.station())
    assert status == 1
    assert "FAIL platform" in out and "FAULT" in out
    assert one_line_error(err).endswith("failed: platform")


# ------------------------------------------------------------------------------ measure
def test_measure_json(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "measure", "voltmeter_x", "--station", bench.station(), "--samples", "7", "--json")
    assert status == 0
    result = json.loads(out)
    assert set(result) == {"name", "values", "mean", "std", "unit"}
    assert (result["name"], result["unit"], len(result["values"])) == ("voltmeter_x", "V", 7)
    assert result["mean"] == pytest.approx(sum(result["values"]) / 7)
    assert result["mean"] == pytest.approx(bench.model.voltmeter_volts("x"), abs=1e-6)
    assert result["std"] >= 0.0


def test_measure_text_and_one_sample(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "measure", "voltmeter_y", "--station", bench.station(), "--samples", "3")
    assert status == 0
    assert out.startswith("voltmeter_y: SIM,VY,2,1\n")
    assert "mean " in out and "over 3 readings, standard deviation" in out
    status, out, _ = run(capsys, "measure", "voltmeter_y", "--station", bench.station(), "--samples", "1", "--json")
    assert status == 0 and json.loads(out)["std"] is None


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("voltmeter_z", "the station has no instrument 'voltmeter_z'; it has voltmeter_x, voltmeter_y, sa1"),
        ("sa1", "'sa1' (modbus_relay) is a switch (SA1), not a voltmeter"),
        ("stand", "'stand' (manual_stand) is read by the operator, not a voltmeter"),
    ],
)
def test_measure_refuses_what_is_not_a_voltmeter_of_the_station(
    bench: Bench, capsys: pytest.CaptureFixture[str], name: str, words: str
) -> None:
    status, _, err = run(capsys, "measure", name, "--station", bench.station())
    assert status == 2
    line = one_line_error(err)
    assert line.startswith(f"npo: {bench.tmp_path / 'station.yaml'}") and words in line


def test_measure_a_voltmeter_that_does_not_answer(
    bench: Bench, silent_pty: str, capsys: pytest.CaptureFixture[str]
) -> None:
    station = bench.station(voltmeter_y=f"{{driver: scpi_dmm, port: {silent_pty}, timeout_s: 0.2, reset_s: 0}}")
    status, out, err = run(capsys, "measure", "voltmeter_y", "--station", station)
    assert status == 1 and out == ""
    assert one_line_error(err).startswith(f"npo: voltmeter_y on {silent_pty}: no reply within 0.2 s after sending")


def test_measure_a_voltmeter_that_stops_answering_mid_read(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    # configured and identified, then the reply to READ? is lost
    station = bench.station(voltmeter_x=f"{{driver: scpi_dmm, port: {bench.vx.url}, timeout_s: 1}}")
    original = bench.vx.instrument.handle

    def drop_reads(line: str) -> str | None:
        if line.strip().upper() == "READ?":
            bench.vx.drop_next_reply()
        return original(line)

    bench.vx.instrument.handle = drop_reads  # type: ignore[method-assign]
    status, _, err = run(capsys, "measure", "voltmeter_x", "--station", station)
    assert status == 1
    # the silence allowed is the timeout plus the integration time of 10 samples at 1 NPLC
    assert one_line_error(err) == f"npo: voltmeter_x on {bench.vx.url}: no reply within 1.2 s after sending 'READ?'"


@pytest.mark.parametrize(
    "argv",
    [
        ["instruments", "check"],
        ["measure", "voltmeter_x"],
        ["switch", "sa1", "a"],
        ["series", "--turns", "1", "--speed", "10"],
    ],
)
def test_no_station_file(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    missing = tmp_path / "nowhere.yaml"
    status, _, err = run(capsys, *argv, "--station", str(missing))
    assert status == 2
    assert one_line_error(err) == f"npo: {missing}:1:1: no such station file"


def test_a_bad_station_file_is_reported_with_its_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "station.yaml"
    path.write_text("site: {latitude_deg: 55}\ninstruments:\n  sa1: {driver: relay9000}\n", encoding="utf-8")
    status, _, err = run(capsys, "instruments", "check", "--station", str(path))
    assert status == 2
    assert one_line_error(err).startswith(f"npo: {path}:3:17: the instrument 'sa1' has an unknown driver")


@pytest.mark.parametrize("samples", ["0", "-3", "many"])
def test_measure_refuses_a_bad_sample_count(bench: Bench, capsys: pytest.CaptureFixture[str], samples: str) -> None:
    with pytest.raises(SystemExit) as caught:
        main(["measure", "voltmeter_x", "--station", bench.station(), "--samples", samples])
    assert caught.value.code == 2
    assert "--samples" in capsys.readouterr().err


# ------------------------------------------------------------------------------- switch
def test_switch_sets_and_reads_back(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    station = bench.station()
    status, out, _ = run(capsys, "switch", "sa1", "omega", "--station", station)
    assert status == 0 and out == "sa1 switched to «ω, the ДУС» (read back from the relay)\n"
    assert bench.model.sa1() == "omega"
    status, out, _ = run(capsys, "switch", "sa1", "a", "--station", station)
    assert status == 0 and bench.model.sa1() == "a"
    status, out, _ = run(capsys, "switch", "sa1", "--station", station, "--json")
    assert status == 0 and json.loads(out) == {"name": "sa1", "position": "a"}


def test_switch_a_stuck_relay(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    bench.modbus.relay_stuck = True
    status, _, err = run(capsys, "switch", "sa1", "omega", "--station", bench.station())
    assert status == 1
    assert one_line_error(err).startswith(f"npo: sa1 on 127.0.0.1:{bench.modbus.port} unit 2: coil 0 reads back 0")


def test_switch_refuses_a_voltmeter_and_a_bad_position(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "switch", "voltmeter_x", "a", "--station", bench.station())
    assert status == 2 and "is a voltmeter, not a switch" in one_line_error(err)
    with pytest.raises(SystemExit):
        main(["switch", "sa1", "b", "--station", bench.station()])
    assert "invalid choice: 'b'" in capsys.readouterr().err


# ------------------------------------------------------------------------------- series
def test_series_prints_the_events_as_calc_reads_them_and_eps_n(
    bench: Bench, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = run(capsys, "series", "--station", bench.station(), "--turns", "2", "--speed", "30")
    assert status == 0, err
    lines = out.splitlines()
    assert lines[0] == "direction,slope,angle_deg"
    assert len(lines) - 1 == 8  # two up/down pairs each way
    assert {line.split(",")[0] for line in lines[1:]} == {"fwd", "rev"}
    assert "series fwd:" in err and "series rev:" in err  # progress on stderr
    assert "εN = " in err and "from 2 pairs each way" in err
    events = tmp_path / "events.csv"
    events.write_text(out, encoding="utf-8")
    status, calc_out, _ = run(capsys, "calc", "eps-n", "--input", str(events), "--json")
    assert status == 0
    assert abs(angle_diff_deg(json.loads(calc_out)["eps_n_deg"], bench.model.eps_n_deg())) < 0.01
    assert not bench.model.platform_state().running


def test_series_json(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "series", "--station", bench.station(), "--turns", "2", "--speed", "30", "--json")
    assert status == 0
    result = json.loads(out)
    assert {"events", "eps_n_deg", "pairs_used", "std_deg", "u_deg"} <= set(result)
    assert len(result["events"]) == 8
    assert set(result["events"][0]) == {"direction", "slope", "angle_deg"}
    assert result["pairs_used"] == 2
    assert abs(angle_diff_deg(result["eps_n_deg"], bench.model.eps_n_deg())) < 0.01
    assert result["u_deg"] == pytest.approx(result["std_deg"] / math.sqrt(2))


@pytest.mark.parametrize("sampling", ["triggered", "clock"])
def test_series_sampled_reports_the_estimate_with_the_smaller_u(
    sampling: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """On the simulated bench (its sampling output wired to the voltmeters, SA1 at «ω»): the harmonic
    fit beside the comparator and their difference; on the triggers the fit finds εN within its u and
    the εN with the smaller u is reported, by the clock the comparator's always is."""
    with SimulatedBench(seed=21, time_scale=500.0) as simulated:
        simulated.model.set_sa1("omega")
        station = str(simulated.write_station(tmp_path / "sim.yaml"))
        arguments = ("series", "--station", station, "--turns", "2", "--speed", "6", "--sampling", sampling)
        status, out, err = run(capsys, *arguments, "--json")
        assert status == 0, err
        result = json.loads(out)
        truth = simulated.model.eps_n_deg()
        status, _, text = run(capsys, *arguments)
    assert result["sampling"] == sampling and result["sampling_problem"] is None
    harmonic, chosen = result["harmonic"], result["reported"]
    if sampling == "triggered":  # by the clock at 500× the readings' angles err by tenths of a degree
        assert abs(angle_diff_deg(harmonic["eps_n_deg"], truth)) < 5 * harmonic["u_deg"]
    smaller = "harmonic" if result["u_deg"] is None or harmonic["u_deg"] < result["u_deg"] else "comparator"
    assert chosen["estimator"] == (smaller if sampling == "triggered" else "comparator")
    assert chosen["difference_deg"] == pytest.approx(angle_diff_deg(harmonic["eps_n_deg"], result["eps_n_deg"]))
    if sampling == "triggered":
        assert result["sample_step_deg"] == pytest.approx(720 / 512) and harmonic["readings"] == 2 * (512 - 26)
    assert status == 0 and "harmonic fit: εN = " in text and "reported: εN = " in text


def test_series_sampled_on_triggers_that_never_come_keeps_the_comparator(
    bench: Bench, capsys: pytest.CaptureFixture[str]
) -> None:
    """This bench's voltmeters are not wired to the drive's sampling output: the voltmeter waits for its
    triggers, FETC? is not answered, and the series still gives the comparator's εN, saying why."""
    arguments = ("series", "--station", bench.station(), "--turns", "1", "--speed", "30", "--sampling", "triggered")
    status, out, err = run(capsys, *arguments, "--json")
    assert status == 0, err
    result = json.loads(out)
    assert result["harmonic"] is None and result["reported"]["estimator"] == "comparator"
    assert "the sampling voltmeter failed" in result["sampling_problem"] and "FETC?" in result["sampling_problem"]
    status, _, err = run(capsys, *arguments[:-2], "--sampling", "triggered", "--voltmeter", "sa1")
    assert status == 2 and "'sa1' (modbus_relay) is a switch (SA1), not a voltmeter" in err


def test_series_on_a_drive_that_faults_midway(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    def fault_once_a_trip_is_taken() -> None:
        """The fault comes once the driver has taken a trip (acknowledged it: the FIFO's first number
        moved on), not after a fixed sleep, which a loaded machine may stretch past the series."""
        deadline = time.monotonic() + 10
        while bench.model.platform_state().first_event_seq == 1 and time.monotonic() < deadline:
            time.sleep(0.005)
        bench.model.set_platform_fault(True)

    saboteur = threading.Thread(target=fault_once_a_trip_is_taken)
    saboteur.start()
    try:
        status, out, err = run(capsys, "series", "--station", bench.station(), "--turns", "30", "--speed", "30")
    finally:
        saboteur.join()
    assert status == 1 and out == ""
    line = one_line_error(err)
    assert line.startswith(f"npo: platform on 127.0.0.1:{bench.modbus.port} unit 1: the drive reports a fault")
    assert "comparator trips were read before the failure" in line


def test_series_refuses_a_bad_speed_and_a_missing_platform(bench: Bench, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["series", "--station", bench.station(), "--turns", "1", "--speed", "-5"])
    assert "--speed" in capsys.readouterr().err
    status, _, err = run(capsys, "series", "--station", bench.station(platform=""), "--turns", "1", "--speed", "5")
    assert status == 2 and "the station has no instrument 'platform'" in one_line_error(err)


def test_ctrl_c_stops_the_platform(bench: Bench) -> None:
    """Through a real `npo` process: SIGINT while the platform turns. The process starts with SIGINT
    at its default, as from a terminal: a test suite run in the background (CI, `make test &`)
    ignores SIGINT, its children inherit that, and Python then installs no KeyboardInterrupt."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    process = subprocess.Popen(
        [str(NPO), "series", "--station", bench.station(), "--turns", "1000", "--speed", "30"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 10
        while not bench.model.platform_state().running:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the platform never started"
            time.sleep(0.02)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert "npo: interrupted; the platform was stopped" in err and "Traceback" not in err
    assert not bench.model.platform_state().running


def test_check_the_station_the_simulator_writes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """What `npo sim --station-out` writes checks clean, its sim_* twins included, without a prompt."""
    from drivers.sim.bench import SimulatedBench

    with SimulatedBench(seed=3) as simulator:
        station = simulator.write_station(tmp_path / "sim-station.yaml")
        status, out, err = run(capsys, "instruments", "check", "--station", str(station), "--json")
    assert status == 0, err
    results = {r["name"]: r for r in json.loads(out)}
    assert len(results) == 10 and all(r["ok"] for r in results.values())
    assert results["stand"]["identity"].startswith("simulator: KPA-5 stand")
    assert results["trims"]["reading"] == {"read_by": "operator"}
