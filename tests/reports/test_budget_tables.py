"""The uncertainty budgets as a reader of the PDF reads them (pdftotext), in both languages: the Ψ budget
with every input and its Monte Carlo check, the Θ budget with stage 1's residuals, stage 1's k; the figures
those of the section's own data, so a budget that lost a row or a number would show."""

from __future__ import annotations

import subprocess

import pytest
from reports.conftest import Rendered

from app.reports.render import number
from app.reports.runs import load_stage_run
from app.reports.sections.stage3 import Stage3, calibration_used, stage3
from app.storage.store import Store

PSI_ROWS = {
    "en": (
        "Uncertainty budget for the error of Ψ (Stage 3)",
        "Θ as computed (combined u of its inputs)",
        "Φ as computed (combined u of its inputs)",
        "εN: noise model σ/(A·√(4n)), noise pooled over the series",
        "Latitude φ0",
        "Tilt the accelerometers do not see (XZ plane)",
        "Tilt the accelerometers do not see (YZ plane)",
        "Tilt of the platform's rotation axis toward X",
        "Tilt of the platform's rotation axis toward Y",
        "Stand vernier, Ψ",
        "Monte Carlo check (JCGM 101 §8)",
        "Trials, generator seed",
        "Numerical tolerance δ (from 1 significant digit of u",  # then u_c typeset, c a subscript
    ),
    "ru": (
        "Бюджет неопределённости для погрешности Ψ (Этап 3)",
        "Θ вычисленный (суммарная u его составляющих)",
        "Φ вычисленный (суммарная u его составляющих)",
        "εN: модель шума σ/(A·√(4n)), шум объединён по сериям",
        "Широта φ0",
        "Наклон, не видимый акселерометрами (плоскость XZ)",
        "Наклон, не видимый акселерометрами (плоскость YZ)",
        "Наклон оси вращения платформы к X",
        "Наклон оси вращения платформы к Y",
        "Нониус стенда, Ψ",
        "Проверка методом Монте-Карло (JCGM 101, разд. 8)",
        "Число испытаний, начальное число генератора",
        "Числовой допуск δ (по 1 значащей цифре u",
    ),
}
THETA_ROWS = {
    "en": ("Zero of accelerometer X (stage 1)", "Scale K_a of accelerometer X (stage 1)"),
    "ru": ("Нуль акселерометра X (этап 1)", "Масштаб K_a акселерометра X (этап 1)"),
}
STAGE1_K = {"en": "k = tp(ν), ν = n − 1 of the voltmeter readings", "ru": "k = tp(ν), ν = n − 1 отсчётов вольтметра"}
OUTCOME = {
    "en": (
        "the linear budget is validated: U from the GUM",
        "the linear budget is not validated: U from the Monte Carlo",
    ),
    "ru": ("линейный бюджет подтверждён: U по GUM", "линейный бюджет не подтверждён: U по методу Монте-Карло"),
}


def _words(path) -> str:
    """pdftotext in the content's order (a table cell's lines one after the other), the words a cell
    hyphenated at its edge joined again."""
    done = subprocess.run(["pdftotext", "-raw", str(path), "-"], capture_output=True, text=True, check=True)
    return " ".join(done.stdout.replace("\u2010\n", "").split())


@pytest.fixture(scope="module")
def section(rendered: Rendered) -> Stage3:
    with Store(rendered.db) as store:
        run = load_stage_run(store, rendered.ids["stage3"])
        return stage3(run, calibration_used(store, run))


@pytest.mark.parametrize("lang", ["en", "ru"])
def test_the_psi_budget_table_reads_with_every_input_and_its_check(
    rendered: Rendered, section: Stage3, lang: str
) -> None:
    text = _words(rendered.paths[(lang, "pdf")])
    for label in PSI_ROWS[lang] + THETA_ROWS[lang]:
        assert label in text, label
    assert STAGE1_K[lang] in text
    evaluation = section.summaries["psi"].evaluation
    assert evaluation is not None and evaluation.validation is not None and evaluation.monte_carlo is not None
    budget = evaluation.budget
    assert [row.name for row in budget.rows][:3] == ["theta", "phi", "eps_n_pooled"]
    assert {"lat", "verticality_xz", "verticality_yz", "axis_tilt_x", "axis_tilt_y", "stand_vernier_psi"} <= {
        row.name for row in budget.rows
    }
    figure = lambda value, digits=5: number(value, digits, lang)  # noqa: E731 - the template's num filter
    assert f"{figure(budget.combined_u)}°" in text
    assert f"{evaluation.monte_carlo.trials}, {evaluation.seed}" in text
    assert f"{figure(evaluation.validation.tolerance)}°" in text
    assert f"{figure(evaluation.validation.d_low)}°, {figure(evaluation.validation.d_high)}°" in text
    outcome = OUTCOME[lang][0 if evaluation.validation.validated else 1]
    assert f"{outcome} ({figure(evaluation.expanded_u_deg)}°)" in text
    # the pooled εN term's degrees of freedom, not the one of two pairs: pooled over the series up to its
    # position's, as the run judged it (at most the whole run's)
    eps = budget.row("eps_n_pooled")
    assert section.pooled is not None and 1.0 < eps.dof <= section.pooled.dof
