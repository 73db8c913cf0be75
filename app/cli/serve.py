"""`npo serve`: the operator console in the browser, running the same engine as `npo run`.

    npo serve --sim                      # the simulator, the browser answers: http://127.0.0.1:8000/
    npo serve --station bench.yaml --db results.sqlite
    npo serve --station bench.yaml --host 0.0.0.0 --port 8443 --allowed-host bench.lab.local \
              --certfile bench.crt --keyfile bench.key    # HTTPS; operators sign in (npo users add)

`--sim` starts the simulator in a process of its own (`npo sim`, as `npo run --sim` does) for the
server's lifetime; `--operator-sim` works with it and with a station file `npo sim` wrote.

The run lives in the server: closing the browser does not stop it, and a reload or a second tab
shows the same run. On 127.0.0.1 (the default) nobody signs in; on any other address every page
needs an account. The console answers only to the names it is served under (127.0.0.1, localhost,
[::1], the address it is bound to, and each --allowed-host); with --certfile and --keyfile it serves
HTTPS (docs/console.md, Security). Ctrl-C or SIGTERM stops the server (SIGTERM: exit status 143); an
active run is torn down (platform stopped, SA1 to «a»), its current step recorded as interrupted, and
left interrupted, to be resumed from the list of runs.
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import ssl
import sys
import threading
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from app.cli.arguments import (
    LANG_HELP,
    add_db,
    add_journal,
    add_station_id,
    database_to_write,
    journal_of,
    run_language,
)
from app.errors import NpoError
from app.station import load_station, named
from app.storage.connection import is_server, shown
from app.storage.journal import lab_station_id

if TYPE_CHECKING:
    import uvicorn

    from app.web.console import Console

DEFAULT_PORT = 8000


def register(commands: argparse._SubParsersAction) -> None:
    serve = commands.add_parser(
        "serve",
        help="the operator console in the browser",
        description="Serve the operator console: start, follow and answer runs, "
        "their results and protocols, the history, in a browser.",
    )
    where = serve.add_mutually_exclusive_group(required=True)
    where.add_argument("--station", metavar="FILE", help="the station file of the bench")
    where.add_argument("--sim", action="store_true", help="run against the simulator, started for the server")
    serve.add_argument(
        "--operator-sim",
        action="store_true",
        help="on a simulator: a simulated operator answers every question (the browser watches)",
    )
    add_db(serve, writes=True)
    add_station_id(serve)
    add_journal(serve)
    serve.add_argument(
        "--host", default="127.0.0.1", help="the address to listen on (default 127.0.0.1; any other needs sign-in)"
    )
    serve.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        metavar="P",
        help=f"the port (default {DEFAULT_PORT}; 0: a free port, printed)",
    )
    serve.add_argument(
        "--lang", choices=("ru", "en"), help=f"the console's language, each page may switch it; {LANG_HELP}"
    )
    serve.add_argument("--require-sign-in", action="store_true", help="sign-in also on 127.0.0.1 (default: off there)")
    serve.add_argument("--seed", type=int, default=1, help="with --sim: the simulator's seed (default 1)")
    serve.add_argument(
        "--allowed-host",
        action="append",
        default=[],
        metavar="NAME",
        help="a host name or address the operators type in the browser, beside 127.0.0.1, localhost, [::1] "
        "and the --host address (repeatable; NAME:PORT for a port other than the console's)",
    )
    serve.add_argument("--certfile", metavar="FILE", help="serve HTTPS: the server's certificate (PEM, with its chain)")
    serve.add_argument("--keyfile", metavar="FILE", help="serve HTTPS: the certificate's private key (PEM)")
    serve.set_defaults(handler=_serve)


def listening_socket(host: str, port: int) -> socket.socket:
    """A socket bound to ``host``:``port`` (0: a free port), ready for the server."""
    if not 0 <= port <= 65535:
        raise NpoError(f"--port must be 0 … 65535, not {port}")
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(family, kind, proto)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
    except OSError as error:
        raise NpoError(f"cannot listen on {host}:{port}: {error.strerror or error}") from None
    sock.listen(64)
    sock.set_inheritable(True)
    return sock


def tls_files(certfile: str | None, keyfile: str | None) -> tuple[str, str] | None:
    """The certificate and key `--certfile` and `--keyfile` give, checked to make a TLS server; None: plain HTTP."""
    if certfile is None and keyfile is None:
        return None
    if certfile is None or keyfile is None:
        raise NpoError("HTTPS needs both --certfile and --keyfile")
    try:
        ssl.create_default_context(ssl.Purpose.CLIENT_AUTH).load_cert_chain(certfile, keyfile)
    except (OSError, ssl.SSLError) as error:
        raise NpoError(f"--certfile {certfile} --keyfile {keyfile}: cannot serve TLS with them ({error})") from None
    return certfile, keyfile


def server_config(app: Any, tls: tuple[str, str] | None) -> uvicorn.Config:
    """uvicorn's configuration of the console (the tests serve it the same way)."""
    import uvicorn

    certfile, keyfile = tls if tls else (None, None)
    return uvicorn.Config(
        app,
        log_level="warning",
        timeout_graceful_shutdown=2,
        lifespan="on",
        access_log=False,
        ssl_certfile=certfile,
        ssl_keyfile=keyfile,
    )


def console_server(console: Console, tls: tuple[str, str] | None) -> uvicorn.Server:
    """uvicorn serving the console; on shutdown the console's event streams end first, so uvicorn
    does not wait for them and then cancel them with a traceback in the log."""
    import uvicorn

    from app.web.server import create_app

    class ConsoleServer(uvicorn.Server):
        def handle_exit(self, sig: int, frame: FrameType | None) -> None:
            """The run stops at the signal, not once the pages' connections have closed (up to
            ``timeout_graceful_shutdown`` later): in a thread of its own, as a signal handler must
            not wait for the locks the run's pages hold."""
            threading.Thread(target=console.manager.stop_run, name="stop-run").start()
            super().handle_exit(sig, frame)

        async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
            console.closing.set()
            await super().shutdown(sockets)

    return ConsoleServer(server_config(create_app(console), tls))


def _serve(args: argparse.Namespace) -> int:
    from app.reports.signing import configured_signer
    from app.web import i18n
    from app.web.console import Console
    from app.web.hosts import WILDCARDS, HostPolicy, host_name
    from app.web.security import needs_sign_in

    db = database_to_write(args.db)
    tls = tls_files(args.certfile, args.keyfile)
    for name in args.allowed_host:
        host_name(name)
    with contextlib.ExitStack() as stack:
        if args.sim:
            from app.simulator import simulator_process

            station_file = stack.enter_context(simulator_process(seed=args.seed, lang=run_language(args.lang)))
        else:
            station_file = Path(args.station)
        station = named(load_station(station_file), args.station_id)
        journal = journal_of(args, args.station or "", lab_station_id(station.station_id)) if is_server(db) else None
        signer = configured_signer(station.signing)
        sock = listening_socket(args.host, args.port)
        stack.callback(sock.close)
        host, port = sock.getsockname()[:2]
        lang = run_language(args.lang, station.site.lang)
        console = Console(
            db,
            station,
            require_sign_in=args.require_sign_in or needs_sign_in(args.host),
            operator_sim=args.operator_sim,
            lang=lang,
            hosts=HostPolicy.serving(args.host, port, args.allowed_host),
            signer=signer,
            journal=journal,
        )
        server = console_server(console, tls)
        address = f"[{host}]" if ":" in host else host
        sign_in = "operators sign in" if console.require_sign_in else "no sign-in (loopback)"
        print(
            f"npo serve: the console is at {'https' if tls else 'http'}://{address}:{port}/ ({sign_in}; results in {shown(db)}{f' through {journal}' if journal else ''}; "
            f"{'simulator' if args.sim else station.source}); Ctrl-C stops it",
            flush=True,
        )
        if needs_sign_in(args.host) and tls is None:
            print(i18n.text("serve.cleartext", lang), file=sys.stderr, flush=True)
        if args.host in WILDCARDS and not args.allowed_host:
            names = ", ".join(sorted(console.hosts.accepted))
            print(i18n.text("serve.names", lang).format(names=names), file=sys.stderr, flush=True)
        try:
            server.run(sockets=[sock])
        except KeyboardInterrupt:  # uvicorn re-raises the Ctrl-C it shut down on: a normal stop
            pass
        finally:  # a SIGTERM it shut down on comes back as `Stopped`: exit status 143, the simulator stopped
            print("npo serve: stopped", file=sys.stderr, flush=True)
    return 0
