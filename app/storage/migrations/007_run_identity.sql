-- NPO Bench results database, schema version 7: a run's lab-wide identity, and the receipts of the
-- records a station forwarded from its journal (store and forward: app/storage/journal.py).

-- Given when the run is created, on the station: the same run on the station's journal and on the
-- server. NULL for the runs before schema 7.
ALTER TABLE runs ADD COLUMN run_uuid TEXT;
CREATE UNIQUE INDEX runs_uuid ON runs (run_uuid);

-- One row per journal record the server has applied, in the transaction that applied it: a record
-- sent twice (the station did not hear the first answer) is found here and applied once.
CREATE TABLE journal_receipts (
    station_id TEXT NOT NULL,
    run_uuid   TEXT NOT NULL,
    seq        INTEGER NOT NULL,               -- the record's number within its run
    operation  TEXT NOT NULL,
    result_id  INTEGER,                        -- the row it made on the server (a run, a step), if any
    received   TEXT NOT NULL,
    PRIMARY KEY (station_id, run_uuid, seq)
);
