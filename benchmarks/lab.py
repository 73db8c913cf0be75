"""A laboratory's server (issue 16): forwarding a station's journal against a bare psycopg load of the
same rows, a run's writes on the server against SQLite, and the calibration-history query on a server
of years (the database of benchmarks/report.py: 10⁶ measurements).

A throwaway PostgreSQL cluster is started for it (the tests' own, `tests/support/postgres.py`). A
station journals a run of `STEPS` steps (each with measurements and readings) while the server cannot
be reached; its journal is then forwarded as a station forwards it (`BATCH` records to a server
transaction: the receipts looked up, the steps inserted together, each table's rows in one ``COPY``, the
receipts written), and the same rows are loaded bare (one transaction, ``executemany`` for the steps,
``COPY`` for measurements and readings). Both are timed in `ROUNDS` pairs, the order alternating,
each into a database of its own made before the rounds, and the figure is the median of the pairs'
ratios: the machine is shared, and a round can lose the processor to another process (the best of
each side apart, as before, compared moments of different load: 0.87 in one run, 0.70 and 0.77 in
two under a load of 8).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from contextlib import closing
from pathlib import Path

from benchmarks.common import Figure

STEPS = 300
MEASUREMENTS = 10
READINGS = 100
ROUNDS = 15


def _info() -> object:
    from app.storage.store import RunInfo

    return RunInfo(
        procedure_name="lab",
        procedure_version="1",
        procedure_title="Lab",
        procedure_text="lab",
        procedure_path="",
        device_serial="BENCH",
        device_type="НПО",
        operator="benchmark",
        station="",
        station_text="",
        site_name="Benchmark",
        latitude_deg=55.75,
        height_m=0.0,
        gravity_model="seed",
        g_ms2=9.8156,
        software_version="bench",
        lang="en",
        station_id="bench-1",
    )


def _record(step: int) -> object:
    from app.storage.store import Measurement, StepRecord

    return StepRecord(
        "passed",
        measurements=[
            Measurement(f"m{k}", 1.0 + step + k, unit="V", low=0.0, high=1e9, verdict="pass")
            for k in range(MEASUREMENTS)
        ],
        readings={"voltmeter_x": [1e-3 * k for k in range(READINGS)]},
    )


def _write_run(store: object) -> float:
    """A run of STEPS steps written through ``store``: seconds."""
    start = time.perf_counter()
    run_id = store.create_run(_info(), [])  # type: ignore[attr-defined]
    for step in range(STEPS):
        store.record_step(run_id, f"steps[{step}]", "measure", 1, "2026-01-01T00:00:00+00:00", _record(step), "BENCH")  # type: ignore[attr-defined]
    store.finish_run(run_id, "passed")  # type: ignore[attr-defined]
    return time.perf_counter() - start


def _bare(url: str) -> float:
    """The same rows loaded bare through psycopg: seconds."""
    import psycopg

    with psycopg.connect(url) as conn:
        start = time.perf_counter()
        procedure = conn.execute(
            "INSERT INTO procedures (name, version, title, text, sha256) VALUES ('lab', '1', 'Lab', 'lab', 'x') "
            "RETURNING id"
        ).fetchone()[0]
        device = conn.execute("INSERT INTO devices (serial) VALUES ('BENCH') RETURNING id").fetchone()[0]
        site = conn.execute(
            "INSERT INTO sites (name, latitude_deg, gravity_model, g_ms2) VALUES ('b', 55.75, 'seed', 9.8) RETURNING id"
        ).fetchone()[0]
        run_id = conn.execute(
            "INSERT INTO runs (procedure_id, device_id, site_id, operator, station, latitude_deg, g_ms2, "
            "software_version, started, status) VALUES (%s, %s, %s, 'bare', '', 55.75, 9.8156, 'bench', "
            "'2026-01-01', 'passed') RETURNING id",
            (procedure, device, site),
        ).fetchone()[0]
        first = conn.execute("SELECT COALESCE(MAX(id), 0) + 1 FROM steps").fetchone()[0]
        step_ids = list(range(first, first + STEPS))
        with conn.cursor() as cursor:
            cursor.executemany(
                "INSERT INTO steps (id, run_id, path, kind, attempt, state, started, finished) "
                "VALUES (%s, %s, %s, 'measure', 1, 'passed', '2026-01-01', '2026-01-01')",
                [(step_id, run_id, f"steps[{n}]") for n, step_id in enumerate(step_ids)],
            )
            with cursor.copy("COPY measurements (step_id, name, value, unit, low, high, verdict) FROM STDIN") as copy:
                for n, step_id in enumerate(step_ids):
                    for k in range(MEASUREMENTS):
                        copy.write_row((step_id, f"m{k}", 1.0 + n + k, "V", 0.0, 1e9, "pass"))
            with cursor.copy("COPY readings (step_id, channel, seq, value) FROM STDIN") as copy:
                for step_id in step_ids:
                    for k in range(READINGS):
                        copy.write_row((step_id, "voltmeter_x", k, 1e-3 * k))
        conn.commit()
        return time.perf_counter() - start


def run() -> list[Figure]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from support.postgres import Cluster

    from app.storage.connection import connect
    from app.storage.journal import BATCH, JournaledStore, forward
    from app.storage.store import Store

    cluster = Cluster()
    try:
        cluster.start()
        with tempfile.TemporaryDirectory() as folder:
            nowhere = f"postgresql://postgres@/npo?host={folder}/no-server&port=1"
            with JournaledStore(Path(folder) / "journal.sqlite", nowhere, "bench-1") as journaled:
                journal_s = _write_run(journaled)
            forwards: list[float] = []
            bares: list[float] = []
            records = 0

            # every round's database made before the rounds: a database made (and migrated) just before a
            # load left the server busy with it into the load, and the pairs' ratios spread over 0.5–1.1
            databases = iter([cluster.new_database() for _ in range(2 * ROUNDS)])

            def forwarded() -> float:
                nonlocal records
                with (
                    closing(connect(Path(folder) / "journal.sqlite")) as journal,
                    Store(next(databases)) as store,
                ):
                    journal.execute("UPDATE journal SET forwarded = NULL, server_id = NULL")  # all held again
                    start = time.perf_counter()
                    records = forward(journal, store)
                    return time.perf_counter() - start

            for round_number in range(ROUNDS):
                sides = [(forwards, forwarded), (bares, lambda: _bare(next(databases)))]
                for times, load in sides if round_number % 2 == 0 else sides[::-1]:  # no order bias
                    times.append(load())
            ratios = [bare / forward_s for forward_s, bare in zip(forwards, bares, strict=True)]
            forward_s, bare_s = statistics.median(forwards), statistics.median(bares)
            with Store(Path(folder) / "direct.sqlite") as sqlite_store:
                sqlite_s = _write_run(sqlite_store)
            with Store(cluster.new_database()) as server_store:
                server_s = _write_run(server_store)
        from benchmarks.report import history_timings

        generate_s, query_s, device_s, counts, entries = history_timings(cluster.new_database())
    finally:
        cluster.remove()
    history_note = (
        f"{counts[0]:,} runs, {counts[1]:,} measurements, {counts[2]:,} calibration records on the server, "
        f"generated in {generate_s:.1f} s; the device's whole history {1e3 * device_s:.1f} ms"
    )
    rows = STEPS * (1 + MEASUREMENTS + READINGS)
    ratio = statistics.median(ratios)
    return [
        Figure(
            "forward_vs_bare",
            ratio,
            "",
            "rows/s forwarding a station's journal to the server ÷ a bare psycopg load of the same rows "
            f"(executemany and COPY, one transaction), the median of {ROUNDS} pairs",
            target="≥ 0.8",
            met=ratio >= 0.8,
            note=f"{records} records, {rows:,} rows, {BATCH} records a transaction: {rows / forward_s:,.0f} rows/s "
            f"forwarded, {rows / bare_s:,.0f} bare (medians); the pairs' ratios {min(ratios):.3f}…{max(ratios):.3f}",
        ),
        Figure(
            "server_history_query_ms",
            1e3 * query_s,
            "ms",
            f"one device's history of one sensor and quantity on the server ({entries} calibrations, with the "
            "change and drift flags)",
            target="< 50 ms",
            met=1e3 * query_s < 50,
            note=history_note,
        ),
        Figure(
            "journal_step_ms",
            1e3 * journal_s / STEPS,
            "ms",
            f"a station's write of one step to its journal ({MEASUREMENTS} measurements, {READINGS} readings)",
        ),
        Figure(
            "server_step_ms",
            1e3 * server_s / STEPS,
            "ms",
            "the same step written straight to the server (PostgreSQL 15 on a Unix socket)",
            note=f"SQLite: {1e3 * sqlite_s / STEPS:.2f} ms a step; server ÷ SQLite {server_s / sqlite_s:.2f}",
        ),
    ]
