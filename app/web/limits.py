"""Limits on what a client sends: the size of a request's body and the length of each form field.

A body beyond ``MAX_BODY_BYTES`` (the console's forms are a few hundred bytes; no page uploads a
file) gets 413 before any route reads it; the body is read whole, within that cap, before the route
runs. A field longer than its limit is refused with a message naming it: a device's serial number,
an operator's or a user's name ``SHORT_CHARS``, a parameter's value what `app.procedures.parameters`
allows (a list of its longest), any other text (an answer, a password) ``TEXT_CHARS``.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from starlette.datastructures import FormData

from app.errors import NpoError
from app.procedures.parameters import MAX_TEXT_LENGTH
from app.web import i18n
from app.web.security import Receive, Scope, Send

MAX_BODY_BYTES = 64 * 1024
SHORT_CHARS = 64
TEXT_CHARS = 2000
SHORT_FIELDS = ("device", "operator", "serial", "name")

TOO_LARGE = (
    f"413: a request's body is at most {MAX_BODY_BYTES // 1024} KiB\n"
    f"413: тело запроса не больше {MAX_BODY_BYTES // 1024} КиБ\n"
).encode()


class FieldTooLong(NpoError):
    def __init__(self, name: str, limit: int, lang: str) -> None:
        super().__init__(i18n.text("limits.field", lang).format(field=name, limit=limit))
        self.field = name


def field_limit(name: str) -> int:
    if name.startswith("param."):
        return MAX_TEXT_LENGTH
    return SHORT_CHARS if name in SHORT_FIELDS else TEXT_CHARS


def check_fields(form: FormData, lang: str) -> None:
    """FieldTooLong naming the first field of ``form`` beyond its limit."""
    for name, value in form.multi_items():
        limit = field_limit(name)
        if not isinstance(value, str) or len(value) > limit:
            raise FieldTooLong(name, limit, lang)


class BodyLimitMiddleware:
    """413 for a body beyond ``max_bytes``, by its Content-Length or as it arrives."""

    def __init__(self, app: Callable[..., Awaitable[None]], max_bytes: int = MAX_BODY_BYTES) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope.get("method") in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        length = next((v for k, v in scope.get("headers", []) if k == b"content-length"), None)
        if length is not None and (not length.isdigit() or int(length) > self.max_bytes):
            await self._refuse(send)
            return
        messages: list[MutableMapping[str, Any]] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                messages.append(message)  # the client left: the route sees it as it would have
                break
            size += len(message.get("body", b""))
            if size > self.max_bytes:
                await self._refuse(send)
                return
            messages.append(message)
            if not message.get("more_body", False):
                break

        async def replay() -> MutableMapping[str, Any]:
            return messages.pop(0) if messages else await receive()

        await self.app(scope, replay, send)

    @staticmethod
    async def _refuse(send: Send) -> None:
        headers = [
            (b"content-type", b"text/plain; charset=utf-8"),
            (b"content-length", str(len(TOO_LARGE)).encode()),
            (b"connection", b"close"),
        ]
        await send({"type": "http.response.start", "status": 413, "headers": headers})
        await send({"type": "http.response.body", "body": TOO_LARGE})
