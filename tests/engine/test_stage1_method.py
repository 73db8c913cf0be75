"""Stage 1 as the method describes it, on the simulator over its real transports: the spindle's
verticality in two planes, the dividing head's settings from the gyrocompass's initial azimuth (where
the ДУС axes then point is read from the simulator's own geometry), and the room's air entered at the
start, a bad entry refused."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.engine_support import start

from app.procedures.loader import load, parse
from app.procedures.nodes import ProcedureError
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.operator import ScriptedOperator
from drivers.sim.bench import SimulatedBench

CHANNEL_AXIS_DEG = {"x": -90.0, "y": 0.0}
"""Where each channel's axis lies on the platform (the simulator's model: U_X at ε − 90°)."""
TRIMS = {"updus_x": ("x", 90.0), "ptnd_x": ("x", 0.0), "updus_y": ("y", 90.0), "ptnd_y": ("y", 0.0)}
"""The ДУС trims → the channel and the azimuth its axis must have while the operator trims it."""


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


@dataclass
class Watching:
    """The simulated operator, noting where the simulator's ДУС axis points each time it is asked to
    turn a ДУС trim: the axis at ε + β in the body, carried to the level frame by the model's attitude."""

    operator: Any
    simulator: SimulatedBench
    seen: dict[str, list[float]] = field(default_factory=dict)

    def ask_number(
        self, prompt: str, unit: str, low: float | None = None, high: float | None = None, *, key: str | None = None
    ) -> float:
        resistor = (key or "").removeprefix("trim.")
        if resistor in TRIMS:
            channel, _ = TRIMS[resistor]
            beta = math.radians(self.simulator.model.angle_deg() + CHANNEL_AXIS_DEG[channel])
            north, east, _ = self.simulator.model.attitude_matrix() @ np.array([math.cos(beta), math.sin(beta), 0.0])
            self.seen.setdefault(resistor, []).append(math.degrees(math.atan2(east, north)) % 360.0)
        return float(self.operator.ask_number(prompt, unit, low, high, key=key))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.operator, name)


def run_stage1(tmp_path: Path, simulator: SimulatedBench, store: Store, operator: Any) -> tuple[int, str]:
    procedure = load(procedure_path("stage1_calibration"))
    bench = Bench(load_station(simulator.write_station(tmp_path / "station.yaml")), operator, "en")
    session = Session(store, bench)
    try:
        run_id = session.start(procedure, "SN-12", "Simulated")
        return run_id, session.run(procedure, run_id).status
    finally:
        bench.close()


def verdicts(store: Store, run_id: int) -> dict[str, tuple[float, str]]:
    return {m["name"]: (m["value"], m["verdict"]) for m in store.show_run(run_id)["measurements"] if m["verdict"]}


def test_a_spindle_out_of_vertical_in_the_second_plane_fails_that_check(tmp_path: Path, store: Store) -> None:
    with SimulatedBench(seed=12) as simulator:
        simulator.model.spindle_tilt_yz_deg = 0.2
        run_id, status = run_stage1(tmp_path, simulator, store, simulator.simulated_operator())
    checked = verdicts(store, run_id)
    assert checked["verticality_xz"][1] == "pass" and abs(checked["verticality_xz"][0]) < 0.01
    value, verdict = checked["verticality_yz"]
    assert verdict == "fail" and value == pytest.approx(0.2, abs=0.01)
    assert status != "passed"
    steps = {s["path"]: s["state"] for s in store.show_run(run_id)["steps"]}
    assert "dusx_east" not in steps or steps["dusx_east"] != "passed", "the run went on after the abort"


def test_the_head_settings_follow_from_the_gyrocompass_and_point_the_dus_axes(tmp_path: Path, store: Store) -> None:
    """The device stands at an azimuth the executive is not told, the platform at 37°: the settings it
    tells the operator are those an independent calculation makes from the gyrocompass's reading (the
    channel's axis rides the platform with the mirror, at A − δ_m + β), and while the operator trims,
    the simulator's ДУС axes point East, then North, to the gyrocompass's ±10″."""
    with SimulatedBench(seed=13) as simulator:
        simulator.model.set_attitude_euler(212.3, 0.0, 0.0)
        simulator.model.set_angle_deg(37.0)
        operator = Watching(simulator.simulated_operator(), simulator)
        run_id, status = run_stage1(tmp_path, simulator, store, operator)
    assert status == "passed"
    stored = {m["name"]: m["value"] for m in store.show_run(run_id)["measurements"]}
    reading, offset = stored["initial_azimuth.reading_deg"], stored["initial_azimuth.mirror_offset_deg"]
    assert stored["initial_azimuth.platform_deg"] == pytest.approx(37.0, abs=1e-3)
    head = stored["sighting_head"]
    for channel in ("x", "y"):
        axis_deg = reading - offset + CHANNEL_AXIS_DEG[channel]
        for target, azimuth_deg in (("east", 90.0), ("north", 0.0)):
            expected = (head + azimuth_deg - axis_deg) % 360.0
            told = stored[f"head_settings.dus_{channel}_{target}_deg"]
            assert angle_diff_deg(told, expected) == pytest.approx(0.0, abs=1e-6)
    for resistor, (_, azimuth_deg) in TRIMS.items():
        assert operator.seen[resistor], resistor
        for seen in operator.seen[resistor]:
            assert angle_diff_deg(seen, azimuth_deg) == pytest.approx(0.0, abs=12 / 3600), resistor
    # East–West the axis sees no Earth rate: the zero read there is the channel's own (+48 mV, −55 mV)
    assert stored["dusx_zero_before"] == pytest.approx(0.048, abs=0.0015)
    assert stored["dusy_zero_before"] == pytest.approx(-0.055, abs=0.0015)


AMBIENT_ONLY = """\
schema: npo-procedure/1
id: room
version: "1"
title: {ru: "Воздух", en: "Air"}
steps:
  - id: ambient
    kind: ambient
"""


def test_a_bad_temperature_is_refused_with_its_limit_and_unit(store: Store) -> None:
    answers: Sequence[object] = ["215", "21,5", "1013", "101.3", "45"]
    operator = ScriptedOperator(list(answers))
    procedure = parse(AMBIENT_ONLY, "room.yaml")
    session, run_id = start(store, procedure, operator)
    assert session.run(procedure, run_id).status == "passed"
    refused = [entry.refused for entry in operator.transcript if entry.refused]
    assert refused == ["215 °C is above the upper limit 40 °C", "1013 kPa is above the upper limit 110 kPa"]
    stored = {m["name"]: (m["value"], m["unit"]) for m in store.show_run(run_id)["measurements"]}
    assert stored == {
        "ambient.air_temperature_c": (21.5, "°C"),
        "ambient.pressure_kpa": (101.3, "kPa"),
        "ambient.humidity_pct": (45.0, "%"),
    }


def test_an_ambient_step_without_the_temperature_is_refused_where_it_is(tmp_path: Path) -> None:
    path = tmp_path / "room.yaml"
    path.write_text(AMBIENT_ONLY + "    quantities: [pressure_kpa, wind_mps]\n", encoding="utf-8")
    with pytest.raises(ProcedureError) as raised:
        load(path)
    message = str(raised.value)
    assert f"{path}:6:5: the ambient step" in message
    assert "cannot ask wind_mps" in message and "must ask the air_temperature_c" in message
