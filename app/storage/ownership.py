"""Who owns a run: the process that runs it holds a lock for it, which the system releases the moment
that process ends, however it ends (SIGKILL included).

A run recorded ``running`` whose lock nobody holds is *interrupted*: its owner is gone. The check is
the lock itself, never a timer (a run may wait hours for an operator) nor a process id alone (ids are
reused). Claiming a run takes its lock without waiting, so two processes can never own one run.

`RunOwnership` is the interface, `owners_of` gives a database's: a SQLite file's is `FileLocks`, an
``flock`` on a file beside the database per run; a lab's PostgreSQL server's is `AdvisoryLocks`, a
session advisory lock per run held by the owner's connection, which the server drops when that
connection ends (the process dead, or its machine cut off), seen by every station in ``pg_locks``.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from app.errors import NpoError
from app.storage.connection import DatabaseError

if TYPE_CHECKING:
    from app.storage.connection import Connection

CLAIM_RETRY_S = 0.5
"""How long a claim retries: `FileLocks.held` takes a shared lock for an instant, and a claim that
meets one must not be refused for it."""


class RunOwned(NpoError):
    """The run is owned by a live process: it cannot be claimed by another."""

    def __init__(self, run_id: int) -> None:
        super().__init__(f"run {run_id} is being run by another process: one process owns a run at a time")
        self.run_id = run_id


class RunOwnership(Protocol):
    """The locks of the runs this process owns, and the check of another's."""

    def claim(self, run_id: int) -> None:
        """Own ``run_id`` (hold its lock until `release` or the end of this process); `RunOwned` if a
        live process (this one included) already does."""

    def release(self, run_id: int, *, finished: bool = False) -> None:
        """Give the run up; ``finished``: it will never be claimed again (its lock may be removed)."""

    def held(self, run_id: int) -> bool:
        """Some live process owns ``run_id`` (this one included)."""

    def close(self) -> None:
        """Release every run this object owns."""


class FileLocks:
    """``<database>-run-<id>.lock`` beside the database, ``flock``-ed exclusively by the owner.

    ``flock`` locks belong to an open file: the system drops them when the owner's process ends, a
    second open of the same file (in any process, this one included) sees them, and the descriptor is
    not inherited by the programs this process starts. A finished run's lock file is removed: whoever
    claims a run checks its recorded status after taking the lock, so a claim racing the removal finds
    the run finished."""

    def __init__(self, database: Path) -> None:
        self.database = Path(database)
        self._owned: dict[int, int] = {}

    def path(self, run_id: int) -> Path:
        return self.database.with_name(f"{self.database.name}-run-{run_id}.lock")

    def claim(self, run_id: int) -> None:
        if run_id in self._owned:
            raise RunOwned(run_id)
        path = self.path(run_id)
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
        except OSError as error:
            raise NpoError(f"{path}: cannot create the lock of run {run_id}: {error.strerror}") from None
        deadline = time.monotonic() + CLAIM_RETRY_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as error:
                if error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN) or time.monotonic() > deadline:
                    os.close(fd)
                    if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                        raise RunOwned(run_id) from None
                    raise NpoError(f"{path}: cannot lock run {run_id}: {error.strerror}") from None
                time.sleep(0.01)
        self._owned[run_id] = fd

    def release(self, run_id: int, *, finished: bool = False) -> None:
        fd = self._owned.pop(run_id, None)
        if fd is None:
            return
        if finished:
            self.path(run_id).unlink(missing_ok=True)
        os.close(fd)

    def held(self, run_id: int) -> bool:
        if run_id in self._owned:
            return True
        try:
            fd = os.open(self.path(run_id), os.O_RDONLY | os.O_CLOEXEC)
        except FileNotFoundError:
            return False
        except PermissionError:
            return True  # another account's lock cannot be tested from here: taken to be owned
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                return True
            raise
        finally:
            os.close(fd)  # closing drops the shared lock too
        return False

    def close(self) -> None:
        for run_id in list(self._owned):
            self.release(run_id)


RUN_LOCK_CLASS = 0x4E504F
"""The first key of a run's advisory lock (``pg_try_advisory_lock(RUN_LOCK_CLASS, run_id)``): the
two-key space, apart from the writers' one-key lock (`app.storage.server.WRITER_LOCK`)."""


class AdvisoryLocks:
    """A run's session advisory lock on the server, taken by the store's connection.

    A session may take its own advisory lock again, so a claim checks this object's runs first; the
    locks of other sessions (other processes, other stations) are read from ``pg_locks`` without
    taking them."""

    def __init__(self, conn: Connection) -> None:
        self.conn = conn
        self._owned: set[int] = set()

    def claim(self, run_id: int) -> None:
        if run_id in self._owned:
            raise RunOwned(run_id)
        deadline = time.monotonic() + CLAIM_RETRY_S
        while not self.conn.execute("SELECT pg_try_advisory_lock(?, ?)", (RUN_LOCK_CLASS, run_id)).fetchone()[0]:
            if time.monotonic() > deadline:
                raise RunOwned(run_id)
            time.sleep(0.01)
        self._owned.add(run_id)

    def release(self, run_id: int, *, finished: bool = False) -> None:
        if run_id in self._owned:
            self._owned.discard(run_id)
            self.conn.execute("SELECT pg_advisory_unlock(?, ?)", (RUN_LOCK_CLASS, run_id))

    def held(self, run_id: int) -> bool:
        if run_id in self._owned:
            return True
        return bool(
            self.conn.execute(
                "SELECT EXISTS (SELECT 1 FROM pg_locks WHERE locktype = 'advisory' AND granted "
                "AND database = (SELECT oid FROM pg_database WHERE datname = current_database()) "
                "AND classid::bigint = ? AND objid::bigint = ? AND objsubid = 2)",
                (RUN_LOCK_CLASS, run_id),
            ).fetchone()[0]
        )

    def close(self) -> None:
        """Released at once: the server drops a closed connection's locks only as its backend exits,
        a moment after the close (a lost connection's are dropped already)."""
        owned, self._owned = self._owned, set()
        if owned:
            with contextlib.suppress(*DatabaseError):
                self.conn.execute("SELECT pg_advisory_unlock_all()")


def owners_of(location: Path | str, conn: Connection) -> RunOwnership:
    """The ownership of the runs of the database at ``location`` (a SQLite file or a server's URL)."""
    if isinstance(location, Path):
        return FileLocks(location)
    return AdvisoryLocks(conn)
