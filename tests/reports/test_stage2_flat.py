"""A stage-2 run recorded with the procedure of before the head's azimuths (stage2_flat_1.0.yaml: the
shipped stage 2 of before its series were repeated at several settings of the dividing head — one
sighting, then the conditions' loop at the top) still renders its section: the series and the
per-condition table it had, one sighting, and no separation of the error's parts, saying why."""

from __future__ import annotations

import datetime as dt
import html
from pathlib import Path

from app.procedures.loader import load
from app.reports import registry
from app.reports.protocol import build
from app.reports.render import render_html
from app.reports.runs import load_stage_run
from app.reports.sections.stage2 import stage2
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench

FLAT = Path(__file__).with_name("stage2_flat_1.0.yaml")


def test_a_flat_stage2_run_renders_its_series_without_the_separation(tmp_path: Path) -> None:
    store = Store(tmp_path / "npo.sqlite")
    procedure = load(FLAT)
    assert procedure.version == "1.0" and not any(step.id == "azimuths" for step in procedure.steps)
    with SimulatedBench(seed=4, trimmed=True) as simulator:
        bench = Bench(
            load_station(simulator.write_station(tmp_path / "station.yaml")), simulator.simulated_operator(), "en"
        )
        session = Session(store, bench)
        parameters = {"speeds_dps": [6.0], "delays_s": [0.0, 0.5], "noise_levels_v": [0.002], "repeats": 2, "turns": 1}
        run_id = session.start(procedure, "SN-4", "Simulated", parameters)
        assert session.run(procedure, run_id).status == "passed"
        bench.close()
    data = stage2(load_stage_run(store, run_id))
    assert data.flat and data.separation is None and data.axis_tilt is None
    assert len(data.series) == 4 and all(s.error_deg is not None and s.verdict == "pass" for s in data.series)
    assert all(s.reference_deg is not None and s.budget is not None for s in data.series)
    assert [(c.delay_s, c.n) for c in data.conditions] == [(0.0, 2), (0.5, 2)]
    (sighting,) = data.azimuths
    assert sighting.head_deg is None and sighting.reference_deg == data.series[0].reference_deg and sighting.n == 4
    assert data.verdict == "pass"
    protocol = build(store, registry.issue(store, [run_id], dt.date(2026, 12, 16)))
    en, ru = (html.unescape(render_html(protocol, lang).decode("utf-8")) for lang in ("en", "ru"))
    assert "recorded with stage 2's procedure of before the series were repeated at several settings" in en
    assert "записан по методике этапа 2 до повторения серий при нескольких установках" in ru
    assert en.count('<td class="c">4</td>') >= 1  # the fourth series' row
    assert "fitted with its first harmonic" not in en  # no separation, and no note on one
