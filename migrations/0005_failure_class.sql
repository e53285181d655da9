-- ribbon campaign store: `jobs.failure_class`, how a failed job's method
-- failed (`diverged`, `nan`, `stalled`, `factorization_failed`), as a column.
--
-- The runner writes it from the solver's enum (`SampleError::class`) when a
-- job fails; NULL means the failure was not the method's (bad parameters, a
-- mesh, a calibration, a checkpoint, a panic, a crash loop) or the job has
-- not failed. Before this migration the report recovered the class by
-- parsing `jobs.last_error`, by two rules:
--
--   * report/accuracy: the first whitespace-separated word, without its
--     colon, whatever it is (`panic`, `invalid`, `lease`, `mesh`, ...);
--   * report/stability: the text before the first colon, trimmed, when it is
--     one of the four class words, and `other` otherwise.
--
-- The second is right, and is the rule of this back-fill: every failure
-- message of the method starts with its class word and ": " (the
-- `SampleError` display, since the class was added), so both rules agree on
-- them; the first rule turns every other message into a made-up class
-- (`panic`, `lease`), which cannot be read back as the enum. Messages from
-- before the class prefix (`equilibrium failed at ...`) name no class and
-- get NULL, as the stability study counted them (`other`).
--
-- The trigger keeps the column in step with `last_error` whenever another
-- writer changes the text (a lease reaped, a job completed after a retry, a
-- SLURM shard merged), by the same rule; the runner's write from the enum
-- comes after its own update of `last_error` and stands. The back-fill is
-- that trigger fired once on every row with a stored error.
-- The number is a label; the order of the embedded list is the schema version.

ALTER TABLE jobs ADD COLUMN failure_class TEXT
    CHECK (failure_class IN ('diverged', 'nan', 'stalled', 'factorization_failed'));

CREATE TRIGGER jobs_failure_class_follows_last_error
AFTER UPDATE OF last_error ON jobs
BEGIN
    UPDATE jobs SET failure_class = (
        SELECT w FROM (
            SELECT trim(CASE WHEN instr(NEW.last_error, ':') > 0
                             THEN substr(NEW.last_error, 1, instr(NEW.last_error, ':') - 1)
                             ELSE NEW.last_error END,
                        ' ' || char(9, 10, 11, 12, 13)) AS w)
         WHERE w IN ('diverged', 'nan', 'stalled', 'factorization_failed'))
     WHERE id = NEW.id;
END;

UPDATE jobs SET last_error = last_error WHERE last_error IS NOT NULL;
