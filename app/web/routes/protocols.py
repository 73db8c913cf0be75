"""A run's protocol: GET shows it (its files of record, or a preview while not issued: `app.web.protocols`),
POST issues it."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from app.errors import NpoError
from app.storage.store import Store
from app.web import protocols
from app.web.console import HeldLocally, actor_of, checked_form, console_of, lang_of, see_other

router = APIRouter()
MEDIA = {"html": "text/html; charset=utf-8", "pdf": "application/pdf", "html.p7s": "application/pkcs7-signature"}


@router.get("/runs/{run_id}/protocol.{fmt}")
def protocol(request: Request, run_id: int, fmt: str, download: int = 0) -> Response:
    return _protocol(request, run_id, fmt, download, lab=False)


@router.get("/lab/runs/{run_id}/protocol.{fmt}")
def lab_protocol(request: Request, run_id: int, fmt: str, download: int = 0) -> Response:
    return _protocol(request, run_id, fmt, download, lab=True)


def _protocol(request: Request, run_id: int, fmt: str, download: int, *, lab: bool) -> Response:
    if fmt not in MEDIA:
        raise HTTPException(404, "a protocol is html or pdf, its signature html.p7s")
    console = console_of(request)
    try:
        try:
            db, on_server = console.protocol_of(run_id, lang_of(request), lab=lab)
        except HeldLocally:
            assert console.lab.journal is not None
            found = protocols.provisional_file(console.lab.journal, run_id, lang_of(request), fmt)
        else:
            found = protocols.protocol_file(db, on_server, lang_of(request), fmt)
    except NpoError as error:
        raise HTTPException(409, str(error)) from None
    disposition = "inline" if fmt == "html" and not download else "attachment"
    return Response(
        found.data,
        media_type=MEDIA[fmt],
        headers={"Content-Disposition": f'{disposition}; filename="{found.file_name}"', "Cache-Control": "no-store"},
    )


@router.post("/runs/{run_id}/protocol/issue")
async def issue(request: Request, run_id: int) -> Response:
    return await _issue(request, run_id, lab=False)


@router.post("/lab/runs/{run_id}/protocol/issue")
async def lab_issue(request: Request, run_id: int) -> Response:
    return await _issue(request, run_id, lab=True)


async def _issue(request: Request, run_id: int, *, lab: bool) -> Response:
    """Issue on the server (the file) the protocol of a run it holds whole (`Console.protocol_of`)."""
    console = console_of(request)
    await checked_form(request)
    lang = lang_of(request)

    def operator() -> tuple[Path | str, int, str]:
        db, on_server = console.protocol_of(run_id, lang, lab=lab)
        with Store(db) as store:
            return db, on_server, str(store.show_run(on_server)["operator"])

    try:
        db, on_server, run_operator = await run_in_threadpool(operator)
        issued_by = actor_of(request, run_operator).name
        await run_in_threadpool(protocols.issue, db, on_server, lang, console.signer, issued_by)
    except NpoError as error:
        raise HTTPException(409, str(error)) from None
    return see_other(f"{'/lab/runs' if lab else '/runs'}/{run_id}#protocol", request)
