"""Stage 1 (calibration): each accelerometer and ДУС channel's zero offset and scale factor before
and after trimming with U = k·u, k = t_p(ν) (GUM G.3), the trim (initial and final reading, limits, number of trims,
verdict), and the change against the device's previous calibration with its drift limit.

The values are the run's calibration records (``compute`` steps with ``calibration:``); their
stored uncertainty is a standard uncertainty, type A from the zero reading's n readings, so ν = n − 1
(`app.reports.budgets.stage1_dof`) and U = t_95.45(ν)·u; where n cannot be found ν is taken as
infinite and k = 2, and the row says so. The trims are the ``adjust`` steps named
``<prefix>_zero_trim`` and ``<prefix>_scale_trim`` beside the calibration step ``<prefix>_before`` /
``<prefix>_after`` (app/procedures/library/stage1_calibration.yaml; `Stage1Section.reads`). The history comes from
`app.storage.history`, limited to this run and earlier ones, so a later calibration does
not change this protocol when it is rendered again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from app.procedures.decision import combined
from app.procedures.model import Procedure
from app.reports.budgets import Stage1Coverage, stage1_coverage
from app.reports.labels import Labels
from app.reports.plots import trend_plot
from app.reports.runs import StageRun
from app.reports.sections.section import Reads, Section
from app.storage.connection import Row
from app.storage.history import CalibrationEntry, calibration_history
from app.storage.store import Store
from drivers.vocabulary import QUADRANT_PLANES, QUANTITIES, SENSORS

VERTICALITY = {
    (check, plane): Reads(f"{check}_{plane}", "entry", f"{check}_{plane}")
    for check in ("verticality", "verticality_again")
    for plane in QUADRANT_PLANES
}
"""The spindle's verticality in each plane, checked at the start and again before the ДУС part."""
INITIAL_AZIMUTH = Reads(
    "initial_azimuth", "entry", "initial_azimuth", ("reading_deg", "platform_deg", "mirror_offset_deg")
)
SIGHTING_HEAD = Reads("sighting_head", "set", "sighting_head")
HEAD_SETTINGS = Reads(
    "head_settings",
    "compute",
    "head_settings",
    tuple(f"dus_{channel}_{target}_deg" for channel in ("x", "y") for target in ("east", "north")),
)


@dataclass(frozen=True)
class Sighting:
    """The initial azimuth from the gyrocompass and the dividing head's settings computed from it."""

    reading_deg: float | None
    platform_deg: float | None
    mirror_offset_deg: float | None
    x_azimuth_deg: float | None
    head_deg: float | None
    settings_deg: dict[str, float | None]
    """``dus_x_east`` … → the head's reading for it."""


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
    before_k: float | None = None
    after_k: float | None = None
    before_dof: float | None = None
    """ν of the value's u; None: infinite (n not found), k = 2."""
    after_dof: float | None = None


@dataclass(frozen=True)
class Stage1:
    run: StageRun
    rows: list[CalibrationRow]
    verticality_deg: dict[str, tuple[float | None, float | None]]
    """Plane → the quadrant's reading at the start and before the ДУС part."""
    sighting: Sighting
    trend: list[CalibrationEntry]
    """This device's calibrations up to this run, for the trend plot."""
    verdict: str
    coverage: Stage1Coverage = field(default_factory=dict)
    """k and ν of this run's and the trend's calibrations."""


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


def _value(
    run: StageRun, record: Row | None, coverage: Stage1Coverage
) -> tuple[float | None, float | None, float | None, float | None]:
    """The value, its expanded uncertainty U = t_p(ν)·u, k and ν (None: infinite)."""
    if record is None:
        return None, None, None, None
    if record["uncertainty"] is None:
        return record["value"], None, None, None
    k, dof = coverage[(run.run_id, record["sensor"], record["quantity"], record["phase"])]
    return record["value"], k * record["uncertainty"], k, None if math.isinf(dof) else dof


def _sighting(run: StageRun) -> Sighting:
    def initial(field: str = "") -> float | None:
        return run.value(INITIAL_AZIMUTH.at(), INITIAL_AZIMUTH.value(field))

    return Sighting(
        initial("reading_deg"),
        initial("platform_deg"),
        initial("mirror_offset_deg"),
        initial(),
        run.value(SIGHTING_HEAD.at(), SIGHTING_HEAD.value()),
        {
            field.removesuffix("_deg"): run.value(HEAD_SETTINGS.at(), HEAD_SETTINGS.value(field))
            for field in HEAD_SETTINGS.fields
        },
    )


def _verticality(run: StageRun, check: str, plane: str) -> float | None:
    reads = VERTICALITY[check, plane]
    return run.value(reads.at(), reads.value())


def stage1(store: Store, run: StageRun) -> Stage1:
    records = store.calibration_records(run.run_id)
    found: dict[tuple[str, str], dict[str, Row]] = {}
    steps: dict[tuple[str, str], str] = {}
    for record in records:
        found.setdefault((record["sensor"], record["quantity"]), {})[record["phase"]] = record
        steps[(record["sensor"], record["quantity"])] = record["path"]
    history = [e for e in calibration_history(store, device=run.info["device"]) if e.run_id <= run.run_id]
    coverage = stage1_coverage(store, [run.run_id, *(e.run_id for e in history)])
    by_run = {(e.run_id, e.sensor, e.quantity): e for e in history}
    rows = []
    for key in ((sensor, quantity) for sensor in SENSORS for quantity in QUANTITIES):
        if key not in found:
            continue
        before, after = found[key].get("before"), found[key].get("after")
        value, u, k, dof = _value(run, before, coverage)
        value_after, u_after, k_after, dof_after = _value(run, after, coverage)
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
                k,
                k_after,
                dof,
                dof_after,
            )
        )
    checked = [row["verdict"] for named in run.measured.values() for row in named.values() if row["verdict"]]
    verdict = combined(checked, bool(rows) and run.info["status"] == "passed")
    verticality = {
        plane: (_verticality(run, "verticality", plane), _verticality(run, "verticality_again", plane))
        for plane in QUADRANT_PLANES
    }
    return Stage1(run, rows, verticality, _sighting(run), history, verdict, coverage)


class Stage1Section(Section):
    procedure: ClassVar[str | None] = "stage1_calibration"
    template = "_stage1.html.j2"
    title = "stage 1 section"

    def reads(self, procedure: Procedure) -> list[Reads]:
        calibrations = [step.id for step in procedure.walk() if step.kind == "compute" and "calibration" in step.spec]
        return [
            *VERTICALITY.values(),
            INITIAL_AZIMUTH,
            SIGHTING_HEAD,
            HEAD_SETTINGS,
            *dict.fromkeys(trim_of(step, q) for step in calibrations for q in QUANTITIES),
        ]

    def build(self, store: Store, run: StageRun) -> Stage1:
        return stage1(store, run)

    def plots(self, data: Stage1, labels: Labels) -> dict[str, str | None]:
        trend = len({e.run_id for e in data.trend}) > 1
        return {"trend": trend_plot(data.trend, labels, data.coverage) if trend else None}


SECTION = Stage1Section()
