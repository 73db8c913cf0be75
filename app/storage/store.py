"""The record of runs: what the engine writes step by step and what the commands read back."""

from __future__ import annotations

import functools
import hashlib
import json
import operator
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field, fields
from itertools import count, repeat
from pathlib import Path
from typing import Any

from app.errors import NpoError
from app.storage.connection import (
    Connection,
    Row,
    StorageError,
    connect,
    insert_rows,
    inserted_ids,
    is_server,
    rollback,
    shown,
    transaction,
)
from app.storage.ownership import RunOwnership, owners_of

FINISHED_STATES = ("passed", "failed", "skipped")
RUN_STATUSES = ("running", "interrupted", "passed", "failed", "aborted")
FINAL_STATUSES = ("passed", "failed", "aborted")


def count_states(states: Iterable[str]) -> dict[str, int]:
    """State → how many, in the order of the states' names: the one way steps are counted."""
    counts: dict[str, int] = {}
    for state in states:
        counts[state] = counts.get(state, 0) + 1
    return dict(sorted(counts.items()))


def now_iso() -> str:
    """Now in UTC to the millisecond, ``2026-12-17T02:51:12.635+00:00`` (``datetime.isoformat``'s form).

    Every step is stamped twice (started, finished): formatted by ``isoformat`` that was a measurable
    share of a step, so the date and time of day are formatted once a second."""
    seconds, milliseconds = divmod(time.time_ns() // 1_000_000, 1000)
    return f"{_utc_second(seconds)}.{milliseconds:03d}+00:00"


@functools.lru_cache(maxsize=2)
def _utc_second(seconds: int) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(seconds))


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Measurement:
    name: str
    value: float | None = None
    text: str | None = None
    unit: str = ""
    low: float | None = None
    high: float | None = None
    verdict: str | None = None
    """pass, conditional or fail (`app.procedures.decision`), for a value checked against limits."""
    expanded_uncertainty: float | None = None
    """U = k·u of a checked value, where known."""
    coverage_factor: float | None = None
    decision_rule: str | None = None
    """simple or guarded, and where it was chosen (``rule_origin``): step, procedure, station, default."""
    rule_origin: str | None = None
    limit_source: str | None = None
    """provisional, ``specification: …`` or ``instruction: …``."""


MEASUREMENT_DEFAULTS = {f.name: f.default for f in fields(Measurement)}
"""A measurement's fields and their defaults (``name`` has none)."""
MEASUREMENT_COLUMNS = tuple(MEASUREMENT_DEFAULTS)
"""The measurements table's columns beside its step: a measurement's fields, by name."""
_measurement_row = operator.attrgetter(*MEASUREMENT_COLUMNS)


def measurement_of(data: Mapping[str, Any]) -> Measurement:
    """``Measurement(**data)``, without the constructor a frozen dataclass is given (an
    ``object.__setattr__`` a field): a journal's backlog holds thousands of measurements, and the
    constructor was half of decoding their steps. Fields ``data`` lacks (a journal written by an
    older version) take their defaults."""
    if "name" not in data or not data.keys() <= MEASUREMENT_DEFAULTS.keys():
        return Measurement(**data)  # refused as the constructor refuses it
    measurement = object.__new__(Measurement)
    vars(measurement).update(MEASUREMENT_DEFAULTS, **data)
    return measurement


@dataclass(frozen=True)
class Calibration:
    sensor: str
    quantity: str
    value: float
    unit: str
    uncertainty: float | None = None
    phase: str = "after"


@dataclass(frozen=True)
class Established:
    """A state a step set on the bench or the device, that the steps after it rely on."""

    key: str
    """What it is the state of: ``sa1``, ``stand``, ``dividing_head.mount``, ``trims``; resume sets
    the last of each key again."""
    instrument: str
    lasting: bool
    """The device's own (its trims): it holds for every stage after, not only the one that set it."""
    data: Mapping[str, Any]
    """How to set it again (JSON): what the step kind that set it needs for that."""


@dataclass(frozen=True)
class StoredState:
    """An `Established` as recorded, with the step that set it."""

    state: Established
    run_id: int
    step_id: int
    path: str
    kind: str


@dataclass
class StepRecord:
    """Everything one attempt of a step produced, committed in one transaction."""

    state: str
    note: str = ""
    error: str = ""
    measurements: list[Measurement] = field(default_factory=list)
    readings: dict[str, Sequence[float]] = field(default_factory=dict)
    events: Sequence[tuple[str, str, float]] = ()
    calibrations: list[Calibration] = field(default_factory=list)
    log: list[tuple[str, str, str]] = field(default_factory=list)
    """(kind, message, what it says as `drivers.texts.recorded` keeps it, or "")."""
    established: Established | None = None
    note_said: str = ""
    """What the note says, as `drivers.texts.recorded` keeps it ("" for a note not from the catalogue)."""
    error_said: str = ""
    """What the error says, as `drivers.texts.recorded` keeps it ("" for an error not from the catalogue)."""


@dataclass(frozen=True)
class IncludedProcedure:
    """A procedure a run includes (a campaign's stage), kept as its text was when the run started."""

    step_path: str
    """The including step's id; an include of an include: ``stage1/sub``."""
    name: str
    version: str
    title: str
    text: str
    source: str


@dataclass(frozen=True)
class RunInfo:
    procedure_name: str
    procedure_version: str
    procedure_title: str
    procedure_text: str
    procedure_path: str
    device_serial: str
    device_type: str
    operator: str
    station: str
    station_text: str
    site_name: str
    latitude_deg: float
    height_m: float
    gravity_model: str
    g_ms2: float
    software_version: str
    lang: str
    parameters: dict[str, Any] = field(default_factory=dict)
    parent_run_id: int | None = None
    station_id: str | None = None
    """The station's name in the laboratory; None: an unnamed station."""
    run_uuid: str | None = None
    """The run's lab-wide identity; None: a new one."""
    calibration_run_id: int | None = None
    """The stage-1 run whose calibration this run converts its voltages with (app.calibration_chain)."""
    calibration_override: str | None = None
    """The operator's written reason where that calibration was taken against the rules."""
    includes: Sequence[IncludedProcedure] = ()


@dataclass(frozen=True)
class InstrumentInfo:
    name: str
    driver: str
    identity: str
    serial: str = ""
    calibration_due: str | None = None
    connection: str = ""


def inserted(conn: Connection, sql: str, args: Sequence[Any]) -> int:
    """INSERT one row and give its id (``RETURNING id``: SQLite and the server alike)."""
    return int(conn.execute(f"{sql} RETURNING id", args).fetchone()[0])


@dataclass(frozen=True)
class StepEntry:
    """One attempt of a step to record (`insert_steps`)."""

    run_id: int
    path: str
    kind: str
    attempt: int
    started: str
    record: StepRecord
    device_serial: str
    finished: str | None = None
    """When it was recorded (a journal's record forwarded late keeps its time); None: now."""


def insert_steps(conn: Connection, entries: Sequence[StepEntry], clock: Callable[[], str] = now_iso) -> list[int]:
    """Steps and all they produced, inside the caller's transaction: the steps' ids, in order. A table's
    rows of every step go in one `insert_rows` (one COPY on a server), so a journal's backlog goes to the
    server in a few exchanges a batch, not a few a row."""
    if not entries:
        return []
    times = [entry.finished or clock() for entry in entries]
    step_ids = inserted_ids(
        conn,
        "steps",
        (
            "run_id",
            "path",
            "kind",
            "attempt",
            "state",
            "started",
            "finished",
            "note",
            "error",
            "note_said",
            "error_said",
        ),
        [
            (
                entry.run_id,
                entry.path,
                entry.kind,
                entry.attempt,
                entry.record.state,
                entry.started,
                at,
                entry.record.note,
                entry.record.error,
                entry.record.note_said or None,
                entry.record.error_said or None,
            )
            for entry, at in zip(entries, times)
        ],
    )
    devices: dict[str, int] = {}
    measurements: list[tuple[Any, ...]] = []
    readings: list[tuple[Any, ...]] = []
    events: list[tuple[Any, ...]] = []
    calibrations: list[tuple[Any, ...]] = []
    log: list[tuple[Any, ...]] = []
    states: list[tuple[Any, ...]] = []
    for entry, step_id, at in zip(entries, step_ids, times):
        record = entry.record
        measurements += [(step_id, *_measurement_row(m)) for m in record.measurements]
        for channel, values in record.readings.items():
            readings += zip(repeat(step_id), repeat(channel), count(), values)
        events += [(step_id, seq, *event) for seq, event in enumerate(record.events)]
        if record.calibrations:
            if entry.device_serial not in devices:
                devices[entry.device_serial] = conn.execute(
                    "SELECT id FROM devices WHERE serial = ?", (entry.device_serial,)
                ).fetchone()[0]
            device_id = devices[entry.device_serial]
            calibrations += [
                (entry.run_id, step_id, device_id, c.sensor, c.quantity, c.phase, c.value, c.unit, c.uncertainty, at)
                for c in record.calibrations
            ]
        log += [(entry.run_id, step_id, kind, message, at, said or None) for kind, message, said in record.log]
        if record.established is not None:
            state = record.established
            states.append(
                (
                    step_id,
                    state.key,
                    state.instrument,
                    int(state.lasting),
                    json.dumps(state.data, ensure_ascii=False, sort_keys=True),
                )
            )
    # a step records one or two of these tables: the empty ones are not called at all (each call a share of a step)
    for table, columns, rows in (
        (
            "measurements",
            ("step_id", *MEASUREMENT_COLUMNS),
            measurements,
        ),
        ("readings", ("step_id", "channel", "seq", "value"), readings),
        ("series_events", ("step_id", "seq", "direction", "slope", "angle_deg"), events),
        (
            "calibrations",
            ("run_id", "step_id", "device_id", "sensor", "quantity", "phase", "value", "unit", "uncertainty")
            + ("created",),
            calibrations,
        ),
        ("run_log", ("run_id", "step_id", "kind", "message", "at", "said"), log),
        ("step_states", ("step_id", "key", "instrument", "lasting", "state_json"), states),
    ):
        if rows:
            insert_rows(conn, table, columns, rows)
    return step_ids


class StationBusy(NpoError):
    """The station already has a run going, recorded in the database (another process's, perhaps)."""

    def __init__(self, station_id: str, run_id: int) -> None:
        super().__init__(f"station {station_id} is running run {run_id}: one run at a time on a station")
        self.run_id = run_id


class _Write(transaction):
    """`Store.write`'s transaction, which marks its thread the store's writer while it is open."""

    __slots__ = ("store",)

    def __init__(self, store: Store) -> None:
        super().__init__(store.conn, store.path)
        self.store = store

    def __enter__(self) -> Connection:
        conn = super().__enter__()
        try:
            self.store._writer = threading.get_ident()
        except BaseException:  # Stopped (SIGTERM) before the with-block owns the transaction
            rollback(conn)
            raise
        return conn

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, trace: object) -> None:
        try:
            super().__exit__(kind, error, trace)
        finally:
            self.store._writer = None


class Store:
    """One results database. Writes are explicit transactions; readers may run beside a writer.

    The runs this store creates or claims are owned by it (`app.storage.ownership`) until they end,
    are interrupted or the store is closed."""

    clock: Callable[[], str] = staticmethod(now_iso)
    """What the write methods stamp their records with: now, or (forwarding a journal) when the
    station wrote the record."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path: Path | str = path if is_server(path) else Path(path)
        """A SQLite file, or a lab server's ``postgresql://`` URL; `shown` prints it without a password."""
        self.conn = connect(self.path, create=create)
        self._writer: int | None = None
        self.owners: RunOwnership = owners_of(self.path, self.conn)

    def close(self) -> None:
        self.owners.close()
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def write(self) -> AbstractContextManager[Connection]:
        """One explicit transaction on this database (see `app.storage.connection.transaction`); a write
        inside another (the journal's record inside the store's write) joins it."""
        if self._writer == threading.get_ident():
            return nullcontext(self.conn)
        return _Write(self)

    def _ensure(self, conn: Connection, table: str, values: dict[str, Any]) -> int:
        where = " AND ".join(f"{k} IS NOT DISTINCT FROM ?" for k in values)
        row = conn.execute(f"SELECT id FROM {table} WHERE {where}", tuple(values.values())).fetchone()
        if row:
            return int(row[0])
        columns = ", ".join(values)
        marks = ", ".join("?" for _ in values)
        return inserted(conn, f"INSERT INTO {table} ({columns}) VALUES ({marks})", tuple(values.values()))

    # --- runs -----------------------------------------------------------------------------------

    def create_run(self, info: RunInfo, instruments: Iterable[InstrumentInfo]) -> int:
        """Record a new run, owned by this store from before it is committed: no other process ever
        sees it running without an owner."""
        claimed: list[int] = []
        try:
            with self.write() as conn:
                return self._create_run(conn, info, instruments, claimed)
        except BaseException:
            for run_id in claimed:
                self.owners.release(run_id)
            raise

    def _procedure_id(self, conn: Connection, name: str, version: str, title: str, text: str) -> int:
        """The procedure's row, found by its text's SHA-256: a procedure is its text, the same in every
        language (the title column keeps the one it was first stored with); a run of it in the other
        language finds the same row."""
        digest = sha256_text(text)
        row = conn.execute("SELECT id FROM procedures WHERE sha256 = ?", (digest,)).fetchone()
        if row:
            return int(row[0])
        return inserted(
            conn,
            "INSERT INTO procedures (name, version, title, text, sha256) VALUES (?, ?, ?, ?, ?)",
            (name, version, title, text, digest),
        )

    def _create_run(
        self, conn: Connection, info: RunInfo, instruments: Iterable[InstrumentInfo], claimed: list[int]
    ) -> int:
        procedure_id = self._procedure_id(
            conn, info.procedure_name, info.procedure_version, info.procedure_title, info.procedure_text
        )
        device_id = self._ensure(conn, "devices", {"serial": info.device_serial})
        conn.execute("UPDATE devices SET type = ? WHERE id = ?", (info.device_type, device_id))
        site_id = self._ensure(
            conn,
            "sites",
            {
                "name": info.site_name,
                "latitude_deg": info.latitude_deg,
                "height_m": info.height_m,
                "gravity_model": info.gravity_model,
                "g_ms2": info.g_ms2,
            },
        )
        if info.station_id is not None and info.parent_run_id is None:
            self._free_station(conn, info.station_id)
        run_id = inserted(
            conn,
            "INSERT INTO runs (procedure_id, device_id, site_id, parent_run_id, procedure_path, operator, station, "
            "station_text, latitude_deg, g_ms2, parameters_json, software_version, lang, started, "
            "status, pid, host, station_id, calibration_run_id, calibration_override, run_uuid) "
            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'running', ?, ?, ?, ?, ?, ?)",
            (
                procedure_id,
                device_id,
                site_id,
                info.parent_run_id,
                info.procedure_path,
                info.operator,
                info.station,
                info.station_text,
                info.latitude_deg,
                info.g_ms2,
                json.dumps(info.parameters, ensure_ascii=False, sort_keys=True),
                info.software_version,
                info.lang,
                self.clock(),
                os.getpid(),
                socket.gethostname(),
                info.station_id,
                info.calibration_run_id,
                info.calibration_override,
                info.run_uuid or str(uuid.uuid4()),
            ),
        )
        self.owners.claim(run_id)
        claimed.append(run_id)
        for include in info.includes:
            conn.execute(
                "INSERT INTO run_includes (run_id, step_path, procedure_id, source) VALUES (?, ?, ?, ?)",
                (
                    run_id,
                    include.step_path,
                    self._procedure_id(conn, include.name, include.version, include.title, include.text),
                    include.source,
                ),
            )
        for instrument in instruments:
            instrument_id = self._ensure(
                conn,
                "instruments",
                {
                    "driver": instrument.driver,
                    "identity": instrument.identity,
                    "serial": instrument.serial,
                    "calibration_due": instrument.calibration_due,
                },
            )
            conn.execute(
                "INSERT INTO run_instruments (run_id, name, instrument_id, connection) VALUES (?, ?, ?, ?)",
                (run_id, instrument.name, instrument_id, instrument.connection),
            )
        return run_id

    def _free_station(self, conn: Connection, station_id: str, resuming: int | None = None) -> None:
        """Refuse a second run on a named station (the schema's unique index refuses it too, whoever
        writes); a run that a process now gone left running is marked interrupted first."""
        for row in conn.execute(
            "SELECT id, status, pid, host FROM runs WHERE station_id = ? AND status = 'running' "
            "AND parent_run_id IS NULL",
            (station_id,),
        ).fetchall():
            if row["id"] == resuming:
                continue
            if self.run_status(row) == "running":
                raise StationBusy(station_id, row["id"])
            conn.execute("UPDATE runs SET status = 'interrupted', pid = NULL WHERE id = ?", (row["id"],))

    def claim_run(self, run_id: int) -> None:
        """Own an interrupted run and mark it running again in this process (for resume); `RunOwned`
        while another process runs it, an `NpoError` when it has ended."""
        self.owners.claim(run_id)
        try:
            with self.write() as conn:
                row = conn.execute(
                    "SELECT status, station_id, parent_run_id FROM runs WHERE id = ?", (run_id,)
                ).fetchone()
                if row is None:
                    raise StorageError(f"{shown(self.path)}: there is no run {run_id}")
                if row["status"] in FINAL_STATUSES:
                    raise NpoError(f"run {run_id} is {row['status']}: only an interrupted run can be resumed")
                if row["station_id"] is not None and row["parent_run_id"] is None:
                    self._free_station(conn, row["station_id"], resuming=run_id)
                conn.execute(
                    "UPDATE runs SET status = 'running', finished = NULL, pid = ?, host = ? WHERE id = ?",
                    (os.getpid(), socket.gethostname(), run_id),
                )
        except BaseException:
            self.owners.release(run_id)
            raise

    def finish_run(self, run_id: int, status: str) -> None:
        if status not in FINAL_STATUSES:
            raise ValueError(f"a run ends passed, failed or aborted, not {status!r}")
        with self.write() as conn:
            conn.execute(
                "UPDATE runs SET status = ?, finished = ?, pid = NULL WHERE id = ?", (status, self.clock(), run_id)
            )
        self.owners.release(run_id, finished=True)

    def interrupt_run(self, run_id: int) -> None:
        """The run stops where it is, resumable (a graceful stop: SIGTERM, the console shutting down)."""
        try:
            with self.write() as conn:
                conn.execute("UPDATE runs SET status = 'interrupted', pid = NULL WHERE id = ?", (run_id,))
        finally:
            self.owners.release(run_id)

    def log(self, run_id: int, kind: str, message: str, step_id: int | None = None, said: str = "") -> None:
        """An entry of the run's log; ``said``: what it says (`drivers.texts.recorded`), if it is the
        catalogue's."""
        with self.write() as conn:
            conn.execute(
                "INSERT INTO run_log (run_id, step_id, kind, message, at, said) VALUES (?, ?, ?, ?, ?, ?)",
                (run_id, step_id, kind, message, self.clock(), said or None),
            )

    def run_status(self, row: Row) -> str:
        """The stored status, but ``interrupted`` for a run recorded running that no process owns."""
        if row["status"] == "running" and not self.owners.held(int(row["id"])):
            return "interrupted"
        return str(row["status"])

    def included_texts(self, run_id: int) -> dict[str, str]:
        """The texts of the procedures the run includes, by including step (`RunInfo.includes`)."""
        return {
            row[0]: row[1]
            for row in self.conn.execute(
                "SELECT i.step_path, p.text FROM run_includes i JOIN procedures p ON p.id = i.procedure_id "
                "WHERE i.run_id = ?",
                (run_id,),
            )
        }

    def run_row(self, run_id: int) -> Row:
        row: Row | None = self.conn.execute(
            "SELECT r.*, p.name AS procedure, p.version AS procedure_version, p.sha256 AS procedure_sha256, "
            "p.text AS procedure_text, p.title AS procedure_title, d.serial AS device, d.type AS device_type, "
            "s.name AS site_name, s.height_m, s.gravity_model "
            "FROM runs r JOIN procedures p ON p.id = r.procedure_id JOIN devices d ON d.id = r.device_id "
            "JOIN sites s ON s.id = r.site_id WHERE r.id = ?",
            (run_id,),
        ).fetchone()
        if row is None:
            raise StorageError(f"{shown(self.path)}: there is no run {run_id}")
        return row

    # --- steps ----------------------------------------------------------------------------------

    def attempts(self, run_id: int) -> dict[str, int]:
        """Path → how many attempts of the step are recorded: the next one is numbered after them."""
        return {
            row[0]: row[1]
            for row in self.conn.execute(
                "SELECT path, MAX(attempt) FROM steps WHERE run_id = ? GROUP BY path", (run_id,)
            )
        }

    def record_step(
        self, run_id: int, path: str, kind: str, attempt: int, started: str, record: StepRecord, device_serial: str
    ) -> int:
        """One attempt of a step and all it produced, in one transaction: after a crash a step is
        either wholly recorded or not at all, so resume redoes exactly the unrecorded ones."""
        with self.write() as conn:
            return insert_steps(
                conn, [StepEntry(run_id, path, kind, attempt, started, record, device_serial)], self.clock
            )[0]

    def final_states(self, run_id: int) -> dict[str, str]:
        """Path → the state of the step's latest attempt, in the order the steps were first recorded."""
        return {row["path"]: row["state"] for row in self._latest_attempts(run_id)}

    def _latest_attempts(self, run_id: int) -> list[Row]:
        """Each step's latest attempt that a restart has not superseded: the one every count reads."""
        return self.conn.execute(
            "SELECT s.path, s.id, s.state FROM steps s WHERE s.run_id = ? AND s.superseded_by IS NULL AND "
            "s.attempt = (SELECT MAX(attempt) FROM steps t WHERE t.run_id = s.run_id AND t.path = s.path "
            "AND t.superseded_by IS NULL) "
            "ORDER BY (SELECT MIN(id) FROM steps u WHERE u.run_id = s.run_id AND u.path = s.path)",
            (run_id,),
        ).fetchall()

    def restart_group(self, run_id: int, group: str, interrupted: str) -> int:
        """Mark every attempt made so far in ``group`` (the steps under ``group.``) superseded by its
        restart, in one transaction: kept, never counted again. How many were."""
        prefix = f"{group}."
        with self.write() as conn:
            restart_id = inserted(
                conn,
                "INSERT INTO group_restarts (run_id, group_path, interrupted, at) VALUES (?, ?, ?, ?)",
                (run_id, group, interrupted, self.clock()),
            )
            attempts = conn.execute(
                "SELECT id, path FROM steps WHERE run_id = ? AND superseded_by IS NULL", (run_id,)
            ).fetchall()
            superseded = [(restart_id, row["id"]) for row in attempts if str(row["path"]).startswith(prefix)]
            conn.executemany("UPDATE steps SET superseded_by = ? WHERE id = ?", superseded)
        return len(superseded)

    def group_restarts(self, run_id: int) -> list[dict[str, Any]]:
        """The groups a run restarted, in order, each with how many attempts it superseded."""
        return [
            dict(row)
            for row in self.conn.execute(
                "SELECT g.id, g.group_path, g.interrupted, g.at, "
                "(SELECT COUNT(*) FROM steps s WHERE s.superseded_by = g.id) AS superseded "
                "FROM group_restarts g WHERE g.run_id = ? ORDER BY g.id",
                (run_id,),
            )
        ]

    def established_states(self, run_ids: Iterable[int]) -> list[StoredState]:
        """The states the runs' current (not superseded) attempts set, in the order they were set."""
        ids = sorted(set(run_ids))
        marks = ", ".join("?" for _ in ids)
        return [
            StoredState(
                Established(row["key"], row["instrument"], bool(row["lasting"]), json.loads(row["state_json"])),
                row["run_id"],
                row["step_id"],
                row["path"],
                row["kind"],
            )
            for row in self.conn.execute(
                "SELECT st.step_id, st.key, st.instrument, st.lasting, st.state_json, s.run_id, s.path, s.kind "
                f"FROM step_states st JOIN steps s ON s.id = st.step_id WHERE s.run_id IN ({marks}) "
                "AND s.superseded_by IS NULL ORDER BY st.step_id",
                ids,
            )
        ]

    def campaign_runs(self, run_id: int) -> list[int]:
        """The run, the campaign it is a stage of (up to the outermost) and every stage of that."""
        root = run_id
        while (parent := self.conn.execute("SELECT parent_run_id FROM runs WHERE id = ?", (root,)).fetchone()) and (
            parent[0] is not None
        ):
            root = int(parent[0])
        found, frontier = [root], [root]
        while frontier:
            frontier = [child for run in frontier for child in self.child_runs(run)]
            found += frontier
        return found

    def finished_steps(self, run_id: int) -> dict[str, int]:
        """Path → step id of each step whose latest attempt is finished: what resume must not redo."""
        return {row["path"]: row["id"] for row in self._latest_attempts(run_id) if row["state"] in FINISHED_STATES}

    def step_measurements(self, step_id: int) -> list[Row]:
        return self.conn.execute("SELECT * FROM measurements WHERE step_id = ? ORDER BY id", (step_id,)).fetchall()

    def final_measurements(self, run_id: int) -> dict[str, dict[str, dict[str, Any]]]:
        """Path → measurement name → the stored row, of each step's latest attempt."""
        latest = {row["id"]: row["path"] for row in self._latest_attempts(run_id)}
        measured: dict[str, dict[str, dict[str, Any]]] = {path: {} for path in latest.values()}
        for m in self.conn.execute(
            "SELECT m.step_id, m.name, m.value, m.text, m.unit, m.low, m.high, m.verdict, m.expanded_uncertainty, "
            "m.coverage_factor, m.decision_rule, m.rule_origin, m.limit_source FROM measurements m "
            "JOIN steps s ON s.id = m.step_id WHERE s.run_id = ? ORDER BY m.id",
            (run_id,),
        ):
            if m["step_id"] in latest:
                measured[latest[m["step_id"]]][m["name"]] = dict(m)
        return measured

    def calibration_records(self, run_id: int) -> list[Row]:
        """The calibrations a run recorded (but by superseded attempts), with the path of the step that
        computed each, in order."""
        return self.conn.execute(
            "SELECT c.sensor, c.quantity, c.phase, c.value, c.unit, c.uncertainty, s.path FROM calibrations c "
            "JOIN steps s ON s.id = c.step_id WHERE c.run_id = ? AND s.superseded_by IS NULL ORDER BY c.id",
            (run_id,),
        ).fetchall()

    # --- reading back ---------------------------------------------------------------------------

    def list_runs(
        self,
        device: str | None = None,
        procedure: str | None = None,
        status: str | None = None,
        station_id: str | None = None,
    ) -> list[dict[str, Any]]:
        query = (
            "SELECT r.id, r.status, r.pid, r.host, r.operator, r.started, r.finished, r.parent_run_id, r.station_id, "
            "p.name AS procedure, d.serial AS device FROM runs r JOIN procedures p ON p.id = r.procedure_id "
            "JOIN devices d ON d.id = r.device_id WHERE 1 = 1"
        )
        args: list[Any] = []
        if device:
            query += " AND d.serial = ?"
            args.append(device)
        if procedure:
            query += " AND p.name = ?"
            args.append(procedure)
        if station_id:
            query += " AND r.station_id = ?"
            args.append(station_id)
        runs = []
        for row in self.conn.execute(query + " ORDER BY r.id", args):
            state = self.run_status(row)
            if status and state != status:
                continue
            runs.append(
                {
                    "run_id": row["id"],
                    "procedure": row["procedure"],
                    "device": row["device"],
                    "operator": row["operator"],
                    "status": state,
                    "started": row["started"],
                    "finished": row["finished"],
                    "parent_run_id": row["parent_run_id"],
                    "station_id": row["station_id"],
                }
            )
        return runs

    def show_run(self, run_id: int) -> dict[str, Any]:
        """A run with every attempt of its steps (``superseded_by`` the restart that superseded one),
        the measurements of the attempts that count, its restarted groups and its log."""
        row = self.run_row(run_id)
        steps = [
            dict(r)
            for r in self.conn.execute(
                "SELECT id, path, kind, attempt, state, started, finished, note, note_said, error, error_said, superseded_by "
                "FROM steps "
                "WHERE run_id = ? ORDER BY id",
                (run_id,),
            )
        ]
        measurements = [
            dict(r)
            for r in self.conn.execute(
                "SELECT s.path AS step_path, m.name, m.value, m.text, m.unit, m.low, m.high, m.verdict, "
                "m.expanded_uncertainty, m.coverage_factor, m.decision_rule, m.rule_origin, m.limit_source "
                "FROM measurements m JOIN steps s ON s.id = m.step_id WHERE s.run_id = ? AND s.superseded_by IS NULL "
                "ORDER BY m.id",
                (run_id,),
            )
        ]
        instruments = [
            dict(r)
            for r in self.conn.execute(
                "SELECT ri.name, ri.connection, i.driver, i.identity, i.serial, i.calibration_due "
                "FROM run_instruments ri JOIN instruments i ON i.id = ri.instrument_id WHERE ri.run_id = ? "
                "ORDER BY ri.name",
                (run_id,),
            )
        ]
        log = [
            dict(r)
            for r in self.conn.execute(
                "SELECT l.kind, l.message, l.said, l.at, s.path AS step_path FROM run_log l "
                "LEFT JOIN steps s ON s.id = l.step_id "
                "WHERE l.run_id = ? ORDER BY l.id",
                (run_id,),
            )
        ]
        return {
            "run_id": row["id"],
            "procedure": row["procedure"],
            "procedure_version": row["procedure_version"],
            "procedure_sha256": row["procedure_sha256"],
            "device": row["device"],
            "device_type": row["device_type"],
            "operator": row["operator"],
            "status": self.run_status(row),
            "started": row["started"],
            "finished": row["finished"],
            "station": row["station"],
            "station_id": row["station_id"],
            "run_uuid": row["run_uuid"],
            "site": row["site_name"],
            "latitude_deg": row["latitude_deg"],
            "height_m": row["height_m"],
            "g_ms2": row["g_ms2"],
            "gravity_model": row["gravity_model"],
            "software_version": row["software_version"],
            "lang": row["lang"],
            "parent_run_id": row["parent_run_id"],
            "child_runs": self.child_runs(run_id),
            **self._calibration_used(row),
            "parameters": json.loads(row["parameters_json"]),
            "instruments": instruments,
            "steps": steps,
            "measurements": measurements,
            "restarts": self.group_restarts(run_id),
            "log": log,
        }

    def _calibration_used(self, row: Row) -> dict[str, Any]:
        """The calibration a run took; a campaign's is that of the stage that took one."""
        if row["calibration_run_id"] is None and row["calibration_override"] is None:
            child = self.conn.execute(
                "SELECT calibration_run_id, calibration_override FROM runs WHERE parent_run_id = ? AND "
                "(calibration_run_id IS NOT NULL OR calibration_override IS NOT NULL) ORDER BY id LIMIT 1",
                (row["id"],),
            ).fetchone()
            if child is not None:
                row = child
        return {"calibration_run_id": row["calibration_run_id"], "calibration_override": row["calibration_override"]}

    def child_runs(self, run_id: int) -> list[int]:
        """The runs started by ``run_id`` (a campaign's stages), in order."""
        return [r[0] for r in self.conn.execute("SELECT id FROM runs WHERE parent_run_id = ? ORDER BY id", (run_id,))]

    def devices(self) -> list[str]:
        """Every device's serial number, in order."""
        return [r[0] for r in self.conn.execute("SELECT serial FROM devices ORDER BY serial")]

    def series_events(self, step_id: int) -> list[tuple[str, str, float]]:
        return [
            (r[0], r[1], r[2])
            for r in self.conn.execute(
                "SELECT direction, slope, angle_deg FROM series_events WHERE step_id = ? ORDER BY seq", (step_id,)
            )
        ]

    def readings(self, step_id: int, channel: str) -> list[float]:
        return [
            r[0]
            for r in self.conn.execute(
                "SELECT value FROM readings WHERE step_id = ? AND channel = ? ORDER BY seq", (step_id, channel)
            )
        ]
