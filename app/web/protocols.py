"""A run's protocol in the console, through `app.reports` (the same record `npo report` keeps).

Looking at a protocol changes nothing: a protocol issued in the page's language is served as its
files of record (the signed PDF, the HTML and its detached signature, byte for byte as issued); one
not issued yet is shown as a preview, rendered without a number and marked as not issued, and has
no PDF. Issuing is a POST of the run's page: `app.reports.issuing.issue_protocols` numbers it (or
writes a new revision when the run's data changed since), signs it with the station's signer and
records who issued it: the signed-in user, or on the loopback the run's operator.

A campaign's protocol covers its stage runs; a stage run on its own has a protocol of its own.
"""

from __future__ import annotations

import datetime as dt
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from markupsafe import escape

from app.errors import NpoError
from app.reports import registry
from app.reports.issuing import FORMATS, Issued, issue_protocols, provisional_protocol
from app.reports.protocol import build
from app.reports.registry import IssuedFile, ProtocolRecord
from app.reports.render import render_html
from app.reports.runs import stage_run_ids
from app.reports.signing import Signer
from app.storage.store import Store
from app.web import i18n

FINISHED = ("passed", "failed", "aborted")
BANNER_STYLE = "border:3px solid #b00;color:#b00;padding:8px 12px;margin:0 0 12px;font-weight:bold"


class NotIssued(NpoError):
    """A PDF or a signature asked for of a protocol that has not been issued."""


@dataclass(frozen=True)
class ProtocolFile:
    data: bytes
    file_name: str
    issued: bool


def available(info: dict[str, Any]) -> bool:
    """A protocol can be made: the run is over."""
    return bool(info["status"] in FINISHED)


def _finished(store: Store, run_id: int) -> None:
    info = store.show_run(run_id)
    if not available(info):
        raise NpoError(f"run {run_id} is {info['status']}: its protocol is made when it has ended")


def issued_files(store: Store, run_id: int, lang: str) -> tuple[str, dict[str, IssuedFile]] | None:
    """The designation and files of record of the latest revision issued in ``lang``, or None."""
    record = registry.find(store, stage_run_ids(store, [run_id]))
    if record is None:
        return None
    latest = registry.latest_revision(store, record.id, lang)
    if latest is None:
        return None
    return registry.designation(record.number, latest.revision), registry.files_of(store, latest.id)


def issued_designation(db_path: Path | str, run_id: int, lang: str) -> str | None:
    with Store(db_path) as store:
        found = issued_files(store, run_id, lang)
    return found[0] if found else None


def preview_html(store: Store, run_id: int, lang: str) -> bytes:
    """The protocol as it would be issued today, without a number, a banner saying it is not issued."""
    run_ids = tuple(stage_run_ids(store, [run_id]))
    draft = ProtocolRecord(0, i18n.text("protocol.draft_number", lang), dt.date.today().isoformat(), run_ids)
    html = render_html(build(store, draft), lang).decode("utf-8")
    banner = f'<div class="not-issued" style="{BANNER_STYLE}">{escape(i18n.text("protocol.not_issued", lang))}</div>'
    head, body, rest = html.partition("<body>")
    return (head + body + "\n" + banner + rest).encode("utf-8")


def protocol_file(db_path: Path | str, run_id: int, lang: str, fmt: str) -> ProtocolFile:
    """``fmt`` (html, pdf, or html.p7s, the HTML's detached signature) as issued in ``lang``; the
    HTML's preview when the protocol is not issued (NotIssued for the others)."""
    with Store(db_path) as store:
        _finished(store, run_id)
        found = issued_files(store, run_id, lang)
        if found is not None:
            files = found[1]
            if fmt == "html.p7s":
                if files["html"].signature is None:
                    raise NotIssued(i18n.text("protocol.no_signature", lang).format(designation=found[0]))
                return ProtocolFile(files["html"].signature, files["html"].file_name + ".p7s", True)
            return ProtocolFile(files[fmt].data, files[fmt].file_name, True)
        if fmt != "html":
            raise NotIssued(i18n.text("protocol.issue_first", lang).format(run_id=run_id))
        return ProtocolFile(preview_html(store, run_id, lang), f"preview-run{run_id}.{lang}.html", False)


def provisional_file(journal: Path, run_id: int, lang: str, fmt: str) -> ProtocolFile:
    """The protocol of a station's run the lab's server does not hold whole yet, from its journal, marked
    provisional as `npo report --journal` marks it (`app.reports.issuing.provisional_protocol`); it
    has no signature."""
    if fmt not in FORMATS:
        raise NotIssued(i18n.text("protocol.provisional_unsigned", lang))
    with Store(journal) as store:
        _finished(store, run_id)
        provisional = provisional_protocol(store, [run_id])
        return ProtocolFile(provisional.render(lang, fmt), provisional.file_name(lang, fmt), False)


def issue(db_path: Path | str, run_id: int, lang: str, signer: Signer | None, issued_by: str) -> Issued:
    """Issue the protocol of the run in ``lang`` (both formats), or find it issued and unchanged."""
    with Store(db_path) as store, tempfile.TemporaryDirectory(prefix="npo-protocol-") as folder:
        _finished(store, run_id)
        written = issue_protocols(store, [run_id], folder, (lang,), FORMATS, signer=signer, issued_by=issued_by)
    return written[0]
