"""The console's two places of results: the station's own runs and the laboratory's.

A console on a results file writes and reads that file: one place, one numbering. A console of a
station whose results go to a lab server writes its runs through the station's journal, as `npo run`
does (`app.storage.journal.station_store`, store and forward), with one forwarder for the console's
life. Then:

- the station's own runs are read from its journal, which holds every record of them whether the
  server has it yet or not, under the journal's ids (``/runs/ID``, as `npo run` prints them);
- the laboratory's (every station's runs, the calibration history) are read from the server, under
  the server's ids; a run of another station has its page at ``/lab/runs/ID``, and a run of this one
  found there is shown from the journal;
- a protocol is issued on the server, of a run whose records the server holds, all of them;
- while the server cannot take the records, every page says that results are held locally, and how
  many records; the forwarder makes its first pass as the console starts, so a backlog an earlier
  session left is sent (or said) at once;
- the console starts while the server cannot be reached: its accounts answer from the journal's copy
  (`app.web.accounts`), and who did what is journaled with the runs (`journaling`).
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from app.storage.connection import Connection, StorageError, connect, is_server
from app.storage.journal import Backlog, Forwarder, Journaling, Report, lab_station_id, station_forwarder, station_store
from app.storage.store import Store


def _say(message: str) -> None:
    print(f"npo serve: {message}", file=sys.stderr, flush=True)


class Lab:
    """Where the console's pages read and its runs are written (see the module's text)."""

    def __init__(
        self, server: Path | str, station_id: str | None, journal: Path | None = None, report: Report = _say
    ) -> None:
        self.server: Path | str = server if is_server(server) else Path(server)
        self.station_id = station_id
        self.journal = journal if is_server(server) else None
        self.forwarder: Forwarder | None = (
            station_forwarder(self.journal, str(self.server), report) if self.journal is not None else None
        )
        if self.forwarder is not None:
            self.forwarder.kick()

    @property
    def journaled(self) -> bool:
        return self.journal is not None

    @property
    def journaling(self) -> Journaling | None:
        """How the console's own records (who did what) are journaled; None without a journal."""
        if self.forwarder is None:
            return None
        return Journaling(lab_station_id(self.station_id), self.forwarder)

    @property
    def records(self) -> Path | str:
        """Where the station's own runs are read (and the console's records of who did what)."""
        return self.journal if self.journal is not None else self.server

    def open_store(self) -> Store:
        """The store a run of the console writes to: the one `npo run` writes to."""
        if self.journal is None:
            return Store(self.server)
        return station_store(self.server, self.station_id, self.journal, forwarder=self.forwarder)

    def close(self) -> None:
        """The forwarder's last pass; what is left held is said with the command that sends it."""
        if self.forwarder is not None:
            self.forwarder.close()

    @contextlib.contextmanager
    def _journal(self) -> Iterator[Connection]:
        assert self.journal is not None
        with contextlib.closing(connect(self.journal)) as conn:
            yield conn

    # ------------------------------------------------------------------ held, forwarded
    def held(self) -> int | None:
        """The records held locally while the server cannot take them; None while it can."""
        if self.forwarder is None or self.forwarder.held_because is None:
            return None
        with self._journal() as conn:
            return Backlog(conn).count()

    def held_of(self, run_ids: Iterable[int]) -> int:
        """The records of these runs of the station (the journal's ids) the server has not got yet."""
        if self.journal is None:
            return 0
        listed = list(run_ids)
        marks = ", ".join("?" * len(listed))
        with self._journal() as conn:
            row = conn.execute(
                "SELECT COUNT(*) FROM journal WHERE forwarded IS NULL AND run_uuid IN "
                f"(SELECT run_uuid FROM runs WHERE id IN ({marks}))",
                listed,
            ).fetchone()
        return int(row[0])

    def _forwarded_runs(self) -> dict[int, int]:
        """The journal's id → the server's, of each run of the station whose creation is forwarded."""
        if self.journal is None:
            return {}
        with self._journal() as conn:
            return {
                int(row[0]): int(row[1])
                for row in conn.execute(
                    "SELECT local_id, server_id FROM journal WHERE operation = 'create_run' AND server_id IS NOT NULL"
                )
            }

    def on_server(self, run_id: int) -> int | None:
        """The server's id of the station's run ``run_id`` (the file's own id without a server)."""
        if self.journal is None:
            return run_id
        return self._forwarded_runs().get(run_id)

    def own(self, server_id: int) -> int | None:
        """The journal's id of the server's run ``server_id`` when it is one of this station's."""
        if self.journal is None:
            return server_id
        return next((local for local, found in self._forwarded_runs().items() if found == server_id), None)

    def link(self, server_id: int) -> str:
        """The page of a run of the laboratory."""
        own = self.own(server_id)
        return f"/runs/{own}" if own is not None else f"/lab/runs/{server_id}"

    # ------------------------------------------------------------------ the laboratory's lists
    def runs(self, **filters: Any) -> tuple[list[dict[str, Any]], str | None]:
        """Every run of the laboratory the filters keep (`Store.list_runs`), newest first, each with its
        page (``href``), the journal's id of the station's own (``own``), ``held`` for one the
        server has not got yet; and why the server's could not be read (then the station's only)."""
        problem = None
        try:
            with Store(self.server) as store:
                listed = store.list_runs(**filters)
        except StorageError as error:
            problem, listed = str(error), []
        forwarded = self._forwarded_runs()
        mine = {server: local for local, server in forwarded.items()}
        for run in listed:
            run["own"] = mine.get(run["run_id"]) if self.journal is not None else run["run_id"]
            run["href"] = f"/runs/{run['own']}" if run["own"] is not None else f"/lab/runs/{run['run_id']}"
            run["held"] = False
        if self.journal is not None:
            with Store(self.journal) as store:
                for run in store.list_runs(**filters):
                    if run["run_id"] not in forwarded:
                        listed.append({**run, "own": run["run_id"], "href": f"/runs/{run['run_id']}", "held": True})
        listed.sort(key=lambda run: run["started"], reverse=True)
        return listed, problem

    def stations(self) -> list[str]:
        """The named stations of the laboratory's runs (this one's first known)."""
        names = {self.station_id} if self.station_id else set()
        with contextlib.suppress(StorageError), Store(self.server) as store:
            names |= {run["station_id"] for run in store.list_runs() if run["station_id"]}
        return sorted(names)
