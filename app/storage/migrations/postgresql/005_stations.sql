-- NPO Bench results database, schema version 5 (the PostgreSQL form of ../005_*.sql): the station of each run, and one active run per station.

-- The station's name: its station file's `station_id:`, or `--station-id NAME` where the file names none
-- (a simulator's); NULL for a run of an unnamed station (and every run before schema 5). `station`
-- keeps the file's path, which names no bench across a laboratory.
ALTER TABLE runs ADD COLUMN station_id TEXT;
CREATE INDEX runs_station ON runs (station_id, started);

-- A named station runs one procedure at a time (a campaign's stages are its own runs, beside it): a
-- run left running by a process that is gone is marked interrupted before another may start.
CREATE UNIQUE INDEX runs_one_active_per_station ON runs (station_id) WHERE status = 'running' AND parent_run_id IS NULL;
