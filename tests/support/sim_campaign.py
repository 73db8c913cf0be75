"""A results database of one real campaign on the simulator: the engine, the drivers over their
transports, the simulator and its simulated operator, as `npo run campaign --sim --operator-sim`
runs them, only smaller (a few conditions of stage 2, a few positions of stage 3).

The room warms from stage to stage (`ROOM_C`), as the operator enters it at each stage's start.
The deviations a protocol must report happen for real, each at a step chosen here: an instrument
whose calibration is overdue (the station file says so), a series that fails on a platform fault
and is retried, a reading that fails and is skipped with the operator's reason (so its position
has no tilt), and a series whose sampling voltmeter fails (a note on a step that passed).
"""

from __future__ import annotations

import datetime as dt
import re
import sqlite3
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.engine.events import RunEvent, StepStarted
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench
from drivers.sim.modbus_server import FaultPlan

DEVICE = "НПО-017"
OPERATOR = "Иванов И. И."
SEED = 17
OVERDUE = "2020-10-31"
"""The quadrant's calibration due date in the station file: long past."""
RETRIED = "azimuths[1].conditions[2].series"
SKIPPED = "positions[3].u_y"
SKIP_REASON = "вольтметр Y перегружен, отсчёт не взят"
NOTED = "azimuths[2].conditions[1].series"
ROOM_C = (22.7, 23.4, 24.1)
"""The room's air temperature as each stage begins: it warms through the day."""
ROOM_PRESSURE_KPA, ROOM_HUMIDITY_PCT = 99.6, 38.0

CAMPAIGN = """\
schema: npo-procedure/1
id: campaign
version: "1.0"
title:
  ru: "Испытания макета НПО: калибровка, серии εN, углы на стенде КПА-5"
  en: "Tests of the engineering model of the НПО: calibration, εN series, angles on the KPA-5 stand"
instruments: []
parameters:
  turns: {value: 2, unit: turn}
  speeds_dps: {value: [6.0], unit: deg/s}
  delays_s: {value: [0.0, 0.5], unit: s}
  noise_levels_v: {value: [0.002], unit: V}
  psi_values: {value: [0, 90, 180, 270], unit: deg}
  theta_values: {value: [0, 15], unit: deg}
  phi_values: {value: [0], unit: deg}
steps:
  - id: stage1
    kind: procedure
    file: {stage1}
  - id: stage2
    kind: procedure
    file: {stage2}
    parameters: {turns: $turns, speeds_dps: $speeds_dps, delays_s: $delays_s, noise_levels_v: $noise_levels_v}
  - id: stage3
    kind: procedure
    file: {stage3}
    parameters: {turns: $turns, psi_values: $psi_values, theta_values: $theta_values, phi_values: $phi_values}
"""


@dataclass
class Deciding:
    """The simulated operator, but for the engine's questions (what next after an error, the reason
    for a skip), which are answered from ``decisions`` in turn while they last."""

    operator: Any
    decisions: dict[str, list[str]] = field(default_factory=dict)

    def ask_choice(self, prompt: str, choices: Sequence[str], *, key: str | None = None) -> str:
        scripted = self.decisions.get(key or "")
        return scripted.pop(0) if scripted else str(self.operator.ask_choice(prompt, choices, key=key))

    def ask_text(self, prompt: str, *, key: str | None = None) -> str:
        scripted = self.decisions.get(key or "")
        return scripted.pop(0) if scripted else str(self.operator.ask_text(prompt, key=key))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.operator, name)


@dataclass
class Campaign:
    db: Path
    ids: dict[str, int]
    """campaign, stage1, stage2, stage3 → run id."""


DRIFT_LIMITS = "  drift_limits: {zero_v: 0.004, scale_relative: 0.01}\n"


def station_text(simulator: SimulatedBench) -> str:
    """The simulator's station file, with the laboratory's drift limits and the quadrant's
    calibration overdue."""
    text = simulator.station_text(today=dt.date(2026, 12, 1)).replace("site:\n", "site:\n" + DRIFT_LIMITS, 1)
    return re.sub(r"(quadrant: \{.*calibration_due: )[0-9-]+", rf"\g<1>{OVERDUE}", text)


def copy_db(source: Path, target: Path) -> Path:
    """A copy of a results database, for a test that writes to it (protocol numbers, files issued)."""
    with sqlite3.connect(source) as original, sqlite3.connect(target) as copy:
        original.backup(copy)
    return target


def stage_run(
    store: Store,
    folder: Path,
    name: str,
    *,
    device: str,
    seed: int,
    parameters: dict[str, Any] | None = None,
    calibration_override: str | None = None,
    listener: Callable[[RunEvent], None] | None = None,
) -> int:
    """One shipped procedure run on a simulator of its own, as `npo run NAME --sim --operator-sim`
    (stage 3 with no stage 1 before it needs ``calibration_override``, its reason)."""
    procedure = load(procedure_path(name))
    with SimulatedBench(seed=seed, trimmed="trims" not in procedure.instruments) as simulator:
        station_file = folder / f"station-{seed}.yaml"
        station_file.write_text(station_text(simulator), encoding="utf-8")
        bench = Bench(load_station(station_file), simulator.simulated_operator(), "ru")
        session = Session(store, bench, listener=listener, calibration_override=calibration_override)
        try:
            run_id = session.start(procedure, device, OPERATOR, parameters)
            session.run(procedure, run_id)
        finally:
            bench.close()
    return run_id


def build(folder: Path) -> Campaign:
    """Run the campaign into ``folder``/npo.sqlite (a minute on this machine)."""
    text = CAMPAIGN
    for number, name in enumerate(("stage1_calibration", "stage2_eps_n", "stage3_kpa5"), start=1):
        text = text.replace(f"{{stage{number}}}", procedure_path(name).resolve().as_posix())
    (folder / "campaign.yaml").write_text(text, encoding="utf-8")
    procedure = load(folder / "campaign.yaml")
    db = folder / "npo.sqlite"
    with SimulatedBench(seed=SEED) as simulator, Store(db) as store:
        station_file = folder / "station.yaml"
        station_file.write_text(station_text(simulator), encoding="utf-8")
        operator = Deciding(
            simulator.simulated_operator(), {"engine.on_error": ["retry", "skip"], "engine.skip_reason": [SKIP_REASON]}
        )
        bench = Bench(load_station(station_file), operator, "ru")
        faults_done: set[str] = set()
        simulator.model.pressure_kpa, simulator.model.humidity_pct = ROOM_PRESSURE_KPA, ROOM_HUMIDITY_PCT
        rooms = iter(ROOM_C)

        def inject(event: RunEvent) -> None:
            if isinstance(event, StepStarted) and event.kind == "ambient":
                simulator.model.air_temperature_c = next(rooms)
            if not isinstance(event, StepStarted) or event.path in faults_done:
                return
            if event.path == RETRIED and event.kind == "series":
                simulator.modbus.set_fault(
                    1, FaultPlan("exception", function_codes=frozenset({4}), after_requests=3, count=1)
                )
            elif event.path == SKIPPED:
                simulator.voltmeters["y"].garble_next_reply()
            elif event.path == NOTED and event.kind == "series":
                simulator.voltmeters["y"].garble_next_reply()
            else:
                return
            faults_done.add(event.path)

        session = Session(store, bench, listener=inject)
        try:
            run_id = session.start(procedure, DEVICE, OPERATOR)
            session.run(procedure, run_id)
        finally:
            bench.close()
        ids = {"campaign": run_id, **{f"stage{n}": child for n, child in enumerate(store.child_runs(run_id), 1)}}
    return Campaign(db, ids)
