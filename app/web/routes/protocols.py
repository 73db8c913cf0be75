"""A run's protocol for the console, through `app.reports` (the same files `npo report` writes).

A campaign's protocol covers its stage runs; a stage run on its own has a protocol of its own. The
protocol is issued (numbered) the first time it is opened, and each file served is recorded with its
SHA-256 by `app.reports.write_protocols`, as `npo report` does, so `npo report --verify` accepts a
file downloaded here.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from app.errors import NpoError
from app.reports import write_protocols
from app.storage.store import Store
from app.web.console import console_of, session_of

FINISHED = ("passed", "failed", "aborted")
router = APIRouter()


def available(info: dict[str, Any]) -> bool:
    """A protocol can be made: the run is over."""
    return bool(info["status"] in FINISHED)


def render(db_path: Path | str, run_id: int, lang: str, fmt: str) -> tuple[bytes, str]:
    """The protocol's file (``fmt`` html or pdf) in ``lang`` and its file name, written by
    `app.reports.write_protocols` (a campaign stands for its stage runs)."""
    with Store(db_path) as store, tempfile.TemporaryDirectory(prefix="npo-protocol-") as folder:
        info = store.show_run(run_id)
        if not available(info):
            raise NpoError(f"run {run_id} is {info['status']}: its protocol is made when it has ended")
        (path,) = write_protocols(store, [run_id], folder, langs=(lang,), formats=(fmt,))
        return path.read_bytes(), path.name


@router.get("/runs/{run_id}/protocol.{fmt}")
def protocol(request: Request, run_id: int, fmt: str, download: int = 0) -> Response:
    if fmt not in ("html", "pdf"):
        raise HTTPException(404, "a protocol is html or pdf")
    try:
        data, file_name = render(console_of(request).db_path, run_id, session_of(request).lang, fmt)
    except NpoError as error:
        raise HTTPException(409, str(error)) from None
    media = "text/html; charset=utf-8" if fmt == "html" else "application/pdf"
    disposition = "attachment" if download or fmt == "pdf" else "inline"
    return Response(data, media_type=media, headers={"Content-Disposition": f'{disposition}; filename="{file_name}"'})
