"""A lab's PostgreSQL server as the results database (issue 16): one numbered series of migrations in
both forms, `npo db upgrade` and the refusal of a schema this program does not know, the append-only
record of issue, the console's accounts, the commands given a URL, and a server that is not there."""

from __future__ import annotations

import contextlib
import json
import re
from importlib import resources
from pathlib import Path

import psycopg
import pytest
from support.postgres import Cluster
from support.sim_campaign import stage_run

from app.cli.main import main
from app.reports import registry
from app.storage.connection import StorageError, connect, inserted_ids, migrations, shown
from app.storage.journal import Backlog, JournaledStore
from app.storage.server import ROWS_A_STATEMENT
from app.storage.store import Store
from app.web.accounts import AccountError, Accounts


def test_every_migration_has_its_postgresql_form_of_the_same_number_and_name() -> None:
    folder = resources.files("app.storage") / "migrations"
    sqlite = sorted(entry.name for entry in folder.iterdir() if entry.name.endswith(".sql"))
    server = sorted(entry.name for entry in (folder / "postgresql").iterdir() if entry.name.endswith(".sql"))
    assert sqlite, "the SQLite migrations are found"
    assert server == sqlite, "migrations/postgresql/ holds one file of each name, no more"
    assert [n for n, _ in migrations("postgresql")] == [n for n, _ in migrations("sqlite")]
    for name in sqlite:
        assert created((folder / name).read_text(encoding="utf-8")) == created(
            (folder / "postgresql" / name).read_text("utf-8")
        )


def created(script: str) -> set[str]:
    """The tables a migration creates; not one that only rebuilds a table under a name of its own (SQLite
    cannot alter a CHECK: it copies the table and renames the copy, where the server alters it)."""
    rebuilt = set(re.findall(r"ALTER TABLE (\w+) RENAME TO", script))
    return set(re.findall(r"CREATE TABLE (\w+)", script)) - rebuilt


def tables(url: str) -> set[str]:
    with psycopg.connect(url) as conn:
        rows = conn.execute("SELECT tablename FROM pg_tables WHERE schemaname = 'public'").fetchall()
    return {row[0] for row in rows}


def test_upgrade_migrates_an_empty_server_and_a_station_refuses_one_not_upgraded(
    postgres: Cluster, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database(migrated=False)
    with pytest.raises(StorageError, match=r"schema is at version 0, this software needs \d+: .*npo db upgrade"):
        Store(url)
    assert tables(url) == set(), "a station never migrates the server"
    assert main(["db", "upgrade", "--db", url]) == 0
    assert f"schema version 0 → {len(migrations('postgresql'))}" in capsys.readouterr().out
    assert {"runs", "steps", "calibrations", "protocol_issues", "users", "npo_schema"} <= tables(url)
    assert main(["db", "upgrade", "--db", url]) == 0
    assert "up to date" in capsys.readouterr().out
    with Store(url) as store:
        assert store.list_runs() == []


def test_a_server_newer_than_the_program_is_refused_and_left_alone(
    postgres: Cluster, capsys: pytest.CaptureFixture[str]
) -> None:
    url = postgres.new_database()
    newer = len(migrations("postgresql")) + 1
    with psycopg.connect(url, autocommit=True) as conn:
        conn.execute("INSERT INTO npo_schema (version, applied) VALUES (%s, 'a later program')", (newer,))
    with pytest.raises(StorageError, match=rf"version {newer}, newer than this software knows"):
        Store(url)
    assert main(["db", "upgrade", "--db", url]) == 2
    assert f"version {newer}, newer than this software knows" in capsys.readouterr().err
    with psycopg.connect(url) as conn:
        assert conn.execute("SELECT MAX(version) FROM npo_schema").fetchone() == (newer,)


def test_a_server_that_is_not_there_is_named_without_its_password(tmp_path: Path) -> None:
    url = f"postgresql://station:secret-word@/npo?host={tmp_path}&port=5999"
    with pytest.raises(StorageError, match="cannot connect to the results server") as refused:
        Store(url)
    assert "secret-word" not in str(refused.value) and "station:***@" in str(refused.value)
    assert shown(url) == f"postgresql://station:***@/npo?host={tmp_path}&port=5999"


@pytest.fixture
def stage1(postgres: Cluster, tmp_path: Path) -> tuple[str, int]:
    """A real stage-1 run on the simulator recorded on the server."""
    url = postgres.new_database()
    with Store(url) as store:
        return url, stage_run(store, tmp_path, "stage1_calibration", device="SN-PG", seed=3)


def test_protocol_numbers_and_the_append_only_record_on_the_server(stage1: tuple[str, int]) -> None:
    url, run_id = stage1
    with Store(url) as store:
        first = registry.issue(store, [run_id])
        assert registry.issue(store, [run_id]) == first, "the same runs keep their number"
        assert re.fullmatch(r"NPO-\d{4}-0001", first.number)
        with pytest.raises(StorageError, match="protocols are append-only: an issued number is never changed"):
            with store.write() as conn:
                conn.execute("UPDATE protocols SET number = 'NPO-1999-0001'")
    with psycopg.connect(url, autocommit=True) as raw:  # a client beside the application
        for statement, refusal in (
            ("DELETE FROM protocols", "never removed"),
            ("TRUNCATE protocols CASCADE", "never removed"),
            (
                "INSERT INTO protocol_files (protocol_id, lang, format, sha256, size_bytes, file_name, written) "
                "VALUES (1, 'ru', 'html', 'x', 1, 'x', 'x')",
                "closed since schema 4",
            ),
        ):
            with pytest.raises(psycopg.errors.IntegrityConstraintViolation, match=refusal):
                raw.execute(statement)
        assert raw.execute("SELECT number FROM protocols").fetchall() == [(first.number,)]


def test_the_commands_take_a_url_and_npo_db(
    stage1: tuple[str, int], tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    url, run_id = stage1
    assert main(["runs", "list", "--json", "--db", url]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [(r["run_id"], r["device"], r["status"]) for r in listed] == [(run_id, "SN-PG", "passed")]
    monkeypatch.setenv("NPO_DB", url)
    assert main(["history", "calibrations", "--format", "json", "--sensor", "dus_x"]) == 0
    history = json.loads(capsys.readouterr().out)
    assert {(e["device"], e["quantity"]) for e in history} == {("SN-PG", "zero"), ("SN-PG", "scale")}
    assert main(["report", str(run_id), "--format", "html", "--lang", "en", "--out", str(tmp_path)]) == 0
    issued = capsys.readouterr().out
    number = re.search(r"NPO-\d{4}-\d{4}", issued)
    assert number, issued
    html = tmp_path / f"{number.group(0)}.en.html"
    assert "SN-PG" in html.read_text(encoding="utf-8")
    assert main(["report", "--verify", str(html)]) == 0
    assert "issued" in capsys.readouterr().out


def test_accounts_and_who_did_each_step_on_the_server(stage1: tuple[str, int]) -> None:
    url, run_id = stage1
    with Accounts(url) as accounts:
        path = "mount"
        step_id = accounts.record_step_users(run_id, path, {"petrov": 1}, "ivanov", True)
        assert step_id is not None
        assert accounts.record_step_users(run_id, path, {"petrov": 3}, "ivanov", True) == step_id
        assert accounts.step_users(run_id)[step_id] == [{"user": "petrov", "signed_in": True, "answers": 3}]
        accounts.record_action(run_id, "ivanov", True, "pause", "a coffee", path)
        assert [(a["action"], a["detail"]) for a in accounts.actions(run_id)] == [("pause", "a coffee")]
        accounts.add_user("Ivanov", "a long pass phrase")
        with pytest.raises(AccountError, match="already a user"):
            accounts.add_user("IVANOV", "another pass phrase")
        assert accounts.verify("ivanov", "a long pass phrase") == "Ivanov", "names are found regardless of case"
        assert accounts.verify("ivanov", "a wrong pass phrase") is None
        accounts.set_password("ivanov", "a newer pass phrase")
        assert accounts.verify("Ivanov", "a newer pass phrase") == "Ivanov"
        assert [u["name"] for u in accounts.users()] == ["Ivanov"]
        accounts.remove_user("IvAnOv")
        assert accounts.users() == []


def sql_blocks(document: Path) -> list[str]:
    return re.findall(r"```sql\n(.*?)```", document.read_text(encoding="utf-8"), flags=re.DOTALL)


def test_the_roles_of_docs_lab_server_md(postgres: Cluster, tmp_path: Path) -> None:
    """The set-up as the document gives it, and a bench that works with its station's role, which
    cannot change or remove a result, beside a viewer that cannot write."""
    roles, grants = sql_blocks(Path(__file__).parents[2] / "docs" / "lab-server.md")
    with psycopg.connect(postgres.url("postgres"), autocommit=True) as superuser:
        for statement in filter(str.strip, roles.split(";")):
            superuser.execute(statement)
    assert main(["db", "upgrade", "--db", postgres.url("npo", "npo_admin")]) == 0
    with psycopg.connect(postgres.url("npo", "npo_admin"), autocommit=True) as admin:
        admin.execute(grants)
    bench = postgres.url("npo", "bench1")
    with Store(bench) as store:
        run_id = stage_run(store, tmp_path, "stage1_calibration", device="SN-ROLES", seed=4)
        assert store.show_run(run_id)["status"] == "passed"
        assert registry.issue(store, [run_id]).number.endswith("-0001")
    journal = tmp_path / "journal.sqlite"
    with JournaledStore(journal, bench, "bench-1") as journaled:  # forwarding: its receipts, its COPYs
        stage_run(journaled, tmp_path, "stage1_calibration", device="SN-ROLES-J", seed=5)
    with contextlib.closing(connect(journal)) as held:
        assert Backlog(held).count() == 0
    with psycopg.connect(bench, autocommit=True) as station:
        for statement in (
            "UPDATE measurements SET value = 0",
            "DELETE FROM steps",
            "UPDATE steps SET state = 'passed'",
            "UPDATE runs SET operator = 'someone else'",
            "DELETE FROM runs",
            "INSERT INTO npo_schema (version, applied) VALUES (99, 'x')",
            "DROP TRIGGER protocols_append_only_update ON protocols",
        ):
            with pytest.raises(psycopg.errors.InsufficientPrivilege):
                station.execute(statement)
    with Store(postgres.url("npo", "manager")) as viewer:
        assert [r["device"] for r in viewer.list_runs()] == ["SN-ROLES", "SN-ROLES-J"]
        with pytest.raises(StorageError, match="permission denied"):
            viewer.log(run_id, "note", "a viewer writes nothing")


def test_rows_inserted_in_statements_of_many_rows_get_their_own_ids(postgres: Cluster) -> None:
    rows = [(f"SN-{n:04d}", f"type {n % 7}") for n in range(2 * ROWS_A_STATEMENT + 500)]
    with Store(postgres.new_database()) as store:
        with store.write() as conn:
            conn.execute("INSERT INTO devices (serial) VALUES ('SN-before')")
            ids = inserted_ids(conn, "devices", ("serial", "type"), rows)
        found = {row[0]: (row[1], row[2]) for row in store.conn.execute("SELECT id, serial, type FROM devices")}
    assert len(set(ids)) == len(rows) and ids == sorted(ids)
    assert [found[row_id] for row_id in ids] == rows
