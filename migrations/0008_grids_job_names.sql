-- Grid sweeps and job names. A sweep's grid is a JSON object of config keys, each with its list
-- of values ({} without a grid); a job's grid point is one value per grid key ({} without a
-- grid), applied over the sweep's config. Jobs get a name beside the notes and tags of 0007.

ALTER TABLE sweeps ADD COLUMN grid TEXT NOT NULL DEFAULT '{}';
ALTER TABLE jobs ADD COLUMN grid TEXT NOT NULL DEFAULT '{}';
ALTER TABLE jobs ADD COLUMN name TEXT NOT NULL DEFAULT '';
