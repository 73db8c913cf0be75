"""History queries: calibrations with the change since the previous one and drift flags, runs, the
command's filters and formats, the trend plot, and indexed (sargable) query plans; on both engines (a
SQLite file, the suite's PostgreSQL server)."""

from __future__ import annotations

import csv
import datetime as dt
import io
import itertools
import json
import re

import pytest
from support.sim_campaign import stage_run

from app.cli.main import main
from app.storage.history import Period, calibration_history, run_history
from app.storage.store import Store

DATES = {"A": ("2024-01-10", "2025-01-10", "2026-01-10"), "B": ("2025-06-01",)}


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def db(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """Real stage-1 runs on the simulator (and one of stage 2), dated over the years afterwards."""
    folder = tmp_path_factory.mktemp("history")
    path = folder / "npo.sqlite" if request.param == "sqlite" else request.getfixturevalue("postgres").new_database()
    with Store(path) as store:
        for device, dates in DATES.items():
            for number, date in enumerate(dates):
                run = stage_run(
                    store, folder, "stage1_calibration", device=f"SN-{device}", seed=10 * number + len(device)
                )
                if date == "2025-01-10":
                    store.finish_run(run, "failed")
                store.conn.execute(
                    "UPDATE runs SET started = ?, finished = ? WHERE id = ?",
                    (f"{date}T08:00:00.000+00:00", f"{date}T09:00:00.000+00:00", run),
                )
                store.conn.execute(
                    "UPDATE calibrations SET created = ? || substr(created, 11) WHERE run_id = ?", (date, run)
                )
        stage_run(
            store,
            folder,
            "stage2_eps_n",
            device="SN-A",
            seed=7,
            parameters={"speeds_dps": [6.0], "delays_s": [0.0], "noise_levels_v": [0.002], "repeats": 1, "turns": 1},
        )
    return path


def test_every_calibration_with_the_change_since_the_previous(db) -> None:
    with Store(db) as store:
        entries = calibration_history(store, device="SN-A")
    assert len(entries) == 3 * 8
    partitions: dict[tuple[str, str], list] = {}
    for entry in entries:
        partitions.setdefault((entry.sensor, entry.quantity), []).append(entry)
    assert len(partitions) == 8
    for (_sensor, quantity), series in partitions.items():
        assert [e.date[:10] for e in series] == list(DATES["A"])
        assert series[0].previous is None and series[0].change is None
        for earlier, later in itertools.pairwise(series):
            assert later.previous == earlier.after and later.previous_run_id == earlier.run_id
            assert later.change == pytest.approx(later.after - earlier.after)
            assert later.drift == pytest.approx(later.before - earlier.after)
            if quantity == "zero":
                assert later.limit == 0.004 and later.limit_kind == "absolute"
                assert later.drift_exceeded == (abs(later.drift) > 0.004)
            else:
                assert later.limit == 0.01 and later.limit_kind == "relative"
                assert later.change_exceeded == (abs(later.change) / abs(earlier.after) > 0.01)
        assert all(e.operator == "Иванов И. И." and e.after_u is not None for e in series)
    assert any(e.exceeded for e in entries)  # the zeros as found (the simulator's, untrimmed) are tens of mV off


def test_filters(db) -> None:
    with Store(db) as store:
        one = calibration_history(store, device="SN-A", sensor="dus_y", quantity="scale")
        assert [(e.sensor, e.quantity) for e in one] == [("dus_y", "scale")] * 3
        since = calibration_history(
            store, device="SN-A", sensor="dus_y", quantity="scale", period=Period.of_dates(dt.date(2025, 1, 1), None)
        )
        assert [e.date[:10] for e in since] == ["2025-01-10", "2026-01-10"]
        assert since[0].previous == one[0].after  # the previous lies before the period, and still counts
        until = calibration_history(
            store, sensor="accel_x", quantity="zero", period=Period.of_dates(None, dt.date(2025, 1, 10))
        )
        assert [(e.device, e.date[:10]) for e in until] == [("SN-A", "2024-01-10"), ("SN-A", "2025-01-10")]
        other = calibration_history(store, device="SN-B")
        assert {e.device for e in other} == {"SN-B"} and all(e.previous is None for e in other)
        assert calibration_history(store, device="nobody") == []


def test_run_history(db) -> None:
    with Store(db) as store:
        assert [r.procedure for r in run_history(store, device="SN-A")] == ["stage1_calibration"] * 3 + ["stage2_eps_n"]
        assert len(run_history(store, procedure="stage1_calibration")) == 4
        failed = run_history(store, status="failed")
        assert [r.started[:10] for r in failed] == ["2025-01-10"]
        assert len(run_history(store, period=Period.of_dates(dt.date(2025, 1, 1), dt.date(2025, 12, 31)))) == 2


def test_formats(db, capsys) -> None:
    base = ["history", "calibrations", "--db", str(db), "--device", "SN-A", "--sensor", "accel_y"]
    assert main(base + ["--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 6 and {"change", "drift", "exceeded", "after_u"} <= set(rows[0])
    assert main(base + ["--format", "csv", "--quantity", "zero"]) == 0
    table = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [r["date"][:10] for r in table] == list(DATES["A"]) and table[0]["previous"] == ""
    assert main(base + ["--quantity", "scale"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:4] == ["device", "sensor", "quantity", "run_id"] and len(lines) == 4
    assert main(["history", "runs", "--db", str(db), "--status", "failed", "--format", "json"]) == 0
    assert [r["device"] for r in json.loads(capsys.readouterr().out)] == ["SN-A"]
    assert main(["history", "calibrations", "--db", str(db), "--since", "2026-02-01", "--until", "2026-01-01"]) == 2
    assert "before --since" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", ["svg", "png"])
def test_plot(db, tmp_path, capsys, suffix: str) -> None:
    out = tmp_path / f"trend.{suffix}"
    assert main(["history", "plot", "--db", str(db), "--sensor", "dus_x", "--out", str(out), "--lang", "en"]) == 0
    data = out.read_bytes()
    assert data.startswith(b"\x89PNG") if suffix == "png" else "Rate sensor (ДУС), channel X" in data.decode("utf-8")
    assert main(["history", "plot", "--db", str(db), "--device", "nobody", "--out", str(out)]) == 2
    assert "nothing to plot" in capsys.readouterr().err


@pytest.mark.parametrize("db", ["sqlite"], indirect=True)  # SQLite's query plans
def test_queries_use_the_indexes(db) -> None:
    with Store(db) as store:
        plan = " ".join(
            row[3]
            for row in store.conn.execute(
                "EXPLAIN QUERY PLAN SELECT c.id FROM calibrations c JOIN devices d ON d.id = c.device_id "
                "JOIN runs r ON r.id = c.run_id WHERE d.serial = ? AND c.sensor = ? AND c.quantity = ? "
                "AND c.created >= ? ORDER BY d.serial, c.sensor, c.quantity, c.created, c.id",
                ("SN-A", "dus_y", "zero", "2025"),
            )
        )
        assert "USING INDEX" in plan and "SCAN c" not in plan
        previous = " ".join(
            row[3]
            for row in store.conn.execute(
                "EXPLAIN QUERY PLAN SELECT value, run_id FROM calibrations WHERE device_id = ? AND sensor = ? "
                "AND quantity = ? AND phase = 'after' AND created < ? ORDER BY created DESC, id DESC LIMIT 1",
                (1, "dus_y", "zero", "2025"),
            )
        )
        assert "calibrations_phase" in previous


@pytest.mark.parametrize("lang", ["ru", "en"])
def test_the_trend_plots_say_what_their_markers_and_dates_are(db, tmp_path, lang: str) -> None:
    """`npo history plot` and the console's chart: dates as numbers (no month names of one locale),
    a key to the markers (as left with U, as found, a drift beyond its limit), the time axis named."""
    from app.reports.labels import Labels
    from app.web.charts import trend_svg
    from app.web.i18n import text

    out = tmp_path / "trend.svg"
    assert main(["history", "plot", "--db", str(db), "--sensor", "dus_x", "--out", str(out), "--lang", lang]) == 0
    plot = out.read_text(encoding="utf-8")
    labels = Labels(lang)
    for key in ("trend_after", "trend_before", "trend_exceeded"):
        assert str(labels[key]) in plot, key
    assert re.search(r">20(24|25|26)<", plot) or re.search(r">20(24|25|26)-\d\d<", plot), "years as numbers"
    assert not re.search(
        r">(Jan|Feb|Mar|Apr|Jun|Jul|Aug|Sep|Oct|Nov|Dec|янв|фев|мар|апр|июн|июл|авг|сен|окт|ноя|дек)", plot
    )
    with Store(db) as store:
        entries = calibration_history(store, sensor="dus_x", quantity="zero")
    chart = trend_svg(entries, lang)
    for key in ("history.axis_time", "history.legend_after", "history.legend_before", "history.legend_exceeded"):
        assert text(key, lang) in chart, key
    assert re.search(r">2024-01-10<|>2025-01-10<|>2026-01-10<", chart), "the days of the calibrations on the time axis"
