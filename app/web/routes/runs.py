"""A run as the console shows it: its page, its live panels and their event stream, pause, abort
and resume, and the list of runs.

Live pages connect to ``/runs/{id}/events`` (server-sent events, htmx's sse extension): each event
carries one rendered panel (status, question, live, matrix, results), sent only when its HTML changed,
so a form the operator is typing into is not replaced unless its question changed.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import HTMLResponse, Response
from starlette.concurrency import run_in_threadpool

from app.errors import NpoError
from app.storage.store import RUN_STATUSES, Store
from app.web.console import actor_of, checked_form, console_of, current_session, is_htmx, lang_of, see_other, session_of
from app.web.event_stream import event_stream
from app.web.pages import PANELS
from app.web.protocols import available, issued_designation
from app.web.runs import ConsoleBusy

POLL_S = 0.12
router = APIRouter()


@router.get("/runs/{run_id}")
def run_page(request: Request, run_id: int) -> Response:
    console = console_of(request)
    # the live state before the record: a run that finishes in between then shows its final status
    # from the record (written before the live state says finished), never a final card "running"
    snap = console.live_of(run_id)
    try:
        info = console.run_info(run_id)
    except NpoError as error:
        raise HTTPException(404, str(error)) from None
    live = snap is not None and not snap["finished"]
    if live:
        session_of(request)  # the panels its event stream sends carry forms, with this session's token
    active = console.manager.active
    parent_live = active is not None and info["parent_run_id"] == active.run_id
    live = snap is not None and not snap["finished"]
    return console.page(
        request,
        "run.html",
        info=info,
        snap=snap,
        live=live,
        results=console.results_of(info, None if live else lang_of(request)),
        parent_live=parent_live,
        protocol=available(info),
        issued=issued_designation(console.db_path, run_id, lang_of(request)) if available(info) else None,
        resumable=info["status"] == "interrupted" and info["parent_run_id"] is None,
    )


def panel_html(request: Request, name: str, snap: dict[str, Any], results: dict[str, Any] | None) -> str:
    return console_of(request).fragment(request, f"_{name}.html", snap=snap, results=results)


@router.get("/runs/{run_id}/panel/{name}")
def run_panel(request: Request, run_id: int, name: str) -> Response:
    console = console_of(request)
    snap = console.live_of(run_id)
    if name not in PANELS or snap is None:
        raise HTTPException(404, "no such panel")
    results = console.results_of(console.run_info(run_id)) if name == "results" else None
    return HTMLResponse(panel_html(request, name, snap, results))


@router.get("/runs/{run_id}/events")
async def run_events(request: Request, run_id: int) -> Response:
    return event_stream(_panels(request, run_id))


async def _panels(request: Request, run_id: int) -> AsyncIterator[tuple[str, str] | None]:
    console = console_of(request)
    manager = console.manager
    sent: dict[str, str] = {}
    version = -1
    results_version = -1
    results: dict[str, Any] | None = None
    while not manager.stopping and not console.closing.is_set():
        session = current_session(request)
        if session is not None:
            session.seen = time.monotonic()  # a page watching a run is not idle
        if manager.version != version:
            version = manager.version
            snap = console.live_of(run_id)
            if snap is None or snap["finished"]:
                yield "finished", "finished"
                return
            if snap["results_version"] != results_version or results is None:
                results_version = snap["results_version"]
                results = await run_in_threadpool(lambda: console.results_of(console.run_info(run_id)))
            for name in PANELS:
                html = panel_html(request, name, snap, results)
                if sent.get(name) != html:
                    sent[name] = html
                    yield name, html
        else:
            yield None
        await asyncio.sleep(POLL_S)


async def _control(request: Request, run_id: int, action: Callable[[Any], object]) -> Response:
    """Pause or abort the active run, if it is the one the page shows."""
    await checked_form(request)
    live = console_of(request).manager.active
    if live is not None and live.run_id == run_id:
        await run_in_threadpool(action, actor_of(request, live.actor.name))
    return see_other(f"/runs/{run_id}", request) if not is_htmx(request) else Response(status_code=204)


@router.post("/runs/{run_id}/pause")
async def pause(request: Request, run_id: int) -> Response:
    return await _control(request, run_id, console_of(request).manager.pause)


@router.post("/runs/{run_id}/abort")
async def abort(request: Request, run_id: int) -> Response:
    return await _control(request, run_id, console_of(request).manager.abort)


@router.post("/runs/{run_id}/resume")
async def resume(request: Request, run_id: int) -> Response:
    await checked_form(request)
    try:
        await run_in_threadpool(console_of(request).manager.resume, run_id, actor_of(request, None))
    except ConsoleBusy as busy:
        return see_other(f"/runs/{busy.run_id}", request)
    except (NpoError, OSError) as error:
        raise HTTPException(409, str(error)) from None
    return see_other(f"/runs/{run_id}", request)


@router.get("/runs")
def runs(request: Request, device: str = "", procedure: str = "", status: str = "") -> Response:
    console = console_of(request)
    with Store(console.db_path) as store:
        listed = store.list_runs(device or None, procedure or None, status or None)
        devices = sorted({r["device"] for r in store.list_runs()})
    listed.reverse()
    return console.page(
        request,
        "runs.html",
        runs=listed,
        devices=devices,
        procedures=[p.id for p in console.shipped()],
        filters={"device": device, "procedure": procedure, "status": status},
        statuses=RUN_STATUSES,
    )
