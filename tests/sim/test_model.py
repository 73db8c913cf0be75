"""The simulator's physics, checked against closed-form truths (manual clock: no threads, no sockets)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from drivers.sim.fifo import Trip
from drivers.sim.geometry import dividing_head_matrix, euler_matrix
from drivers.sim.model import OMEGA_E_DPH, DeviceModel, seed_gravity_ms2
from drivers.sim.sensors import KNOBS, AccelChannel, RateChannel

SHIFT_DEG = {("fwd", "up"): 90.0, ("fwd", "down"): -90.0, ("rev", "up"): -90.0, ("rev", "down"): 90.0}


def circular_mean_deg(angles_deg: list[float]) -> float:
    a = np.radians(angles_deg)
    return math.degrees(math.atan2(np.mean(np.sin(a)), np.mean(np.cos(a)))) % 360.0


def eps_n_by_classes(trips: list[Trip]) -> float:
    """The ±90° rule, averaged per (direction, slope) class, then over the four classes.

    Exact without noise whatever the number of trips in each class.
    """
    classes: dict[tuple[str, str], list[float]] = {}
    for t in trips:
        classes.setdefault((t.direction, t.slope), []).append(t.angle_deg + SHIFT_DEG[(t.direction, t.slope)])
    assert len(classes) == 4, f"a series needs all four kinds of trip, got {sorted(classes)}"
    return circular_mean_deg([circular_mean_deg(v) for v in classes.values()])


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


def run_series(model: DeviceModel, turns: int, speed_dps: float, *, pause_s: float = 1.0) -> list[Trip]:
    """Exactly ``turns`` turns each way at ``speed_dps``, by the model's own clock."""
    model.set_speed_dps(speed_dps)
    for direction in ("fwd", "rev"):
        model.set_direction(direction)
        model.set_running(True)
        model.advance(360.0 * turns / speed_dps)
        model.set_running(False)
        model.advance(pause_s)
    return model.trip_history()


def test_seed_gravity() -> None:
    assert seed_gravity_ms2(0.0) == pytest.approx(9.780318)
    assert seed_gravity_ms2(90.0) == pytest.approx(9.780318 + 0.0517)
    assert DeviceModel(latitude_deg=45.0).gravity_ms2 == pytest.approx(9.780318 + 0.0517 / 2)
    assert DeviceModel(g_ms2=9.81).gravity_ms2 == 9.81


@pytest.mark.parametrize(("theta", "phi"), [(0, 0), (10, 0), (0, -20), (15, 25), (-40, 50)])
def test_accelerometers_follow_the_method_formulas(theta: float, phi: float) -> None:
    model = DeviceModel()
    model.set_attitude_euler(123.0, theta, phi)
    a_x, a_y = model.accelerations_ms2()
    g = model.gravity_ms2
    assert a_x == pytest.approx(g * math.sin(math.radians(theta)), abs=1e-12)
    assert a_y == pytest.approx(g * math.cos(math.radians(theta)) * math.sin(math.radians(phi)), abs=1e-12)


def test_accelerometer_volts_scale_zero_and_trims() -> None:
    model = DeviceModel(
        accel_x=AccelChannel(zero_v=0.03, scale_error=0.02), accel_y=AccelChannel(zero_v=-0.05, scale_error=-0.01)
    )
    model.set_attitude_euler(0.0, 10.0, 5.0)
    a_x, a_y = model.accelerations_ms2()
    u_x, u_y = model.accel_volts_clean()
    assert u_x == pytest.approx(0.5 * 1.02 * a_x + 0.03)
    assert u_y == pytest.approx(0.5 * 0.99 * a_y - 0.05)
    for name in ("ptna_x_zero", "ptna_x_scale", "ptna_y_zero", "ptna_y_scale"):
        model.set_knob(name, model.knob_target(name))
    u_x, u_y = model.accel_volts_clean()
    assert u_x == pytest.approx(0.5 * a_x, abs=1e-12)
    assert u_y == pytest.approx(0.5 * a_y, abs=1e-12)


def test_dividing_head_mountings() -> None:
    model = DeviceModel()
    g = model.gravity_ms2
    model.set_attitude_matrix(dividing_head_matrix("vertical", 37.0))
    assert model.accelerations_ms2() == pytest.approx((0.0, 0.0), abs=1e-12)
    expected = {0.0: (g, 0.0), 90.0: (0.0, g), 180.0: (-g, 0.0), 270.0: (0.0, -g)}
    for spindle_angle_deg, accel in expected.items():
        model.set_attitude_matrix(dividing_head_matrix("horizontal", spindle_angle_deg, azimuth_deg=20.0))
        assert model.accelerations_ms2() == pytest.approx(accel, abs=1e-12)
    with pytest.raises(ValueError):
        model.set_attitude_matrix(np.diag([1.0, 1.0, 2.0]))


@pytest.mark.parametrize("psi", [0.0, 30.0, 135.0, 271.5])
def test_level_device_has_eps_n_equal_minus_psi(psi: float) -> None:
    model = DeviceModel()
    model.set_attitude_euler(psi, 0.0, 0.0)
    assert angle_diff_deg(model.eps_n_deg(), -psi) == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(model.attitude_matrix(), euler_matrix(psi, 0.0, 0.0))


def test_dus_channels_are_harmonic_in_the_platform_angle() -> None:
    model = DeviceModel(dus_x=RateChannel(zero_v=0.1), dus_y=RateChannel(zero_v=-0.2, scale_error=0.05))
    model.set_attitude_euler(40.0, 7.0, -4.0)
    w = model.earth_rate_body_dph()
    eps_n = model.eps_n_deg()
    amplitude_v = 0.1 * 1.05 * math.hypot(w[0], w[1])
    for eps in (0.0, 33.0, 190.0):
        u_y = model.dus_volts_clean("y", eps)
        assert u_y == pytest.approx(amplitude_v * math.cos(math.radians(eps - eps_n)) - 0.2)
        u_x = model.dus_volts_clean("x", eps)
        assert u_x == pytest.approx(0.1 * math.hypot(w[0], w[1]) * math.cos(math.radians(eps - 90 - eps_n)) + 0.1)


def test_horizontal_earth_rate_amplitude_when_level() -> None:
    model = DeviceModel(latitude_deg=55.75)
    w = model.earth_rate_body_dph()
    assert math.hypot(w[0], w[1]) == pytest.approx(OMEGA_E_DPH * math.cos(math.radians(55.75)))
    assert OMEGA_E_DPH == pytest.approx(15.041, abs=1e-3)


def test_voltmeters_follow_sa1() -> None:
    model = DeviceModel(accel_x=AccelChannel(zero_v=0.3), dus_x=RateChannel(zero_v=-0.7))
    assert model.sa1() == "a"
    assert model.voltmeter_volts("x") == pytest.approx(0.3)
    model.set_sa1("omega")
    assert model.voltmeter_volts("x") == pytest.approx(model.dus_volts_clean("x"))
    with pytest.raises(ValueError):
        model.set_sa1("b")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        model.voltmeter_volts("z")  # type: ignore[arg-type]


def test_every_knob_trims_its_channel_to_nominal() -> None:
    model = DeviceModel(
        accel_x=AccelChannel(zero_v=0.02, scale_error=0.03),
        accel_y=AccelChannel(zero_v=-0.04, scale_error=-0.02),
        dus_x=RateChannel(zero_v=0.15, scale_error=0.04),
        dus_y=RateChannel(zero_v=-0.25, scale_error=-0.06),
    )
    model.set_sa1("omega")
    model.set_attitude_euler(0.0, 0.0, 0.0)
    for name in KNOBS:
        model.set_knob(name, model.knob_target(name))
        assert model.knob(name) == model.knob_target(name)
    w = model.earth_rate_body_dph()
    # ε = 90°: channel Y's axis points East (no Earth rate), channel X's axis North
    assert model.dus_volts_clean("y", 90.0) == pytest.approx(0.0, abs=1e-12)
    assert model.dus_volts_clean("x", 90.0) == pytest.approx(0.1 * w[0])
    assert model.dus_volts_clean("y", 0.0) == pytest.approx(0.1 * w[0])
    with pytest.raises(KeyError):
        model.set_knob("ptna_z_zero", 1.0)


@pytest.mark.parametrize(
    ("attitude", "speed_dps", "delay_s", "hysteresis_v", "zero_v"),
    [
        ((0.0, 0.0, 0.0), 1.0, 0.0, 0.0, 0.0),
        ((30.0, 5.0, -3.0), 6.0, 0.3, 0.1, 0.2),
        ((250.0, -12.0, 8.0), 3.0, 1.0, 0.3, -0.35),
        ((99.0, 15.0, 20.0), 30.0, 0.05, 0.02, 0.05),
    ],
)
def test_noise_free_series_gives_eps_n_exactly(
    attitude: tuple[float, float, float], speed_dps: float, delay_s: float, hysteresis_v: float, zero_v: float
) -> None:
    """Bias, delay and hysteresis cancel between the four kinds of trip (to the solver's tolerance)."""
    model = DeviceModel(dus_y=RateChannel(zero_v=zero_v), dus_delay_s=delay_s, comparator_hysteresis_v=hysteresis_v)
    model.set_attitude_euler(*attitude)
    model.set_angle_deg(model.eps_n_deg())  # start at a signal maximum, far from any trip
    trips = run_series(model, 2, speed_dps)
    assert len(trips) == 8
    assert angle_diff_deg(eps_n_by_classes(trips), model.eps_n_deg()) == pytest.approx(0.0, abs=1e-9)
    # with whole turns each class has the same count, so the plain mean of all 4n readings works too
    plain = circular_mean_deg([t.angle_deg + SHIFT_DEG[(t.direction, t.slope)] for t in trips])
    assert angle_diff_deg(plain, model.eps_n_deg()) == pytest.approx(0.0, abs=1e-9)


def test_trips_alternate_and_lag_by_the_delay() -> None:
    model = DeviceModel(dus_delay_s=0.5)
    model.set_angle_deg(model.eps_n_deg())
    trips = run_series(model, 1, 10.0)
    assert [t.slope for t in trips] == ["down", "up", "down", "up"]
    assert [t.direction for t in trips] == ["fwd", "fwd", "rev", "rev"]
    # forward, ε lags the zero crossing of the undelayed signal by speed·τ = 5°
    assert angle_diff_deg(trips[0].angle_deg, model.eps_n_deg() + 90.0) == pytest.approx(5.0, abs=1e-9)


def test_noise_with_enough_hysteresis_does_not_chatter() -> None:
    model = DeviceModel(seed=7, dus_y=RateChannel(noise_v=0.02), comparator_hysteresis_v=0.1)
    model.set_angle_deg(model.eps_n_deg())
    trips = run_series(model, 3, 6.0)
    assert len(trips) == 12
    slopes = [t.slope for t in trips]
    assert all(a != b for a, b in itertools.pairwise(slopes))
    # σ/A ≈ 0.02/0.85 rad per trip, 12 trips: a few tenths of a degree at most
    assert abs(angle_diff_deg(eps_n_by_classes(trips), model.eps_n_deg())) < 1.0


def test_same_seed_same_series() -> None:
    def series(seed: int) -> list[Trip]:
        model = DeviceModel(seed=seed, dus_y=RateChannel(noise_v=0.05), comparator_hysteresis_v=0.2)
        model.set_angle_deg(model.eps_n_deg())
        return run_series(model, 1, 6.0)

    assert series(3) == series(3)
    assert series(3) != series(4)


def test_defects_bias_the_estimate() -> None:
    """The issue-7 knobs have an effect (zero defaults keep the method exact, tested above)."""

    def error_deg(model: DeviceModel) -> float:
        model.set_attitude_euler(20.0, 0.0, 0.0)
        model.set_angle_deg(model.eps_n_deg())
        return angle_diff_deg(eps_n_by_classes(run_series(model, 1, 6.0)), model.eps_n_deg())

    assert abs(error_deg(DeviceModel(dus_delay_s=0.5, rev_speed_ratio=0.8))) > 0.1
    assert abs(error_deg(DeviceModel(dus_delay_s=0.5, dus_drift_v_per_s=1e-3))) > 1e-3
    assert abs(error_deg(DeviceModel(dus_delay_s=0.5, axis_tilt_deg=2.0, axis_tilt_azimuth_deg=45.0))) > 1e-3


def test_axis_tilt_leans_the_platform_toward_its_azimuth() -> None:
    """Tilted toward X by α, the ДУС axis at ε = 0 is (cos α, 0, −sin α): it picks up the vertical rate."""
    lat, tilt = 55.75, 3.0
    model = DeviceModel(latitude_deg=lat, axis_tilt_deg=tilt, axis_tilt_azimuth_deg=0.0)
    c, s = math.cos(math.radians(tilt)), math.sin(math.radians(tilt))
    expected = 0.1 * OMEGA_E_DPH * (math.cos(math.radians(lat)) * c + math.sin(math.radians(lat)) * s)
    assert model.dus_volts_clean("y", 0.0) == pytest.approx(expected)
    # the hinge of the tilt is the Y axis: at ε = 90° nothing changes
    assert model.dus_volts_clean("y", 90.0) == pytest.approx(0.0, abs=1e-12)


def test_travel_direction_and_reverse_speed_ratio() -> None:
    model = DeviceModel(rev_speed_ratio=0.5)
    model.set_angle_deg(10.0)
    model.set_speed_dps(4.0)
    model.set_running(True)
    model.advance(10.0)
    state = model.platform_state()
    assert (state.angle_deg, state.travel_deg, state.rotating, state.at_speed) == pytest.approx((50.0, 40.0, 1, 1))
    model.set_direction("rev")
    model.advance(30.0)
    assert model.platform_state().travel_deg == pytest.approx(-20.0)
    assert model.angle_deg() == pytest.approx(350.0)
    model.set_running(False)
    model.advance(5.0)
    assert model.platform_state().travel_deg == pytest.approx(-20.0)
    model.set_running(True)  # RUN going to 1 resets TRAVEL
    assert model.platform_state().travel_deg == 0.0
    with pytest.raises(ValueError):
        model.set_speed_dps(0.0)


def test_fifo_capacity_overflow_and_ack() -> None:
    model = DeviceModel(fifo_capacity=5)
    model.set_angle_deg(model.eps_n_deg())
    model.set_speed_dps(30.0)
    model.set_running(True)
    model.advance(360.0 * 4 / 30.0)  # 8 trips into a FIFO of 5
    state = model.platform_state(n_events=3)
    assert state.overflow and state.events_waiting == 5 and model.events_lost() == 3
    assert list(state.events) == model.trip_history()[:3]
    assert state.first_event_seq == 1
    model.ack_events(2)
    assert model.peek_events(10) == model.trip_history()[2:5]
    assert model.platform_state().first_event_seq == 3
    model.ack_events(99)
    assert model.platform_state().events_waiting == 0
    assert model.platform_state().first_event_seq == 6, "the number the next trip kept will get"
    model.set_running(False)
    assert model.platform_state().overflow
    model.set_running(True)  # RUN going to 1 clears the flag
    assert not model.platform_state().overflow
    model.force_fifo_overflow()
    assert model.platform_state().overflow


def test_the_drive_stops_at_its_target_travel_however_late_it_is_asked() -> None:
    """One advance far past the target: the platform stopped at exactly the target, and the
    comparator tripped only on the way there, as in a series timed exactly by the clock."""
    exact = DeviceModel(dus_y=RateChannel(zero_v=0.1), dus_delay_s=0.05, comparator_hysteresis_v=0.05)
    exact.set_attitude_euler(40.0, 2.0, 1.0)
    expected = run_series(exact, 2, 30.0)
    model = DeviceModel(dus_y=RateChannel(zero_v=0.1), dus_delay_s=0.05, comparator_hysteresis_v=0.05)
    model.set_attitude_euler(40.0, 2.0, 1.0)
    model.set_speed_dps(30.0)
    model.set_target_travel_deg(720.0)
    for direction, travel_deg in (("fwd", 720.0), ("rev", -720.0)):
        model.set_direction(direction)
        model.set_running(True)
        model.advance(100.0)  # 3000° worth of time
        state = model.platform_state()
        assert not state.running and state.travel_deg == travel_deg
    assert model.angle_deg() == pytest.approx(0.0, abs=1e-9)
    trips = model.trip_history()
    assert [(t.direction, t.slope) for t in trips] == [(t.direction, t.slope) for t in expected]
    assert [t.angle_deg for t in trips] == pytest.approx([t.angle_deg for t in expected], abs=1e-9)


def test_a_target_already_reached_stops_the_platform_where_it_is() -> None:
    model = DeviceModel()
    model.set_speed_dps(10.0)
    model.set_running(True)
    model.advance(5.0)
    model.set_target_travel_deg(30.0)
    assert not model.platform_state().running and model.platform_state().travel_deg == pytest.approx(50.0)
    model.set_target_travel_deg(0.0)
    model.set_running(True)
    model.advance(100.0)
    assert model.platform_state().running, "0: no target"
    with pytest.raises(ValueError, match="target travel"):
        model.set_target_travel_deg(-1.0)


def test_platform_fault_stops_the_drive_and_blocks_starting() -> None:
    model = DeviceModel()
    model.set_running(True)
    model.set_platform_fault(True)
    assert not model.platform_state().running and model.platform_state().fault
    model.set_running(True)
    assert not model.platform_state().running
    model.set_platform_fault(False)
    model.set_running(True)
    assert model.platform_state().running


def test_wall_clock_time_scale_moves_the_model() -> None:
    model = DeviceModel(time_scale=1000.0)
    model.set_speed_dps(1.0)
    model.set_running(True)
    t0 = model.t_s
    while model.t_s < t0 + 1.0:
        pass
    assert model.platform_state().travel_deg > 0.0


def test_long_fast_run_stays_cheap_and_exact() -> None:
    """At 30 °/s the sampling step is 0.05° in angle; 20 turns each way in one advance per direction."""
    model = DeviceModel(dus_y=RateChannel(zero_v=0.1), dus_delay_s=0.02, comparator_hysteresis_v=0.05)
    model.set_attitude_euler(77.0, 3.0, 2.0)
    model.set_angle_deg(model.eps_n_deg())
    trips = run_series(model, 20, 30.0)
    assert len(trips) == 80
    assert angle_diff_deg(eps_n_by_classes(trips), model.eps_n_deg()) == pytest.approx(0.0, abs=1e-9)
