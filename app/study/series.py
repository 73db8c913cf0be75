"""One εN series on the simulator, run in this process: the comparator's trips and the voltmeter's samples.

The series is the seed's: ``turns`` turns forward at ``speed_dps``, a stand, as many turns back, a stand.
The device model (drivers.sim.model) turns the platform and runs the comparator — its noise process,
hysteresis, delay and trips are the model's own, on its manual clock. The stands last the delay and a
margin: until the delayed signal has settled, it still shows the platform moving, and a trip it makes
then is recorded at the stop angle, where the platform stands, not where the signal crossed. Those
trips are dropped (unless the condition keeps them, to show what they cost).

The voltmeter (ЦВY on ДУС channel Y in SA1 «ω») reads at ``sample_rate_hz`` on a free-running grid while
the platform turns; each reading is paired with the platform angle at its moment. Stepping the model
to each reading would cost a hundred times the comparator's run, so the readings are evaluated at once
from the model's own description of the channel, which `sampled_voltmeter` documents and
tests/study/test_series.py checks reading by reading against `DeviceModel.voltmeter_volts`. A reading
in the first ``delay_s`` of a direction shows the platform before it started and is not taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.study.conditions import Condition
from drivers.sim.bench import default_model
from drivers.sim.fifo import Trip
from drivers.sim.model import DeviceModel

_GRID_TOLERANCE = 1e-9
"""A reading due at a leg's first valid instant or at its stop, to rounding, is taken."""


@dataclass(frozen=True)
class Geometry:
    """Where a series starts: the device's azimuth Ψ (level), the platform angle, the voltmeter's phase.

    ``tilt_azimuth_deg`` is where the tilted rotation axis leans, in device axes (it matters only with a tilt).
    """

    psi_deg: float
    start_deg: float
    sample_phase: float
    """Where the voltmeter's reading grid falls, as a fraction of its period."""
    tilt_azimuth_deg: float = 0.0

    @staticmethod
    def random(rng: np.random.Generator) -> Geometry:
        psi, start, phase, tilt = rng.uniform(0.0, 1.0, 4)
        return Geometry(360.0 * psi, 360.0 * start, float(phase), 360.0 * tilt)


@dataclass(frozen=True)
class Leg:
    """One direction of the series: when the platform started and stopped, where from, how fast (signed)."""

    direction: str
    t_start_s: float
    t_stop_s: float
    start_deg: float
    rate_dps: float

    def angle_deg(self, t_s: np.ndarray) -> np.ndarray:
        """Unwrapped platform angle at times within the leg (it stands at its start before it)."""
        return self.start_deg + self.rate_dps * np.clip(t_s - self.t_start_s, 0.0, self.t_stop_s - self.t_start_s)


@dataclass(frozen=True)
class Channel:
    """ДУС channel Y as the model describes it: U(ε, t) = c·cos ε + s·sin ε + zero + drift·t."""

    cos_v: float
    sin_v: float
    zero_v: float
    drift_v_per_s: float

    @property
    def amplitude_v(self) -> float:
        return math.hypot(self.cos_v, self.sin_v)

    @property
    def phase_deg(self) -> float:
        """The direction of the Earth-rate projection on the platform's plane: εN seen by the ДУС."""
        return math.degrees(math.atan2(self.sin_v, self.cos_v)) % 360.0

    @staticmethod
    def of(model: DeviceModel) -> Channel:
        """Read the harmonic content off the model's noise-free channel at the current time."""
        at = {angle: model.dus_volts_clean("y", angle) for angle in (0.0, 90.0, 180.0)}
        mean = (at[0.0] + at[180.0]) / 2.0
        return Channel(
            (at[0.0] - at[180.0]) / 2.0,
            at[90.0] - mean,
            mean - model.dus_drift_v_per_s * model.t_s,
            model.dus_drift_v_per_s,
        )

    def volts(self, angle_deg: np.ndarray, t_s: np.ndarray) -> np.ndarray:
        angle_rad = np.radians(angle_deg)
        return self.cos_v * np.cos(angle_rad) + self.sin_v * np.sin(angle_rad) + self.zero_v + self.drift_v_per_s * t_s


@dataclass(frozen=True)
class SeriesRecord:
    """What one series produced, and the truth to judge it by."""

    trips: tuple[Trip, ...]
    """The trips the estimator gets (the ones after a stop dropped, unless the condition keeps them)."""
    trips_after_stop: int
    """How many trips the delayed signal made while the platform stood."""
    sample_direction: np.ndarray
    """True for forward readings."""
    sample_angle_deg: np.ndarray
    sample_volts: np.ndarray
    true_eps_n_deg: float
    channel: Channel
    legs: tuple[Leg, Leg]


def build_model(condition: Condition, geometry: Geometry, seed: int) -> DeviceModel:
    """The simulator's default engineering model on a manual clock, set to the condition (channel Y's zero,
    noise, delay, the comparator's hysteresis, the defects)."""
    model = default_model(seed, time_scale=None, latitude_deg=condition.latitude_deg, psi_deg=geometry.psi_deg)
    model.dus_y.zero_v = condition.zero_v
    model.dus_y.noise_v = condition.noise_v
    model.dus_delay_s = condition.delay_s
    model.comparator_hysteresis_v = condition.hysteresis_v
    model.axis_tilt_deg = condition.axis_tilt_deg
    model.axis_tilt_azimuth_deg = geometry.tilt_azimuth_deg
    model.rev_speed_ratio = condition.rev_speed_ratio
    model.dus_drift_v_per_s = condition.drift_v_per_s
    model.set_sa1("omega")
    model.set_angle_deg(geometry.start_deg)
    model.set_speed_dps(condition.speed_dps)
    return model


def run_legs(model: DeviceModel, condition: Condition) -> tuple[Leg, Leg]:
    """Turn the platform forward and back, standing ``dwell_s`` after each stop."""
    legs = []
    travel_deg = 360.0 * condition.turns
    for direction, rate_dps in (
        ("fwd", condition.speed_dps),
        ("rev", -condition.speed_dps * condition.rev_speed_ratio),
    ):
        start_s, start_deg = model.t_s, model.angle_deg()
        model.set_direction(direction)  # type: ignore[arg-type]
        model.set_running(True)
        model.advance(travel_deg / abs(rate_dps))
        stop_s = model.t_s
        model.set_running(False)
        model.advance(condition.dwell_s)
        legs.append(Leg(direction, start_s, stop_s, start_deg, rate_dps))
    return legs[0], legs[1]


def sampled_voltmeter(
    channel: Channel,
    legs: tuple[Leg, Leg],
    delay_s: float,
    noise_v: float,
    rate_hz: float,
    phase: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward?, platform angle, volts) of the readings taken while the platform turned.

    What `DeviceModel.voltmeter_volts` gives at time t: the channel at the platform angle of t − τ
    (the ДУС lags), at the drift of time t, plus independent Gaussian noise ``noise_v`` per reading.
    The reading is paired with the angle at t. Readings in the first τ of a leg are not taken: their
    signal shows the platform standing; one at exactly τ after the start, or at the stop, is.
    """
    period_s = 1.0 / rate_hz
    directions, angles, volts = [], [], []
    for leg in legs:
        first = math.ceil((leg.t_start_s + delay_s) / period_s - phase - _GRID_TOLERANCE)
        last = math.floor(leg.t_stop_s / period_s - phase + _GRID_TOLERANCE)
        t_s = (np.arange(first, last + 1) + phase) * period_s
        clean = channel.volts(leg.angle_deg(t_s - delay_s), t_s)
        noise = rng.normal(0.0, noise_v, t_s.size) if noise_v > 0.0 else np.zeros(t_s.size)
        directions.append(np.full(t_s.size, leg.direction == "fwd"))
        angles.append(leg.angle_deg(t_s) % 360.0)
        volts.append(clean + noise)
    return np.concatenate(directions), np.concatenate(angles), np.concatenate(volts)


def run_series(condition: Condition, geometry: Geometry, seed: int) -> SeriesRecord:
    """One simulated series under ``condition`` from ``geometry``; ``seed`` drives every random draw."""
    model = build_model(condition, geometry, seed)
    channel = Channel.of(model)
    legs = run_legs(model, condition)
    trips = model.trip_history()
    moving = [t for t in trips if any(leg.t_start_s <= t.t_s <= leg.t_stop_s for leg in legs)]
    direction, angle, volts = sampled_voltmeter(
        channel,
        legs,
        condition.delay_s,
        condition.noise_v,
        condition.sample_rate_hz,
        geometry.sample_phase,
        np.random.default_rng([seed, 1]),
    )
    return SeriesRecord(
        trips=tuple(trips if condition.keep_trips_after_stop else moving),
        trips_after_stop=len(trips) - len(moving),
        sample_direction=direction,
        sample_angle_deg=angle,
        sample_volts=volts,
        true_eps_n_deg=model.eps_n_deg(),
        channel=channel,
        legs=legs,
    )
