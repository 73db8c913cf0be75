"""The Host names the console answers to, against DNS rebinding.

A page on another site can rebind its own name to 127.0.0.1 and then talk to the console as a page
of the same origin: its requests carry its own name in Host (and in Origin). So the console answers
only requests whose Host is a name it is served under: ``127.0.0.1``, ``localhost`` and ``[::1]``
with its port, the address it is bound to when that is one address, and the names given with
``npo serve --allowed-host`` (with the port, or without one when the port is the scheme's default).
Any other Host gets 400 before any route runs; the CSRF check compares a POST's Origin against the
same names (`app.web.security.same_origin`).
"""

from __future__ import annotations

import ipaddress
from collections.abc import Awaitable, Callable, Iterable
from dataclasses import dataclass

from app.errors import NpoError
from app.web.security import Receive, Scope, Send

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
WILDCARDS = ("0.0.0.0", "::", "")
DEFAULT_PORTS = (80, 443)

REFUSED = (
    "400: this console does not answer to the name {host!r} (npo serve --allowed-host NAME adds one)\n"
    "400: пульт не отвечает на имя {host!r} (имя добавляет npo serve --allowed-host ИМЯ)\n"
)


def host_name(name: str) -> str:
    """A name or address as it appears in a Host header: lower case, an IPv6 address in brackets."""
    name = name.strip().lower().rstrip(".")
    if not name:
        raise NpoError("--allowed-host: an empty name")
    bare = name.strip("[]")
    try:
        if ipaddress.ip_address(bare).version == 6:
            return f"[{bare}]"
    except ValueError:
        if any(c in name for c in "/@ \\?#[]") or name.count(":") > 1:
            raise NpoError(f"--allowed-host {name!r}: a host name or address, with a port if need be") from None
    return name


@dataclass(frozen=True)
class HostPolicy:
    """The Host header values the console accepts (lower case, ``name:port`` or a bare name)."""

    accepted: frozenset[str]

    @classmethod
    def serving(cls, bound: str, port: int, allowed: Iterable[str] = ()) -> HostPolicy:
        """The names of a console bound to ``bound``:``port`` with ``npo serve --allowed-host``'s names."""
        names = [*LOOPBACK_NAMES, *allowed]
        if bound not in WILDCARDS:
            names.append(bound)
        accepted = set()
        for name in names:
            name = host_name(name)
            if name.rsplit(":", 1)[-1].isdigit() and not name.endswith("]"):
                accepted.add(name)  # given with its port
                continue
            accepted.add(f"{name}:{port}")
            if port in DEFAULT_PORTS:
                accepted.add(name)
        return cls(frozenset(accepted))

    def accepts(self, host: str) -> bool:
        return host.strip().lower() in self.accepted


class HostMiddleware:
    """400 for a request whose Host the console is not served under, before any route runs."""

    def __init__(self, app: Callable[..., Awaitable[None]], policy: HostPolicy) -> None:
        self.app, self.policy = app, policy

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        host = next((value.decode("latin-1") for name, value in scope.get("headers", []) if name == b"host"), "")
        if self.policy.accepts(host):
            await self.app(scope, receive, send)
            return
        body = REFUSED.format(host=host[:100]).encode("utf-8")
        headers = [(b"content-type", b"text/plain; charset=utf-8"), (b"content-length", str(len(body)).encode())]
        await send({"type": "http.response.start", "status": 400, "headers": headers})
        await send({"type": "http.response.body", "body": body})
