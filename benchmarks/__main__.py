"""``python -m benchmarks [MODULE ...]``: run the benchmark modules, print their figures, and write
benchmarks/results.json and benchmarks/RESULTS.md.

Every module of `MODULES` runs unless some are named (``python -m benchmarks links``). A partial run
replaces the figures of the modules it ran and keeps the others' from the previous results, each
with the machine and date it was measured on. A module that fails is reported and the others still
run; the exit status is then 1.

To add a benchmark: write ``benchmarks/<name>.py`` with ``run() -> list[Figure]`` (see
`benchmarks.common`) and add ``<name>`` to `MODULES`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from benchmarks.common import Figure, format_value, machine_info, machine_text

MODULES: tuple[str, ...] = (
    "links",  # instrument links: the SCPI voltmeter against its baud rate, the Modbus driver against bare pymodbus
    "engine",  # the step engine's per-step overhead against OpenHTF's per phase
    "report",  # rendering the 72-position protocol; a calibration-history query on years of data
    "ingest",  # raw readings through the store against a bare executemany
    "estimators",  # the εN estimators' efficiency against their limits, on the simulator
    "triggered",  # angle-triggered sampling through the transports: efficiency, rotation time to 10″ and 3″
    "demo",  # the whole demo campaign
    "lab",  # a lab's server: forwarding a journal against a bare psycopg load; a step's write, server vs SQLite
)
"""The benchmark modules, in the order they run."""

HERE = Path(__file__).resolve().parent
RESULTS_JSON = HERE / "results.json"
RESULTS_MD = HERE / "RESULTS.md"
NOTES_MD = HERE / "NOTES.md"
"""Written by hand: how each benchmark is measured and why, which RESULTS.md ends with."""


def run_module(name: str) -> tuple[list[Figure], float, str | None]:
    """The module's figures, how long it took, and the failure (None if it ran)."""
    start = time.perf_counter()
    try:
        module = importlib.import_module(f"benchmarks.{name}")
        figures = list(module.run())
    except Exception:
        return [], time.perf_counter() - start, traceback.format_exc()
    for figure in figures:
        if not isinstance(figure, Figure):
            return [], time.perf_counter() - start, f"run() returned {figure!r}, not a Figure"
    return figures, time.perf_counter() - start, None


def load_previous(path: Path) -> dict[str, Any]:
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return previous if isinstance(previous, dict) else {}


def merge(
    previous: dict[str, Any], ran: dict[str, tuple[list[Figure], float]], machine: dict[str, Any]
) -> dict[str, Any]:
    """results.json: this run's modules replace theirs; the other modules' figures are kept."""
    kept = set(MODULES) - set(ran)  # a module no longer listed loses its figures
    details = {key: value for key, value in previous.get("details", {}).items() if value.get("module") in kept}
    runs = {name: value for name, value in previous.get("runs", {}).items() if name in kept}
    for name, (figures, duration_s) in ran.items():
        runs[name] = {"duration_s": round(duration_s, 2), "machine": machine}
        for figure in figures:
            details[figure.key] = {**figure.as_dict(), "module": name}
    order = {name: i for i, name in enumerate(MODULES)}
    keys = sorted(details, key=lambda k: order.get(details[k]["module"], len(order)))
    return {
        "figures": {key: details[key]["value"] for key in keys},
        "details": {key: details[key] for key in keys},
        "runs": dict(sorted(runs.items(), key=lambda item: order.get(item[0], len(order)))),
        "machine": machine,
    }


def markdown(results: dict[str, Any]) -> str:
    """RESULTS.md: one table; the machine above it, or per row when the modules ran on different ones."""
    runs = results["runs"]
    machines = {name: machine_text(run["machine"]) for name, run in runs.items()}
    per_row = len(set(machines.values())) > 1
    lines = [
        "# Benchmark results",
        "",
        (
            "Written by `make bench` (`python -m benchmarks`; see benchmarks/__main__.py). The ratios compare a "
            "driver with its own reference on the same machine and run, so they travel between machines better "
            "than the absolute rates."
        ),
        "",
    ]
    if not per_row and machines:
        lines += [f"Machine: {next(iter(machines.values()))}.", ""]
    lines.append("| key | value | unit | what | target |" + (" machine |" if per_row else ""))
    lines.append("|---|---:|---|---|---|" + ("---|" if per_row else ""))
    for key, d in results["details"].items():
        target = d["target"] or ""
        if target and d["met"] is not None:
            target += " ✓" if d["met"] else " ✗"
        what = (d["what"] + (f" ({d['note']})" if d["note"] else "")).replace("|", "/")
        row = f"| `{key}` | {format_value(d['value'])} | {d['unit']} | {what} | {target} |"
        lines.append(row + (f" {machines[d['module']]} |" if per_row else ""))
    if NOTES_MD.exists():
        lines += ["", NOTES_MD.read_text(encoding="utf-8").rstrip()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", metavar="MODULE", help=f"run only these: {', '.join(MODULES)}")
    parser.add_argument("--list", action="store_true", help="list the modules and exit")
    parser.add_argument("--no-write", action="store_true", help="print the figures only")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(MODULES))
        return 0
    unknown = [name for name in args.modules if name not in MODULES]
    if unknown:
        parser.error(f"no benchmark module {', '.join(unknown)}; the modules are {', '.join(MODULES)}")
    # The output is the figures: a library's log lines (pymodbus's above all, which with no handler set
    # up reach stderr through logging's last resort) are not, and a failure has its traceback.
    logging.getLogger().addHandler(logging.NullHandler())
    machine = machine_info()
    print(f"machine: {machine_text(machine)}", flush=True)
    ran: dict[str, tuple[list[Figure], float]] = {}
    failed = []
    for name in args.modules or MODULES:
        print(f"== {name}", flush=True)
        figures, duration_s, failure = run_module(name)
        if failure is not None:
            print(f"benchmark {name} failed after {duration_s:.1f} s:\n{failure}", file=sys.stderr)
            failed.append(name)
            continue
        for figure in figures:
            print(f"  {figure.line()}", flush=True)
        print(f"  ({duration_s:.1f} s)", flush=True)
        ran[name] = (figures, duration_s)
    if not args.no_write and ran:
        results = merge(load_previous(RESULTS_JSON), ran, machine)
        RESULTS_JSON.write_text(json.dumps(results, ensure_ascii=False, indent=1) + "\n", encoding="utf-8")
        RESULTS_MD.write_text(markdown(results), encoding="utf-8")
        print(f"written: {RESULTS_JSON}, {RESULTS_MD}")
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
