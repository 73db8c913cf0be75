"""The simulated room: its air as the simulated operator reads it over sim-control, and the ДУС zero's
drift with its temperature as the voltmeters read it over SCPI, SA1 switched over Modbus."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.station import load_station, open_instruments
from drivers.sim.bench import SimulatedBench

DRIFT_V_PER_C = 0.004


def mean(values: list[float]) -> float:
    return sum(values) / len(values)


def test_the_dus_zero_drifts_with_the_room_through_the_real_transports(tmp_path: Path) -> None:
    with SimulatedBench(seed=7) as bench:
        bench.model.dus_zero_v_per_c = DRIFT_V_PER_C
        station = load_station(bench.write_station(tmp_path / "station.yaml"))
        operator = bench.simulated_operator()
        instruments = open_instruments(station, ["voltmeter_x", "voltmeter_y", "sa1"], operator, "en")
        try:
            instruments["sa1"].set_position("omega")
            read: dict[float, tuple[float, float]] = {}
            for temperature_c in (20.0, 27.5):
                bench.model.air_temperature_c = temperature_c
                assert operator.ask_number("?", "°C", 5.0, 40.0, key="ambient.air_temperature_c") == temperature_c
                read[temperature_c] = (
                    mean(instruments["voltmeter_x"].read_volts(20)),
                    mean(instruments["voltmeter_y"].read_volts(20)),
                )
        finally:
            instruments["sa1"].set_position("a")
            assert instruments.close() == []
            operator.close()
    # 1 mV of noise a reading, 20 readings: the mean of each to about 0.2 mV
    for channel in (0, 1):
        shift_v = read[27.5][channel] - read[20.0][channel]
        assert shift_v == pytest.approx(DRIFT_V_PER_C * 7.5, abs=0.0015)


def test_the_operator_reads_the_room_as_its_instruments_show_it(tmp_path: Path) -> None:
    with SimulatedBench(seed=8) as bench:
        bench.model.air_temperature_c, bench.model.pressure_kpa, bench.model.humidity_pct = 23.46, 99.14, 41.6
        operator = bench.simulated_operator()
        try:
            answers = [
                operator.ask_number("?", unit, key=f"ambient.{name}")
                for name, unit in (("air_temperature_c", "°C"), ("pressure_kpa", "kPa"), ("humidity_pct", "%"))
            ]
            truth = operator.control.truth()
        finally:
            operator.close()
    assert answers == [23.5, 99.1, 42.0]
    assert truth.air_temperature_c == pytest.approx(23.46, abs=1e-5)
    # a room the model left alone does not move the zero: the default coefficient is 0
    assert bench.model.dus_zero_v_per_c == 0.0
