"""Stage 1 (calibration): each accelerometer and ДУС channel's zero offset and scale factor before
and after trimming with U (k = 2), the trim (initial and final reading, limits, number of trims,
verdict), and the change against the device's previous calibration with its drift limit.

The values are the run's calibration records (``compute`` steps with ``calibration:``); their
stored uncertainty is a standard uncertainty, so U = 2·u. The trims are the ``adjust`` steps named
``<prefix>_zero_trim`` and ``<prefix>_scale_trim`` beside the calibration step ``<prefix>_before`` /
``<prefix>_after`` (app/procedures/library/stage1_calibration.yaml; `Stage1Section.reads`). The history comes from
`app.storage.history`, limited to this run and earlier ones, so a later calibration does
not change this protocol when it is rendered again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from app.procedures.decision import combined
from app.procedures.model import Procedure
from app.reports.labels import Labels
from app.reports.plots import trend_plot
from app.reports.runs import StageRun
from app.reports.sections.section import Reads, Section
from app.storage.connection import Row
from app.storage.history import CalibrationEntry, calibration_history
from app.storage.store import Store
from drivers.vocabulary import QUANTITIES, SENSORS

K = 2.0
VERTICALITY = Reads("verticality", "entry", "verticality")


def trim_of(calibration_step: str, quantity: str) -> Reads:
    """The trim of ``quantity`` beside the calibration step ``<prefix>_before`` or ``<prefix>_after``."""
    path = f"{calibration_step.rsplit('_', 1)[0]}_{quantity}_trim"
    return Reads(path, "adjust", path, ("tries", "initial"))


@dataclass(frozen=True)
class Trim:
    initial_v: float | None
    final_v: float | None
    low_v: float | None
    high_v: float | None
    tries: int | None
    verdict: str | None


@dataclass(frozen=True)
class CalibrationRow:
    sensor: str
    quantity: str
    unit: str
    before: float | None
    before_expanded_u: float | None
    after: float | None
    after_expanded_u: float | None
    trim: Trim | None
    history: CalibrationEntry | None


@dataclass(frozen=True)
class Stage1:
    run: StageRun
    rows: list[CalibrationRow]
    verticality_deg: float | None
    trend: list[CalibrationEntry]
    """This device's calibrations up to this run, for the trend plot."""
    verdict: str


def _trim(run: StageRun, trim: Reads) -> Trim | None:
    row = run.row(trim.at(), trim.value())
    if row is None:
        return None
    tries = run.value(trim.at(), trim.value("tries"))
    return Trim(
        run.value(trim.at(), trim.value("initial")),
        row["value"],
        row["low"],
        row["high"],
        None if tries is None else int(tries),
        row["verdict"],
    )


def _value(record: Row | None) -> tuple[float | None, float | None]:
    """The value and its expanded uncertainty."""
    if record is None:
        return None, None
    return record["value"], None if record["uncertainty"] is None else K * record["uncertainty"]


def stage1(store: Store, run: StageRun) -> Stage1:
    records = store.calibration_records(run.run_id)
    found: dict[tuple[str, str], dict[str, Row]] = {}
    steps: dict[tuple[str, str], str] = {}
    for record in records:
        found.setdefault((record["sensor"], record["quantity"]), {})[record["phase"]] = record
        steps[(record["sensor"], record["quantity"])] = record["path"]
    history = [e for e in calibration_history(store, device=run.info["device"]) if e.run_id <= run.run_id]
    by_run = {(e.run_id, e.sensor, e.quantity): e for e in history}
    rows = []
    for key in ((sensor, quantity) for sensor in SENSORS for quantity in QUANTITIES):
        if key not in found:
            continue
        before, after = found[key].get("before"), found[key].get("after")
        value, u = _value(before)
        value_after, u_after = _value(after)
        rows.append(
            CalibrationRow(
                key[0],
                key[1],
                (after or before)["unit"],
                value,
                u,
                value_after,
                u_after,
                _trim(run, trim_of(steps[key], key[1])),
                by_run.get((run.run_id, *key)),
            )
        )
    checked = [row["verdict"] for named in run.measured.values() for row in named.values() if row["verdict"]]
    verdict = combined(checked, bool(rows) and run.info["status"] == "passed")
    return Stage1(run, rows, run.value(VERTICALITY.at(), VERTICALITY.value()), history, verdict)


class Stage1Section(Section):
    procedure: ClassVar[str | None] = "stage1_calibration"
    template = "_stage1.html.j2"
    title = "stage 1 section"

    def reads(self, procedure: Procedure) -> list[Reads]:
        calibrations = [step.id for step in procedure.walk() if step.kind == "compute" and "calibration" in step.spec]
        return [VERTICALITY, *dict.fromkeys(trim_of(step, q) for step in calibrations for q in QUANTITIES)]

    def build(self, store: Store, run: StageRun) -> Stage1:
        return stage1(store, run)

    def plots(self, data: Stage1, labels: Labels) -> dict[str, str | None]:
        return {"trend": trend_plot(data.trend, labels) if len({e.run_id for e in data.trend}) > 1 else None}


SECTION = Stage1Section()
