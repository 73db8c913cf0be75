"""`npo study eps-n`: the Monte Carlo accuracy study of the εN series, on the simulator."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import cast

from app.cli.arguments import positive_int
from app.errors import NpoError
from app.study.conditions import Plan, default_plan, load_plan
from app.study.export import as_json, as_table, conditions_csv, systematics_csv
from app.study.labels import LANGS, Lang
from app.study.runner import StudyResult, run_study
from app.study.transport_export import as_csv as transports_csv
from app.study.transport_export import as_json as transports_json
from app.study.transport_export import as_table as transports_table
from app.study.transports import DEFAULT_TIME_SCALES, TransportSummary, default_condition, run_transport_study
from drivers.texts import DEFAULT_LANG

DEFAULT_TRIALS = 64
"""Enough for the spreads to within about 9 % and the default plan in about 20 s on two cores."""
DEFAULT_TRANSPORT_SERIES = 16
"""Through the transports: two rounds of eight benches, about two minutes in real time."""
DEFAULT_BENCHES = 8


def register(commands: argparse._SubParsersAction) -> None:
    study = commands.add_parser("study", help="accuracy studies on the simulator")
    kinds = study.add_subparsers(dest="study_kind", metavar="KIND", required=True)
    eps = kinds.add_parser(
        "eps-n",
        help="Monte Carlo of the εN series: both estimators against their limits",
        description="Runs the εN series on the simulator under each condition of a plan, "
        "many times, and reports the bias, spread and rms of the εN error of the "
        "comparator method and of the harmonic fit, their limits and efficiencies, "
        "and the systematic errors of the defects the reversal does not cancel.",
    )
    eps.add_argument(
        "--sim",
        action="store_true",
        help="on the simulator (the only place a Monte Carlo can run; accepted for clarity)",
    )
    eps.add_argument(
        "--trials",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"series per condition (default {DEFAULT_TRIALS})",
    )
    eps.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the study (default 0)")
    eps.add_argument(
        "--conditions",
        metavar="FILE.yaml",
        help="the plan: nominal, sweeps, grid, conditions, systematics (default: the built-in grid; "
        "see docs/accuracy.md)",
    )
    eps.add_argument(
        "--transports",
        action="store_true",
        help="through the simulator's real transports with angle-triggered sampling, at 1× and 100× time "
        "scale: the harmonic fit's efficiency and the rotation time each estimator needs for 10″ and 3″ "
        f"(--trials is then the series per time scale, default {DEFAULT_TRANSPORT_SERIES}; --jobs the "
        f"benches run side by side, default {DEFAULT_BENCHES})",
    )
    eps.add_argument(
        "--time-scales",
        type=_time_scales,
        default=DEFAULT_TIME_SCALES,
        metavar="S,S",
        help="with --transports: the simulator's time scales (default 1,100)",
    )
    eps.add_argument(
        "--format", choices=("table", "csv", "json"), default="table", help="table, csv or json (default table)"
    )
    eps.add_argument("--out", metavar="DIR", help="also write study.csv, systematics.csv and study.json here")
    eps.add_argument(
        "--plots", action="store_true", help="with --out: the plots as SVG and PNG, and the protocol section as HTML"
    )
    eps.add_argument(
        "--lang",
        choices=LANGS,
        default=DEFAULT_LANG,
        help=f"language of the plots and section (default {DEFAULT_LANG})",
    )
    eps.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        metavar="J",
        help="worker processes (default: one per core); the numbers do not depend on it",
    )
    eps.set_defaults(handler=_eps_n)


def _time_scales(text: str) -> tuple[float, ...]:
    try:
        scales = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers like 1,100") from None
    if not scales or not all(0.1 <= s <= 10_000 for s in scales):
        raise argparse.ArgumentTypeError(f"{text!r}: each time scale is a number from 0.1 to 10000")
    return scales


def _plan(path: str | None) -> Plan:
    return default_plan() if path is None else load_plan(path)


def _write_outputs(result: StudyResult, folder: Path, plots: bool, lang: Lang) -> list[Path]:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise NpoError(f"{folder}: cannot create the output folder: {error}") from None
    written = {
        folder / "study.csv": conditions_csv(result),
        folder / "systematics.csv": systematics_csv(result),
        folder / "study.json": as_json(result),
    }
    paths = []
    try:
        for path, content in written.items():
            path.write_text(content, encoding="utf-8")
            paths.append(path)
        if plots:
            paths += _write_plots(result, folder, lang)
    except OSError as error:
        raise NpoError(f"{folder}: cannot write the study's files: {error}") from None
    return paths


def _write_plots(result: StudyResult, folder: Path, lang: Lang) -> list[Path]:
    from app.figures import save
    from app.study.plots import figures
    from app.study.section import study_section_html

    paths = []
    for name, figure in figures(result, lang).items():
        for suffix in (".svg", ".png"):
            path = folder / f"accuracy-{name}{suffix}"
            save(figure, path)
            paths.append(path)
    section = folder / f"section.{lang}.html"
    section.write_text(study_section_html(result, lang), encoding="utf-8")
    return paths + [section]


def _progress(done: int, total: int) -> None:
    print(f"\rcondition {done}/{total}", end="" if done < total else "\n", file=sys.stderr, flush=True)


def _transports(args: argparse.Namespace) -> int:
    if args.conditions:
        raise NpoError("--transports runs its own two conditions; --conditions is for the in-process study")
    series = args.trials or DEFAULT_TRANSPORT_SERIES
    if series < 2:
        raise NpoError(f"--trials {series}: a spread needs at least 2 series")
    benches = args.jobs or DEFAULT_BENCHES
    progress = _progress if sys.stderr.isatty() else None
    conditions = [default_condition(scale) for scale in args.time_scales]
    summaries = [run_transport_study(c, series, args.seed, benches, progress) for c in conditions]
    output = {"json": transports_json(summaries, args.seed), "csv": transports_csv(summaries)}
    sys.stdout.write(output.get(args.format) or transports_table(summaries))
    if args.out:
        for path in _write_transports(summaries, Path(args.out), args.plots, cast(Lang, args.lang), args.seed):
            print(f"written: {path}", file=sys.stderr)
    return 0


def _write_transports(
    summaries: list[TransportSummary], folder: Path, plots: bool, lang: Lang, seed: int
) -> list[Path]:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        written = [folder / "transports.json", folder / "transports.csv"]
        written[0].write_text(transports_json(summaries, seed), encoding="utf-8")
        written[1].write_text(transports_csv(summaries), encoding="utf-8")
        if plots:
            from app.figures import save
            from app.study.plots import transport_figure

            figure = transport_figure(summaries, lang)
            if figure is not None:
                for suffix in (".svg", ".png"):
                    save(figure, folder / f"accuracy-transports{suffix}")
                    written.append(folder / f"accuracy-transports{suffix}")
    except OSError as error:
        raise NpoError(f"{folder}: cannot write the study's files: {error}") from None
    return written


def _eps_n(args: argparse.Namespace) -> int:
    if args.plots and not args.out:
        raise NpoError("--plots writes files: give the folder with --out DIR")
    if args.transports:
        return _transports(args)
    trials = args.trials or DEFAULT_TRIALS
    if trials < 2:
        raise NpoError(f"--trials {trials}: a spread needs at least 2 trials")
    plan = _plan(args.conditions)
    jobs = args.jobs or os.cpu_count() or 1
    result = run_study(plan, trials, args.seed, jobs, progress=_progress if sys.stderr.isatty() else None)
    if args.format == "json":
        sys.stdout.write(as_json(result))
    elif args.format == "csv":
        sys.stdout.write(conditions_csv(result))
    else:
        sys.stdout.write(as_table(result))
    if args.out:
        for path in _write_outputs(result, Path(args.out), args.plots, cast(Lang, args.lang)):
            print(f"written: {path}", file=sys.stderr)
    return 0
