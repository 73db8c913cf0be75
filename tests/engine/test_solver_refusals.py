"""The solver's refusals in the reader's language: `app.maths` raises them with a code and their figures
(it imports nothing of the catalogue), the step that catches one records it by key, and the protocol's
deviations say it in the protocol's language, a Russian one with decimal commas and no English left.

The tilt's refusals happen on the simulator, in a stage-3 run whose accelerometer scale (taken as
nominal, under an override) is too small for what the accelerometers read; the azimuth's, on inputs
where the seed's system refuses, through the compute step a stage-3 run solves with, on a real store."""

from __future__ import annotations

import datetime as dt
import html
import re
from pathlib import Path

import pytest
from support.engine_support import NO_INSTRUMENTS
from support.scripts import foreign

from app.engine.refusals import SAID
from app.maths import attitude, eps_n
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.reports import registry
from app.reports.protocol import build
from app.reports.render import render_html
from app.session import Bench, Session
from app.station import load_station, parse_station
from app.storage.store import Store
from drivers.operator import ScriptedOperator
from drivers.sim.bench import SimulatedBench

MATHS = Path(attitude.__file__).parent
OVERRIDE = "a test of the solver's refusals, not of the device"


def deviations(store: Store, run_id: int) -> dict[str, dict[str, str]]:
    """lang → the failed step's path → the reason its protocol gives, as a reader reads it."""
    record = registry.issue(store, [run_id], dt.date(2026, 12, 1))
    protocol = build(store, record)
    found: dict[str, dict[str, str]] = {}
    for lang in ("ru", "en"):
        page = render_html(protocol, lang).decode("utf-8")
        rows = re.findall(
            r'<tr><td class="c">\d+</td><td>[^<]*<br><span class="muted">([^<]*)</span></td><td class="c">\d+</td><td class="c">[^<]*</td><td>(.*?)</td>',
            page,
            re.S,
        )
        found[lang] = {path: " ".join(html.unescape(re.sub(r"<[^>]+>", " ", why)).split()) for path, why in rows}
    return found


def test_every_code_the_solver_raises_is_said_by_the_catalogue() -> None:
    raised = {
        code for path in MATHS.glob("*.py") for code in re.findall(r'\bcode="(\w+)"', path.read_text(encoding="utf-8"))
    }
    assert {"pole", "ambiguous", "no_pair", "tilt_beyond_g"} <= raised
    assert raised == {code for _, code in SAID}


@pytest.mark.parametrize(
    ("scale_v_per_ms2", "english", "russian"),
    [
        (0.05, "|a_x| = ", "показание акселерометра X по модулю ("),
        (0.15, "a_x and a_y together (√(a_x² + a_y²) = ", "ускорения по осям X и Y вместе ("),
    ],
)
def test_a_stage3_tilt_the_readings_cannot_give_reads_in_the_protocols_language(
    tmp_path: Path, store: Store, scale_v_per_ms2: float, english: str, russian: str
) -> None:
    """Θ = 15°, Φ = −15°: a 0.05 V/(m/s²) scale makes a_x alone exceed g, a 0.15 one a_x and a_y together."""
    procedure = load(procedure_path("stage3_kpa5"))
    parameters = {
        "psi_values": [45],
        "theta_values": [15],
        "phi_values": [-15],
        "accel_scale_v_per_ms2": scale_v_per_ms2,
    }
    with SimulatedBench(seed=41, trimmed=True, lang="ru") as simulator:
        station = load_station(simulator.write_station(tmp_path / "station.yaml"))
        bench = Bench(station, simulator.simulated_operator(lang="ru"), "ru")
        session = Session(store, bench, calibration_override=OVERRIDE)
        run_id = session.start(procedure, "SN-TILT", "Симулятор", parameters)
        assert session.run(procedure, run_id).status == "failed"
        bench.close()
    step = next(s for s in store.show_run(run_id)["steps"] if s["path"].endswith(".tilt"))
    assert step["state"] == "failed" and step["error"].startswith("tilt: " + russian)
    said = deviations(store, run_id)
    ru = next(why for path, why in said["ru"].items() if path.endswith(".tilt"))
    en = next(why for path, why in said["en"].items() if path.endswith(".tilt"))
    assert ru.startswith("tilt: " + russian) and "м/с²" in ru and re.search(r"\d,\d", ru), ru
    assert not foreign(ru.removeprefix("tilt: "), "ru"), ru
    assert en.startswith("tilt: " + english) and "m/s²" in en and not re.search(r"\d,\d", en), en


AZIMUTHS = """\
schema: npo-procedure/1
id: solver_refusals
version: "1.0"
title: {ru: "Отказы решателя", en: "The solver's refusals"}
steps:
"""
REFUSED = {
    # code: (Θ, Φ, εN, φ0), the first point of a grid where the seed's system refuses so
    "opposite": (-60, -60, 0, 55.75),
    "no_root": (-60, -60, 15, 55.75),
    "ambiguous": (-60, -60, 120, 55.75),
    "ill_conditioned": (-60, -50, 120, 55.75),
    "root_projection_low": (-30, -15, 0, 55.75),
    "pole": (-60, -60, 45, 89.9999999),
}
RUSSIAN = {
    "opposite": "ни один азимут не согласуется с входными данными",
    "no_root": "ни один азимут не согласуется с Θ = -60,0000°, Φ = -60,0000°, εN = 15,0000° при φ0 = 55,7500°",
    "ambiguous": "азимут неоднозначен: системе удовлетворяют и ",
    "ill_conditioned": "Ψ здесь плохо обусловлен: dΨ/dεN = ",
    "root_projection_low": "проекция скорости вращения Земли на плоскость XY при Ψ = ",
    "pole": "уравнение для Ψ вырождается",
}
ENGLISH = {
    "opposite": "no azimuth is consistent with these inputs",
    "no_root": "no azimuth is consistent with Θ = -60.0000°, Φ = -60.0000°, εN = 15.0000° at φ0 = 55.7500°",
    "ambiguous": "ambiguous azimuth: both ",
    "ill_conditioned": "Ψ is ill-conditioned here: dΨ/dεN = ",
    "root_projection_low": "the Earth-rate projection on the XY plane implied by Ψ = ",
    "pole": "the equation for Ψ degenerates",
}


def test_the_azimuths_refusals_read_in_the_protocols_language(tmp_path: Path, store: Store) -> None:
    steps = "".join(
        f"  - id: {code}\n    kind: compute\n    function: azimuth\n"
        f"    inputs: {{theta_deg: {theta}, phi_deg: {phi}, eps_n_deg: {eps}, lat_deg: {lat}}}\n    name: {code}\n"
        for code, (theta, phi, eps, lat) in REFUSED.items()
    )
    path = tmp_path / "solver_refusals.yaml"
    path.write_text(AZIMUTHS + steps, encoding="utf-8")
    procedure = load(path)
    for theta, phi, eps, lat in REFUSED.values():
        with pytest.raises(attitude.AttitudeError):
            attitude.azimuth_from(theta, phi, eps, lat)
    operator = ScriptedOperator(lambda question: "1", lang="ru")  # go on to the next step
    session = Session(store, Bench(parse_station(NO_INSTRUMENTS, "test-station.yaml"), operator, "ru"))
    run_id = session.start(procedure, "SN-PSI", "Тестер")
    session.run(procedure, run_id)
    states = {s["path"]: (s["state"], s["error"]) for s in store.show_run(run_id)["steps"]}
    said = deviations(store, run_id)
    for code in REFUSED:
        assert states[code][0] == "failed"
        assert states[code][1].startswith(f"azimuth: {RUSSIAN[code]}"), states[code]
        assert said["ru"][code].startswith(f"azimuth: {RUSSIAN[code]}"), said["ru"][code]
        assert not foreign(said["ru"][code].removeprefix("azimuth: "), "ru"), said["ru"][code]
        assert said["en"][code].startswith(f"azimuth: {ENGLISH[code]}"), said["en"][code]


def test_a_series_without_a_pair_is_said_by_key() -> None:
    from app.engine.refusals import reason_of
    from drivers.texts import render

    with pytest.raises(eps_n.EpsNError) as refused:
        eps_n.eps_n_from_events([eps_n.Event("fwd", "up", 10.0), eps_n.Event("rev", "up", 20.0)])
    assert str(refused.value) == "direction fwd has no complete up/down pair of comparator events"
    assert (
        render(reason_of(refused.value), "en") == "direction forward has no complete up/down pair of comparator events"
    )
    assert render(reason_of(refused.value), "ru").startswith("в направлении «вперёд» нет полной пары")
