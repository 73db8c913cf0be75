"""The budgets' gathering from a stored run: the degrees of freedom of stage 1's calibrations (their
coverage factors in the tables, trend plots and console). The budgets themselves have one home,
`app.maths.error_budgets`, which the run's compute steps call too; its names are taken from here by
the sections."""

from __future__ import annotations

import math
from collections.abc import Iterable

from app.errors import NpoError
from app.maths.error_budgets import EPS_N_BASES as EPS_N_BASES
from app.maths.error_budgets import PSI_SEED as PSI_SEED
from app.maths.error_budgets import AccelerometerCalibration as AccelerometerCalibration
from app.maths.error_budgets import PooledNoise as PooledNoise
from app.maths.error_budgets import PsiEvaluation as PsiEvaluation
from app.maths.error_budgets import Reading as Reading
from app.maths.error_budgets import SeriesFigures as SeriesFigures
from app.maths.error_budgets import StationInputs as StationInputs
from app.maths.error_budgets import eps_n_term as eps_n_term
from app.maths.error_budgets import largest as largest
from app.maths.error_budgets import pooled_noise as pooled_noise
from app.maths.error_budgets import position_budgets as position_budgets
from app.maths.error_budgets import psi_evaluation as psi_evaluation
from app.maths.error_budgets import psi_inputs as psi_inputs
from app.maths.error_budgets import stage2_error_budget as stage2_error_budget
from app.maths.error_budgets import stage2_mean_budget as stage2_mean_budget
from app.maths.error_budgets import tilt_error_budget as tilt_error_budget
from app.maths.error_budgets import tilt_terms as tilt_terms
from app.maths.error_budgets import uncertainty_values as uncertainty_values
from app.maths.error_budgets import verticality_term as verticality_term
from app.maths.uncertainty import coverage_factor
from app.procedures.model import Ref
from app.reports.runs import StageRun, load_stage_run
from app.station import budget_inputs as budget_inputs
from app.storage.store import Store


def stage1_dof(run: StageRun, calibration_step: str) -> float:
    """ν of the standard uncertainties a stage-1 calibration step stored: its zero's u is the
    ``reading_u_v`` it took, the u of the mean of a measure step's n readings (ν = n − 1), and its
    scale's u is made of that same s, so has the same ν. Infinite (the caller says so) where the step
    or the readings' n cannot be found."""
    if run.procedure is None:
        return math.inf
    step = next((s for s in run.procedure.walk() if s.id == calibration_step.rsplit(".", 1)[-1]), None)
    reference = step.spec.get("inputs", {}).get("reading_u_v") if step is not None else None
    if not isinstance(reference, Ref) or reference.field != "u":
        return math.inf
    for values in run.measured.values():
        row = values.get(f"{reference.name}.n")
        if row is not None and row["value"] is not None and row["value"] >= 2:
            return float(row["value"]) - 1.0
    return math.inf


Stage1Coverage = dict[tuple[int, str, str, str], tuple[float, float]]
"""(run, sensor, quantity, phase) → (k, ν) of a stored stage-1 calibration's standard uncertainty."""


def stage1_coverage(store: Store, run_ids: Iterable[int]) -> Stage1Coverage:
    """k = t_95.45(ν) and ν of every calibration the runs stored (`stage1_dof`; k = 2 where ν is
    infinite), for the tables, the trend plots and the console alike."""
    found: Stage1Coverage = {}
    for run_id in dict.fromkeys(run_ids):
        records = store.calibration_records(run_id)
        if not records:
            continue
        try:
            run: StageRun | None = load_stage_run(store, run_id)
        except NpoError:
            run = None
        for record in records:
            dof = stage1_dof(run, record["path"]) if run is not None else math.inf
            found[(run_id, record["sensor"], record["quantity"], record["phase"])] = (coverage_factor(dof), dof)
    return found
