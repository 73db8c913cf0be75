"""`npo sim`: the simulated bench in the foreground, for runs from another process or terminal.

    npo sim --station-out sim-station.yaml --seed 1
    npo run stage3_kpa5 --station sim-station.yaml ...     (in another terminal)

Starts `drivers.sim.bench.SimulatedBench`, on the stepped clock unless ``--time-scale`` asks for the
wall clock (so one seed repeats its results), writes the station file that points at it, prints where
every instrument listens and runs until Ctrl-C or SIGTERM, then stops every server and exits 0. The
Modbus server (platform unit 1, SA1 unit 2, sim-control unit 9) listens on ``--port`` (default 5020)
and the voltmeters X and Y on the two ports after it; ``--port 0`` takes free ports. ``--rtu`` puts
the platform and SA1 on one Modbus RTU line on a pseudo-terminal instead (the station file names its
path); ``--voltmeters`` says how the station file reaches the voltmeters: ``lan`` (host and port),
``visa`` (a ``TCPIP::…::SOCKET`` resource), ``tcp`` (a ``socket://`` URL), ``pty`` (pseudo-terminals).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from app.errors import NpoError
from drivers.texts import DEFAULT_LANG

DEFAULT_PORT = 5020
# drivers.sim.bench's link names, repeated for the same reason as the defaults below
VOLTMETER_LINKS = ("lan", "visa", "tcp", "pty")
# drivers.sim.bench's defaults, repeated so that building the parser does not import the simulator
DEFAULT_TIME_SCALE = 1000.0
DEFAULT_REQUEST_STEP_S = 50.0
DEFAULT_LATITUDE_DEG = 55.75


def register(commands: argparse._SubParsersAction) -> None:
    sim = commands.add_parser(
        "sim",
        help="run the simulated bench and write a station file for it",
        description="Run the simulated bench until Ctrl-C; the station file it writes points the executive at it.",
    )
    sim.add_argument("--station-out", required=True, metavar="FILE", help="where to write the station file")
    sim.add_argument("--seed", type=int, default=1, help="the simulator's seed (default 1)")
    clock = sim.add_mutually_exclusive_group()
    clock.add_argument(
        "--step",
        type=float,
        metavar="S",
        help="the stepped clock (the default): simulated time stands still between requests and each request "
        "to the platform, SA1 or a voltmeter moves it on by S seconds, so one seed gives the same results "
        f"every time (default {DEFAULT_REQUEST_STEP_S:g})",
    )
    clock.add_argument(
        "--time-scale",
        type=float,
        metavar="X",
        help="the wall clock instead: simulated seconds per real second (the readings then depend on when the "
        f"requests come; {DEFAULT_TIME_SCALE:g} is the usual figure)",
    )
    sim.add_argument(
        "--latitude",
        type=float,
        default=DEFAULT_LATITUDE_DEG,
        metavar="DEG",
        help=f"the site's latitude in degrees (default {DEFAULT_LATITUDE_DEG:g})",
    )
    sim.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        metavar="P",
        help=f"the Modbus TCP port; the voltmeters take P+1 and P+2 (default {DEFAULT_PORT}; 0: free ports)",
    )
    sim.add_argument("--host", default="127.0.0.1", help="the address to listen on (default 127.0.0.1)")
    sim.add_argument(
        "--lang",
        choices=("ru", "en"),
        default=DEFAULT_LANG,
        help=f"the lang the station file gives the runs on it (default {DEFAULT_LANG})",
    )
    sim.add_argument(
        "--voltmeters",
        choices=VOLTMETER_LINKS,
        default="lan",
        help="the voltmeters' link: lan (host and port, default), visa (TCPIP::…::SOCKET), tcp (socket:// URL) "
        "or pty (pseudo-terminals, like serial cables)",
    )
    sim.add_argument(
        "--rtu",
        action="store_true",
        help="the platform and SA1 on Modbus RTU, one line on a pseudo-terminal (sim-control stays on TCP)",
    )
    sim.add_argument(
        "--trimmed", action="store_true", help="start with every trim knob at its target, as after stage 1"
    )
    sim.add_argument(
        "--until-stdin-closes",
        action="store_true",
        help="also stop when standard input closes: the program that started the simulator holds it open "
        "and the simulator ends with it, however it ends",
    )
    sim.set_defaults(handler=_sim)


def _check(args: argparse.Namespace) -> None:
    if args.time_scale is not None and not (math.isfinite(args.time_scale) and args.time_scale > 0):
        raise NpoError(f"--time-scale must be a positive number, not {args.time_scale:g}")
    if args.step is not None and not (math.isfinite(args.step) and args.step > 0):
        raise NpoError(f"--step must be a positive number of seconds, not {args.step:g}")
    if not (math.isfinite(args.latitude) and abs(args.latitude) < 90):
        raise NpoError(f"--latitude must be within ±90°, not {args.latitude:g}")
    if not 0 <= args.port <= 65533:
        raise NpoError(f"--port must be 0 … 65533 (the voltmeters take the two ports after it), not {args.port}")


def serve(
    args: argparse.Namespace,
    stop: threading.Event,
    out: TextIO | None = None,
    started: Callable[[Any], None] | None = None,
) -> int:
    """Run the bench until ``stop`` is set; ``started`` (for tests) gets the running bench."""
    from drivers.sim.bench import (
        SimulatedBench,  # the simulator is imported only when it runs
    )

    out = out if out is not None else sys.stdout
    _check(args)
    ports = (args.port + 1, args.port + 2) if args.port else (0, 0)
    step_s = None if args.time_scale is not None else args.step or DEFAULT_REQUEST_STEP_S
    bench = SimulatedBench(
        args.seed,
        time_scale=args.time_scale,
        request_step_s=step_s,
        latitude_deg=args.latitude,
        host=args.host,
        modbus_port=args.port,
        voltmeter_ports=ports,
        voltmeters=args.voltmeters,
        modbus="rtu" if args.rtu else "tcp",
        lang=args.lang,
        trimmed=args.trimmed,
    )
    try:
        bench.start()
    except (RuntimeError, OSError) as error:
        raise NpoError(f"cannot start the simulator: {error}") from None
    try:
        station = Path(args.station_out)
        try:
            bench.write_station(station)
        except OSError as error:
            raise NpoError(f"cannot write the station file {station}: {error.strerror or error}") from None
        print(
            f"simulator running: seed {bench.seed}, {bench.clock}, "
            f"latitude {args.latitude:g}°{', trimmed' if args.trimmed else ''}",
            file=out,
        )
        for name, where in bench.addresses().items():
            print(f"  {name:<12} {where}", file=out)
        print(f"station file: {station}", file=out)
        print("Ctrl-C to stop", file=out, flush=True)
        if started is not None:
            started(bench)
        while not stop.wait(0.5):
            pass
    finally:
        bench.stop()
    print("simulator stopped", file=out, flush=True)
    return 0


def _watch_stdin(stop: threading.Event) -> None:
    """Set ``stop`` when standard input reaches its end (its writer closed it or is gone)."""
    try:
        while sys.stdin.buffer.read(4096):
            pass
    finally:
        stop.set()


def _sim(args: argparse.Namespace) -> int:
    stop = threading.Event()

    def on_signal(signum: int, frame: object) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    if args.until_stdin_closes:
        threading.Thread(target=_watch_stdin, args=(stop,), name="stdin-watch", daemon=True).start()
    try:
        return serve(args, stop)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
