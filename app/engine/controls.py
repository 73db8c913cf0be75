"""How a run is stopped from outside its steps: requests honoured at checkpoints, and the two ways a
step's work ends early."""

from __future__ import annotations

import threading
from typing import Any


class Interrupted(Exception):
    """The operator asked to pause or abort while a step was running."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class RunAborted(Exception):
    """The run ends now, on the operator's word or a failed check marked `on_fail: abort`.

    A failed step of any other kind (a declined instruction, a trim that did not reach its limits,
    a value that could not be computed) is put to the operator: go on, retry it, or abort. A failed
    check goes on (`on_fail: continue`, its default), asks (`ask`) or stops the run (`abort`).
    ``said``: why, as the catalogue says it (`drivers.texts.said`), for the run's log."""

    def __init__(self, message: str = "", said: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.said = said


class Stopped(BaseException):
    """The process is stopping (SIGTERM, the console shutting down): the run stops where it is, its
    current step recorded as interrupted, the bench torn down, and it stays resumable.

    A BaseException, as KeyboardInterrupt is: the engine records operator and driver errors as a
    step's outcome, but this must pass through all of that."""


class Controls:
    """Requests from outside the run's thread (a web button, a signal), honoured at checkpoints."""

    def __init__(self) -> None:
        self._request: str | None = None
        self._lock = threading.Lock()

    def request(self, what: str) -> None:
        with self._lock:
            self._request = what

    def take(self) -> str | None:
        if self._request is None:  # nothing asked (the engine takes at every step): no lock to take for that
            return None
        with self._lock:
            request, self._request = self._request, None
        return request

    def checkpoint(self) -> None:
        request = self.take()
        if request in ("pause", "abort"):
            raise Interrupted(request)
