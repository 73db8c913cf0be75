"""The shipped procedures on the simulator, every instrument step kind over its real transport."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from app.engine.events import RunEvent, SeriesProgressed
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench
from drivers.sim.modbus_server import FaultPlan

SMALL_STAGE3 = {"psi_values": [0, 135, 270], "theta_values": [-15, 15], "phi_values": [0, 15]}


def simulated_session(tmp_path: Path, simulator: SimulatedBench, store: Store, **operator_options) -> Session:
    """Stage 3 on its own takes the nominal K_a under an override: these are tests of the runs, not of
    the calibration chain (tests/engine/test_calibration_chain.py)."""
    station_file = simulator.write_station(tmp_path / "station.yaml")
    bench = Bench(load_station(station_file), simulator.simulated_operator(**operator_options), "en")
    return Session(store, bench, calibration_override="a test of the runs on the simulator, not of the device")


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


def measurements(store: Store, run_id: int, suffix: str) -> list[dict]:
    return [m for m in store.show_run(run_id)["measurements"] if m["name"].endswith(suffix)]


def test_stage3_agrees_with_the_stand_within_the_simulated_errors(tmp_path: Path, store: Store) -> None:
    procedure = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=3, trimmed=True) as simulator:
        session = simulated_session(tmp_path, simulator, store)
        run_id = session.start(procedure, "SN-3", "Simulated", SMALL_STAGE3)
        result = session.run(procedure, run_id)
        session.bench.close()
    assert result.status == "passed", result.counts
    # Verniers ±3′ (Ψ) and ±6′ (Θ, Φ) as uniform errors, plus the series' noise for Ψ.
    psi = [m["value"] for m in measurements(store, run_id, "psi_error_deg") if m["verdict"]]
    theta = [m["value"] for m in measurements(store, run_id, "theta_error_deg") if m["verdict"]]
    assert len(psi) == len(theta) == 12
    assert max(abs(v) for v in theta) < 6 / 60 + 0.02
    assert max(abs(v) for v in psi) < 0.3
    assert any(abs(v) > 0.005 for v in theta), "the stand's vernier error should show"
    shown = store.show_run(run_id)
    assert {i["name"] for i in shown["instruments"]} == {"voltmeter_x", "voltmeter_y", "sa1", "platform", "stand"}
    series = [s for s in shown["steps"] if s["kind"] == "series"]
    counts = [len(store.series_events(s["id"])) for s in series]
    assert all(count >= 7 for count in counts), counts
    raw = next(s for s in shown["steps"] if s["path"] == "positions[1].u_x")
    assert len(store.readings(raw["id"], "voltmeter_x")) == 10


def test_stage1_trims_every_channel_to_nominal(tmp_path: Path, store: Store) -> None:
    procedure = load(procedure_path("stage1_calibration"))
    with SimulatedBench(seed=4) as simulator:
        session = simulated_session(tmp_path, simulator, store)
        run_id = session.start(procedure, "SN-4", "Simulated")
        result = session.run(procedure, run_id)
        session.bench.close()
    assert result.status == "passed", result.counts
    rows = store.conn.execute(
        "SELECT sensor, quantity, phase, value FROM calibrations WHERE run_id = ?", (run_id,)
    ).fetchall()
    cal = {(r["sensor"], r["quantity"], r["phase"]): r["value"] for r in rows}
    assert len(cal) == 16
    # Before: the simulated device's defects (zero +35 mV, scale +1.2 % on accelerometer X, …).
    assert cal[("accel_x", "zero", "before")] == pytest.approx(0.035, abs=0.002)
    assert cal[("accel_x", "scale", "before")] == pytest.approx(0.5 * 1.012, rel=0.002)
    assert cal[("dus_y", "zero", "before")] == pytest.approx(-0.055, abs=0.003)
    # After: trimmed within the procedure's limits (2 mV, 0.2 %).
    for sensor in ("accel_x", "accel_y"):
        assert abs(cal[(sensor, "zero", "after")]) <= 0.0025
        assert cal[(sensor, "scale", "after")] == pytest.approx(0.5, rel=0.003)
    for sensor in ("dus_x", "dus_y"):
        assert abs(cal[(sensor, "zero", "after")]) <= 0.0025
        assert cal[(sensor, "scale", "after")] == pytest.approx(10.0, rel=0.003)
    tries = [m["value"] for m in measurements(store, run_id, ".tries")]
    assert len(tries) == 8 and all(t >= 1 for t in tries)
    checks = {
        m["name"]: m["verdict"]
        for m in store.show_run(run_id)["measurements"]
        if m["name"].endswith(("_zero", "_scale"))
    }
    assert len(checks) == 8 and set(checks.values()) == {"pass"}, checks


def test_stage1_checks_the_constants_found_not_only_the_trim_readings(tmp_path: Path, store: Store) -> None:
    """A scale trim that accepts readings 1 % off leaves the simulated ДУС Y's scale error (−0.8 % in volts
    per °/h) in place: the trim passes at once, and the scale found after it fails its own tolerance (0.2 %)."""
    procedure = load(procedure_path("stage1_calibration"))
    loose = {"scale_trim_tolerance": 0.01}
    with SimulatedBench(seed=4) as simulator:
        session = simulated_session(tmp_path, simulator, store)
        run_id = session.start(procedure, "SN-4", "Simulated", loose)
        result = session.run(procedure, run_id)
        session.bench.close()
    verdicts = {m["name"]: (m["value"], m["verdict"]) for m in store.show_run(run_id)["measurements"] if m["verdict"]}
    trims = {name: verdict for name, (_, verdict) in verdicts.items() if name.endswith("_trim")}
    assert len(trims) == 8 and set(trims.values()) == {"pass"}, sorted(trims.items())
    scale, verdict = verdicts["dusy_scale"]
    assert verdict == "fail" and scale == pytest.approx(10.0 / (1 - 0.008), rel=0.002)
    assert {verdicts[f"{sensor}_zero"][1] for sensor in ("axx", "axy", "dusx", "dusy")} == {"pass"}
    assert result.status == "failed"


def test_stage2_series_under_conditions_with_the_platform_left_turned(tmp_path: Path, store: Store) -> None:
    """The platform stands at ε = 137° when the gyrocompass sights the mirror on it: the reference is
    A − ε − δ_m, and the old A − 90° would be 137° off and fail every series' check."""
    procedure = load(procedure_path("stage2_eps_n"))
    with SimulatedBench(seed=5, trimmed=True) as simulator:
        simulator.model.set_angle_deg(137.0)
        true_psi_deg = simulator.model.x_axis_azimuth_deg()
        session = simulated_session(tmp_path, simulator, store)
        run_id = session.start(
            procedure,
            "SN-5",
            "Simulated",
            {"speeds_dps": [6.0], "delays_s": [0.0, 1.0], "noise_levels_v": [0.002], "repeats": 1, "azimuths_deg": [0]},
        )
        result = session.run(procedure, run_id)
        conditions = simulator.control().conditions()
        session.bench.close()
    assert result.status == "passed", result.counts
    sighting = {
        m["name"]: m["value"]
        for m in store.show_run(run_id)["measurements"]
        if m["step_path"] == "azimuths[1].reference"
    }
    assert sighting["reference.platform_deg"] == pytest.approx(137.0, abs=1e-3)
    assert sighting["reference.mirror_offset_deg"] == 90.0
    # the gyrocompass's ±10″ and the float32 registers
    assert angle_diff_deg(sighting["reference"], true_psi_deg) == pytest.approx(0.0, abs=12 / 3600)
    assert abs(angle_diff_deg((sighting["reference.reading_deg"] - 90.0) % 360.0, true_psi_deg)) > 100.0
    errors = [m["value"] for m in measurements(store, run_id, "error.error_deg") if m["verdict"]]
    assert len(errors) == 2 and max(abs(e) for e in errors) < 0.5
    lags = [m["value"] for m in measurements(store, run_id, "eps_n.lag_deg")]
    assert lags[1] - lags[0] == pytest.approx(6.0 * 1.0, abs=0.5), "1 s more delay at 6 °/s lags 6° more"
    assert tuple(conditions) == pytest.approx((0.0, 0.0)) or conditions == pytest.approx((0.0, 0.0))


def test_an_instrument_lost_mid_series_ends_in_error_with_teardown(tmp_path: Path, store: Store) -> None:
    procedure = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=6, trimmed=True) as simulator:
        session = simulated_session(tmp_path, simulator, store)
        run_id = session.start(
            procedure, "SN-6", "Simulated", {"psi_values": [0], "theta_values": [0], "phi_values": [0]}
        )

        def lose_the_platform(event: RunEvent) -> None:
            if isinstance(event, SeriesProgressed) and event.progress.events >= 2 and not lost.is_set():
                lost.set()
                simulator.modbus.set_fault(1, FaultPlan("drop", function_codes=frozenset({4}), count=None))

        lost = threading.Event()
        session.listener = lose_the_platform
        result = session.run(procedure, run_id)
        simulator.modbus.set_fault(1, None)
        running = simulator.model.platform_state().running
        sa1 = simulator.model.sa1()
        session.bench.close()
    assert lost.is_set()
    assert result.status == "aborted"
    steps = {s["path"]: s for s in store.show_run(run_id)["steps"]}
    series = steps["positions[1].series"]
    assert series["state"] == "error" and "platform" in series["error"]
    assert len(store.series_events(series["id"])) >= 2, "the events received before the loss are kept"
    assert steps["positions[1].u_x"]["state"] == "passed"
    assert not running, "the platform is stopped"
    assert sa1 == "a", "SA1 is back in its safe position"
