"""Stage 3's ДУС amplitude guard on the simulator: the series reports the ДУС amplitude it saw,
the azimuth step judges it against m·(h + σ) and gives the solver the Earth-rate projection it shows
(amplitude × the ДУС Y scale), and a refusal is a failed step that says why in the run's language."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from app.engine.sampled_series import SampledSeries
from app.maths.earth import EARTH_RATE_DPH
from app.procedures.loader import load
from app.procedures.shipped import procedure_path
from app.session import Bench, Session
from app.station import load_station
from app.steps.series import signal_amplitude
from app.storage.store import Store
from drivers.sim.bench import SimulatedBench, default_model
from drivers.texts import render

OVERRIDE = "a test of the ДУС guard on the simulator, not of the device"
NOMINAL_DUS_SCALE_DPH_PER_V = 10.0


def run_stage3(
    tmp_path: Path, simulator: SimulatedBench, store: Store, parameters: dict, lang: str = "en"
) -> tuple[int, str]:
    procedure = load(procedure_path("stage3_kpa5"))
    station = load_station(simulator.write_station(tmp_path / "station.yaml"))
    session = Session(
        store, Bench(station, simulator.simulated_operator(lang=lang), lang), calibration_override=OVERRIDE
    )
    run_id = session.start(procedure, "SN-GUARD", "Simulated", parameters)
    status = session.run(procedure, run_id).status
    session.bench.close()
    return run_id, status


def values(store: Store, run_id: int) -> dict[str, tuple[float, str]]:
    return {
        m["name"]: (m["value"], m["unit"]) for m in store.show_run(run_id)["measurements"] if m["value"] is not None
    }


def azimuth_step(store: Store, run_id: int) -> dict:
    return next(s for s in store.show_run(run_id)["steps"] if s["path"].endswith(".azimuth"))


def test_a_normal_position_passes_with_the_guard_active(tmp_path: Path, store: Store) -> None:
    with SimulatedBench(seed=31, trimmed=True) as simulator:
        run_id, status = run_stage3(
            tmp_path, simulator, store, {"psi_values": [200], "theta_values": [15], "phi_values": [-15]}
        )
    assert status == "passed"
    found = values(store, run_id)
    amplitude_v, unit = found["eps_n.amplitude_v"]
    assert unit == "V"
    assert found["eps_n.harmonic_noise_v"][1] == found["eps_n.harmonic_amplitude_v"][1] == "V"
    shown = store.show_run(run_id)["measurements"]
    assert next(m["text"] for m in shown if m["name"] == "eps_n.amplitude_estimator") == "harmonic", "on the triggers"
    measured = found["azimuth.measured_projection"][0]
    assert measured == pytest.approx(amplitude_v * NOMINAL_DUS_SCALE_DPH_PER_V / EARTH_RATE_DPH, rel=1e-12)
    assert measured == pytest.approx(found["azimuth.projection"][0], rel=0.05)
    assert found["azimuth.signal_ratio"][0] == pytest.approx(amplitude_v / (0.05 + 0.001), rel=1e-12)
    assert found["azimuth.signal_ratio"][0] > 3
    assert abs(found["errors.psi_error_deg"][0]) < 0.3


@pytest.mark.parametrize(
    ("lang", "expected"),
    [
        (
            "en",
            r"^azimuth: the rate sensor \(ДУС\) signal's amplitude 0\.1\d+ V is below 3 × \(hysteresis 0\.05 V \+ noise 0\.001 V\)",
        ),
        ("ru", r"^azimuth: амплитуда сигнала ДУС 0,1\d+ В меньше 3 × \(гистерезис 0,05 В \+ шум 0,001 В\)"),
    ],
)
def test_a_weak_dus_signal_is_refused_by_the_signal_guard(
    tmp_path: Path, store: Store, lang: str, expected: str
) -> None:
    """The ДУС Y channel lost 85 % of its gain after the calibration: at level the amplitude is
    0.15 × 0.845 V ≈ 0.13 V, clear of the ±50 mV hysteresis (the comparator still trips, the fit
    still has a harmonic) but below 3 × (50 mV + 1 mV): Ψ is refused, in the run's language."""
    with SimulatedBench(seed=32, trimmed=True, lang=lang) as simulator:
        simulator.model.dus_y.scale_error = -0.85
        run_id, status = run_stage3(
            tmp_path, simulator, store, {"psi_values": [45], "theta_values": [0], "phi_values": [0]}, lang
        )
    assert status == "failed"
    step = azimuth_step(store, run_id)
    assert step["state"] == "failed"
    assert re.search(expected, step["error"] or ""), step["error"]
    found = values(store, run_id)
    assert 0.05 < found["eps_n.amplitude_v"][0] < 3 * 0.051
    assert "azimuth.psi_deg" not in found


def test_a_true_root_the_device_barely_sees_is_refused_not_given_180_degrees_off(tmp_path: Path, store: Store) -> None:
    """Ψ = 0°, Θ = 27°, Φ = 0° at φ0 = −64°: the device sees 0.017·Ω_E on its XY plane, the other root
    would see 0.9·Ω_E, and the equations alone give the other, 180° off. A comparator of ±5 mV still
    trips on the 26 mV signal and the signal guard (m = 3 over 5 mV + 1 mV) passes it; the projection
    the amplitude shows is below the threshold, and the solver refuses."""
    model = default_model(33, latitude_deg=-64.0)
    model.comparator_hysteresis_v = 0.005
    with SimulatedBench(model=model, trimmed=True) as simulator:
        run_id, status = run_stage3(
            tmp_path,
            simulator,
            store,
            {
                "psi_values": [0],
                "theta_values": [27],
                "phi_values": [0],
                "tilt_limit_deg": 30,
                "comparator_hysteresis_v": 0.005,
            },
        )
    assert status == "failed"
    step = azimuth_step(store, run_id)
    assert step["state"] == "failed"
    assert (
        "the rate sensor (ДУС) amplitude shows an Earth-rate projection on the XY plane of only 0.01" in step["error"]
    )
    assert "below the threshold 0.05·Ω_E" in step["error"]
    found = values(store, run_id)
    assert found["eps_n.amplitude_v"][0] * NOMINAL_DUS_SCALE_DPH_PER_V / EARTH_RATE_DPH < 0.05
    assert "azimuth.psi_deg" not in found


def test_the_guard_takes_all_its_inputs_or_none(tmp_path: Path) -> None:
    text = procedure_path("stage3_kpa5").read_text(encoding="utf-8")
    cut = text.replace("dus_noise_v: $dus_noise_v,", "")
    assert cut != text
    broken = tmp_path / "stage3_kpa5.yaml"
    broken.write_text(cut, encoding="utf-8")
    with pytest.raises(Exception, match=r"stage3_kpa5\.yaml:\d+:\d+: .*azimuth takes dus_noise_v with"):
        load(broken)


def _sampled(arcs_deg: dict[str, tuple[float, float, float]], amplitude_v: float = 0.8) -> SampledSeries:
    """Readings U = A·cos(ε − 30°) − 0.05 V over each direction's arc (start, stop, step)."""
    directions, angles, volts = [], [], []
    for direction, (start, stop, step) in arcs_deg.items():
        for angle in np.arange(start, stop, step):
            directions.append(direction)
            angles.append(float(angle))
            volts.append(amplitude_v * math.cos(math.radians(angle - 30.0)) - 0.05)
    return SampledSeries([], "clock", None, directions, angles, volts)


def test_the_clock_paired_amplitude_is_the_peak_to_peak_of_a_direction_that_covers_the_circle() -> None:
    whole = signal_amplitude(_sampled({"fwd": (0, 720, 7), "rev": (720, 0, -11)}))
    assert whole is not None and whole[0] == "peak_to_peak"
    assert 0.8 * math.cos(math.radians(5.5)) <= whole[1] <= 0.8
    # a starved forward direction, a short arc away from the peaks: the reverse one alone counts
    starved = signal_amplitude(_sampled({"fwd": (100, 250, 5), "rev": (360, 0, -10)}))
    assert starved is not None and starved[1] == pytest.approx(0.8, rel=1e-2)
    # gaps of exactly 60° still count, wider ones do not
    assert signal_amplitude(_sampled({"fwd": (0, 360, 60), "rev": (360, 0, -60)})) is not None
    assert signal_amplitude(_sampled({"fwd": (0, 360, 61), "rev": (360, 0, -61)})) is None


def _azimuth_at(amplitude_v: float, scale_dph_per_v: float, lat_deg: float = 55.75) -> dict:
    from app.engine.functions import FUNCTIONS

    # level, εN = 300°: the true Ψ is 60° and the device sees cos φ0 of the Earth rate on its XY plane
    return FUNCTIONS["azimuth"].run(
        theta_deg=0.0,
        phi_deg=0.0,
        eps_n_deg=300.0,
        lat_deg=lat_deg,
        dus_amplitude_v=amplitude_v,
        dus_scale_dph_per_v=scale_dph_per_v,
        comparator_hysteresis_v=0.05,
        dus_noise_v=0.001,
        dus_signal_multiple=3.0,
    )


def test_the_runs_azimuth_function_at_the_amplitude_edge_both_ways() -> None:
    """Through the function a stage-3 run computes with: just above 3 × (h + σ) Ψ is given, just below it
    is refused with the figures in both languages."""
    from app.engine.functions import Refused

    floor = 3.0 * (0.05 + 0.001)
    scale = EARTH_RATE_DPH * math.cos(math.radians(55.75)) / floor  # the amplitude shows the level projection
    given = _azimuth_at(floor * (1 + 1e-9), scale)
    assert given["psi_deg"] == pytest.approx(60.0) and given["signal_ratio"] == pytest.approx(3.0)
    with pytest.raises(Refused) as refused:
        _azimuth_at(floor * (1 - 1e-9), scale)
    assert "0.153 V" in render(refused.value.said, "en")
    assert "меньше 3 × (гистерезис 0,05 В + шум 0,001 В)" in render(refused.value.said, "ru")


def test_the_runs_azimuth_function_at_the_projection_threshold_both_ways() -> None:
    """The amplitude well clear of the comparator, but the projection it shows (amplitude × scale / Ω_E) just
    above and just below the solver's threshold: given, then refused with the figures in both languages."""
    from app.engine.refusals import reason_of
    from app.maths.attitude import MIN_PROJECTION, AttitudeError

    lat = math.degrees(math.acos(MIN_PROJECTION * (1 + 1e-6)))  # at level the projection is cos φ0
    amplitude = 0.6
    at_threshold = MIN_PROJECTION * EARTH_RATE_DPH / amplitude
    given = _azimuth_at(amplitude, at_threshold * (1 + 1e-6), lat)
    assert given["measured_projection"] == pytest.approx(MIN_PROJECTION, rel=1e-5)
    assert given["psi_deg"] == pytest.approx(60.0)
    with pytest.raises(AttitudeError) as refused:
        _azimuth_at(amplitude, at_threshold * (1 - 1e-6), lat)
    assert "below the threshold 0.05·Ω_E" in render(reason_of(refused.value), "en")
    assert "ниже порога 0,05·Ω_E" in render(reason_of(refused.value), "ru")
