-- NPO Bench results database, schema version 10 (the PostgreSQL form of ../010_*.sql): what a step's note and a log entry say, as the
-- catalogue's key and values (drivers/texts.py, JSON: `drivers.texts.said`) beside the text rendered in
-- the run's language, so a protocol in the other language says it in its own; the operator's words are
-- kept as typed, marked as theirs. NULL for the records before schema 10 (and for a text not from the
-- catalogue): they print as stored.
ALTER TABLE steps ADD COLUMN note_said TEXT;
ALTER TABLE run_log ADD COLUMN said TEXT;
