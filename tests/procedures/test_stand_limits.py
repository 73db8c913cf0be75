"""`npo validate` refuses a stage-3 position beyond the method's tilt limit or the KPA-5 stand's ranges,
naming the file, line and column of the value; at the limit itself the procedure stands."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.cli.main import main
from app.errors import NpoError
from app.procedures.loader import load
from app.procedures.nodes import ProcedureError
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import parse_station
from app.storage.store import Store
from drivers.operator import ScriptedOperator

PROCEDURE = """\
schema: npo-procedure/1
id: positions
version: "1"
title: {{ru: Положения, en: Positions}}
instruments: [stand]
parameters:
  psi_values: {{value: {psi}}}
  theta_values: {{value: {theta}}}
  phi_values: {{value: {phi}}}
{extra}steps:
  - id: positions
    kind: loop
    matrix: {{psi_deg: $psi_values, theta_deg: $theta_values, phi_deg: $phi_values}}
    steps:
      - id: stand
        kind: set
        instrument: stand
        action: position
        args: {{psi_deg: $psi_deg, theta_deg: $theta_deg, phi_deg: $phi_deg}}
"""


def write(tmp_path: Path, psi="[0]", theta="[0]", phi="[0]", extra="") -> Path:
    path = tmp_path / "positions.yaml"
    path.write_text(PROCEDURE.format(psi=psi, theta=theta, phi=phi, extra=extra), encoding="utf-8")
    return path


def test_at_the_tilt_limit_the_procedure_stands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, theta="[-20, 0, 20]", phi="[-20, 20]")
    load(path)
    assert main(["validate", str(path)]) == 0  # at ±20° exactly `npo validate` accepts it; 20.5° below does not
    assert "beyond the method's tilt limit" not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("where", "values", "line", "words"),
    [
        ("theta", "[0, 20.5]", 8, "Θ = 20.5° is beyond the method's tilt limit ±20° (tilt_limit_deg)"),
        ("phi", "[-21]", 9, "Φ = -21° is beyond the method's tilt limit ±20°"),
        ("theta", "[41]", 8, "Θ = 41° is outside the KPA-5 range -40…40°"),
        ("phi", "[-50.5]", 9, "Φ = -50.5° is outside the KPA-5 range -50…50°"),
        ("psi", "[0, 361]", 7, "Ψ = 361° is outside the KPA-5 range 0…360°"),
        ("psi", "[-1]", 7, "Ψ = -1° is outside the KPA-5 range 0…360°"),
    ],
)
def test_beyond_a_limit_npo_validate_names_the_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str, values: str, line: int, words: str
) -> None:
    path = write(tmp_path, **{where: values})
    with pytest.raises(ProcedureError):
        load(path)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:{line}:" in err and words in err and "Traceback" not in err


def test_the_procedure_states_its_own_tilt_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    load(write(tmp_path, theta="[25]", extra="  tilt_limit_deg: {value: 25}\n"))
    path = write(tmp_path, theta="[25.5]", extra="  tilt_limit_deg: {value: 25}\n")
    assert main(["validate", str(path)]) == 2
    assert "Θ = 25.5° is beyond the method's tilt limit ±25°" in capsys.readouterr().err


def test_the_shipped_stage3_keeps_within_the_limits_and_a_run_given_more_is_refused(tmp_path: Path) -> None:
    stage3 = load(procedure_path("stage3_kpa5"))
    station = parse_station(
        "site: {latitude_deg: 55.75}\ninstruments:\n  stand: {driver: manual_stand}\n", "station.yaml"
    )
    with Store(tmp_path / "npo.sqlite") as store:
        session = Session(
            store, Bench(station, ScriptedOperator([]), "en"), calibration_override="a test of the limits"
        )
        with pytest.raises(NpoError, match="Θ = 30° is beyond the method's tilt limit ±20°"):
            session.start(stage3, "SN-1", "op", {"theta_values": [0, 30]})
        assert store.list_runs() == []
