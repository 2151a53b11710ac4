-- The best-validation checkpoint (docs/metrics.md#validation-objective): each epoch's validation
-- objective, and a job's best epoch (the lowest objective) with the test metrics of its model
-- beside the last epoch's. NULL for rows recorded before.

ALTER TABLE epochs ADD COLUMN val_loss REAL;
ALTER TABLE test_results ADD COLUMN best_epoch INTEGER;
ALTER TABLE test_results ADD COLUMN best_obs_mse REAL;
ALTER TABLE test_results ADD COLUMN best_action_mse REAL;
ALTER TABLE test_results ADD COLUMN best_policy_mse REAL;
ALTER TABLE test_results ADD COLUMN best_open_loop TEXT;
