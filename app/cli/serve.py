"""`npo serve`: the operator console in the browser, running the same engine as `npo run`.

    npo serve --sim                      # the simulator, the browser answers: http://127.0.0.1:8000/
    npo serve --station bench.yaml --db results.sqlite
    npo serve --station bench.yaml --host 0.0.0.0 --port 8080    # operators sign in (npo users add)

`--sim` starts the simulator in a process of its own (`npo sim`, as `npo run --sim` does) for the
server's lifetime; `--operator-sim` works with it and with a station file `npo sim` wrote.

The run lives in the server: closing the browser does not stop it, and a reload or a second tab
shows the same run. On 127.0.0.1 (the default) nobody signs in; on any other address every page
needs an account. Ctrl-C stops the server; an active run is torn down (platform stopped, SA1 to
«a») and left interrupted, to be resumed from the list of runs.
"""

from __future__ import annotations

import argparse
import contextlib
import socket
import sys
from pathlib import Path

from app.cli.arguments import add_db, add_station_id
from app.errors import NpoError
from app.station import load_station, named
from app.storage.connection import database_location, shown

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
    add_db(serve)
    add_station_id(serve)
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
    serve.add_argument("--lang", choices=("ru", "en"), help="the console's language (default: the station's)")
    serve.add_argument("--require-sign-in", action="store_true", help="sign-in also on 127.0.0.1")
    serve.add_argument("--seed", type=int, default=1, help="with --sim: the simulator's seed (default 1)")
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


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from app.web.console import Console
    from app.web.security import needs_sign_in
    from app.web.server import create_app

    db = database_location(args.db)
    with contextlib.ExitStack() as stack:
        if args.sim:
            from app.simulator import simulator_process

            station_file = stack.enter_context(simulator_process(seed=args.seed, lang=args.lang or "ru"))
        else:
            station_file = Path(args.station)
        station = named(load_station(station_file), args.station_id)
        sock = listening_socket(args.host, args.port)
        stack.callback(sock.close)
        host, port = sock.getsockname()[:2]
        console = Console(
            db,
            station,
            require_sign_in=args.require_sign_in or needs_sign_in(args.host),
            operator_sim=args.operator_sim,
            lang=args.lang or station.site.lang,
        )
        app = create_app(console)
        config = uvicorn.Config(app, log_level="warning", timeout_graceful_shutdown=2, lifespan="on", access_log=False)
        address = f"[{host}]" if ":" in host else host
        sign_in = "operators sign in" if console.require_sign_in else "no sign-in (loopback)"
        print(
            f"npo serve: the console is at http://{address}:{port}/ ({sign_in}; results in {shown(db)}; "
            f"{'simulator' if args.sim else station.source}); Ctrl-C stops it",
            flush=True,
        )
        try:
            uvicorn.Server(config).run(sockets=[sock])
        except KeyboardInterrupt:  # uvicorn re-raises the Ctrl-C it shut down on: a normal stop
            pass
        print("npo serve: stopped", file=sys.stderr, flush=True)
    return 0
