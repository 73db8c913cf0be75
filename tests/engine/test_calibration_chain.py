"""The calibration chain on a real results database: stage 3 converts its voltages with the device's
latest passed stage-1 calibration, refuses to start without one (or with one too old) unless the
operator overrides with a written reason, and records which calibration it took."""

from __future__ import annotations

import datetime as dt
import html
import json
import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from support.engine_support import NO_INSTRUMENTS
from support.scripts import foreign

from app.calibration_chain import CalibrationRefused, calibration_for
from app.cli.main import main
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.reports import registry
from app.reports.protocol import build
from app.reports.render import render_html
from app.session import Bench, Session
from app.station import load_station, parse_station
from app.storage.store import Store, inserted
from app.web.console import Console
from app.web.server import create_app
from drivers.sim.bench import SimulatedBench

ONE_POSITION = {"psi_values": [45], "theta_values": [15], "phi_values": [-15]}
DEVICE = "НПО-021"


def session_on(simulator: SimulatedBench, tmp_path: Path, store: Store, override: str | None = None) -> Session:
    station = load_station(simulator.write_station(tmp_path / "station.yaml"))
    return Session(store, Bench(station, simulator.simulated_operator(), "en"), calibration_override=override)


def stage3_values(store: Store, run_id: int) -> dict[str, float]:
    return {m["name"]: m["value"] for m in store.show_run(run_id)["measurements"] if m["value"] is not None}


def test_stage3_is_refused_without_a_calibration_and_takes_the_one_stage1_made(tmp_path: Path, store: Store) -> None:
    stage1, stage3 = load(procedure_path("stage1_calibration")), load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=21) as simulator:
        session = session_on(simulator, tmp_path, store)
        with pytest.raises(CalibrationRefused, match=f"device {DEVICE} has no passed stage-1 calibration"):
            session.start(stage3, DEVICE, "Simulated", ONE_POSITION)
        assert store.list_runs() == []  # refused before anything was recorded
        calibration_run = session.start(stage1, DEVICE, "Simulated")
        assert session.run(stage1, calibration_run).status == "passed"
        run_id = session.start(stage3, DEVICE, "Simulated", ONE_POSITION)
        assert session.run(stage3, run_id).status == "passed"
        session.bench.close()
    shown = store.show_run(run_id)
    assert (shown["calibration_run_id"], shown["calibration_override"]) == (calibration_run, None)
    left = {
        (r["sensor"], r["quantity"]): r["value"]
        for r in store.calibration_records(calibration_run)
        if r["phase"] == "after"
    }
    values = stage3_values(store, run_id)
    # a = (U − zero)/K_a with stage 1's values as left, not the nominal 0.5 V/(m/s²) and no zero
    for axis, reading in (("x", "positions[1].u_x"), ("y", "positions[1].u_y")):
        u = next(m["value"] for m in shown["measurements"] if m["step_path"] == reading and "." not in m["name"])
        expected = (u - left[(f"accel_{axis}", "zero")]) / left[(f"accel_{axis}", "scale")]
        assert values[f"tilt.a_{axis}_ms2"] == pytest.approx(expected, rel=1e-12)
        assert values[f"tilt.a_{axis}_ms2"] != pytest.approx(u / 0.5, rel=1e-9)


def test_the_json_of_a_run_names_its_calibration(tmp_path: Path, store: Store, capsys) -> None:
    stage3 = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=22, trimmed=True) as simulator:
        session = session_on(simulator, tmp_path, store, override="stage 1 is run tomorrow; a check of the stand only")
        run_id = session.start(stage3, DEVICE, "Simulated", {"psi_values": [0], "theta_values": [0], "phi_values": [0]})
        assert session.run(stage3, run_id).status == "passed"
        session.bench.close()
    assert main(["runs", "show", str(run_id), "--db", str(store.path), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["calibration_run_id"] is None
    assert shown["calibration_override"] == "stage 1 is run tomorrow; a check of the stand only"
    warnings = [e["message"] for e in shown["log"] if e["kind"] == "warning"]
    assert any("overridden by the operator: stage 1 is run tomorrow" in w for w in warnings)
    record = registry.issue(store, [run_id], dt.date(2026, 12, 1))
    protocol = build(store, record)
    en, ru = (html.unescape(render_html(protocol, lang).decode("utf-8")) for lang in ("en", "ru"))
    assert "The device has no stage-1 calibration: the voltages converted with the nominal K_a and no zero" in en
    assert "reason: “stage 1 is run tomorrow; a check of the stand only”" in en
    assert "причина: «stage 1 is run tomorrow; a check of the stand only»" in ru


def _stored_calibration(store: Store, device: str, created: str, status: str = "passed") -> int:
    """A stage-1 run's record as the engine leaves it: a run, a step, its calibrations (phase after)."""
    with store.write() as conn:
        found = conn.execute("SELECT id FROM devices WHERE serial = ?", (device,)).fetchone()
        device_id = found[0] if found else inserted(conn, "INSERT INTO devices (serial) VALUES (?)", (device,))
        procedure_id = inserted(
            conn,
            "INSERT INTO procedures (name, version, title, text, sha256) VALUES ('stage1_calibration', '1.0', "
            "'Stage 1', '', ?)",
            (f"{device}-{created}-{status}",),
        )
        site_id = inserted(
            conn,
            "INSERT INTO sites (name, latitude_deg, gravity_model, g_ms2) VALUES (?, 55.75, 'seed', 9.8)",
            (f"lab of {device}-{created}-{status}",),
        )
        run_id = inserted(
            conn,
            "INSERT INTO runs (procedure_id, device_id, site_id, operator, station, latitude_deg, g_ms2, "
            "software_version, started, finished, status) VALUES (?, ?, ?, 'op', 's', 55.75, 9.8, 'x', ?, ?, ?)",
            (procedure_id, device_id, site_id, created, created, status),
        )
        step_id = inserted(
            conn,
            "INSERT INTO steps (run_id, path, kind, state, started) VALUES (?, 'axx_after', 'compute', 'passed', ?)",
            (run_id, created),
        )
        for sensor, quantity, value in (
            ("accel_x", "zero", 0.001),
            ("accel_x", "scale", 0.501),
            ("accel_y", "zero", -0.002),
            ("accel_y", "scale", 0.499),
        ):
            conn.execute(
                "INSERT INTO calibrations (run_id, step_id, device_id, sensor, quantity, phase, value, unit, created) "
                "VALUES (?, ?, ?, ?, ?, 'after', ?, '', ?)",
                (run_id, step_id, device_id, sensor, quantity, value, created),
            )
    return run_id


WANTED = frozenset({"accel_x_zero_v", "accel_x_scale_v_per_ms2", "accel_y_zero_v", "accel_y_scale_v_per_ms2"})


def test_the_validity_rule_at_its_edge_and_the_override(store: Store) -> None:
    made = _stored_calibration(store, "SN-1", "2026-01-01T10:00:00+00:00")
    at_edge = calibration_for(store, "SN-1", WANTED, {}, validity_days=30, today=dt.date(2026, 1, 31))
    assert (at_edge.run_id, at_edge.values["accel_x_scale_v_per_ms2"], at_edge.override) == (made, 0.501, None)
    with pytest.raises(CalibrationRefused, match=r"device SN-1: .*\(run \d+ of 2026-01-01\) is 31 days old, beyond"):
        calibration_for(store, "SN-1", WANTED, {}, validity_days=30, today=dt.date(2026, 2, 1))
    overridden = calibration_for(
        store, "SN-1", WANTED, {}, validity_days=30, today=dt.date(2026, 2, 1), override="  recalibration booked  "
    )
    assert (overridden.run_id, overridden.override) == (made, "recalibration booked")
    with pytest.raises(CalibrationRefused):  # a blank reason is no reason
        calibration_for(store, "SN-1", WANTED, {}, validity_days=30, today=dt.date(2026, 2, 1), override="  ")
    assert calibration_for(store, "SN-1", WANTED, {}, validity_days=None, today=dt.date(2030, 1, 1)).run_id == made


def test_the_latest_passed_calibration_is_taken_and_a_failed_one_never(store: Store) -> None:
    older = _stored_calibration(store, "SN-2", "2026-01-01T10:00:00+00:00")
    _stored_calibration(store, "SN-2", "2026-01-05T10:00:00+00:00", status="failed")
    _stored_calibration(store, "SN-3", "2026-01-06T10:00:00+00:00")  # another device's
    assert calibration_for(store, "SN-2", WANTED, {}, validity_days=None).run_id == older
    newer = _stored_calibration(store, "SN-2", "2026-01-07T10:00:00+00:00")
    assert calibration_for(store, "SN-2", WANTED, {}, validity_days=None).run_id == newer


def test_what_is_missing_is_named(store: Store) -> None:
    _stored_calibration(store, "SN-4", "2026-01-01T10:00:00+00:00")
    with pytest.raises(CalibrationRefused, match="lacks dus_y_scale_dph_per_v, which this procedure takes"):
        calibration_for(store, "SN-4", WANTED | {"dus_y_scale_dph_per_v"}, {}, validity_days=None)
    with pytest.raises(CalibrationRefused, match="no nominal accel_scale_v_per_ms2 to take for accel_x_scale"):
        calibration_for(store, "SN-5", WANTED, {}, validity_days=None, override="no stage 1 yet")
    nominal = calibration_for(store, "SN-5", WANTED, {"accel_scale_v_per_ms2": 0.5}, validity_days=None, override="x")
    assert nominal.run_id is None
    assert nominal.values == {
        "accel_x_scale_v_per_ms2": 0.5,
        "accel_y_scale_v_per_ms2": 0.5,
        "accel_x_zero_v": 0.0,
        "accel_y_zero_v": 0.0,
    }


def test_the_refusal_is_said_in_the_runs_language_at_the_terminal(tmp_path: Path, capsys) -> None:
    station = tmp_path / "station.yaml"
    station.write_text(NO_INSTRUMENTS, encoding="utf-8")
    database = tmp_path / "npo.sqlite"
    command = ["run", "stage3_kpa5", "--station", str(station), "--db", str(database), "--device", DEVICE]
    assert main([*command, "--operator", "Иванов", "--lang", "ru"]) == 2
    said = capsys.readouterr().err.splitlines()[-1]
    assert f"у изделия {DEVICE} в этой базе нет пройденной калибровки (этап 1): сначала выполните этап 1" in said
    assert not foreign(said.removeprefix("npo: "), "ru")
    assert main([*command, "--operator", "Ivanov", "--lang", "en"]) == 2
    assert "has no passed stage-1 calibration in this database: run stage 1 first" in capsys.readouterr().err


def test_the_refusal_is_said_in_the_consoles_language(tmp_path: Path) -> None:
    console = Console(tmp_path / "npo.sqlite", parse_station(NO_INSTRUMENTS, "test-station.yaml"), False, lang="ru")
    with TestClient(create_app(console), base_url="http://127.0.0.1:8000", follow_redirects=False) as client:
        csrf = re.search(r'name="csrf_token" value="([^"]+)"', client.get("/start").text)
        assert csrf is not None
        form = {"csrf_token": csrf[1], "procedure": "stage3_kpa5", "device": DEVICE, "operator": "Иванов"}
        refused = client.post("/start", data=form)
    assert refused.status_code == 400
    page = html.unescape(refused.text)
    assert "нет пройденной калибровки (этап 1): сначала выполните этап 1 или начните с письменно указанной" in page
    assert "run stage 1 first" not in page
