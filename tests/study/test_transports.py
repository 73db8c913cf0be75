"""The transport study in small (a few series): what it measures, how it scales the rotation time to a
target, and `npo study eps-n --transports`. The full figures are `make bench` and docs/accuracy.md."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from app.cli.main import main
from app.study.transports import TransportCondition, run_transport_study

QUICK = TransportCondition(time_scale=500.0, speed_dps=6.0, turns=1, reading_memory=512)
"""A 34401A: its 512 readings a direction set the step (0.703°)."""


def test_a_few_series_through_the_transports() -> None:
    summary = run_transport_study(QUICK, 4, seed=3, benches=4)
    assert len(summary.series) == 4 and not [s for s in summary.series if s.harmonic_error_deg is None]
    assert {s.readings for s in summary.series} == {QUICK.readings(1)} == {2 * (512 - 26)}
    crb, reported = summary.crb_deg, summary.reported_u_deg
    assert crb is not None and reported is not None
    assert reported == pytest.approx(crb, rel=0.1), "the fit's own u is its bound"
    assert crb * 3600 == pytest.approx(11.0, rel=0.1)  # √2·σ/(A·√N), σ 1 mV, A 0.84 V, N 972
    assert summary.harmonic_efficiency is not None and summary.efficiency_u is not None
    expected = summary.comparator_expected_deg
    assert expected is not None and expected > 5 * crb, "the comparator's expected spread, 9 times the fit's bound"


def test_a_condition_on_the_stepped_clock_repeats_its_series_exactly() -> None:
    """A step given beside a time scale puts the study's benches on the stepped clock (the benchmark's
    condition): the same seed gives the same errors to the last bit, which the wall clock at 500× cannot."""
    stepped = replace(QUICK, request_step_s=50.0)
    first = run_transport_study(stepped, 2, seed=5, benches=2)
    again = run_transport_study(stepped, 2, seed=5, benches=2)
    assert [s.harmonic_error_deg for s in first.series] == [s.harmonic_error_deg for s in again.series]
    assert first.series[0].harmonic_error_deg is not None


def test_the_turns_each_estimator_needs_for_a_target() -> None:
    summary = run_transport_study(QUICK, 3, seed=4, benches=3)
    harmonic, comparator = summary.std_deg("harmonic"), summary.std_deg("comparator")
    assert harmonic is not None and comparator is not None
    target = comparator / 4.0
    assert summary.comparator_turns_for(target) == 16  # the comparator's spread falls as 1/√n
    # a 34401A's memory holds 512 readings a direction whatever the turns: the fit's spread stays
    assert QUICK.readings(4) == QUICK.readings(1)
    assert summary.harmonic_turns_for(harmonic / 2.0) is None
    wider = TransportCondition(time_scale=500.0, speed_dps=6.0, turns=1, reading_memory=10_000)
    assert wider.readings(4) == pytest.approx(4 * wider.readings(1), rel=0.02)
    assert wider.readings(100_000) == 0, "no step holds 100,000 turns in 10,000 readings"
    ratio = summary.time_ratio(harmonic)
    assert ratio is not None and ratio < 1.0


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["study", "eps-n", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_the_command(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    quick = ("--transports", "--time-scales", "500", "--trials", "2", "--jobs", "2")
    status, out, err = run(capsys, *quick, "--format", "json")
    assert status == 0, err
    (condition,) = json.loads(out)["conditions"]
    assert condition["time_scale"] == 500.0 and condition["series"] == 2 and condition["turns"] == 2
    assert condition["harmonic_crb_deg"] > 0 and condition["time_ratio_10arcsec"] is not None
    folder = tmp_path / "out"
    status, out, err = run(capsys, *quick, "--out", str(folder), "--plots")
    assert status == 0, err
    assert "harmonic fit: std" in out
    assert {p.name for p in folder.iterdir()} == {
        "transports.json",
        "transports.csv",
        "accuracy-transports.svg",
        "accuracy-transports.png",
    }
    status, _, err = run(capsys, "--transports", "--conditions", str(tmp_path / "plan.yaml"))
    assert status == 2 and "--conditions is for the in-process study" in err
    with pytest.raises(SystemExit):
        main(["study", "eps-n", "--transports", "--time-scales", "fast"])
    assert "not a list of numbers like 1,100" in capsys.readouterr().err
