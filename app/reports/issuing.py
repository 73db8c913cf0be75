"""Issuing a protocol: each number, language and format once; a change of content only as a revision.

For each language the protocol is rendered as its latest revision was issued (same revision, date and
signer): when that HTML has the SHA-256 of record, nothing has changed and the files of record are
written again, byte for byte, as they were issued (signed then, not re-signed now). Otherwise — no
revision yet, or the database, the software or the study changed what the protocol says — the next
revision is issued: rendered with its own number, date and signer, the PDF made from it and signed,
the HTML's detached signature made, and all of it recorded with who issued it. A revision is issued
in both formats at once, so a format asked for later is the one of the same revision.

Who issues is never part of the content (it would make every user's rendering a revision of its own);
the record and the signature's reason hold it.

A provisional protocol (`provisional_protocols`) is none of this: rendered from a station's journal
while the lab's server cannot be reached, it takes no number, is recorded nowhere and signed by no one,
and says so on every page (app.reports.journaled).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import getpass
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from app.reports import registry
from app.reports.protocol import Protocol, build
from app.reports.registry import IssuedFile, NewFile, ProtocolRecord, Revision, designation, sha256_bytes
from app.reports.render import render_html, render_pdf
from app.reports.runs import stage_run_ids
from app.reports.signing import SIGNATURE_SUFFIX, Signer
from app.storage.store import Store
from drivers.texts import text

if TYPE_CHECKING:
    from app.study.runner import StudyResult

FORMATS = ("html", "pdf")


@dataclass(frozen=True)
class Issued:
    """One file written, as the commands report it."""

    path: Path
    signature_path: Path | None
    """The HTML's detached signature beside it."""
    lang: str
    format: str
    designation: str
    """NPO-2026-0001, or NPO-2026-0001 rev. 1."""
    issued: str
    issued_by: str
    new: bool
    """Issued by this call; False: the file of record written again."""
    replaces: str | None
    signer: str | None

    def describe(self, lang: str = "en") -> str:
        """What was issued, in ``lang`` (the terminal's)."""
        values = {
            "path": self.path,
            "designation": self.designation,
            "protocol_lang": self.lang,
            "format": self.format,
            "issued": self.issued,
            "by": self.issued_by,
            "replaces": self.replaces,
            "signer": self.signer,
            "signature": self.signature_path.name if self.signature_path is not None else "",
        }
        what = text("issued.what", lang, **values)
        if not self.new:
            what += text("issued.unchanged", lang, **values)
        else:
            what += text("issued.new", lang, **values)
            if self.replaces:
                what += text("issued.amendment", lang, **values)
        if self.signer is None:
            return what + text("issued.unsigned", lang, **values)
        if self.signature_path is not None:
            return what + text("issued.signed_cms", lang, **values)
        return what + text("issued.signed_pades", lang, **values)


def default_issuer() -> str:
    """The operating-system user, for `--by`'s default."""
    try:
        return getpass.getuser()
    except (OSError, KeyError):  # no login name and no passwd entry (a bare container)
        return f"uid {os.getuid()}"


def _edition(store: Store, record: ProtocolRecord, revision: Revision) -> ProtocolRecord:
    replaced = (
        store.conn.execute(
            "SELECT issued FROM protocol_revisions WHERE protocol_id = ? AND lang = ? AND revision = ?",
            (record.id, revision.lang, revision.revision - 1),
        ).fetchone()
        if revision.revision
        else None
    )
    return record.edition(
        revision.revision,
        revision.issued,
        replaced[0] if replaced else None,
        revision.signer,
        revision.certificate_sha256,
    )


def _render(protocol: Protocol, edition: ProtocolRecord, lang: str, study: StudyResult | None) -> bytes:
    return render_html(dataclasses.replace(protocol, record=edition), lang, study)


def _issue_revision(
    store: Store,
    protocol: Protocol,
    edition: ProtocolRecord,
    lang: str,
    study: StudyResult | None,
    signer: Signer | None,
    issued_by: str,
) -> Revision:
    html = _render(protocol, edition, lang, study)
    pdf = render_pdf(html, edition.issued, f"{edition.number}/rev{edition.revision}/{lang}")
    stem = f"{edition.file_stem}.{lang}"
    if signer is None:
        signed_pdf, html_signature = pdf, None
    else:
        reason = f"{designation(edition.number, edition.revision)} ({lang}) issued by {issued_by}"
        signed_pdf = signer.sign_pdf(pdf, reason, protocol.site.name)
        html_signature = signer.sign_detached(html)
    files = [
        NewFile("html", html, html, html_signature, f"{stem}.html"),
        NewFile("pdf", pdf, signed_pdf, None, f"{stem}.pdf"),
    ]
    certificate = signer.identity.certificate if signer is not None else None
    return registry.record_revision(store, edition, lang, sha256_bytes(html), certificate, files, issued_by)


def _files_of_record(
    store: Store,
    protocol: Protocol,
    lang: str,
    today: str,
    study: StudyResult | None,
    signer: Signer | None,
    issued_by: str,
) -> tuple[ProtocolRecord, dict[str, IssuedFile], bool]:
    """The edition in ``lang`` whose files are of record now, those files, and whether it is new."""
    record = protocol.record
    latest = registry.latest_revision(store, record.id, lang)
    if latest is not None:
        as_issued = _edition(store, record, latest)
        if sha256_bytes(_render(protocol, as_issued, lang, study)) == latest.content_sha256:
            return as_issued, registry.files_of(store, latest.id), False
        number, issued, replaces = latest.revision + 1, today, latest.issued
    else:
        number, issued, replaces = 0, record.issued, None
    identity = signer.identity if signer is not None else None
    edition = record.edition(
        number,
        issued,
        replaces,
        identity.subject if identity else None,
        identity.fingerprint if identity else None,
    )
    revision = _issue_revision(store, protocol, edition, lang, study, signer, issued_by)
    return edition, registry.files_of(store, revision.id), True


def _check_formats(formats: Sequence[str]) -> None:
    for fmt in formats:
        if fmt not in FORMATS:
            raise ValueError(f"format {fmt!r} is not html or pdf")


def issue_protocols(
    store: Store,
    run_ids: Sequence[int],
    out_dir: str | Path,
    langs: Sequence[str] = ("ru", "en"),
    formats: Sequence[str] = FORMATS,
    today: dt.date | None = None,
    study: StudyResult | None = None,
    signer: Signer | None = None,
    issued_by: str | None = None,
) -> list[Issued]:
    """Issue (or write again) the protocol of ``run_ids`` in each language and format into ``out_dir``.

    ``today`` is the date of issue of a protocol or revision issued now (default: today, UTC);
    ``signer`` signs what is issued now (None: issued unsigned, and the protocol says so);
    ``issued_by`` is recorded with every issue and copy (default: the operating-system user).
    """
    _check_formats(formats)
    record = registry.issue(store, stage_run_ids(store, run_ids), today)
    protocol = build(store, record)
    today_iso = (today or dt.datetime.now(dt.UTC).date()).isoformat()
    issuer = issued_by or default_issuer()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for lang in langs:
        edition, files, new = _files_of_record(store, protocol, lang, today_iso, study, signer, issuer)
        replaces = designation(edition.number, edition.revision - 1) if edition.revision else None
        for fmt in formats:
            issued_file = files[fmt]
            path = out / issued_file.file_name
            path.write_bytes(issued_file.data)
            signature_path = path.with_name(path.name + SIGNATURE_SUFFIX) if fmt == "html" else None
            if signature_path is not None:
                if issued_file.signature is None:
                    signature_path.unlink(missing_ok=True)  # a stale one would claim to sign this file
                    signature_path = None
                else:
                    signature_path.write_bytes(issued_file.signature)
            if not new:
                registry.record_copy(store, issued_file, issuer)
            written.append(
                Issued(
                    path,
                    signature_path,
                    lang,
                    fmt,
                    designation(edition.number, edition.revision),
                    edition.issued,
                    issued_file.issued_by,
                    new,
                    replaces,
                    edition.signer,
                )
            )
    return written


@dataclass(frozen=True)
class Provisional:
    """A provisional protocol written (`provisional_protocols`)."""

    path: Path
    lang: str
    format: str

    def describe(self, lang: str = "en") -> str:
        return text("issued.provisional", lang, path=self.path, protocol_lang=self.lang, format=self.format)


@dataclass(frozen=True)
class ProvisionalProtocol:
    """The protocol of a station's runs as its journal holds them: marked provisional on every page, not
    numbered, recorded nowhere, signed by no one (`npo report --journal`, the console of a station whose
    runs the server does not hold yet)."""

    protocol: Protocol
    stem: str
    """``provisional-STATION-RUN``: never a protocol's number."""
    issued: str

    def file_name(self, lang: str, fmt: str) -> str:
        return f"{self.stem}.{lang}.{fmt}"

    def render(self, lang: str, fmt: str, study: StudyResult | None = None) -> bytes:
        _check_formats([fmt])
        html = _render(self.protocol, self.protocol.record, lang, study)
        return html if fmt == "html" else render_pdf(html, self.issued, f"{self.stem}/{lang}")


def provisional_protocol(journal: Store, run_ids: Sequence[int], today: dt.date | None = None) -> ProvisionalProtocol:
    """The provisional protocol of ``run_ids`` (the journal's ids) from a station's journal."""
    stage_ids = stage_run_ids(journal, run_ids)
    first = journal.run_row(min(run_ids))
    station_id = first["station_id"] or "station"
    issued = (today or dt.datetime.now(dt.UTC).date()).isoformat()
    record = ProtocolRecord(0, "", issued, tuple(stage_ids), provisional=True, station_id=station_id)
    return ProvisionalProtocol(build(journal, record), f"provisional-{station_id}-{first['run_uuid'][:8]}", issued)


def provisional_protocols(
    journal: Store,
    run_ids: Sequence[int],
    out_dir: str | Path,
    langs: Sequence[str] = ("ru", "en"),
    formats: Sequence[str] = FORMATS,
    today: dt.date | None = None,
    study: StudyResult | None = None,
) -> list[Provisional]:
    """The provisional protocol of ``run_ids`` (`provisional_protocol`) written in each language and
    format: files named ``provisional-STATION-RUN``."""
    _check_formats(formats)
    provisional = provisional_protocol(journal, run_ids, today)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for lang in langs:
        for fmt in formats:
            path = out / provisional.file_name(lang, fmt)
            path.write_bytes(provisional.render(lang, fmt, study))
            written.append(Provisional(path, lang, fmt))
    return written
