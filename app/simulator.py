"""The simulator as the executive uses it: `npo sim` in a process of its own, and the simulated
operator that answers from its truth.

A process of its own, not threads beside the engine: the simulated instruments then answer with the
timing of real ones instead of waiting for the engine's share of the interpreter, which matters at a
time scale of 1000 (a millisecond of jitter is a second of simulated time), and the run uses both
cores. The run talks to it exactly as to a bench, through its station file.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from app.errors import NpoError
from app.station import Station
from drivers.texts import DEFAULT_LANG

START_TIMEOUT_S = 30.0


@contextlib.contextmanager
def simulator_process(
    *,
    seed: int = 1,
    trimmed: bool = False,
    lang: str = DEFAULT_LANG,
    folder: Path | None = None,
    time_scale: float | None = None,
    step_s: float | None = None,
) -> Iterator[Path]:
    """Start `npo sim`, yield the station file it wrote, stop it (SIGTERM, then kill) afterwards.

    The simulator is on its stepped clock (of ``step_s`` a request, else its default), so a seed repeats
    its results, unless ``time_scale`` puts it on the wall clock (`drivers.sim.bench`).

    The simulator also stops by itself when this process ends, however it ends (SIGKILL included): it
    watches its standard input, a pipe whose only writing end this process holds, and the system
    closes that end with the process (``npo sim --until-stdin-closes``). A pipe rather than
    ``prctl(PR_SET_PDEATHSIG)``: the death signal fires when the *thread* that started the child ends,
    and a console's runs live in threads; the pipe ends only with the process, needs no code between
    fork and exec (``preexec_fn`` is unsafe once threads run), and lets the simulator stop cleanly
    (its servers shut down) rather than be killed. Nothing else holds that end: it is not inherited
    by the programs this process starts, and the one pool of processes here (the accuracy study)
    spawns rather than forks.
    """
    with contextlib.ExitStack() as stack:
        where = folder or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        station_file = where / "simulator-station.yaml"
        station_file.unlink(missing_ok=True)
        command = [
            sys.executable,
            "-m",
            "app.cli.main",
            "sim",
            "--station-out",
            str(station_file),
            "--port",
            "0",
            "--seed",
            str(seed),
            "--lang",
            lang,
            "--until-stdin-closes",
        ]
        command += ["--trimmed"] if trimmed else []
        command += ["--time-scale", repr(time_scale)] if time_scale is not None else []
        command += ["--step", repr(step_s)] if step_s is not None else []
        log = stack.enter_context(tempfile.TemporaryFile(mode="w+"))
        # a session of its own: Ctrl-C at the terminal interrupts the run, whose teardown still needs
        # the simulator, not the simulator itself
        process = subprocess.Popen(
            command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.PIPE, start_new_session=True
        )
        try:
            deadline = time.monotonic() + START_TIMEOUT_S
            while not station_file.exists():
                if process.poll() is not None or time.monotonic() > deadline:
                    log.seek(0)
                    raise NpoError(f"the simulator did not start: {log.read().strip() or 'no output'}")
                time.sleep(0.05)
            yield station_file
        finally:
            assert process.stdin is not None
            process.stdin.close()
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def simulated_operator(station: Station, lang: str, **options: Any) -> Any:
    """A simulated operator bound to the simulator the station file points at."""
    from drivers.sim.sim_operator import SimulatedOperator

    control = next((c for c in station.instruments.values() if c.driver.startswith("sim_")), None)
    if control is None:
        raise NpoError(
            f"{station.source}: a simulated operator needs a simulator; this station has no "
            "sim_* instrument (start one with npo sim or use --sim)"
        )
    gyrocompass = station.instruments.get("gyrocompass")
    gyro = {
        k: v
        for k, v in (gyrocompass.options if gyrocompass else {}).items()
        if k in ("accuracy_arcsec", "accuracy_distribution")
    }
    return SimulatedOperator(
        host=control.options.get("host", "127.0.0.1"),
        port=control.options["port"],
        unit=control.options.get("unit", 9),
        lang=lang,
        **gyro,
        **options,
    )
