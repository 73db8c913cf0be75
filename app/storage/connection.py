"""Opening the results database: a SQLite file (WAL, foreign keys, migrations by PRAGMA user_version),
or a lab's PostgreSQL server given by a ``postgresql://`` URL (`app.storage.server`)."""

from __future__ import annotations

import contextlib
import functools
import logging
import os
import re
import sqlite3
import stat
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias
from urllib.parse import urlsplit, urlunsplit

from app.errors import NpoError

if TYPE_CHECKING:
    from app.storage.server import ServerConnection, ServerRow

DEFAULT_DB = "npo.sqlite"
SERVER_SCHEMES = ("postgresql://", "postgres://")
DIALECTS = ("sqlite", "postgresql")
_MIGRATION_NAME = re.compile(r"^(\d{3})_[a-z0-9_]+\.sql$")
_log = logging.getLogger("npo.storage")
_warned: set[tuple[str, str]] = set()


class StorageError(NpoError):
    """The database cannot be opened or written: named, never a traceback."""


class ServerError(Exception):
    """The PostgreSQL server refused a statement (psycopg's error, without importing psycopg here)."""


class ServerIntegrityError(ServerError):
    """A constraint or a trigger of the server's schema refused a write."""


Connection: TypeAlias = "sqlite3.Connection | ServerConnection"
Row: TypeAlias = "sqlite3.Row | ServerRow"
"""A row read by column name or by position, from either database."""
DatabaseError = (sqlite3.Error, ServerError)
"""What either database raises for a statement it refuses."""
IntegrityError = (sqlite3.IntegrityError, ServerIntegrityError)
"""What either raises for a write its schema refuses."""


def synchronous_mode() -> str:
    """NORMAL unless ``NPO_SYNCHRONOUS=FULL``.

    In WAL mode NORMAL keeps every committed transaction through a killed or crashed process (the
    log is in the operating system's hands at COMMIT); only a power cut can roll back the last few
    commits, and it never corrupts the file. FULL adds an fsync per commit: 0.19 ms here, more than
    the whole engine otherwise spends on a step. A bench on a UPS keeps NORMAL; one without may
    choose FULL.
    """
    mode = os.environ.get("NPO_SYNCHRONOUS", "NORMAL").upper()
    if mode not in ("NORMAL", "FULL", "EXTRA"):
        raise StorageError(f"NPO_SYNCHRONOUS={mode}: use NORMAL or FULL")
    return mode


def is_server(location: str | Path) -> bool:
    """A ``postgresql://`` URL (a lab's server), not a file."""
    return isinstance(location, str) and location.startswith(SERVER_SCHEMES)


def database_location(cli_value: str | None) -> Path | str:
    """``--db FILE|URL``, else ``$NPO_DB``, else ``./npo.sqlite``: a path is a SQLite file, a
    ``postgresql://`` URL a lab's server."""
    value = cli_value or os.environ.get("NPO_DB") or DEFAULT_DB
    return value if is_server(value) else Path(value)


def shown(location: str | Path) -> str:
    """The location as messages print it: a server's URL without its password."""
    if not is_server(location):
        return str(location)
    parts = urlsplit(str(location))
    if parts.password is None:
        return str(location)
    netloc = parts.netloc.replace(f":{parts.password}@", ":***@", 1)
    return urlunsplit(parts._replace(netloc=netloc))


def migrations(dialect: str = "sqlite") -> list[tuple[int, str]]:
    """The numbered migrations, in SQLite's form or (``postgresql``) the server's, of the same numbers."""
    if dialect not in DIALECTS:
        raise ValueError(f"unknown SQL dialect {dialect!r}")
    folder = resources.files("app.storage") / "migrations"
    if dialect == "postgresql":
        folder = folder / "postgresql"
    found = []
    for entry in folder.iterdir():
        match = _MIGRATION_NAME.match(entry.name)
        if match:
            found.append((int(match.group(1)), entry.read_text(encoding="utf-8")))
    found.sort()
    numbers = [number for number, _ in found]
    if numbers != list(range(1, len(numbers) + 1)):
        raise StorageError(f"the migrations are not numbered 001, 002, … without gaps: {numbers}")
    return found


def _create_private(path: Path) -> None:
    """The database file made empty and 0600 (owner only) before SQLite opens it: it holds the console's
    password hashes. SQLite gives its -wal and -shm files the mode of the database file."""
    if not path.parent.exists():
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except FileExistsError:
        pass  # another process created it first: it went through here too
    except OSError as error:
        raise StorageError(f"{path}: cannot create the results database: {error.strerror}") from None


def _warn_once(path: Path, message: str) -> None:
    key = (str(path.resolve()), message)
    if key not in _warned:
        _warned.add(key)
        _log.warning("%s", message)


def check_modes(path: Path) -> None:
    """A warning (once per process) when others may read the database or list its folder."""
    try:
        file_mode = path.stat().st_mode
        folder = path.resolve().parent
        folder_mode = folder.stat().st_mode
    except OSError:
        return  # SQLite's own error, at connect, says what is wrong with the path
    if file_mode & (stat.S_IRGRP | stat.S_IROTH):
        _warn_once(
            path,
            f"warning: {path}: the results database is readable by others (mode {stat.S_IMODE(file_mode):04o}) "
            f"and it holds password hashes: chmod 600 {path}",
        )
    if folder_mode & stat.S_IROTH:
        _warn_once(
            folder,
            f"warning: {folder}: others can read this folder (mode {stat.S_IMODE(folder_mode):04o}), which holds "
            f"the results database {path.name} and its password hashes: chmod o-rwx {folder}",
        )


def connect(location: str | Path, *, create: bool = True) -> Connection:
    """A connection in autocommit mode: every write goes through an explicit ``transaction``. A
    ``postgresql://`` URL connects to a lab's server, whose schema must be this program's."""
    if is_server(location):
        from app.storage.server import open_server  # psycopg takes 0.3 s to import: only a server pays

        return open_server(str(location))
    path = Path(location)
    if not path.exists():
        if not create:
            raise StorageError(f"{path}: no such results database")
        _create_private(path)
    check_modes(path)
    try:
        conn = sqlite3.connect(path, isolation_level=None, timeout=30.0, check_same_thread=False)
        conn.row_factory = sqlite3.Row
        conn.execute("PRAGMA foreign_keys = ON")
        conn.execute("PRAGMA journal_mode = WAL")
        conn.execute(f"PRAGMA synchronous = {synchronous_mode()}")
        migrate(conn)
    except sqlite3.DatabaseError as error:
        raise StorageError(f"{path}: cannot open the results database: {error}") from None
    return conn


def migrate(conn: sqlite3.Connection) -> int:
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    known = migrations()
    if version > len(known):
        raise StorageError(
            f"the database is at schema version {version}, newer than this software "
            f"knows ({len(known)}): upgrade npo-bench"
        )
    for number, script in known[version:]:
        conn.executescript(f"BEGIN IMMEDIATE;\n{script}\nPRAGMA user_version = {number};\nCOMMIT;")
    return len(known)


def upgrade(location: str | Path) -> tuple[int, int]:
    """``npo db upgrade``: apply the migrations the database lacks; (schema version before, after)."""
    if is_server(location):
        from app.storage.server import upgrade_server

        return upgrade_server(str(location))
    path = Path(location)
    before = 0
    if path.exists():
        try:
            with contextlib.closing(sqlite3.connect(path)) as raw:
                before = raw.execute("PRAGMA user_version").fetchone()[0]
        except sqlite3.DatabaseError as error:
            raise StorageError(f"{path}: cannot open the results database: {error}") from None
    connect(path).close()
    return before, len(migrations())


def insert_rows(conn: Connection, table: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """Many rows into one table: SQLite's ``executemany``; the server's ``COPY``, one exchange where an
    ``executemany`` sends a statement a row."""
    if not rows:
        return
    if isinstance(conn, sqlite3.Connection):
        conn.executemany(_insert_sql(table, tuple(columns)), rows)
    else:
        conn.copy_rows(table, columns, rows)


def inserted_ids(conn: Connection, table: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[int]:
    """Many rows into one table, and their ids in the rows' order: on the server in one statement."""
    if isinstance(conn, sqlite3.Connection):
        # the id is the rowid SQLite reports (every table's id is its INTEGER PRIMARY KEY): RETURNING
        # would buffer the row and need a fetch, every step
        sql = _insert_sql(table, tuple(columns))
        ids = []
        for row in rows:
            rowid = conn.execute(sql, row).lastrowid
            assert rowid is not None, "a row inserted has its rowid"
            ids.append(rowid)
        return ids
    return conn.inserted_ids(table, columns, rows)


@functools.lru_cache(maxsize=64)
def _insert_sql(table: str, columns: tuple[str, ...]) -> str:
    # a step's record makes a few of these: built afresh each time, their text was a measurable share of a step
    return f"INSERT INTO {table} ({', '.join(columns)}) VALUES ({', '.join('?' for _ in columns)})"


def begin(conn: Connection) -> None:
    """One writer at a time: SQLite's BEGIN IMMEDIATE, the server's writer lock."""
    if isinstance(conn, sqlite3.Connection):
        conn.execute("BEGIN IMMEDIATE")
    else:
        conn.begin()


class transaction:  # named as the function it replaced: ``with transaction(conn, path) as conn``
    """BEGIN IMMEDIATE … COMMIT, rolled back on any error so nothing half-written is left; a database
    that refuses the write (full, read-only, locked too long, a server gone) is a StorageError naming
    ``path``.

    A class, not a generator: every step the engine records passes through it, and a generator's
    context manager cost a measurable share of a step."""

    __slots__ = ("conn", "path")

    def __init__(self, conn: Connection, path: str | Path) -> None:
        self.conn = conn
        self.path = path

    def __enter__(self) -> Connection:
        try:
            begin(self.conn)
        except DatabaseError as error:
            rollback(self.conn)
            raise StorageError(
                f"{shown(self.path)}: cannot write the results database ({error}); what was committed before is intact"
            ) from None
        except BaseException:  # Stopped (SIGTERM) may come just after BEGIN, before the with-block owns it
            rollback(self.conn)
            raise
        return self.conn

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, trace: object) -> None:
        if kind is None:
            try:
                self.conn.execute("COMMIT")
                return
            except DatabaseError as refused:
                error = refused
            except BaseException:  # SIGTERM's Stopped raised here must not leave the transaction open
                rollback(self.conn)
                raise
        rollback(self.conn)
        if isinstance(error, DatabaseError):
            raise StorageError(
                f"{shown(self.path)}: the results database refused the write ({error}); what was committed before "
                "is intact"
            ) from None


def rollback(conn: Connection) -> None:
    try:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
    except DatabaseError:
        pass  # the database already rolled back (SQLite after SQLITE_FULL, a server connection lost)
