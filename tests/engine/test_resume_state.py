"""A run interrupted in the middle of a group of steps (a stage-3 position, a stage-2 condition)
resumes on a fresh simulator as if it had not been interrupted: the group runs again from its first
step (what it had done is kept, superseded, and counted nowhere), and what the next steps rely on
(SA1, the stand, the dividing head, the trims) is set again first."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from support.small_campaign import campaign_files

from app.engine.controls import Stopped
from app.engine.events import RunEvent, SeriesProgressed, StateReestablished, StepStarted
from app.procedures.loader import load
from app.procedures.model import Procedure
from app.procedures.shipped import procedure_path
from app.reports.deviations import deviations
from app.reports.runs import load_stage_run
from app.session import Bench, Session
from app.station import load_station
from app.storage.store import Store, StoredState
from drivers.sim.bench import SimulatedBench

SEED = 23
POSITIONS = {"psi_values": [0, 120, 240], "theta_values": [15], "phi_values": [-15], "turns": 1}
ERRORS = ("psi_error_deg", "theta_error_deg", "phi_error_deg")
NO_STAGE1 = "a test of resuming, not of the device: stage 3 on the nominal scales"
AGREE_DEG = {"psi_error_deg": 0.25, "theta_error_deg": 0.25, "phi_error_deg": 0.25}
"""Two runs of one seed differ by the stand's setting errors (uniform within the verniers' ±3′ for
Ψ, ±6′ for Θ and Φ, drawn anew by a new process) and the series' noise; a resume that lost the
position's state is degrees off."""


def session_on(simulator: SimulatedBench, store: Store, folder: Path, listener: Callable | None = None) -> Session:
    station = load_station(simulator.write_station(folder / f"station-{simulator.modbus_port}.yaml"))
    return Session(
        store, Bench(station, simulator.simulated_operator(), "en"), listener=listener, calibration_override=NO_STAGE1
    )


def stop_at(path: str, *, during: bool = False) -> Callable[[RunEvent], None]:
    """A display that stops the process (as SIGTERM does) when the step ``path`` starts, or
    ``during`` it: at the first progress of its series."""
    current: list[str] = []

    def listener(event: RunEvent) -> None:
        if isinstance(event, StepStarted):
            current[:] = [event.path]
            if event.path == path and not during:
                raise Stopped("the test stops it")
        elif isinstance(event, SeriesProgressed) and current == [path]:
            raise Stopped("the test stops it")

    return listener


def errors_by_position(store: Store, run_id: int) -> dict[str, dict[str, float]]:
    measured = store.final_measurements(run_id)
    return {
        path.removesuffix(".errors"): {name: values[f"errors.{name}"]["value"] for name in ERRORS}
        for path, values in measured.items()
        if path.endswith(".errors")
    }


def run_whole(procedure: Procedure, store: Store, folder: Path, parameters: dict, *, trimmed: bool) -> int:
    with SimulatedBench(seed=SEED, trimmed=trimmed) as simulator:
        session = session_on(simulator, store, folder)
        run_id = session.start(procedure, "SN-23", "Simulated", parameters)
        assert session.run(procedure, run_id).status == "passed"
        session.bench.close()
    return run_id


def interrupt(procedure: Procedure, store: Store, folder: Path, parameters: dict, at: str, *, trimmed: bool) -> int:
    """A run stopped in the series ``at``; its simulator is gone with it."""
    with SimulatedBench(seed=SEED, trimmed=trimmed) as simulator:
        session = session_on(simulator, store, folder, stop_at(at, during=True))
        run_id = session.start(procedure, "SN-23", "Simulated", parameters)
        with pytest.raises(Stopped):
            session.run(procedure, run_id)
        session.bench.close()
    return run_id


def resume(store: Store, folder: Path, run_id: int, *, trimmed: bool) -> tuple[str, list[StateReestablished]]:
    """The run resumed on a fresh simulator, as `npo resume --sim` does it."""
    seen: list[StateReestablished] = []
    with SimulatedBench(seed=SEED, trimmed=trimmed) as simulator:
        session = session_on(
            simulator, store, folder, lambda e: seen.append(e) if isinstance(e, StateReestablished) else None
        )
        procedure = session.resume(run_id)
        result = session.run(procedure, run_id)
        session.bench.close()
    return result.status, seen


def test_a_position_interrupted_in_its_series_is_run_again_whole(tmp_path: Path) -> None:
    procedure = load(procedure_path("stage3_kpa5"))
    with Store(tmp_path / "npo.sqlite") as store:
        reference = run_whole(procedure, store, tmp_path, POSITIONS, trimmed=True)
        run_id = interrupt(procedure, store, tmp_path, POSITIONS, "positions[2].series", trimmed=True)
        assert store.show_run(run_id)["status"] == "interrupted"
        status, reestablished = resume(store, tmp_path, run_id, trimmed=True)
        assert status == "passed"
        info = store.show_run(run_id)
        restarts = [(r["group_path"], r["interrupted"], r["superseded"]) for r in info["restarts"]]
        assert restarts == [("positions[2]", "positions[2].series", 7)], "stand … sa1_omega and the series"
        superseded = [s["path"].removeprefix("positions[2].") for s in info["steps"] if s["superseded_by"]]
        assert superseded == ["stand", "sa1_a", "u_x", "u_y", "tilt", "sa1_omega", "series"]
        assert all(n == 1 for n in count_current_passed(store, run_id).values()), "no step counted twice"
        assert len(count_current_passed(store, run_id)) == 2 + 3 * 13  # ambient, mount, 3 positions
        # the position starts by setting the stand and SA1 itself: nothing to set first
        assert reestablished == []
        resumed, uninterrupted = errors_by_position(store, run_id), errors_by_position(store, reference)
        assert resumed.keys() == uninterrupted.keys() == {"positions[1]", "positions[2]", "positions[3]"}
        for position, errors in resumed.items():
            for name, value in errors.items():
                assert value == pytest.approx(uninterrupted[position][name], abs=AGREE_DEG[name]), (position, name)
        stage = load_stage_run(store, run_id)
        told = deviations([stage])
        assert [(r.group, r.interrupted, r.superseded) for r in told.restarts] == restarts
        assert not [d for d in told.steps if d.path.startswith("positions[2].") and d.attempt == 1]


def count_current_passed(store: Store, run_id: int) -> dict[str, int]:
    return dict(
        store.conn.execute(
            "SELECT path, COUNT(*) FROM steps WHERE run_id = ? AND state = 'passed' AND superseded_by IS NULL "
            "GROUP BY path",
            (run_id,),
        ).fetchall()
    )


def test_stage1_resumed_on_a_fresh_simulator_finds_the_mount_sa1_and_the_trims_as_they_were(tmp_path: Path) -> None:
    """Stage 1 has no groups: each step is a unit of its own. Stopped before a reading in a mount, it
    resumes at that reading, after the mount, SA1 and the trims so far are set again on the fresh
    (untrimmed, unmounted) simulator."""
    procedure = load(procedure_path("stage1_calibration"))
    with Store(tmp_path / "npo.sqlite") as store:
        with SimulatedBench(seed=SEED) as simulator:
            session = session_on(simulator, store, tmp_path, stop_at("axx_up_before"))
            run_id = session.start(procedure, "SN-23", "Simulated")
            with pytest.raises(Stopped):
                session.run(procedure, run_id)
            session.bench.close()
            then = (simulator.model.attitude_euler_deg(), simulator.model.knob("ptna_x_zero"))
        with SimulatedBench(seed=SEED) as fresh:
            assert (fresh.model.attitude_euler_deg(), fresh.model.knob("ptna_x_zero")) != then
            seen: list[RunEvent] = []
            now: list[object] = []

            def at_reading(event: RunEvent) -> None:
                seen.append(event)
                if isinstance(event, StepStarted) and event.path == "axx_up_before" and not now:
                    now.append((fresh.model.attitude_euler_deg(), fresh.model.knob("ptna_x_zero")))
                    now.append(fresh.model.sa1())

            session = session_on(fresh, store, tmp_path, at_reading)
            resumed = session.resume(run_id)
            assert session.run(resumed, run_id).status == "passed"
            session.bench.close()
        (attitude_now, knob_now), (attitude_then, knob_then) = now[0], then
        assert attitude_now == pytest.approx(attitude_then, abs=1e-4) and knob_now == pytest.approx(knob_then)
        assert now[1] == "a"
        reset = [(e.key, e.path) for e in seen if isinstance(e, StateReestablished)]
        assert reset == [
            ("dividing_head.angle", "sighting_head"),
            ("dividing_head.spindle", "spindle_horizontal"),
            ("sa1", "sa1_a"),
            ("trims", "axx_zero_trim"),
            ("dividing_head.mount", "axx_up"),
        ]
        assert store.show_run(run_id)["restarts"] == []
        cal = {(c["sensor"], c["quantity"], c["phase"]): c["value"] for c in store.calibration_records(run_id)}
        assert abs(cal[("accel_x", "zero", "after")]) <= 0.0025 and len(cal) == 16


def test_a_continued_pause_sets_sa1_back_before_the_series_runs_again(tmp_path: Path) -> None:
    """The teardown of a pause puts SA1 to «a»: the series run again after it must see the ДУС."""
    procedure = load(procedure_path("stage3_kpa5"))
    with SimulatedBench(seed=SEED, trimmed=True) as simulator, Store(tmp_path / "npo.sqlite") as store:
        paused: list[str] = []

        def pause_in_series(event: RunEvent) -> None:
            if isinstance(event, StepStarted) and event.path == "positions[2].series" and not paused:
                paused.append(event.path)
                session.controls.request("pause")

        session = session_on(simulator, store, tmp_path, pause_in_series)
        run_id = session.start(procedure, "SN-23", "Simulated", POSITIONS)
        result = session.run(procedure, run_id)
        session.bench.close()
        info = store.show_run(run_id)
        psi_error = errors_by_position(store, run_id)["positions[2]"]["psi_error_deg"]
        series = store.final_measurements(run_id)["positions[2].series"]
    assert result.status == "passed", result.counts
    attempts = [(s["path"], s["state"], s["note"]) for s in info["steps"] if s["path"] == "positions[2].series"]
    assert attempts == [
        ("positions[2].series", "aborted", "paused by the operator"),
        ("positions[2].series", "passed", ""),
    ], "with SA1 at «a» the sampled signal would be the accelerometer's, the harmonic fit lost in the noise"
    assert "eps_n.harmonic_deg" in series, "the harmonic fit found the ДУС signal"
    assert abs(psi_error) < 0.5
    log = [entry["message"] for entry in info["log"] if entry["kind"] == "resume"]
    assert any(message.startswith("set again: sa1.position omega, as positions[2].sa1_omega") for message in log), log
    assert any(message.startswith("set again: stand.position") for message in log), log


def knobs(stored: list[StoredState]) -> dict[str, float]:
    trims = [s for s in stored if s.state.key == "trims"]
    return dict(trims[-1].state.data["instrument"]["knobs"])


def test_a_campaign_resumes_in_stage2_with_the_trims_and_the_mount_of_stage1(tmp_path: Path) -> None:
    """A fresh simulator comes untrimmed and mounted elsewhere: resume sets the knobs as stage 1 left
    them and the device where the dividing head had it; the stages run their stored texts though the
    files are edited meanwhile."""
    procedure = load(campaign_files(tmp_path))
    with Store(tmp_path / "npo.sqlite") as store:
        with SimulatedBench(seed=SEED) as simulator:
            # mounted at 75°, not a fresh simulator's 30°: stage 2's first setting (the head at 0°, as at
            # stage 1's sighting) brings the device back to where it was mounted
            simulator.model.set_attitude_euler(75.0, 0.0, 0.0)
            session = session_on(simulator, store, tmp_path, stop_at("azimuths[1].conditions[2].series", during=True))
            campaign = session.start(procedure, "SN-23", "Simulated")
            with pytest.raises(Stopped):
                session.run(procedure, campaign)
            session.bench.close()
            knobs_then = {name: simulator.model.knob(name) for name in knobs(store.established_states([campaign + 1]))}
            attitude_then = simulator.model.attitude_euler_deg()
        stage1, stage2 = store.child_runs(campaign)
        assert [store.show_run(r)["status"] for r in (campaign, stage1, stage2)] == [
            "interrupted",
            "passed",
            "interrupted",
        ]
        edited = (
            (tmp_path / "stage2_eps_n.yaml").read_text(encoding="utf-8").replace("0.5, unit: deg", "5.0, unit: deg")
        )
        (tmp_path / "stage2_eps_n.yaml").write_text(edited, encoding="utf-8")
        (tmp_path / "stage3_kpa5.yaml").write_text("broken: [", encoding="utf-8")
        sha = {run: store.show_run(run)["procedure_sha256"] for run in (stage1, stage2)}

        with SimulatedBench(seed=SEED) as fresh:
            assert fresh.model.attitude_euler_deg() != pytest.approx(attitude_then)
            seen: list[StateReestablished] = []
            session = session_on(fresh, store, tmp_path)
            resumed = session.resume(campaign)
            stage2_state: dict[str, object] = {}

            def at_series(event: RunEvent) -> None:
                if (
                    isinstance(event, StepStarted)
                    and event.path == "azimuths[1].conditions[2].series"
                    and not stage2_state
                ):
                    stage2_state["knobs"] = {name: fresh.model.knob(name) for name in knobs_then}
                    stage2_state["attitude"] = fresh.model.attitude_euler_deg()
                    stage2_state["sa1"] = fresh.model.sa1()
                elif isinstance(event, StateReestablished):
                    seen.append(event)

            session.listener = at_series
            assert session.run(resumed, campaign).status == "passed"
            session.bench.close()
        assert stage2_state["knobs"] == pytest.approx(knobs_then, abs=1e-4)
        assert stage2_state["attitude"] == pytest.approx(attitude_then, abs=1e-3)
        assert stage2_state["sa1"] == "omega"
        assert [e.key for e in seen] == ["trims", "dividing_head.spindle", "sa1", "dividing_head.angle"]
        stage3 = store.child_runs(campaign)[2]
        assert {run: store.show_run(run)["procedure_sha256"] for run in (stage1, stage2)} == sha
        assert store.run_row(stage3)["procedure_text"] == procedure_path("stage3_kpa5").read_text(encoding="utf-8")
        assert store.show_run(stage2)["restarts"][0]["group_path"] == "azimuths[1].conditions[2]"
