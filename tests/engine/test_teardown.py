"""The teardown: every instrument that can be made safe is, in its stated order, whatever fails."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest
from support.engine_support import start

from app.engine.engine import Engine
from app.engine.events import RunEvent, StepStarted
from app.procedures.loader import load
from app.procedures.nodes import ProcedureError
from app.session import Bench, Session
from app.station import load_station, open_instruments, parse_station
from app.storage.store import Store
from drivers.errors import DriverError
from drivers.operator import ScriptedOperator
from drivers.protocols import SafeState
from drivers.sim.bench import SimulatedBench
from drivers.sim.modbus_server import FaultPlan
from drivers.texts import rendered

PROCEDURE = """\
schema: npo-procedure/1
id: safe
version: "1"
title: Safe
instruments: [sa1, platform]
steps:
  - id: omega
    kind: set
    instrument: sa1
    action: position
    value: omega
  - id: done
    kind: instruction
    text: Done
"""
NOTHING_TO_SET = """\
schema: npo-procedure/1
id: nothing
version: "1"
title: Nothing to set
instruments: []
steps:
  - id: done
    kind: instruction
    text: Done
"""


@dataclass
class Recorder:
    """An instrument that notes when it is made safe (it stands for a driver with that capability)."""

    name: str
    safe_priority: int
    made_safe: list[str]
    fails: bool = False

    def identity(self) -> str:
        return self.name

    def close(self) -> None:
        pass

    def make_safe(self) -> None:
        self.made_safe.append(self.name)
        if self.fails:
            raise DriverError(self.name, "nowhere", "no reply")


def test_what_moves_is_made_safe_first_and_a_failure_stops_nothing(tmp_path: Path, store: Store) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(NOTHING_TO_SET, encoding="utf-8")
    procedure = load(path)
    operator = ScriptedOperator([True])
    _, run_id = start(store, procedure, operator)
    made_safe: list[str] = []
    instruments = {
        "sa1": Recorder("sa1", 1, made_safe),
        "platform": Recorder("platform", 0, made_safe, fails=True),
        "voltmeter_x": Recorder("voltmeter_x", 5, made_safe),
    }
    assert all(isinstance(i, SafeState) for i in instruments.values())
    site = {"latitude_deg": 55.75, "g_ms2": 9.8156, "height_m": 0.0}
    engine = Engine(procedure, store, run_id, instruments, operator, parameters={}, site=site, device_serial="SN-1")
    assert engine.run().status == "passed"
    assert made_safe == ["platform", "sa1", "voltmeter_x"]
    warnings = [
        rendered(e["message"], e["said"], "en") for e in store.show_run(run_id)["log"] if e["kind"] == "warning"
    ]
    assert warnings == ["teardown: platform: platform on nowhere: no reply"]


def test_a_driver_that_cannot_fill_its_role_is_refused_when_opened() -> None:
    station = parse_station(
        "site: {latitude_deg: 55.75}\ninstruments:\n  platform: {driver: manual_quadrant}\n", "wrong.yaml"
    )
    with pytest.raises(
        ProcedureError,
        match=r"wrong\.yaml:3:13: the driver manual_quadrant cannot serve as "
        r"platform: it has no angle_deg, run_series, stop",
    ):
        open_instruments(station, ["platform"], ScriptedOperator([]), "en")


def test_sa1_goes_back_to_a_though_the_platform_does_not_answer(tmp_path: Path, store: Store) -> None:
    path = tmp_path / "safe.yaml"
    path.write_text(PROCEDURE, encoding="utf-8")
    procedure = load(path)
    with SimulatedBench(seed=2, trimmed=True) as simulator:
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        session = Session(store, Bench(station, simulator.simulated_operator(), "en"))
        run_id = session.start(procedure, "SN-2", "Simulated")

        def lose_the_platform(event: RunEvent) -> None:
            if isinstance(event, StepStarted) and event.path == "done":
                simulator.modbus.set_fault(1, FaultPlan("exception"))

        session.listener = lose_the_platform
        result = session.run(procedure, run_id)
        sa1 = simulator.model.sa1()
        simulator.modbus.set_fault(1, None)
        session.bench.close()
    assert result.status == "passed"
    assert sa1 == "a", "SA1 was made safe after the platform's failure"
    warnings = [
        rendered(e["message"], e["said"], "en") for e in store.show_run(run_id)["log"] if e["kind"] == "warning"
    ]
    assert len(warnings) == 1 and warnings[0].startswith("teardown: platform: platform on 127.0.0.1:")
