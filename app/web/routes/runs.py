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
from app.storage.store import RUN_STATUSES
from app.web.console import actor_of, checked_form, console_of, current_session, is_htmx, lang_of, see_other, session_of
from app.web.event_stream import event_stream
from app.web.pages import PANELS
from app.web.protocols import available, issued_designation
from app.web.runs import ConsoleBusy

POLL_S = 0.12
router = APIRouter()


@router.get("/runs/{run_id}")
def run_page(request: Request, run_id: int) -> Response:
    return _run_page(request, run_id, lab=False)


@router.get("/lab/runs/{run_id}")
def lab_run_page(request: Request, run_id: int) -> Response:
    """A run of the laboratory by the server's id; one of this station's is shown from its journal."""
    own = console_of(request).lab.own(run_id)
    if own is not None:
        return see_other(f"/runs/{own}")
    return _run_page(request, run_id, lab=True)


def _run_page(request: Request, run_id: int, *, lab: bool) -> Response:
    console = console_of(request)
    # the live state before the record: a run that finishes in between then shows its final status
    # from the record (written before the live state says finished), never a final card "running"
    snap = None if lab else console.live_of(run_id)
    try:
        info = console.run_info(run_id, lab=lab)
    except NpoError as error:
        raise HTTPException(404, str(error)) from None
    live = snap is not None and not snap["finished"]
    if live:
        session_of(request)  # the panels its event stream sends carry forms, with this session's token
    active = console.manager.active
    parent_live = active is not None and info["parent_run_id"] == active.run_id
    live = snap is not None and not snap["finished"]
    on_server = None if lab else console.lab.on_server(run_id)
    held_here = 0 if lab else console.lab.held_of([run_id, *info["child_runs"]])
    return console.page(
        request,
        "run.html",
        info=info,
        snap=snap,
        live=live,
        results=console.results_of(info, None if live else lang_of(request)),
        parent_live=parent_live,
        protocol=available(info),
        issued=_issued(console, run_id, lang_of(request), lab) if available(info) else None,
        resumable=not lab and info["status"] == "interrupted" and info["parent_run_id"] is None,
        base="/lab/runs" if lab else "/runs",
        on_server=on_server,
        held_here=held_here,
        provisional=console.lab.journaled and not lab and (held_here > 0 or on_server is None),
    )


def _issued(console: Any, run_id: int, lang: str, lab: bool) -> str | None:
    """The designation of the run's protocol issued in ``lang``; None while not issued, or the
    server does not hold the run yet."""
    try:
        db, on_server = console.protocol_of(run_id, lang, lab=lab)
    except NpoError:
        return None
    return issued_designation(db, on_server, lang)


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
def runs(request: Request, device: str = "", procedure: str = "", status: str = "", station: str = "") -> Response:
    """The laboratory's runs (a lab server's: every station's), newest first (`app.web.lab`)."""
    console = console_of(request)
    lab = console.lab
    listed, problem = lab.runs(
        device=device or None, procedure=procedure or None, status=status or None, station_id=station or None
    )
    devices = sorted({r["device"] for r in lab.runs()[0]})
    return console.page(
        request,
        "runs.html",
        runs=listed,
        devices=devices,
        stations=lab.stations(),
        procedures=[p.id for p in console.shipped()],
        filters={"device": device, "procedure": procedure, "status": status, "station": station},
        statuses=RUN_STATUSES,
        lab_problem=problem,
    )
