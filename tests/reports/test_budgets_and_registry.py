"""The protocols' budgets against hand-worked examples, and the numbering of protocols."""

from __future__ import annotations

import datetime as dt
import math

import pytest
from support.engine_support import start
from support.sim_campaign import Campaign, copy_db

from app.errors import NpoError
from app.maths.uncertainty import coverage_factor
from app.procedures.loader import load
from app.reports import registry
from app.reports.budgets import SeriesFigures, StationInputs, budget_inputs, stage2_error_budget, stage2_mean_budget
from app.reports.runs import stage_run_ids
from app.storage.store import Store
from drivers.operator import ScriptedOperator

INPUTS = StationInputs(gyro_accuracy_arcsec=10.0, psi_vernier_arcmin=3.0, tilt_vernier_arcmin=6.0)


def test_stage2_error_budget_by_hand() -> None:
    # εN: u = 0.01° over 4 pairs (ν = 3), c = −1; gyrocompass ±10″ rectangular: 10/3600/√3 = 0.0016038°.
    budget = stage2_error_budget(INPUTS, SeriesFigures(u_deg=0.01, pairs=4), None)
    assert budget is not None
    u_gyro = 10.0 / 3600.0 / math.sqrt(3.0)
    assert budget.row("gyrocompass").u == pytest.approx(0.0016038, abs=1e-7)
    assert budget.combined_u == pytest.approx(math.sqrt(0.01**2 + u_gyro**2))
    # ν_eff = u_c⁴ / (0.01⁴/3) = 3·(1.02572)² = 3.156 (the gyrocompass's ν is infinite) → 3, and the
    # protocol's k is t_95.45(3) = 3.31 (GUM table G.2), not 2: U = 3.3068 × 0.0101278° = 0.033491°.
    assert budget.dof_eff == pytest.approx(budget.combined_u**4 / (0.01**4 / 3.0))
    assert budget.dof_eff == pytest.approx(3.156, abs=1e-3)
    assert budget.k == pytest.approx(3.31, abs=0.005)
    assert budget.expanded_u == pytest.approx(0.033491, abs=2e-6)


def test_the_gyrocompass_enters_as_its_certificate_states_it(tmp_path) -> None:
    """σ = 10″ normal is u = 10″ (k = 1), √3 times the rectangular ±10″; the station file says which."""
    from app.station import load_station

    station = tmp_path / "station.yaml"
    station.write_text(
        "site: {latitude_deg: 55.75}\n"
        "instruments:\n"
        "  gyrocompass: {driver: manual_gyrocompass, accuracy_arcsec: 10, accuracy_distribution: normal}\n",
        encoding="utf-8",
    )
    inputs = budget_inputs(load_station(station))
    assert inputs.gyro_distribution == "normal"
    budget = stage2_error_budget(inputs, SeriesFigures(u_deg=0.01, pairs=4), None)
    assert budget is not None
    row = budget.row("gyrocompass")
    assert (row.distribution, row.divisor, row.u) == ("normal", 1.0, pytest.approx(10.0 / 3600.0))
    assert budget.combined_u == pytest.approx(math.sqrt(0.01**2 + (10.0 / 3600.0) ** 2))
    assert budget_inputs(None).gyro_distribution == "rectangular"


def test_stage2_mean_budget_by_hand() -> None:
    # Two repeats: errors 0.02° and 0.04° (s = 0.0141421°, u = s/√2 = 0.01°), series u 0.006° and 0.008°
    # (the mean's: √(0.006² + 0.008²)/2 = 0.005°), gyrocompass as above.
    budget = stage2_mean_budget(INPUTS, [0.006, 0.008], 4, [0.02, 0.04])
    assert budget is not None
    assert budget.row("series_dispersion").u == pytest.approx(0.005)
    assert budget.row("repeatability").u == pytest.approx(0.01)
    u_gyro = 10.0 / 3600.0 / math.sqrt(3.0)
    u_c = math.sqrt(0.005**2 + 0.01**2 + u_gyro**2)
    # ν_eff = u_c⁴/(0.005⁴/3 + 0.01⁴/1) = 1.6275e-8/1.0208e-8 = 1.594 → 1: two repeats leave one degree
    # of freedom, and k = t_95.45(1) = 13.97 (table G.2)
    assert budget.dof_eff == pytest.approx(u_c**4 / (0.005**4 / 3 + 0.01**4), rel=1e-9)
    assert budget.k == pytest.approx(13.97, abs=0.005)
    assert budget.expanded_u == pytest.approx(budget.k * u_c)


def test_the_protocol_prints_the_budget_of_the_stored_values(sim_campaign: Campaign, tmp_path) -> None:
    from app.reports.protocol import build

    with Store(copy_db(sim_campaign.db, tmp_path / "db.sqlite")) as store:
        run = sim_campaign.ids["stage2"]
        record = registry.issue(store, [run], dt.date(2026, 1, 2))
        series = build(store, record).parts[0].data.series[0]
        stored = {
            r["name"]: r["value"] if r["value"] is not None else r["text"]
            for r in store.conn.execute(
                "SELECT m.name, m.value, m.text FROM measurements m JOIN steps s ON s.id = m.step_id "
                "WHERE s.run_id = ? AND s.path = 'azimuths[1].conditions[1].series'",
                (run,),
            )
        }
    u = stored["eps_n.u_deg"]
    u_gyro = 10.0 / 3600.0  # the simulator's station states σ = 10″, normal, and draws its errors so
    u_c = math.sqrt(u**2 + u_gyro**2)
    # the εN row's ν: the comparator's pairs − 1, or the harmonic fit's readings − 6; the gyrocompass's ∞
    harmonic = stored["eps_n.estimator"] == "harmonic"
    nu = stored["eps_n.harmonic_samples"] - 6 if harmonic else stored["eps_n.pairs"] - 1
    assert series.expanded_u_deg == pytest.approx(coverage_factor(u_c**4 / (u**4 / nu)) * u_c)
    assert series.expanded_u_deg > 2.0 * u_c


def test_numbers_are_per_year_and_stable(sim_campaign: Campaign, tmp_path) -> None:
    with Store(copy_db(sim_campaign.db, tmp_path / "db.sqlite")) as store:
        ids = sim_campaign.ids
        other = ids["stage2"]
        first = registry.issue(store, stage_run_ids(store, [ids["campaign"]]), dt.date(2026, 3, 1))
        assert first.number == "NPO-2026-0001" and first.issued == "2026-03-01"
        assert first.file_stem == "NPO-2026-0001"
        same = registry.issue(
            store, stage_run_ids(store, [ids["stage3"], ids["stage1"], ids["stage2"]]), dt.date(2027, 1, 1)
        )
        assert same == first
        assert registry.issue(store, [other], dt.date(2026, 5, 1)).number == "NPO-2026-0002"
        assert registry.issue(store, [ids["stage1"]], dt.date(2027, 1, 5)).number == "NPO-2027-0001"


def test_a_protocol_covers_one_device(sim_campaign: Campaign, tmp_path) -> None:
    procedure = tmp_path / "note.yaml"
    procedure.write_text(
        "id: note\nversion: '1'\ntitle: Note\nsteps:\n  - {id: note, kind: instruction, text: Done}\n", encoding="utf-8"
    )
    with Store(copy_db(sim_campaign.db, tmp_path / "db.sqlite")) as store:
        one = sim_campaign.ids["stage1"]
        _, two = start(store, load(procedure), ScriptedOperator([]))  # of device SN-1
        with pytest.raises(NpoError, match="different devices"):
            stage_run_ids(store, [one, two])
        with pytest.raises(NpoError, match="there is no run 99"):
            stage_run_ids(store, [99])
