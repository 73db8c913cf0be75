"""The step kinds' registry: one object per kind, read alike by the loader, the checker and the engine."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.sim_campaign import Campaign

from app.engine.plan import expand
from app.procedures.loader import load, parse
from app.procedures.nodes import ProcedureError
from app.steps.registry import KINDS
from app.storage.store import Store

SERIES = """\
schema: npo-procedure/1
id: pairs
version: "1"
title: Pairs
instruments: [platform]
steps:
  - id: series
    kind: series
    turns: 1
    speed_dps: 6
    name: eps
  - id: first_pair
    kind: check
    value: $eps.{field}
    nominal: 0
    tolerance: 360
    source: provisional
"""


def test_every_registered_kind_is_documented() -> None:
    documented = Path(__file__).resolve().parents[2] / "docs" / "procedures.md"
    text = documented.read_text(encoding="utf-8")
    shipped = {"instruction", "entry", "set", "measure", "series", "compute", "check", "adjust", "loop", "procedure"}
    assert shipped <= set(KINDS)
    assert [name for name in KINDS if f"| `{name}` |" not in text] == []


@pytest.mark.parametrize("field", ["pair_1_deg", "pair_12_deg", "u_deg", "harmonic_deg"])
def test_a_series_field_the_handler_stores_may_be_referred_to(tmp_path: Path, field: str) -> None:
    path = tmp_path / "pairs.yaml"
    path.write_text(SERIES.format(field=field), encoding="utf-8")
    assert load(path).id == "pairs"


@pytest.mark.parametrize("field", ["pair_0_deg", "pair_x_deg", "pair__deg", "pairs_deg"])
def test_a_field_no_handler_stores_is_refused(tmp_path: Path, field: str) -> None:
    path = tmp_path / "pairs.yaml"
    path.write_text(SERIES.format(field=field), encoding="utf-8")
    with pytest.raises(ProcedureError, match=rf"has no field '{field}'; its fields are .*pair_N_deg"):
        load(path)


def test_every_value_a_handler_stores_is_accepted_by_the_checker(sim_campaign: Campaign) -> None:
    """Each value a real run stored under a step's name is one its kind says it produces."""
    seen: dict[str, int] = {}
    with Store(sim_campaign.db) as store:
        for run_id in sim_campaign.ids.values():
            row = store.run_row(run_id)
            procedure = parse(row["procedure_text"], row["procedure_path"])
            measured = store.final_measurements(run_id)
            for occurrence in expand(procedure, store.show_run(run_id)["parameters"]):
                step = occurrence.step
                produced = KINDS[step.kind].produces(step)
                name = step.spec.get("name")
                if produced is None or not name:
                    continue
                for stored in measured.get(occurrence.path, {}):
                    if stored == name:
                        assert produced.main, f"{occurrence.path}: ${name} is stored but refused"
                    else:
                        field = stored.removeprefix(f"{name}.")
                        assert stored.startswith(f"{name}.") and produced.has(field), (
                            f"{occurrence.path} ({step.kind}) stores {stored}, which the checker refuses"
                        )
                    seen[step.kind] = seen.get(step.kind, 0) + 1
    assert set(seen) >= {"entry", "set", "measure", "series", "compute", "adjust"}, seen
