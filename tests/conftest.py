"""Suite-wide settings: under CI, hypothesis draws the same examples every run, so a submission
passes or fails on its code, not on the day's random draw; elsewhere it explores afresh. The slow tests
first, so that the two workers `make test` runs (pytest-xdist, a file to a worker) end together rather
than one of them starting a two-minute file last. The results databases of both engines, SQLite and a
PostgreSQL server of the suite's own."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings
from support.postgres import Cluster, cluster
from support.sim_campaign import Campaign, build

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture(scope="session")
def sim_campaign(tmp_path_factory: pytest.TempPathFactory) -> Campaign:
    """One small real campaign on the simulator, shared by every test that reads its records."""
    return build(tmp_path_factory.mktemp("sim-campaign"))


@pytest.fixture(scope="session")
def postgres() -> Iterator[Cluster]:
    """The suite's own PostgreSQL server, started at the first test that needs it."""
    with cluster() as started:
        yield started


@pytest.fixture(params=["sqlite", "postgresql"])
def database(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Path | str]:
    """A new, empty results database on each engine: a SQLite file, then a database on the server."""
    if request.param == "sqlite":
        yield tmp_path / "npo.sqlite"
        return
    server: Cluster = request.getfixturevalue("postgres")
    url = server.new_database()
    yield url
    server.drop(url)
