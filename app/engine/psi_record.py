"""A stage-3 position's Ψ evaluation (`app.maths.error_budgets.PsiEvaluation`) as its budget step
(`stage3_error_budgets`) stores it, and read back by its protocol: one home for both directions.

The step stores the U and the method it judged its check with and what its Monte Carlo gave: whether
it ran and validated the linear budget (``psi_mc``: validated, not_validated, not_run), its seed and
trials, the trials' mean, standard deviation and 95.45 % interval, and the JCGM 101 §8 figures (the
differences d_low, d_high against the tolerance δ). The protocol rebuilds the evaluation from them
and its own linear budget through `validated_evaluation`, so that the figures it prints are those it
would compute, bit for bit, without the 20,000 trials a position (a run recorded before they were
stored, or whose figures do not agree with the protocol's budget, is evaluated again).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from app.maths.error_budgets import PsiEvaluation, validated_evaluation
from app.maths.psi_uncertainty import PsiBudget, PsiMonteCarlo

VALIDATED, NOT_VALIDATED, NOT_RUN = "validated", "not_validated", "not_run"

UNITS: dict[str, str] = {
    "psi_u_deg": "deg",
    "psi_expanded_u_deg": "deg",
    "psi_method": "",
    "psi_mc": "",
    "psi_mc_seed": "",
    "psi_mc_trials": "",
    "psi_mc_psi_deg": "deg",
    "psi_mc_u_deg": "deg",
    "psi_mc_low_deg": "deg",
    "psi_mc_high_deg": "deg",
    "psi_mc_coverage": "",
    "psi_mc_d_low_deg": "deg",
    "psi_mc_d_high_deg": "deg",
    "psi_mc_tolerance_deg": "deg",
    "psi_mc_digits": "",
}
"""The stored figures of the evaluation: U and u as the check took them (u = U/k where the Monte Carlo's
interval is taken), then the Monte Carlo's; ``psi_mc_low_deg``/``psi_mc_high_deg`` are the interval's
ends on the branch of the trials' mean ``psi_mc_psi_deg``."""


def figures(evaluation: PsiEvaluation) -> dict[str, Any]:
    """What the budget step stores of ``evaluation`` (by the names of `UNITS`; a Monte Carlo that could not
    run gives its outcome and seed only)."""
    interval_taken = evaluation.method == "mc"
    found: dict[str, Any] = {
        "psi_u_deg": evaluation.expanded_u_deg / evaluation.budget.k
        if interval_taken
        else evaluation.budget.combined_u,
        "psi_expanded_u_deg": evaluation.expanded_u_deg,
        "psi_method": evaluation.method,
        "psi_mc_seed": evaluation.seed,
    }
    monte_carlo, validation = evaluation.monte_carlo, evaluation.validation
    if monte_carlo is None or validation is None:
        return {**found, "psi_mc": NOT_RUN}
    return {
        **found,
        "psi_mc": VALIDATED if validation.validated else NOT_VALIDATED,
        "psi_mc_trials": monte_carlo.trials,
        "psi_mc_psi_deg": monte_carlo.psi_deg,
        "psi_mc_u_deg": monte_carlo.u_deg,
        "psi_mc_low_deg": monte_carlo.interval_deg[0],
        "psi_mc_high_deg": monte_carlo.interval_deg[1],
        "psi_mc_coverage": monte_carlo.coverage,
        "psi_mc_d_low_deg": validation.d_low,
        "psi_mc_d_high_deg": validation.d_high,
        "psi_mc_tolerance_deg": validation.tolerance,
        "psi_mc_digits": validation.significant_digits,
    }


def stored_evaluation(fields: Mapping[str, Any], linear: PsiBudget, seed: int) -> PsiEvaluation | None:
    """The evaluation from the budget step's stored ``fields`` (name → number or word) and the linear
    budget ``linear`` the protocol built of the same inputs; None where the step stored none (a run
    recorded before), or with another seed, or where its figures are not those ``linear`` gives with
    its Monte Carlo (the run's budget was not this one)."""
    outcome = fields.get("psi_mc")
    if outcome not in (VALIDATED, NOT_VALIDATED, NOT_RUN) or fields.get("psi_mc_seed") != seed:
        return None
    monte_carlo = None
    if outcome != NOT_RUN:
        try:
            monte_carlo = PsiMonteCarlo(
                float(fields["psi_mc_psi_deg"]),
                float(fields["psi_mc_u_deg"]),
                (float(fields["psi_mc_low_deg"]), float(fields["psi_mc_high_deg"])),
                float(fields["psi_mc_coverage"]),
                int(fields["psi_mc_trials"]),
            )
        except (KeyError, TypeError, ValueError):
            return None
    try:
        evaluation = validated_evaluation(linear, monte_carlo, seed)
    except ValueError:  # a coverage that is not the budget's
        return None
    agrees = all(fields.get(name) == value for name, value in figures(evaluation).items())
    return evaluation if agrees else None
