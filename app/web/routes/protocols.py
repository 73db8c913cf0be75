"""A run's protocol: GET shows it (its files of record, or a preview while not issued: `app.web.protocols`),
POST issues it."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from app.errors import NpoError
from app.storage.store import Store
from app.web import protocols
from app.web.console import actor_of, checked_form, console_of, lang_of, see_other

router = APIRouter()
MEDIA = {"html": "text/html; charset=utf-8", "pdf": "application/pdf", "html.p7s": "application/pkcs7-signature"}


@router.get("/runs/{run_id}/protocol.{fmt}")
def protocol(request: Request, run_id: int, fmt: str, download: int = 0) -> Response:
    if fmt not in MEDIA:
        raise HTTPException(404, "a protocol is html or pdf, its signature html.p7s")
    try:
        found = protocols.protocol_file(console_of(request).db_path, run_id, lang_of(request), fmt)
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
    console = console_of(request)
    await checked_form(request)

    def operator() -> str:
        with Store(console.db_path) as store:
            return str(store.show_run(run_id)["operator"])

    try:
        issued_by = actor_of(request, await run_in_threadpool(operator)).name
        await run_in_threadpool(protocols.issue, console.db_path, run_id, lang_of(request), console.signer, issued_by)
    except NpoError as error:
        raise HTTPException(409, str(error)) from None
    return see_other(f"/runs/{run_id}#protocol", request)
