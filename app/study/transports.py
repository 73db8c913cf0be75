"""The εN series through the simulator's real transports, with angle-triggered sampling: how close the
harmonic fit comes to its Cramér–Rao bound when the readings come over the links the bench uses, and
the rotation time each estimator needs to reach a target u(εN).

Unlike the in-process Monte Carlo (app.study.runner), each series here is the bench's own: a
`drivers.sim.bench.SimulatedBench` with its Modbus TCP server and SCPI sockets, running at a time
scale (1: real time; 100: a hundred simulated seconds a second), driven by the real drivers
(`drivers.modbus_platform`, `drivers.scpi_dmm`) and sampled by `app.engine.sampled_series`, the
code the series step uses. The drive's sampling output triggers the voltmeter, the readings are
paired with the pulses' angles by their order, and the comparator's trips come over the same link.
Several benches run side by side (threads), each its share of the series, each seeded apart.

The truth is the model's εN; the harmonic fit's bound is the CRB for the readings taken (their
angles), with the voltmeter's noise σ and the amplitude the readings carry: the ДУС amplitude A times
sinc(ω·T/2), T the integration window, over which each reading averages the rotating signal.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from app.engine.sampled_series import run_sampled_series
from app.engine.triggered_sampling import SamplingStepError, sampling_step_deg
from app.maths.angles import wrap_180
from app.maths.bounds import efficiency
from app.maths.eps_n import EpsNError, Event, eps_n_from_events
from app.study.limits import comparator_expected_std_deg, harmonic_crb_deg
from app.study.series import Channel
from drivers.modbus_platform import ModbusPlatform
from drivers.scpi_dmm import MAINS_HZ, ScpiDmm
from drivers.sim.bench import SimulatedBench
from drivers.sim.scpi_server import TcpScpiServer

TARGETS_ARCSEC = (10.0, 3.0)
"""The targets of u(εN) the rotation times are given for."""
MAX_TURNS = 100_000
"""Beyond this a target counts as out of reach."""


@dataclass(frozen=True)
class TransportCondition:
    """One setting of the bench for the series (units in the names); ``reading_memory`` is the
    voltmeter's (512: a 34401A, 10,000: a 34461A). ``request_step_s`` puts the benches on the stepped
    clock (`drivers.sim.bench`; ``time_scale`` is then ignored): the readings, taken on the pulses,
    are the same whatever the step, and are then the same on every run, whatever the machine's load."""

    time_scale: float = 100.0
    speed_dps: float = 6.0
    turns: int = 1
    noise_v: float = 0.001
    nplc: float = 1.0
    reading_memory: int = 10_000
    latency_s: float = 0.0005
    request_step_s: float | None = None

    @property
    def clock(self) -> str:
        """``stepped clock`` or ``100×``."""
        return "stepped clock" if self.request_step_s is not None else f"{self.time_scale:g}×"

    @property
    def window_s(self) -> float:
        return self.nplc / MAINS_HZ

    def trigger_interval_s(self) -> float:
        return ScpiDmm.trigger_interval_for(self.nplc)

    def step_deg(self, turns: float | None = None) -> float:
        return sampling_step_deg(
            self.speed_dps, self.turns if turns is None else turns, self.trigger_interval_s(), self.reading_memory
        )

    def readings(self, turns: float) -> int:
        """The readings the fit gets from a series of ``turns`` each way (the lead of each left out);
        0 if the voltmeter's memory cannot hold even one a turn."""
        try:
            step = self.step_deg(turns)
        except SamplingStepError:
            return 0
        per_direction = math.floor(360.0 * turns / step * (1.0 + 1e-12))
        lead = math.ceil(0.05 * 360.0 * turns / step - 1e-9)
        return 2 * (per_direction - lead)

    def rotation_s(self, turns: float) -> float:
        return 2.0 * 360.0 * turns / self.speed_dps


@dataclass(frozen=True)
class TransportSeries:
    """One series: each estimator's error against the truth (None: it refused), the harmonic fit's own
    u and its bound, the comparator's expected spread."""

    harmonic_error_deg: float | None
    harmonic_u_deg: float | None
    harmonic_crb_deg: float | None
    readings: int
    comparator_error_deg: float | None
    comparator_expected_deg: float | None
    pairs: int
    failure: str | None = None


@dataclass(frozen=True)
class TransportSummary:
    condition: TransportCondition
    series: tuple[TransportSeries, ...]

    def _errors(self, name: str) -> np.ndarray:
        return np.array(
            [getattr(s, f"{name}_error_deg") for s in self.series if getattr(s, f"{name}_error_deg") is not None]
        )

    def std_deg(self, name: str) -> float | None:
        """The spread of the errors about zero (the truth is known: every series is one degree of freedom)."""
        errors = self._errors(name)
        return float(math.sqrt(np.mean(errors**2))) if errors.size else None

    @property
    def crb_deg(self) -> float | None:
        bounds = [s.harmonic_crb_deg for s in self.series if s.harmonic_crb_deg is not None]
        return float(math.sqrt(np.mean(np.square(bounds)))) if bounds else None

    @property
    def reported_u_deg(self) -> float | None:
        """√(mean u²) of the u each fit reported: the bound the fit itself states."""
        us = [s.harmonic_u_deg for s in self.series if s.harmonic_u_deg is not None]
        return float(math.sqrt(np.mean(np.square(us)))) if us else None

    @property
    def comparator_expected_deg(self) -> float | None:
        values = [s.comparator_expected_deg for s in self.series if s.comparator_expected_deg is not None]
        return float(math.sqrt(np.mean(np.square(values)))) if values else None

    @property
    def harmonic_efficiency(self) -> float | None:
        std, bound = self.std_deg("harmonic"), self.crb_deg
        return efficiency(bound, std) if std and bound else None

    @property
    def efficiency_u(self) -> float | None:
        """The Monte Carlo standard error of the efficiency: efficiency·√(2/N)."""
        value, n = self.harmonic_efficiency, self._errors("harmonic").size
        return value * math.sqrt(2.0 / n) if value is not None and n else None

    @property
    def scatter_ratio(self) -> float | None:
        """The errors' spread over the u the fits reported: 1 when the fit states its own accuracy."""
        std, reported = self.std_deg("harmonic"), self.reported_u_deg
        return std / reported if std is not None and reported else None

    @property
    def failures(self) -> list[str]:
        return [s.failure for s in self.series if s.failure is not None]

    def harmonic_turns_for(self, target_deg: float) -> int | None:
        """The fewest whole turns each way whose readings bring the fit's spread to ``target_deg``: the
        measured spread scaled by √(readings now / readings then) (the voltmeter's memory may cap them)."""
        std = self.std_deg("harmonic")
        if std is None:
            return None
        measured = self.condition.readings(self.condition.turns)
        turns = 1
        while turns <= MAX_TURNS:
            readings = self.condition.readings(turns)
            if not readings:
                return None
            if std * math.sqrt(measured / readings) <= target_deg:
                return turns
            turns = turns + 1 if turns < 64 else math.ceil(turns * 1.05)
        return None

    def comparator_turns_for(self, target_deg: float) -> int | None:
        """The comparator's spread falls as 1/√n with the turns (its 4n trips): n × (spread ÷ target)²."""
        std = self.std_deg("comparator")
        if std is None:
            return None
        turns = max(math.ceil(self.condition.turns * (std / target_deg) ** 2 - 1e-9), 1)
        return turns if turns <= MAX_TURNS else None

    def time_ratio(self, target_deg: float) -> float | None:
        """Harmonic ÷ comparator rotation time to reach the target (None if either cannot)."""
        harmonic, comparator = self.harmonic_turns_for(target_deg), self.comparator_turns_for(target_deg)
        return harmonic / comparator if harmonic and comparator else None


def run_series(bench: SimulatedBench, condition: TransportCondition, psi_deg: float) -> TransportSeries:
    """One series on a running bench from azimuth ``psi_deg``, through its Modbus and SCPI servers."""
    model = bench.model
    model.set_attitude_euler(psi_deg, 0.0, 0.0)
    server = bench.voltmeters["y"]
    if not isinstance(server, TcpScpiServer):
        raise TypeError("the transport study reaches the voltmeter on its LAN socket")
    platform = ModbusPlatform(host=bench.host, port=bench.modbus_port, settle_s=0.05)
    voltmeter = ScpiDmm(
        "voltmeter_y",
        server.port,
        host=server.host,
        timeout_s=5.0,
        nplc=condition.nplc,
        reading_memory=condition.reading_memory,
    )
    with platform, voltmeter:
        series = run_sampled_series(
            platform, condition.turns, condition.speed_dps, voltmeter=voltmeter, sampling="triggered"
        )
    truth = model.eps_n_deg()
    channel = Channel.of(model)
    failure = None
    try:
        comparator = eps_n_from_events(Event(e.direction, e.slope, e.angle_deg) for e in series.events)
        comparator_error, pairs = wrap_180(comparator.eps_n_deg - truth), comparator.pairs_used
        expected = comparator_expected_std_deg(
            condition.noise_v, channel.amplitude_v, channel.zero_v, model.comparator_hysteresis_v, pairs
        )
    except EpsNError as error:
        comparator_error, pairs, expected, failure = None, 0, None, f"comparator: {error}"
    fit = series.fit
    if fit is None or series.problem is not None:
        return TransportSeries(None, None, None, len(series.volts), comparator_error, expected, pairs, series.problem)
    rate = math.radians(condition.speed_dps)
    amplitude = channel.amplitude_v * _sinc(rate * condition.window_s / 2.0)
    lag_deg = condition.speed_dps * (model.dus_delay_s - condition.latency_s - condition.window_s / 2.0)
    bound = harmonic_crb_deg(
        np.array([d == "fwd" for d in series.directions]),
        np.array(series.angles_deg),
        amplitude,
        condition.noise_v,
        (channel.phase_deg + lag_deg, channel.phase_deg - lag_deg),
    )
    return TransportSeries(
        wrap_180(fit.eps_n_deg - truth), fit.u_deg, bound, len(series.volts), comparator_error, expected, pairs, failure
    )


def _sinc(x: float) -> float:
    return math.sin(x) / x if x else 1.0


def _bench_share(condition: TransportCondition, seed: int, azimuths: Sequence[float]) -> list[TransportSeries]:
    bench = SimulatedBench(
        seed=seed,
        time_scale=None if condition.request_step_s is not None else condition.time_scale,
        request_step_s=condition.request_step_s,
        trigger_latency_s=condition.latency_s,
        voltmeter_memory=condition.reading_memory,
    )
    bench.model.dus_y.noise_v = condition.noise_v
    bench.model.set_sa1("omega")
    with bench:
        return [run_series(bench, condition, psi) for psi in azimuths]


def run_transport_study(
    condition: TransportCondition,
    series: int,
    seed: int = 0,
    benches: int = 8,
    progress: Callable[[int, int], None] | None = None,
) -> TransportSummary:
    """``series`` series under ``condition`` on ``benches`` simulated benches side by side."""
    if series < 2:
        raise ValueError(f"a spread needs at least 2 series, not {series}")
    rng = np.random.default_rng([seed, 17])
    azimuths = list(360.0 * rng.uniform(0.0, 1.0, series))
    benches = max(1, min(benches, series))
    shares = [azimuths[k::benches] for k in range(benches)]
    seeds = [int(s) for s in np.random.SeedSequence([seed, 18]).generate_state(benches)]
    done: list[TransportSeries] = []
    with ThreadPoolExecutor(max_workers=benches, thread_name_prefix="transport-study") as pool:
        futures = [pool.submit(_bench_share, condition, s, share) for s, share in zip(seeds, shares)]
        for future in futures:
            done += future.result()
            if progress is not None:
                progress(len(done), series)
    return TransportSummary(condition, tuple(done))


DEFAULT_TIME_SCALES = (1.0, 100.0)
REAL_TIME_SPEED_DPS = 24.0
"""Below 10× the platform turns at 24 °/s, one turn each way: a series takes half a minute of real time."""


def default_condition(time_scale: float) -> TransportCondition:
    """2 turns each way at the stage's own 6 °/s (4 min simulated), or 1 turn at 24 °/s in (near) real
    time; the ДУС noise the simulator's 1 mV, the voltmeter a 34461A's 10,000 readings."""
    if time_scale < 10.0:
        return TransportCondition(time_scale=time_scale, speed_dps=REAL_TIME_SPEED_DPS, turns=1)
    return TransportCondition(time_scale=time_scale, speed_dps=6.0, turns=2)
