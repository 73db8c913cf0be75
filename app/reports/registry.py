"""Protocol numbers and the record of issue, in the results database (migrations 002 and 004).

A protocol's number belongs to its set of stage runs: the first issue allocates the next number of
the year (NPO-2026-0001, …) and stores the date of issue; every later rendering of the same runs gets
the same number. The number is one identifier in both languages, in the files' names and on the
page, in Latin letters (it travels in file names, URLs and e-mail). A database kept by an earlier
version holds numbers in Cyrillic (НПО-2026-0001): they are never rewritten (the record of issue is
append-only), print as they were issued and are found by either spelling; the counter of the year is
the same for both. In each language the protocol has revisions (ISO/IEC 17025 §7.8.8): revision 0 is
the first issue, a later one an amendment that replaces the one before. Each revision has one file
of record per format, kept whole (signed, when it was signed), with the SHA-256 of its rendering
before signing. Nothing here updates or deletes a record; the database's triggers refuse it too.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass

from app.errors import NpoError
from app.storage.connection import Row
from app.storage.store import Store, inserted, now_iso

PREFIX = "NPO"
CYRILLIC_PREFIX = "НПО"
"""The prefix of the numbers issued before the number became one Latin identifier."""
_FILE_NAME = re.compile(rf"^({PREFIX}-\d{{4}}-\d{{4,}})(?:-rev(\d+))?\.(ru|en)\.(html|pdf)$")


@dataclass(frozen=True)
class ProtocolRecord:
    """A protocol's number, and the edition of it being rendered: its revision, date of issue and signer."""

    id: int
    number: str
    issued: str
    """ISO date of issue of this revision (revision 0: the number's first issue)."""
    run_ids: tuple[int, ...]
    revision: int = 0
    replaces_issued: str | None = None
    """The date of issue of the revision this one replaces (revision − 1)."""
    signer: str | None = None
    """The subject of the certificate this edition is signed with; None: issued unsigned."""
    certificate_sha256: str | None = None
    provisional: bool = False
    """Made from a station's journal, the lab's server unreachable: no number, never issued."""
    station_id: str | None = None
    """The station whose journal a provisional protocol was made from."""

    @property
    def file_stem(self) -> str:
        """The number in Latin letters, for file names that travel well; a revision adds ``-revN``."""
        stem = self.number.replace(CYRILLIC_PREFIX, PREFIX, 1)
        return f"{stem}-rev{self.revision}" if self.revision else stem

    def edition(
        self, revision: int, issued: str, replaces_issued: str | None, signer: str | None, certificate: str | None
    ) -> ProtocolRecord:
        return dataclasses.replace(
            self,
            revision=revision,
            issued=issued,
            replaces_issued=replaces_issued,
            signer=signer,
            certificate_sha256=certificate,
        )


@dataclass(frozen=True)
class Revision:
    id: int
    protocol_id: int
    lang: str
    revision: int
    issued: str
    content_sha256: str
    signer: str | None
    certificate_sha256: str | None
    certificate: bytes | None
    issued_by: str
    at: str


@dataclass(frozen=True)
class IssuedFile:
    """A file of record."""

    id: int
    revision_id: int
    format: str
    unsigned_sha256: str
    sha256: str
    data: bytes
    signature: bytes | None
    file_name: str
    issued_by: str
    at: str


@dataclass(frozen=True)
class NewFile:
    """A file about to be issued: its format, its rendering before signing, and what is issued."""

    format: str
    unsigned: bytes
    data: bytes
    signature: bytes | None
    file_name: str


@dataclass(frozen=True)
class Match:
    """A file found in the record, with its revision and protocol."""

    file: IssuedFile
    revision: Revision
    protocol: ProtocolRecord

    @property
    def designation(self) -> str:
        return designation(self.protocol.number, self.revision.revision)


class VerifyError(NpoError):
    """A file that does not hold as an issued protocol: exit status 1, as a failed check."""

    exit_status = 1


class IssueConflict(NpoError):
    """Another process issued a revision of the same protocol between rendering and recording."""


def designation(number: str, revision: int) -> str:
    """How the record and the commands name a revision (the protocol prints it in its own language)."""
    return f"{number} rev. {revision}" if revision else number


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _key(run_ids: Sequence[int]) -> str:
    return ",".join(str(run_id) for run_id in sorted(set(run_ids)))


def _record(row: Row) -> ProtocolRecord:
    return ProtocolRecord(row["id"], row["number"], row["issued"], tuple(int(r) for r in row["run_ids"].split(",")))


def _revision(row: Row) -> Revision:
    return Revision(**{field.name: row[field.name] for field in dataclasses.fields(Revision)})


def _issued_file(row: Row) -> IssuedFile:
    return IssuedFile(**{field.name: row[field.name] for field in dataclasses.fields(IssuedFile)})


def find(store: Store, run_ids: Sequence[int]) -> ProtocolRecord | None:
    row = store.conn.execute("SELECT * FROM protocols WHERE run_ids = ?", (_key(run_ids),)).fetchone()
    return _record(row) if row else None


def issue(store: Store, run_ids: Sequence[int], today: dt.date | None = None) -> ProtocolRecord:
    """The protocol of these runs: the stored one, or a new number of this year."""
    existing = find(store, run_ids)
    if existing is not None:
        return existing
    today = today or dt.datetime.now(dt.UTC).date()
    device_id = store.conn.execute("SELECT device_id FROM runs WHERE id = ?", (min(run_ids),)).fetchone()[0]
    with store.write() as conn:
        again = conn.execute("SELECT * FROM protocols WHERE run_ids = ?", (_key(run_ids),)).fetchone()
        if again:  # another process issued it between the look-up and the lock
            return _record(again)
        seq = conn.execute("SELECT COALESCE(MAX(seq), 0) + 1 FROM protocols WHERE year = ?", (today.year,)).fetchone()[
            0
        ]
        number = f"{PREFIX}-{today.year}-{seq:04d}"
        conn.execute(
            "INSERT INTO protocols (number, year, seq, run_ids, device_id, issued) VALUES (?, ?, ?, ?, ?, ?)",
            (number, today.year, seq, _key(run_ids), device_id, today.isoformat()),
        )
    record = find(store, run_ids)
    assert record is not None
    return record


def latest_revision(store: Store, protocol_id: int, lang: str) -> Revision | None:
    row = store.conn.execute(
        "SELECT * FROM protocol_revisions WHERE protocol_id = ? AND lang = ? ORDER BY revision DESC LIMIT 1",
        (protocol_id, lang),
    ).fetchone()
    return _revision(row) if row else None


def files_of(store: Store, revision_id: int) -> dict[str, IssuedFile]:
    rows = store.conn.execute("SELECT * FROM protocol_issues WHERE revision_id = ?", (revision_id,)).fetchall()
    return {row["format"]: _issued_file(row) for row in rows}


def record_revision(
    store: Store,
    edition: ProtocolRecord,
    lang: str,
    content_sha256: str,
    certificate: bytes | None,
    files: Sequence[NewFile],
    issued_by: str,
) -> Revision:
    """Record ``edition`` (revision N of the protocol in ``lang``) and its files of record in one
    transaction; IssueConflict when another process recorded revision N first."""
    at = now_iso()
    with store.write() as conn:
        latest = conn.execute(
            "SELECT MAX(revision) FROM protocol_revisions WHERE protocol_id = ? AND lang = ?", (edition.id, lang)
        ).fetchone()[0]
        if (latest if latest is not None else -1) != edition.revision - 1:
            raise IssueConflict(
                f"{designation(edition.number, edition.revision)} ({lang}) was issued by another process meanwhile; "
                "run the command again to get the file of record"
            )
        revision_id = inserted(
            conn,
            "INSERT INTO protocol_revisions (protocol_id, lang, revision, issued, content_sha256, signer, "
            "certificate_sha256, certificate, issued_by, at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (
                edition.id,
                lang,
                edition.revision,
                edition.issued,
                content_sha256,
                edition.signer,
                edition.certificate_sha256,
                certificate,
                issued_by,
                at,
            ),
        )
        for new in files:
            conn.execute(
                "INSERT INTO protocol_issues (revision_id, format, unsigned_sha256, sha256, size_bytes, data, "
                "signature, file_name, issued_by, at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    revision_id,
                    new.format,
                    sha256_bytes(new.unsigned),
                    sha256_bytes(new.data),
                    len(new.data),
                    new.data,
                    new.signature,
                    new.file_name,
                    issued_by,
                    at,
                ),
            )
    row = store.conn.execute("SELECT * FROM protocol_revisions WHERE id = ?", (revision_id,)).fetchone()
    return _revision(row)


def record_copy(store: Store, issued: IssuedFile, issued_by: str) -> None:
    with store.write() as conn:
        conn.execute(
            "INSERT INTO protocol_copies (issue_id, issued_by, at) VALUES (?, ?, ?)", (issued.id, issued_by, now_iso())
        )


def _protocol(store: Store, protocol_id: int) -> ProtocolRecord:
    return _record(store.conn.execute("SELECT * FROM protocols WHERE id = ?", (protocol_id,)).fetchone())


def _match(store: Store, file_row: Row) -> Match:
    issued = _issued_file(file_row)
    revision = _revision(
        store.conn.execute("SELECT * FROM protocol_revisions WHERE id = ?", (issued.revision_id,)).fetchone()
    )
    return Match(issued, revision, _protocol(store, revision.protocol_id))


def find_file(store: Store, digest: str) -> Match | None:
    """The file of record with this SHA-256."""
    row = store.conn.execute("SELECT * FROM protocol_issues WHERE sha256 = ? ORDER BY id LIMIT 1", (digest,)).fetchone()
    return _match(store, row) if row else None


def find_named(store: Store, file_name: str) -> Match | None:
    """The file of record a file of this name claims to be (``NPO-2026-0001-rev1.ru.pdf``)."""
    parsed = _FILE_NAME.match(file_name)
    if parsed is None:
        return None
    stem, revision, lang, fmt = parsed.groups()
    row = store.conn.execute(
        "SELECT f.* FROM protocol_issues f JOIN protocol_revisions r ON r.id = f.revision_id "
        "JOIN protocols p ON p.id = r.protocol_id WHERE p.number IN (?, ?) AND r.revision = ? AND r.lang = ? "
        "AND f.format = ?",
        (stem, stem.replace(PREFIX, CYRILLIC_PREFIX, 1), int(revision or 0), lang, fmt),
    ).fetchone()
    return _match(store, row) if row else None


def find_legacy(store: Store, digest: str) -> tuple[str, str, str, str] | None:
    """(number, lang, format, written) of a file that a version before schema 4 recorded."""
    row = store.conn.execute(
        "SELECT p.number, f.lang, f.format, f.written FROM protocol_files f JOIN protocols p ON p.id = f.protocol_id "
        "WHERE f.sha256 = ? ORDER BY f.id LIMIT 1",
        (digest,),
    ).fetchone()
    return (row["number"], row["lang"], row["format"], row["written"]) if row else None
