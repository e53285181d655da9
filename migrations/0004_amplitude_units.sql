-- ribbon campaign store: `samples.amplitude` becomes `samples.amplitude_over_w`.
--
-- The column always held the wrinkle amplitude in units of the width W, while
-- `ribbon simulate --json` gives the same quantity in units of the thickness h
-- under the name `amplitude`. One unit per name: the column says its unit, and
-- the JSON key is `amplitude_over_h`. The values are unchanged (already in W).
-- Numbered 0005 whatever else is applied before it: the number is a label,
-- the order of the embedded list is the schema version.

ALTER TABLE samples RENAME COLUMN amplitude TO amplitude_over_w;
