"""A protocol's content, gathered once from the database, the same whatever its language or format."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from app.reports.decisions import Decisions, decisions
from app.reports.deviations import Deviations, deviations
from app.reports.labels import Labels
from app.reports.registry import ProtocolRecord
from app.reports.runs import StageRun, load_stage_run
from app.reports.sections.registry import section_for
from app.reports.sections.section import BudgetListing, Section
from app.steps.ambient import AMBIENT
from app.storage.store import Store


@dataclass(frozen=True)
class Site:
    name: str
    latitude_deg: float
    height_m: float
    g_ms2: float
    gravity_model: str


@dataclass(frozen=True)
class Instrument:
    name: str
    driver: str
    identity: str
    serial: str
    calibration_due: str | None
    overdue: bool
    """Past its calibration due date on the day a run that used it started."""
    run_ids: tuple[int, ...]


@dataclass(frozen=True)
class Ambient:
    """The laboratory's air as the operator entered it at the start of a run (`app.steps.ambient`);
    None where the run's procedure did not ask it (a run older than the step)."""

    run_id: int
    air_temperature_c: float | None
    pressure_kpa: float | None
    humidity_pct: float | None


def _ambient(run: StageRun) -> Ambient:
    step = next((s for s in run.procedure.steps if s.kind == "ambient"), None) if run.procedure else None
    values = {
        quantity: run.value(step.id, f"{step.spec['name']}.{quantity}") if step is not None else None
        for quantity in AMBIENT
    }
    return Ambient(run.run_id, values["air_temperature_c"], values["pressure_kpa"], values["humidity_pct"])


@dataclass(frozen=True)
class Part:
    """One run's section of the results: the section that reports it and the data it built."""

    section: Section
    data: Any

    @property
    def run(self) -> StageRun:
        return self.data.run  # type: ignore[no-any-return]

    @property
    def template(self) -> str:
        return self.section.template

    @property
    def verdict(self) -> str | None:
        return self.section.verdict(self.data)

    def budgets(self, labels: Labels) -> list[BudgetListing]:
        return self.section.budgets(self.data, labels)


@dataclass(frozen=True)
class Protocol:
    record: ProtocolRecord
    runs: list[StageRun]
    device: str
    device_type: str
    site: Site
    operators: list[str]
    first_started: str
    last_finished: str | None
    instruments: list[Instrument]
    parts: list[Part]
    deviations: Deviations
    decisions: Decisions
    ambient: list[Ambient]

    def step_name(self, run_id: int, path: str | None, lang: str) -> str | None:
        """The name of a stage run's step recorded at ``path``, for the deviations' tables."""
        run = next((run for run in self.runs if run.run_id == run_id), None)
        if path is None or run is None:
            return path
        return run.step_name(path, lang)


def _instruments(runs: Sequence[StageRun]) -> list[Instrument]:
    merged: dict[tuple[Any, ...], dict[str, Any]] = {}
    for run in runs:
        started_date = run.info["started"][:10]
        for item in run.info["instruments"]:
            key = (item["name"], item["driver"], item["identity"], item["serial"], item["calibration_due"])
            slot = merged.setdefault(key, {"runs": [], "overdue": False})
            slot["runs"].append(run.run_id)
            due = item["calibration_due"]
            slot["overdue"] = slot["overdue"] or (due is not None and due < started_date)
    return [
        Instrument(name, driver, identity, serial, due, slot["overdue"], tuple(slot["runs"]))
        for (name, driver, identity, serial, due), slot in sorted(merged.items(), key=lambda kv: kv[0][0])
    ]


def _part(store: Store, run: StageRun) -> Part:
    section = section_for(run.name)
    return Part(section, section.build(store, run))


def build(store: Store, record: ProtocolRecord) -> Protocol:
    runs = [load_stage_run(store, run_id) for run_id in record.run_ids]
    first = runs[0].info
    operators = list(dict.fromkeys(run.info["operator"] for run in runs))
    finished = [run.info["finished"] for run in runs]
    return Protocol(
        record=record,
        runs=runs,
        device=first["device"],
        device_type=first["device_type"],
        site=Site(first["site"], first["latitude_deg"], first["height_m"], first["g_ms2"], first["gravity_model"]),
        operators=operators,
        first_started=min(run.info["started"] for run in runs),
        last_finished=None if None in finished else max(f for f in finished if f is not None),
        instruments=_instruments(runs),
        parts=[_part(store, run) for run in runs],
        deviations=deviations(runs),
        decisions=decisions(runs),
        ambient=[_ambient(run) for run in runs],
    )
