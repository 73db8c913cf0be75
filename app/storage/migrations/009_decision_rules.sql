-- NPO Bench results database, schema version 9: decision rules (issue 12; ISO/IEC 17025:2017 §7.1.3,
-- §7.8.6; ILAC-G8:09/2019). A checked value's verdict may be 'conditional' (a conditional pass under
-- guarded acceptance: within its limits by less than its expanded uncertainty U, or U not known), and
-- it is recorded with the rule it followed, where that rule was chosen, its U and k, and the source of
-- its limits. Nothing recorded is changed: earlier verdicts keep their rule unrecorded (NULL).
CREATE TABLE measurements_9 (
    id      INTEGER PRIMARY KEY,
    step_id INTEGER NOT NULL REFERENCES steps (id),
    name    TEXT NOT NULL,
    value   REAL,
    text    TEXT,                           -- a value that is not a number (a position, a choice)
    unit    TEXT NOT NULL DEFAULT '',
    low     REAL,
    high    REAL,
    verdict TEXT CHECK (verdict IN ('pass', 'conditional', 'fail')),
    expanded_uncertainty REAL,              -- U = k·u of the checked value; NULL: not known
    coverage_factor      REAL,              -- k
    decision_rule        TEXT CHECK (decision_rule IN ('simple', 'guarded')),
    rule_origin          TEXT CHECK (rule_origin IN ('step', 'procedure', 'station', 'default')),
    limit_source         TEXT               -- provisional, 'specification: …' or 'instruction: …'
);
INSERT INTO measurements_9 (id, step_id, name, value, text, unit, low, high, verdict)
    SELECT id, step_id, name, value, text, unit, low, high, verdict FROM measurements;
DROP TABLE measurements;
ALTER TABLE measurements_9 RENAME TO measurements;
CREATE INDEX measurements_step ON measurements (step_id);
