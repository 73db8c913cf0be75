"""Storing raw readings through the store against a bare `executemany` into the same table.

The store commits a step's readings with the step in one transaction; what it may add over the
bare insert is its own bookkeeping. Both write 200,000 readings into fresh files on the same disk,
in `ROUNDS` pairs, the order alternating; the figure is the median of the pairs' ratios (the best of
each side apart, store always first, once gave 1.03 and, under a load of 8, 0.75).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.common import Figure

READINGS = 200_000
ROUNDS = 5


def _through_store(folder: Path, values: list[float]) -> float:
    from app.storage.store import RunInfo, StepRecord, Store

    with Store(folder / "store.sqlite") as store:
        run_id = store.create_run(
            RunInfo(
                procedure_name="ingest",
                procedure_version="1",
                procedure_title="Ingest",
                procedure_text="ingest",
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
            ),
            [],
        )
        start = time.perf_counter()
        store.record_step(
            run_id,
            "measure",
            "measure",
            1,
            "2026-01-01T00:00:00+00:00",
            StepRecord("passed", readings={"voltmeter_x": values}),
            "BENCH",
        )
        return time.perf_counter() - start


def _bare(folder: Path, values: list[float]) -> float:
    from app.storage.connection import connect

    conn = connect(folder / "bare.sqlite")
    conn.execute("PRAGMA foreign_keys = OFF")  # no run or step rows to refer to: the bare insert alone
    try:
        start = time.perf_counter()
        conn.execute("BEGIN IMMEDIATE")
        conn.executemany(
            "INSERT INTO readings (step_id, channel, seq, value) VALUES (?, ?, ?, ?)",
            [(1, "voltmeter_x", seq, value) for seq, value in enumerate(values)],
        )
        conn.execute("COMMIT")
        return time.perf_counter() - start
    finally:
        conn.close()


def run() -> list[Figure]:
    values = [1.0 + 1e-6 * k for k in range(READINGS)]
    store_s, bare_s = [], []
    for round_number in range(ROUNDS):
        with tempfile.TemporaryDirectory() as folder:
            sides = [(store_s, _through_store), (bare_s, _bare)]
            for times, write in sides if round_number % 2 == 0 else sides[::-1]:  # no order bias
                times.append(write(Path(folder), values))
    ratios = [bare / store for bare, store in zip(bare_s, store_s, strict=True)]
    ratio = statistics.median(ratios)
    note = (
        f"{READINGS / statistics.median(store_s):,.0f} readings/s through the store, "
        f"{READINGS / statistics.median(bare_s):,.0f} bare (medians); the pairs' ratios {min(ratios):.3f}…{max(ratios):.3f}"
    )
    return [
        Figure(
            "ingest_vs_bare",
            ratio,
            "",
            f"raw readings/s through the store ÷ a bare executemany, the median of {ROUNDS} pairs",
            target="≥ 0.8",
            met=ratio >= 0.8,
            note=note,
        )
    ]
