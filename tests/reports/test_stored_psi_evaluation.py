"""The protocol reads each position's Ψ evaluation as the run's budget step stored it (app.engine.psi_record)
instead of running its Monte Carlo again: on the session's real campaign, the protocol from the stored
figures is the protocol of the same run without them (as a run recorded before they were stored, which is
evaluated again), byte for byte, in both languages; a stored figure is what the protocol prints, and figures
that are not those of the protocol's budget are not taken."""

from __future__ import annotations

import datetime as dt
import math
import sqlite3
from pathlib import Path

import pytest
from reports.test_stage3_budgets import _evaluation
from support.sim_campaign import Campaign, copy_db

from app.engine import psi_record
from app.engine.values import from_measurements, to_measurements
from app.maths.error_budgets import PSI_SEED, SeriesFigures, validated_evaluation
from app.reports import registry
from app.reports.protocol import build
from app.reports.render import render_html
from app.reports.runs import load_stage_run
from app.reports.sections.stage3 import calibration_used, stage3
from app.storage.store import Store

ISSUED = dt.date(2026, 12, 17)
NEW = "budgets.psi\\_mc%"
"""The names the budget step stores since the protocol reads them (a LIKE pattern)."""


def _copy(campaign: Campaign, folder: Path, name: str, *statements: tuple[str, tuple]) -> Path:
    db = copy_db(campaign.db, folder / name)
    with sqlite3.connect(db) as conn:
        for sql, parameters in statements:
            conn.execute(sql, parameters)
    return db


def _html(db: Path, run_id: int) -> dict[str, str]:
    with Store(db) as store:
        record = registry.issue(store, [run_id], ISSUED)
        protocol = build(store, record)
        return {lang: render_html(protocol, lang).decode("utf-8") for lang in ("ru", "en")}


def _stored(db: Path, run_id: int) -> dict[str, dict[str, object]]:
    """Position path → the Ψ figures its budget step stored."""
    with Store(db) as store:
        measured = store.final_measurements(run_id)
    return {
        path: from_measurements("budgets", list(rows.values()))
        for path, rows in measured.items()
        if path.startswith("positions[") and path.endswith("].budgets")
    }


def _set(name: str, value: float, path: str) -> tuple[str, tuple]:
    return (
        "UPDATE measurements SET value = ? WHERE name = ? AND step_id IN (SELECT id FROM steps WHERE path = ?)",
        (value, f"budgets.{name}", path),
    )


@pytest.fixture(scope="module")
def recorded(sim_campaign: Campaign, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, int]:
    """The campaign as recorded, and as a run of before the Monte Carlo's figures were stored."""
    folder = tmp_path_factory.mktemp("stored-psi")
    run_id = sim_campaign.ids["stage3"]
    new = _copy(sim_campaign, folder, "new.sqlite")
    old = _copy(sim_campaign, folder, "old.sqlite", ("DELETE FROM measurements WHERE name LIKE ? ESCAPE '\\'", (NEW,)))
    return new, old, run_id


def test_each_position_stores_its_monte_carlo_and_whether_it_validated(recorded: tuple[Path, Path, int]) -> None:
    new, old, run_id = recorded
    stored = _stored(new, run_id)
    evaluated = {path: fields for path, fields in stored.items() if "psi_method" in fields}
    assert len(evaluated) >= 6, stored  # the campaign's eight positions but the one without its tilt
    for path, fields in evaluated.items():
        index = int(path[len("positions[") : path.index("]")])
        assert fields["psi_mc"] in ("validated", "not_validated", "not_run"), fields
        assert fields["psi_mc_seed"] == PSI_SEED + index
        if fields["psi_mc"] == "not_run":
            continue
        assert fields["psi_mc_trials"] == 20_000
        assert fields["psi_mc_low_deg"] < fields["psi_mc_psi_deg"] < fields["psi_mc_high_deg"]
        assert fields["psi_mc_u_deg"] > 0.0 and fields["psi_mc_tolerance_deg"] > 0.0
        validated = max(fields["psi_mc_d_low_deg"], fields["psi_mc_d_high_deg"]) <= fields["psi_mc_tolerance_deg"]
        assert (fields["psi_mc"] == "validated") == validated
        assert fields["psi_method"] == ("gum" if validated else "mc")
    assert not any(name.startswith("psi_mc") for fields in _stored(old, run_id).values() for name in fields)
    # every position's stored figures are those of the protocol's own budget: it takes them all
    with Store(new) as store:
        run = load_stage_run(store, run_id)
        positions = [p for p in stage3(run, calibration_used(store, run)).positions if p.psi is not None]
    assert len(positions) == len(evaluated)
    assert {p.psi.method for p in positions if p.psi is not None} == {"gum", "mc"}  # both ways in the campaign
    for p in positions:
        assert p.psi is not None
        assert psi_record.stored_evaluation(stored[f"{p.scope}.budgets"], p.psi.linear, p.psi.seed) == p.psi


def test_the_protocol_from_the_stored_figures_is_the_protocol_evaluated_again(
    recorded: tuple[Path, Path, int],
) -> None:
    new, old, run_id = recorded
    from_stored, evaluated_again = _html(new, run_id), _html(old, run_id)
    assert "Проверка методом Монте-Карло" in from_stored["ru"] and "Monte Carlo" in from_stored["en"]
    for lang in ("ru", "en"):
        assert from_stored[lang] == evaluated_again[lang]


def test_the_protocol_prints_the_stored_figures_and_refuses_those_of_another_budget(
    sim_campaign: Campaign, recorded: tuple[Path, Path, int], tmp_path: Path
) -> None:
    new, _, run_id = recorded
    # the position of the largest U, whose Monte Carlo the protocol's budget section lists
    path, fields = max(
        ((p, f) for p, f in _stored(new, run_id).items() if "psi_method" in f),
        key=lambda p_f: p_f[1]["psi_expanded_u_deg"],
    )
    assert fields["psi_mc"] != "not_run"
    # the trials' u is printed, not judged: a changed one shows that the protocol took the stored figure
    told = _copy(sim_campaign, tmp_path, "told.sqlite", _set("psi_mc_u_deg", 0.0123456, path))
    # an interval end moved gives other differences than those stored: not this budget's, evaluated again
    moved = _copy(
        sim_campaign, tmp_path, "moved.sqlite", _set("psi_mc_low_deg", float(fields["psi_mc_low_deg"]) - 0.5, path)
    )
    index = int(path[len("positions[") : path.index("]")])
    for db, u in ((told, 0.0123456), (moved, fields["psi_mc_u_deg"])):
        with Store(db) as store:
            run = load_stage_run(store, run_id)
            position = stage3(run, calibration_used(store, run)).positions[index - 1]
        assert position.psi is not None and position.psi.monte_carlo is not None
        assert position.psi.monte_carlo.u_deg == u
    assert "0,01235°" in _html(told, run_id)["ru"]
    assert _html(moved, run_id) == _html(new, run_id)


def _as_stored(figures: dict[str, object]) -> dict[str, object]:
    """The figures through the stored form, as the engine writes and reads a step's fields."""
    rows = [
        {"name": m.name, "value": m.value, "text": m.text}
        for m in to_measurements("budgets", figures, psi_record.UNITS)
    ]
    return from_measurements("budgets", rows)


@pytest.mark.parametrize("eps_pairs", [None, 2])
def test_an_evaluation_read_back_is_the_evaluation(eps_pairs: int | None) -> None:
    # two εN pairs (ν = 1): the validation fails and the Monte Carlo's interval is taken
    series = None if eps_pairs is None else SeriesFigures(u_deg=0.2, pairs=eps_pairs, std_deg=0.2 * math.sqrt(2.0))
    evaluation = _evaluation(45.0, 5.0, -5.0, series=series)[2]
    assert evaluation is not None and evaluation.validation is not None
    assert evaluation.method == ("gum" if eps_pairs is None else "mc")
    fields = _as_stored(psi_record.figures(evaluation))
    assert fields["psi_mc"] == ("validated" if eps_pairs is None else "not_validated")
    assert psi_record.stored_evaluation(fields, evaluation.linear, evaluation.seed) == evaluation
    assert psi_record.stored_evaluation(fields, evaluation.linear, evaluation.seed + 1) is None


def test_a_monte_carlo_that_could_not_run_is_read_back_as_such() -> None:
    linear = _evaluation(45.0, 5.0, -5.0)[2].linear  # type: ignore[union-attr]
    evaluation = validated_evaluation(linear, None, 7)
    fields = _as_stored(psi_record.figures(evaluation))
    assert fields == {
        "psi_u_deg": linear.budget.combined_u,
        "psi_expanded_u_deg": linear.budget.expanded_u,
        "psi_method": "gum",
        "psi_mc": "not_run",
        "psi_mc_seed": 7.0,
    }
    assert psi_record.stored_evaluation(fields, linear, 7) == evaluation
