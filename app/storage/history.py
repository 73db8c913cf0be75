"""History queries over years of results: calibration results in time, and runs.

A calibration, for the history, is one stage-1 run's result for one sensor and quantity: the value
as found (phase ``before``, before trimming) and as left (phase ``after``). Each is compared with
the previous calibration of the same device, sensor and quantity (its ``after`` value):

- ``change`` = after − previous after: how much the calibration moved the sensor's constant;
- ``drift`` = before − previous after: how far the sensor wandered between the two calibrations,
  what a metrologist reads as the stability of the sensor.

Either is flagged when it exceeds the drift limit of the run's station file (``site.drift_limits``:
``zero_v``, an absolute change of a zero offset in volts, and ``scale_relative``, a relative change
of a scale factor).

The queries filter on indexed columns only (device id through the unique serial, sensor, quantity,
the ISO timestamps compared as strings), so they stay fast on a database of years; the previous
calibration of the first result in a period is one indexed look-up per device, sensor and quantity.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any

from app.errors import NpoError
from app.station import parse_station
from app.storage.store import RUN_STATUSES, Store
from drivers.vocabulary import QUANTITIES, SENSORS

DRIFT_LIMIT_KEYS = {"zero": "zero_v", "scale": "scale_relative"}
"""The quantity → its key in the station's ``site.drift_limits``."""


@dataclass(frozen=True)
class Period:
    """``since`` inclusive, ``before`` exclusive, as ISO strings comparable with stored timestamps."""

    since: str | None = None
    before: str | None = None

    @classmethod
    def of_dates(cls, since: dt.date | None, until: dt.date | None) -> Period:
        """Whole days: from the start of ``since`` to the end of ``until`` (UTC, as stored)."""
        if since and until and until < since:
            raise NpoError(f"--until {until} is before --since {since}")
        return cls(since.isoformat() if since else None, (until + dt.timedelta(days=1)).isoformat() if until else None)


@dataclass(frozen=True)
class CalibrationEntry:
    device: str
    sensor: str
    quantity: str
    unit: str
    run_id: int
    date: str
    """When the result was recorded (the ``after`` result's time, else the ``before``'s)."""
    operator: str
    station_id: str | None
    """The station that made the calibration (None: an unnamed one)."""
    before: float | None
    before_u: float | None
    after: float | None
    after_u: float | None
    """Standard uncertainties, as stored."""
    previous: float | None
    previous_run_id: int | None
    change: float | None
    drift: float | None
    limit: float | None
    limit_kind: str | None
    """``absolute`` (in ``unit``) or ``relative`` (a fraction of the previous value)."""
    change_exceeded: bool
    drift_exceeded: bool
    held: bool = False
    """From a station's journal, not on the lab's server yet (`app.storage.lab`): ``run_id`` is the
    journal's."""

    @property
    def exceeded(self) -> bool:
        return self.change_exceeded or self.drift_exceeded

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "exceeded": self.exceeded}


@dataclass(frozen=True)
class RunEntry:
    run_id: int
    procedure: str
    version: str
    device: str
    operator: str
    status: str
    started: str
    finished: str | None
    parent_run_id: int | None
    station_id: str | None = None


@lru_cache(maxsize=256)
def _drift_limits(station_text: str) -> Mapping[str, float]:
    """The station file's drift limits; none when the text is not a station file this software reads."""
    if not station_text.strip():
        return {}
    try:
        return dict(parse_station(station_text, "stored station file").site.drift_limits)
    except NpoError:
        return {}


def _exceeds(delta: float | None, previous: float | None, limit: float | None, kind: str | None) -> bool:
    if delta is None or limit is None:
        return False
    if kind == "relative":
        return previous is not None and previous != 0.0 and abs(delta) / abs(previous) > limit
    return abs(delta) > limit


def _check_choice(value: str | None, allowed: tuple[str, ...], what: str) -> None:
    if value is not None and value not in allowed:
        raise NpoError(f"unknown {what} {value!r}; use one of {', '.join(allowed)}")


def calibration_history(
    store: Store,
    *,
    device: str | None = None,
    sensor: str | None = None,
    quantity: str | None = None,
    period: Period = Period(),
) -> list[CalibrationEntry]:
    """Every calibration in the period, oldest first per device, sensor and quantity; one recorded by
    an attempt a restart superseded does not count."""
    _check_choice(sensor, SENSORS, "sensor")
    _check_choice(quantity, QUANTITIES, "quantity")
    where, args = ["1 = 1"], []
    for clause, value in (
        ("d.serial = ?", device),
        ("c.sensor = ?", sensor),
        ("c.quantity = ?", quantity),
        ("c.created >= ?", period.since),
        ("c.created < ?", period.before),
    ):
        if value is not None:
            where.append(clause)
            args.append(value)
    rows = store.conn.execute(
        "SELECT c.run_id, c.device_id, c.sensor, c.quantity, c.phase, c.value, c.unit, c.uncertainty, c.created, "
        "d.serial AS device, r.operator, r.station_id FROM calibrations c JOIN devices d ON d.id = c.device_id "
        "JOIN runs r ON r.id = c.run_id JOIN steps s ON s.id = c.step_id AND s.superseded_by IS NULL "
        f"WHERE {' AND '.join(where)} "
        "ORDER BY d.serial, c.sensor, c.quantity, c.created, c.id",
        args,
    ).fetchall()
    grouped: dict[tuple[int, str, str], dict[str, Any]] = {}
    for row in rows:
        key = (row["run_id"], row["sensor"], row["quantity"])
        group = grouped.setdefault(key, {"row": row, "date": row["created"]})
        group[row["phase"]] = row  # a later record of the same phase in the run supersedes
        if row["phase"] == "after":
            group["date"] = row["created"]
    stations = _station_texts(store, sorted({run_id for run_id, _, _ in grouped}))
    entries: list[CalibrationEntry] = []
    previous_after: dict[tuple[int, str, str], tuple[float, int] | None] = {}
    for (run_id, sensor_name, quantity_name), group in grouped.items():
        first = group["row"]
        partition = (first["device_id"], sensor_name, quantity_name)
        if partition not in previous_after:
            previous_after[partition] = _previous_after(store, partition, group["row"]["created"])
        before, after = group.get("before"), group.get("after")
        prior = previous_after[partition]
        previous, previous_run = prior if prior else (None, None)
        limit_key = DRIFT_LIMIT_KEYS[quantity_name]
        limit = _drift_limits(stations.get(run_id, "")).get(limit_key)
        kind = None if limit is None else ("relative" if quantity_name == "scale" else "absolute")
        change = after["value"] - previous if after is not None and previous is not None else None
        drift = before["value"] - previous if before is not None and previous is not None else None
        entries.append(
            CalibrationEntry(
                device=first["device"],
                sensor=sensor_name,
                quantity=quantity_name,
                unit=first["unit"],
                run_id=run_id,
                date=group["date"],
                operator=first["operator"],
                station_id=first["station_id"],
                before=before["value"] if before is not None else None,
                before_u=before["uncertainty"] if before is not None else None,
                after=after["value"] if after is not None else None,
                after_u=after["uncertainty"] if after is not None else None,
                previous=previous,
                previous_run_id=previous_run,
                change=change,
                drift=drift,
                limit=limit,
                limit_kind=kind,
                change_exceeded=_exceeds(change, previous, limit, kind),
                drift_exceeded=_exceeds(drift, previous, limit, kind),
            )
        )
        if after is not None and math.isfinite(after["value"]):
            previous_after[partition] = (after["value"], run_id)
    return entries


def chained(entries: list[CalibrationEntry]) -> list[CalibrationEntry]:
    """Calibrations of two sources (a lab's server and a station's journal) as one history: in the
    order `calibration_history` gives, each compared with the one before it of the same device,
    sensor and quantity, the first of each with the previous its own source found."""
    ordered = sorted(entries, key=lambda e: (e.device, e.sensor, e.quantity, e.date))
    result: list[CalibrationEntry] = []
    last: tuple[str, str, str] | None = None
    prior: tuple[float, int] | None = None
    for entry in ordered:
        partition = (entry.device, entry.sensor, entry.quantity)
        if partition != last:
            last = partition
            prior = (
                None
                if entry.previous is None or entry.previous_run_id is None
                else (entry.previous, entry.previous_run_id)
            )
        previous, previous_run = prior if prior else (None, None)
        change = entry.after - previous if entry.after is not None and previous is not None else None
        drift = entry.before - previous if entry.before is not None and previous is not None else None
        result.append(
            dataclasses.replace(
                entry,
                previous=previous,
                previous_run_id=previous_run,
                change=change,
                drift=drift,
                change_exceeded=_exceeds(change, previous, entry.limit, entry.limit_kind),
                drift_exceeded=_exceeds(drift, previous, entry.limit, entry.limit_kind),
            )
        )
        if entry.after is not None and math.isfinite(entry.after):
            prior = (entry.after, entry.run_id)
    return result


def _previous_after(store: Store, partition: tuple[int, str, str], created: str) -> tuple[float, int] | None:
    """The latest ``after`` result before ``created``: one look-up on the (device, sensor, quantity,
    phase, created) index."""
    row = store.conn.execute(
        "SELECT value, run_id FROM calibrations c WHERE device_id = ? AND sensor = ? AND quantity = ? "
        "AND phase = 'after' AND created < ? "
        "AND NOT EXISTS (SELECT 1 FROM steps s WHERE s.id = c.step_id AND s.superseded_by IS NOT NULL) "
        "ORDER BY created DESC, id DESC LIMIT 1",
        (*partition, created),
    ).fetchone()
    return (row[0], row[1]) if row else None


def _station_texts(store: Store, run_ids: list[int]) -> dict[int, str]:
    texts: dict[int, str] = {}
    for start in range(0, len(run_ids), 500):  # below SQLite's limit of bound parameters
        chunk = run_ids[start : start + 500]
        marks = ", ".join("?" for _ in chunk)
        texts.update(store.conn.execute(f"SELECT id, station_text FROM runs WHERE id IN ({marks})", chunk).fetchall())
    return texts


def run_history(
    store: Store,
    *,
    device: str | None = None,
    procedure: str | None = None,
    status: str | None = None,
    period: Period = Period(),
    station_id: str | None = None,
) -> list[RunEntry]:
    """Runs in the period, oldest first. ``interrupted`` covers a run left ``running`` by a process
    that is gone, as ``npo runs`` says."""
    where: list[str] = ["1 = 1"]
    args: list[Any] = []
    stored_status: tuple[str, ...] | None = None
    if status is not None:
        _check_choice(status, RUN_STATUSES, "status")
        stored_status = ("running", "interrupted") if status in ("running", "interrupted") else (status,)
        where.append(f"r.status IN ({', '.join('?' for _ in stored_status)})")
        args.extend(stored_status)
    for clause, value in (
        ("d.serial = ?", device),
        ("p.name = ?", procedure),
        ("r.station_id = ?", station_id),
        ("r.started >= ?", period.since),
        ("r.started < ?", period.before),
    ):
        if value is not None:
            where.append(clause)
            args.append(value)
    rows = store.conn.execute(
        "SELECT r.id, r.status, r.pid, r.host, r.operator, r.started, r.finished, r.parent_run_id, r.station_id, "
        "p.name AS procedure, p.version, d.serial AS device FROM runs r "
        "JOIN procedures p ON p.id = r.procedure_id JOIN devices d ON d.id = r.device_id "
        f"WHERE {' AND '.join(where)} ORDER BY r.started, r.id",
        args,
    ).fetchall()
    entries = []
    for row in rows:
        state = store.run_status(row)
        if status is not None and state != status:
            continue
        entries.append(
            RunEntry(
                row["id"],
                row["procedure"],
                row["version"],
                row["device"],
                row["operator"],
                state,
                row["started"],
                row["finished"],
                row["parent_run_id"],
                row["station_id"],
            )
        )
    return entries
