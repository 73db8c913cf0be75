-- NPO Bench results database, schema version 9 (the PostgreSQL form of ../009_*.sql): decision rules
-- (issue 12; ISO/IEC 17025:2017 §7.1.3, §7.8.6; ILAC-G8:09/2019). A checked value's verdict may be
-- 'conditional' (a conditional pass under guarded acceptance: within its limits by less than its
-- expanded uncertainty U, or U not known), and it is recorded with the rule it followed, where that
-- rule was chosen, its U and k, and the source of its limits. Nothing recorded is changed.
ALTER TABLE measurements DROP CONSTRAINT measurements_verdict_check;
ALTER TABLE measurements ADD CONSTRAINT measurements_verdict_check
    CHECK (verdict IN ('pass', 'conditional', 'fail'));
ALTER TABLE measurements ADD COLUMN expanded_uncertainty DOUBLE PRECISION;  -- U = k·u; NULL: not known
ALTER TABLE measurements ADD COLUMN coverage_factor DOUBLE PRECISION;       -- k
ALTER TABLE measurements ADD COLUMN decision_rule TEXT CHECK (decision_rule IN ('simple', 'guarded'));
ALTER TABLE measurements ADD COLUMN rule_origin TEXT
    CHECK (rule_origin IN ('step', 'procedure', 'station', 'default'));
ALTER TABLE measurements ADD COLUMN limit_source TEXT;  -- provisional, 'specification: …' or 'instruction: …'
