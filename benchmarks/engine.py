"""The engine's per-step overhead, each step committed, beside OpenHTF's per-phase time, one run.

Both run 1,000 steps that do almost nothing else: ours a procedure of `compute` and `check` steps
(a loop of 500 rows, each with one of each) against a real SQLite file; OpenHTF 1.6 a test of
1,000 phases, each with one measurement and a limit. What is left is what each executive costs
per step. OpenHTF is a benchmark extra (`pip install -e '.[bench]'`, which `make bench` does).

Wall time, since OpenHTF's cost is mostly waiting (each phase runs in a thread of its own: about
0.5 ms of CPU in 1 ms a phase), and on a shared machine wall time follows its load: the two run
in `PAIRS` pairs, one after the other, the order alternating, and the figure is the median of the
pairs' ratios. A pair shares the machine's load of its second; the best of each side taken apart
(as before) compared moments of different load, and a burst during our three runs once gave 0.23.
"""

from __future__ import annotations

import logging
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.common import Figure

STEPS = 1000
PAIRS = 7
TARGET = 0.2


def _procedure_text(steps: int) -> str:
    rows = ", ".join(f"{{k: {k}}}" for k in range(steps // 2))
    return f"""schema: npo-procedure/1
id: engine_benchmark
version: "1"
title: Engine benchmark
instruments: []
steps:
  - id: rows
    kind: loop
    rows: [{rows}]
    steps:
      - id: error
        kind: compute
        function: angle_error
        inputs: {{computed_deg: $k, reference_deg: 0}}
        name: e
      - id: check
        kind: check
        value: $e.error_deg
        low: -1000
        high: 1000
        source: provisional
        unit: deg
"""


def engine_step_s(steps: int = STEPS) -> tuple[float, float]:
    """The engine's wall time and CPU time per step. The CPU time is the engine's own cost, which the
    machine's load hardly changes (the engine waits for nothing): it follows the engine's speed from run
    to run where the wall time follows the machine."""
    from app.procedures.loader import load
    from app.session import Bench, Session
    from app.station import parse_station
    from app.storage.store import Store
    from drivers.operator import ScriptedOperator

    station = parse_station("site: {name: Benchmark, latitude_deg: 55.75}\ninstruments: {}\n", "benchmark")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "engine_benchmark.yaml"
        path.write_text(_procedure_text(steps), encoding="utf-8")
        procedure = load(path)
        with Store(Path(folder) / "npo.sqlite") as store:
            session = Session(store, Bench(station, ScriptedOperator([]), "en"))
            run_id = session.start(procedure, "BENCH", "benchmark")
            start, start_cpu = time.perf_counter(), time.process_time()
            result = session.run(procedure, run_id)
            elapsed, elapsed_cpu = time.perf_counter() - start, time.process_time() - start_cpu
    if result.status != "passed":
        raise RuntimeError(f"the benchmark procedure ended {result.status}")
    return elapsed / steps, elapsed_cpu / steps


def openhtf_phase_s(phases: int = STEPS) -> float:
    import openhtf as htf
    from openhtf.util import console_output

    console_output.CLI_QUIET = True  # its banner ("test: openhtf_test  outcome: PASS") is not a figure
    logging.disable(logging.CRITICAL)
    try:

        @htf.measures(htf.Measurement("m").in_range(-1000, 1000))
        def phase(test: htf.TestApi) -> None:
            test.measurements.m = 5

        test = htf.Test(*[htf.PhaseOptions(name=f"phase_{i}")(phase) for i in range(phases)])
        start = time.perf_counter()
        test.execute(test_start=lambda: "BENCH")
        return (time.perf_counter() - start) / phases
    finally:
        logging.disable(logging.NOTSET)


def run() -> list[Figure]:
    try:
        import openhtf  # noqa: F401
    except ImportError:
        return [
            *_engine_figures([engine_step_s() for _ in range(PAIRS)]),
            Figure(
                "openhtf_phase_ms",
                float("nan"),
                "ms",
                "OpenHTF 1.6 time per phase",
                note="openhtf is not installed: pip install -e '.[bench]'",
            ),
        ]
    engines: list[tuple[float, float]] = []
    openhtfs: list[float] = []
    for pair in range(PAIRS):
        if pair % 2 == 0:  # no order bias
            engines.append(engine_step_s())
            openhtfs.append(openhtf_phase_s())
        else:
            openhtfs.append(openhtf_phase_s())
            engines.append(engine_step_s())
    ratios = [wall / o for (wall, _), o in zip(engines, openhtfs, strict=True)]
    ratio = statistics.median(ratios)
    return [
        *_engine_figures(engines),
        Figure(
            "openhtf_phase_ms",
            statistics.median(openhtfs) * 1e3,
            "ms",
            "OpenHTF 1.6 time per phase",
            note=f"{STEPS} phases, one measurement with a limit each; the median of {PAIRS} runs",
        ),
        Figure(
            "engine_vs_openhtf",
            ratio,
            "",
            f"engine per-step time ÷ OpenHTF per-phase time, the median of {PAIRS} pairs run one after the other",
            target=f"≤ {TARGET:g}",
            met=ratio <= TARGET,
            note=f"the pairs' ratios {min(ratios):.3f}…{max(ratios):.3f}",
        ),
    ]


def _engine_figures(runs: list[tuple[float, float]]) -> list[Figure]:
    return [
        Figure(
            "engine_step_ms",
            statistics.median(wall for wall, _ in runs) * 1e3,
            "ms",
            "engine time per step, each step committed",
            note=f"{STEPS} compute/check steps, SQLite WAL; the median of {len(runs)} runs",
        ),
        Figure(
            "engine_step_cpu_ms",
            statistics.median(cpu for _, cpu in runs) * 1e3,
            "ms",
            "the engine's CPU time per step, the same runs",
            note="0.068 ms for the tree of 2026-12-13, when the target was set, measured beside this one",
        ),
    ]
