"""εN from the comparator events of a bidirectional series: the seed's mean of 4n readings.

Each trip estimates εN once shifted by a quarter turn: the ДУС signal A·cos(ε − εN) + b crosses
zero rising at εN − 90° and falling at εN + 90° when ε increases, the other way round when it
decreases. A constant bias, delay or hysteresis moves the forward trips of one slope by some angle
and the reverse trips of the same slope by exactly its opposite, so the mean over equal numbers of
both slopes in both directions cancels them exactly (docs/conventions.md derives it).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from app.maths.angles import circular_mean_deg, wrap_180, wrap_360

DIRECTIONS = ("fwd", "rev")
SLOPES = ("up", "down")
CHATTER_DEG = 1.0
"""Trips closer than this (in platform travel) to the previous one are one noisy crossing."""
MIN_PAIR_DEG = 30.0
"""An up and a down trip lie β↑ + β↓ or 360° − (β↑ + β↓) apart: over 90° while the ДУС bias is under
0.7 of the amplitude. Two trips closer than this are not a pair: the first is a transient (a trip as
the platform starts) and is left out."""

# The quarter-turn that brings each trip to an estimate of εN, per (direction, slope).
_QUARTER_TURN_DEG = {("fwd", "up"): 90.0, ("fwd", "down"): -90.0, ("rev", "up"): -90.0, ("rev", "down"): 90.0}


class EpsNError(ValueError):
    """The events do not give εN: a direction without a complete up/down pair, a bad word; ``code`` and
    ``values`` name the refusal and its figures for a caller that says it in the operator's language."""

    def __init__(self, message: str, *, code: str, values: dict[str, object] | None = None) -> None:
        super().__init__(message)
        self.code, self.values = code, dict(values or {})


@dataclass(frozen=True)
class Event:
    direction: str
    slope: str
    angle_deg: float


@dataclass(frozen=True)
class EpsNResult:
    eps_n_deg: float
    pairs_used: int
    """Complete up/down pairs used from each direction (the seed's n)."""
    std_deg: float | None
    """Standard deviation of the n per-pair values (None for n = 1)."""
    u_deg: float | None
    """Standard uncertainty of the mean: std_deg / √n."""
    per_pair_deg: tuple[float, ...]
    """The seed's terms: (ε(2i−1)↑ + ε(2i)↓ + ε′(2i−1)↑ + ε′(2i)↓)/4 on εN's branch, i = 1…n."""
    lag_deg: float
    """Half the forward-minus-reverse difference: what delay and hysteresis shifted each way."""
    pairs_available: dict[str, int] = field(default_factory=dict)
    chatter_removed: int = 0
    events_ignored: int = 0


def _check(events: Iterable[Event]) -> list[Event]:
    checked = []
    for index, event in enumerate(events, start=1):
        if event.direction not in DIRECTIONS:
            raise EpsNError(
                f"event {index}: direction {event.direction!r} is not one of fwd, rev",
                code="bad_direction",
                values={"index": index, "word": repr(event.direction)},
            )
        if event.slope not in SLOPES:
            raise EpsNError(
                f"event {index}: slope {event.slope!r} is not one of up, down",
                code="bad_slope",
                values={"index": index, "word": repr(event.slope)},
            )
        if not math.isfinite(event.angle_deg):
            raise EpsNError(
                f"event {index}: angle {event.angle_deg} is not a finite number",
                code="angle_not_finite",
                values={"index": index},
            )
        checked.append(event)
    return checked


def debounce(events: Sequence[Event], chatter_deg: float = CHATTER_DEG) -> tuple[list[Event], int]:
    """Collapse each burst of trips within ``chatter_deg`` of one another into its first trip.

    A burst of an odd number of alternating trips is one crossing with an opposite-and-back pair of
    chatter; a burst of an even number crosses nothing and goes altogether.
    """
    kept: list[Event] = []
    removed = 0
    burst: list[Event] = []

    def close_burst() -> None:
        nonlocal removed
        if len(burst) % 2:
            kept.append(burst[0])
            removed += len(burst) - 1
        else:
            removed += len(burst)
        burst.clear()

    for event in events:
        if burst and abs(wrap_180(event.angle_deg - burst[-1].angle_deg)) >= chatter_deg:
            close_burst()
        burst.append(event)
    if burst:
        close_burst()
    return kept, removed


def _travel_deg(first: Event, second: Event) -> float:
    """How far the platform turned from one trip to the next, in the direction of rotation."""
    turned = second.angle_deg - first.angle_deg
    return (turned if first.direction == "fwd" else -turned) % 360.0


def _pairs(events: Sequence[Event]) -> tuple[list[tuple[float, float]], int]:
    """Consecutive opposite-slope trips as pairs of εN estimates; a lone trip is skipped."""
    pairs: list[tuple[float, float]] = []
    index = ignored = 0
    while index + 1 < len(events):
        first, second = events[index], events[index + 1]
        if first.slope != second.slope and _travel_deg(first, second) >= MIN_PAIR_DEG:
            pairs.append(
                (
                    first.angle_deg + _QUARTER_TURN_DEG[(first.direction, first.slope)],
                    second.angle_deg + _QUARTER_TURN_DEG[(second.direction, second.slope)],
                )
            )
            index += 2
        else:
            ignored += 1
            index += 1
    ignored += len(events) - index
    return pairs, ignored


def eps_n_from_events(events: Iterable[Event], chatter_deg: float = CHATTER_DEG) -> EpsNResult:
    """εN = (1/4n)·Σ over n pairs each way; the forward pairs nearest the reversal are used with
    the reverse pairs nearest it, so a slow drift of the bias also cancels to first order."""
    checked = _check(events)
    pairs: dict[str, list[tuple[float, float]]] = {}
    removed = ignored = 0
    for direction in DIRECTIONS:
        kept, chatter = debounce([e for e in checked if e.direction == direction], chatter_deg)
        pairs[direction], lone = _pairs(kept)
        removed += chatter
        ignored += lone
        if not pairs[direction]:
            raise EpsNError(
                f"direction {direction} has no complete up/down pair of comparator events",
                code="no_pair",
                values={"direction": direction},
            )
    n = min(len(pairs["fwd"]), len(pairs["rev"]))
    fwd, rev = pairs["fwd"][-n:], pairs["rev"][:n]
    estimates = [angle for pair in fwd + rev for angle in pair]
    reference = circular_mean_deg(estimates)

    def unwrapped(pair: tuple[float, float]) -> float:
        return reference + sum(wrap_180(angle - reference) for angle in pair) / 2.0

    fwd_values = [unwrapped(pair) for pair in fwd]
    rev_values = [unwrapped(pair) for pair in rev]
    per_pair = [(f + r) / 2.0 for f, r in zip(fwd_values, reversed(rev_values))]
    mean = math.fsum(per_pair) / n
    eps_n = wrap_360(mean)
    branch = eps_n - mean
    std = statistics.stdev(per_pair) if n > 1 else None
    return EpsNResult(
        eps_n_deg=eps_n,
        pairs_used=n,
        std_deg=std,
        u_deg=std / math.sqrt(n) if std is not None else None,
        per_pair_deg=tuple(value + branch for value in per_pair),
        lag_deg=(math.fsum(fwd_values) - math.fsum(rev_values)) / (2.0 * n),
        pairs_available={d: len(p) for d, p in pairs.items()},
        chatter_removed=removed,
        events_ignored=ignored,
    )
