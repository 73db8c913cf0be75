"""A lab's PostgreSQL server as the results database: the thin adapter that runs the store's SQL on it.

The store speaks SQLite's dialect of the common SQL (``?`` placeholders, rows read by name or by
position, ``RETURNING id``); this adapter gives a psycopg connection that face and nothing more: ``?``
becomes ``%s``, a row is a `ServerRow` (like ``sqlite3.Row``), psycopg's errors become
`ServerError`. The schema is the PostgreSQL form of each numbered migration
(``migrations/postgresql/``); the version applied is kept in ``npo_schema``, one row per migration.

A station does not migrate a server: `check_schema` refuses a schema older or newer than this
program, and the administrator applies the migrations with ``npo db upgrade --db URL``
(`upgrade_server`), under a role that may create tables (docs/lab-server.md).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import psycopg
from psycopg import pq

from app.storage.connection import ServerError, ServerIntegrityError, StorageError, migrations, shown
from app.storage.store import now_iso

WRITER_LOCK = 0x4E504F
"""The advisory lock every write transaction takes ("NPO"): writers one at a time, as SQLite's
BEGIN IMMEDIATE makes them, so a look-up then an insert (a device, a procedure, a protocol's next
number) means the same on both."""
MIGRATION_LOCK = 0x4E504F + 1
CONNECT_TIMEOUT_S = 10
ROWS_A_STATEMENT = 1000
"""Rows in one multi-row INSERT: a thousand steps of eleven columns are well inside the protocol's
65,535 parameters a statement."""


class ServerRow:
    """A row read by column name or position, like ``sqlite3.Row``; ``dict(row)`` gives name → value."""

    __slots__ = ("_index", "_values")

    def __init__(self, index: dict[str, int], values: Sequence[Any]) -> None:
        self._index = index
        self._values = values

    def __getitem__(self, key: int | str) -> Any:
        return self._values[self._index[key] if isinstance(key, str) else key]

    def keys(self) -> list[str]:
        return list(self._index)

    def __iter__(self) -> Iterator[Any]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"ServerRow({dict(zip(self._index, self._values))!r})"


def _row_factory(cursor: psycopg.Cursor[Any]) -> Callable[[Sequence[Any]], ServerRow]:
    index = {column.name: number for number, column in enumerate(cursor.description or ())}
    return functools.partial(ServerRow, index)


@functools.lru_cache(maxsize=512)
def _dialect(sql: str) -> str:
    """SQLite's placeholders in psycopg's: ``?`` → ``%s`` (a literal ``%`` doubled)."""
    return sql.replace("%", "%%").replace("?", "%s")


def _translated(error: psycopg.Error) -> ServerError:
    kind = ServerIntegrityError if isinstance(error, psycopg.IntegrityError) else ServerError
    return kind(str(error).strip() or type(error).__name__)


class ServerCursor:
    """The results of one statement."""

    def __init__(self, cursor: psycopg.Cursor[ServerRow]) -> None:
        self._cursor = cursor

    def fetchone(self) -> Any:
        try:
            return self._cursor.fetchone()
        except psycopg.Error as error:
            raise _translated(error) from None

    def fetchall(self) -> list[Any]:
        try:
            return self._cursor.fetchall()
        except psycopg.Error as error:
            raise _translated(error) from None

    def __iter__(self) -> Iterator[Any]:
        return iter(self.fetchall())


class ServerConnection:
    """A connection in autocommit mode, like the SQLite one: writes go through explicit transactions."""

    def __init__(self, conn: psycopg.Connection[ServerRow], where: str) -> None:
        self.raw = conn
        self.where = where
        self._column_types: dict[str, dict[str, int]] = {}

    def execute(self, sql: str, parameters: Sequence[Any] = ()) -> ServerCursor:
        try:
            if parameters:
                return ServerCursor(self.raw.execute(_dialect(sql), tuple(parameters)))
            return ServerCursor(self.raw.execute(sql))
        except psycopg.Error as error:
            raise _translated(error) from None

    def executemany(self, sql: str, rows: Iterable[Sequence[Any]]) -> None:
        try:
            with self.raw.cursor() as cursor:
                cursor.executemany(_dialect(sql), [tuple(row) for row in rows])
        except psycopg.Error as error:
            raise _translated(error) from None

    def inserted_ids(self, table: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[int]:
        """The rows into ``table`` by ``INSERT … VALUES (…), (…), … RETURNING id``, `ROWS_A_STATEMENT` to
        a statement: their ids in the rows' order. One statement, where one a row (pipelined) had the
        server parse and plan each; written with the server's own ``$n`` placeholders, which psycopg
        sends as they are (its ``%s`` are parsed in Python, ten milliseconds for a hundred steps). The
        ids are sorted, since the identity column numbers the rows in the order the statement inserts
        them, its VALUES' order."""
        ids: list[int] = []
        width = len(columns)
        try:
            with psycopg.RawCursor(self.raw, row_factory=_row_factory) as cursor:
                for start in range(0, len(rows), ROWS_A_STATEMENT):
                    chunk = rows[start : start + ROWS_A_STATEMENT]
                    values = ", ".join(
                        "(" + ", ".join(f"${row * width + column + 1}" for column in range(width)) + ")"
                        for row in range(len(chunk))
                    )
                    cursor.execute(
                        f"INSERT INTO {table} ({', '.join(columns)}) VALUES {values} RETURNING id",
                        [value for row in chunk for value in row],
                    )
                    ids += sorted(int(row[0]) for row in cursor.fetchall())
        except psycopg.Error as error:
            raise _translated(error) from None
        return ids

    def copy_rows(self, table: str, columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
        """``COPY table (columns) FROM STDIN`` in the binary format: the rows in one stream (needs only
        INSERT on the table). Binary, since a text COPY has the client format every number and the
        server parse it back: the readings of a backlog took 18 ms of the station's processor as text,
        7 as binary, and the COPY took 7 % less time."""
        types = self._types_of(table)
        try:
            with (
                self.raw.cursor() as cursor,
                cursor.copy(f"COPY {table} ({', '.join(columns)}) FROM STDIN (FORMAT BINARY)") as copy,
            ):
                copy.set_types([types[column] for column in columns])
                for row in rows:
                    copy.write_row(row)
        except psycopg.Error as error:
            raise _translated(error) from None

    def _types_of(self, table: str) -> dict[str, int]:
        """The type (its oid) of each of ``table``'s columns, read from the server once a connection."""
        if table not in self._column_types:
            found = self.execute(
                "SELECT attname, atttypid::bigint FROM pg_attribute "
                "WHERE attrelid = ?::regclass AND attnum > 0 AND NOT attisdropped",
                (table,),
            ).fetchall()
            self._column_types[table] = {row[0]: int(row[1]) for row in found}
        return self._column_types[table]

    def begin(self) -> None:
        """BEGIN, then the writer's lock (see `WRITER_LOCK`)."""
        self.execute(f"BEGIN; SELECT pg_advisory_xact_lock({WRITER_LOCK})")  # one round trip

    @property
    def in_transaction(self) -> bool:
        return self.raw.info.transaction_status != pq.TransactionStatus.IDLE

    def close(self) -> None:
        self.raw.close()


def open_server(url: str) -> ServerConnection:
    """A connection to the server at ``url`` whose schema is this program's (`check_schema`)."""
    conn = _connect(url)
    try:
        check_schema(conn)
    except ServerError as error:  # the server went away between connecting and reading its schema
        conn.close()
        raise StorageError(f"{conn.where}: cannot read the results server's schema: {error}") from None
    except BaseException:
        conn.close()
        raise
    return conn


def _connect(url: str) -> ServerConnection:
    try:
        raw = psycopg.connect(url, autocommit=True, row_factory=_row_factory, connect_timeout=CONNECT_TIMEOUT_S)
    except psycopg.Error as error:
        raise StorageError(f"{shown(url)}: cannot connect to the results server: {str(error).strip()}") from None
    return ServerConnection(raw, shown(url))


def schema_version(conn: ServerConnection) -> int:
    if conn.execute("SELECT to_regclass('npo_schema')").fetchone()[0] is None:
        return 0
    return int(conn.execute("SELECT COALESCE(MAX(version), 0) FROM npo_schema").fetchone()[0])


def check_schema(conn: ServerConnection) -> None:
    version, known = schema_version(conn), len(migrations("postgresql"))
    if version > known:
        raise StorageError(
            f"{conn.where}: the server's schema is at version {version}, newer than this software knows "
            f"({known}): upgrade npo-bench"
        )
    if version < known:
        raise StorageError(
            f"{conn.where}: the server's schema is at version {version}, this software needs {known}: the "
            f"administrator applies the migrations with `npo db upgrade --db URL` (docs/lab-server.md)"
        )


def upgrade_server(url: str) -> tuple[int, int]:
    """Apply the migrations the server lacks, each in a transaction of its own: (version before, after).
    Refuses a server newer than this program and changes nothing on it."""
    conn = _connect(url)
    try:
        known = migrations("postgresql")
        before = schema_version(conn)
        if before > len(known):
            check_schema(conn)
        for number, script in known[before:]:
            try:
                conn.execute("BEGIN")
                conn.execute("SELECT pg_advisory_xact_lock(?)", (MIGRATION_LOCK,))
                conn.execute(
                    "CREATE TABLE IF NOT EXISTS npo_schema (version INTEGER PRIMARY KEY, applied TEXT NOT NULL)"
                )
                if schema_version(conn) >= number:  # another upgrade applied it meanwhile
                    conn.execute("ROLLBACK")
                    continue
                conn.execute(script)
                conn.execute("INSERT INTO npo_schema (version, applied) VALUES (?, ?)", (number, now_iso()))
                conn.execute("COMMIT")
            except ServerError as error:
                if conn.in_transaction:
                    conn.execute("ROLLBACK")
                raise StorageError(
                    f"{conn.where}: migration {number:03d} failed, nothing of it applied: {error}"
                ) from None
        return before, schema_version(conn)
    finally:
        conn.close()
