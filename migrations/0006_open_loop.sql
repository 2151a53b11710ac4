-- Open-loop prediction errors per horizon k = 1 … K (docs/metrics.md): JSON
-- {"rollout_obs_mse": [...], "dyn_rollout_obs_mse": [...]}, NULL for rows recorded before.

ALTER TABLE epochs ADD COLUMN val_open_loop TEXT;
ALTER TABLE test_results ADD COLUMN open_loop TEXT;
