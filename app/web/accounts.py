"""The console's users (salted scrypt hashes in the results database) and who did each step.

The tables are those of migration 003 (`app/storage/migrations/003_users.sql`).

A station whose results go to a lab server keeps its users on the server and, in its journal's own
``users`` table, a read copy of them, so that its console starts and its operators sign in while the
server cannot be reached. While the server answers it is the authority: every sign-in and every
request's credential is read there, and the copy is refreshed whenever it differs (a user added,
removed, or a password changed) and on each new connection. While it does not, the copy answers: an
operator the station has seen signs in with the password the station last saw; a user the copy
does not hold (added on the server since) cannot sign in until the server is back. While the
station's forwarder finds the server unreachable (it tries every few seconds) the accounts do not
try it, and after a failure of their own not for `SERVER_RETRY_S`: a request does not wait for it.

Who did what (``console_actions``, ``step_users``) is written to the station's journal as records
forwarded to the server with the run's steps (`app.storage.journal.Journaling`).
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import re
import secrets
import sqlite3
import threading
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Self

from app.errors import NpoError
from app.storage.connection import (
    Connection,
    DatabaseError,
    IntegrityError,
    Row,
    ServerError,
    StorageError,
    begin,
    connect,
    is_server,
    rollback,
    shown,
    transaction,
)
from app.storage.journal import STEP_USERS_SQL, Journaling
from app.storage.store import now_iso

NAME = re.compile(r"^[\w.\-]{1,64}$")
MIN_PASSWORD = 8
SCRYPT_N, SCRYPT_R, SCRYPT_P = 2**14, 8, 1
ACTIONS = ("start", "resume", "answer", "refused", "pause", "abort")
SERVER_RETRY_S = 30.0
"""While the lab server cannot be reached, how often the accounts try it again."""
USER_COLUMNS = ("name", "password_hash", "created", "password_set")


class AccountError(NpoError):
    """A bad user name or password, a user that exists already or does not exist."""


def hash_password(password: str, *, n: int = SCRYPT_N, r: int = SCRYPT_R, p: int = SCRYPT_P) -> str:
    """``scrypt$N$r$p$salt$hash``: a random 16-byte salt, a 32-byte scrypt key, both in hex."""
    salt = secrets.token_bytes(16)
    key = hashlib.scrypt(password.encode("utf-8"), salt=salt, n=n, r=r, p=p, dklen=32)
    return f"scrypt${n}${r}${p}${salt.hex()}${key.hex()}"


def verify_password(password: str, stored: str) -> bool:
    try:
        scheme, n, r, p, salt, key = stored.split("$")
        if scheme != "scrypt":
            return False
        candidate = hashlib.scrypt(
            password.encode("utf-8"), salt=bytes.fromhex(salt), n=int(n), r=int(r), p=int(p), dklen=len(key) // 2
        )
    except (ValueError, MemoryError):
        return False
    return hmac.compare_digest(candidate.hex(), key)


_DUMMY_HASH = hash_password(secrets.token_hex(8))
"""Checked against for an unknown name, so a wrong name costs as long as a wrong password."""


def check_name(name: str) -> str:
    name = name.strip()
    if not NAME.match(name):
        raise AccountError(f"user name {name!r}: use 1 to 64 letters, digits, '.', '_' or '-'")
    return name


def check_password(password: str) -> str:
    if len(password) < MIN_PASSWORD:
        raise AccountError(f"a password needs at least {MIN_PASSWORD} characters")
    if password != password.strip():
        raise AccountError("a password may not begin or end with blanks")
    return password


class Accounts:
    """Users and the console's records, on connections of their own: the users in the results
    database, who did what in ``records`` (the station's journal when its runs go to a lab server:
    they name the journal's runs and steps), by default the same. With ``journaling`` (a journaled
    station's console) the users are the server's with the journal's copy (see the module's text),
    and who did what is journaled."""

    def __init__(
        self, path: str | Path, records: str | Path | None = None, journaling: Journaling | None = None
    ) -> None:
        self.path: Path | str = path if is_server(path) else Path(path)
        self.journaling = journaling
        self._lock = threading.Lock()
        self._retry_at = 0.0
        self.offline: str | None = None
        """Why the lab server's accounts cannot be read (the copy answers); None while they can."""
        self.conn: Connection | None = None
        if journaling is None:
            self.conn = connect(self.path)
        self.records = connect(Path(records)) if records is not None else self._users()
        if journaling is not None:
            with self._lock:
                self._server()

    def _users(self) -> Connection:
        assert self.conn is not None
        return self.conn

    def close(self) -> None:
        if self.records is not self.conn:
            self.records.close()
        if self.conn is not None:
            self.conn.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _write(
        self,
        sql: str,
        args: Iterable[Any] = (),
        many: bool = False,
        *,
        records: bool = False,
        journal: tuple[str, int, dict[str, Any], str] | None = None,
    ) -> None:
        """``journal``: (operation, run, payload, time) of the record the write is, in its transaction."""
        with self._lock:
            conn = self.records if records else self._server_to_write()
            try:
                begin(conn)
                if many:
                    conn.executemany(sql, args)
                else:
                    conn.execute(sql, tuple(args))
                if journal is not None and self.journaling is not None:
                    self.journaling.record(conn, *journal)
                conn.execute("COMMIT")
            except IntegrityError:
                rollback(conn)
                raise
            except DatabaseError as error:
                rollback(conn)
                raise StorageError(f"{shown(self.path)}: the results database refused the write ({error})") from None
        if journal is not None and self.journaling is not None:
            self.journaling.forwarder.kick()

    def _server_to_write(self) -> Connection:
        conn = self._server() if self.journaling is not None else self.conn
        if conn is None:
            raise StorageError(f"{shown(self.path)}: the lab's server cannot be reached: its accounts cannot change")
        return conn

    def _server(self) -> Connection | None:
        """A journaled station's connection to the server's accounts, None while it cannot be had
        (tried again after `SERVER_RETRY_S`); a new connection refreshes the journal's copy."""
        if self.conn is not None:
            return self.conn
        assert self.journaling is not None
        held = self.journaling.forwarder.held_because
        if held is not None:  # the forwarder, trying every few seconds, finds the server when it is back
            self.offline = held
            self._retry_at = 0.0
            return None
        if time.monotonic() < self._retry_at:
            return None
        try:
            self.conn = connect(self.path)
            self._refresh_copy()
        except (StorageError, ServerError) as error:
            self._lost(str(error))
            self.journaling.forwarder.kick()
            return None
        self.offline = None
        return self.conn

    def _lost(self, why: str) -> None:
        if self.conn is not None:
            with contextlib.suppress(Exception):
                self.conn.close()
        self.conn = None
        self.offline = why
        self._retry_at = time.monotonic() + SERVER_RETRY_S

    def _refresh_copy(self) -> None:
        """The journal's copy of the users made the server's."""
        assert self.conn is not None
        rows = [tuple(row) for row in self.conn.execute(f"SELECT {', '.join(USER_COLUMNS)} FROM users").fetchall()]
        with transaction(self.records, "the station's journal"):
            self.records.execute("DELETE FROM users")
            self.records.executemany(
                f"INSERT INTO users ({', '.join(USER_COLUMNS)}) VALUES ({', '.join('?' for _ in USER_COLUMNS)})", rows
            )

    def _read_users(self, sql: str, args: Iterable[Any] = (), name: str | None = None) -> list[Row]:
        """Rows of the users: from the server (the copy refreshed when it differs about ``name``),
        else, on a journaled station whose server cannot be reached, from the copy."""
        with self._lock:
            conn = self._server() if self.journaling is not None else self.conn
            if conn is not None:
                try:
                    rows = conn.execute(sql, tuple(args)).fetchall()
                    if self.journaling is not None and name is not None:
                        self._keep_copy(name)
                except ServerError as error:
                    if self.journaling is None:
                        if not self._reconnect():
                            raise
                        return self._users().execute(sql, tuple(args)).fetchall()
                    self._lost(str(error))
                else:
                    return rows
            return self.records.execute(sql, tuple(args)).fetchall()

    def _keep_copy(self, name: str) -> None:
        """Refresh the copy when it says of ``name`` other than the server."""
        assert self.conn is not None
        query = "SELECT password_hash FROM users WHERE name = ?"
        if [tuple(r) for r in self.conn.execute(query, (name,))] != [
            tuple(r) for r in self.records.execute(query, (name,))
        ]:
            self._refresh_copy()

    def _read(self, sql: str, args: Iterable[Any] = ()) -> list[Row]:
        """The console's records (who did what)."""
        with self._lock:
            return self.records.execute(sql, tuple(args)).fetchall()

    def _reconnect(self) -> bool:
        """A lab server's connection lost (the server restarted): a new one, the records' left as they
        are; False when there is nothing to reconnect (a file, or the server's connection alive)."""
        if self.conn is None or isinstance(self.conn, sqlite3.Connection) or not self.conn.raw.closed:
            return False
        shared = self.records is self.conn
        self.conn = connect(self.path)
        if shared:
            self.records = self.conn
        return True

    # ------------------------------------------------------------------ users
    def add_user(self, name: str, password: str) -> None:
        name, password = check_name(name), check_password(password)
        now = now_iso()
        try:
            self._write(
                "INSERT INTO users (name, password_hash, created, password_set) VALUES (?, ?, ?, ?)",
                (name, hash_password(password), now, now),
            )
        except IntegrityError:
            raise AccountError(f"there is already a user {name!r}") from None

    def set_password(self, name: str, password: str) -> None:
        password = check_password(password)
        if not self.exists(name):
            raise AccountError(f"there is no user {name!r}")
        self._write(
            "UPDATE users SET password_hash = ?, password_set = ? WHERE name = ?",
            (hash_password(password), now_iso(), name),
        )

    def remove_user(self, name: str) -> None:
        if not self.exists(name):
            raise AccountError(f"there is no user {name!r}")
        self._write("DELETE FROM users WHERE name = ?", (name,))

    def exists(self, name: str) -> bool:
        return bool(self._read_users("SELECT 1 FROM users WHERE name = ?", (name,)))

    def users(self) -> list[dict[str, Any]]:
        return [dict(r) for r in self._read_users("SELECT name, created, password_set FROM users ORDER BY name")]

    def credential(self, name: str) -> str | None:
        """The user's credential stamp: a digest of their stored password hash, which every new
        password changes (a new salt); None when there is no such user. A session signed in with
        another stamp has outlived its password or its user."""
        rows = self._read_users("SELECT password_hash FROM users WHERE name = ?", (name,), name)
        return hashlib.sha256(rows[0]["password_hash"].encode("utf-8")).hexdigest() if rows else None

    def verify(self, name: str, password: str) -> str | None:
        """The user's name as stored if the password is right, else None (as slow either way)."""
        rows = self._read_users("SELECT name, password_hash FROM users WHERE name = ?", (name.strip(),), name.strip())
        if not rows:
            verify_password(password, _DUMMY_HASH)
            return None
        return str(rows[0]["name"]) if verify_password(password, rows[0]["password_hash"]) else None

    # ------------------------------------------------------------------ who did what
    def record_action(
        self, run_id: int, user: str, signed_in: bool, action: str, detail: str = "", path: str = ""
    ) -> None:
        if action not in ACTIONS:
            raise ValueError(f"unknown console action {action!r}")
        at = now_iso()
        payload = {
            "run": run_id,
            "path": path,
            "user": user,
            "signed_in": signed_in,
            "action": action,
            "detail": detail,
            "at": at,
        }
        self._write(
            "INSERT INTO console_actions (run_id, path, user_name, signed_in, action, detail, at) "
            "VALUES (?, ?, ?, ?, ?, ?, ?)",
            (run_id, path, user, int(signed_in), action, detail, at),
            records=True,
            journal=("console_action", run_id, payload, at),
        )

    def record_step_users(
        self, run_id: int, path: str, answers: Mapping[str, int], attending: str, signed_in: bool
    ) -> int | None:
        """Who did the latest attempt of the step ``path``: those who answered it, else the one
        attending. The step's id, or None when the step is not recorded."""
        rows = self._read(
            "SELECT id FROM steps WHERE run_id = ? AND path = ? ORDER BY attempt DESC LIMIT 1", (run_id, path)
        )
        if not rows:
            return None
        step_id = int(rows[0]["id"])
        people = [(user, int(signed_in), count) for user, count in (dict(answers) or {attending: 0}).items()]
        self._write(
            STEP_USERS_SQL,
            [(step_id, *person) for person in people],
            many=True,
            records=True,
            journal=("step_users", run_id, {"run": run_id, "step": step_id, "users": people}, now_iso()),
        )
        return step_id

    def step_users(self, run_id: int) -> dict[int, list[dict[str, Any]]]:
        """Step id → who did it, for every step of the run."""
        found: dict[int, list[dict[str, Any]]] = {}
        for row in self._read(
            "SELECT u.step_id, u.user_name, u.signed_in, u.answers FROM step_users u "
            "JOIN steps s ON s.id = u.step_id WHERE s.run_id = ? ORDER BY u.step_id, u.user_name",
            (run_id,),
        ):
            found.setdefault(int(row["step_id"]), []).append(
                {"user": row["user_name"], "signed_in": bool(row["signed_in"]), "answers": row["answers"]}
            )
        return found

    def actions(self, run_id: int) -> list[dict[str, Any]]:
        return [
            dict(r)
            for r in self._read(
                "SELECT path, user_name, signed_in, action, detail, at FROM console_actions WHERE run_id = ? ORDER BY id",
                (run_id,),
            )
        ]
