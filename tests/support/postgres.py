"""A throwaway PostgreSQL cluster for the tests: Debian's server, initdb in a temporary folder, a Unix
socket there and no TCP port, stopped at the end of the session.

The server refuses to run as root: under root (CI, this machine) it runs as the ``postgres`` account
through ``runuser``. Each test gets a database of its own, cloned from a template that holds the
migrated schema (``CREATE DATABASE … TEMPLATE``: milliseconds, where migrating would take longer).
Without PostgreSQL the tests that need it fail under CI (``.ci/run`` installs it) and are skipped
elsewhere, saying why.
"""

from __future__ import annotations

import itertools
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psycopg
import pytest

from app.storage.server import upgrade_server

BIN = Path(os.environ.get("NPO_PG_BIN", "/usr/lib/postgresql/15/bin"))
PORT = 5432
"""Only the socket's name: the server listens on no TCP address."""
TEMPLATE = "npo_template"


def missing() -> str | None:
    """Why no cluster can be started here, or None."""
    if not (BIN / "initdb").exists():
        return f"PostgreSQL is not installed ({BIN}/initdb not found): apt-get install postgresql"
    if os.geteuid() == 0:
        try:
            pwd.getpwnam("postgres")
        except KeyError:
            return "running as root and there is no 'postgres' account to run the server as"
    return None


class Cluster:
    def __init__(self) -> None:
        self.folder = Path(tempfile.mkdtemp(prefix="npo-pg-"))
        self.data = self.folder / "data"
        self._names = itertools.count(1)
        self.running = False

    @staticmethod
    def _prefix() -> list[str]:
        return ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []

    def _as_server_user(self, *command: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*self._prefix(), *command], capture_output=True, text=True, check=False, timeout=120)

    def _checked(self, *command: str) -> None:
        done = self._as_server_user(*command)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}): {done.stderr or done.stdout}")

    def start(self) -> None:
        if os.geteuid() == 0:
            shutil.chown(self.folder, "postgres", "postgres")
        os.chmod(self.folder, 0o700)
        self._checked(str(BIN / "initdb"), "-D", str(self.data), "-A", "trust", "-U", "postgres", "--no-sync")
        self.restart()
        with psycopg.connect(self.url("postgres"), autocommit=True) as conn:
            conn.execute(f"CREATE DATABASE {TEMPLATE}")
        upgrade_server(self.url(TEMPLATE))

    def restart(self) -> None:
        options = f"-k {self.folder} -p {PORT} -c listen_addresses='' -c fsync=off -c full_page_writes=off"
        self._checked(str(BIN / "pg_ctl"), "-D", str(self.data), "-o", options, "-w", "-l", str(self.log), "start")
        self.running = True
        # pg_ctl detaches the server: a watchdog stops it if this test process dies without doing so
        stop = " ".join([*self._prefix(), str(BIN / "pg_ctl"), "-D", str(self.data), "-m", "immediate", "stop"])
        self._watchdog = subprocess.Popen(
            ["sh", "-c", f"while kill -0 {os.getpid()} 2>/dev/null; do sleep 1; done; {stop}"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )

    def stop(self, mode: str = "fast") -> None:
        if self.running:
            self._watchdog.kill()
            self._watchdog.wait()
            self._checked(str(BIN / "pg_ctl"), "-D", str(self.data), "-m", mode, "-w", "stop")
            self.running = False

    @property
    def log(self) -> Path:
        return self.folder / "server.log"

    def url(self, database: str, user: str = "postgres") -> str:
        return f"postgresql://{user}@/{database}?host={self.folder}&port={PORT}"

    def new_database(self, *, migrated: bool = True) -> str:
        """The URL of a new database: the current schema (cloned from the template), or empty."""
        name = f"npo_test_{next(self._names)}"
        with psycopg.connect(self.url("postgres"), autocommit=True) as conn:
            conn.execute(f"CREATE DATABASE {name}" + (f" TEMPLATE {TEMPLATE}" if migrated else ""))
        return self.url(name)

    def drop(self, url: str) -> None:
        name = url.split("/")[3].split("?")[0]
        with psycopg.connect(self.url("postgres"), autocommit=True) as conn:
            conn.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")

    def remove(self) -> None:
        try:
            self.stop()
        finally:
            shutil.rmtree(self.folder, ignore_errors=True)


@contextmanager
def cluster() -> Iterator[Cluster]:
    why = missing()
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"the PostgreSQL tests cannot run: {why}", pytrace=False)
        pytest.skip(why)
    started = Cluster()
    try:
        started.start()
        yield started
    finally:
        started.remove()
