"""Store and forward: a station writing to a lab's server commits every write first to a journal of its
own (a SQLite file), and forwards the journal to the server in order, so that a run goes on when the
network or the server does not, and nothing is lost or stored twice.

The journal is a results database of the station's runs (the engine reads its run back from it) with,
in the same file, one record per write (`journal.sql`), written in the write's own transaction. Each
record has a lab-wide identity, (station id, run UUID, number within the run); the server applies a
record and stores its receipt (``journal_receipts``) in one transaction, so a record sent again, after
an answer lost on the way, is recognised and applied once. The journal's ids (runs, steps) are its
own; a forwarded record learns the server's, which the records after it are translated with. Times
are the station's: a step forwarded an hour late keeps the time it finished.

`Forwarder` forwards in a thread of its own, as soon as a record is written and, while the server
cannot be reached, every `RETRY_S`; `npo sync` forwards what a station left held.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import sqlite3
import threading
import uuid
from collections.abc import Callable, Iterable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from app.errors import NpoError
from app.storage.connection import Connection, StorageError, connect, insert_rows, is_server, shown, transaction
from app.storage.store import (
    Calibration,
    Established,
    IncludedProcedure,
    InstrumentInfo,
    RunInfo,
    StepEntry,
    StepRecord,
    Store,
    insert_steps,
    measurement_of,
    now_iso,
)

BATCH = 500
"""Records forwarded in one server transaction (each with its receipt). A transaction's own work (the
writer's lock, the receipts looked up, the commit, a statement a table) is paid once for up to 500
records, an hour's run or more; the writer's lock is held for half a second at most, which only other
stations' forwarding waits for. A backlog of 300 records in one transaction, not three of 100 and
one of 2, forwarded at 0.84 of a bare load, not 0.79 (medians of six benchmark runs)."""
RETRY_S = 2.0
"""How often a station tries the server again while its results are held."""
Report = Callable[[str], None]


def journal_schema() -> str:
    return (resources.files("app.storage") / "journal.sql").read_text(encoding="utf-8")


def default_journal(station_source: str, station_id: str, simulated: bool) -> Path:
    """Beside the station file; a simulator's station file is temporary: then the current folder."""
    folder = Path.cwd() if simulated else Path(station_source).resolve().parent
    return folder / f"npo-journal-{station_id}.sqlite"


class JournaledStore(Store):
    """The station's store when its results go to a server: reads and writes the journal, and every
    write is also a record the `Forwarder` takes to the server."""

    def __init__(
        self,
        journal: str | Path,
        server: str,
        station_id: str,
        report: Report | None = None,
        forwarder: Forwarder | None = None,
    ) -> None:
        """``forwarder``: one that outlives this store (the console's, for all its runs), else its own."""
        super().__init__(Path(journal))
        assert isinstance(self.conn, sqlite3.Connection), "a journal is a SQLite file"
        prepare_journal(self.conn)
        self.server = server
        self.station_id = station_id
        self._owns_forwarder = forwarder is None
        self.forwarder = forwarder if forwarder is not None else Forwarder(Path(journal), server, report)

    def close(self) -> None:
        try:
            if self._owns_forwarder:
                self.forwarder.close()
        finally:
            super().close()

    def _record(
        self, conn: Connection, operation: str, run_id: int, payload: dict[str, Any], at: str, local_id: int | None
    ) -> None:
        write_record(conn, self.station_id, operation, run_id, payload, at, local_id)

    def _journaled(
        self, operation: str, run_of: Callable[[Any], int], write: Callable[[], Any], payload: dict[str, Any]
    ) -> Any:
        """``write`` on the journal and its record, in one transaction stamped with one time."""
        at = now_iso()
        self.clock = lambda: at
        try:
            with self.write() as conn:
                result = write()
                local_id = result if isinstance(result, int) else None
                self._record(conn, operation, run_of(result), payload, at, local_id)
        finally:
            del self.clock
        self.forwarder.kick()
        return result

    def create_run(self, info: RunInfo, instruments: Iterable[InstrumentInfo]) -> int:
        info = dataclasses.replace(info, station_id=self.station_id, run_uuid=info.run_uuid or str(uuid.uuid4()))
        listed = list(instruments)
        payload = {"info": dataclasses.asdict(info), "instruments": [dataclasses.asdict(i) for i in listed]}
        return int(
            self._journaled(
                "create_run",
                lambda run_id: run_id,
                lambda: super(JournaledStore, self).create_run(info, listed),
                payload,
            )
        )

    def claim_run(self, run_id: int) -> None:
        self._journaled(
            "claim_run", lambda _: run_id, lambda: super(JournaledStore, self).claim_run(run_id), {"run": run_id}
        )

    def finish_run(self, run_id: int, status: str) -> None:
        self._journaled(
            "finish_run",
            lambda _: run_id,
            lambda: super(JournaledStore, self).finish_run(run_id, status),
            {"run": run_id, "status": status},
        )

    def interrupt_run(self, run_id: int) -> None:
        self._journaled(
            "interrupt_run",
            lambda _: run_id,
            lambda: super(JournaledStore, self).interrupt_run(run_id),
            {"run": run_id},
        )

    def restart_group(self, run_id: int, group: str, interrupted: str) -> int:
        superseded: list[int] = []
        self._journaled(
            "restart_group",
            lambda _: run_id,
            lambda: superseded.append(super(JournaledStore, self).restart_group(run_id, group, interrupted)),
            {"run": run_id, "group": group, "interrupted": interrupted},
        )
        return superseded[0]

    def log(self, run_id: int, kind: str, message: str, step_id: int | None = None, said: str = "") -> None:
        self._journaled(
            "log",
            lambda _: run_id,
            lambda: super(JournaledStore, self).log(run_id, kind, message, step_id, said),
            {"run": run_id, "kind": kind, "message": message, "step": step_id, "said": said},
        )

    def record_step(
        self, run_id: int, path: str, kind: str, attempt: int, started: str, record: StepRecord, device_serial: str
    ) -> int:
        payload = {
            "run": run_id,
            "path": path,
            "kind": kind,
            "attempt": attempt,
            "started": started,
            "record": dataclasses.asdict(record),
            "device_serial": device_serial,
        }
        return int(
            self._journaled(
                "record_step",
                lambda _: run_id,
                lambda: super(JournaledStore, self).record_step(
                    run_id, path, kind, attempt, started, record, device_serial
                ),
                payload,
            )
        )

    def server_run_id(self, run_id: int) -> int | None:
        """The run's id on the server, once its creation is forwarded."""
        return server_run_id(self.conn, run_id)


def write_record(
    conn: Connection,
    station_id: str,
    operation: str,
    run_id: int,
    payload: dict[str, Any],
    at: str,
    local_id: int | None = None,
) -> None:
    """The record of a write to the journal's run ``run_id``, in the write's transaction: the next
    number of the run."""
    run_uuid = conn.execute("SELECT run_uuid FROM runs WHERE id = ?", (run_id,)).fetchone()[0]
    number = conn.execute(
        "SELECT COALESCE(MAX(run_seq), 0) + 1 FROM journal WHERE run_uuid = ?", (run_uuid,)
    ).fetchone()[0]
    conn.execute(
        "INSERT INTO journal (station_id, run_uuid, run_seq, operation, payload, at, local_id) "
        "VALUES (?, ?, ?, ?, ?, ?, ?)",
        (station_id, run_uuid, number, operation, json.dumps(payload, ensure_ascii=False), at, local_id),
    )


@dataclasses.dataclass(frozen=True)
class Journaling:
    """How a writer beside the store (the console's record of who did what, `app.web.accounts`)
    journals its writes: the station's name, and the forwarder to wake once one is committed."""

    station_id: str
    forwarder: Forwarder

    def record(self, conn: Connection, operation: str, run_id: int, payload: dict[str, Any], at: str) -> None:
        write_record(conn, self.station_id, operation, run_id, payload, at)


def server_run_id(journal: Connection, run_id: int) -> int | None:
    """The id on the server of the journal's run ``run_id``, once its creation is forwarded."""
    row = journal.execute(
        "SELECT server_id FROM journal WHERE operation = 'create_run' AND local_id = ?", (run_id,)
    ).fetchone()
    return None if row is None or row[0] is None else int(row[0])


def station_store(
    location: str | Path,
    station_id: str | None,
    journal: Path,
    report: Report | None = None,
    forwarder: Forwarder | None = None,
) -> Store:
    """Where a station writes its runs (`npo run`, `npo resume`, the console): a results file itself,
    a lab server through the station's journal (store and forward)."""
    if not is_server(location):
        return Store(location)
    return JournaledStore(journal, str(location), lab_station_id(station_id), report=report, forwarder=forwarder)


def lab_station_id(station_id: str | None) -> str:
    """The name of a station writing to a lab server, which it must have."""
    if station_id is None:
        raise NpoError(
            "a station writing to a lab server needs a name: station_id: in its station file, or --station-id NAME"
        )
    return station_id


def station_forwarder(journal: Path, server: str, report: Report | None = None) -> Forwarder:
    """A forwarder of the journal for as long as its owner lives (the console's), the journal made first."""
    with Store(journal) as store:
        assert isinstance(store.conn, sqlite3.Connection), "a journal is a SQLite file"
        prepare_journal(store.conn)
    return Forwarder(journal, server, report)


JOURNALED = ("create_run", "claim_run", "finish_run", "interrupt_run", "log", "record_step", "restart_group")
"""Every write method of `Store` the engine uses: `JournaledStore` journals each."""
CONSOLE_RECORDS = ("console_action", "step_users")
"""The console's records of who did what (`app.web.accounts`), journaled beside the engine's writes."""
STEP_USERS_SQL = (
    "INSERT INTO step_users (step_id, user_name, signed_in, answers) VALUES (?, ?, ?, ?) "
    "ON CONFLICT (step_id, user_name) DO UPDATE SET signed_in = excluded.signed_in, answers = excluded.answers"
)
"""Who did a step, written again when its attempt is done again: in the journal, and on the server."""


def prepare_journal(conn: sqlite3.Connection) -> None:
    """The journal's table in a results file: made, or remade when it was made by a version that knew
    fewer operations (its rows kept, in their order)."""
    found = conn.execute("SELECT sql FROM sqlite_master WHERE type = 'table' AND name = 'journal'").fetchone()
    if found is not None and not all(f"'{operation}'" in found[0] for operation in JOURNALED + CONSOLE_RECORDS):
        conn.executescript(
            "BEGIN IMMEDIATE;\nALTER TABLE journal RENAME TO journal_before;\n"
            + journal_schema()
            + "\nINSERT INTO journal SELECT * FROM journal_before;\nDROP TABLE journal_before;\nCOMMIT;"
        )
    conn.executescript(journal_schema())


def _step_record(data: dict[str, Any]) -> StepRecord:
    return StepRecord(
        state=data["state"],
        note=data["note"],
        error=data["error"],
        measurements=[measurement_of(m) for m in data["measurements"]],
        readings={channel: list(values) for channel, values in data["readings"].items()},
        events=[(e[0], e[1], e[2]) for e in data["events"]],
        calibrations=[Calibration(**c) for c in data["calibrations"]],
        log=[(entry[0], entry[1], entry[2] if len(entry) > 2 else "") for entry in data["log"]],
        established=Established(**data["established"]) if data.get("established") else None,
        note_said=data.get("note_said", ""),
        error_said=data.get("error_said", ""),
    )


class Backlog:
    """What a journal holds that the server does not have yet."""

    def __init__(self, journal: Connection) -> None:
        self.journal = journal

    def count(self) -> int:
        return int(self.journal.execute("SELECT COUNT(*) FROM journal WHERE forwarded IS NULL").fetchone()[0])

    def of_runs(self, run_uuids: Iterable[str]) -> int:
        """How many records of these runs are held."""
        uuids = sorted(set(run_uuids))
        marks = ", ".join("?" for _ in uuids)
        return int(
            self.journal.execute(
                f"SELECT COUNT(*) FROM journal WHERE forwarded IS NULL AND run_uuid IN ({marks})", uuids
            ).fetchone()[0]
        )

    def by_run(self) -> list[tuple[str, str, int]]:
        """(station id, run UUID, records held) of each run with records held, in order."""
        return [
            (row[0], row[1], row[2])
            for row in self.journal.execute(
                "SELECT station_id, run_uuid, COUNT(*) FROM journal WHERE forwarded IS NULL "
                "GROUP BY station_id, run_uuid ORDER BY MIN(seq)"
            )
        ]


def forward(journal: Connection, server: Store) -> int:
    """Forward the held records in order, `BATCH` to a server transaction; how many were forwarded. A
    server that cannot be reached or refuses a record raises StorageError, the records of that batch
    on held."""
    done = 0
    while True:
        rows = journal.execute(
            "SELECT seq, station_id, run_uuid, run_seq, operation, payload, at, local_id FROM journal "
            "WHERE forwarded IS NULL ORDER BY seq LIMIT ?",
            (BATCH,),
        ).fetchall()
        if not rows:
            return done
        with server.write() as conn:
            results = Batch(journal, server, conn, rows).apply()
        at = now_iso()
        with transaction(journal, "the journal"):
            journal.executemany(
                "UPDATE journal SET server_id = ?, forwarded = ? WHERE seq = ?",
                [(result, at, row["seq"]) for row, result in zip(rows, results)],
            )
        done += len(rows)


class Batch:
    """One server transaction's records: those the receipts hold are taken as applied, the others
    applied in order and their receipts written. Consecutive steps go to the server together
    (`insert_steps`: a COPY a table), the rest one by one through the store."""

    def __init__(self, journal: Connection, server: Store, conn: Connection, rows: Sequence[Any]) -> None:
        self.server = server
        self.conn = conn
        self.rows = rows
        self.ids = Ids(journal, {}, conn)
        self.results: dict[int, int | None] = self._receipts()
        self.steps: list[tuple[Any, StepEntry]] = []

    def _receipts(self) -> dict[int, int | None]:
        """Journal seq → the row the server made, of the batch's records the server has applied
        before (their answer was lost)."""
        by_identity = {(row["station_id"], row["run_uuid"], row["run_seq"]): row["seq"] for row in self.rows}
        found: dict[int, int | None] = {}
        runs = {(row["station_id"], row["run_uuid"]) for row in self.rows}
        for station_id, run_uuid in sorted(runs):
            numbers = [
                row["run_seq"] for row in self.rows if (row["station_id"], row["run_uuid"]) == (station_id, run_uuid)
            ]
            for receipt in self.conn.execute(
                "SELECT seq, result_id FROM journal_receipts WHERE station_id = ? AND run_uuid = ? "
                "AND seq BETWEEN ? AND ?",
                (station_id, run_uuid, min(numbers), max(numbers)),
            ):
                seq = by_identity.get((station_id, run_uuid, receipt[0]))
                if seq is not None:
                    found[seq] = None if receipt[1] is None else int(receipt[1])
        return found

    def apply(self) -> list[int | None]:
        """The row each record made on the server (None: none), in the batch's order."""
        received = []
        for row in self.rows:
            if row["seq"] in self.results:
                self._learn(row, self.results[row["seq"]])
                continue
            received.append(row)
            payload = json.loads(row["payload"])
            if row["operation"] == "record_step":
                self.steps.append((row, self._step(row, payload)))
                continue
            self._flush()
            self.server.clock = functools.partial(str, row["at"])
            try:
                self._learn(row, _apply(self.ids, self.server, row["operation"], payload))
            finally:
                del self.server.clock
        self._flush()
        insert_rows(
            self.conn,
            "journal_receipts",
            ("station_id", "run_uuid", "seq", "operation", "result_id", "received"),
            [
                (
                    row["station_id"],
                    row["run_uuid"],
                    row["run_seq"],
                    row["operation"],
                    self.results[row["seq"]],
                    now_iso(),
                )
                for row in received
            ],
        )
        return [self.results[row["seq"]] for row in self.rows]

    def _step(self, row: Any, payload: dict[str, Any]) -> StepEntry:
        run_id = self.ids.server("create_run", payload["run"])
        assert run_id is not None
        return StepEntry(
            run_id,
            payload["path"],
            payload["kind"],
            payload["attempt"],
            payload["started"],
            _step_record(payload["record"]),
            payload["device_serial"],
            finished=str(row["at"]),
        )

    def _flush(self) -> None:
        """The steps gathered so far, to the server at once."""
        if self.steps:
            step_ids = insert_steps(self.conn, [entry for _, entry in self.steps])
            for (row, _), step_id in zip(self.steps, step_ids):
                self._learn(row, step_id)
            self.steps = []

    def _learn(self, row: Any, result: int | None) -> None:
        self.results[row["seq"]] = result
        if result is not None and row["local_id"] is not None:
            self.ids.learned[(row["operation"], row["local_id"])] = result


class Ids:
    """The server's ids of the journal's rows: learned in this batch, else from the forwarded records."""

    def __init__(self, journal: Connection, learned: dict[tuple[str, int], int], server: Connection) -> None:
        self.journal = journal
        self.learned = learned
        self.on_server = server

    def run(self, local_id: int | None) -> int | None:
        """A run's id on the server: the journal's own runs by their records, a run the journal copied
        from the server (`app.storage.lab`) by its UUID."""
        if local_id is None:
            return None
        own = self.journal.execute(
            "SELECT 1 FROM journal WHERE operation = 'create_run' AND local_id = ?", (local_id,)
        ).fetchone()
        if own is not None:
            return self.server("create_run", local_id)
        row = self.on_server.execute(
            "SELECT s.id FROM runs s WHERE s.run_uuid = ?",
            (self.journal.execute("SELECT run_uuid FROM runs WHERE id = ?", (local_id,)).fetchone()[0],),
        ).fetchone()
        if row is None:
            raise StorageError(f"the journal's run {local_id} is neither its own nor on the server")
        return int(row[0])

    def server(self, operation: str, local_id: int | None) -> int | None:
        if local_id is None:
            return None
        if (operation, local_id) in self.learned:
            return self.learned[(operation, local_id)]
        row = self.journal.execute(
            "SELECT server_id FROM journal WHERE operation = ? AND local_id = ? AND forwarded IS NOT NULL",
            (operation, local_id),
        ).fetchone()
        if row is None:
            raise StorageError(f"the journal's {operation} of {local_id} is not forwarded: the journal is out of order")
        self.learned[(operation, local_id)] = int(row[0])
        return int(row[0])


def _apply(ids: Ids, server: Store, operation: str, payload: dict[str, Any]) -> int | None:
    if operation == "create_run":
        data = dict(payload["info"])
        data["parent_run_id"] = ids.server("create_run", data["parent_run_id"])
        data["calibration_run_id"] = ids.run(data["calibration_run_id"])
        data["includes"] = tuple(IncludedProcedure(**included) for included in data.get("includes", ()))
        return server.create_run(RunInfo(**data), [InstrumentInfo(**i) for i in payload["instruments"]])
    run_id = ids.server("create_run", payload["run"])
    assert run_id is not None
    if operation == "claim_run":
        server.claim_run(run_id)
    elif operation == "finish_run":
        server.finish_run(run_id, payload["status"])
    elif operation == "interrupt_run":
        server.interrupt_run(run_id)
    elif operation == "restart_group":
        server.restart_group(run_id, payload["group"], payload["interrupted"])
    elif operation == "log":
        step_id = ids.server("record_step", payload["step"])
        server.log(run_id, payload["kind"], payload["message"], step_id, payload.get("said", ""))
    elif operation == "console_action":
        ids.on_server.execute(
            "INSERT INTO console_actions (run_id, path, user_name, signed_in, action, detail, at) "
            "VALUES (?, ?, ?, ?, ?, ?, ?)",
            (
                run_id,
                payload["path"],
                payload["user"],
                int(payload["signed_in"]),
                payload["action"],
                payload["detail"],
                payload["at"],
            ),
        )
    elif operation == "step_users":
        step_id = ids.server("record_step", payload["step"])
        for user, signed_in, answers in payload["users"]:
            ids.on_server.execute(STEP_USERS_SQL, (step_id, user, signed_in, answers))
    else:
        raise StorageError(f"unknown journal record {operation!r}")
    return None


class Forwarder:
    """Forwards a journal to the server in a thread, and says when results are held and when they
    are through."""

    def __init__(self, journal: Path, server: str, report: Report | None = None, retry_s: float = RETRY_S) -> None:
        self.journal_path = journal
        self.server_url = server
        self.report = report or (lambda message: None)
        self.retry_s = retry_s
        self.held_because: str | None = None
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="npo-forwarder", daemon=True)
        self._thread.start()

    def kick(self) -> None:
        self._wake.set()

    def _loop(self) -> None:
        journal = connect(self.journal_path)
        server: Store | None = None
        try:
            while not self._stop.is_set():
                self._wake.wait(self.retry_s if self.held_because else None)
                self._wake.clear()
                server = self._push(journal, server)
        finally:
            journal.close()
            if server is not None:
                server.close()

    def _push(self, journal: Connection, server: Store | None) -> Store | None:
        """One pass: forward what is held; the server's store to keep, None after a failure."""
        try:
            if server is None:
                server = Store(self.server_url)
            forwarded = forward(journal, server)
        except Exception as error:  # unreachable, refused, or anything: held, never a dead thread
            if server is not None:
                with contextlib.suppress(Exception):
                    server.close()
            self._held(journal, str(error) if isinstance(error, NpoError) else f"{type(error).__name__}: {error}")
            return None
        if self.held_because is not None:
            self.held_because = None
            self.report(f"the results server is back: {forwarded} records held in {self.journal_path} forwarded")
        return server

    def _held(self, journal: Connection, why: str) -> None:
        if self.held_because is None:
            held = Backlog(journal).count()
            self.report(
                f"results held locally in {self.journal_path} ({held} records), the server "
                f"cannot take them: {why}; the run goes on, and they are forwarded when the server returns"
                if held
                else f"the results server cannot be reached ({why}): results are held locally in "
                f"{self.journal_path} until it returns"
            )
        self.held_because = why

    def close(self) -> None:
        """Stop the thread after one last pass; say what is left held, and how to send it."""
        self._stop.set()
        self._wake.set()
        self._thread.join()
        journal = connect(self.journal_path)
        try:
            server = self._push(journal, None)
            if server is not None:
                server.close()
            held = Backlog(journal).count()
        finally:
            journal.close()
        if held:
            self.report(
                f"{held} records are held in {self.journal_path}: `npo sync --journal {self.journal_path} "
                f"--db {shown(self.server_url)}` forwards them"
            )


def sync(journal: Path, server: str, report: Report) -> int:
    """`npo sync`: show the backlog and push it; how many records are still held."""
    if not journal.exists():
        raise NpoError(f"{journal}: no such journal")
    conn = connect(journal)
    try:
        if conn.execute("SELECT name FROM sqlite_master WHERE name = 'journal'").fetchone() is None:
            raise NpoError(f"{journal}: not a station's journal")
        backlog = Backlog(conn)
        for station_id, run_uuid, count in backlog.by_run():
            report(f"held: station {station_id}, run {run_uuid}: {count} records")
        before = backlog.count()
        with Store(server) as store:
            forwarded = forward(conn, store)
        report(f"forwarded {forwarded} of {before} records to {shown(server)}")
        return backlog.count()
    finally:
        conn.close()
