"""Starting a run: the procedure, the device, the operator, the parameters, the station's instruments
and their check."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool

from app.engine.estimate import rotation_estimate
from app.errors import NpoError
from app.instruments import check_instrument, kind_of
from app.procedures.check import takes_calibration
from app.procedures.model import Procedure
from app.web import i18n
from app.web.console import actor_of, checked_form, console_of, current_session, is_htmx, lang_of, see_other
from app.web.runs import ConsoleBusy, parse_overrides, yaml_text
from drivers.errors import said_of
from drivers.texts import render

router = APIRouter()


@router.get("/")
def home(request: Request) -> Response:
    active = console_of(request).manager.active
    return RedirectResponse(f"/runs/{active.run_id}" if active else "/start", status_code=303)


def start_page(
    request: Request,
    status: int = 200,
    *,
    procedure_name: str | None = None,
    error: str | None = None,
    checks: list[dict[str, Any]] | None = None,
    values: dict[str, str] | None = None,
    device: str = "",
    operator: str = "",
    calibration_override: str = "",
) -> HTMLResponse:
    console = console_of(request)
    available = console.shipped()
    chosen = None
    if procedure_name:
        chosen = next((p for p in available if p.id == procedure_name or Path(p.source).stem == procedure_name), None)
    if chosen is None and available:
        chosen = next((p for p in available if p.id == "campaign"), available[0])
    parameters = []
    if chosen is not None:
        for name, parameter in chosen.parameters.items():
            parameters.append(
                {
                    "name": name,
                    "unit": parameter.unit,
                    "title": parameter.title.get(lang_of(request)) if parameter.title else name,
                    "value": (values or {}).get(name, yaml_text(parameter.default)),
                }
            )
    return console.page(
        request,
        "start.html",
        status=status,
        procedures=available,
        chosen=chosen,
        parameters=parameters,
        error=error,
        checks=checks,
        device=device,
        operator=operator,
        takes_calibration=chosen is not None and takes_calibration(chosen),
        calibration_override=calibration_override,
        instruments=console.station_rows(),
        step_counts={p.id: sum(1 for _ in p.walk()) for p in available},
        estimate=estimate_of(chosen, values or {}) if chosen is not None else None,
    )


def estimate_of(procedure: Procedure, texts: dict[str, str]) -> dict[str, Any] | None:
    """How long the run's series turn the platform with the parameters typed, and with the
    procedure's own when they differ (None: the procedure turns nothing, or the parameters are wrong:
    the start says why)."""
    try:
        overrides = parse_overrides(procedure, texts)
        entered = rotation_estimate(procedure, overrides)
        own = rotation_estimate(procedure, {}) if overrides else None
    except NpoError:
        return None
    if not entered.series:
        return None
    return {"series": entered.series, "rotation_s": entered.rotation_s, "own_s": own.rotation_s if own else None}


@router.get("/start/estimate")
def estimate(request: Request, procedure: str = "") -> Response:
    console = console_of(request)
    try:
        chosen = console.procedure_named(procedure)
    except NpoError:
        chosen = None
    texts = {
        key.removeprefix("param."): value for key, value in request.query_params.items() if key.startswith("param.")
    }
    found = estimate_of(chosen, texts) if chosen is not None else None
    return HTMLResponse(console.fragment(request, "_estimate.html", estimate=found))


@router.get("/start")
def start_form(request: Request, procedure: str | None = None, device: str = "", operator: str = "") -> Response:
    return start_page(request, procedure_name=procedure, device=device, operator=operator)


@router.post("/start")
async def start(request: Request) -> Response:
    console = console_of(request)
    form = await checked_form(request)
    name = str(form.get("procedure", ""))
    device = str(form.get("device", ""))
    session = current_session(request)
    signed_in = session.user if session is not None else None
    operator = signed_in if signed_in is not None else str(form.get("operator", ""))
    values = {key.removeprefix("param."): str(value) for key, value in form.items() if key.startswith("param.")}
    reason = str(form.get("calibration_override", ""))

    def begin() -> int:  # a large plan takes long to expand: off the event loop
        procedure = console.procedure_named(name)
        overrides = parse_overrides(procedure, values)
        return console.manager.start(
            procedure,
            device,
            operator,
            overrides,
            lang_of(request),
            actor_of(request, operator),
            reason.strip() or None,
        )

    try:
        run_id = await run_in_threadpool(begin)
    except ConsoleBusy as busy:
        return see_other(f"/runs/{busy.run_id}", request)
    except (NpoError, OSError) as error:
        return await run_in_threadpool(
            start_page,
            request,
            400,
            procedure_name=name,
            error=render(said_of(error), lang_of(request)),
            values=values,
            device=device,
            operator=operator,
            calibration_override=reason,
        )
    return see_other(f"/runs/{run_id}", request)


@router.post("/instruments/check")
async def check_instruments(request: Request) -> Response:
    console = console_of(request)
    await checked_form(request)
    if console.manager.active is not None:
        return start_page(request, 409, error=i18n.text("station.busy", lang_of(request)))

    def run_checks() -> list[dict[str, Any]]:
        results = []
        for config in console.station.instruments.values():
            result = check_instrument(config, console.station.site.lang)
            result["kind"] = kind_of(config)
            results.append(result)
        return results

    checks = await run_in_threadpool(run_checks)
    if is_htmx(request):
        return HTMLResponse(
            console.fragment(request, "_station.html", instruments=console.station_rows(), checks=checks)
        )
    return await run_in_threadpool(start_page, request, checks=checks)
