"""`pip install .` (not editable) into a new virtual environment, then `npo demo`, `npo report` and
`npo validate` from a folder outside the repository: everything the package reads at run time
(procedures, protocol templates, the console's assets, the migrations) ships inside it. Then the
README's examples, as written, against the demo's database: the runs on the simulator, and the
protocols and the history (the protocol `npo report` gives is the demo's, byte for byte).

One install, offline: the new environment sees the project's .venv for the dependencies and the
build backend, and the package is built from a copy of the files git tracks (nothing left over in
the work tree can stand in for a missing package-data entry).

And, quickly, on every run: the build backend prints no deprecation banner of our own making while it
reads the project's metadata (``project.license`` an SPDX string, not a table)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def readme_examples() -> list[str]:
    """The README's runs on the simulator that need no one at the keyboard (stage 1, then stage 3 with
    the calibration it found) and its block of protocols and history, as written."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    simulator = readme.split("### On the simulator", 1)[1]
    protocols = readme.split("## Protocols and the history of calibrations", 1)[1]
    block = re.match(r"\s*((?:    .*\n)+)", protocols)
    assert block, "the README's block of protocols and history"
    runs = re.findall(r"^    (npo run .*--operator-sim.*)$", simulator, re.MULTILINE)
    assert len(runs) >= 2, "the README's runs on the simulator with the simulated operator"
    return runs + [line.strip() for line in block.group(1).splitlines()]


def run(command: list[str], cwd: Path, timeout_s: float = 600) -> str:
    done = subprocess.run(
        command, cwd=cwd, capture_output=True, text=True, timeout=timeout_s, env={**os.environ, "PYTHONUNBUFFERED": "1"}
    )
    assert done.returncode == 0, f"{command}: {done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.mark.slow
def test_the_installed_package_runs_the_demo_and_reports_from_any_folder(tmp_path: Path) -> None:
    source = tmp_path / "source"
    for name in run(["git", "ls-files"], ROOT).splitlines():
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path)
    python = venv / "bin" / "python"
    site = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path).strip())
    (site / "project-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8")
    run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", str(source)], tmp_path)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    installed = run([str(python), "-c", "import app, drivers; print(app.__file__); print(drivers.__file__)"], elsewhere)
    assert all(line.startswith(str(venv)) for line in installed.split()), installed
    npo = str(venv / "bin" / "npo")
    assert "campaign 1.0.1, 3 steps" in run([npo, "validate", "campaign"], elsewhere)
    demo = run([npo, "demo"], elsewhere)
    assert "итог: пройден" in demo, demo
    for suffix in ("ru.html", "ru.pdf", "en.html", "en.pdf"):
        assert (elsewhere / "demo-output" / f"NPO-2026-0001.{suffix}").stat().st_size > 10_000
    report = run([npo, "report", "2", "--db", "demo-output/npo.sqlite", "--out", "again", "--lang", "en"], elsewhere)
    assert "again/NPO-2026-0002.en.html" in report and "again/NPO-2026-0002.en.pdf" in report
    assert (elsewhere / "again" / "NPO-2026-0002.en.pdf").stat().st_size > 10_000
    assert "Stage 1. Calibration" in (elsewhere / "again" / "NPO-2026-0002.en.html").read_text(encoding="utf-8")

    examples = readme_examples()
    assert any("--db demo-output/npo.sqlite" in line for line in examples)
    script = "\n".join(["set -e", *examples])
    done = subprocess.run(
        ["bash", "-c", script],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "PATH": f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}", "NPO_DB": ""},
    )
    assert done.returncode == 0, f"{script}\n{done.stdout}\n{done.stderr}"
    assert "dus_y" in done.stdout, "the history examples found the demo's device"
    assert (elsewhere / "trend.svg").stat().st_size > 5_000
    for suffix in ("ru.pdf", "en.pdf", "ru.html", "en.html"):
        again, demo_file = (elsewhere / folder / f"NPO-2026-0001.{suffix}" for folder in ("protocols", "demo-output"))
        assert again.read_bytes() == demo_file.read_bytes(), f"npo report gave another {suffix} than the demo's"


BANNER = re.compile(r"deprecat|\*{20,}", re.IGNORECASE)
"""What setuptools prints when a project uses what it deprecates: a warning framed in asterisks."""


def metadata_build_output(pyproject: str, folder: Path) -> str:
    """What the build backend prints preparing the package's metadata from ``pyproject`` (where it
    reads ``[project]`` and warns of what it deprecates), with the project's own setuptools."""
    for package in ("app", "drivers"):
        (folder / package).mkdir(parents=True)
        (folder / package / "__init__.py").write_text("", encoding="utf-8")
    (folder / "pyproject.toml").write_text(pyproject, encoding="utf-8")
    shutil.copy2(ROOT / "README.md", folder / "README.md")
    (folder / "out").mkdir()
    hook = "from setuptools import build_meta; build_meta.prepare_metadata_for_build_wheel('out')"
    done = subprocess.run(
        [sys.executable, "-W", "default", "-c", hook], cwd=folder, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr


def test_the_build_prints_no_deprecation_banner_of_our_own(tmp_path: Path) -> None:
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    printed = metadata_build_output(pyproject, tmp_path / "project")
    assert not BANNER.search(printed), printed
    # the check sees a banner when there is one: the license as a TOML table, as it was
    table = pyproject.replace('license = "MIT"', 'license = {text = "MIT"}')
    assert table != pyproject
    assert BANNER.search(metadata_build_output(table, tmp_path / "as-before"))
