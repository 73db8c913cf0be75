-- NPO Bench results database, schema version 11: what a failed step's error says, as the catalogue's
-- key and values (drivers/texts.py, JSON: `drivers.texts.said`) beside the error rendered in the run's
-- language, as schema 10 keeps a note's: a protocol in the other language says it in its own, and an
-- error in its own words (an unexpected exception's) is marked as untranslated there. NULL for the
-- records before schema 11 (and for an error not from the catalogue): they print as stored.
ALTER TABLE steps ADD COLUMN error_said TEXT;
