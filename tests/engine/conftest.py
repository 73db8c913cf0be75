"""Engine tests: a results database of each engine (SQLite in a temporary folder, the suite's server)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from app.storage.store import Store


@pytest.fixture
def store(database: Path | str) -> Iterator[Store]:
    with Store(database) as opened:
        yield opened
