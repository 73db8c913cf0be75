"""The results database holds the console's password hashes: it is created 0600, and a folder or file
others can read is warned about (issue 14)."""

from __future__ import annotations

import logging
import os
import re
import stat
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

import pytest

from app.storage.connection import inserted_ids
from app.storage.store import Store, now_iso
from app.web.accounts import Accounts


@pytest.fixture
def usual_umask() -> Iterator[None]:
    saved = os.umask(0o022)  # the common default, under which a plain open() makes 0644
    try:
        yield
    finally:
        os.umask(saved)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_the_database_and_its_log_are_created_owner_only(
    tmp_path: Path, usual_umask: None, caplog: pytest.LogCaptureFixture
) -> None:
    folder = tmp_path / "private"
    db = folder / "new" / "npo.sqlite"
    with caplog.at_level(logging.WARNING, logger="npo.storage"):
        with Store(db):
            with Accounts(db) as accounts:
                accounts.add_user("ivanov", "a long pass phrase")
            assert mode(db) == 0o600
            assert mode(Path(f"{db}-wal")) == 0o600
            assert mode(Path(f"{db}-shm")) == 0o600
    assert mode(db.parent) == 0o700, "a folder made for the database is the owner's only"
    assert not [r for r in caplog.records if r.name == "npo.storage"]


def test_a_folder_others_can_read_is_warned_about(
    tmp_path: Path, usual_umask: None, caplog: pytest.LogCaptureFixture
) -> None:
    folder = tmp_path / "shared"
    folder.mkdir(mode=0o755)
    os.chmod(folder, 0o755)
    with caplog.at_level(logging.WARNING, logger="npo.storage"):
        with Store(folder / "npo.sqlite"):
            pass
        with Store(folder / "npo.sqlite"):
            pass
    warnings = [r.getMessage() for r in caplog.records if r.name == "npo.storage"]
    assert len(warnings) == 1, "once per process, not at every connection"
    assert f"{folder}: others can read this folder (mode 0755)" in warnings[0]
    assert "password hashes" in warnings[0] and f"chmod o-rwx {folder}" in warnings[0]
    assert mode(folder / "npo.sqlite") == 0o600


def test_an_existing_database_readable_by_others_is_warned_about(
    tmp_path: Path, usual_umask: None, caplog: pytest.LogCaptureFixture
) -> None:
    db = tmp_path / "old.sqlite"
    with Store(db):
        pass
    os.chmod(db, 0o644)
    os.chmod(tmp_path, 0o700)
    with caplog.at_level(logging.WARNING, logger="npo.storage"):
        with Store(db):
            pass
    warnings = [r.getMessage() for r in caplog.records if r.name == "npo.storage"]
    assert warnings == [
        f"warning: {db}: the results database is readable by others (mode 0644) and it holds password hashes: "
        f"chmod 600 {db}"
    ]


def test_a_timestamp_is_isoformat_s_utc_to_the_millisecond() -> None:
    """`now_iso` formats the time of day once a second: its text must stay what `datetime.isoformat` gives."""
    before = datetime.now(UTC)
    stamps = [now_iso() for _ in range(2000)]
    after = datetime.now(UTC)
    for stamp in (stamps[0], stamps[-1]):
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}\+00:00", stamp), stamp
        parsed = datetime.fromisoformat(stamp)
        assert parsed.isoformat(timespec="milliseconds") == stamp
        assert before.replace(microsecond=before.microsecond // 1000 * 1000) <= parsed <= after
    assert stamps == sorted(stamps)


def test_a_steps_id_is_the_row_it_was_inserted_as(tmp_path: Path) -> None:
    """SQLite gives a step's id from its rowid (`inserted_ids`), not RETURNING: each id is its own row's."""
    with Store(tmp_path / "npo.sqlite") as store:
        conn = store.conn
        conn.execute("CREATE TABLE things (id INTEGER PRIMARY KEY, name TEXT NOT NULL)")
        conn.execute("INSERT INTO things (id, name) VALUES (41, 'before')")
        ids = inserted_ids(conn, "things", ("name",), [("a",), ("b",), ("c",)])
        assert ids == [42, 43, 44]
        assert [
            tuple(row) for row in conn.execute("SELECT id, name FROM things WHERE id IN (42, 43, 44) ORDER BY id")
        ] == [
            (42, "a"),
            (43, "b"),
            (44, "c"),
        ]
