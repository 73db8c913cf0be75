"""Protocols and history: rendering the full 72-position stage-3 protocol, and a calibration-history
query on a database of years of use (100,000 runs, 1,000,000 measurements).

The stage-3 run is a real one on the simulator with its simulated operator (tests/support/sim_campaign);
the large database is generated with plain SQL in one transaction, shaped like the real one (every
fifth run a stage-1 calibration with its 16 results, 50 devices, ten years), since only its size and
its indexes matter to the query.
"""

from __future__ import annotations

import datetime as dt
import io
import random
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from pypdf import PdfReader

from benchmarks.common import Figure

RUNS = 100_000
MEASUREMENTS_PER_RUN = 10
DEVICES = 50
STATION_TEXT = (
    "site: {name: Lab, latitude_deg: 55.75, drift_limits: {zero_v: 0.004, scale_relative: 0.01}}\ninstruments: {}\n"
)
UNITS = {
    ("accel_x", "scale"): "V/(m/s²)",
    ("accel_y", "scale"): "V/(m/s²)",
    ("dus_x", "scale"): "(°/h)/V",
    ("dus_y", "scale"): "(°/h)/V",
}


def at_most(key: str, value: float, maximum: float, unit: str, what: str, note: str = "") -> Figure:
    return Figure(key, value, unit, what, target=f"< {maximum:g} {unit}", met=value < maximum, note=note)


def best_of(call: Callable[[], object], repeats: int, clock: Callable[[], float] = time.process_time) -> float:
    """The shortest of ``repeats`` timings, in seconds: the figure least disturbed by the machine.

    By default the process's CPU time: what is timed here runs in this process, on one thread, and
    waits for nothing, so its CPU time is the time it takes on a machine to itself, and does not
    grow with the load of a shared one as the wall clock does (the 72-position PDF: 3.0 s of CPU,
    18 s on the wall clock under a load of 6 on 2 cores). Work done in another process (a server's
    query) is timed on the wall clock: its CPU time is not ours."""
    best = float("inf")
    for _ in range(repeats):
        start = clock()
        call()
        best = min(best, clock() - start)
    return best


def _render_figures(folder: Path) -> list[Figure]:
    from app.reports import registry
    from app.reports.protocol import build
    from app.reports.render import render_html, render_pdf
    from app.storage.store import Store
    from tests.support.sim_campaign import DEVICE, stage_run

    with Store(folder / "stage3.sqlite") as store:
        run_id = stage_run(
            store, folder, "stage3_kpa5", device=DEVICE, seed=3, calibration_override="a benchmark of the protocol"
        )
        record = registry.issue(store, [run_id], dt.date(2026, 1, 1))
        render_pdf(render_html(build(store, record), "ru"), record.issued, "warm-up")  # imports, font caches
        html_s = best_of(lambda: render_html(build(store, record), "ru"), 3)
        pdf_s = best_of(lambda: render_pdf(render_html(build(store, record), "ru"), record.issued, "x"), 2)
        pdf = render_pdf(render_html(build(store, record), "ru"), record.issued, "x")
        pages = len(PdfReader(io.BytesIO(pdf)).pages)
    return [
        Figure(
            "html_72_s",
            html_s,
            "s",
            "the 72-position stage-3 protocol from the database to HTML (plots included)",
            note="CPU time, best of 3",
        ),
        at_most(
            "pdf_72_s",
            pdf_s,
            3.0,
            "s",
            "the same protocol from the database to PDF, through its HTML",
            note=f"CPU time, best of 2 after a warm-up; WeasyPrint; {pages} pages",
        ),
    ]


def _generate(path: Path | str) -> float:
    """The large database (a SQLite file, or a server's URL: benchmarks/lab.py), in one transaction,
    each table's rows in one `insert_rows` (SQLite's executemany, the server's COPY: with a statement a
    row the server's took over 3 minutes); returns the seconds it took."""
    from app.storage.connection import insert_rows
    from app.storage.store import Store

    start = time.perf_counter()
    rng = random.Random(1)
    with Store(path) as store, store.write() as conn:
        conn.execute(
            "INSERT INTO sites (id, name, latitude_deg, height_m, gravity_model, g_ms2) "
            "VALUES (1, 'Lab', 55.75, 0, 'seed', 9.8156)"
        )
        conn.executemany(
            "INSERT INTO procedures (id, name, version, title, text, sha256) VALUES (?, ?, '1.0', ?, ?, ?)",
            [
                (i, name, name, f"id: {name}", f"{i:064x}")
                for i, name in enumerate(("stage1_calibration", "stage2_eps_n", "stage3_kpa5"), start=1)
            ],
        )
        conn.executemany(
            "INSERT INTO devices (id, serial) VALUES (?, ?)", [(i, f"SN-{i:04d}") for i in range(1, DEVICES + 1)]
        )
        begin = dt.datetime(2016, 1, 1, tzinfo=dt.UTC)
        span_s = 10 * 365 * 86400
        times = sorted(begin + dt.timedelta(seconds=rng.uniform(0, span_s)) for _ in range(RUNS))
        runs, steps, measurements, calibrations = [], [], [], []
        for run_id, started in enumerate(times, start=1):
            when = started.isoformat(timespec="milliseconds")
            procedure = 1 if run_id % 5 == 0 else rng.choice((2, 3))
            device = rng.randint(1, DEVICES)
            runs.append((run_id, procedure, device, when, when))
            steps.append((run_id, run_id, when))
            measurements.extend((run_id, f"m{k}", rng.gauss(0, 1)) for k in range(MEASUREMENTS_PER_RUN))
            if procedure == 1:
                for sensor in ("accel_x", "accel_y", "dus_x", "dus_y"):
                    for quantity in ("zero", "scale"):
                        nominal = 0.0 if quantity == "zero" else (0.5 if sensor.startswith("accel") else 10.0)
                        unit = UNITS.get((sensor, quantity), "V")
                        for phase in ("before", "after"):
                            spread = 0.01 if phase == "before" else 0.0005
                            value = nominal + rng.gauss(0, spread * (1 if quantity == "zero" else nominal))
                            calibrations.append(
                                (run_id, run_id, device, sensor, quantity, phase, value, unit, 0.0001, when)
                            )
        insert_rows(
            conn,
            "runs",
            ("id", "procedure_id", "device_id", "site_id", "operator", "station", "station_text", "latitude_deg")
            + ("g_ms2", "software_version", "started", "finished", "status"),
            [
                (run_id, procedure, device, 1, "Operator", "bench.yaml", STATION_TEXT, 55.75, 9.8156, "0.1.0")
                + (started, finished, "passed")
                for run_id, procedure, device, started, finished in runs
            ],
        )
        insert_rows(
            conn,
            "steps",
            ("id", "run_id", "path", "kind", "attempt", "state", "started"),
            [(step_id, run_id, "step", "measure", 1, "passed", when) for step_id, run_id, when in steps],
        )
        insert_rows(
            conn,
            "measurements",
            ("step_id", "name", "value", "unit"),
            [(step_id, name, value, "V") for step_id, name, value in measurements],
        )
        insert_rows(
            conn,
            "calibrations",
            ("run_id", "step_id", "device_id", "sensor", "quantity", "phase", "value", "unit", "uncertainty")
            + ("created",),
            calibrations,
        )
    with Store(path) as store:
        store.conn.execute("ANALYZE")
    return time.perf_counter() - start


def history_timings(path: Path | str) -> tuple[float, float, float, list[int], int]:
    """The large database generated at ``path``: (seconds to generate, to query one device's sensor and
    quantity, to query the device's whole history), the rows of runs, measurements and calibrations,
    and the calibrations the first query gives."""
    from app.storage.connection import is_server
    from app.storage.history import calibration_history
    from app.storage.store import Store

    generate_s = _generate(path)
    with Store(path) as store:
        counts = [
            store.conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
            for table in ("runs", "measurements", "calibrations")
        ]
        entries = calibration_history(store, device="SN-0007", sensor="dus_y", quantity="scale")
        clock = time.perf_counter if is_server(path) else time.process_time
        query_s = best_of(
            lambda: calibration_history(store, device="SN-0007", sensor="dus_y", quantity="scale"), 5, clock
        )
        device_s = best_of(lambda: calibration_history(store, device="SN-0007"), 3, clock)
    return generate_s, query_s, device_s, counts, len(entries)


def _history_figures(folder: Path) -> list[Figure]:
    generate_s, query_s, device_s, counts, entries = history_timings(folder / "years.sqlite")
    note = (
        f"CPU time, best of 5; {counts[0]:,} runs, {counts[1]:,} measurements, {counts[2]:,} calibration records, "
        f"generated in {generate_s:.1f} s"
    )
    return [
        at_most(
            "history_query_ms",
            query_s * 1000.0,
            50.0,
            "ms",
            f"one device's history of one sensor and quantity ({entries} calibrations, with the change "
            "and drift flags)",
            note=note,
        ),
        Figure(
            "history_device_ms",
            device_s * 1000.0,
            "ms",
            "one device's whole calibration history (all sensors and quantities)",
        ),
    ]


def run() -> list[Figure]:
    with tempfile.TemporaryDirectory() as folder:
        return _render_figures(Path(folder)) + _history_figures(Path(folder))


if __name__ == "__main__":
    for figure in run():
        print(figure.line())
