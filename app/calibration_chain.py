"""The calibration chain: a procedure that converts voltages takes the device's calibration from stage 1.

A procedure names what it takes as ``$calibration.<field>`` (``accel_x_zero_v``,
``accel_x_scale_v_per_ms2``, … ``dus_y_scale_dph_per_v``, see `FIELDS`). Before such a run starts,
`calibration_for` finds the device's latest **passed** run that recorded a calibration (stage 1, alone
or in a campaign) and takes its values as left (phase ``after``). It refuses, naming the device and
what is missing, when there is none, when that run lacks a field the procedure takes, or when it is
older than the station's ``site.calibration_validity_days``. An operator may override a refusal with
a written reason: the run then takes the old calibration, or with none the nominal values (zeros of
0 V, the procedure's nominal scale parameters), and the reason is recorded with the run and printed
in its protocol. The run records which calibration run it used (``calibration_run_id``); a resumed
run takes that same calibration again.

A station writing through its journal looks on the lab's server as well (`app.storage.lab`): the
device's latest calibration wherever it was made, copied into the journal when another bench made
it. When the server cannot be reached the journal's own is taken, and the run says so.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping
from dataclasses import dataclass, field

from app.errors import NpoError
from app.storage.lab import Unreachable, copy_calibration_run, lab_server
from app.storage.store import Store
from drivers.texts import Said, render, said, said_significant, verbatim

FIELDS: dict[str, tuple[str, str, str]] = {
    "accel_x_zero_v": ("accel_x", "zero", "V"),
    "accel_x_scale_v_per_ms2": ("accel_x", "scale", "V/(m/s²)"),
    "accel_y_zero_v": ("accel_y", "zero", "V"),
    "accel_y_scale_v_per_ms2": ("accel_y", "scale", "V/(m/s²)"),
    "dus_x_zero_v": ("dus_x", "zero", "V"),
    "dus_x_scale_dph_per_v": ("dus_x", "scale", "(°/h)/V"),
    "dus_y_zero_v": ("dus_y", "zero", "V"),
    "dus_y_scale_dph_per_v": ("dus_y", "scale", "(°/h)/V"),
}
"""``$calibration.<field>`` → the stored calibration's sensor, quantity and unit."""

NOMINAL_SCALE_PARAMETERS = {
    "accel_x_scale_v_per_ms2": "accel_scale_v_per_ms2",
    "accel_y_scale_v_per_ms2": "accel_scale_v_per_ms2",
    "dus_x_scale_dph_per_v": "dus_scale_dph_per_v",
    "dus_y_scale_dph_per_v": "dus_scale_dph_per_v",
}
"""A scale field → the procedure parameter holding its nominal value, taken only under an override
when the device has no calibration at all."""


class CalibrationRefused(NpoError):
    """The run cannot take a calibration it can stand behind; an override with a reason may start it.
    ``said``, why, as the catalogue says it (the run's language at the terminal and in the console); its
    message in English, for a log or a command that knows no language."""

    def __init__(self, why: Said) -> None:
        super().__init__(render(why, "en"))
        self.said = why


@dataclass(frozen=True)
class CalibrationInForce:
    """The calibration a run converts its voltages with."""

    run_id: int | None
    """The stage-1 run it comes from; None: no calibration, the nominal values under an override."""
    date: str | None
    """When that run recorded it (ISO, UTC)."""
    values: Mapping[str, float] = field(default_factory=dict)
    override: str | None = None
    """The operator's written reason for taking it against the rules, if one was needed."""
    unreachable: str | None = None
    """Why the lab's server could not be looked at (a journaled station's): the journal's own was taken."""

    def note(self) -> Said | None:
        """What the operator and the run's record are told of where the calibration was looked for."""
        if self.unreachable is None:
            return None
        return said("engine.calibration_journal_only", run=self.run_id if self.run_id is not None else "—")


def _latest_passed_calibration_run(store: Store, device: str) -> tuple[int, str] | None:
    row = store.conn.execute(
        "SELECT c.run_id, MAX(c.created) AS created FROM calibrations c JOIN devices d ON d.id = c.device_id "
        "JOIN runs r ON r.id = c.run_id WHERE d.serial = ? AND r.status = 'passed' AND c.phase = 'after' "
        "GROUP BY c.run_id ORDER BY created DESC, c.run_id DESC LIMIT 1",
        (device,),
    ).fetchone()
    return None if row is None else (int(row["run_id"]), str(row["created"]))


def _latest_in_the_lab(store: Store, device: str) -> tuple[tuple[int, str] | None, str | None]:
    """The device's latest passed calibration run (its id in ``store``, when it was recorded), and why
    the lab's server could not be looked at (None: it was, or ``store`` is not a station's journal)."""
    latest = _latest_passed_calibration_run(store, device)
    with lab_server(store) as server:
        if isinstance(server, Unreachable):
            return latest, server.why
        if server is not None:
            found = _latest_passed_calibration_run(server, device)
            if found is not None and (latest is None or found[1] > latest[1]):
                return (copy_calibration_run(store, server, found[0]), found[1]), None
    return latest, None


def recorded_values(store: Store, run_id: int) -> dict[str, float]:
    """The calibration a stage-1 run left (phase ``after``), as ``$calibration`` fields."""
    by_quantity = {
        (r["sensor"], r["quantity"]): float(r["value"])
        for r in store.conn.execute(
            "SELECT sensor, quantity, value FROM calibrations WHERE run_id = ? AND phase = 'after' ORDER BY id",
            (run_id,),
        )
    }
    return {name: by_quantity[key[:2]] for name, key in FIELDS.items() if key[:2] in by_quantity}


def _age_days(created: str, today: dt.date) -> int:
    return (today - dt.datetime.fromisoformat(created).date()).days


def calibration_for(
    store: Store,
    device: str,
    wanted: frozenset[str],
    parameters: Mapping[str, object],
    *,
    validity_days: float | None,
    override: str | None = None,
    today: dt.date | None = None,
) -> CalibrationInForce:
    """The calibration a run of ``device`` that takes the fields ``wanted`` starts with, by the rules
    above; `CalibrationRefused` when the rules refuse it and no ``override`` reason is given."""
    reason = (override or "").strip() or None
    unknown = sorted(wanted - set(FIELDS))
    if unknown:
        raise NpoError(f"unknown calibration field(s) {', '.join(unknown)}; known: {', '.join(FIELDS)}")
    today = today or dt.datetime.now(dt.UTC).date()
    latest, unreachable = _latest_in_the_lab(store, device)
    if latest is None:
        problem = said("calibration.none", device=device)
        if unreachable is not None:
            problem = said("calibration.none_journal", device=device, unreachable=verbatim(unreachable, "en"))
        if reason is None:
            raise CalibrationRefused(said("calibration.run_stage1", problem=problem))
        return CalibrationInForce(None, None, _nominal(wanted, parameters, problem), reason, unreachable)
    run_id, created = latest
    values = recorded_values(store, run_id)
    missing = sorted(wanted - set(values))
    if missing:
        raise CalibrationRefused(
            said("calibration.lacks", device=device, run=run_id, date=created[:10], fields=", ".join(missing))
        )
    age = _age_days(created, today)
    if validity_days is not None and age > validity_days:
        problem = said(
            "calibration.too_old",
            device=device,
            run=run_id,
            date=created[:10],
            age=age,
            validity_days=said_significant(validity_days),
        )
        if reason is None:
            raise CalibrationRefused(said("calibration.again", problem=problem))
        return CalibrationInForce(run_id, created, {k: values[k] for k in wanted}, reason, unreachable)
    return CalibrationInForce(run_id, created, {k: values[k] for k in wanted}, unreachable=unreachable)


def values_of_run(
    store: Store,
    calibration_run_id: int | None,
    override: str | None,
    wanted: frozenset[str],
    parameters: Mapping[str, object],
) -> dict[str, float]:
    """The calibration a run recorded at its start, again (a resumed run takes the same one)."""
    if calibration_run_id is None:
        if override is None:
            raise CalibrationRefused(said("calibration.not_recorded"))
        return _nominal(wanted, parameters, said("calibration.took_nominal"))
    values = recorded_values(store, calibration_run_id)
    return {k: values[k] for k in wanted if k in values}


def _nominal(wanted: frozenset[str], parameters: Mapping[str, object], problem: Said) -> dict[str, float]:
    values: dict[str, float] = {}
    for name in sorted(wanted):
        if FIELDS[name][1] == "zero":
            values[name] = 0.0
            continue
        nominal = parameters.get(NOMINAL_SCALE_PARAMETERS[name])
        if isinstance(nominal, bool) or not isinstance(nominal, (int, float)):
            raise CalibrationRefused(
                said("calibration.no_nominal", problem=problem, parameter=NOMINAL_SCALE_PARAMETERS[name], field=name)
            )
        values[name] = float(nominal)
    return values
