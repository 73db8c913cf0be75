"""The calibration history with its trend chart."""

from __future__ import annotations

import datetime as dt
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import Response

from app.errors import NpoError
from app.storage.history import Period, calibration_history
from app.storage.store import Store
from app.web.charts import trend_svg
from app.web.console import console_of, lang_of
from drivers.vocabulary import QUANTITIES, SENSORS

router = APIRouter()


@router.get("/history")
def history(
    request: Request, device: str = "", sensor: str = "", quantity: str = "", since: str = "", until: str = ""
) -> Response:
    console = console_of(request)
    error = None
    entries: list[Any] = []
    try:
        period = Period.of_dates(
            dt.date.fromisoformat(since) if since else None, dt.date.fromisoformat(until) if until else None
        )
        with Store(console.db_path) as store:
            entries = calibration_history(
                store, device=device or None, sensor=sensor or None, quantity=quantity or None, period=period
            )
            devices = store.devices()
    except (NpoError, ValueError) as problem:
        error = str(problem)
        with Store(console.db_path) as store:
            devices = store.devices()
    chart = trend_svg(entries, lang_of(request)) if sensor and quantity and entries else None
    return console.page(
        request,
        "history.html",
        entries=list(reversed(entries)),
        devices=devices,
        sensors=SENSORS,
        quantities=QUANTITIES,
        chart=chart,
        error=error,
        filters={"device": device, "sensor": sensor, "quantity": quantity, "since": since, "until": until},
    )
