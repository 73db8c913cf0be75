-- A station's journal (app/storage/journal.py): a results database of its own runs, and, in the same
-- file, every write made to it as a record to forward to the lab's server, in order. A record is
-- written in the transaction of the write it describes: what the station committed, it will forward.
CREATE TABLE IF NOT EXISTS journal (
    seq        INTEGER PRIMARY KEY,            -- the order of writing, across runs: the order of forwarding
    station_id TEXT NOT NULL,
    run_uuid   TEXT NOT NULL,
    run_seq    INTEGER NOT NULL,               -- the record's number within its run
    operation  TEXT NOT NULL CHECK (operation IN ('create_run', 'claim_run', 'finish_run', 'interrupt_run', 'log',
                                                  'record_step', 'restart_group', 'console_action',
                                                  'step_users')),
    payload    TEXT NOT NULL,                  -- the write's arguments (JSON), with the journal's own ids
    at         TEXT NOT NULL,                  -- when the station wrote it: the time the server records
    local_id   INTEGER,                        -- the row it made here (a run, a step)
    server_id  INTEGER,                        -- the same row on the server, once forwarded
    forwarded  TEXT,                           -- when the server acknowledged it; NULL: held here
    UNIQUE (station_id, run_uuid, run_seq)
);
CREATE INDEX IF NOT EXISTS journal_held ON journal (forwarded, seq);
CREATE INDEX IF NOT EXISTS journal_local ON journal (operation, local_id);
