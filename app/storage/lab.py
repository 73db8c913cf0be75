"""What a journaled station reads from the lab's server: a device's calibrations wherever they were made.

A station writing through its journal (`app.storage.journal`) reads its own runs from the journal. A
device calibrated on another bench is on the server only: `lab_server` opens the server beside the
journal, and `copy_calibration_run` copies the stage-1 run a run takes its calibration from into the
journal, as the server holds it (its station, its run UUID, the steps that computed the calibration
and the calibration), so that the run names it like any other, a resume takes the same values again
and a provisional protocol prints them. The copy is not a record of the journal: nothing of it is
forwarded, and a forwarded run names its calibration run by the run's UUID on the server.

`lab_calibration_history` is a device's history as the station knows it: the server's calibrations
with those the journal holds and the server has not got yet (marked ``held``), each once: a
calibration forwarded is the server's, the journal's copy of it left out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from app.storage.connection import StorageError
from app.storage.history import CalibrationEntry, Period, calibration_history, chained
from app.storage.store import Store, inserted


@dataclass(frozen=True)
class Unreachable:
    """The lab's server could not be opened: why, to say so beside what the journal alone gives."""

    server: str
    why: str


@contextmanager
def lab_server(store: Store) -> Iterator[Store | Unreachable | None]:
    """The lab's server of a journaled ``store`` (`Unreachable` when it cannot be opened), None for a
    store that is not a journal (a file, or the server itself: it holds the lab's records)."""
    server_url = getattr(store, "server", None)
    if not isinstance(server_url, str):
        yield None
        return
    try:
        server = Store(server_url)
    except StorageError as error:
        yield Unreachable(server_url, str(error))
        return
    with server:
        yield server


def copy_calibration_run(journal: Store, server: Store, server_run_id: int) -> int:
    """The journal's id of the server's run ``server_run_id``: the journal's own run of that UUID, or a
    copy made now of the run and the calibrations it recorded (`lab_server`'s module)."""
    run = server.run_row(server_run_id)
    with journal.write() as conn:
        own = conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run["run_uuid"],)).fetchone()
        if own is not None:
            return int(own[0])
        procedure_id = journal._procedure_id(
            conn, run["procedure"], run["procedure_version"], run["procedure_title"], run["procedure_text"]
        )
        device_id = journal._ensure(conn, "devices", {"serial": run["device"]})
        site_id = journal._ensure(
            conn,
            "sites",
            {
                "name": run["site_name"],
                "latitude_deg": run["latitude_deg"],
                "height_m": run["height_m"],
                "gravity_model": run["gravity_model"],
                "g_ms2": run["g_ms2"],
            },
        )
        columns = (
            "procedure_path",
            "operator",
            "station",
            "station_text",
            "latitude_deg",
            "g_ms2",
            "parameters_json",
            "software_version",
            "lang",
            "started",
            "finished",
            "status",
            "station_id",
            "run_uuid",
        )
        run_id = inserted(
            conn,
            f"INSERT INTO runs (procedure_id, device_id, site_id, {', '.join(columns)}) "
            f"VALUES (?, ?, ?, {', '.join('?' for _ in columns)})",
            (procedure_id, device_id, site_id, *(run[column] for column in columns)),
        )
        steps: dict[int, int] = {}
        for row in server.conn.execute(
            "SELECT c.step_id, s.path, s.kind, s.attempt, s.state, s.started, s.finished, s.note, s.error, "
            "c.sensor, c.quantity, c.phase, c.value, c.unit, c.uncertainty, c.created FROM calibrations c "
            "JOIN steps s ON s.id = c.step_id WHERE c.run_id = ? AND s.superseded_by IS NULL ORDER BY c.id",
            (server_run_id,),
        ).fetchall():
            if row["step_id"] not in steps:
                steps[row["step_id"]] = inserted(
                    conn,
                    "INSERT INTO steps (run_id, path, kind, attempt, state, started, finished, note, error) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (
                        run_id,
                        *(row[k] for k in ("path", "kind", "attempt", "state", "started", "finished", "note", "error")),
                    ),
                )
            conn.execute(
                "INSERT INTO calibrations (run_id, step_id, device_id, sensor, quantity, phase, value, unit, "
                "uncertainty, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    run_id,
                    steps[row["step_id"]],
                    device_id,
                    *(row[k] for k in ("sensor", "quantity", "phase", "value", "unit", "uncertainty", "created")),
                ),
            )
    return run_id


def held_calibrations(journal: Store) -> set[tuple[int, str, str]]:
    """(journal's run, sensor, quantity) of each calibration recorded by a step the server has not got yet."""
    return {
        (int(row[0]), str(row[1]), str(row[2]))
        for row in journal.conn.execute(
            "SELECT DISTINCT c.run_id, c.sensor, c.quantity FROM calibrations c JOIN journal j "
            "ON j.operation = 'record_step' AND j.local_id = c.step_id WHERE j.forwarded IS NULL"
        )
    }


def _uuids(store: Store, run_ids: set[int]) -> dict[int, str]:
    found: dict[int, str] = {}
    listed = sorted(run_ids)
    for start in range(0, len(listed), 500):  # below SQLite's limit of bound parameters
        chunk = listed[start : start + 500]
        marks = ", ".join("?" for _ in chunk)
        found.update(
            (int(row[0]), str(row[1]))
            for row in store.conn.execute(f"SELECT id, run_uuid FROM runs WHERE id IN ({marks})", chunk)
        )
    return found


def lab_calibration_history(
    server: Store | None,
    journal: Store,
    *,
    device: str | None = None,
    sensor: str | None = None,
    quantity: str | None = None,
    period: Period | None = None,
) -> list[CalibrationEntry]:
    """The calibrations of the lab's ``server`` and those the station's ``journal`` holds that the
    server has not got yet (``held``), each once (the module's text); without the server (None), the
    journal's, those it holds marked."""

    def history(store: Store) -> list[CalibrationEntry]:
        return calibration_history(store, device=device, sensor=sensor, quantity=quantity, period=period or Period())

    held = held_calibrations(journal)
    own = [
        dataclasses.replace(entry, held=(entry.run_id, entry.sensor, entry.quantity) in held)
        for entry in history(journal)
    ]
    if server is None:
        return own
    lab = history(server)
    held_own = [entry for entry in own if entry.held]
    if not held_own:
        return lab
    on_server_uuids = _uuids(server, {entry.run_id for entry in lab})
    on_server = {(on_server_uuids[e.run_id], e.sensor, e.quantity) for e in lab}
    journal_uuids = _uuids(journal, {entry.run_id for entry in held_own})
    extra = [e for e in held_own if (journal_uuids[e.run_id], e.sensor, e.quantity) not in on_server]
    return chained(lab + extra) if extra else lab
