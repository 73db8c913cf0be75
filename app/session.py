"""A run from start to end: procedure, station, instruments, the record, the engine, the teardown.

`npo run`, `npo resume`, `npo demo` and the web console all start runs through here, so each
gets the same records, warnings and teardown.
"""

from __future__ import annotations

import datetime as dt
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from app import __version__
from app.calibration_chain import CalibrationInForce, calibration_for, values_of_run
from app.engine.controls import Controls
from app.engine.engine import Engine, RunResult
from app.engine.events import Listener
from app.engine.plan import Occurrence, parameters_of
from app.errors import NpoError
from app.procedures.check import calibration_fields
from app.procedures.loader import included, load
from app.procedures.model import Procedure
from app.procedures.nodes import ProcedureError
from app.procedures.stand_limits import stand_limit_problems
from app.reports.sections.stage3 import uncertainty_of
from app.station import Instruments, Station, accuracy_u_deg, open_instruments
from app.storage.store import IncludedProcedure, InstrumentInfo, RunInfo, Store
from drivers.errors import DriverError
from drivers.protocols import Operator
from drivers.texts import Said, operator_words, said, said_in, text


@dataclass
class Bench:
    """What a run talks to: the station description and the operator; instruments open lazily."""

    station: Station
    operator: Operator
    lang: str
    instruments: Instruments | None = None

    def open(self, names: tuple[str, ...]) -> Instruments:
        if self.instruments is None:
            self.instruments = Instruments()
        wanted = tuple(n for n in names if n not in self.instruments)
        if wanted:
            self.instruments.update(open_instruments(self.station, wanted, self.operator, self.lang))
        return self.instruments

    def close(self) -> list[str]:
        return self.instruments.close() if self.instruments is not None else []


def all_instruments(procedure: Procedure) -> tuple[str, ...]:
    names = list(procedure.instruments)
    for child in procedure.children.values():
        names += [n for n in all_instruments(child) if n not in names]
    return tuple(names)


def trims(procedure: Procedure) -> bool:
    """The procedure (or one it includes) trims the device: it uses the trim resistors."""
    return "trims" in all_instruments(procedure)


def _instrument_infos(bench: Bench, names: tuple[str, ...]) -> list[InstrumentInfo]:
    infos = []
    for name in names:
        config = bench.station.instruments[name]
        driver = bench.instruments[name] if bench.instruments else None
        try:
            identity = driver.identity() if driver is not None else config.driver
        except DriverError as error:
            identity = f"unidentified ({error.reason})"
        infos.append(
            InstrumentInfo(
                name,
                config.driver,
                identity,
                config.serial,
                config.calibration_due.isoformat() if config.calibration_due else None,
                config.connection,
            )
        )
    return infos


def overdue_warnings(station: Station, names: tuple[str, ...], today: dt.date | None = None) -> list[Said]:
    """The instruments whose calibration is overdue (`drivers.texts.said`: they go into the record)."""
    today = today or dt.date.today()
    warnings = []
    for name in names:
        due = station.instruments[name].calibration_due
        if due is not None and due < today:
            warnings.append(said("engine.overdue", instrument=name, date=due.isoformat()))
    return warnings


class Session:
    def __init__(
        self,
        store: Store,
        bench: Bench,
        *,
        listener: Listener | None = None,
        controls: Controls | None = None,
        calibration_override: str | None = None,
    ) -> None:
        self.store, self.bench = store, bench
        self.listener = listener
        self.controls = controls or Controls()
        self.calibration_override = calibration_override
        """The operator's written reason to start a run without a calibration the rules accept
        (app.calibration_chain); it holds for every stage this session starts."""
        self._resumed = False

    def start(
        self,
        procedure: Procedure,
        device: str,
        operator_name: str,
        parameters: Mapping[str, Any] | None = None,
        parent_run_id: int | None = None,
        device_type: str = "НПО",
    ) -> int:
        """Check the device's calibration where the procedure takes it (`CalibrationRefused` before
        anything is recorded), open the instruments, record the run and its warnings; the run id to `run`."""
        site = self.bench.station.site
        limits = stand_limit_problems(procedure, parameters_of(procedure, parameters))
        if limits:
            raise ProcedureError(limits)
        calibration = self._calibration(procedure, device, parameters)
        names = all_instruments(procedure)
        self.bench.open(names)
        run_id = self.store.create_run(
            RunInfo(
                procedure_name=procedure.id,
                procedure_version=procedure.version,
                procedure_title=procedure.title.get(self.bench.lang),
                procedure_text=procedure.text,
                procedure_path=procedure.source,
                device_serial=device,
                device_type=device_type,
                operator=operator_name,
                station=self.bench.station.source,
                station_text=self.bench.station.text,
                site_name=site.name,
                latitude_deg=site.latitude_deg,
                height_m=site.height_m,
                gravity_model=site.gravity_model,
                g_ms2=site.g_ms2,
                software_version=__version__,
                lang=self.bench.lang,
                parameters=parameters_of(procedure, parameters),
                parent_run_id=parent_run_id,
                station_id=self.bench.station.station_id,
                calibration_run_id=calibration.run_id if calibration is not None else None,
                calibration_override=calibration.override if calibration is not None else None,
                includes=tuple(
                    IncludedProcedure(
                        key, child.id, child.version, child.title.get(self.bench.lang), child.text, child.source
                    )
                    for key, child in included(procedure)
                ),
            ),
            _instrument_infos(self.bench, names),
        )
        lang = self.bench.lang
        warnings = overdue_warnings(self.bench.station, names)
        if calibration is not None and calibration.override is not None:
            warnings.append(said("engine.calibration_overridden", reason=operator_words(calibration.override)))
        if calibration is not None and (note := calibration.note()) is not None:
            warnings.append(note)
        for what in warnings:
            warning, warning_said = said_in(what, lang)
            self.store.log(run_id, "warning", warning, said=warning_said)
            self.bench.operator.show(text("engine.warning", lang, warning=warning))
        return run_id

    def _calibration(
        self, procedure: Procedure, device: str, parameters: Mapping[str, Any] | None
    ) -> CalibrationInForce | None:
        wanted = calibration_fields(procedure)
        if not wanted:
            return None
        return calibration_for(
            self.store,
            device,
            wanted,
            parameters_of(procedure, parameters),
            validity_days=self.bench.station.site.calibration_validity_days,
            override=self.calibration_override,
        )

    def resume(self, run_id: int) -> Procedure:
        """Own an interrupted run again and open its instruments; its procedure, from the texts stored
        with it, to `run`. `RunOwned` if another process runs it."""
        procedure = resumable(self.store, run_id)
        self.store.claim_run(run_id)
        try:
            self.bench.open(all_instruments(procedure))
        except BaseException:
            self.store.interrupt_run(run_id)
            raise
        self.store.log(run_id, "resume", f"resumed by process {os.getpid()}")
        self._resumed = True
        return procedure

    def run(self, procedure: Procedure, run_id: int, *, resumed: bool | None = None) -> RunResult:
        """Run (or go on with) ``run_id``; ``resumed`` (default: this session `resume`d it) sets the
        state the next steps rely on again before the first of them."""
        if resumed is None:
            resumed, self._resumed = self._resumed, False
        row = self.store.run_row(run_id)
        site = self.bench.station.site
        parameters = json.loads(row["parameters_json"])
        wanted = calibration_fields(procedure)
        calibration = (
            values_of_run(self.store, row["calibration_run_id"], row["calibration_override"], wanted, parameters)
            if wanted
            else None
        )
        engine = Engine(
            procedure,
            self.store,
            run_id,
            self.bench.instruments or {},
            self.bench.operator,
            parameters=parameters,
            site={"latitude_deg": row["latitude_deg"], "g_ms2": row["g_ms2"], "height_m": site.height_m},
            calibration=calibration,
            device_serial=row["device"],
            lang=self.bench.lang,
            listener=self.listener,
            controls=self.controls,
            run_child=self._run_child,
            resumed=resumed,
            station_rule=self.bench.station.decision_rule,
            accuracy=accuracy_u_deg(self.bench.station),
            uncertainty=uncertainty_of(
                self.store, self.bench.station, row["calibration_run_id"], row["calibration_override"]
            ),
        )
        return engine.run()

    def _run_child(self, occurrence: Occurrence, parent: Engine) -> str:
        child = parent.procedure.children[occurrence.step.id]
        overrides = parent.values.resolve(occurrence, occurrence.step.spec.get("parameters") or {})
        existing = [
            r for r in self.store.list_runs() if r["parent_run_id"] == parent.run_id and r["procedure"] == child.id
        ]
        if existing and existing[-1]["status"] in ("passed", "failed", "aborted"):
            return str(existing[-1]["status"])
        if existing:
            child_id = existing[-1]["run_id"]
            self.store.claim_run(child_id)
            self.store.log(child_id, "resume", f"resumed with campaign run {parent.run_id}")
        else:
            row = self.store.run_row(parent.run_id)
            child_id = self.start(
                child,
                row["device"],
                row["operator"],
                overrides,
                parent_run_id=parent.run_id,
                device_type=row["device_type"],
            )
        return self.run(child, child_id, resumed=parent.take_reestablishment()).status


def stored_procedure(store: Store, run_id: int) -> Procedure:
    """The procedure a run follows, from the texts stored with it (its own and those of the stages it
    includes), never from the files on disk, which may have changed since it started."""
    row = store.run_row(run_id)
    return load(row["procedure_path"], text=row["procedure_text"], includes=store.included_texts(run_id))


def resumable(store: Store, run_id: int) -> Procedure:
    """The procedure of an interrupted run (`stored_procedure`); a finished or running run, or a
    campaign's stage (resume the campaign), is refused."""
    row = store.run_row(run_id)
    status = store.run_status(row)
    if status != "interrupted":
        raise NpoError(f"run {run_id} is {status}: only an interrupted run can be resumed")
    if row["parent_run_id"] is not None:
        raise NpoError(f"run {run_id} is a stage of campaign run {row['parent_run_id']}: resume that run")
    return stored_procedure(store, run_id)
