"""The drive's event FIFO: the comparator's trips wait there until the controller acknowledges them.
Full, it refuses new trips (the newest are lost) and raises a sticky overflow flag. The trips it
keeps are numbered in order from 1 (`first_seq`), so an acknowledgement can name the last one taken."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Trip:
    """One comparator trip as the model produced it; ``t_s`` is simulated time (truth for tests)."""

    t_s: float
    angle_deg: float
    slope: Literal["up", "down"]
    direction: Literal["fwd", "rev"]


class EventFifo:
    def __init__(self, capacity: int, log_size: int) -> None:
        self.capacity = capacity
        self.waiting: deque[Trip] = deque()
        self.overflow = False
        self.lost = 0
        self.dropped = 0
        self.log: deque[Trip] = deque(maxlen=log_size)
        """Truth: every trip the comparator made (the last ``log_size``), lost ones included."""

    def push(self, trip: Trip) -> None:
        self.log.append(trip)
        if len(self.waiting) >= self.capacity:
            self.overflow = True
            self.lost += 1
        else:
            self.waiting.append(trip)

    def peek(self, n: int) -> list[Trip]:
        """The ``n`` oldest events waiting (not removed)."""
        return list(self.waiting)[: max(n, 0)]

    @property
    def first_seq(self) -> int:
        """The number of the oldest event waiting, or of the next one kept when none waits."""
        return self.dropped + 1

    def ack(self, k: int) -> None:
        """Drop the ``k`` oldest events (all of them if fewer are waiting)."""
        for _ in range(min(max(k, 0), len(self.waiting))):
            self.waiting.popleft()
            self.dropped += 1
