-- NPO Bench results database, schema version 8: resuming a run gives the answer an uninterrupted run
-- would (issue 13). Nothing recorded is changed but the mark on a superseded attempt.

-- The procedures a run includes (a campaign's stages) as their texts were when it started: a resumed
-- campaign runs these, never the files on disk, which may have been edited since.
CREATE TABLE run_includes (
    run_id       INTEGER NOT NULL REFERENCES runs (id),
    step_path    TEXT NOT NULL,                 -- the including step's id; an include of an include: stage1/sub
    procedure_id INTEGER NOT NULL REFERENCES procedures (id),
    source       TEXT NOT NULL,                 -- the file it was loaded from
    PRIMARY KEY (run_id, step_path)
) WITHOUT ROWID;

-- A group of steps that must run together in one physical state (a loop's iteration, a `group`),
-- restarted from its first step when its run was resumed in the middle of it.
CREATE TABLE group_restarts (
    id          INTEGER PRIMARY KEY,
    run_id      INTEGER NOT NULL REFERENCES runs (id),
    group_path  TEXT NOT NULL,                  -- positions[5]
    interrupted TEXT NOT NULL,                  -- the step the run had reached: positions[5].series
    at          TEXT NOT NULL
);
CREATE INDEX group_restarts_run ON group_restarts (run_id);

-- An attempt made in a group that was restarted: kept, never counted (results, protocols, history).
ALTER TABLE steps ADD COLUMN superseded_by INTEGER REFERENCES group_restarts (id);

-- The state a step established, that the steps after it rely on: resume re-establishes the last of
-- each key before it continues. ``lasting`` marks the device's own state (its trims), which holds for
-- every stage after; the rest is the bench's, for the stage that set it.
CREATE TABLE step_states (
    step_id    INTEGER PRIMARY KEY REFERENCES steps (id),
    key        TEXT NOT NULL,                   -- sa1, stand, dividing_head.mount, dus_conditions, trims
    instrument TEXT NOT NULL,                   -- its station name
    lasting    INTEGER NOT NULL CHECK (lasting IN (0, 1)),
    state_json TEXT NOT NULL                    -- how to set it again: the action's value and arguments,
                                                -- and what the instrument reported (a simulated knob's turns)
);

-- The run log learns 'interrupt': a run stopped where it was (SIGTERM, the console shutting down).
CREATE TABLE run_log_8 (
    id      INTEGER PRIMARY KEY,
    run_id  INTEGER NOT NULL REFERENCES runs (id),
    step_id INTEGER REFERENCES steps (id),
    kind    TEXT NOT NULL CHECK (kind IN ('warning', 'note', 'retry', 'skip', 'pause', 'resume', 'abort', 'error',
                                          'interrupt')),
    message TEXT NOT NULL,
    at      TEXT NOT NULL
);
INSERT INTO run_log_8 (id, run_id, step_id, kind, message, at) SELECT id, run_id, step_id, kind, message, at FROM run_log;
DROP TABLE run_log;
ALTER TABLE run_log_8 RENAME TO run_log;
CREATE INDEX run_log_run ON run_log (run_id);
