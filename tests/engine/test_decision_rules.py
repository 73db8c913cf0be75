"""Decision rules (issue 12 §5; ILAC-G8:09/2019): the rule at the limit's edge both ways, under simple
and guarded acceptance, as the engine records it on a real database (SQLite and the suite's server),
where the rule was chosen (check, procedure, station file), and what the loader refuses."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.engine_support import NO_INSTRUMENTS

from app.procedures.decision import chosen, combined, decide
from app.procedures.loader import load
from app.procedures.nodes import ProcedureError
from app.procedures.shipped import shipped_paths
from app.session import Bench, Session
from app.station import accuracy_u_deg, parse_station
from drivers.operator import ScriptedOperator
from drivers.texts import rendered

TOLERANCE = 0.5
U = 0.1
EPS = 1e-9


@pytest.mark.parametrize(
    ("value", "rule", "expanded_u", "expected"),
    [
        # simple acceptance: the tolerance limit itself decides, whatever U
        (TOLERANCE - EPS, "simple", U, "pass"),
        (TOLERANCE, "simple", U, "pass"),
        (TOLERANCE + EPS, "simple", U, "fail"),
        (-TOLERANCE - EPS, "simple", U, "fail"),
        (-TOLERANCE + EPS, "simple", None, "pass"),
        # guarded acceptance: within by at least U passes, by less than U is conditional, beyond fails
        (TOLERANCE - U - EPS, "guarded", U, "pass"),
        (TOLERANCE - U + EPS, "guarded", U, "conditional"),
        (-(TOLERANCE - U) + EPS, "guarded", U, "pass"),
        (-(TOLERANCE - U) - EPS, "guarded", U, "conditional"),
        (TOLERANCE - EPS, "guarded", U, "conditional"),
        (TOLERANCE + EPS, "guarded", U, "fail"),
        (-TOLERANCE - EPS, "guarded", U, "fail"),
        # U not known: never a plain pass, never taken as zero
        (0.0, "guarded", None, "conditional"),
        (TOLERANCE + EPS, "guarded", None, "fail"),
        # a guard band wider than half the tolerance leaves no value to pass
        (0.0, "guarded", TOLERANCE + EPS, "conditional"),
    ],
)
def test_the_rule_at_the_limits_edge(value: float, rule: str, expanded_u: float | None, expected: str) -> None:
    assert decide(value, -TOLERANCE, TOLERANCE, rule, expanded_u) == expected


def test_one_sided_limit_guards_only_its_side() -> None:
    assert decide(-1000.0, None, 1.0, "guarded", 0.1) == "pass"
    assert decide(0.95, None, 1.0, "guarded", 0.1) == "conditional"
    assert decide(1.05, None, 1.0, "guarded", 0.1) == "fail"
    assert decide(1.15, 1.0, None, "guarded", 0.1) == "pass"
    assert decide(1.05, 1.0, None, "guarded", 0.1) == "conditional"


def test_the_most_particular_choice_wins() -> None:
    assert chosen("simple", "guarded", "guarded").origin == "step"
    assert chosen(None, "guarded", "simple") == chosen(None, "guarded", None)
    assert chosen(None, None, "guarded").name == "guarded" and chosen(None, None, "guarded").origin == "station"
    assert chosen(None, None, None).name == "simple" and chosen(None, None, None).origin == "default"


def test_a_stage_with_a_conditional_pass_is_not_a_plain_pass() -> None:
    assert combined(["pass", "conditional", "pass"], True) == "conditional"
    assert combined(["pass", "conditional", "fail"], True) == "fail"
    assert combined(["pass", "pass"], True) == "pass"
    assert combined(["pass", "conditional"], False) == "incomplete"


def _procedure(tmp_path: Path, checks: str, decision_rule: str = "") -> Path:
    path = tmp_path / "rules.yaml"
    path.write_text(
        "schema: npo-procedure/1\nid: rules\nversion: '1'\ntitle: {ru: Правила, en: Rules}\n"
        f"{decision_rule}instruments: []\n"
        "parameters:\n  tolerance: {value: 0.5, unit: deg}\n  u_deg: {value: 0.05, unit: deg}\n"
        "steps:\n"
        "  - id: reading\n    kind: entry\n    prompt: {ru: Отсчёт, en: Reading}\n    unit: deg\n    name: reading\n"
        f"{checks}",
        encoding="utf-8",
    )
    return path


def _check(step_id: str, extra: str = "") -> str:
    return (
        f"  - id: {step_id}\n    kind: check\n    title: {{ru: Отклонение, en: Deviation}}\n    value: $reading\n"
        f"    nominal: 0\n    tolerance: $tolerance\n    unit: deg\n{extra}"
    )


GUARDED = "    source: {specification: 'ТУ НПО-01, п. 3.2'}\n    rule: guarded\n    standard_uncertainty: $u_deg\n"
SIMPLE = "    source: provisional\n    rule: simple\n"


def _run(store, path: Path, reading: float, station: str = NO_INSTRUMENTS):
    procedure = load(path)
    bench = Bench(parse_station(station, "station.yaml"), ScriptedOperator([str(reading)]), "en")
    session = Session(store, bench)
    run_id = session.start(procedure, "SN-1", "Tester", {})
    result = session.run(procedure, run_id)
    info = store.show_run(run_id)
    return result, {m["step_path"]: m for m in info["measurements"] if m["verdict"] is not None}, info


@pytest.mark.parametrize(
    ("reading", "guarded", "simple", "status"),
    [
        (0.35, "pass", "pass", "passed"),  # within by 0.15 ≥ U = 2 × 0.05
        (0.45, "conditional", "pass", "passed"),  # within by 0.05 < U
        (-0.45, "conditional", "pass", "passed"),
        (0.55, "fail", "fail", "failed"),  # beyond by 0.05: a fail under either rule
    ],
)
def test_the_engine_records_the_verdict_its_rule_and_u(store, tmp_path, reading, guarded, simple, status) -> None:
    path = _procedure(tmp_path, _check("guarded", GUARDED) + _check("simple", SIMPLE))
    result, checks, info = _run(store, path, reading)
    assert result.status == status
    assert checks["guarded"]["verdict"] == guarded and checks["simple"]["verdict"] == simple
    assert checks["guarded"]["expanded_uncertainty"] == pytest.approx(0.1)
    assert checks["guarded"]["coverage_factor"] == 2.0
    assert (checks["guarded"]["decision_rule"], checks["guarded"]["rule_origin"]) == ("guarded", "step")
    assert checks["guarded"]["limit_source"] == "specification: ТУ НПО-01, п. 3.2"
    assert (checks["simple"]["decision_rule"], checks["simple"]["limit_source"]) == ("simple", "provisional")
    states = {s["path"]: s["state"] for s in info["steps"]}
    assert states["guarded"] == ("failed" if guarded == "fail" else "passed")


def test_a_coverage_factor_widens_the_guard_band(store, tmp_path) -> None:
    path = _procedure(tmp_path, _check("guarded", GUARDED + "    coverage_factor: 3\n"))
    _, checks, _ = _run(store, path, 0.38)  # within by 0.12: passes with k = 2, not with k = 3
    assert checks["guarded"]["verdict"] == "conditional"
    assert checks["guarded"]["expanded_uncertainty"] == pytest.approx(0.15)


def test_the_station_chooses_where_the_procedure_does_not(store, tmp_path) -> None:
    path = _procedure(tmp_path, _check("plain", "    source: provisional\n"))
    _, by_default, _ = _run(store, path, 0.45)
    assert (by_default["plain"]["verdict"], by_default["plain"]["rule_origin"]) == ("pass", "default")
    _, by_station, info = _run(store, path, 0.45, NO_INSTRUMENTS + "decision_rule: guarded\n")
    plain = by_station["plain"]
    assert (plain["verdict"], plain["decision_rule"], plain["rule_origin"]) == ("conditional", "guarded", "station")
    assert plain["expanded_uncertainty"] is None
    step = next(s for s in info["steps"] if s["path"] == "plain")
    assert "uncertainty is not known" in step["note"]
    assert rendered(step["note"], step["note_said"], "ru").startswith("неопределённость значения не известна")


def test_the_procedures_rule_goes_before_the_stations(store, tmp_path) -> None:
    path = _procedure(tmp_path, _check("plain", "    source: provisional\n"), "decision_rule: simple\n")
    _, checks, _ = _run(store, path, 0.45, NO_INSTRUMENTS + "decision_rule: guarded\n")
    assert (checks["plain"]["verdict"], checks["plain"]["rule_origin"]) == ("pass", "procedure")


@pytest.mark.parametrize(
    ("extra", "decision_rule", "line", "column", "message"),
    [
        ("", "", 15, 5, "its limits need their source"),
        ("    source: invented\n", "", 22, 13, "a limit's source is 'provisional'"),
        ("    source: [provisional]\n", "", 22, 13, "a limit's source is 'provisional'"),
        ("    source: {datasheet: 'p. 4'}\n", "", 22, 25, "unknown kind of source 'datasheet'"),
        ("    source: {specification: ''}\n", "", 22, 29, "needs its document and clause"),
        (
            "    source: {specification: a, instruction: b}\n",
            "",
            22,
            13,
            "exactly one of specification or instruction",
        ),
        ("    source: provisional\n    rule: strict\n", "", 23, 11, "a decision rule is 'simple'"),
        ("    source: provisional\n    rule: guarded\n", "", 15, 5, "needs the value's standard_uncertainty"),
        ("    source: provisional\n", "decision_rule: guarded\n", 16, 5, "(the procedure's decision_rule)"),
        ("    source: provisional\n", "decision_rule: lenient\n", 5, 16, "a decision rule is 'simple'"),
        ("    source: provisional\n    coverage_factor: 2\n", "", 15, 5, "goes with a standard_uncertainty"),
        (
            "    source: provisional\n    standard_uncertainty: 0.01\n    coverage_factor: 0.5\n",
            "",
            24,
            22,
            "a coverage factor k is a number from 1 to 20",
        ),
    ],
)
def test_the_loader_refuses_a_bad_source_or_rule(tmp_path, extra, decision_rule, line, column, message) -> None:
    path = _procedure(tmp_path, _check("c", extra), decision_rule)
    with pytest.raises(ProcedureError) as raised:
        load(path)
    assert any(
        (where.line, where.column) == (line, column) and message in text for where, text in raised.value.problems
    ), raised.value.problems
    assert f"{path}:{line}:{column}: " in str(raised.value)


def test_the_station_file_refuses_an_unknown_rule() -> None:
    with pytest.raises(ProcedureError) as raised:
        parse_station(NO_INSTRUMENTS + "decision_rule: maybe\n", "station.yaml")
    assert "station.yaml:3:16: a decision rule is 'simple'" in str(raised.value)


def test_every_shipped_limit_is_provisional() -> None:
    procedures = [load(path) for path in shipped_paths()]
    limits = [step for procedure in procedures for step in procedure.walk() if step.kind in ("check", "adjust")]
    assert len(limits) > 10
    assert {step.spec.get("source") for step in limits} == {"provisional"}


QUADRANT = "instruments:\n  quadrant: {driver: manual_quadrant, accuracy_arcsec: 36}\n"


def test_a_hand_read_instruments_stated_accuracy_gives_u(store, tmp_path) -> None:
    """36″ as a limit of error is u = 0.01°/√3; U = 2u guards the limit; with no stated accuracy U is not
    known and the value is a conditional pass."""
    extra = "    source: provisional\n    rule: guarded\n    standard_uncertainty: $accuracy.quadrant_u_deg\n"
    path = _procedure(tmp_path, _check("level", extra))
    station = NO_INSTRUMENTS.replace("instruments: {}\n", QUADRANT)
    u_expanded = 2 * 0.01 / 3**0.5
    _, inside, _ = _run(store, path, 0.5 - u_expanded - 1e-6, station)
    assert inside["level"]["verdict"] == "pass"
    assert inside["level"]["expanded_uncertainty"] == pytest.approx(u_expanded)
    _, edge, _ = _run(store, path, 0.5 - u_expanded + 1e-6, station)
    assert edge["level"]["verdict"] == "conditional"
    _, unknown, _ = _run(store, path, 0.0)
    assert (unknown["level"]["verdict"], unknown["level"]["expanded_uncertainty"]) == ("conditional", None)


def test_accuracy_as_the_certificate_states_it() -> None:
    station = parse_station(
        NO_INSTRUMENTS.replace(
            "instruments: {}\n",
            "instruments:\n  gyrocompass: {driver: manual_gyrocompass, accuracy_arcsec: 18, accuracy_distribution: normal}\n"
            "  dividing_head: {driver: manual_dividing_head, accuracy_arcsec: 18}\n",
        ),
        "station.yaml",
    )
    assert accuracy_u_deg(station) == pytest.approx({"gyrocompass_u_deg": 0.005, "dividing_head_u_deg": 0.005 / 3**0.5})
