"""One lab of journaled stations (issue 16): a device calibrated on one bench is found for stage 3 on
another through the lab's server, the journal's own calibration is taken, and said so, when the server
cannot be reached; `npo history --journal` reads the server with the calibrations the journal holds
(marked, each once), or the journal with a note; `npo report --journal` writes a provisional protocol while the server is stopped, and issues it once it is back."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path
from typing import Any

import pytest
from support.postgres import Cluster
from support.sim_campaign import stage_run
from web.test_lab import calibrate_in

from app.calibration_chain import CalibrationRefused, recorded_values
from app.cli.main import main
from app.storage.journal import JournaledStore
from app.storage.store import Store

SMALL = {"psi_values": [90], "theta_values": [0], "phi_values": [15]}


def on_server(url: str, run_uuid: str) -> int:
    with Store(url) as server:
        return int(server.conn.execute("SELECT id FROM runs WHERE run_uuid = ?", (run_uuid,)).fetchone()[0])


def test_stage_3_on_one_bench_takes_the_calibration_made_on_another_and_without_the_server_its_journals(
    postgres: Cluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    with JournaledStore(tmp_path / "a.sqlite", url, "bench-a") as bench_a:
        stage1 = stage_run(bench_a, tmp_path, "stage1_calibration", device="SN-AB", seed=6)
        stage1_uuid = bench_a.run_row(stage1)["run_uuid"]
    journal_b = tmp_path / "b.sqlite"
    with JournaledStore(journal_b, url, "bench-b") as bench_b:
        stage3 = stage_run(bench_b, tmp_path, "stage3_kpa5", device="SN-AB", seed=6, parameters=SMALL)
        taken = bench_b.run_row(bench_b.run_row(stage3)["calibration_run_id"])
        assert (taken["run_uuid"], taken["station_id"], taken["status"]) == (stage1_uuid, "bench-a", "passed")
        assert not [line for line in bench_b.show_run(stage3)["log"] if "cannot be reached" in line["message"]]
        stage3_uuid = bench_b.run_row(stage3)["run_uuid"]
        copied_values = recorded_values(bench_b, taken["id"])
    with Store(url) as server:
        assert server.run_row(on_server(url, stage3_uuid))["calibration_run_id"] == on_server(url, stage1_uuid)
        assert recorded_values(server, on_server(url, stage1_uuid)) == copied_values
        assert len(copied_values) == 8
        runs = sorted((r["station_id"], r["procedure"]) for r in server.list_runs())
        assert runs == [("bench-a", "stage1_calibration"), ("bench-b", "stage3_kpa5")], "the copy is not forwarded"

    assert main(["history", "calibrations", "--format", "json", "--db", url, "--journal", str(journal_b)]) == 0
    captured = capsys.readouterr()
    assert {(e["station_id"], e["run_id"]) for e in json.loads(captured.out)} == {
        ("bench-a", on_server(url, stage1_uuid))
    }
    assert "cannot be reached" not in captured.err

    postgres.stop()
    try:
        with JournaledStore(journal_b, url, "bench-b") as bench_b:
            again = stage_run(bench_b, tmp_path, "stage3_kpa5", device="SN-AB", seed=7, parameters=SMALL)
            assert bench_b.run_row(again)["calibration_run_id"] == taken["id"]
            warnings = [line["message"] for line in bench_b.show_run(again)["log"] if line["kind"] == "warning"]
            assert any("сервер лаборатории недоступен" in message for message in warnings), warnings
            with pytest.raises(CalibrationRefused, match="no passed stage-1 calibration in this station's journal"):
                stage_run(bench_b, tmp_path, "stage3_kpa5", device="SN-ELSEWHERE", seed=7, parameters=SMALL)
        assert main(["history", "calibrations", "--format", "json", "--db", url, "--journal", str(journal_b)]) == 0
        captured = capsys.readouterr()
        assert "the lab's server cannot be reached" in captured.err
        assert f"the history of this station's journal {journal_b} only" in captured.err
        assert {(e["station_id"], e["run_id"]) for e in json.loads(captured.out)} == {("bench-a", taken["id"])}
    finally:
        postgres.restart()
    assert main(["sync", "--journal", str(journal_b), "--db", url]) == 0
    with Store(journal_b) as journal:
        again_uuid = journal.run_row(again)["run_uuid"]
    with Store(url) as server:
        assert server.run_row(on_server(url, again_uuid))["calibration_run_id"] == on_server(url, stage1_uuid)


def pdf_pages(path: Path) -> list[str]:
    text = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, text=True, check=True).stdout
    return [page for page in text.split("\f") if page.strip()]


def test_without_the_server_a_journaled_station_writes_a_provisional_protocol_then_the_issued_one(
    postgres: Cluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    journal = tmp_path / "bench-p.sqlite"
    run = ["run", "stage1_calibration", "--sim", "--operator-sim", "--device", "SN-P", "--operator", "Petrov"]
    run += ["--lang", "en"]
    postgres.stop()
    try:
        assert main([*run, "--quiet", "--db", url, "--station-id", "bench-p", "--journal", str(journal)]) == 0
        out = capsys.readouterr().out
        run_id = re.search(r"^run (\d+) started", out, flags=re.MULTILINE)
        assert run_id, out
        assert f"its protocol: npo report {run_id.group(1)} --journal {journal} --db {url}" in out
        provisional = tmp_path / "provisional"
        report = ["report", run_id.group(1), "--journal", str(journal), "--db", url]
        assert main([*report, "--out", str(provisional)]) == 0
        captured = capsys.readouterr()
        assert "the lab's server cannot be reached" in captured.err
        assert "the protocol is provisional, from the journal" in captured.err
        files = sorted(path.name for path in provisional.iterdir())
        assert len(files) == 4 and all(
            re.fullmatch(r"provisional-bench-p-[0-9a-f]{8}\.(ru|en)\.(html|pdf)", f) for f in files
        )
        assert captured.out.count("PROVISIONAL protocol") == 4
        for lang, mark, title in (
            ("ru", "ПРЕДВАРИТЕЛЬНЫЙ", "Предварительный протокол испытаний, без номера"),
            ("en", "PROVISIONAL", "Provisional test report, not numbered"),
        ):
            (html,) = provisional.glob(f"*.{lang}.html")
            page = html.read_text(encoding="utf-8")
            assert f'<div class="watermark">{mark}</div>' in page and f"<title>{title}</title>" in page
            assert not re.search(r"NPO-\d{4}-\d{4}", page), "no lab number"
            (pdf,) = provisional.glob(f"*.{lang}.pdf")
            pages = pdf_pages(pdf)
            assert len(pages) > 1 and all(title in text for text in pages), "the running header of every page"
        with Store(journal) as kept:
            assert kept.conn.execute("SELECT COUNT(*) FROM protocols").fetchone()[0] == 0, "nothing recorded"
    finally:
        postgres.restart()

    issued = tmp_path / "issued"
    assert main([*report, "--out", str(issued), "--format", "html"]) == 0
    captured = capsys.readouterr()
    assert "provisional" not in captured.err
    number = re.search(r"NPO-\d{4}-0001", captured.out)
    assert number, captured.out
    assert sorted(path.name for path in issued.iterdir()) == [
        f"{number.group(0)}.en.html",
        f"{number.group(0)}.ru.html",
    ]
    page = (issued / f"{number.group(0)}.en.html").read_text(encoding="utf-8")
    assert "PROVISIONAL" not in page and "watermark" not in page
    with Store(url) as server, Store(journal) as kept:
        run_uuid = kept.run_row(int(run_id.group(1)))["run_uuid"]
        (record,) = server.conn.execute("SELECT number, run_ids FROM protocols").fetchall()
        assert record[0] == number.group(0)
        assert record[1] == str(on_server(url, run_uuid))


def test_the_history_shows_a_calibration_the_journal_holds_once_marked_then_once_from_the_server(
    postgres: Cluster, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    journal = tmp_path / "bench-h.sqlite"
    with JournaledStore(tmp_path / "bench-g.sqlite", url, "bench-g") as elsewhere:
        calibrate_in(elsewhere, "bench-g", 0.001)
    postgres.stop("immediate")
    try:
        with JournaledStore(journal, url, "bench-h") as offline:
            mine = calibrate_in(offline, "bench-h", 0.003)
    finally:
        postgres.restart()
    history = ["history", "calibrations", "--format", "json", "--db", url, "--journal", str(journal)]

    def shown() -> tuple[list[dict[str, Any]], str]:
        assert main(history) == 0
        captured = capsys.readouterr()
        return json.loads(captured.out), captured.err

    entries, said = shown()  # the server back, the journal not forwarded yet
    assert [(e["station_id"], e["run_id"], e["held"]) for e in entries][1] == ("bench-h", mine, True)
    assert [e["station_id"] for e in entries] == ["bench-g", "bench-h"]
    assert entries[1]["previous"] == 0.001 and entries[1]["change"] == pytest.approx(0.002)
    assert f"1 calibrations held in {journal} are not on the server yet" in said
    assert main(["sync", "--journal", str(journal), "--db", url]) == 0
    capsys.readouterr()
    entries, said = shown()
    with Store(journal) as kept:
        forwarded = on_server(url, kept.run_row(mine)["run_uuid"])
    assert [(e["station_id"], e["run_id"], e["held"]) for e in entries] == [
        ("bench-g", entries[0]["run_id"], False),
        ("bench-h", forwarded, False),
    ], "once, from the server"
    assert "held" not in said
    postgres.drop(url)
