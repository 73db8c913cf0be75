"""Against password guessing: failed sign-ins counted per account name and per client address.

Each failure makes the answer to the next one slower (``BASE_DELAY_S`` doubling up to
``MAX_DELAY_S``); ``ACCOUNT_FAILURES`` failures on one name, or ``ADDRESS_FAILURES`` from one
address, within ``WINDOW_S`` lock that name or address for ``LOCK_S``: every sign-in there gets 429
with Retry-After, the right password included, until the lock ends. The name is counted as typed
(case-blind) whether or not such a user exists, so neither the delays nor the lock tell who has an
account. A successful sign-in clears its name's count, not its address's (one's own account must
not reset a guesser's count). The counts live in the server's memory, at most ``MAX_KEYS`` of them.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

ACCOUNT_FAILURES = 5
ADDRESS_FAILURES = 20
WINDOW_S = 15 * 60.0
LOCK_S = 5 * 60.0
BASE_DELAY_S = 0.25
MAX_DELAY_S = 4.0
MAX_KEYS = 10_000

log = logging.getLogger("npo.web")


@dataclass
class _Count:
    failures: int
    last: float
    locked_until: float = 0.0


class SignInThrottle:
    def __init__(
        self,
        account_failures: int = ACCOUNT_FAILURES,
        address_failures: int = ADDRESS_FAILURES,
        lock_s: float = LOCK_S,
        window_s: float = WINDOW_S,
        base_delay_s: float = BASE_DELAY_S,
        max_delay_s: float = MAX_DELAY_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.limits = {"account": account_failures, "address": address_failures}
        self.lock_s, self.window_s = lock_s, window_s
        self.base_delay_s, self.max_delay_s = base_delay_s, max_delay_s
        self.clock = clock
        self._counts: dict[tuple[str, str], _Count] = {}
        self._lock = threading.Lock()

    @staticmethod
    def _keys(name: str, address: str) -> tuple[tuple[str, str], tuple[str, str]]:
        return ("account", name.strip().casefold()), ("address", address)

    def retry_after_s(self, name: str, address: str) -> int | None:
        """Whole seconds until the lock on ``name`` or ``address`` ends; None: not locked."""
        now = self.clock()
        with self._lock:
            left = max(
                (c.locked_until - now for k in self._keys(name, address) if (c := self._counts.get(k))), default=0
            )
        return math.ceil(left) if left > 0 else None

    def failed(self, name: str, address: str) -> float:
        """Count a failure; the delay before answering it. A lock it starts is logged."""
        now = self.clock()
        delay = 0.0
        with self._lock:
            self._prune(now)
            for key in self._keys(name, address):
                count = self._counts.get(key)
                if count is None or now - count.last > self.window_s:
                    count = self._counts[key] = _Count(0, now)
                count.failures += 1
                count.last = now
                delay = max(delay, min(self.max_delay_s, self.base_delay_s * 2 ** (count.failures - 1)))
                if count.failures >= self.limits[key[0]] and count.locked_until <= now:
                    count.locked_until = now + self.lock_s
                    log.warning(
                        "sign-in locked for %.0f s: %d failed sign-ins for the %s %r / "
                        "вход заблокирован на %.0f с: %d неудачных попыток входа (%s %r)",
                        self.lock_s,
                        count.failures,
                        key[0],
                        key[1],
                        self.lock_s,
                        count.failures,
                        "учётная запись" if key[0] == "account" else "адрес",
                        key[1],
                    )
        return delay

    def succeeded(self, name: str) -> None:
        with self._lock:
            self._counts.pop(self._keys(name, "")[0], None)

    def _prune(self, now: float) -> None:
        if len(self._counts) < MAX_KEYS:
            return
        for key in [k for k, c in self._counts.items() if now - c.last > self.window_s and c.locked_until <= now]:
            del self._counts[key]
        while len(self._counts) >= MAX_KEYS:  # still full: the oldest unlocked goes first
            oldest = min(self._counts, key=lambda k: (self._counts[k].locked_until > now, self._counts[k].last))
            del self._counts[oldest]
