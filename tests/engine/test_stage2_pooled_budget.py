"""Stage 2's εN type-A term pooled over the series of one condition (issue 12 §4, §5): hand-worked
numbers through the one budget the run's step and the protocol both take, and the run's values of the
earlier series of the same condition (across repeats and head azimuths), not of another."""

from __future__ import annotations

import math

import pytest

from app.engine.functions import FUNCTIONS
from app.engine.plan import expand
from app.engine.values import Values
from app.maths.error_budgets import SeriesFigures, StationInputs, pooled_noise, stage2_error_budget
from app.procedures.loader import load

INPUTS = StationInputs(gyro_accuracy_arcsec=10.0, psi_vernier_arcmin=3.0, tilt_vernier_arcmin=6.0)
A_V, PAIRS = 0.8, 3
FIRST = {"": 330.0, "u_deg": 0.004 / math.sqrt(PAIRS), "std_deg": 0.004, "pairs": PAIRS, "amplitude_v": A_V}
SECOND = {"": 330.0, "u_deg": 0.006 / math.sqrt(PAIRS), "std_deg": 0.006, "pairs": PAIRS, "amplitude_v": A_V}
"""Two comparator series of one condition: pair dispersions 0.004° and 0.006° over 3 pairs at 0.8 V."""


def test_the_pooled_term_by_hand() -> None:
    # s·A: 0.0032 and 0.0048 °·V; s_p = √((2·0.0032² + 2·0.0048²)/4) = √(1.664·10⁻⁵) = 0.0040792 °·V, ν = 2 + 2
    # u(εN) of the second = s_p/(A·√n) = 0.0040792/(0.8·√3) = 0.0029439°
    # gyrocompass ±10″ rectangular: 10/3600/√3 = 0.0016038°; u_c = √(0.0029439² + 0.0016038²) = 0.0033524°
    # ν_eff = u_c⁴/(0.0029439⁴/4) = 6.73 → 6 (GUM G.4.1), k = t_95.45(6) = 2.52 (GUM table G.2), U = 0.008436°
    budget = stage2_error_budget(
        INPUTS, SeriesFigures.of(SECOND), pooled_noise([SeriesFigures.of(FIRST), SeriesFigures.of(SECOND)])
    )
    assert budget is not None
    eps_n = budget.rows[0]
    assert (eps_n.name, eps_n.dof, eps_n.sensitivity) == ("eps_n_pooled", 4.0, -1.0)
    assert eps_n.u == pytest.approx(0.0029439, abs=5e-8)
    assert "pooled over 2 series" in eps_n.note
    assert budget.combined_u == pytest.approx(0.0033524, abs=5e-8)
    assert budget.dof_eff == pytest.approx(6.73, abs=0.005)
    assert budget.k == pytest.approx(2.52, abs=0.005)
    assert budget.expanded_u == pytest.approx(0.008436, abs=5e-6)
    # the run's step gives the same, from the series' fields and the earlier one of its condition
    run = FUNCTIONS["stage2_error_budget"].run(
        series=SECOND, uncertainty={"gyro_accuracy_arcsec": 10.0}, series_earlier=[FIRST]
    )
    assert (run["u_deg"], run["k"], run["expanded_u_deg"]) == (budget.combined_u, budget.k, budget.expanded_u)
    assert run["eps_n_basis"] == "eps_n_pooled"


def test_alone_a_series_takes_its_pairs_and_a_harmonic_fit_its_own_u() -> None:
    alone = FUNCTIONS["stage2_error_budget"].run(series=FIRST, uncertainty={}, series_earlier=[])
    assert alone["eps_n_basis"] == "eps_n_pairs"
    assert alone["u_deg"] == pytest.approx(0.004 / math.sqrt(PAIRS))  # no gyrocompass stated: εN alone
    assert alone["nu_eff"] == pytest.approx(2.0)
    fitted = {**SECOND, "estimator": "harmonic", "harmonic_u_deg": 0.001, "harmonic_samples": 400}
    harmonic = FUNCTIONS["stage2_error_budget"].run(series=fitted, uncertainty={}, series_earlier=[FIRST])
    assert (harmonic["eps_n_basis"], harmonic["u_deg"]) == ("eps_n_harmonic", 0.001)
    assert harmonic["nu_eff"] == pytest.approx(400 - 6)


PROCEDURE = """\
schema: npo-procedure/1
id: pooling
version: '1'
title: {ru: Объединение, en: Pooling}
instruments: []
steps:
  - id: azimuths
    kind: loop
    matrix: {head_deg: [0, 90]}
    steps:
      - id: conditions
        kind: loop
        matrix: {noise_v: [0.002, 0.01]}
        repeats: 2
        steps:
          - id: note
            kind: instruction
            text: {ru: Серия, en: Series}
"""


def test_the_earlier_series_are_those_of_the_same_condition_in_the_order_run(tmp_path) -> None:
    path = tmp_path / "pooling.yaml"
    path.write_text(PROCEDURE, encoding="utf-8")
    plan = expand(load(path), {})
    values = Values({}, {})
    for number, occurrence in enumerate(plan, start=1):
        values.bind(occurrence)
        values.put(occurrence, "eps_n", {"": float(number)})
    last = plan[-1]  # head 90°, noise 0.01 V, repeat 2
    assert last.loops[-1].bindings == {"noise_v": 0.01, "repeat": 2}
    # the same noise at both heads, repeats 1 and 2, before it: series 3, 4 (head 0°) and 7 (head 90°)
    assert [p[""] for p in values.earlier(last, "eps_n", same_condition=True)] == [3.0, 4.0, 7.0]
    assert [p[""] for p in values.earlier(last, "eps_n", same_condition=False)] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    assert values.earlier(plan[0], "eps_n", same_condition=False) == []
