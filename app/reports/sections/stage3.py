"""Stage 3 (KPA-5 stand): per position the set and computed Ψ, Θ, Φ, their errors with U (k = t_p(ν_eff)) and
the verdicts; per angle the mean, RMS and worst error; the summary verdict.

The names are those of app/procedures/library/stage3_kpa5.yaml (`Stage3Section.reads`): ``set.*`` (the stand as set, read on its
verniers), ``tilt.theta_deg``/``tilt.phi_deg``, ``azimuth.psi_deg`` (+ ``.gain``), ``eps_n`` (+ ``.u_deg``,
``.pairs``), ``u_x``/``u_y`` (+ ``.std``, ``.n``), ``errors.*_error_deg`` and the three checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

from matplotlib.figure import Figure

from app.calibration_chain import FIELDS, recorded_values
from app.engine import psi_record
from app.engine.values import from_measurements
from app.errors import NpoError
from app.figures import WIDTH_IN, style, to_svg
from app.maths.psi_uncertainty import PsiBudget, PsiInputs
from app.maths.uncertainty import Budget
from app.procedures.decision import combined
from app.procedures.model import Procedure
from app.reports.budgets import (
    PSI_SEED,
    AccelerometerCalibration,
    PooledNoise,
    PsiEvaluation,
    Reading,
    SeriesFigures,
    StationInputs,
    budget_inputs,
    largest,
    pooled_noise,
    position_budgets,
    psi_evaluation,
    stage1_dof,
    uncertainty_values,
)
from app.reports.labels import Labels
from app.reports.plots import decimal_comma, format_number
from app.reports.runs import StageRun, load_stage_run
from app.reports.sections.section import BudgetListing, Reads, Section
from app.station import Station
from app.storage.store import Store

ANGLES = ("psi", "theta", "phi")
ANGLE_SYMBOLS = {"psi": "Ψ", "theta": "Θ", "phi": "Φ"}
POSITIONS = Reads("positions", "loop", fields=("psi_deg", "theta_deg", "phi_deg"))
STAND = Reads("positions.stand", "set", "set", ("psi_deg", "theta_deg", "phi_deg"))
READINGS = {axis: Reads(f"positions.{axis}", "measure", axis, ("std", "n")) for axis in ("u_x", "u_y")}
SERIES = Reads(
    "positions.series",
    "series",
    "eps_n",
    (
        "u_deg",
        "pairs",
        "std_deg",
        "estimator",
        "harmonic_u_deg",
        "harmonic_samples",
        "amplitude_v",
    ),
)
TILT = Reads("positions.tilt", "compute", "tilt", ("theta_deg", "phi_deg"))
AZIMUTH = Reads("positions.azimuth", "compute", "azimuth", ("psi_deg", "gain"))
BUDGETS = Reads("positions.budgets", "compute", "budgets", tuple(psi_record.UNITS))
"""The Ψ evaluation the run's budget step stored; not among the section's reads: without it (a run of
before, a procedure without the step) the protocol evaluates the budget itself."""
ERRORS = Reads("positions.errors", "compute", "errors", ("psi_error_deg", "theta_error_deg", "phi_error_deg"))
CHECKS = {angle: Reads(f"positions.check_{angle}", "check", f"errors.{angle}_error_deg") for angle in ANGLES}
COMPUTED = {"psi": (AZIMUTH, "psi_deg"), "theta": (TILT, "theta_deg"), "phi": (TILT, "phi_deg")}
ACCEL_SCALE = "accel_scale_v_per_ms2"
AXIS_TILT = "axis_tilt_deg"
"""The procedure's limit of the platform rotation axis's tilt from the device's Z (a rectangular
half-width); a procedure without it leaves the term out."""


@dataclass(frozen=True)
class AngleResult:
    set_deg: float | None
    computed_deg: float | None
    error_deg: float | None
    expanded_u_deg: float | None
    low_deg: float | None
    high_deg: float | None
    verdict: str | None
    """pass, conditional, fail, or None when the check did not run."""
    judged_u_deg: float | None = None
    """The U the run judged the check with (None: not known to it, or a run of before it was)."""
    rule: str | None = None
    """The decision rule the check was judged under."""


@dataclass(frozen=True)
class Position:
    index: int
    scope: str
    nominal: dict[str, float]
    """The loop's settings (Ψ, Θ, Φ asked of the operator)."""
    angles: dict[str, AngleResult]
    complete: bool
    budgets: dict[str, Budget | None]
    psi: PsiEvaluation | None = None
    """The Ψ error's budget through the solver with its Monte Carlo validation (budgets["psi"] is its budget)."""


@dataclass(frozen=True)
class AngleSummary:
    angle: str
    n: int
    mean_deg: float | None
    rms_deg: float | None
    worst_deg: float | None
    """Signed: the error of largest magnitude."""
    low_deg: float | None
    high_deg: float | None
    passed: int
    failed: int
    budget: Budget | None
    """The budget of the largest U over the positions."""
    evaluation: PsiEvaluation | None = None
    """For Ψ: that position's budget through the solver with its Monte Carlo validation."""


@dataclass(frozen=True)
class CalibrationUsed:
    """The stage-1 calibration the run converted its voltages with (app.calibration_chain)."""

    run_id: int | None
    """None: the device had none, and the nominal values were taken under the override."""
    date: str | None
    values: dict[str, float]
    override: str | None
    uncertainties: dict[str, float] = field(default_factory=dict)
    """``$calibration`` field → the standard uncertainty stage 1 stored with it."""
    dof: dict[str, float] = field(default_factory=dict)
    """``$calibration`` field → the ν of that uncertainty (stage1_dof)."""
    horizontal_arcsec: float | None = None
    """The dividing head's accuracy in the calibration run's station file."""


@dataclass(frozen=True)
class Stage3:
    run: StageRun
    positions: list[Position]
    summaries: dict[str, AngleSummary]
    verdict: str
    """`app.procedures.decision.combined` of every position's checks."""
    calibration: CalibrationUsed | None = None
    """None for a run recorded before the calibration chain (it took the nominal K_a and no zero)."""
    pooled: PooledNoise | None = None
    """The comparator's trip noise pooled over the run's series, where the εN terms take it."""

    @property
    def judged_at_run_time(self) -> bool:
        """Some check was judged with a U the run evaluated (a procedure with its budget step)."""
        return any(a.judged_u_deg is not None for p in self.positions for a in p.angles.values())

    @property
    def pooled_used(self) -> bool:
        """Some position's Ψ budget takes its εN term from the pooled noise."""
        return any(row.name == "eps_n_pooled" for p in self.positions if p.psi is not None for row in p.psi.budget.rows)


def _reading(run: StageRun, scope: str, name: str) -> Reading | None:
    read = READINGS[name]
    mean = run.value(read.at(scope), read.value())
    if mean is None:
        return None
    n = run.value(read.at(scope), read.value("n"))
    return Reading(mean, run.value(read.at(scope), read.value("std")), int(n) if n else 1)


def _accelerometers(
    run: StageRun, calibration: CalibrationUsed | None
) -> tuple[AccelerometerCalibration, AccelerometerCalibration]:
    """What each accelerometer's voltage was converted with: the stage-1 calibration's zero and scale
    with their residuals, or (a run without one) the nominal K_a and no zero, which carry no terms."""
    nominal = run.info["parameters"].get(ACCEL_SCALE)
    channels = []
    for axis in ("x", "y"):
        zero, scale = f"accel_{axis}_zero_v", f"accel_{axis}_scale_v_per_ms2"
        values = calibration.values if calibration is not None else {}
        if scale not in values:
            channels.append(AccelerometerCalibration(0.0, float(nominal) if nominal else math.nan))
            continue
        u = calibration.uncertainties if calibration is not None else {}
        dof = calibration.dof if calibration is not None else {}
        channels.append(
            AccelerometerCalibration(
                values.get(zero, 0.0), values[scale], u.get(zero), u.get(scale), dof.get(scale, math.inf)
            )
        )
    return channels[0], channels[1]


def _series_figures(run: StageRun, scope: str) -> SeriesFigures:
    """The series' figures as the run's budget step took them (`SeriesFigures.of` its stored fields)."""
    path = SERIES.at(scope)
    fields = {name: run.value(path, SERIES.value(name)) for name in SERIES.fields if name != "estimator"}
    return SeriesFigures.of({**fields, "estimator": run.text(path, SERIES.value("estimator"))})


def _psi_evaluation(
    run: StageRun, scope: str, inputs: PsiInputs | None, linear: PsiBudget | None, seed: int
) -> PsiEvaluation | None:
    """The Ψ error's evaluation as the run's budget step stored it (`psi_record`), or evaluated again —
    its Monte Carlo run — where the step stored none (a run recorded before it did) or not this one."""
    if linear is not None:
        rows = run.measured.get(BUDGETS.at(scope), {})
        stored = psi_record.stored_evaluation(from_measurements(BUDGETS.name, list(rows.values())), linear, seed)
        if stored is not None:
            return stored
    return psi_evaluation(inputs, seed)


def _position(
    run: StageRun,
    index: int,
    scope: str,
    inputs: StationInputs,
    calibration: CalibrationUsed | None,
    pooled: PooledNoise | None,
) -> Position:
    bindings = run.bindings[scope]
    site = run.station.site if run.station is not None else None
    tilt = run.info["parameters"].get(AXIS_TILT)
    calibration_x, calibration_y = _accelerometers(run, calibration)
    found = position_budgets(
        _with_horizontal(inputs, calibration),
        x=_reading(run, scope, "u_x"),
        y=_reading(run, scope, "u_y"),
        calibration_x=calibration_x,
        calibration_y=calibration_y,
        g_ms2=run.info["g_ms2"],
        theta_deg=run.value(TILT.at(scope), TILT.value("theta_deg")),
        phi_deg=run.value(TILT.at(scope), TILT.value("phi_deg")),
        eps_n_deg=run.value(SERIES.at(scope), SERIES.value()),
        lat_deg=site.latitude_deg if site is not None else None,
        lat_half_width_deg=site.latitude_half_width_deg if site is not None else None,
        axis_tilt_deg=None if tilt is None else float(tilt),
        series=_series_figures(run, scope),
        pooled=pooled,
    )
    psi = _psi_evaluation(run, scope, found.psi_inputs, found.psi, PSI_SEED + index)
    budgets: dict[str, Budget | None] = {
        "psi": psi.budget if psi is not None else None,
        "theta": found.theta,
        "phi": found.phi,
    }
    angles = {}
    for angle in ANGLES:
        check = run.row(CHECKS[angle].at(scope), CHECKS[angle].value())
        computed, name = COMPUTED[angle]
        budget = budgets[angle]
        if angle == "psi":
            expanded = psi.expanded_u_deg if psi is not None else None
        else:
            expanded = budget.expanded_u if budget is not None else None
        angles[angle] = AngleResult(
            set_deg=run.value(STAND.at(scope), STAND.value(f"{angle}_deg")),
            computed_deg=run.value(computed.at(scope), computed.value(name)),
            error_deg=run.value(ERRORS.at(scope), ERRORS.value(f"{angle}_error_deg")),
            expanded_u_deg=expanded,
            low_deg=check["low"] if check else None,
            high_deg=check["high"] if check else None,
            verdict=check["verdict"] if check else None,
            judged_u_deg=check["expanded_uncertainty"] if check else None,
            rule=check["decision_rule"] if check else None,
        )
    complete = all(a.verdict is not None for a in angles.values())
    nominal = {angle: float(bindings[f"{angle}_deg"]) for angle in ANGLES if f"{angle}_deg" in bindings}
    return Position(index, scope, nominal, angles, complete, budgets, psi)


def uncertainty_of(store: Store, station: Station, run_id: int | None, override: str | None) -> dict[str, float]:
    """``$uncertainty`` of a run that converts with calibration run ``run_id``: the station's figures
    (the unseen tilt of the calibration's station where it states one) and the calibration's
    uncertainties, as the protocol's stage-3 section takes them."""
    calibration = calibration_of(store, run_id, override)
    return uncertainty_values(
        _with_horizontal(budget_inputs(station), calibration),
        station.site.latitude_half_width_deg,
        calibration.uncertainties if calibration is not None else {},
        calibration.dof if calibration is not None else {},
    )


def _with_horizontal(inputs: StationInputs, calibration: CalibrationUsed | None) -> StationInputs:
    """The station's figures with the unseen tilt of the calibration the run converted with: the
    dividing head's accuracy in the calibration run's station file where it states one."""
    horizontal = calibration.horizontal_arcsec if calibration is not None else None
    return inputs if horizontal is None else replace(inputs, horizontal_arcsec=horizontal)


def _summary(angle: str, positions: list[Position]) -> AngleSummary:
    results = [p.angles[angle] for p in positions]
    evaluations = [p.psi for p in positions if p.psi is not None] if angle == "psi" else []
    worst = max(evaluations, key=lambda e: e.expanded_u_deg) if evaluations else None
    errors = [r.error_deg for r in results if r.error_deg is not None]
    limits = next(
        ((r.low_deg, r.high_deg) for r in results if r.low_deg is not None or r.high_deg is not None), (None, None)
    )
    return AngleSummary(
        angle=angle,
        n=len(errors),
        mean_deg=math.fsum(errors) / len(errors) if errors else None,
        rms_deg=math.sqrt(math.fsum(e * e for e in errors) / len(errors)) if errors else None,
        worst_deg=max(errors, key=abs) if errors else None,
        low_deg=limits[0],
        high_deg=limits[1],
        passed=sum(r.verdict == "pass" for r in results),
        failed=sum(r.verdict == "fail" for r in results),
        budget=largest([p.budgets[angle] for p in positions]) if angle != "psi" else worst.budget if worst else None,
        evaluation=worst,
    )


def calibration_used(store: Store, run: StageRun) -> CalibrationUsed | None:
    return calibration_of(store, run.info.get("calibration_run_id"), run.info.get("calibration_override"))


def calibration_of(store: Store, run_id: int | None, override: str | None) -> CalibrationUsed | None:
    """The stage-1 calibration run ``run_id`` recorded, with its uncertainties, their ν and the
    dividing head's accuracy of its station file: what a stage-3 run's budgets take (the run's own
    budget step through its session's ``$uncertainty``, and its protocol)."""
    if run_id is None and override is None:
        return None
    if run_id is None:
        return CalibrationUsed(None, None, {}, override)
    row = store.conn.execute("SELECT MAX(created) FROM calibrations WHERE run_id = ?", (run_id,)).fetchone()
    uncertainties: dict[str, float] = {}
    dof: dict[str, float] = {}
    horizontal = None
    try:
        calibration_run = load_stage_run(store, int(run_id))
    except NpoError:
        calibration_run = None
    by_quantity = {
        (r["sensor"], r["quantity"]): r for r in store.calibration_records(int(run_id)) if r["phase"] == "after"
    }
    for name, (sensor, quantity, _) in FIELDS.items():
        record = by_quantity.get((sensor, quantity))
        if record is None or record["uncertainty"] is None:
            continue
        uncertainties[name] = float(record["uncertainty"])
        dof[name] = stage1_dof(calibration_run, record["path"]) if calibration_run is not None else math.inf
    if calibration_run is not None:
        horizontal = budget_inputs(calibration_run.station).horizontal_arcsec
    return CalibrationUsed(
        int(run_id),
        row[0][:10] if row and row[0] else None,
        recorded_values(store, run_id),
        override,
        uncertainties,
        dof,
        horizontal,
    )


def stage3(run: StageRun, calibration: CalibrationUsed | None = None) -> Stage3:
    inputs = budget_inputs(run.station)
    scopes = run.loop_scopes(POSITIONS.path)
    figures = [_series_figures(run, scope) for scope in scopes]
    # each position's εN term pools the series up to its own, as the run's budget step could when it judged it
    positions = [
        _position(run, index, scope, inputs, calibration, pooled_noise(figures[:index]))
        for index, scope in enumerate(scopes, start=1)
    ]
    pooled = pooled_noise(figures)
    summaries = {angle: _summary(angle, positions) for angle in ANGLES}
    verdicts = [a.verdict for p in positions for a in p.angles.values()]
    verdict = combined(
        verdicts, bool(positions) and all(p.complete for p in positions) and run.info["status"] == "passed"
    )
    return Stage3(run, positions, summaries, verdict, calibration, pooled)


def errors_plot(stage: Stage3, labels: Labels) -> str | None:
    """The errors of Ψ, Θ, Φ against the set Ψ, one line per (Θ, Φ) pair of settings."""
    if not any(p.angles["psi"].error_deg is not None for p in stage.positions):
        return None
    with style():
        # fixed margins, not the constrained layout: its extra drawing pass was a third of the protocol's
        # plotting time, and these three panels always have the same labels
        figure = Figure(figsize=(WIDTH_IN, 5.6))
        figure.subplots_adjust(left=0.09, right=0.76, top=0.95, bottom=0.07, hspace=0.12)
        panels = figure.subplots(3, 1, sharex=True)
        lines: dict[tuple[float, float], list[tuple[float, dict[str, float | None]]]] = {}
        for p in stage.positions:
            key = (p.nominal.get("theta", 0.0), p.nominal.get("phi", 0.0))
            lines.setdefault(key, []).append((p.nominal.get("psi", 0.0), {a: p.angles[a].error_deg for a in ANGLES}))
        for axes, angle in zip(panels, ANGLES):
            for (theta, phi), points in sorted(lines.items()):
                xs = [psi for psi, errors in points if errors[angle] is not None]
                ys = [errors[angle] * 60.0 for _, errors in points if errors[angle] is not None]  # type: ignore[operator]
                # lines without markers: 216 marker elements cost the PDF renderer half a second
                axes.plot(
                    xs,
                    ys,
                    linewidth=0.8,
                    label=f"Θ = {format_number(theta, labels)}°, Φ = {format_number(phi, labels)}°",
                )
            axes.set_ylabel(f"Δ{ANGLE_SYMBOLS[angle]}, ′")
            decimal_comma(axes, labels)
        panels[0].set_title(labels.plot_errors)
        panels[-1].set_xlabel("Ψ, °")
        panels[-1].set_xticks(sorted({p.nominal.get("psi", 0.0) for p in stage.positions}))
        panels[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)  # outside the data
    return to_svg(figure)


def histogram_plot(stage: Stage3, labels: Labels) -> str | None:
    """The distribution of each angle's errors over the positions."""
    errors = {
        a: [p.angles[a].error_deg * 60.0 for p in stage.positions if p.angles[a].error_deg is not None] for a in ANGLES
    }
    if not any(errors.values()):
        return None
    with style():
        # fixed margins, as for the errors plot: the constrained layout's extra drawing pass was a
        # quarter of the protocol's plotting time
        figure = Figure(figsize=(WIDTH_IN, 2.0))
        figure.subplots_adjust(left=0.08, right=0.98, top=0.86, bottom=0.22, wspace=0.3)
        panels = figure.subplots(1, 3)
        for axes, angle in zip(panels, ANGLES):
            # one filled outline, not a rectangle a bin: the PDF renderer draws SVG node by node
            axes.hist(errors[angle], bins=12, color="#1f4e79", alpha=0.85, histtype="stepfilled")
            axes.set_xlabel(f"Δ{ANGLE_SYMBOLS[angle]}, ′")
            decimal_comma(axes, labels)
        panels[0].set_ylabel(labels.n_positions)
        figure.suptitle(labels.plot_histogram, fontsize=8)
    return to_svg(figure)


class Stage3Section(Section):
    procedure: ClassVar[str | None] = "stage3_kpa5"
    template = "_stage3.html.j2"
    title = "stage 3 section"
    parameters = (ACCEL_SCALE,)

    def reads(self, procedure: Procedure) -> list[Reads]:
        return [POSITIONS, STAND, *READINGS.values(), SERIES, TILT, AZIMUTH, ERRORS, *CHECKS.values()]

    def build(self, store: Store, run: StageRun) -> Stage3:
        return stage3(run, calibration_used(store, run))

    def plots(self, data: Stage3, labels: Labels) -> dict[str, str | None]:
        return {"errors": errors_plot(data, labels), "histogram": histogram_plot(data, labels)}

    def budgets(self, data: Stage3, labels: Labels) -> list[BudgetListing]:
        return [
            (summary.budget, f"{labels.term('measurand', angle)} ({labels.stage} 3)", summary.evaluation)
            for angle, summary in data.summaries.items()
        ]


SECTION = Stage3Section()
