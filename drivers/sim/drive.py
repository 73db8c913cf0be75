"""The platform's drive: its motion as pieces of constant rate (start time, unwrapped angle, rate),
RUN, direction, speed, a target travel and a fault, and what its status registers report."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from drivers.sim.fifo import Trip

Direction = Literal["fwd", "rev"]
_TARGET_ROUNDING_DEG = 1e-6


@dataclass(frozen=True)
class MotionPiece:
    """A stretch of the platform's motion at one rate: from ``t_from_s`` (the unwrapped angle
    ``angle_from_deg`` then) to ``t_to_s``, at ``rate_dps`` (0 standing)."""

    t_from_s: float
    t_to_s: float
    angle_from_deg: float
    rate_dps: float


class MotionListener(Protocol):
    """What follows the platform as simulated time passes (the drive's sampling output,
    `drivers.sim.sampling_output`). Its methods are called with the model's lock held: they must not
    call the model back."""

    def advanced(self, pieces: list[MotionPiece]) -> None:
        """The motion over the stretch of time just simulated, in order."""

    def run_started(self) -> None:
        """RUN went to 1."""

    def history_needed_from_s(self) -> float | None:
        """The earliest time whose signal the listener still needs (its readings not yet evaluated),
        so the drive keeps its motion from there; None: nothing pending."""


class Drive:
    """The drive reaches its speed at once and stops at once (`drivers.sim.model`'s simplifications)."""

    def __init__(self) -> None:
        self.history_from_s = -math.inf
        """The motion is known from this time on (earlier pieces forgotten)."""
        self.seg_t = [0.0]
        self.seg_a = [0.0]
        self.seg_r = [0.0]
        self.running = False
        self.direction: Direction = "fwd"
        self.speed_dps = 1.0
        self.run_start_deg = 0.0
        self.t_stop = 0.0
        self.fault = False
        self.target_travel_deg: float | None = None
        """Where a run stops by itself (degrees of travel either way); None: it turns until RUN=0."""

    def angle_at(self, t_s: np.ndarray) -> np.ndarray:
        """Unwrapped platform angle (degrees) at the given simulated times."""
        seg_t = np.asarray(self.seg_t)
        idx = np.clip(np.searchsorted(seg_t, t_s, side="right") - 1, 0, None)
        angles: np.ndarray = np.asarray(self.seg_a)[idx] + np.asarray(self.seg_r)[idx] * (t_s - seg_t[idx])
        return angles

    def angle(self, t_s: float) -> float:
        """Unwrapped platform angle (degrees) at one simulated time."""
        return float(self.angle_at(np.array([t_s]))[0])

    def rate_at(self, t_s: float) -> float:
        idx = max(int(np.searchsorted(np.asarray(self.seg_t), t_s, side="right")) - 1, 0)
        return self.seg_r[idx]

    def target_reached_at(self, t_s: float) -> float | None:
        """The simulated time, from ``t_s`` on, at which the run reaches its target travel (``t_s``
        itself if it is there already); None without a run, a target or motion."""
        target, rate = self.target_travel_deg, self.seg_r[-1]
        if not self.running or target is None or rate == 0.0:
            return None
        travel = self.angle(t_s) - self.run_start_deg
        if abs(travel) >= target:
            return t_s
        return t_s + ((target - travel) / rate if rate > 0 else (target + travel) / -rate)

    def stop(self, t_s: float, rev_speed_ratio: float) -> None:
        self.running = False
        self.t_stop = t_s
        self.new_piece(t_s, rev_speed_ratio)

    def stop_at_target(self, t_s: float, rev_speed_ratio: float) -> None:
        """Stop on reaching the target: at exactly the start's angle plus or minus the target travel
        (which the time of arrival gives to rounding), or where the platform is if it was beyond."""
        assert self.target_travel_deg is not None
        travel = self.angle(t_s) - self.run_start_deg
        self.stop(t_s, rev_speed_ratio)
        if abs(abs(travel) - self.target_travel_deg) < _TARGET_ROUNDING_DEG:
            self.seg_a[-1] = self.run_start_deg + math.copysign(self.target_travel_deg, travel)

    def fastest_rate_dps(self) -> float:
        """The largest speed of the motion still remembered."""
        return max(abs(r) for r in self.seg_r)

    def new_piece(self, t_s: float, rev_speed_ratio: float) -> None:
        """Start a new constant-rate piece of motion at ``t_s`` (the reverse speed times ``rev_speed_ratio``)."""
        angle = self.angle(t_s)
        if self.running:
            rate = self.speed_dps if self.direction == "fwd" else -self.speed_dps * rev_speed_ratio
        else:
            rate = 0.0
        if self.seg_t[-1] == t_s:
            self.seg_a[-1], self.seg_r[-1] = angle, rate
        else:
            self.seg_t.append(t_s)
            self.seg_a.append(angle)
            self.seg_r.append(rate)

    def forget_before(self, horizon_s: float) -> None:
        """Drop the pieces that ended before ``horizon_s``: nothing will ask for those times again."""
        while len(self.seg_t) > 1 and self.seg_t[1] < horizon_s:
            del self.seg_t[0], self.seg_a[0], self.seg_r[0]
            self.history_from_s = self.seg_t[0]

    def motion(self, t_from_s: float, t_to_s: float) -> list[MotionPiece]:
        """The motion over [t_from, t_to], piece by piece at constant rate."""
        seg_t, seg_a, seg_r = self.seg_t, self.seg_a, self.seg_r
        first = max(int(np.searchsorted(np.asarray(seg_t), t_from_s, side="right")) - 1, 0)
        pieces = []
        for k in range(first, len(seg_t)):
            start = t_from_s if k == first else seg_t[k]
            end = min(seg_t[k + 1], t_to_s) if k + 1 < len(seg_t) else t_to_s
            pieces.append(MotionPiece(start, end, seg_a[k] + seg_r[k] * (start - seg_t[k]), seg_r[k]))
            if end >= t_to_s:
                break
        return pieces

    def place(self, t_s: float, angle_deg: float) -> None:
        """Put the stopped platform at ``angle_deg`` (a test's starting point; a real drive cannot)."""
        shift = float(angle_deg) - self.angle(t_s)
        self.seg_t, self.seg_a, self.seg_r = [t_s], [float(angle_deg)], [0.0]
        self.run_start_deg += shift


@dataclass(frozen=True)
class PlatformState:
    """What the drive reports: the contents of its status registers, in engineering units.

    Its fields are those of `drivers.modbus_platform.PlatformStatus` on purpose: this is the drive
    the driver reads, kept apart as the independent truth."""

    running: bool
    direction: Direction
    speed_dps: float
    angle_deg: float
    travel_deg: float
    rotating: bool
    at_speed: bool
    fault: bool
    overflow: bool
    events_waiting: int
    events: tuple[Trip, ...] = ()
    first_event_seq: int = 1
    """The number of the oldest waiting trip (trips kept by the FIFO are numbered from 1), or of the
    next one when none waits."""
    target_travel_deg: float | None = None
