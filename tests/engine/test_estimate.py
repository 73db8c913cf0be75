"""The rotation a plan will take, before it runs: the series of its loops, of the stages a campaign
includes, at the parameters given; and a loop over a parameter that holds one number."""

from __future__ import annotations

import pytest

from app.cli.run import procedure_path
from app.engine.estimate import rotation_estimate
from app.engine.plan import expand, parameters_of
from app.procedures.loader import load


def test_stage2_turns_its_matrix_of_series() -> None:
    stage2 = load(procedure_path("stage2_eps_n"))
    estimate = rotation_estimate(stage2, {})
    # at each of 4 settings of the dividing head 2 speeds × 2 delays × 2 noise levels × 2 repeats, 2 turns
    # each way: 8 at 3 °/s, 8 at 6 °/s
    assert estimate.series == 4 * 16
    assert estimate.rotation_s == pytest.approx(4 * (8 * 2 * 720 / 3 + 8 * 2 * 720 / 6))
    assert rotation_estimate(stage2, {"azimuths_deg": [0]}).rotation_s == pytest.approx(estimate.rotation_s / 4)
    assert rotation_estimate(stage2, {"turns": 1}).rotation_s == pytest.approx(estimate.rotation_s / 2)
    plan = expand(stage2, parameters_of(stage2, {"turns": 1}))
    assert {o.loops[-1].bindings["turns_each_way"] for o in plan if len(o.loops) == 2} == {1}, "one number, one value"


def test_a_campaign_counts_the_stages_it_includes_with_what_it_passes_them() -> None:
    campaign = load(procedure_path("campaign"))
    stage2, stage3 = (load(procedure_path(name)) for name in ("stage2_eps_n", "stage3_kpa5"))
    whole = rotation_estimate(campaign, {})
    parts = [rotation_estimate(stage2, {"turns": 2, "repeats": 1}), rotation_estimate(stage3, {"turns": 2})]
    assert whole.series == sum(p.series for p in parts) and whole.series > 16
    assert whole.rotation_s == pytest.approx(sum(p.rotation_s for p in parts))
    assert rotation_estimate(campaign, {"turns": 1}).rotation_s == pytest.approx(whole.rotation_s / 2)
    assert rotation_estimate(load(procedure_path("stage1_calibration")), {}).series == 0
