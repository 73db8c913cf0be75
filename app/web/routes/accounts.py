"""The language of the pages and signing in and out (failed sign-ins slowed and locked by
`app.web.throttle`)."""

from __future__ import annotations

import asyncio
import math

from fastapi import APIRouter, Request
from fastapi.responses import RedirectResponse, Response
from starlette.concurrency import run_in_threadpool

from app.web import i18n
from app.web.console import checked_form, console_of, current_session, session_of
from app.web.security import safe_next

router = APIRouter()


@router.get("/lang/{code}")
def switch_language(request: Request, code: str, next: str = "/") -> Response:
    if code in i18n.LANGS:
        session_of(request).lang = code
    return RedirectResponse(safe_next(next), status_code=303)


@router.get("/login")
def login_page(request: Request, next: str = "/") -> Response:
    console = console_of(request)
    session = current_session(request)
    if session is not None and session.user is not None:
        return RedirectResponse(safe_next(next), status_code=303)
    return console.page(
        request,
        "login.html",
        next=safe_next(next),
        error=None,
        name="",
        no_accounts=not console.manager.accounts.users(),
    )


@router.post("/login")
async def login(request: Request) -> Response:
    console = console_of(request)
    form = await checked_form(request)
    name, password = str(form.get("name", "")), str(form.get("password", ""))
    target = safe_next(str(form.get("next", "/")))
    address = request.client.host if request.client else ""
    locked_s = console.throttle.retry_after_s(name, address)
    if locked_s is not None:
        minutes = math.ceil(locked_s / 60)
        page = console.page(
            request,
            "login.html",
            status=429,
            next=target,
            error="signin.locked",
            error_values={"minutes": minutes},
            name=name,
            no_accounts=False,
        )
        page.headers["Retry-After"] = str(locked_s)
        return page
    user = await run_in_threadpool(console.manager.accounts.verify, name, password)
    if user is None:
        await asyncio.sleep(console.throttle.failed(name, address))
        return console.page(
            request, "login.html", status=401, next=target, error="signin.bad", name=name, no_accounts=False
        )
    console.throttle.succeeded(name)
    old = session_of(request)
    console.sessions.drop(old.id)
    credential = await run_in_threadpool(console.manager.accounts.credential, user)
    request.state.web_session = console.sessions.new(old.lang, user, credential)
    return RedirectResponse(target, status_code=303)


@router.post("/logout")
async def logout(request: Request) -> Response:
    console = console_of(request)
    await checked_form(request)
    old = session_of(request)
    console.sessions.drop(old.id)
    request.state.web_session = None
    return RedirectResponse("/login" if console.require_sign_in else "/", status_code=303)
