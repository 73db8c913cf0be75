"""The protocol of a journaled station's runs: issued from the lab's server once the server holds every
record of them, provisional from the station's journal until then.

A protocol is issued only from records the server holds. `protocols_of_journal` first forwards what the
journal holds (as `npo sync` does); when the server then has every record of the runs, their protocol
is issued there, under the server's run ids and a lab-wide number. When the server cannot be reached,
or still lacks some of the runs' records, the protocol is rendered from the journal instead, marked
provisional on every page, with no number taken and nothing recorded (`provisional_protocols`); run
again once the journal is synchronised, the same command issues the protocol.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from app.errors import NpoError
from app.reports.issuing import FORMATS, Issued, Provisional, issue_protocols, provisional_protocols
from app.reports.runs import stage_run_ids
from app.storage.connection import StorageError, shown
from app.storage.journal import Backlog, forward, server_run_id
from app.storage.store import Store

if TYPE_CHECKING:
    from app.reports.signing import Signer
    from app.study.runner import StudyResult


@dataclass(frozen=True)
class JournalProtocols:
    written: Sequence[Issued | Provisional]
    provisional_because: str | None
    """Why the protocol is provisional; None: it was issued from the server."""


def protocols_of_journal(
    journal_path: Path,
    server_url: str,
    run_ids: Sequence[int],
    out_dir: str | Path,
    langs: Sequence[str] = ("ru", "en"),
    formats: Sequence[str] = FORMATS,
    *,
    study: StudyResult | None = None,
    signer: Signer | None = None,
    issued_by: str | None = None,
) -> JournalProtocols:
    """The protocol of the journal's runs ``run_ids`` (the ids `npo run` printed), by the rule above."""
    if not journal_path.exists():
        raise NpoError(f"{journal_path}: no such journal")
    with Store(journal_path, create=False) as journal:
        if journal.conn.execute("SELECT name FROM sqlite_master WHERE name = 'journal'").fetchone() is None:
            raise NpoError(f"{journal_path}: not a station's journal")
        runs = sorted(set(run_ids) | set(stage_run_ids(journal, run_ids)))
        uuids = [journal.run_row(run_id)["run_uuid"] for run_id in runs]
        try:
            server = Store(server_url)
        except StorageError as error:
            because = f"the lab's server cannot be reached: {error}"
        else:
            with server:
                try:
                    forward(journal.conn, server)
                except StorageError as error:
                    because = f"the lab's server did not take the journal's records: {error}"
                else:
                    held = Backlog(journal.conn).of_runs(uuids)
                    if not held:
                        on_server = [server_run_id(journal.conn, run_id) for run_id in run_ids]
                        written = issue_protocols(
                            server,
                            [int(run) for run in on_server if run is not None],
                            out_dir,
                            langs,
                            formats,
                            study=study,
                            signer=signer,
                            issued_by=issued_by,
                        )
                        return JournalProtocols(written, None)
                    because = f"{held} records of these runs are still held in {journal_path} ({shown(server_url)})"
        return JournalProtocols(provisional_protocols(journal, run_ids, out_dir, langs, formats, study=study), because)
