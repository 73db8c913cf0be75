-- NPO Bench results database, schema version 6 (the PostgreSQL form of ../006_*.sql): the calibration
-- chain. A run that converts voltages with the device's stage-1 calibration records which calibration
-- run it took, and the operator's written reason when it took one against the rules (none at all, or
-- one older than the station's calibration_validity_days).
ALTER TABLE runs ADD COLUMN calibration_run_id BIGINT REFERENCES runs (id);
ALTER TABLE runs ADD COLUMN calibration_override TEXT;
