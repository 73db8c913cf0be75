"""The calibration history with its trend chart."""

from __future__ import annotations

import datetime as dt
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from app.errors import NpoError
from app.storage.connection import StorageError
from app.storage.history import Period, calibration_history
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
    station only; the drifts are still each against the device's previous calibration, wherever made);
    while the lab server cannot be reached, those of the station's journal."""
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
    for source in (lab.server, lab.records) if lab.journaled else (lab.server,):
        try:
            with Store(source) as store:
                devices = store.devices()
                if period is not None:
                    entries = calibration_history(
                        store, device=device or None, sensor=sensor or None, quantity=quantity or None, period=period
                    )
            break
        except StorageError as unreachable:
            problem = str(unreachable)
        except NpoError as bad:
            error = str(bad)
            break
    on_server = source == lab.server
    if problem and not lab.journaled:
        error = problem
    if station:
        entries = [e for e in entries if e.station_id == station]
    links = {e.run_id: lab.link(e.run_id) if on_server else f"/runs/{e.run_id}" for e in entries}
    chart = trend_svg(entries, lang_of(request)) if sensor and quantity and entries else None
    return console.page(
        request,
        "history.html",
        entries=list(reversed(entries)),
        links=links,
        devices=devices,
        stations=lab.stations(),
        sensors=SENSORS,
        quantities=QUANTITIES,
        chart=chart,
        error=error,
        lab_problem=problem if lab.journaled and not on_server else None,
        filters={
            "device": device,
            "sensor": sensor,
            "quantity": quantity,
            "since": since,
            "until": until,
            "station": station,
        },
    )
