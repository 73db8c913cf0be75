"""The console served as `npo serve` serves it (uvicorn, `app.cli.serve.server_config`) in a thread of
the test, on a free port of a real socket, with what it logs collected: for the tests that need to
set up the console's parts themselves (a throttle's limits, a signer, a results database)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from support.engine_support import NO_INSTRUMENTS

from app.cli.serve import console_server, listening_socket
from app.station import parse_station
from app.web.console import Console
from app.web.hosts import HostPolicy
from app.web.security import needs_sign_in

PROCEDURES = Path(__file__).parent / "procedures"


class Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@dataclass
class Live:
    url: str
    port: int
    console: Console
    log: Collect = field(repr=False)

    def logged(self) -> str:
        formatter = logging.Formatter("%(name)s %(levelname)s %(message)s")
        return "\n".join(formatter.format(record) for record in self.log.records)


def test_console(db: Path, hosts: HostPolicy, sign_in: bool, **options: Any) -> Console:
    options.setdefault("procedures_dir", PROCEDURES)
    return Console(
        db,
        parse_station(NO_INSTRUMENTS, "test-station.yaml"),
        require_sign_in=sign_in,
        lang="en",
        hosts=hosts,
        **options,
    )


@contextmanager
def serving(
    db: Path,
    bind: str = "127.0.0.1",
    allowed: tuple[str, ...] = (),
    tls: tuple[str, str] | None = None,
    make: Callable[..., Console] = test_console,
    **options: Any,
) -> Iterator[Live]:
    sock = listening_socket(bind, 0)
    port = sock.getsockname()[1]
    console = make(db, HostPolicy.serving(bind, port, allowed), needs_sign_in(bind), **options)
    collect = Collect()
    watched = [logging.getLogger(), logging.getLogger("uvicorn"), logging.getLogger("uvicorn.error")]
    server = console_server(console, tls)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.02)
    for logger in watched:  # after uvicorn configured its logging
        logger.addHandler(collect)
    try:
        yield Live(f"{'https' if tls else 'http'}://127.0.0.1:{port}", port, console, collect)
    finally:
        for logger in watched:
            logger.removeHandler(collect)
        server.should_exit = True
        thread.join(20)
        sock.close()
