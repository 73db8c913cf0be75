"""Browser sessions, sign-in and cross-site request forgery protection.

A session is a random id in an HttpOnly, SameSite=Lax cookie (Secure over HTTPS); the session itself
is kept in the server's memory with its own CSRF token. A session is made only when a page needs
one (it shows a form, whose token is then the session's, or the visitor signs in or picks a
language), and there are at most ``MAX_SESSIONS``: a new one pushes out the least recently seen
session nobody signed in to. A session ends after ``IDLE_S`` without a request, ``LIFETIME_S``
after it began whatever its use, and at once when its user is removed or their password changed
(the password hash it was signed in with is checked on every request: `npo users` works on the
database from another process). Every form carries the token in a hidden field (htmx requests may
send it as ``X-CSRF-Token``); a POST without the session's token, or from a page of another
origin, is refused with 403. When the console listens beyond the loopback address, every page but
the sign-in page needs a signed-in user; signing in gives a new session id.
"""

from __future__ import annotations

import hmac
import secrets
import threading
import time
from collections.abc import Awaitable, Callable, MutableMapping
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import quote, urlsplit

from markupsafe import escape
from starlette.concurrency import run_in_threadpool

COOKIE = "npo_session"
IDLE_S = 2 * 3600.0
LIFETIME_S = 12 * 3600.0
MAX_SESSIONS = 2000
LOOPBACK = ("127.0.0.1", "::1", "localhost")
OPEN_PATHS = ("/login", "/static/", "/lang/", "/favicon.ico")

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]
Credential = Callable[[str], "str | None"]
"""A user's credential stamp as stored now (None: no such user); a session keeps the one it began with."""


def needs_sign_in(host: str) -> bool:
    """Sign-in is required unless the console listens on the loopback address only."""
    return host not in LOOPBACK


@dataclass
class WebSession:
    id: str
    csrf: str
    lang: str
    user: str | None = None
    credential: str | None = None
    """The user's credential stamp when they signed in."""
    created: float = field(default_factory=time.monotonic)
    seen: float = field(default_factory=time.monotonic)

    def expired(self, now: float) -> bool:
        return now - self.seen > IDLE_S or now - self.created > LIFETIME_S


class SessionsFull(Exception):
    """Every session is a signed-in user's: no room for a new one."""


class Sessions:
    def __init__(self, default_lang: str, max_sessions: int = MAX_SESSIONS) -> None:
        self.default_lang = default_lang
        self.max_sessions = max_sessions
        self._sessions: dict[str, WebSession] = {}
        self._lock = threading.Lock()

    def new(self, lang: str | None = None, user: str | None = None, credential: str | None = None) -> WebSession:
        """A new session; SessionsFull when all ``max_sessions`` are signed-in users' (the cap holds
        against a client that asks for sessions in a loop: theirs are the ones pushed out)."""
        session = WebSession(
            secrets.token_urlsafe(32), secrets.token_urlsafe(32), lang or self.default_lang, user, credential
        )
        with self._lock:
            self._expire()
            if len(self._sessions) >= self.max_sessions:
                anonymous = [s for s in self._sessions.values() if s.user is None]
                if not anonymous:
                    raise SessionsFull
                del self._sessions[min(anonymous, key=lambda s: s.seen).id]
            self._sessions[session.id] = session
        return session

    def get(self, session_id: str | None) -> WebSession | None:
        if not session_id:
            return None
        with self._lock:
            session = self._sessions.get(session_id)
            now = time.monotonic()
            if session is None or session.expired(now):
                self._sessions.pop(session_id, None)
                return None
            session.seen = now
            return session

    def drop(self, session_id: str) -> None:
        with self._lock:
            self._sessions.pop(session_id, None)

    def __len__(self) -> int:
        with self._lock:
            return len(self._sessions)

    def _expire(self) -> None:
        now = time.monotonic()
        for key in [k for k, s in self._sessions.items() if s.expired(now)]:
            del self._sessions[key]


def cookie_header(session: WebSession, secure: bool) -> tuple[bytes, bytes]:
    flags = "; Secure" if secure else ""
    return (b"set-cookie", f"{COOKIE}={session.id}; Path=/; HttpOnly; SameSite=Lax{flags}".encode("latin-1"))


def _cookie(scope: Scope) -> str | None:
    for name, value in scope.get("headers", []):
        if name == b"cookie":
            jar: SimpleCookie = SimpleCookie()
            try:
                jar.load(value.decode("latin-1"))
            except Exception:
                return None
            if COOKIE in jar:
                return jar[COOKIE].value
    return None


class SessionMiddleware:
    """Attaches ``scope["state"]["web_session"]`` (None until a page makes one), setting the cookie
    when the request made a new session; ends a session whose user's credential changed; with
    ``require_sign_in``, sends a browser without a signed-in session to the sign-in page."""

    def __init__(
        self, app: Callable[..., Awaitable[None]], sessions: Sessions, require_sign_in: bool, credential: Credential
    ) -> None:
        self.app, self.sessions, self.require_sign_in, self.credential = app, sessions, require_sign_in, credential

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        session = self.sessions.get(_cookie(scope))
        if session is not None and session.user is not None:
            if await run_in_threadpool(self.credential, session.user) != session.credential:
                self.sessions.drop(session.id)
                session = None
        scope.setdefault("state", {})["web_session"] = session
        path = scope.get("path", "/")
        if self.require_sign_in and (session is None or session.user is None) and not path.startswith(OPEN_PATHS):
            await self._to_sign_in(scope, send)
            return
        secure = scope.get("scheme") == "https"

        async def send_with_cookie(message: MutableMapping[str, Any]) -> None:
            if message["type"] == "http.response.start":
                current = scope["state"]["web_session"]  # made by the page, or replaced by a sign-in
                if current is not None and current is not session:
                    message["headers"] = list(message.get("headers", [])) + [cookie_header(current, secure)]
            await send(message)

        await self.app(scope, receive, send_with_cookie)

    async def _to_sign_in(self, scope: Scope, send: Send) -> None:
        path = scope.get("path", "/")
        query = scope.get("query_string", b"").decode("latin-1")
        target = path + (f"?{query}" if query else "")
        headers = [(b"location", f"/login?next={quote(target, safe='')}".encode("latin-1")), (b"content-length", b"0")]
        if any(name == b"hx-request" for name, _ in scope.get("headers", [])):
            headers.append((b"hx-redirect", f"/login?next={quote(target, safe='')}".encode("latin-1")))
        status = 303 if scope.get("method") in ("GET", "HEAD") else 401
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": b""})


class LazyToken:
    """The CSRF token as a page's template writes it: rendering it makes the session if there is none,
    so only a page with a form makes one."""

    def __init__(self, make: Callable[[], str]) -> None:
        self._make = make

    def __str__(self) -> str:
        return self._make()

    def __html__(self) -> str:
        return str(escape(self._make()))


def token_ok(session: WebSession | None, token: str | None) -> bool:
    return session is not None and bool(token) and hmac.compare_digest(str(token), session.csrf)


def same_origin(headers: Any, scheme: str, allowed_hosts: Callable[[str], bool]) -> bool:
    """A request's Origin (or Referer) is one of this console's own, or not given (an old client).

    The Origin's host must be one the console is served under (`app.web.hosts`), not merely equal to
    the Host header: a page that rebinds its name to this machine controls both."""
    origin = headers.get("origin")
    if origin is None:
        referer = headers.get("referer")
        if referer is None:
            return True
        parts = urlsplit(referer)
        origin = f"{parts.scheme}://{parts.netloc}"
    parts = urlsplit(origin)
    return parts.scheme == scheme and not parts.path and allowed_hosts(parts.netloc)


def safe_next(target: str | None) -> str:
    """Only a path of this console, never another site (an open redirect)."""
    if not target or not target.startswith("/") or target.startswith("//") or "\\" in target:
        return "/"
    return target
