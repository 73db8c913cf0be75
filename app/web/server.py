"""The console's FastAPI application: `create_app(console)` mounts the static files (htmx served
from the package), the session middleware and the routers of `app.web.routes` over one
`app.web.console.Console`, under the guards of `app.web.headers`, `app.web.hosts`, `app.web.limits`
and `app.web.security`."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import HTMLResponse, Response
from fastapi.staticfiles import StaticFiles
from markupsafe import escape
from starlette.concurrency import run_in_threadpool

from app.web.console import Console, is_htmx
from app.web.headers import SecurityHeadersMiddleware
from app.web.hosts import HostMiddleware
from app.web.limits import BodyLimitMiddleware
from app.web.routes import accounts, history, protocols, questions, runs, start
from app.web.security import SessionMiddleware

STATIC = Path(str(resources.files("app.web") / "static"))
ROUTERS = (accounts, start, runs, questions, protocols, history)


def create_app(console: Console) -> FastAPI:
    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        await run_in_threadpool(console.manager.shutdown)

    app = FastAPI(title="NPO console", lifespan=lifespan, docs_url=None, redoc_url=None, openapi_url=None)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    # the last added runs first: headers on every response, then the Host, the body's size, the session
    app.add_middleware(
        SessionMiddleware,
        sessions=console.sessions,
        require_sign_in=console.require_sign_in,
        credential=console.manager.accounts.credential,
    )
    app.add_middleware(BodyLimitMiddleware)
    app.add_middleware(HostMiddleware, policy=console.hosts)
    app.add_middleware(SecurityHeadersMiddleware)
    app.state.console = console
    for module in ROUTERS:
        app.include_router(module.router)

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, error: HTTPException) -> Response:
        if is_htmx(request):
            return HTMLResponse(f'<p class="error">{escape(str(error.detail))}</p>', status_code=error.status_code)
        return console.page(request, "error.html", status=error.status_code, message=str(error.detail))

    return app
