"""Stage 2 at the dividing head's four default settings on a simulator with a tilted platform axis and a
mirror off its stated offset: the protocol's separation finds both, each where the physics puts it —
the mirror in the part that stays, the tilt in the part that turns."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.reports.runs import load_stage_run
from app.reports.sections.stage2 import stage2
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench

TILT_DEG, TILT_TOWARD_DEG = 0.12, 30.0
MIRROR_ERROR_DEG = 0.2
"""The mirror's normal truly at 90.2° from the platform's X_П; the station states 90°."""
TOLERANCE_DEG = 0.02
"""The gyrocompass's 10″ (σ) per sighting, the series' few arc-seconds and their spread over the
delays, over four azimuths: the parts' u is about 0.004° (U about 0.01°), so this is five of them; the
separation's first-order model errs by tilt² (8·10⁻⁵°)."""


@pytest.mark.slow
def test_a_tilted_axis_turns_with_the_azimuth_and_a_mirror_offset_stays(tmp_path: Path, store: Store) -> None:
    procedure = load(procedure_path("stage2_eps_n"))
    with SimulatedBench(seed=12, trimmed=True) as simulator:
        model = simulator.model
        model.axis_tilt_deg, model.axis_tilt_azimuth_deg = TILT_DEG, TILT_TOWARD_DEG
        model.mirror_offset_deg = 90.0 + MIRROR_ERROR_DEG
        latitude = model.latitude_deg
        bench = Bench(
            load_station(simulator.write_station(tmp_path / "station.yaml")), simulator.simulated_operator(), "en"
        )
        session = Session(store, bench)
        parameters = {"speeds_dps": [6.0], "delays_s": [0.0, 0.5], "noise_levels_v": [0.002], "repeats": 1}
        run_id = session.start(procedure, "SN-12", "Simulated", parameters)
        result = session.run(procedure, run_id)
        head_angles = [step["path"] for step in store.show_run(run_id)["steps"] if step["path"].endswith(".head")]
        bench.close()
    assert result.status == "passed", result.counts
    assert head_angles == [f"azimuths[{k}].head" for k in range(1, 5)]
    data = stage2(load_stage_run(store, run_id))
    assert [a.head_deg for a in data.azimuths] == [0.0, 90.0, 180.0, 270.0]
    assert [a.n for a in data.azimuths] == [2, 2, 2, 2]
    references = [a.reference_deg for a in data.azimuths]
    assert all(r is not None for r in references)
    # the device turned by the head: the references (Ψ at each setting, the mirror's error included) 90° apart
    for before, after in itertools.pairwise(references):
        assert (after - before) % 360.0 == pytest.approx(90.0, abs=TOLERANCE_DEG)  # type: ignore[operator]
    separation, tilt = data.separation, data.axis_tilt
    assert separation is not None and separation.separated and tilt is not None
    assert separation.constant is not None and separation.constant.expanded_u_deg < TOLERANCE_DEG
    # Ψ_ref = A − ε − 90° is off by +0.2°, so every error by −0.2°: the part that stays
    assert separation.constant.value_deg == pytest.approx(-MIRROR_ERROR_DEG, abs=TOLERANCE_DEG)
    # four settings 90° apart: the plain mean is c but for the azimuths' unequal weights
    assert separation.mean.value_deg == pytest.approx(separation.constant.value_deg, abs=0.1 * TOLERANCE_DEG)
    # the tilt, fixed in the device, in the part that turns: amplitude tan φ0 times the tilt
    assert separation.amplitude_deg == pytest.approx(math.tan(math.radians(latitude)) * TILT_DEG, abs=TOLERANCE_DEG)
    assert tilt.toward_x.value_deg == pytest.approx(
        TILT_DEG * math.cos(math.radians(TILT_TOWARD_DEG)), abs=TOLERANCE_DEG
    )
    assert tilt.toward_y.value_deg == pytest.approx(
        TILT_DEG * math.sin(math.radians(TILT_TOWARD_DEG)), abs=TOLERANCE_DEG
    )
    residuals = [a.residual_deg for a in data.azimuths]
    assert all(r is not None and abs(r) < 1.5 * TOLERANCE_DEG for r in residuals), residuals
    # each azimuth's own error is the sum of both, the turning part's sign changing between opposite settings
    turning = [a.turning_deg for a in data.azimuths]
    assert turning[0] * turning[2] < 0 and turning[1] * turning[3] < 0  # type: ignore[operator]
