"""The calibration history with its trend chart."""

from __future__ import annotations

import contextlib
import datetime as dt
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from app.errors import NpoError
from app.storage.connection import StorageError
from app.storage.history import Period, calibration_history
from app.storage.lab import lab_calibration_history
from app.storage.store import Store
from app.web.charts import trend_svg
from app.web.console import console_of, lang_of
from drivers.vocabulary import QUANTITIES, SENSORS

router = APIRouter()


@router.get("/history")
def history(
    request: Request,
    device: str = "",
    sensor: str = "",
    quantity: str = "",
    since: str = "",
    until: str = "",
    station: str = "",
) -> Response:
    """A device's calibrations wherever they were made, each with its station (``station``: of that
    station only; the drifts are still each against the device's previous calibration, wherever made),
    with those the station's journal holds that the server has not got yet, marked; while the lab server
    cannot be reached, those of the station's journal."""
    console = console_of(request)
    lab = console.lab
    error = None
    problem = None
    entries: list[Any] = []
    devices: list[str] = []
    try:
        period = Period.of_dates(
            dt.date.fromisoformat(since) if since else None, dt.date.fromisoformat(until) if until else None
        )
    except (NpoError, ValueError) as bad:
        error, period = str(bad), None
    server_read = False
    try:
        with contextlib.ExitStack() as stack:
            try:
                server: Store | None = stack.enter_context(Store(lab.server))
                server_read = True
            except StorageError as unreachable:
                if not lab.journaled:
                    raise
                problem, server = str(unreachable), None
            journal = stack.enter_context(Store(lab.records)) if lab.journaled else None
            devices = sorted({*(server.devices() if server else ()), *(journal.devices() if journal else ())})
            if period is not None:
                filters: dict[str, Any] = {
                    "device": device or None,
                    "sensor": sensor or None,
                    "quantity": quantity or None,
                    "period": period,
                }
                if journal is not None:
                    entries = lab_calibration_history(server, journal, **filters)
                else:
                    assert server is not None
                    entries = calibration_history(server, **filters)
    except StorageError as unreachable:
        error = str(unreachable)
    except NpoError as bad:
        error = str(bad)
    if station:
        entries = [e for e in entries if e.station_id == station]
    shown = list(reversed(entries))
    links = [f"/runs/{e.run_id}" if e.held or not server_read else lab.link(e.run_id) for e in shown]
    chart = trend_svg(entries, lang_of(request)) if sensor and quantity and entries else None
    return console.page(
        request,
        "history.html",
        entries=shown,
        links=links,
        devices=devices,
        stations=lab.stations(),
        sensors=SENSORS,
        quantities=QUANTITIES,
        chart=chart,
        error=error,
        lab_problem=problem,
        filters={
            "device": device,
            "sensor": sensor,
            "quantity": quantity,
            "since": since,
            "until": until,
            "station": station,
        },
    )
