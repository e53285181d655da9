-- ribbon campaign store: `stress_points.onset_ratio`, the multiple of the
-- sample's own onset `alpha_c` a stress confinement was asked as (the job
-- parameter `stress_onset_ratios`), so the report can fit the residual
-- stress at each multiple alone, across samples whose onsets differ.
--
-- NULL for a fixed confinement (`stress_alphas`), which is every row
-- written before this migration: nothing to back-fill.
-- The number is a label; the order of the embedded list is the schema version.

ALTER TABLE stress_points ADD COLUMN onset_ratio REAL
    CHECK (onset_ratio IS NULL OR onset_ratio > 1);
