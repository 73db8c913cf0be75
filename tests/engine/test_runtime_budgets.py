"""Stages 2 and 3 judge their checks with the U of the budgets their protocol prints, evaluated during the
run (app.maths.error_budgets through the compute steps stage2_error_budget and stage3_error_budgets): on
the simulator, a value within its limit by less than that U is a conditional pass under guarded
acceptance and a pass under simple acceptance, and the U each check stored is the U the protocol's budget
gives for that series or position."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.reports.runs import load_stage_run
from app.reports.sections.stage2 import stage2
from app.reports.sections.stage3 import calibration_used, stage3
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench

STAGE2 = {
    "speeds_dps": [6.0],
    "delays_s": [0.0],
    "noise_levels_v": [0.002],
    "repeats": 1,
    "turns": 1,
    "azimuths_deg": [0],
}
"""One series: one check of the azimuth error."""
STAGE3 = {"psi_values": [135], "theta_values": [15], "phi_values": [-15], "turns": 1}
"""One position: one check of each of Ψ, Θ, Φ."""


def guarded(name: str, folder: Path) -> Path:
    """The shipped procedure with ``decision_rule: guarded`` (guarded acceptance for every check)."""
    text = procedure_path(name).read_text(encoding="utf-8")
    path = folder / f"{name}_guarded.yaml"
    path.write_text(text.replace("\ninstruments:", "\ndecision_rule: guarded\ninstruments:", 1), encoding="utf-8")
    return path


def run(store: Store, folder: Path, path: Path, parameters: dict, seed: int) -> int:
    procedure = load(path)
    with SimulatedBench(seed=seed, trimmed=True) as simulator:
        bench = Bench(
            load_station(simulator.write_station(folder / "station.yaml")), simulator.simulated_operator(), "en"
        )
        session = Session(store, bench, calibration_override="a test of the run's budgets, not of the device")
        run_id = session.start(procedure, "SN-12", "Simulated", parameters)
        session.run(procedure, run_id)
        bench.close()
    return run_id


def checks(store: Store, run_id: int) -> dict[str, dict]:
    """The checks of the errors (not of the verticality), by path."""
    measurements = store.show_run(run_id)["measurements"]
    return {m["step_path"]: m for m in measurements if m["verdict"] is not None and "error" in m["name"]}


def test_stage2_judges_its_series_with_the_protocols_u_at_the_limits_edge(tmp_path: Path, store: Store) -> None:
    wide = run(store, tmp_path, procedure_path("stage2_eps_n"), {**STAGE2, "azimuth_tolerance_deg": 1.0}, 21)
    (check,) = checks(store, wide).values()
    error, expanded = check["value"], check["expanded_uncertainty"]
    assert expanded is not None and 0.0 < expanded < 0.2, check
    assert check["coverage_factor"] > 2.0  # k = t_95.45(ν_eff), not a fixed 2
    data = stage2(load_stage_run(store, wide))
    (series,) = data.series
    assert series.budget is not None and series.expanded_u_deg == expanded  # the U the protocol prints
    assert series.budget.k == check["coverage_factor"]
    assert series.budget.rows[0].name in ("eps_n_harmonic", "eps_n_pairs")  # the row says which estimate

    # within the limit by half of U: conditional under guarded acceptance, a pass under simple acceptance
    edge = {**STAGE2, "azimuth_tolerance_deg": abs(error) + expanded / 2}
    at_edge_guarded = checks(store, run(store, tmp_path, guarded("stage2_eps_n", tmp_path), edge, 21))
    at_edge_simple = checks(store, run(store, tmp_path, procedure_path("stage2_eps_n"), edge, 21))
    (judged,) = at_edge_guarded.values()
    assert (judged["verdict"], judged["decision_rule"], judged["rule_origin"]) == (
        "conditional",
        "guarded",
        "procedure",
    )
    assert judged["expanded_uncertainty"] == pytest.approx(expanded, rel=0.05)
    assert [m["verdict"] for m in at_edge_simple.values()] == ["pass"]
    # within by more than U: a plain pass under guarded acceptance too
    clear = {**STAGE2, "azimuth_tolerance_deg": abs(error) + 2 * expanded}
    assert [
        m["verdict"] for m in checks(store, run(store, tmp_path, guarded("stage2_eps_n", tmp_path), clear, 21)).values()
    ] == ["pass"]


def test_stage3_judges_its_position_with_the_protocols_u_at_the_limits_edge(tmp_path: Path, store: Store) -> None:
    wide = {**STAGE3, "psi_tolerance_deg": 2.0, "tilt_tolerance_deg": 1.0}
    run_id = run(store, tmp_path, procedure_path("stage3_kpa5"), wide, 3)
    found = {path.rsplit("_", 1)[-1]: m for path, m in checks(store, run_id).items()}
    assert set(found) == {"psi", "theta", "phi"}
    stored = load_stage_run(store, run_id)
    (position,) = stage3(stored, calibration_used(store, stored)).positions
    for angle, check in found.items():
        assert check["expanded_uncertainty"] is not None, angle
        budget = position.budgets[angle]
        assert budget is not None and budget.k == check["coverage_factor"], angle
        assert position.angles[angle].judged_u_deg == check["expanded_uncertainty"]
        # the U the protocol prints: Ψ's the GUM's or, where it disagrees, the Monte Carlo's (U/k·k)
        printed = position.angles[angle].expanded_u_deg
        assert check["expanded_uncertainty"] == pytest.approx(printed, rel=1e-12, abs=0.0), angle
    assert position.psi is not None and position.psi.validation is not None  # the run's Monte Carlo, checked
    psi = found["psi"]
    edge = {**wide, "psi_tolerance_deg": abs(psi["value"]) + psi["expanded_uncertainty"] / 2}
    at_edge_guarded = checks(store, run(store, tmp_path, guarded("stage3_kpa5", tmp_path), edge, 3))
    at_edge_simple = checks(store, run(store, tmp_path, procedure_path("stage3_kpa5"), edge, 3))
    assert at_edge_guarded["positions[1].check_psi"]["verdict"] == "conditional"
    assert at_edge_simple["positions[1].check_psi"]["verdict"] == "pass"
    # Θ and Φ within 1° by far more than their U: plain passes under guarded acceptance
    assert at_edge_guarded["positions[1].check_theta"]["verdict"] == "pass"
    assert at_edge_guarded["positions[1].check_phi"]["verdict"] == "pass"
